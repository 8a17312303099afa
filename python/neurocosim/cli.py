"""The `neurocosim` command."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="FMI co-simulation components for neural-network model-based process control.")


@app.command()
def build(only: Optional[List[str]] = typer.Option(None, "--only", help="FMU name(s) to build (default: all)"),
          fmi: Optional[List[int]] = typer.Option(None, "--fmi", help="FMI version(s): 2, 3 (default: both)"),
          dist: Path = typer.Option(None, help="Output folder (default: fmus/dist)"),
          work: Path = typer.Option(None, help="Folder for generated sources and objects (default: build/)")) -> None:
    """Generate, compile and pack the FMUs into fmus/dist/fmi2/ and fmus/dist/fmi3/."""
    from .build import BUILD_DIR, DIST_DIR, build_all

    paths = build_all(only or None, fmi or (2, 3), dist or DIST_DIR, work or BUILD_DIR, progress=typer.echo)
    for p in paths:
        typer.echo(f"  {p}")


@app.command()
def fidelity(out: Path = typer.Option(Path("results/fidelity"), help="Folder for tables and figures"),
             column: Optional[List[str]] = typer.Option(None, help="LabColumn and/or HighPurityColumn"),
             fmi: int = typer.Option(2, help="FMI version of the FMUs to run"),
             plot: bool = typer.Option(True, help="Write the Fig. 4.2-4.9 style figures")) -> None:
    """Open-loop step tests: gains (Tables 4.1/4.2), FOPDT fits (4.3/4.4), RGA (4.5/4.6) vs the source."""
    from .experiments.open_loop import run_fidelity

    run_fidelity(out, columns=column or None, fmi_version=fmi, plot=plot, echo=typer.echo)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
