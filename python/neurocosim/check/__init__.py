"""`neurocosim check`: the compliance and misuse suite the project runs on its own FMUs, for any
FMI 2.0 / 3.0 co-simulation FMU (docs/check.md).

Static cases (static.py) run in the checker's process; every other case (cases_*.py) runs in a
child process of its own (child.py, started by runner.check_fmus) with a timeout, so a crash is a
CRASH and a hang a HANG of that case. `--valgrind` adds a run of a small C host under valgrind
(valgrind.py, host.c). Reports: report.py (text, JUnit XML, JSON); the command: command.py.
"""
