"""Induction-motor drive of the NARX paper (S3 §5; docs/sources.md D12) in CasADi: a squirrel-cage machine in
the standard dq (space-phasor) form, fed by a V/f frequency inverter, with a tachometer in rpm.

Nameplate ([S3]): 380 V, 50 Hz, 4 poles, 0.1 kW, 1390 rpm, Y. The paper gives nothing else, so
the per-phase equivalent circuit (R1, R2', Xl1 = Xl2', Xm; T-circuit, no iron-loss branch) is
*derived* (`derive_circuit`): with the catalogue values every such machine has — efficiency,
power factor and breakdown-torque ratio of small 4-pole induction motors (56 frame, 0.09–0.12 kW:
η ≈ 0.58, cos φ ≈ 0.68, T_b/T_n ≈ 2.2; ASSUMED, not in the source) — the circuit is the one that
delivers the rated torque P/ω (plus friction) at the rated slip with the rated current
I_n = P/(√3 V η cos φ) at the rated power factor, and the breakdown ratio: four conditions for
four unknowns (the efficiency then follows: no iron-loss branch, so copper and friction losses
carry all of 1 − η), solved by least squares in log parameters
(the nameplate approach of Lee, Frank, Sen et al., "Estimation of induction motor equivalent
circuit parameters from nameplate data", NAPS 2012). Mechanical losses are a viscous friction
taking 2 % of the rated power at rated speed, and the inertia is the motor plus its load
coupling, J = 0.01 kg·m² (docs/sources.md D12).

The paper's "2 N·m full load" (S3 §5.2, Fig. 16) is not this machine's: its rated torque is
0.687 N·m and its breakdown torque ≈ 1.5 N·m, so 2 N·m would stall it. The load test uses the
rated torque (`RATED_TORQUE`); 2 N·m is kept as the documented conflict.

Dynamics (SI units, time in s), reference frame rotating with the inverter's electrical angular
frequency ω_e = 2π f (the supply voltage is then a constant vector (v_s, 0)):

    dψ_s/dt = v_s − R_s i_s − j ω_e ψ_s
    dψ_r/dt =     − R_r i_r − j (ω_e − p ω_m) ψ_r          [ψ_s; ψ_r] = [L_s L_m; L_m L_r] [i_s; i_r]
    T_e = 3/2 · p · (ψ_sd i_sq − ψ_sq i_sd)                 (amplitude-invariant transform)
    J dω_m/dt = T_e − T_load − b ω_m
    τ_inv df/dt = f_cmd − f,   f_cmd = 5 Hz/V · u (0–10 V → 0–50 Hz)
    V/f law: V_ph = V_boost + (V_n − V_boost) f / f_n up to f_n, V_n above; v_s = √2 V_ph

States x = [ψ_sd, ψ_sq, ψ_rd, ψ_rq (Wb), ω_m (rad/s), f (Hz)]; inputs u = [u (V), T_load (N·m)].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Tuple

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from .rk4 import rk4_step

SQRT2 = math.sqrt(2.0)
SQRT3 = math.sqrt(3.0)
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
HZ_PER_VOLT = 5.0                 # inverter command scale: 0–10 V ↔ 0–50 Hz (docs/sources.md D12)
PAPER_LOAD_TORQUE = 2.0           # N·m, the paper's "full load" (inconsistent with the nameplate)


@dataclass(frozen=True)
class Nameplate:
    """The paper's nameplate and the catalogue values it lacks (ASSUMED ones marked)."""

    V_line: float = 380.0         # V, line-to-line, Y connection
    f_n: float = 50.0             # Hz
    poles: int = 4
    P_n: float = 100.0            # W, shaft power
    n_n: float = 1390.0           # rpm at rated load
    efficiency: float = 0.58      # ASSUMED: small 4-pole 56-frame motors, 0.55–0.62
    power_factor: float = 0.68    # ASSUMED: 0.65–0.72 at this size
    breakdown_ratio: float = 2.2  # ASSUMED: T_b / T_n, IEC design N small motors 2.0–2.5
    friction_fraction: float = 0.02   # ASSUMED: mechanical loss at rated speed, share of P_n

    @property
    def pole_pairs(self) -> int:
        return self.poles // 2

    @property
    def V_phase(self) -> float:
        return self.V_line / SQRT3

    @property
    def n_sync(self) -> float:
        return 60.0 * self.f_n / self.pole_pairs

    @property
    def slip_n(self) -> float:
        return (self.n_sync - self.n_n) / self.n_sync

    @property
    def omega_n(self) -> float:
        """Rated mechanical speed, rad/s."""
        return self.n_n / RPM_PER_RAD_S

    @property
    def T_n(self) -> float:
        """Rated shaft torque P/ω, N·m."""
        return self.P_n / self.omega_n

    @property
    def I_n(self) -> float:
        """Rated line (= phase, Y) current, A."""
        return self.P_n / (SQRT3 * self.V_line * self.efficiency * self.power_factor)

    @property
    def friction(self) -> float:
        """Viscous friction b (N·m·s/rad) taking friction_fraction of P_n at rated speed."""
        return self.friction_fraction * self.P_n / self.omega_n ** 2


@dataclass(frozen=True)
class Circuit:
    """Per-phase T equivalent circuit at the rated frequency, Ω (reactances at f_n)."""

    R1: float
    R2: float
    Xl: float          # leakage reactance of each side, Xl1 = Xl2'
    Xm: float


def _impedance(c: Circuit, s: np.ndarray, f_ratio: float = 1.0) -> Tuple[np.ndarray, np.ndarray]:
    """Input impedance and the rotor share of the current for slip s at f = f_ratio·f_n."""
    Zr = c.R2 / s + 1j * c.Xl * f_ratio
    Zm = 1j * c.Xm * f_ratio
    Zin = c.R1 + 1j * c.Xl * f_ratio + Zm * Zr / (Zm + Zr)
    return Zin, Zm / (Zm + Zr)


def steady_state(c: Circuit, plate: Nameplate, s, V_phase: float | None = None,
                 f: float | None = None) -> Dict[str, np.ndarray]:
    """Electromagnetic torque (N·m), stator current (A rms), power factor and speed (rpm) at slip s."""
    V = plate.V_phase if V_phase is None else V_phase
    fe = plate.f_n if f is None else f
    s = np.asarray(s, float)
    Zin, share = _impedance(c, s, fe / plate.f_n)
    I1 = V / Zin
    I2 = I1 * share
    omega_sync = 2 * math.pi * fe / plate.pole_pairs
    T = 3 * np.abs(I2) ** 2 * c.R2 / s / omega_sync
    return {"torque": T, "current": np.abs(I1), "power_factor": np.cos(np.angle(Zin)),
            "speed": (1 - s) * 60 * fe / plate.pole_pairs}


def breakdown(c: Circuit, plate: Nameplate) -> Tuple[float, float]:
    """Breakdown (pull-out) slip and torque at rated voltage and frequency."""
    s = np.geomspace(1e-3, 1.0, 4000)
    T = steady_state(c, plate, s)["torque"]
    k = int(np.argmax(T))
    return float(s[k]), float(T[k])


def derive_circuit(plate: Nameplate = Nameplate()) -> Circuit:
    """The equivalent circuit that meets the nameplate: rated torque (+ friction) at rated slip,
    rated current and power factor there, and the breakdown-torque ratio."""
    T_air = plate.T_n + plate.friction * plate.omega_n        # electromagnetic torque at rated load

    def circuit(logp: np.ndarray) -> Circuit:
        return Circuit(*np.exp(logp))

    def residuals(logp: np.ndarray) -> np.ndarray:
        c = circuit(logp)
        ss = steady_state(c, plate, plate.slip_n)
        return np.array([ss["torque"] / T_air - 1, ss["current"] / plate.I_n - 1,
                         ss["power_factor"] / plate.power_factor - 1,
                         breakdown(c, plate)[1] / (plate.breakdown_ratio * plate.T_n) - 1])

    Z = plate.V_phase / plate.I_n
    sol = least_squares(residuals, np.log([0.1 * Z, 0.1 * Z, 0.15 * Z, 1.0 * Z]), xtol=1e-15, ftol=1e-15,
                        gtol=1e-15)
    if not sol.success or np.max(np.abs(sol.fun)) > 1e-6:
        raise RuntimeError(f"no equivalent circuit meets the nameplate: residuals {sol.fun}")
    return circuit(sol.x)


@dataclass(frozen=True)
class MotorData:
    """Everything the dynamic model needs: circuit at f_n turned into inductances, mechanics,
    inverter."""

    name: str = "InductionMotorDrive"
    plate: Nameplate = field(default_factory=Nameplate)
    J: float = 0.01               # kg·m², motor + load coupling (docs/sources.md D12)
    tau_inv: float = 0.2          # s, inverter frequency response (docs/sources.md D12)
    boost_fraction: float = 0.05  # V/f low-speed boost, share of V_n at f = 0 (usual 2–8 %)
    dt_internal: float = 1e-4     # s, internal RK4 step (σ·Ls/Rs ≈ 1 ms; 1e-4 s is within 1e-9 rpm of 1e-5 s)

    @property
    def circuit(self) -> Circuit:
        return derive_circuit(self.plate)

    def parameters(self) -> Dict[str, float]:
        """Dynamic-model parameters in SI units (inductances from the reactances at f_n)."""
        c, p = self.circuit, self.plate
        w = 2 * math.pi * p.f_n
        Lm, Ll = c.Xm / w, c.Xl / w
        return {"Rs": c.R1, "Rr": c.R2, "Ls": Ll + Lm, "Lr": Ll + Lm, "Lm": Lm, "J": self.J,
                "b": p.friction, "tau_inv": self.tau_inv, "V_n": p.V_phase, "f_n": p.f_n,
                "boost": self.boost_fraction, "pole_pairs": float(p.pole_pairs)}


STATE_NAMES = ("psi_sd", "psi_sq", "psi_rd", "psi_rq", "omega_m", "f_inv")
INPUT_NAMES = ("u", "tau_load")
PARAMETER_NAMES = ("Rs", "Rr", "Ls", "Lr", "Lm", "J", "b", "tau_inv", "V_n", "f_n", "boost", "pole_pairs")


def vf_voltage(f, V_n, f_n, boost):
    """Phase voltage (V rms) of the V/f law with boost, for f ≥ 0 Hz; rated voltage above f_n."""
    return ca.if_else(f < f_n, V_n * (boost + (1 - boost) * f / f_n), V_n)


def _symbols():
    x = ca.SX.sym("x", len(STATE_NAMES))
    u = ca.SX.sym("u", len(INPUT_NAMES))
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    return x, u, p


def _model(x, u, p):
    """dx/dt and the outputs [speed rpm, torque N·m, stator current A rms, f Hz] (SX)."""
    P = dict(zip(PARAMETER_NAMES, [p[k] for k in range(len(PARAMETER_NAMES))]))
    psd, psq, prd, prq, wm, f = (x[k] for k in range(6))
    cmd = ca.fmin(ca.fmax(u[0], 0.0), 10.0) * HZ_PER_VOLT      # command clamped to 0–10 V
    vs = SQRT2 * vf_voltage(ca.fmax(f, 0.0), P["V_n"], P["f_n"], P["boost"])
    we = 2 * math.pi * f
    D = P["Ls"] * P["Lr"] - P["Lm"] ** 2
    isd, isq = (P["Lr"] * psd - P["Lm"] * prd) / D, (P["Lr"] * psq - P["Lm"] * prq) / D
    ird, irq = (P["Ls"] * prd - P["Lm"] * psd) / D, (P["Ls"] * prq - P["Lm"] * psq) / D
    wr = P["pole_pairs"] * wm
    Te = 1.5 * P["pole_pairs"] * (psd * isq - psq * isd)
    dx = ca.vertcat(vs - P["Rs"] * isd + we * psq,
                    -P["Rs"] * isq - we * psd,
                    -P["Rr"] * ird + (we - wr) * prq,
                    -P["Rr"] * irq - (we - wr) * prd,
                    (Te - u[1] - P["b"] * wm) / P["J"],
                    (cmd - f) / P["tau_inv"])
    y = ca.vertcat(wm * RPM_PER_RAD_S, Te, ca.sqrt(isd ** 2 + isq ** 2) / SQRT2, f)
    return dx, y


def casadi_functions() -> Dict[str, ca.Function]:
    """ode(x, u, p), outputs(x, u, p) and one classical RK4 step step_rk4(x, u, p, h)."""
    x, u, p = _symbols()
    h = ca.SX.sym("h")
    dx, y = _model(x, u, p)
    ode = ca.Function("ode", [x, u, p], [dx])
    return {"ode": ode, "outputs": ca.Function("outputs", [x, u, p], [y]),
            "step_rk4": ca.Function("step_rk4", [x, u, p, h], [rk4_step(ode, x, u, p, h)])}


def fmu_functions() -> Dict[str, ca.Function]:
    """What the FMU's C is generated from: ode(x, u, p), fjac(x, u, p) -> (dx, Jacobian of -dx)
    and outputs(x, u, p); the integrators are C over them (fmus/common/ode_solvers.c)."""
    x, u, p = _symbols()
    dx, y = _model(x, u, p)
    return {"ode": ca.Function("ode", [x, u, p], [dx]),
            "fjac": ca.Function("fjac", [x, u, p], [dx, ca.jacobian(-dx, x)]),
            "outputs": ca.Function("outputs", [x, u, p], [y])}


def simulate(data: MotorData, t_end: float, u, tau_load, x0=None, record_every: float = 1e-3,
             dt: float | None = None) -> Dict[str, np.ndarray]:
    """Reference simulation in Python (fixed-step RK4, inputs held over each recording interval):
    u (V) and tau_load (N·m) are constants or functions of time (s). Returns time and the
    outputs every `record_every` s, and the final state."""
    funcs = casadi_functions()
    h = data.dt_internal if dt is None else dt
    per_record = max(1, int(round(record_every / h)))
    block = funcs["step_rk4"].mapaccum("block", per_record, [0], [0])   # per_record steps per call
    outputs = funcs["outputs"]
    par = np.array([data.parameters()[n] for n in PARAMETER_NAMES])
    n = int(round(t_end / (h * per_record)))
    x = np.zeros(len(STATE_NAMES)) if x0 is None else np.asarray(x0, float)
    uf = u if callable(u) else (lambda t, v=u: v)
    lf = tau_load if callable(tau_load) else (lambda t, v=tau_load: v)
    rows = []
    for k in range(n + 1):
        t = k * h * per_record
        uk = np.array([uf(t), lf(t)])
        rows.append([t, *np.array(outputs(x, uk, par)).ravel()])
        if k < n:
            xs = block(x, np.tile(uk[:, None], per_record), np.tile(par[:, None], per_record), h)
            x = np.array(xs[:, -1]).ravel()
    a = np.array(rows)
    return {"time": a[:, 0], "speed": a[:, 1], "torque": a[:, 2], "current": a[:, 3], "f": a[:, 4], "x": x}


RATED_TORQUE = Nameplate().T_n           # N·m, the load of the load-step test (S3 §5.2 R5)
