"""Interface of the NARX_Inverse controller FMU (SPEC 11.6; model file
fmus/controller/narx_inverse.c): direct inverse control of the motor drive with the inverse NARX
net compiled in from fmus/models/InductionMotorDrive/inverse.onnx (which also travels in
resources/), optionally with a parallel PID (SPEC 12.1, structure 2)."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

from ..nn import load_onnx
from .controller_fmus import CTRL_DIR, MODELS_DIR, controller_guid
from .fmu_builder import BUILD_DIR, FmuSources, generated_dir
from .onnx_to_c import write_c
from .variables import FmuModel, Variable

NARX_NXS = 8                    # narx_inverse.c
INPUTS = ("r_next", "y", "y_1", "u_1")   # the inverse NARX net's graph inputs (nn.narx.INVERSE_INPUTS)
SAMPLING_TIME = 0.025           # s, the identification's (SPEC 11.2)
# parallel PID on e = r - y (V per rpm, s): a slow trim that removes the direct inverse's offset
PID_DEFAULTS = {"Kp": 0.002, "Ti": 0.5, "Td": 0.0}


def narx_variables(u_range) -> List[Variable]:
    V = Variable
    lo, hi = (float(a) for a in u_range)
    return [
        V("time", "independent", "continuous", unit="s", description="Simulation time"),
        V("speed_ref", "input", "continuous", start=0.0, unit="rpm", min=-1e5, max=1e5,
          description="Reference speed for the next sample r(t+1)"),
        V("speed", "input", "continuous", start=0.0, unit="rpm", min=-1e5, max=1e5,
          description="Measured speed y(t) (tachometer)"),
        V("u", "output", "discrete", unit="V", description="Inverter command, held over the next sample"),
        V("u_nn", "local", "discrete", unit="V", description="Inverse net's command NN_inv(r(t+1), y(t), y(t-1), u(t-1))"),
        V("u_pid", "local", "discrete", unit="V", description="Parallel PID's command (withPID)"),
        V("error", "local", "discrete", unit="rpm", description="r - y at the last sample"),
        V("integral", "local", "discrete", unit="rpm.s", description="PID integral of the error"),
        V("withPID", "parameter", "fixed", type="Boolean", start=0.0,
          description="Add the parallel PID to the inverse net (SPEC 12.1, structure 2)"),
        V("Kp", "parameter", "fixed", start=PID_DEFAULTS["Kp"], unit="V/rpm", min=0.0, description="PID gain"),
        V("Ti", "parameter", "fixed", start=PID_DEFAULTS["Ti"], unit="s", min=0.0, description="PID integral time"),
        V("Td", "parameter", "fixed", start=PID_DEFAULTS["Td"], unit="s", min=0.0, description="PID derivative time"),
        V("uMin", "parameter", "fixed", start=lo, unit="V", description="Lower command limit (the net's training range)"),
        V("uMax", "parameter", "fixed", start=hi, unit="V", description="Upper command limit (the net's training range)"),
        V("uStart", "parameter", "fixed", start=0.0, unit="V", description="u(t-1) at the first sample"),
        V("speedStart", "parameter", "fixed", start=0.0, unit="rpm", description="y(t-1) at the first sample"),
    ]


def narx_model(onnx_path: Path, identifier: str = "NARX_Inverse") -> FmuModel:
    net, meta = load_onnx(onnx_path)
    if tuple(net.input_names) != INPUTS or tuple(net.output_names) != ("u",):
        raise ValueError(f"{onnx_path}: an inverse NARX net has inputs (r_next, y, y_1, u_1) and output u, "
                         f"got {net.input_names} -> {net.output_names}")
    variables = narx_variables(net.output_ranges[0])
    blobs = [Path(onnx_path).read_bytes()] + [p.read_bytes() for p in (CTRL_DIR / "narx_inverse.c",
                                                                         CTRL_DIR / "nn_resource.h")]
    return FmuModel(identifier=identifier,
                    description=f"Direct inverse NARX control of the motor drive with {Path(onnx_path).name} "
                                f"({meta.get('model', 'inverse NARX net')}), optional parallel PID (SPEC 11.6, 12.1)",
                    guid=controller_guid(identifier, variables, blobs), variables=variables, stop_time=12.0,
                    step_size=SAMPLING_TIME, n_states=NARX_NXS, n_work=0, sources=["narx_inverse.c"])


def narx_sources(work_dir: Path = BUILD_DIR, onnx: Optional[Path] = None) -> FmuSources:
    onnx_path = Path(onnx) if onnx else MODELS_DIR / "InductionMotorDrive" / "inverse.onnx"
    model = narx_model(onnx_path)
    gen_dir = generated_dir(work_dir, model.identifier)
    write_c(onnx_path, gen_dir, prefix="nn", input_names=INPUTS, output_names=("u",))
    return FmuSources(model=model, model_files=[CTRL_DIR / "narx_inverse.c", CTRL_DIR / "nn_resource.h"],
                      generated_dir=gen_dir, resources={"inverse.onnx": onnx_path.read_bytes()})
