"""Cost of the InductionMotorDrive FMU (S3 §5; docs/sources.md D12): its electrical dynamics (σ·Ls/Rs ≈ 1 ms) need
internal RK4 steps of ~0.1 ms, so its cost per simulated second is what the identification and
control runs pay.

    neurocosim build --only InductionMotorDrive
    python bench/motor.py [--repeats 3]

Printed, for dtInternal 10 / 100 / 500 µs and communication steps 1 ms / 25 ms (the sampling time
of S3 §5.1), from fmpy's low-level FMI 2 loop: ms of wall time per simulated second, ns per
internal RK4 step, real-time factor, and the error of the speed after 2 s of start-up against the
10-µs run (accuracy bought by the cost). Best of --repeats, all in one run. Asserts nothing.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "python"))


def run(unzipdir: str, md, dt: float, h: float, t_end: float) -> tuple[float, float]:
    from fmpy.fmi2 import FMU2Slave

    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    fmu.setReal([vr["dtInternal"], vr["u"]], [dt, 10.0])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    n = int(round(t_end / h))
    t = 0.0
    started = time.perf_counter()
    for _ in range(n):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        fmu.getReal([vr["speed"]])
    wall = time.perf_counter() - started
    speed = fmu.getReal([vr["speed"]])[0]
    fmu.terminate()
    fmu.freeInstance()
    return wall, speed


def main() -> None:
    from fmpy import extract, read_model_description

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--fmu", default=str(REPO / "fmus" / "dist" / "fmi2" / "InductionMotorDrive.fmu"))
    args = ap.parse_args()
    if not Path(args.fmu).exists():
        sys.exit(f"{args.fmu} not found: run `neurocosim build --only InductionMotorDrive` first")
    tmp = tempfile.mkdtemp(prefix="ncs_motor_bench_")
    try:
        unzipdir = extract(args.fmu, tmp)
        md = read_model_description(args.fmu)
        t_end = 2.0
        _, reference = run(unzipdir, md, 1e-5, 1e-3, t_end)
        print(f"InductionMotorDrive (FMI 2, fmpy loop), 2 s of start-up at 10 V, best of {args.repeats}")
        print(f"{'dtInternal':>11} {'h':>7} {'ms / sim s':>11} {'ns / RK4 step':>14} {'real time x':>12} "
              f"{'speed error (rpm)':>18}")
        for dt in (1e-5, 1e-4, 5e-4):
            for h in (1e-3, 25e-3):
                walls, speed = [], 0.0
                for _ in range(args.repeats):
                    w, speed = run(unzipdir, md, dt, h, t_end)
                    walls.append(w)
                best = min(walls)
                steps = t_end / dt
                print(f"{dt * 1e6:8.0f} µs {h * 1e3:5.0f} ms {1e3 * best / t_end:11.2f} {1e9 * best / steps:14.1f} "
                      f"{t_end / best:12.1f} {abs(speed - reference):18.2e}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
