"""`--valgrind`: the FMU driven by a small C host (host.c, compiled with gcc over the FMI headers
in the fmpy wheel) under valgrind; invalid accesses, uninitialised values and definite/indirect
leaks are a FAIL."""
from __future__ import annotations

import re
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import List

import fmpy

from .fmu_file import FmuUnderTest
from .instance import REAL_TYPES
from .registry import case
from .results import CaseResult, Status, UsageError

HOST_SOURCE = Path(__file__).with_name("host.c")
HEADERS = Path(fmpy.__file__).parent / "c-code"
VALGRIND_SLOWDOWN = 20             # the case's timeout is this many times --timeout
HOST_STEPS = 200
VALGRIND = ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
            "--show-leak-kinds=definite,indirect", "--track-origins=yes", "--num-callers=12"]


def require_tools() -> None:
    for tool in ("valgrind", "gcc"):
        if shutil.which(tool) is None:
            raise UsageError(f"--valgrind needs {tool} on PATH (apt-get install {tool})")


def compile_host(folder: Path) -> Path:
    """The host binary, compiled into `folder`."""
    exe = folder / "fmi_host"
    folder.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", "-std=c99", "-D_GNU_SOURCE", "-g", "-O1", "-Wall", "-Wextra", "-I", str(HEADERS),
           str(HOST_SOURCE), "-o", str(exe), "-ldl", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the valgrind host failed:\n{proc.stderr[-2000:]}")
    return exe


def host_args(fmu: FmuUnderTest, spec: dict) -> List[str]:
    md = fmu.md
    resources = (fmu.unzipdir / "resources").as_uri() if fmu.version == 2 else str(fmu.unzipdir / "resources") + "/"
    scalar = [v for v in md.modelVariables if v.type in REAL_TYPES[:2] and not getattr(v, "dimensions", None)]
    vrs = ([f"i:{v.valueReference}" for v in scalar if v.causality == "input"]
           + [f"p:{v.valueReference}" for v in scalar if v.causality == "parameter"
              and v.variability in ("fixed", "tunable")]
           + [f"o:{v.valueReference}" for v in scalar if v.causality == "output"])
    cs = md.coSimulation
    return [str(fmu.version), str(fmu.binary), md.guid, resources, repr(spec["start_time"]), repr(spec["h"]),
            str(min(spec["steps"], HOST_STEPS)), str(int(bool(cs.canGetAndSetFMUstate))),
            str(int(bool(cs.canGetAndSetFMUstate and cs.canSerializeFMUstate))), *vrs]


def _summary(stderr: str) -> str:
    """The first error valgrind reports and the leak totals."""
    parts = []
    m = re.search(r"ERROR SUMMARY: (\d+) errors", stderr)
    first = re.search(r"==\d+== ((?:Invalid|Conditional|Use of uninitialised|Syscall param|Mismatched|"
                      r"Source and destination)[^\n]*)\n(?:==\d+==\s+(at|by) [^\n]*\n)?", stderr)
    if m:
        parts.append(f"{m.group(1)} errors")
    if first:
        at = re.search(r"==\d+==\s+(?:at|by) 0x[0-9A-F]+: ([^\n]*)", stderr[first.start():])
        parts.append(first.group(1) + (f" in {at.group(1)}" if at else ""))
    for kind in ("definitely", "indirectly"):
        leak = re.search(rf"{kind} lost: ([\d,]+) bytes in ([\d,]+) blocks", stderr)
        if leak and leak.group(1) != "0":
            parts.append(f"{kind} lost {leak.group(1)} bytes in {leak.group(2)} blocks")
    return "; ".join(parts)


@case("valgrind", "the FMU under valgrind (a C host: run, FMU state, reset, NaN values, illegal calls): "
                  "memory errors and leaks", kind="valgrind")
def run_valgrind(fmu: FmuUnderTest, spec: dict, folder: Path, timeout: float) -> CaseResult:
    started = time.perf_counter()
    exe = compile_host(folder)
    limit = timeout * VALGRIND_SLOWDOWN
    try:
        proc = subprocess.run([*VALGRIND, str(exe), *host_args(fmu, spec)], capture_output=True, text=True,
                              timeout=limit, cwd=folder, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return CaseResult("valgrind", Status.HANG, f"hang: > {limit:g} s in valgrind", time.perf_counter() - started)
    seconds = time.perf_counter() - started
    (folder / "valgrind.txt").write_text(proc.stderr)
    log = proc.stderr[-4000:]
    summary = _summary(proc.stderr)
    if proc.returncode < 0:
        return CaseResult("valgrind", Status.CRASH, f"crash: {signal.Signals(-proc.returncode).name} in valgrind"
                          + (f" ({summary})" if summary else ""), seconds, log=log)
    if proc.returncode == 99:
        return CaseResult("valgrind", Status.FAIL, f"valgrind: {summary}", seconds, log=log)
    if proc.returncode != 0:
        what = {1: "the FMU could not be instantiated or initialized", 3: "an FMI function is missing"}
        return CaseResult("valgrind", Status.FAIL, f"host: {what.get(proc.returncode, f'exit {proc.returncode}')}"
                          f" ({proc.stderr.strip().splitlines()[-1][:200] if proc.stderr.strip() else ''})",
                          seconds, log=log)
    return CaseResult("valgrind", Status.PASS, "no memory errors, no definite or indirect leaks", seconds, log=log)
