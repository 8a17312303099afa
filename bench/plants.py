"""Wall-time benchmark of the column plant FMUs (LabColumn, HighPurityColumn; FMI 2 and 3).

Run from the repository root:   python bench/plants.py        (options: --help)

For every column FMU found in fmus/dist/fmi2/ and fmus/dist/fmi3/ it times the plain master loop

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


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dist", type=Path, default=REPO / "fmus" / "dist",
                    help="folder with fmi2/ and fmi3/ (default: fmus/dist)")
    ap.add_argument("--target", type=float, default=0.04,
                    help="wall time of one timed block in s (default 0.04)")
    ap.add_argument("--repeats", type=int, default=8,
                    help="timed blocks per host, configuration and pass (default 8)")
    ap.add_argument("--passes", type=int, default=3,
                    help="passes over all configurations (default 3)")
    ap.add_argument("--only", action="append", choices=COLUMNS, help="column(s) to run")
    ap.add_argument("--fmi", action="append", type=int, choices=(2, 3), help="FMI version(s)")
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
        exe = compile_chost(tmp)
        print(f"python {sys.version.split()[0]}, fmpy {fmpy.__version__}, "
              f"{os.cpu_count()} CPU(s); best of {opt.passes} x {opt.repeats} blocks of "
              f"~{opt.target:g} s per host and configuration\n")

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
        print(f"\n(total {time.perf_counter() - t_start:.0f} s)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
