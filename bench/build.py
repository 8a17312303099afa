"""Cost of the build chain: `neurocosim build` of every FMU (FMI 2 and 3) from a cold work folder,
the size of each FMU's sources/, and `fmpy compile` of the high-purity column's sources.

Run from the repository root:   python bench/build.py        (options: --help)

* build: `python -m neurocosim build --work W --dist D` in a subprocess, with W, D fresh temporary
  folders (no object cache, nothing generated before): wall time, and the peak resident memory
  twice -- of the largest single process of the tree (getrusage of the waited-for children, in
  a wrapper process: Python with CasADi's generation, every gcc), and of the whole tree at once
  (the sum over the process and its descendants, sampled from /proc every 20 ms: parallel
  compilers add up);
* sources/: uncompressed size of the files under sources/ in every built FMU (what another tool
  compiles), beside the FMUs of --ref (e.g. a build of an earlier commit) when given;
* fmpy compile: `fmpy compile` (fmpy's own build of a platform binary from sources/) of the
  HighPurityColumn FMUs just built, FMI 2 and 3, in a subprocess: wall time and peak memory as
  above; --ref-compile also times the --ref FMUs' (slow for the old chain: minutes, GBs).

The goals of issue 16 are printed beside the values. Nothing is asserted: this only prints.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from plants import fmt_table      # bench/plants.py, the same folder

REPO = Path(__file__).resolve().parents[1]
GOALS = {"build_s": 90.0, "build_rss_mb": 1536.0, "sources_kb": 600.0, "compile_s": 30.0}
HIGH_PURITY = "HighPurityColumn"


def _tree_rss_kb(root: int) -> int:
    """Resident kB of `root` and all its descendants now (Linux /proc)."""
    children: Dict[int, List[int]] = {}
    rss: Dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            pid, ppid = int(entry), int(fields[1])
            children.setdefault(ppid, []).append(pid)
            rss[pid] = int(fields[21]) * os.sysconf("SC_PAGE_SIZE") // 1024
        except (OSError, IndexError, ValueError):
            continue                       # the process ended meanwhile
    total, todo = 0, [root]
    while todo:
        pid = todo.pop()
        total += rss.get(pid, 0)
        todo += children.get(pid, [])
    return total


# runs the command and reports the largest resident set of it and its descendants (kB, Linux)
_WRAP = ("import resource, subprocess, sys; r = subprocess.call(sys.argv[2:]); "
         "open(sys.argv[1], 'w').write(str(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)); "
         "sys.exit(r)")


def measured_run(cmd: Sequence[str], env: Optional[dict] = None, cwd: Optional[Path] = None) -> Tuple[float, float, float, str]:
    """Run cmd; (wall s, peak MB of the largest process, peak MB of the whole tree, output)."""
    with tempfile.NamedTemporaryFile(suffix=".rss") as rss:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", _WRAP, rss.name, *cmd], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, env=env, cwd=cwd)
        peak = [0]
        done = threading.Event()

        def sample() -> None:
            while not done.is_set():
                peak[0] = max(peak[0], _tree_rss_kb(proc.pid))
                done.wait(0.02)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        out, _ = proc.communicate()
        wall = time.perf_counter() - t0
        done.set()
        sampler.join()
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{out[-3000:]}")
        largest = float(Path(rss.name).read_text()) / 1024.0
    return wall, largest, peak[0] / 1024.0, out


def sources_kb(fmu: Path) -> float:
    with zipfile.ZipFile(fmu) as zf:
        return sum(i.file_size for i in zf.infolist() if i.filename.startswith("sources/")) / 1000.0


def verdict(value: float, goal: float) -> str:
    return "met" if value <= goal else "NOT met"


def fmpy_compile(fmu: Path, tmp: Path) -> Tuple[float, float, float]:
    work = tmp / f"compile_{fmu.parent.name}_{fmu.stem}"
    work.mkdir(parents=True)
    copy = work / fmu.name
    shutil.copy2(fmu, copy)
    wall, largest, tree, _ = measured_run([sys.executable, "-m", "fmpy", "compile", str(copy)], cwd=work)
    return wall, largest, tree


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", type=Path, help="folder with fmi2/ and fmi3/ FMUs of another build, for the sizes")
    ap.add_argument("--ref-compile", action="store_true", help="also `fmpy compile` the --ref high-purity FMUs")
    opt = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="ncs_bench_build_"))
    try:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(REPO / "python") + os.pathsep + env.get("PYTHONPATH", "")
        dist = tmp / "dist"
        print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPU(s), load average "
              f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} at the start\n")
        wall, largest, tree, _ = measured_run([sys.executable, "-m", "neurocosim", "build", "--work", str(tmp / "work"),
                                               "--dist", str(dist)], env=env)
        print("neurocosim build (every FMU, FMI 2 + 3, cold work folder)")
        print(fmt_table(["quantity", "value", "goal", ""], [
            ["wall time [s]", f"{wall:.1f}", f"<= {GOALS['build_s']:g}", verdict(wall, GOALS["build_s"])],
            ["peak resident, largest process [MB]", f"{largest:.0f}", f"<= {GOALS['build_rss_mb']:g}",
             verdict(largest, GOALS["build_rss_mb"])],
            ["peak resident, whole process tree [MB]", f"{tree:.0f}", f"<= {GOALS['build_rss_mb']:g}",
             verdict(tree, GOALS["build_rss_mb"])]]))

        rows = []
        names = sorted(p.stem for p in (dist / "fmi2").glob("*.fmu"))
        for name in names:
            row = [name] + [f"{sources_kb(dist / f'fmi{v}' / f'{name}.fmu'):.0f}" for v in (2, 3)]
            if opt.ref:
                row += [f"{sources_kb(p):.0f}" if (p := opt.ref / f"fmi{v}" / f"{name}.fmu").is_file() else "-"
                        for v in (2, 3)]
            rows.append(row)
        header = ["FMU", "sources/ FMI 2 [kB]", "FMI 3 [kB]"] + (["--ref FMI 2 [kB]", "--ref FMI 3 [kB]"] if opt.ref else [])
        print("\nUncompressed size of sources/ per FMU" + (f" (--ref: {opt.ref})" if opt.ref else ""))
        print(fmt_table(header, rows))
        hp = max(sources_kb(dist / f"fmi{v}" / f"{HIGH_PURITY}.fmu") for v in (2, 3))
        print(f"  {HIGH_PURITY}: largest {hp:.0f} kB, goal <= {GOALS['sources_kb']:g} kB: "
              f"{verdict(hp, GOALS['sources_kb'])}")

        rows = []
        targets = [("this build", dist)] + ([("--ref", opt.ref)] if opt.ref and opt.ref_compile else [])
        for label, folder in targets:
            for v in (2, 3):
                w, big, tr = fmpy_compile(folder / f"fmi{v}" / f"{HIGH_PURITY}.fmu", tmp / label.strip("-").replace(" ", "_"))
                rows.append([label, f"{v}", f"{w:.1f}", f"{big:.0f}", f"{tr:.0f}",
                             verdict(w, GOALS["compile_s"]) if label == "this build" else ""])
        print(f"\nfmpy compile of {HIGH_PURITY}'s sources/ (goal <= {GOALS['compile_s']:g} s)")
        print(fmt_table(["FMUs", "FMI", "wall [s]", "peak largest [MB]", "peak tree [MB]", ""], rows))
        print(f"\n(load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
