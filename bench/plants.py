"""Wall-time benchmark of the column plant FMUs (LabColumn, HighPurityColumn; FMI 2 and 3):
throughput of the explicit methods, and cost and accuracy of every internal method on
trajectories.

Run from the repository root:   python bench/plants.py        (options: --help)

Part 1, throughput (--part throughput). For every column FMU found in fmus/dist/fmi2/ and
fmus/dist/fmi3/ it times the plain master loop

    set the 5 inputs -> doStep(t, h) -> get 4 outputs (xD, xB, D, B)

from two hosts, measured side by side (their timed blocks interleaved, same configuration):

* fmpy:  a Python loop over fmpy's FMU2Slave / FMU3Slave (setReal/setFloat64, doStep,
         getReal/getFloat64), i.e. what a Python master pays per communication step;
* C:     bench/chost.c, compiled here with gcc -O2 into a temporary folder against the FMI headers
         shipped with fmpy, dlopen()ing the .so extracted from the FMU (no Python in the loop).

for explicit Euler (integrator = 1) and RK4 (integrator = 2) at the default internal step
dtInternal, with communication steps h = 1, 60 and 600 s. The inputs are the nominal ones (the
FMU starts and stays at its steady state: the work per internal step does not depend on the state).
Every measurement is a block of communication steps calibrated to take about --target seconds
(after a warm-up), repeated --repeats times, the blocks of the two hosts alternating so that both
see the same machine load, and the whole set of configurations is run --passes times; the table
shows the best block (median/best - 1 is shown as spread).

Part 2, methods (--part methods). Every internal method -- Euler and RK4 at the default
dtInternal, RODAS3 (integrator = 3) and ROS34PW2 (integrator = 4) at the tolerances --tols -- on
  * the closed-loop trajectory: the inputs F, z, L, V, eta the column received in the Table 6.1
    (LabColumn) / Table 6.3 (HighPurityColumn) closed loop with PI_FF (our master over the SSP of
    `neurocosim make-ssps`, default plant), replayed into the plant;
  * the open-loop step tests of the fidelity study: +/- 10 % (lab) / 1 % (high purity) steps of
    L, V, F, z from the nominal steady state, 6 h / 40 h;
all with 60-s communication steps, against a reference run of RK4 at dtInternal/4 (the docs/sources.md D2
accuracy check). bench/replay.c (compiled here like chost.c) replays the input table in C and
times the stepping loop (wall and the process's CPU time); the methods' runs alternate over
--rounds rounds and the best is shown: CPU and wall time per simulated hour, the ratio to Euler's
(--clock, default the CPU time: a loaded shared machine stretches long runs' wall time more than
short ones'), max |xD - ref| and |xB - ref| over the communication points, and
whether that is no larger than Euler's in every run of the group.
Nothing is asserted: this only prints.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

REPO = Path(__file__).resolve().parents[1]
BENCH = Path(__file__).resolve().parent
COLUMNS = ("LabColumn", "HighPurityColumn")
INPUTS = ("F", "z", "L", "V", "eta")
OUTPUTS = ("xD", "xB", "D", "B")
COMM_STEPS = (1.0, 60.0, 600.0)
METHODS = ((1, "Euler"), (2, "RK4"))
RATIO_STEPS = (60.0, 600.0)   # communication steps shown in the high-purity/lab comparison


@dataclass
class Fmu:
    name: str
    fmi: int
    path: Path
    unzip: Path
    md: object
    vr: Dict[str, int]
    start: Dict[str, float]
    n_states: int
    n_stages: int

    @property
    def so(self) -> Path:
        # FMI 2: binaries/linux64/, FMI 3: binaries/x86_64-linux/
        platform = "linux64" if self.fmi == 2 else "x86_64-linux"
        return self.unzip / "binaries" / platform / f"{self.md.coSimulation.modelIdentifier}.so"

    @property
    def dt_default(self) -> float:
        return self.start["dtInternal"]


@dataclass
class Result:
    per_step: List[float] = field(default_factory=list)  # wall time per communication step, s,
                                                          # one value per timed block
    sim_hours: List[float] = field(default_factory=list)  # simulated hours of each block
    final: Optional[List[float]] = None                  # outputs after the last step

    def add(self, seconds: float, steps: int, h: float) -> None:
        self.per_step.append(seconds / steps)
        self.sim_hours.append(steps * h / 3600.0)

    @property
    def best(self) -> float:
        """Best (smallest) wall time per communication step."""
        return min(self.per_step)

    @property
    def median(self) -> float:
        return statistics.median(self.per_step)


def load_fmu(path: Path, fmi: int, tmp: Path) -> Fmu:
    md = read_model_description(str(path))
    unzip = Path(extract(str(path), unzipdir=str(tmp / f"fmi{fmi}_{path.stem}")))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    start = {v.name: float(v.start) for v in md.modelVariables
             if v.start is not None and v.type in ("Real", "Float64", "Integer", "Int32")}
    n = int(start["N"])
    # states (docs/column-model.md): x[1..N+1] and M[2..N], i.e. one x_start/M_start each
    n_states = sum(1 for v in md.modelVariables if v.name.startswith(("x_start[", "M_start[")))
    return Fmu(path.stem, fmi, path, unzip, md, vr, start, n_states, n)


def substeps(h: float, dt: float) -> int:
    """Substeps per communication step, as the FMU computes them (docs/column-model.md)."""
    return max(1, math.ceil(h / dt - 1e-9))


# ---- host 1: fmpy Python loop ------------------------------------------------------------------

class FmpyHost:
    """The master loop in Python over fmpy's FMU2Slave / FMU3Slave."""

    def __init__(self, fmu: Fmu, integrator: int, dt: float, h: float):
        cls = FMU2Slave if fmu.fmi == 2 else FMU3Slave
        self.slave = slave = cls(guid=fmu.md.guid, unzipDirectory=str(fmu.unzip),
                                 modelIdentifier=fmu.md.coSimulation.modelIdentifier,
                                 instanceName="bench")
        self.vin = [fmu.vr[n] for n in INPUTS]
        self.uin = [fmu.start[n] for n in INPUTS]
        self.vout = [fmu.vr[n] for n in OUTPUTS]
        self.h, self.t, self.y = h, 0.0, None
        # FMU2Slave/FMU3Slave only load the library: instantiate, set the parameters and
        # initialize by hand (what fmpy.simulate_fmu does internally)
        slave.instantiate()
        if fmu.fmi == 2:
            slave.setInteger([fmu.vr["integrator"]], [integrator])
            slave.setReal([fmu.vr["dtInternal"]], [dt])
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.setReal(self.vin, self.uin)
            slave.exitInitializationMode()
            self.set_in, self.get_out = slave.setReal, slave.getReal
        else:
            slave.setInt32([fmu.vr["integrator"]], [integrator])
            slave.setFloat64([fmu.vr["dtInternal"]], [dt])
            slave.enterInitializationMode(startTime=0.0)
            slave.setFloat64(self.vin, self.uin)
            slave.exitInitializationMode()
            self.set_in, self.get_out = slave.setFloat64, slave.getFloat64

    def block(self, n: int) -> float:
        set_in, do_step, get_out = self.set_in, self.slave.doStep, self.get_out
        vin, uin, vout, h = self.vin, self.uin, self.vout, self.h
        t, y = self.t, None
        t0 = time.perf_counter()
        for _ in range(n):
            set_in(vin, uin)
            do_step(t, h)
            y = get_out(vout)
            t += h
        el = time.perf_counter() - t0
        self.t, self.y = t, y
        return el

    def final(self) -> Optional[List[float]]:
        return self.y

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


# ---- host 2: direct C host ---------------------------------------------------------------------

def compile_chost(tmp: Path) -> Path:
    headers = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    exe = tmp / "chost"
    cmd = ["gcc", "-O2", "-std=c99", "-I", headers, str(BENCH / "chost.c"), "-o", str(exe), "-ldl"]
    subprocess.run(cmd, check=True)
    return exe


class CHost:
    """bench/chost.c in a child process, driven over a pipe (one block per request)."""

    def __init__(self, exe: Path, fmu: Fmu, integrator: int, dt: float, h: float):
        resource = (fmu.unzip / "resources").as_uri() if fmu.fmi == 2 else \
            str(fmu.unzip / "resources") + os.sep
        args = [str(exe), str(fmu.fmi), str(fmu.so), fmu.md.guid, resource,
                str(fmu.vr["integrator"]), str(integrator), str(fmu.vr["dtInternal"]), repr(dt),
                repr(h), str(len(INPUTS))]
        args += [str(fmu.vr[n]) for n in INPUTS] + [repr(fmu.start[n]) for n in INPUTS]
        args += [str(len(OUTPUTS))] + [str(fmu.vr[n]) for n in OUTPUTS]
        self.what = f"C host for {fmu.name} FMI {fmu.fmi}"
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, bufsize=1)
        self._expect("ready")

    def _expect(self, key: str) -> List[str]:
        line = self.proc.stdout.readline()
        if not line.startswith(key):
            self.proc.wait()
            raise RuntimeError(f"{self.what} failed (exit {self.proc.returncode}, see stderr)")
        return line.split()[1:]

    def _ask(self, command: str, key: str) -> List[str]:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return self._expect(key)

    def block(self, n: int) -> float:
        return float(self._ask(f"block {n}", "time")[0])

    def final(self) -> List[float]:
        return [float(v) for v in self._ask("final", "final")]

    def close(self) -> None:
        self.proc.stdin.write("quit\n")
        self.proc.stdin.close()
        self.proc.wait()
        self.proc.stdout.close()


def calibrate(host, target: float) -> int:
    """Number of communication steps for a block of about target seconds (also warms up)."""
    n = 1
    el = host.block(n)
    while el < 0.2 * target:
        n *= 2
        el = host.block(n)
    return max(1, round(n * target / el))


def measure_side_by_side(hosts: List, results: List[Result], h: float, target: float,
                         repeats: int) -> None:
    """Interleave the timed blocks of the hosts (a, b, a, b, ...) so that both see the same
    machine load; the best block of each host is then a fair comparison."""
    steps = [calibrate(host, target) for host in hosts]
    for _ in range(repeats):
        for host, res, n in zip(hosts, results, steps):
            res.add(host.block(n), n, h)
    for host, res in zip(hosts, results):
        res.final = host.final()
        host.close()


# ---- report ------------------------------------------------------------------------------------

def us_per_hour(res: Result, h: float) -> float:
    return res.best / (h / 3600.0) * 1e6


def ns_per_internal_step(res: Result, h: float, dt: float) -> float:
    return res.best / substeps(h, dt) * 1e9


def spread(res: Result) -> float:
    return res.median / res.best - 1.0


def fmt_hours(x: float) -> str:
    return f"{x:,.0f}" if x >= 10 else f"{x:.2g}"


def fmt_table(header: List[str], rows: List[List[str]]) -> str:
    widths = [max(len(header[i]), *(len(r[i]) for r in rows)) for i in range(len(header))]
    line = "  ".join(h.rjust(w) for h, w in zip(header, widths))
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join([line, sep, *body])


def throughput(fmus: List[Fmu], exe: Path, opt, versions: List[int]) -> None:
    """Part 1: the explicit methods at the steady state, fmpy and C side by side."""
    configs = [(fmu, integ, method, h) for fmu in fmus for integ, method in METHODS
               for h in COMM_STEPS]
    results: Dict[Tuple, Tuple[Result, Result]] = {
        (fmu.fmi, fmu.name, integ, h): (Result(), Result()) for fmu, integ, _, h in configs}
    # several passes over all configurations: load from other processes that lasts longer
    # than one configuration's blocks does not spoil its best value
    for _ in range(opt.passes):
        for fmu, integ, method, h in configs:
            r_py, r_c = results[(fmu.fmi, fmu.name, integ, h)]
            dt = fmu.dt_default
            measure_side_by_side([FmpyHost(fmu, integ, dt, h), CHost(exe, fmu, integ, dt, h)],
                                 [r_py, r_c], h, opt.target, opt.repeats)
            if any(abs(a - b) > 1e-8 * (1 + abs(b)) for a, b in zip(r_py.final, r_c.final)):
                print(f"WARNING {fmu.name} FMI {fmu.fmi} {method} h={h:g}: the hosts end in "
                      f"different outputs {r_py.final} vs {r_c.final}")
    rows = []
    for fmu, integ, method, h in configs:
        r_py, r_c = results[(fmu.fmi, fmu.name, integ, h)]
        dt = fmu.dt_default
        n_sub = substeps(h, dt)
        rows.append([
            f"{fmu.fmi}", fmu.name, str(fmu.n_states), method, f"{dt:g}", f"{h:g}",
            str(n_sub), f"{n_sub * 3600.0 / h:.0f}",
            f"{us_per_hour(r_py, h):,.0f}", f"{us_per_hour(r_c, h):,.0f}",
            f"{r_py.best / r_c.best:.2f}",
            f"{ns_per_internal_step(r_py, h, dt):,.0f}",
            f"{ns_per_internal_step(r_c, h, dt):,.0f}",
            fmt_hours(sum(r_py.sim_hours)), fmt_hours(sum(r_c.sim_hours)),
            f"{100 * spread(r_py):.0f}/{100 * spread(r_c):.0f}",
        ])
    print("Wall time of the loop set inputs -> doStep(h) -> get outputs, per simulated hour "
          "and per internal step")
    print(fmt_table(
        ["FMI", "FMU", "states", "method", "dt", "h", "sub", "steps/h",
         "us/h fmpy", "us/h C", "fmpy/C", "ns/step fmpy", "ns/step C",
         "sim-h fmpy", "sim-h C", "spread %"], rows))
    print("  dt = dtInternal [s] (default); h = communication step [s]; sub = internal substeps "
          "per doStep;\n"
          "  steps/h = internal steps per simulated hour; us/h = microseconds of wall time per "
          "simulated hour (best block);\n"
          "  ns/step = the same per internal step (whole loop, incl. set/doStep/get and the "
          "output evaluation per doStep);\n"
          "  sim-h = simulated hours in all timed blocks together; spread = median/best - 1 of "
          "the blocks (fmpy/C).")

    # high purity vs lab
    by = {(f.fmi, f.name): f for f in fmus}
    rows2 = []
    for v in versions:
        lab, hp = by.get((v, "LabColumn")), by.get((v, "HighPurityColumn"))
        if not (lab and hp):
            continue
        for integ, method in METHODS:
            for h in RATIO_STEPS:
                for host, k in (("fmpy", 0), ("C", 1)):
                    rl = results[(v, lab.name, integ, h)][k]
                    rh = results[(v, hp.name, integ, h)][k]
                    per_step = ns_per_internal_step(rh, h, hp.dt_default) / \
                        ns_per_internal_step(rl, h, lab.dt_default)
                    per_hour = us_per_hour(rh, h) / us_per_hour(rl, h)
                    expo = math.log(per_step) / math.log(hp.n_states / lab.n_states)
                    rows2.append([f"{v}", method, f"{h:g}", host,
                                  f"{lab.n_states} -> {hp.n_states}",
                                  f"{hp.n_states / lab.n_states:.2f}", f"{per_step:.2f}",
                                  f"{expo:.2f}", f"{lab.dt_default:g} -> {hp.dt_default:g}",
                                  f"{per_hour:.2f}"])
    if rows2:
        print("\nHighPurityColumn / LabColumn (7 -> 45 stages, same FMI version, method, "
              "communication step h and host)")
        print(fmt_table(["FMI", "method", "h", "host", "states", "states ratio",
                         "per int.step", "exponent", "dt [s]", "per sim-h"], rows2))
        print("  exponent = log(per-step ratio) / log(states ratio): 1 = cost linear in the "
              "number of states;\n  per sim-h includes the larger default internal step of "
              "the high-purity column (half as many steps per hour).")


# ---- part 2: every method on trajectories ---------------------------------------------------

REPLAY_OUTPUTS = ("xD", "xB")
STEP_INPUTS = ("L", "V", "F", "z")
CLOSED_LOOP = {"LabColumn": "6.1", "HighPurityColumn": "6.3"}   # the closed-loop test of each column
COMM = 60.0                                                     # s, the experiments' communication step
STIFF_METHODS = ((3, "RODAS3"), (4, "ROS34PW2"))                # integrator values of the stiff methods


@dataclass
class Method:
    label: str
    params: Dict[str, float]           # start values set before initialization

    def args(self, fmu: Fmu) -> List[str]:
        out = [str(len(self.params))]
        for name, value in self.params.items():
            out += [str(fmu.vr[name]), "i" if name == "integrator" else "r", repr(float(value))]
        return out


def compile_replay(tmp: Path) -> Path:
    headers = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    exe = tmp / "replay"
    subprocess.run(["gcc", "-O2", "-std=c99", "-I", headers, str(BENCH / "replay.c"), "-o", str(exe), "-ldl"],
                   check=True)
    return exe


def replay(exe: Path, fmu: Fmu, method: Method, inputs: np.ndarray, tmp: Path) -> Tuple[np.ndarray, float, float]:
    """The outputs at every communication point and the wall and CPU time of the stepping loop (s)."""
    src, dst = tmp / "in.bin", tmp / "out.bin"
    np.ascontiguousarray(inputs, dtype=np.float64).tofile(src)
    resource = (fmu.unzip / "resources").as_uri() if fmu.fmi == 2 else str(fmu.unzip / "resources") + os.sep
    args = [str(exe), str(fmu.fmi), str(fmu.so), fmu.md.guid, resource, repr(COMM), "1", str(src), str(dst),
            *method.args(fmu), str(len(INPUTS)), *[str(fmu.vr[n]) for n in INPUTS],
            str(len(REPLAY_OUTPUTS)), *[str(fmu.vr[n]) for n in REPLAY_OUTPUTS]]
    proc = subprocess.run(args, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{fmu.name} {method.label}: {proc.stderr.strip()[-500:]}")
    words = proc.stdout.split()
    return np.fromfile(dst).reshape(len(inputs), len(REPLAY_OUTPUTS)), float(words[1]), float(words[4])


def closed_loop_inputs(column: str, dist: Path, tmp: Path, controller: str = "PI_FF") -> np.ndarray:
    """The inputs the column received in its closed-loop test, one row per communication point."""
    from neurocosim.experiments.columns import closed_loop_ssp, open_loop_ssp
    from neurocosim.master.from_ssp import simulate_ssp
    from neurocosim.ssp import save_ssp

    table = CLOSED_LOOP[column]
    open_loop_ssp.DIST_DIR = dist        # the SSP's components read their interfaces from there
    sd = closed_loop_ssp.closed_loop_system(table, controller)
    names = ("Schedule", "Disturbances", closed_loop_ssp.controller_fmu(controller, column), column, "Instruments")
    path = save_ssp(sd, tmp / f"{sd.name}.ssp", resources={f"resources/{n}.fmu": str(dist / "fmi2" / f"{n}.fmu")
                                                            for n in names})
    rec = simulate_ssp(str(path), step_size=COMM, output=[f"column.{n}" for n in INPUTS])
    return np.stack([rec[f"column.{n}"] for n in INPUTS], axis=1)


def step_test_inputs(fmu: Fmu) -> Dict[str, np.ndarray]:
    """The fidelity study's open-loop step tests (experiments/columns/open_loop.py): from the nominal
    steady state (row 0 initializes), the step applied from the first communication step on."""
    from neurocosim.experiments.columns.open_loop import FIT_HORIZON_H
    from neurocosim.plants.column import COLUMNS

    col = COLUMNS[fmu.name]
    u0 = np.array([fmu.start[n] for n in INPUTS])
    n = int(round(FIT_HORIZON_H[fmu.name] * 3600.0 / COMM))
    tests = {}
    for name in STEP_INPUTS:
        for sign in (1, -1):
            u = np.tile(u0, (n + 1, 1))
            u[:, INPUTS.index(name)] *= 1 + sign * col.step_fraction
            u[0] = u0
            tests[f"{name}{'+' if sign > 0 else '-'}"] = u
    return tests


def methods_part(fmus: List[Fmu], opt, tmp: Path) -> None:
    """Part 2: cost and accuracy of every method against RK4 at dtInternal/4."""
    exe = compile_replay(tmp)
    rows, verdicts, misses = [], [], []
    for fmu in fmus:
        dt = fmu.dt_default
        reference = Method("RK4 dt/4", {"integrator": 2, "dtInternal": dt / 4})
        methods = [Method("Euler", {"integrator": 1}), Method("RK4", {"integrator": 2})] + \
            [Method(f"{name} tol {t:g}", {"integrator": k, "tolStiff": t})
             for k, name in STIFF_METHODS for t in opt.tols]
        groups = {f"closed loop (Table {CLOSED_LOOP[fmu.name]})":
                  {"closed loop": closed_loop_inputs(fmu.name, opt.dist, tmp)},
                  "step tests (L, V, F, z +/-)": step_test_inputs(fmu)}
        for group, runs in groups.items():
            hours = sum((len(u) - 1) * COMM / 3600.0 for u in runs.values())
            wall = {m.label: 0.0 for m in methods}
            cpu = {m.label: 0.0 for m in methods}
            err = {m.label: np.zeros(2) for m in methods}
            within = {m.label: True for m in methods}
            for run_name, inputs in runs.items():
                ref = replay(exe, fmu, reference, inputs, tmp)[0]
                best: Dict[str, float] = {}
                best_cpu: Dict[str, float] = {}
                errs: Dict[str, np.ndarray] = {}
                for _ in range(opt.rounds):           # the methods alternate: same machine load
                    for m in methods:
                        y, seconds, cpu_s = replay(exe, fmu, m, inputs, tmp)
                        best[m.label] = min(best.get(m.label, math.inf), seconds)
                        best_cpu[m.label] = min(best_cpu.get(m.label, math.inf), cpu_s)
                        errs[m.label] = np.max(np.abs(y - ref), axis=0)
                for m in methods:
                    wall[m.label] += best[m.label]
                    cpu[m.label] += best_cpu[m.label]
                    err[m.label] = np.maximum(err[m.label], errs[m.label])
                    within[m.label] &= bool(np.all(errs[m.label] <= errs["Euler"]))
                    if not np.all(errs[m.label] <= errs["Euler"]):
                        misses.append((fmu.name, run_name, m.label, errs[m.label], errs["Euler"]))
            for m in methods:
                timed = cpu if opt.clock == "cpu" else wall
                ratio = timed["Euler"] / timed[m.label]
                rows.append([fmu.name, group, m.label, f"{cpu[m.label] / hours * 1e6:,.0f}",
                             f"{wall[m.label] / hours * 1e6:,.0f}", f"{ratio:.2f}",
                             f"{err[m.label][0]:.2e}", f"{err[m.label][1]:.2e}",
                             "yes" if within[m.label] else "no", fmt_hours(hours)])
                if m.label.split()[0] in dict(STIFF_METHODS).values():
                    goal = 10.0 if fmu.name == "HighPurityColumn" else 5.0
                    verdicts.append((fmu.name, group, m.label, ratio, within[m.label], goal))
    print("\nEvery internal method on trajectories (C host bench/replay.c, FMI "
          f"{'/'.join(str(v) for v in sorted({f.fmi for f in fmus}))}, communication step {COMM:g} s; "
          f"best of {opt.rounds} alternating runs)")
    print(fmt_table(["FMU", "trajectory", "method", "CPU us per sim-h", "wall us per sim-h",
                     f"x cheaper than Euler ({opt.clock})",
                     "max|dxD|", "max|dxB|", "<= Euler in every run", "sim-h"], rows))
    print("  reference: RK4 at dtInternal/4; max|dx| = max over the communication points of |x - x_ref| "
          "(mole fraction),\n  over all runs of the group; us per sim-h = CPU / wall time of the stepping "
          "loop per simulated hour\n  (CPU: the process's own time, which a busy shared machine does not "
          "stretch; on an idle one both agree).")
    if misses:
        print("\nRuns in which a method is less accurate than Euler (max |dxD|, |dxB| against Euler's):")
        for name, run_name, label, e, e_euler in misses:
            print(f"  {name:16s} {run_name:12s} {label:18s} {e[0]:.2e} {e[1]:.2e}  (Euler {e_euler[0]:.2e} {e_euler[1]:.2e})")
    print("\nGoal of issue 16: a stiff method at Euler's accuracy (every run) >= 10x cheaper (HighPurityColumn), "
          ">= 5x (LabColumn)")
    for name, group, label, ratio, ok, goal in verdicts:
        met = ok and ratio >= goal
        print(f"  {name:16s} {group:28s} {label:18s} x{ratio:5.2f}  "
              f"{'at Euler accuracy' if ok else 'LESS accurate than Euler'}: {'met' if met else 'NOT met'}")


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dist", type=Path, default=REPO / "fmus" / "dist",
                    help="folder with fmi2/ and fmi3/ (default: fmus/dist)")
    ap.add_argument("--part", choices=("throughput", "methods", "all"), default="all",
                    help="throughput of the explicit methods, every method on trajectories, or both (default)")
    ap.add_argument("--target", type=float, default=0.04,
                    help="throughput: wall time of one timed block in s (default 0.04)")
    ap.add_argument("--repeats", type=int, default=8,
                    help="throughput: timed blocks per host, configuration and pass (default 8)")
    ap.add_argument("--passes", type=int, default=3,
                    help="throughput: passes over all configurations (default 3)")
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-5, 1e-6, 1e-7],
                    help="methods: tolerances tolStiff of RODAS3 and ROS34PW2 (default 1e-5 1e-6 1e-7)")
    ap.add_argument("--rounds", type=int, default=3, help="methods: alternating timed runs (default 3)")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="methods: the time the ratios to Euler use (default cpu: the process's CPU time)")
    ap.add_argument("--only", action="append", choices=COLUMNS, help="column(s) to run")
    ap.add_argument("--fmi", action="append", type=int, choices=(2, 3),
                    help="FMI version(s) (default: throughput both, methods 2)")
    opt = ap.parse_args(argv)

    t_start = time.perf_counter()
    names = opt.only or list(COLUMNS)
    versions = opt.fmi or [2, 3]
    tmp = Path(tempfile.mkdtemp(prefix="ncs_bench_"))
    try:
        fmus: List[Fmu] = []
        missing = []
        for v in versions:
            for name in names:
                p = opt.dist / f"fmi{v}" / f"{name}.fmu"
                if p.is_file():
                    fmus.append(load_fmu(p, v, tmp))
                else:
                    missing.append(str(p))
        if missing:
            print("not found (skipped): " + ", ".join(missing))
        if not fmus:
            print("no FMU to benchmark; build them with `neurocosim build`")
            return 1
        print(f"python {sys.version.split()[0]}, fmpy {fmpy.__version__}, {os.cpu_count()} CPU(s)\n")
        if opt.part in ("throughput", "all"):
            print(f"Part 1: best of {opt.passes} x {opt.repeats} blocks of ~{opt.target:g} s per host and "
                  "configuration\n")
            throughput(fmus, compile_chost(tmp), opt, versions)
        if opt.part in ("methods", "all"):
            methods_part([f for f in fmus if f.fmi in (opt.fmi or [2])], opt, tmp)
        print(f"\n(total {time.perf_counter() - t_start:.0f} s)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
