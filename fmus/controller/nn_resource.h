/* The resource check of the controller FMUs that carry a network (GMC_NN, NARX_Inverse, NARX_Chemostat): the FMU
 * evaluates the C generated from resources/<NN_ONNX_FILE>, so at instantiation that file must be
 * there and be the one the C was generated from (SHA-256 compiled in); likewise any further net's
 * file. Define NN_REBUILD_HINT (the command that rebuilds the FMU around another net) before
 * including, or in model_config.h. */
#ifndef NEUROCOSIM_NN_RESOURCE_H
#define NEUROCOSIM_NN_RESOURCE_H

#include <string.h>

#include "model.h"
#include "nn_net.h"
#include "sha256.h"

/* The ONNX file `file` in resources/ must exist and have the SHA-256 `sha` (hex). */
static Status nn_check_file(ModelInstance *inst, const char *file, const char *sha)
{
    char path[4096], hex[65];
    if (resource_path(inst, file, path, sizeof path) != 0) return Error;
    if (sha256_file_hex(path, hex) != 0) {
        logMessage(inst, Error, "logStatusError",
                   "cannot read %s: this FMU evaluates the network of resources/%s (SHA-256 %s) and refuses "
                   "to run without it", path, file, sha);
        return Error;
    }
    if (strcmp(hex, sha) != 0) {
        logMessage(inst, Error, "logStatusError",
                   "resources/%s has SHA-256 %s, but this FMU was built for the network with SHA-256 %s: "
                   "rebuild the FMU around the new file (" NN_REBUILD_HINT ")", file, hex, sha);
        return Error;
    }
    return OK;
}

/* The main net's file (nn_net.h). */
static Status nn_check_resource(ModelInstance *inst)
{
    return nn_check_file(inst, NN_ONNX_FILE, NN_ONNX_SHA256);
}

#endif
