"""Runs the cases on FMUs: static ones in this process, every other one in a child process with a
timeout, so that a signal is reported as CRASH and a timeout as HANG of that case."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Iterable, List, Optional

from .fmu_file import FmuUnderTest, open_fmu, unpack
from .probe import Findings, Skip, outcome
from .catalogue import all_cases
from .registry import OPTIONAL, ORDER, Case
from .results import CaseResult, CheckOptions, FmuReport, Status, UsageError

PACKAGE_ROOT = Path(__file__).resolve().parents[2]      # the folder that holds `neurocosim`
LOG_TAIL = 4000


def select_cases(options: CheckOptions) -> List[Case]:
    def names(groups) -> List[str]:
        return [n for group in groups or [] for n in group.split(",") if n]

    only, skip = names(options.only), names(options.skip)
    unknown = [n for n in only + skip if n not in ORDER]
    if unknown:
        raise UsageError(f"unknown case(s) {', '.join(unknown)}; the cases are: {', '.join(ORDER)}")
    chosen = set(only) if only else {n for n in ORDER if n not in OPTIONAL or (n == "valgrind" and options.valgrind)}
    return [c for c in all_cases() if c.name in chosen and c.name not in skip]


def _last_line(path: Path) -> str:
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    return lines[-1] if lines else ""


def _tail(path: Path, n: int = LOG_TAIL) -> str:
    try:
        return path.read_bytes()[-n:].decode("utf-8", "replace")
    except OSError:
        return ""


def spec_of(fmu: FmuUnderTest, options: CheckOptions) -> dict:
    return {"unzipdir": str(fmu.unzipdir), "h": fmu.step_size(options.step_size),
            "start_time": fmu.start_time(), "steps": options.steps, "leak_limit": options.leak_limit}


def run_child(case: str, spec: dict, folder: Path, timeout: float) -> CaseResult:
    """One case in `python -m neurocosim.check.child`; its folder keeps spec, progress and output."""
    folder.mkdir(parents=True, exist_ok=True)
    spec = dict(spec, case=case, result=str(folder / "result.json"), progress=str(folder / "progress.txt"))
    (folder / "spec.json").write_text(json.dumps(spec, indent=1))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(PACKAGE_ROOT), os.environ.get("PYTHONPATH")])))
    output = folder / "output.txt"
    started = time.perf_counter()
    with open(output, "wb") as out:
        # its own session: a timeout kills the child and anything it started; cwd: files an FMU
        # writes land in the case folder, never in the user's working directory
        proc = subprocess.Popen([sys.executable, "-m", "neurocosim.check.child", str(folder / "spec.json")],
                                stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                cwd=folder, env=env, start_new_session=True)
        try:
            rc: Optional[int] = proc.wait(timeout)
        except subprocess.TimeoutExpired:
            rc = None
        except BaseException:
            os.killpg(proc.pid, signal.SIGKILL)
            raise
        if rc is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    seconds = time.perf_counter() - started
    at = _last_line(folder / "progress.txt")
    where = f" at '{at}'" if at else ""
    log = _tail(output)
    if rc is None:
        return CaseResult(case, Status.HANG, f"hang: > {timeout:g} s in {case}{where}", seconds, log=log)
    if rc < 0:
        name = signal.Signals(-rc).name if -rc in signal.valid_signals() else f"signal {-rc}"
        return CaseResult(case, Status.CRASH, f"crash: {name} in {case}{where}", seconds, log=log)
    result_file = folder / "result.json"
    if rc != 0 or not result_file.exists():
        return CaseResult(case, Status.CRASH, f"crash: the process exited with status {rc} in {case}{where}",
                          seconds, log=log)
    result = CaseResult.from_json(json.loads(result_file.read_text()))
    result.seconds = seconds
    result.log = "\n".join(filter(None, [result.log, log.strip()]))
    return result


def run_static(case: Case, fmu: FmuUnderTest) -> CaseResult:
    started = time.perf_counter()
    f = Findings()
    skipped = None
    try:
        case.run(f, fmu)
    except Skip as exc:
        skipped = str(exc)
    result = outcome(case.name, f, skipped)
    result.seconds = time.perf_counter() - started
    return result


def _folder_name(fmu: FmuUnderTest) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", f"{fmu.path.stem}-fmi{fmu.version}")


def check_fmu(fmu: FmuUnderTest, options: CheckOptions, cases: List[Case],
              on_result: Callable[[FmuUnderTest, CaseResult], None] = lambda f, r: None,
              folder: Optional[str] = None) -> FmuReport:
    """All `cases` on one (opened) FMU; on_result is called in case order as results come in;
    the case logs go to --out/<folder> (default <name>-fmi<version>)."""
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ncs_check_") as tmp:
        unpack(fmu, Path(tmp) / "fmu")
        work = options.out / (folder or _folder_name(fmu)) if options.out else Path(tmp) / "cases"
        report = FmuReport(fmu.path, f"{fmu.version}.0", fmu.model_name)
        spec = spec_of(fmu, options) if fmu.md is not None else {}
        no_run = (fmu.md_error or ("" if fmu.binary is not None and fmu.binary.exists()
                                   else "no binary for this platform"))

        def run(case: Case) -> CaseResult:
            if case.kind == "static":
                return run_static(case, fmu)
            if no_run:
                return CaseResult(case.name, Status.SKIP, no_run)
            if case.kind == "valgrind":
                return case.run(fmu, spec, work / case.name, options.timeout)
            return run_child(case.name, spec, work / case.name, options.timeout)

        with ThreadPoolExecutor(max_workers=max(1, options.jobs)) as pool:
            futures = [pool.submit(run, c) for c in cases]
            for fut in futures:
                result = fut.result()
                report.results.append(result)
                on_result(fmu, result)
    report.seconds = time.perf_counter() - started
    return report


def check_fmus(paths: Iterable[Path], options: CheckOptions,
               on_start: Callable[[FmuUnderTest], None] = lambda f: None,
               on_result: Callable[[FmuUnderTest, CaseResult], None] = lambda f, r: None,
               on_done: Callable[[FmuReport], None] = lambda rep: None) -> List[FmuReport]:
    """Every path is checked before anything runs: a user error (UsageError) runs nothing."""
    fmus = [open_fmu(Path(p)) for p in paths]
    cases = select_cases(options)
    if options.out:
        options.out.mkdir(parents=True, exist_ok=True)
    reports: List[FmuReport] = []
    folders: List[str] = []
    for fmu in fmus:
        on_start(fmu)
        name = _folder_name(fmu)
        folders.append(name if name not in folders else f"{name}-{len(folders) + 1}")
        reports.append(check_fmu(fmu, options, cases, on_result, folders[-1]))
        on_done(reports[-1])
    return reports
