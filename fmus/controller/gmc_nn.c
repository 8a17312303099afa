/* GMC_NN: Generic Model Control of a distillation column with a steady-state inverse neural net
 * (S1 §5.2, Eqs. 5.10-5.15), xD-L and xB-V; model file over the shared FMI glue, interface
 * generated from python/neurocosim/fmubuild/controller_fmus.py, the net's C generated from the
 * ONNX file that travels in resources/inverse.onnx (checked by SHA-256 at instantiation). The law
 * (shared with GMC_ETA) is in gmc_law.h; the net here is NN(F, z, xD_ss, xB_ss) -> (L, V).
 */
#include "model.h"
#include "ctrl_common.h"
#include "nn_net.h"
#define NN_REBUILD_HINT "neurocosim build-gmc --onnx FILE"
#include "nn_resource.h"

static void gmc_net(const ModelInstance *inst, double F, double z, double xD, double xB, double out[2])
{
    const double in[4] = {F, z, xD, xB};
    (void)inst;
    nn_forward(in, out);
}

#include "gmc_law.h"

_Static_assert(GMC_LAW_NXS == MODEL_NSTATES, "state layout of gmc_law.h and n_states of fmubuild/controller_fmus.py differ");

Status model_instantiate(ModelInstance *inst) { return nn_check_resource(inst); }
void model_reset(ModelInstance *inst) { gmc_reset(inst); }
Status model_check_value(ModelInstance *inst, unsigned vr, double *value) { return check_declared_value(inst, vr, value); }
void model_update_outputs(ModelInstance *inst) { gmc_update_outputs(inst); }
Status model_exit_initialization(ModelInstance *inst) { return gmc_exit_initialization(inst); }
Status model_do_step(ModelInstance *inst, double h) { return gmc_do_step(inst, h); }
