/* The resource check of the controller FMUs that carry a network (GMC_NN, NARX_Inverse): the FMU
 * evaluates the C generated from resources/<NN_ONNX_FILE>, so at instantiation that file must be
 * there and be the one the C was generated from (SHA-256 compiled in). Define NN_REBUILD_HINT
 * (the command that rebuilds the FMU around another net) before including. */
#ifndef NEUROCOSIM_NN_RESOURCE_H
#define NEUROCOSIM_NN_RESOURCE_H

#include <string.h>

#include "model.h"
#include "nn_net.h"
#include "sha256.h"

static Status nn_check_resource(ModelInstance *inst)
{
    char path[4096], hex[65];
    if (resource_path(inst, NN_ONNX_FILE, path, sizeof path) != 0) return Error;
    if (sha256_file_hex(path, hex) != 0) {
        logMessage(inst, Error, "logStatusError",
                   "cannot read %s: this FMU evaluates the network of resources/" NN_ONNX_FILE
                   " (SHA-256 %s) and refuses to run without it", path, NN_ONNX_SHA256);
        return Error;
    }
    if (strcmp(hex, NN_ONNX_SHA256) != 0) {
        logMessage(inst, Error, "logStatusError",
                   "resources/" NN_ONNX_FILE " has SHA-256 %s, but this FMU was built for the network with "
                   "SHA-256 %s: rebuild the FMU around the new file (" NN_REBUILD_HINT ")",
                   hex, NN_ONNX_SHA256);
        return Error;
    }
    return OK;
}

#endif
