"""How the `neurocosim` command ends on an error: one or two lines on stderr (what is wrong, how
to fix it) and an exit status - 2 when the command line or its input files are wrong (nothing
ran), 1 when a run failed, 128 + signal number when interrupted. ``--debug`` (anywhere on the
command line) shows the traceback instead.

Library code that knows the fix raises `InputError(message, fix)`; the other exceptions are
mapped here by type (`describe`)."""
from __future__ import annotations

import signal
import sys
import traceback
import warnings
from typing import Callable, List, Optional, Sequence, Tuple

try:                                     # typer >= 0.20 carries its own copy of click
    from typer import _click as click
except ImportError:                      # pragma: no cover - older typer on the real click
    import click

from .errors import InputError

USAGE, FAILED = 2, 1


def _first_lines(text: str, n: int = 1) -> str:
    lines = [ln for ln in str(text).strip().splitlines() if ln.strip()]
    return "\n".join(lines[:n]) if lines else ""


def _ssp_fix(exc: Exception) -> str:
    from .ssp import errors as e

    if isinstance(exc, e.XMLSyntaxError):
        return "the file is damaged or cut short: write it again (e.g. `neurocosim make-ssps`) or repair the XML"
    if isinstance(exc, e.UnsafeArchiveError):
        return "give an .ssp (zip) archive, an unpacked SSP folder or an .ssd file"
    if isinstance(exc, e.SchemaValidationError):
        return "the SSD does not follow the SSP 1.0 schema: correct the element named above"
    if isinstance(exc, e.MissingResourceError):
        return "build the FMUs (`neurocosim build`) or correct the component's source"
    return "correct the SSP file named above"


def describe(exc: BaseException, command: str = "neurocosim") -> Tuple[List[str], int]:
    """The stderr lines (at most 3) and the exit status for an exception that ended a command."""
    from .ssp.errors import SSPError, SSPValidationError

    if isinstance(exc, click.exceptions.UsageError):
        where = exc.ctx.command_path if exc.ctx is not None else command
        return [f"{where}: error: {_first_lines(exc.format_message())}",
                f"fix: see `{where} --help`"], USAGE
    if isinstance(exc, InputError):
        return [f"{command}: error: {_first_lines(exc)}"] + ([f"fix: {exc.fix}"] if exc.fix else []), USAGE
    if isinstance(exc, SSPValidationError):
        errors = [p for p in exc.problems if p.severity == "error"]
        more = f" (and {len(errors) - 1} more problem(s); --debug lists them)" if len(errors) > 1 else ""
        first = str(errors[0]) if errors else _first_lines(exc)
        return [f"{command}: error: {_first_lines(first)}{more}", f"fix: {_ssp_fix(errors[0] if errors else exc)}"], USAGE
    if isinstance(exc, SSPError):
        return [f"{command}: error: {_first_lines(exc)}", f"fix: {_ssp_fix(exc)}"], USAGE
    if isinstance(exc, (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)):
        name = exc.filename if getattr(exc, "filename", None) else None
        text = f"{exc.strerror}: {name}" if name and exc.strerror else _first_lines(exc)
        return [f"{command}: error: {text}", "fix: check the path (build missing FMUs with `neurocosim build`)"], USAGE
    if isinstance(exc, KeyboardInterrupt):
        return [f"{command}: interrupted"], 128 + signal.SIGINT
    return [f"{command}: error: {type(exc).__name__}: {_first_lines(exc)}",
            "(rerun with --debug for the traceback)"], FAILED


def _short_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"warning: {message}", file=sys.stderr if file is None else file)


def _terminate(signum: int, frame) -> None:      # SIGTERM outside a run: unwind (finally blocks run)
    raise SystemExit(128 + signum)


def run_app(app: Callable, argv: Optional[Sequence[str]] = None) -> int:
    """Run the typer app on `argv` (default sys.argv[1:]) with the error mapping; the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args[:args.index("--")] if "--" in args else "--debug" in args
    if debug:
        args.remove("--debug")
    if not debug:
        warnings.showwarning = _short_warning
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    import typer

    command = typer.main.get_command(app)
    verb = next((a for a in args if not a.startswith("-")), None)
    name = f"neurocosim {verb}" if verb in getattr(command, "commands", {}) else "neurocosim"
    try:
        status = command.main(args=args, prog_name="neurocosim", standalone_mode=False)
        return status if isinstance(status, int) else 0
    except click.exceptions.NoArgsIsHelpError as exc:
        print(exc.ctx.get_help() if exc.ctx else str(exc))
        return 0
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        print(f"{name}: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else FAILED
    except BaseException as exc:          # noqa: BLE001 - the point: no traceback unless --debug
        if debug:
            traceback.print_exc()
            return describe(exc, name)[1]
        lines, status = describe(exc, name)
        print("\n".join(lines[:3]), file=sys.stderr)
        return status
