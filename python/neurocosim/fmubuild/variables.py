"""The one description of an FMU's interface, from which both the modelDescription.xml (FMI 2 and
FMI 3) and the C variable table are generated, so they cannot disagree."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

# unit name -> (SI base-unit exponents, factor, offset); value_SI = factor·value + offset
UNITS: Dict[str, Tuple[Dict[str, int], float, float]] = {
    "s": ({"s": 1}, 1.0, 0.0),
    "h": ({"s": 1}, 3600.0, 0.0),
    "1/h": ({"s": -1}, 1.0 / 3600.0, 0.0),
    "lbmol/h": ({"mol": 1, "s": -1}, 453.59237 / 3600.0, 0.0),
    "lbmol": ({"mol": 1}, 453.59237, 0.0),
    "mol/mol": ({}, 1.0, 0.0),
    "1": ({}, 1.0, 0.0),
    "degF": ({"K": 1}, 5.0 / 9.0, 459.67 * 5.0 / 9.0),
    "ft": ({"m": 1}, 0.3048, 0.0),
    "ft2": ({"m": 2}, 0.3048 ** 2, 0.0),
    "BTU/lbmol": ({"kg": 1, "m": 2, "s": -2, "mol": -1}, 1055.05585262 / 453.59237, 0.0),
    "lb/ft3": ({"kg": 1, "m": -3}, 0.45359237 / 0.3048 ** 3, 0.0),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0, 0.0),
    "A": ({"A": 1}, 1.0, 0.0),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0, 0.0),
    "H": ({"kg": 1, "m": 2, "s": -2, "A": -2}, 1.0, 0.0),
    "Wb": ({"kg": 1, "m": 2, "s": -2, "A": -1}, 1.0, 0.0),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0, 0.0),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0, 0.0),
    "kg.m2": ({"kg": 1, "m": 2}, 1.0, 0.0),
    "rad/s": ({"rad": 1, "s": -1}, 1.0, 0.0),
    "rpm": ({"rad": 1, "s": -1}, 2.0 * math.pi / 60.0, 0.0),
    "Hz": ({"s": -1}, 1.0, 0.0),
    "V/rpm": ({"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1}, 60.0 / (2.0 * math.pi), 0.0),
    "rpm.s": ({"rad": 1}, 2.0 * math.pi / 60.0, 0.0),
    "rpm/s": ({"rad": 1, "s": -2}, 2.0 * math.pi / 60.0, 0.0),
    "rpm/s2": ({"rad": 1, "s": -3}, 2.0 * math.pi / 60.0, 0.0),
    "min": ({"s": 1}, 60.0, 0.0),
    "1/min": ({"s": -1}, 1.0 / 60.0, 0.0),
    "g/L": ({"kg": 1, "m": -3}, 1.0, 0.0),
    "g.s/L": ({"kg": 1, "m": -3, "s": 1}, 1.0, 0.0),
    "g/(L.s)": ({"kg": 1, "m": -3, "s": -1}, 1.0, 0.0),
    "g/(L.s2)": ({"kg": 1, "m": -3, "s": -2}, 1.0, 0.0),
    "L/(g.min)": ({"kg": -1, "m": 3, "s": -1}, 1.0 / 60.0, 0.0),
}


@dataclass(frozen=True)
class Variable:
    name: str
    causality: str                 # parameter | calculatedParameter | input | output | local | independent
    variability: str               # constant | fixed | tunable | discrete | continuous
    type: str = "Real"             # Real | Integer | Boolean
    start: Optional[float] = None  # None: no start attribute (initial="calculated")
    unit: Optional[str] = None
    description: str = ""
    min: Optional[float] = None
    max: Optional[float] = None

    @property
    def initial(self) -> Optional[str]:
        if self.causality in ("independent", "input") or self.variability == "constant":
            return None
        if self.causality == "parameter":
            return "exact"
        return "calculated" if self.start is None else "exact"


@dataclass
class FmuModel:
    """Everything needed to write the modelDescription and the C table of one FMU."""

    identifier: str
    description: str
    guid: str
    variables: List[Variable]
    stop_time: float
    step_size: float
    c_defines: Dict[str, str] = field(default_factory=dict)   # extra #defines for model_config.h
    n_states: int = 0
    n_work: int = 0
    sources: List[str] = field(default_factory=list)           # file names under sources/ to compile

    def __post_init__(self) -> None:
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.identifier}: duplicate variable names")
        if not self.variables or self.variables[0].causality != "independent":
            raise ValueError(f"{self.identifier}: value reference 0 must be the independent variable time")
        for v in self.variables:
            if v.unit is not None and v.unit not in UNITS:
                raise ValueError(f"{self.identifier}.{v.name}: unit {v.unit!r} has no definition")

    def vr(self, name: str) -> int:
        for k, v in enumerate(self.variables):
            if v.name == name:
                return k
        raise KeyError(name)

    @property
    def units_used(self) -> List[str]:
        return sorted({v.unit for v in self.variables if v.unit})


def c_number(value: Optional[float]) -> str:
    if value is None:
        return "0.0"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(float(value))


def c_variable_table(model: FmuModel) -> str:
    """model_vars.c: the VarInfo table of fmus/common/model.h."""
    ctype = {"Real": "T_REAL", "Integer": "T_INTEGER", "Boolean": "T_BOOLEAN"}
    caus = {"parameter": "C_PARAMETER", "calculatedParameter": "C_CALCULATED_PARAMETER",
            "input": "C_INPUT", "output": "C_OUTPUT", "local": "C_LOCAL", "independent": "C_INDEPENDENT"}
    var = {"constant": "V_CONSTANT", "fixed": "V_FIXED", "tunable": "V_TUNABLE",
           "discrete": "V_DISCRETE", "continuous": "V_CONTINUOUS"}
    rows = []
    for k, v in enumerate(model.variables):
        lo = -math.inf if v.min is None else v.min
        hi = math.inf if v.max is None else v.max
        rows.append(f'    /* {k:4d} */ {{"{v.name}", {ctype[v.type]}, {caus[v.causality]}, '
                    f'{var[v.variability]}, {c_number(v.start)}, {c_number(lo)}, {c_number(hi)}}},')
    return ("/* Generated by `neurocosim build` from the FMU's variable list; do not edit. */\n"
            "#include <math.h>\n#include \"model.h\"\n\n"
            "const VarInfo MODEL_VARS[MODEL_NVARS] = {\n" + "\n".join(rows) + "\n};\n")


def c_identifier(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_")


def c_model_config(model: FmuModel) -> str:
    """model_config.h: sizes, identifiers and the value reference of every scalar name."""
    lines = ["/* Generated by `neurocosim build`; do not edit. */",
             "#ifndef MODEL_CONFIG_H", "#define MODEL_CONFIG_H",
             f'#define MODEL_IDENTIFIER {model.identifier}',
             f'#define MODEL_IDENTIFIER_STRING "{model.identifier}"',
             f'#define MODEL_GUID "{model.guid}"',
             f"#define MODEL_NVARS {len(model.variables)}",
             f"#define MODEL_NSTATES {model.n_states}",
             f"#define MODEL_NWORK {model.n_work}"]
    for k, v in enumerate(model.variables):
        lines.append(f"#define VR_{c_identifier(v.name)} {k}")
    for key, value in model.c_defines.items():
        lines.append(f"#define {key} {value}")
    lines.append("#endif")
    return "\n".join(lines) + "\n"


STIFF_TOLERANCE = 1e-6      # default tolStiff of the motor and the chemostat


def integrator_variables(default: int, explicit: str, dt: float, dt_min: float, dt_max: float, unit: str,
                         stiff_dt: float, stiff_tol: float = STIFF_TOLERANCE) -> List[Variable]:
    """The plants' integrator parameters (fmus/common/ode_solvers.h): the method, the explicit
    methods' step and the stiff methods' tolerance and largest step."""
    return [
        Variable("integrator", "parameter", "fixed", type="Integer", start=float(default), min=1, max=4,
                 description=f"Internal method: {explicit}, 3 RODAS3 (linearly implicit, for stiff systems, "
                             "error-controlled steps up to dtMaxStiff), 4 ROS34PW2 (a Rosenbrock-W method like "
                             "3, keeping its Jacobian and LU over steps)"),
        Variable("dtInternal", "parameter", "fixed", start=dt, unit=unit, min=dt_min, max=dt_max,
                 description="Internal step of the explicit methods (integrator 1, 2): each communication step "
                             "is split into equal substeps no longer than this"),
        Variable("tolStiff", "parameter", "fixed", start=stiff_tol, unit="1", min=1e-12, max=1.0,
                 description="RODAS3, ROS34PW2 (integrator 3, 4): error allowed per internal step, in units of each state's "
                             "scale (see the FMU's documentation)"),
        Variable("dtMaxStiff", "parameter", "fixed", start=stiff_dt, unit=unit, min=dt_min, max=1e6 * stiff_dt,
                 description="RODAS3, ROS34PW2 (integrator 3, 4): largest internal step"),
    ]
