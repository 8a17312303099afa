"""One case of `neurocosim check` in a process of its own, so that a crash or a hang of the FMU is
a result of that case and never takes the checker down:

    python -m neurocosim.check.child SPEC.json

SPEC names the unpacked FMU, the case and the options; the child writes where it is to the
progress file as it goes (the parent quotes the last line when the child dies or hangs) and the
case's result as JSON at the end.
"""
from __future__ import annotations

import faulthandler
import json
import sys
import traceback
from pathlib import Path

from fmpy import read_model_description

from .instance import MissingFunction
from .probe import Abort, CaseContext, Skip, outcome
from .catalogue import all_cases


def main(argv) -> int:
    spec = json.loads(Path(argv[1]).read_text())
    faulthandler.enable()                    # the Python stack of a crash goes to the case's log
    cases = {c.name: c for c in all_cases()}
    with open(spec["progress"], "w", buffering=1) as progress:
        md = read_model_description(spec["unzipdir"])
        ctx = CaseContext(md, spec["unzipdir"], spec, progress)
        skipped = None
        try:
            cases[spec["case"]].run(ctx)
        except Skip as exc:
            skipped = str(exc)
        except (Abort, MissingFunction) as exc:
            ctx.fail(str(exc))
        except Exception as exc:  # noqa: BLE001 - reported as the case's failure, with the stack in the log
            traceback.print_exc()
            ctx.fail(f"unexpected {type(exc).__name__} in the checker: {exc}")
        finally:
            ctx.close()
    result = outcome(spec["case"], ctx, skipped)
    result.log = ctx.last_logs
    Path(spec["result"]).write_text(json.dumps(result.to_json()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
