"""`InputError`: bad user input whose fix is known; the `neurocosim` command prints the message
and the fix on two lines and exits with status 2 (see `cli_errors`)."""
from __future__ import annotations

from typing import Optional


class InputError(ValueError):
    """Bad user input (a name, value or file) with a known fix."""

    def __init__(self, message: str, fix: Optional[str] = None) -> None:
        super().__init__(message)
        self.fix = fix
