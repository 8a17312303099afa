"""`neurocosim check <fmu>...`: the command line (registered by neurocosim/cli.py).

Exit status 0 when no case FAILs, CRASHes or HANGs, 1 otherwise, 2 for a usage error (one line on
stderr, no traceback)."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from .results import CheckOptions, UsageError


def check(fmus: Optional[List[Path]] = typer.Argument(None, help="FMI 2.0 / 3.0 co-simulation FMUs (.fmu files "
                                                                  "or unpacked FMU folders)", show_default=False),
          junit: Optional[Path] = typer.Option(None, "--junit", help="Write a JUnit XML report to this file (CI)"),
          out: Optional[Path] = typer.Option(None, "--out", help="Folder for the per-case logs and report.json "
                                                                 "(default: nothing is kept)"),
          timeout: float = typer.Option(60.0, "--timeout", help="Seconds a case may take before it is a HANG"),
          steps: int = typer.Option(2000, "--steps", help="doSteps of the memory case's long run"),
          step_size: Optional[float] = typer.Option(None, "--step-size", help="Communication step size "
                                                    "(default: the defaultExperiment's stepSize)"),
          only: Optional[List[str]] = typer.Option(None, "--only", help="Run only this case (repeatable, or "
                                                                        "comma-separated; see --list)"),
          skip: Optional[List[str]] = typer.Option(None, "--skip", help="Leave this case out (repeatable)"),
          valgrind: bool = typer.Option(False, "--valgrind", help="Also run the FMU under valgrind through a "
                                                                  "small C host (needs gcc and valgrind)"),
          jobs: int = typer.Option(1, "--jobs", "-j", help="Cases run in parallel"),
          fmi_type: str = typer.Option("CoSimulation", "--fmi-type", help="Interface to check: CoSimulation "
                                       "(the only one; the FMI version is read from the FMU)"),
          verbose: bool = typer.Option(False, "--verbose", "-v", help="Every finding of a case, not only the first"),
          list_cases: bool = typer.Option(False, "--list", help="List the cases and exit")) -> None:
    """Compliance and misuse suite for any FMI 2.0 / 3.0 co-simulation FMU: XSD and fmpy validation,
    illegal call sequences, NaN/Inf/huge values on every input and parameter, step sizes, stop time,
    reset, two instances, FMU state, a long run with memory growth; every case in a child process,
    so a crash or a hang is a result. Text summary, --junit for CI."""
    try:
        code = run(fmus or [], junit, out, timeout, steps, step_size, only, skip or [], valgrind, jobs,
                   fmi_type, verbose, list_cases)
    except UsageError as exc:
        typer.echo(f"neurocosim check: {exc}", err=True)
        raise typer.Exit(2)
    except KeyboardInterrupt:
        typer.echo("neurocosim check: interrupted", err=True)
        raise typer.Exit(130)
    raise typer.Exit(code)


def run(fmus: List[Path], junit: Optional[Path], out: Optional[Path], timeout: float, steps: int,
        step_size: Optional[float], only: Optional[List[str]], skip: List[str], valgrind: bool, jobs: int,
        fmi_type: str, verbose: bool, list_cases: bool, echo=typer.echo) -> int:
    from .catalogue import all_cases
    from .registry import OPTIONAL
    from .report import case_line, fmu_footer, total_line, write_json, write_junit
    from .runner import check_fmus

    if list_cases:
        for c in all_cases():
            echo(f"{c.name:<21} {c.doc}" + ("  [--valgrind]" if c.name in OPTIONAL else ""))
        return 0
    if not fmus:
        raise UsageError("no FMU given (neurocosim check FMU... ; --help for the options)")
    if fmi_type.lower() not in ("cosimulation", "cs"):
        raise UsageError(f"--fmi-type {fmi_type}: only CoSimulation FMUs are checked")
    if not timeout > 0 or steps < 1 or jobs < 1 or (step_size is not None and not step_size > 0):
        raise UsageError("--timeout and --step-size must be > 0, --steps and --jobs >= 1")
    options = CheckOptions(steps=steps, timeout=timeout, step_size=step_size, only=only, skip=skip,
                           valgrind=valgrind, out=out, jobs=jobs)
    if valgrind or any("valgrind" in o for o in only or []):
        from .valgrind import require_tools

        require_tools()
    reports = check_fmus(fmus, options, on_start=lambda fmu: echo(fmu.label),
                         on_result=lambda fmu, r: echo(case_line(r, verbose)),
                         on_done=lambda rep: echo(fmu_footer(rep)))
    if len(reports) > 1:
        echo(total_line(reports))
    if junit:
        echo(f"JUnit report: {write_junit(reports, junit)}")
    if out:
        echo(f"logs and report.json: {write_json(reports, out / 'report.json').parent}")
    return 1 if any(r.status.bad for rep in reports for r in rep.results) else 0
