"""Interface and generated C of the column plant FMUs (LabColumn, HighPurityColumn)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List

from ..plants.column import (INPUT_NAMES, PARAMETER_NAMES, ColumnData, casadi_functions,
                             output_layout)
from .plant_codegen import plant_guid, write_casadi_c
from .variables import FmuModel, Variable

CASADI_PREFIX = "col_"
FLOW_LIMIT = 100.0   # inputs F, L, V are clamped to 100 x their nominal value (a guard, not physics)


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
    vs += [
        V("initSteady", "parameter", "fixed", type="Boolean", start=1.0,
          description="Start from the steady state of the inputs at initialization (else from x_start, M_start)"),
        V("integrator", "parameter", "fixed", type="Integer", start=1.0, min=1, max=2,
          description="Internal method: 1 explicit Euler (as the source), 2 classical RK4"),
        V("dtInternal", "parameter", "fixed", start=col.dt_internal, unit="s", min=1e-6, max=3600.0,
          description="Largest internal integration step; each communication step is split into equal substeps"),
    ]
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


def generate_casadi_c(col: ColumnData, out_dir: Path) -> Dict[str, int]:
    """Write column_funcs.c/.h (standalone C, libm only) and return the work sizes."""
    sz_w = write_casadi_c(casadi_functions(col), ("ode", "jacobian", "outputs", "step_euler", "step_rk4"),
                          "column_funcs", CASADI_PREFIX, out_dir)
    n_out = sum(n for _, n in output_layout(col))
    return {"casadi_w": sz_w, "n_out": n_out}


def column_fmu_model(col: ColumnData, gen_dir: Path) -> FmuModel:
    sizes = generate_casadi_c(col, gen_dir)
    nx = col.nx
    variables = column_variables(col)
    offsets, pos = {}, 0
    for name, n in output_layout(col):
        offsets[name] = pos
        pos += n
    defines = {
        "COL_N": str(col.N), "COL_NF": str(col.NF), "COL_NU": str(len(INPUT_NAMES)),
        "COL_NP": str(len(PARAMETER_NAMES)), "COL_NOUT": str(sizes["n_out"]),
        "COL_CASADI_W": str(sizes["casadi_w"]),
    }
    defines.update({f"COL_OUT_{name}": str(off) for name, off in offsets.items()})
    # work: casadi scratch + Jacobian + residual, update, trial state, saved state + outputs
    n_work = sizes["casadi_w"] + nx * nx + 4 * nx + sizes["n_out"]
    return FmuModel(identifier=col.name, description=col.description, guid=plant_guid(gen_dir / "column_funcs.c", variables),
                    variables=variables, stop_time=36000.0, step_size=60.0, c_defines=defines,
                    n_states=nx, n_work=n_work,
                    sources=["column.c", "column_funcs.c"])
