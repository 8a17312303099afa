"""Interface and generated C of the induction-motor drive FMU (InductionMotorDrive, S3 §5; docs/sources.md D12)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List

from ..plants.motor import PARAMETER_NAMES, STATE_NAMES, MotorData, fmu_functions
from .fmu_builder import BUILD_DIR, FMUS_DIR, FmuSources
from .plant_codegen import PlantCode, plant_guid, write_plant_c
from .variables import FmuModel, Variable, integrator_variables

CASADI_PREFIX = "mot_"
MAX_LOAD = 100.0      # N·m, |tau_load| accepted (a guard: ~70x the breakdown torque)
STIFF_DT_MAX = 0.025  # s, largest RODAS3 step (the identification's sampling time)

PARAMETER_INFO = {    # unit, description (values: MotorData().parameters())
    "Rs": ("Ohm", "Stator resistance per phase (equivalent circuit derived from the nameplate)"),
    "Rr": ("Ohm", "Rotor resistance per phase, referred to the stator"),
    "Ls": ("H", "Stator self inductance Lls + Lm"),
    "Lr": ("H", "Rotor self inductance Llr + Lm, referred to the stator"),
    "Lm": ("H", "Magnetizing inductance"),
    "J": ("kg.m2", "Moment of inertia of rotor and load coupling"),
    "b": ("N.m.s/rad", "Viscous friction (2 % of rated power at rated speed)"),
    "tau_inv": ("s", "Time constant of the inverter's frequency response"),
    "V_n": ("V", "Rated phase voltage (rms), reached at f_n by the V/f law"),
    "f_n": ("Hz", "Rated frequency"),
    "boost": ("1", "V/f low-speed boost: phase voltage at 0 Hz as a share of V_n"),
    "pole_pairs": ("1", "Pole pairs"),
}


def motor_variables(data: MotorData) -> List[Variable]:
    V = Variable
    par = data.parameters()
    vs: List[Variable] = [V("time", "independent", "continuous", unit="s", description="Simulation time")]
    vs += [
        V("u", "input", "continuous", start=0.0, unit="V", min=0.0, max=10.0,
          description="Inverter command voltage, 0-10 V = 0-50 Hz; clamped to [0, 10]"),
        V("tau_load", "input", "continuous", start=0.0, unit="N.m", min=-MAX_LOAD, max=MAX_LOAD,
          description=f"Load torque on the shaft (rated 0.687 N.m); clamped to +-{MAX_LOAD:g}"),
        V("speed", "output", "continuous", unit="rpm", description="Shaft speed (tachometer)"),
        V("torque", "output", "continuous", unit="N.m", description="Electromagnetic torque"),
        V("current", "output", "continuous", unit="A", description="Stator current magnitude, rms per phase"),
        V("frequency", "output", "continuous", unit="Hz", description="Inverter output frequency"),
    ]
    positive = {"Rs", "Rr", "Ls", "Lr", "Lm", "J", "tau_inv", "V_n", "f_n", "pole_pairs"}
    for name in PARAMETER_NAMES:
        unit, desc = PARAMETER_INFO[name]
        vs.append(V(name, "parameter", "fixed", start=float(par[name]), unit=unit, description=desc,
                    min=1e-12 if name in positive else 0.0, max=1.0 if name == "boost" else None))
    vs += integrator_variables(default=2, explicit="1 explicit Euler, 2 classical RK4 (the default)",
                               dt=data.dt_internal, dt_min=1e-7, dt_max=1e-3, unit="s", stiff_dt=STIFF_DT_MAX)
    vs += [V(f"x[{i + 1}]", "local", "continuous", unit=u, description=d)
           for i, (u, d) in enumerate((("Wb", "Stator flux, d axis (frame of the supply)"),
                                       ("Wb", "Stator flux, q axis"), ("Wb", "Rotor flux, d axis"),
                                       ("Wb", "Rotor flux, q axis"), ("rad/s", "Shaft speed"),
                                       ("Hz", "Inverter frequency")))]
    return vs


def generate_c(out_dir: Path) -> PlantCode:
    """motor_funcs*.c/.h (standalone C, libm only) and the band layout of the Jacobian."""
    return write_plant_c(fmu_functions(), "motor_funcs", CASADI_PREFIX, out_dir)


def motor_fmu_model(data: MotorData, gen_dir: Path) -> FmuModel:
    code = generate_c(gen_dir)
    variables = motor_variables(data)
    nx = len(STATE_NAMES)
    return FmuModel(identifier=data.name, description=(
        "Squirrel-cage induction motor (dq model, equivalent circuit derived from the nameplate 380 V, "
        "50 Hz, 4 poles, 0.1 kW, 1390 rpm, Y) fed by a V/f frequency inverter; tachometer in rpm (S3 §5)"),
        guid=plant_guid(code.files, variables), variables=variables, stop_time=10.0, step_size=0.025,
        c_defines={"MOT_NX": str(nx), "MOT_NP": str(len(PARAMETER_NAMES)), **code.c_defines("MOT")},
        # work (motor.c): casadi scratch, the integrators' work, outputs
        n_states=nx + 1, n_work=code.casadi_w + code.ode_work + 4,
        sources=["motor.c", "motor_funcs.c", "motor_funcs_jac.c"])


def motor_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    data = MotorData()
    gen_dir = work_dir / data.name / "generated"
    return FmuSources(model=motor_fmu_model(data, gen_dir), model_files=[FMUS_DIR / "motor" / "motor.c"],
                      generated_dir=gen_dir)
