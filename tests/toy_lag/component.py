"""Registration of the toy first-order-lag plant: everything the project needs to build, check and
run it, in this one file beside its C model (lag.c). Loaded by
`neurocosim.components.load_components(<this folder>)`."""
from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from typing import List

from neurocosim.components import Component, TestHints, register
from neurocosim.fmubuild import FmuSources
from neurocosim.fmubuild.fmu_builder import generated_dir
from neurocosim.fmubuild.variables import FmuModel, Variable

HERE = Path(__file__).resolve().parent
NAME = "ToyLag"
K, TAU = 2.0, 5.0          # gain (1) and time constant (s) of the default build


def variables() -> List[Variable]:
    V = Variable
    return [V("time", "independent", "continuous", unit="s", description="Simulation time"),
            V("u", "input", "continuous", start=0.0, min=-1e6, max=1e6, unit="1", description="Input"),
            V("y", "output", "continuous", unit="1", description="Output, tau dy/dt = K u - y"),
            V("K", "parameter", "fixed", start=K, unit="1", min=-1e6, max=1e6, description="Gain"),
            V("tau", "parameter", "fixed", start=TAU, unit="s", min=1e-9, max=1e9, description="Time constant"),
            V("y_start", "parameter", "fixed", start=0.0, unit="1", min=-1e6, max=1e6,
              description="Initial output")]


def sources(work_dir: Path) -> FmuSources:
    vs = variables()
    digest = hashlib.sha256((HERE / "lag.c").read_bytes() + repr([(v.name, v.start) for v in vs]).encode())
    model = FmuModel(identifier=NAME, description="First-order lag (registry example)",
                     guid="{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}", variables=vs,
                     stop_time=50.0, step_size=0.5, n_states=1, n_work=0, sources=["lag.c"])
    return FmuSources(model=model, model_files=[HERE / "lag.c"], generated_dir=generated_dir(work_dir, NAME))


register(Component(name=NAME, kind="plant", system="toy", description="first-order lag", builder=sources,
                   c_dirs=(HERE,), python_sources=(Path(__file__).resolve(),), variables=f"{__name__}:variables",
                   origin=__name__,
                   tests=TestHints(suites=(), start_values={"u": 1.0}, short_run=(0.5, 40), rtol=1e-9)))
