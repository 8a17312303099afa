"""Interface and generated C of the column plant FMUs (LabColumn, HighPurityColumn)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List

from ..plants.column import COLUMNS, INPUT_NAMES, PARAMETER_NAMES, ColumnData, chain_size, fmu_functions, output_layout
from .fmu_builder import BUILD_DIR, FMUS_DIR, FmuSources
from .plant_codegen import PlantCode, ode_ahead_size, ode_keep_size, plant_guid, write_plant_c
from .variables import FmuModel, Variable, integrator_variables

CASADI_PREFIX = "col_"
FLOW_LIMIT = 100.0   # inputs F, L, V are clamped to 100 x their nominal value (a guard, not physics)
STIFF_DT_MAX = 3600.0    # s, largest RODAS3 step
# default tolStiff: as accurate as Euler on every trajectory of bench/plants.py (with steps past the
# communication points, 1e-6 misses it by x_D 2e-8 against Euler's 8e-9 in the -1 % z step test)
STIFF_TOLERANCE = 1e-7


def column_variables(col: ColumnData) -> List[Variable]:
    N = col.N
    V = Variable
    start = col.start_profile()
    vs: List[Variable] = [V("time", "independent", "continuous", unit="s", description="Simulation time")]
    vs += [
        V("F", "input", "continuous", start=col.F, unit="lbmol/h", min=0.0, max=FLOW_LIMIT * col.F,
          description=f"Feed rate (all liquid); clamped to [0, {FLOW_LIMIT:g} x nominal]"),
        V("z", "input", "continuous", start=col.z, unit="mol/mol", min=0.0, max=1.0,
          description="Feed composition, mole fraction methanol; clamped to [0, 1]"),
        V("L", "input", "continuous", start=col.L, unit="lbmol/h", min=0.0, max=FLOW_LIMIT * col.L,
          description=f"Reflux rate; clamped to [0, {FLOW_LIMIT:g} x nominal]"),
        V("V", "input", "continuous", start=col.V, unit="lbmol/h", min=0.0, max=FLOW_LIMIT * col.V,
          description=f"Boilup rate (vapour from the reboiler); clamped to [0, {FLOW_LIMIT:g} x nominal]"),
        V("eta", "input", "continuous", start=col.eta, unit="1", min=0.01, max=1.0,
          description="Murphree vapour efficiency of every tray (reboiler ideal); clamped to [0.01, 1]"),
        V("xD", "output", "continuous", unit="mol/mol", description="Distillate composition x[N+1]"),
        V("xB", "output", "continuous", unit="mol/mol", description="Bottoms composition x[1]"),
        V("D", "output", "continuous", unit="lbmol/h", description="Distillate rate, max(0, Vt[N] - L)"),
        V("B", "output", "continuous", unit="lbmol/h", description="Bottoms rate, max(0, Lt[2] - V)"),
        V("hydraulicLimit", "output", "discrete", type="Boolean",
          description="True while D or B is clipped at zero (column drying up or flooding)"),
        V("N", "local", "constant", type="Integer", start=N, description="Number of stages including the reboiler"),
        V("NF", "local", "constant", type="Integer", start=col.NF, description="Feed stage, counted from the reboiler"),
        V("AT", "parameter", "fixed", start=col.AT, unit="ft2", min=1e-12, description="Tray liquid area"),
        V("hw", "parameter", "fixed", start=col.hw, unit="ft", min=0.0, description="Weir height"),
        V("lw", "parameter", "fixed", start=col.lw, unit="ft", min=1e-12, description="Weir length"),
        V("MB", "parameter", "fixed", start=col.MB, unit="lbmol", min=1e-12, description="Reboiler holdup (constant)"),
        V("MD", "parameter", "fixed", start=col.MD, unit="lbmol", min=1e-12, description="Condenser/drum holdup (constant)"),
    ]
    vs.append(V("faithfulVLE", "parameter", "fixed", type="Boolean", start=0.0,
                description="Use the published VLE fit unpatched near x = 0 (C.1 below 0.02, C.9 below 1e-4: y*(0) > 0)"))
    vs.append(V("initSteady", "parameter", "fixed", type="Boolean", start=1.0,
                description="Start from the steady state of the inputs at initialization (else from x_start, M_start)"))
    vs += integrator_variables(default=1, explicit="1 explicit Euler (as the source), 2 classical RK4",
                               dt=col.dt_internal, dt_min=1e-6, dt_max=3600.0, unit="s",
                               stiff_dt=STIFF_DT_MAX, stiff_tol=STIFF_TOLERANCE)
    vs += [V(f"x_start[{i}]", "parameter", "fixed", start=float(start[i - 1]), unit="mol/mol", min=0.0, max=1.0,
             description=f"Initial liquid composition of stage {i} (initSteady = false); also the solver's first guess")
           for i in range(1, N + 2)]
    vs += [V(f"M_start[{i}]", "parameter", "fixed", start=float(start[N + i - 1]), unit="lbmol", min=1e-12,
             description=f"Initial holdup of tray {i} (initSteady = false); also the solver's first guess")
           for i in range(2, N + 1)]
    vs += [V(f"x[{i}]", "local", "continuous", unit="mol/mol",
             description="Liquid composition" + (" (reboiler)" if i == 1 else " (drum)" if i == N + 1 else ""))
           for i in range(1, N + 2)]
    vs += [V(f"M[{i}]", "local", "continuous", unit="lbmol", description="Liquid holdup")
           for i in range(1, N + 2)]
    vs += [V(f"T[{i}]", "local", "continuous", unit="degF", description="Bubble-point temperature")
           for i in range(1, N + 1)]
    vs += [V(f"y[{i}]", "local", "continuous", unit="mol/mol", description="Vapour composition leaving the stage")
           for i in range(1, N + 1)]
    vs += [V(f"Lt[{i}]", "local", "continuous", unit="lbmol/h",
             description="Liquid rate leaving the stage" + (" (= reflux L)" if i == N + 1 else ""))
           for i in range(2, N + 2)]
    vs += [V(f"Vt[{i}]", "local", "continuous", unit="lbmol/h", description="Vapour rate leaving the stage")
           for i in range(1, N + 1)]
    return vs


def generate_c(col: ColumnData, out_dir: Path) -> PlantCode:
    """column_funcs*.c/.h (standalone C, libm only) and the band layout of the Jacobian."""
    return write_plant_c(fmu_functions(col), "column_funcs", CASADI_PREFIX, out_dir)


def column_fmu_model(col: ColumnData, gen_dir: Path) -> FmuModel:
    code = generate_c(col, gen_dir)
    nx = col.nx
    variables = column_variables(col)
    offsets, pos = {}, 0
    for name, n in output_layout(col):
        offsets[name] = pos
        pos += n
    defines = {
        "COL_N": str(col.N), "COL_NF": str(col.NF), "COL_NX": str(nx), "COL_NA": str(chain_size(col)),
        "COL_NU": str(len(INPUT_NAMES)), "COL_NP": str(len(PARAMETER_NAMES)), "COL_NOUT": str(pos),
        **code.c_defines("COL"),
    }
    defines.update({f"COL_OUT_{name}": str(off) for name, off in offsets.items()})
    # work (column.c): casadi scratch, the integrators' work, then residual, update, trial state,
    # error scales, the recursions' values and the outputs
    n_work = code.casadi_w + code.ode_work + 4 * nx + chain_size(col) + pos
    return FmuModel(identifier=col.name, description=col.description, guid=plant_guid(code.files, variables),
                    variables=variables, stop_time=36000.0, step_size=60.0, c_defines=defines,
                    # state, step, ROS34PW2's Jacobian, the step pending past the communication point,
                    # a flag and the inputs of the last doStep (column.c's xs layout)
                    n_states=nx + 1 + ode_keep_size(code.band) + ode_ahead_size(nx) + 1 + len(INPUT_NAMES),
                    n_work=n_work,
                    sources=["column.c", "column_funcs.c", "column_funcs_jac.c"])


def column_sources(name: str, work_dir: Path = BUILD_DIR) -> FmuSources:
    """The builder's sources of the column plant `name` (plants.column.COLUMNS)."""
    col = COLUMNS[name]
    gen_dir = work_dir / name / "generated"
    model = column_fmu_model(col, gen_dir)
    return FmuSources(model=model, model_files=[FMUS_DIR / "column" / "column.c"], generated_dir=gen_dir)
