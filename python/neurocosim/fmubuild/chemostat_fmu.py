"""Interface and generated C of the Chemostat plant FMU (S2 chemostat example; docs/sources.md D13)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List

from ..plants.chemostat import PARAMETER_NAMES, STATE_NAMES, ChemostatData, fmu_functions, steady_state
from .fmu_builder import BUILD_DIR, FMUS_DIR, FmuSources
from .plant_codegen import PlantCode, plant_guid, write_plant_c
from .variables import FmuModel, Variable, integrator_variables

CASADI_PREFIX = "chem_"
D_MAX = 10.0          # 1/min accepted (a guard: 20x the washout rate)
SF_MAX = 1000.0       # g/L accepted
STIFF_DT_MAX = 1.0    # min, largest RODAS3 step

PARAMETER_INFO = {
    "mu_max": ("1/min", "Maximum specific growth rate (Monod)"),
    "K_s": ("g/L", "Monod saturation constant"),
    "Y_xs": ("1", "Biomass yield on substrate, g/g"),
    "Y_px": ("1", "Product yield on biomass, g/g (growth-associated)"),
}


def chemostat_variables(data: ChemostatData) -> List[Variable]:
    V = Variable
    x0, s0, p0 = steady_state(data, data.D, data.S_feed)
    vs: List[Variable] = [V("time", "independent", "continuous", unit="s", description="Simulation time")]
    vs += [
        V("D", "input", "continuous", start=data.D, unit="1/min", min=0.0, max=D_MAX,
          description=f"Dilution rate (washout from {data.washout_D:.4f} 1/min at the nominal feed); clamped to [0, {D_MAX:g}]"),
        V("S_feed", "input", "continuous", start=data.S_feed, unit="g/L", min=0.0, max=SF_MAX,
          description=f"Substrate concentration of the feed; clamped to [0, {SF_MAX:g}]"),
        V("S", "output", "continuous", unit="g/L", description="Substrate concentration (the controlled variable)"),
        V("X", "output", "continuous", unit="g/L", description="Biomass concentration"),
        V("P", "output", "continuous", unit="g/L", description="Product concentration"),
        V("mu", "local", "continuous", unit="1/min", description="Specific growth rate mu(S)"),
        V("washedOut", "output", "discrete", type="Boolean",
          description="True while the biomass is below 1e-6 g/L (the culture is lost)"),
    ]
    par = data.parameters()
    for name in PARAMETER_NAMES:
        unit, desc = PARAMETER_INFO[name]
        vs.append(V(name, "parameter", "fixed", start=float(par[name]), unit=unit, min=1e-12, description=desc))
    vs += [
        V("initSteady", "parameter", "fixed", type="Boolean", start=1.0,
          description="Start from the steady state of the start inputs (growing, else washout); else from *_start"),
        V("X_start", "parameter", "fixed", start=x0, unit="g/L", min=0.0, description="Initial biomass (initSteady = false)"),
        V("S_start", "parameter", "fixed", start=s0, unit="g/L", min=0.0, description="Initial substrate (initSteady = false)"),
        V("P_start", "parameter", "fixed", start=p0, unit="g/L", min=0.0, description="Initial product (initSteady = false)"),
    ]
    vs += integrator_variables(default=2, explicit="1 explicit Euler, 2 classical RK4 (the default)",
                               dt=data.dt_internal, dt_min=1e-6, dt_max=1.0, unit="min", stiff_dt=STIFF_DT_MAX)
    return vs


def generate_c(out_dir: Path) -> PlantCode:
    """chemostat_funcs*.c/.h (standalone C, libm only) and the band layout of the Jacobian."""
    return write_plant_c(fmu_functions(), "chemostat_funcs", CASADI_PREFIX, out_dir)


def chemostat_fmu_model(data: ChemostatData, gen_dir: Path) -> FmuModel:
    code = generate_c(gen_dir)
    variables = chemostat_variables(data)
    nx = len(STATE_NAMES)
    return FmuModel(identifier=data.name, description=(
        "Chemostat: Monod growth with substrate and growth-associated product balances (docs/sources.md D13 "
        "defaults), dilution rate and feed substrate in, S, X, P out; time in the FMU in s, in the model in min"),
        guid=plant_guid(code.files, variables), variables=variables, stop_time=6000.0, step_size=6.0,
        c_defines={"CHEM_NX": str(nx), "CHEM_NP": str(len(PARAMETER_NAMES)), **code.c_defines("CHEM")},
        # work (chemostat.c): casadi scratch, the integrators' work, outputs
        n_states=nx + 1, n_work=code.casadi_w + code.ode_work + 4,
        sources=["chemostat.c", "chemostat_funcs.c", "chemostat_funcs_jac.c"])


def chemostat_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    data = ChemostatData()
    gen_dir = work_dir / data.name / "generated"
    return FmuSources(model=chemostat_fmu_model(data, gen_dir),
                      model_files=[FMUS_DIR / "chemostat" / "chemostat.c"], generated_dir=gen_dir)
