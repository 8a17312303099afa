"""`python -m neurocosim …` = the `neurocosim` command (works before the console script is on PATH)."""
from .cli import main

main()
