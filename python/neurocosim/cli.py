"""The `neurocosim` command."""
from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional

import typer

from . import __version__

app = typer.Typer(add_completion=False, no_args_is_help=True, context_settings={"help_option_names": ["-h", "--help"]},
                  help="FMI co-simulation components for neural-network model-based process control. "
                       "Add --debug to any command to see the traceback of an error.")
UPDATE_REPO = "Write the committed files of the source checkout instead (maintainers)"


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"neurocosim {__version__}")
        raise typer.Exit()


@app.callback()
def _options(version: bool = typer.Option(False, "--version", callback=_show_version, is_eager=True,
                                          help="Print the version and exit"),
             fmus: Optional[Path] = typer.Option(None, "--fmus", help="Folder of the built FMUs (fmi2/, fmi3/) that "
                                                 "commands read and `build` writes (default: $NEUROCOSIM_FMUS, "
                                                 "fmus/dist of the checkout, else ./fmus/dist)")) -> None:
    """Commands write under --out (a folder under the current directory by default); --update-repo,
    in a source checkout, rewrites its committed nets, tunings, SSDs and reports instead."""
    if fmus is not None:            # read by neurocosim.resources, which the commands import after this
        os.environ["NEUROCOSIM_FMUS"] = str(fmus.expanduser().resolve())


def _written(out: Optional[Path], update_repo: bool, committed: Path | str, default: Path) -> Path:
    """Where a command writes: --out; with --update-repo the committed location in the checkout;
    else `default` (under the current directory)."""
    if not update_repo:
        return out if out is not None else default
    from .resources import NotACheckout, repo_path

    if out is not None:
        raise typer.BadParameter("give --out or --update-repo, not both")
    try:
        return repo_path(str(committed))
    except NotACheckout as exc:
        raise typer.BadParameter(str(exc))


def _check_columns(names: Optional[List[str]]) -> None:
    """--column values must name a column (a clear usage error, not a KeyError deep inside)."""
    from .plants.column import COLUMNS

    for name in names or []:
        if name not in COLUMNS:
            raise typer.BadParameter(f"unknown column {name!r}: use {' or '.join(COLUMNS)}", param_hint="--column")


@app.command()
def build(only: Optional[List[str]] = typer.Option(None, "--only", help="FMU name(s) to build (default: all)"),
          fmi: Optional[List[int]] = typer.Option(None, "--fmi", help="FMI version(s): 2, 3 (default: both)"),
          dist: Path = typer.Option(None, "--out", "--dist", help="Output folder (default: --fmus, i.e. fmus/dist "
                                                                    "of the checkout, else ./fmus/dist)"),
          work: Path = typer.Option(None, help="Folder for generated sources and objects (default: build/ of the "
                                               "checkout, else ~/.cache/neurocosim/build)")) -> None:
    """Generate, compile and pack the FMUs into <out>/fmi2/ and <out>/fmi3/ (fmus/dist/ by default);
    compile the master's step loop."""
    from .fmubuild import BUILD_DIR, DIST_DIR, build_all
    from .master.native import build_library

    paths = build_all(only or None, fmi or (2, 3), dist or DIST_DIR, work or BUILD_DIR, progress=typer.echo)
    for p in paths:
        typer.echo(f"  {p}")
    typer.echo(f"  {build_library()}  (the master's compiled step loop)")


@app.command("build-gmc")
def build_gmc(onnx: Path = typer.Option(..., help="The inverse net (.onnx): inputs F, z, xD, xB; outputs L, V"),
              column: str = typer.Option("LabColumn", help="Column whose defaults (tuning, limits) the FMU takes"),
              name: str = typer.Option("GMC_NN_Custom", help="Model identifier of the new FMU"),
              fmi: Optional[List[int]] = typer.Option(None, "--fmi", help="FMI version(s): 2, 3 (default: both)"),
              dist: Path = typer.Option(None, "--out", "--dist", help="Output folder (default: as `build`)")) -> None:
    """Rebuild the GMC_NN controller FMU around your own network; unsupported ONNX operators are refused."""
    _check_columns([column])
    from .fmubuild import BUILD_DIR, DIST_DIR
    from .fmubuild.controller_fmus import CONTROLLER_DEFAULTS, determinant_check, gmc_sources
    from .fmubuild.fmu_builder import build_fmu
    from .fmubuild.onnx_to_c import UnsupportedOnnx

    try:
        src = gmc_sources(BUILD_DIR, column, onnx, name)
    except (UnsupportedOnnx, ValueError, FileNotFoundError) as exc:
        typer.echo(f"refused: {exc}", err=True)
        raise typer.Exit(2)
    for version in fmi or (2, 3):
        typer.echo(f"  {build_fmu(src, version, dist or DIST_DIR, BUILD_DIR)}")
    check = determinant_check(onnx)
    if check is not None and check[0] > 0:
        typer.echo(f"note: the net's det d(L, V)/d(xD_ss, xB_ss) has a column's sign (< 0) in only "
                   f"{100 * (1 - check[0]):.1f} % of its training box; where it has not, the GMC's targets can run "
                   f"off with the full inverse (crossCoupling = 1). crossCoupling <= {check[1]:.2f} keeps the sign; "
                   f"this FMU's default is {CONTROLLER_DEFAULTS[column]['crossCoupling']:g} "
                   f"(docs/results.md, \"The GMC's cross-coupling\").")


@app.command()
def fidelity(out: Path = typer.Option(None, help="Folder for tables and figures (default: results/fidelity; "
                                                 "--update-repo: docs/fidelity)"),
             column: Optional[List[str]] = typer.Option(None, help="LabColumn and/or HighPurityColumn"),
             fmi: int = typer.Option(2, help="FMI version of the FMUs to run"),
             plot: bool = typer.Option(True, help="Write the Fig. 4.2-4.9 style figures"),
             update_repo: bool = typer.Option(False, "--update-repo", help=UPDATE_REPO)) -> None:
    """Open-loop step tests: gains (Tables 4.1/4.2), FOPDT fits (4.3/4.4), RGA (4.5/4.6) vs the source."""
    _check_columns(column)
    from .experiments.columns.open_loop import run_fidelity

    out = _written(out, update_repo, "docs/fidelity", Path("results/fidelity"))
    run_fidelity(out, columns=column or None, fmi_version=fmi, plot=plot, echo=typer.echo)


@app.command()
def calibrate(column: str = typer.Argument("lab", help="lab: the LabColumn (the only column with NOT GIVEN "
                                                       "feed stage and geometry to calibrate)"),
              out: Path = typer.Option(None, help="Folder for calibration.md and .csv (default: results/calibration; "
                                                  "--update-repo: docs/fidelity)"),
              update_repo: bool = typer.Option(False, "--update-repo", help=UPDATE_REPO)) -> None:
    """Score candidate feed stages and tray/weir/holdup geometries of the lab column against the
    published open-loop data (S1 Tables 4.1, 4.3, 4.5 and the §4.4 worked example), print every
    candidate's score, the choice with its reason, and the design model beside Table 3.1."""
    if column != "lab":
        raise typer.BadParameter("only 'lab' has NOT GIVEN geometry (the high-purity column's is in S1 Table 3.1 "
                                 "and docs/column-model.md)")
    from .experiments.columns.calibration import calibrate as run

    run(_written(out, update_repo, "docs/fidelity", Path("results/calibration")), echo=typer.echo)


@app.command()
def train(column: Optional[List[str]] = typer.Option(None, help="LabColumn and/or HighPurityColumn (default: both)"),
          report: bool = typer.Option(False, "--report", help="Also write docs/training/report.md and the parity plots"),
          reuse_data: bool = typer.Option(False, "--reuse-data", help="Train on the existing CSVs (in --out, else the "
                                                                      "committed ones) instead of regenerating them"),
          workers: Optional[int] = typer.Option(None, help="Processes for the data generation (default: all cores)"),
          models: Path = typer.Option(None, "--out", "--models", help="Folder for data and nets (default: "
                                                                       "results/train; --update-repo: fmus/models)"),
          report_dir: Path = typer.Option(None, help="Folder for the report (default: --out; --update-repo: "
                                                     "docs/training)"),
          update_repo: bool = typer.Option(False, "--update-repo", help=UPDATE_REPO),
          forward: bool = typer.Option(False, "--forward", help="Only the forward nets (F, z, L/F, V/F) -> logit xD, "
                                       "logit xB of NN_MBC, from the CSVs in --out (or the committed ones) into "
                                       "--out/<Column>/forward.onnx (S1 §8.4.2)"),
          eta: bool = typer.Option(False, "--eta", help="Only the efficiency-adaptive GMC's nets (S1 §8.4.8): design "
                                   "data over a range of tray efficiencies, net A (F, z, xD, xB, L, V) -> eta and "
                                   "net B (F, z, xD, xB, eta) -> L, V into --out/<Column>/eta_estimator.onnx, "
                                   "inverse_eta.onnx")) -> None:
    """Steady-state design data (NRTL, 75 %), LM training of the inverse nets, ONNX export (S1 Ch. II-III);
    with --report also the report and, when the plant FMUs are built, the S1 Ch. VII mismatch study;
    with --forward the forward nets of NN_MBC instead (forward.onnx), with --eta the two nets of GMC_ETA."""
    _check_columns(column)
    if eta:
        from .experiments.columns.eta_nets import train_eta_all

        train_eta_all(column or None, _written(models, update_repo, "fmus/models", Path("results/train")),
                      workers=workers, regenerate=not reuse_data, echo=typer.echo)
        return
    if forward:
        from .experiments.columns.forward_nets import train_forward_all

        train_forward_all(column or None, _written(models, update_repo, "fmus/models", Path("results/train")),
                          echo=typer.echo, regenerate=not reuse_data)
        return
    from .experiments.columns.inverse_nets import REPORT_DIR, train_all

    models = _written(models, update_repo, "fmus/models", Path("results/train"))
    report_dir = report_dir or _written(None, update_repo, REPORT_DIR, models)
    train_all(column or None, models, report_dir if report else None,
              regenerate=not reuse_data, workers=workers, echo=typer.echo)
    if report:
        from .fmubuild import DIST_DIR

        names = column or ["LabColumn", "HighPurityColumn"]
        fmus = {n: DIST_DIR / "fmi2" / f"{n}.fmu" for n in [*names, "Disturbances", "Instruments"]}
        if all(p.exists() for p in fmus.values()):
            from .experiments.columns.mismatch import run_mismatch

            run_mismatch(names, models, fmus, report_dir, echo=typer.echo)
        else:
            typer.echo("mismatch study skipped: the plant FMUs are not built (neurocosim build, then "
                       "neurocosim mismatch)")


@app.command()
def identify(plant: str = typer.Argument("motor", help="motor (S3) or chemostat (S2)"),
             out: Path = typer.Option(None, help="Folder for data and nets (default: results/identify/<plant FMU>; "
                                                 "--update-repo: fmus/models/<plant FMU>)"),
             report_dir: Path = typer.Option(None, help="Folder for the report (default: --out; --update-repo: "
                                                        "docs/motor, docs/chemostat)"),
             update_repo: bool = typer.Option(False, "--update-repo", help=UPDATE_REPO),
             seed: Optional[int] = typer.Option(None, help="Seed of the PRBS (the noise uses seed + 1; default: "
                                                           "motor 1100, chemostat 1300)"),
             seeds: Optional[int] = typer.Option(None, "--seeds", help="motor: identify with this many seeds (seed, "
                                                 "seed + 1, ...) into --out (default results/motor/seeds) and report "
                                                 "the spread (identification_seeds.md there; --update-repo: in "
                                                 "docs/motor); the committed nets are not touched"),
             multistep_forward: bool = typer.Option(False, "--multistep-forward", help="motor: refine the forward "
                                                    "net's one-step LM fit for multi-step prediction (NARX_MPC's "
                                                    "predictor; docs/motor/forward-refinement.md)")) -> None:
    """NARX identification. motor (S3 §3-5.1): a random-level, random-hold excitation through
    the drive FMU with tachometer noise, forward and inverse nets by back-propagation with momentum
    and by LM (restarts chosen on the validation half; the forward net for NARX_MPC the mean of the best 5
    of 20 LM fits, on a second record whose excitation has ramps), validation statistics beside the paper's Table 1. chemostat (S2, chemostat example): 1000 samples at 0.1 min, nets from noise-free and 7.5 %-noise
    data by LM, residual whiteness tests. Both export ONNX."""
    import importlib

    from .components import systems

    studies = {s.name: s.identify for s in systems() if s.identify}
    if plant not in studies:
        raise typer.BadParameter(f"plant must be one of {', '.join(repr(n) for n in studies)}")
    ident = importlib.import_module(studies[plant])
    first = ident.SEED if seed is None else seed
    if multistep_forward and plant != "motor":
        raise typer.BadParameter("--multistep-forward is for the motor")
    options = {"multistep": True} if multistep_forward else {}
    if seeds is not None:
        if not hasattr(ident, "identify_seeds"):
            raise typer.BadParameter(f"--seeds N is for the motor (the {plant} identifies one seed: give --seed)")
        if seeds < 1:
            raise typer.BadParameter(f"--seeds N needs N >= 1, got {seeds}")
        out = out or Path("results/motor/seeds")
        ident.identify_seeds(ident.seed_list(first, seeds), out,
                             report_dir or _written(None, update_repo, ident.REPORT_DIR, out), echo=typer.echo, **options)
        return
    out = _written(out, update_repo, f"fmus/models/{ident.MODEL_DIR.name}", Path("results/identify") / ident.MODEL_DIR.name)
    ident.identify(out, report_dir or _written(None, update_repo, ident.REPORT_DIR, out), seed=first, echo=typer.echo,
                   **options)


@app.command()
def mismatch(column: Optional[List[str]] = typer.Option(None, help="LabColumn and/or HighPurityColumn (default: both)"),
             points: int = typer.Option(25, help="Test points per column (S1 §7.2: 25)"),
             full: bool = typer.Option(True, help="Also run the plant with drifts and noise"),
             out: Path = typer.Option(None, help="Report folder (default: results/mismatch; --update-repo: "
                                                 "docs/training)"),
             update_repo: bool = typer.Option(False, "--update-repo", help=UPDATE_REPO)) -> None:
    """The nets' L, V on the plant FMUs (S1 §7.2) and their gain prediction (S1 §7.3), printed and plotted."""
    _check_columns(column)
    from .fmubuild import DIST_DIR
    from .experiments.columns.inverse_nets import MODELS_DIR, REPORT_DIR
    from .experiments.columns.mismatch import run_mismatch

    names = column or ["LabColumn", "HighPurityColumn"]
    fmus = {n: DIST_DIR / "fmi2" / f"{n}.fmu" for n in [*names, "Disturbances", "Instruments"]}
    missing = [str(p) for p in fmus.values() if not p.exists()]
    if missing:
        raise typer.BadParameter(f"FMU(s) not built: {', '.join(missing)} (run `neurocosim build`)")
    out = _written(out, update_repo, REPORT_DIR, Path("results/mismatch"))
    run_mismatch(names, MODELS_DIR, fmus, out, n_points=points, full=full, echo=typer.echo)


@app.command()
def reproduce(what: str = typer.Argument("columns", help="columns (Chapter VI, Tables 6.1-6.4), motor (R1-R5) or "
                                                         "chemostat (Figs 18-20)"),
              out: Optional[Path] = typer.Option(None, help="Folder for runs, tables and figures "
                                                            "(default: results/<what>, results/reproduce for columns)"),
              scheduler: Optional[str] = typer.Option(None, help="Address of an existing dask scheduler "
                                                                   "(default: a local cluster on this machine)"),
              workers: Optional[int] = typer.Option(None, help="Workers of the local cluster (default: all cores)"),
              reuse_nets: bool = typer.Option(False, "--reuse-nets", help="motor, chemostat: keep the committed "
                                                                          "NARX nets (and tuning) instead of identifying "
                                                                          "them again (motor --seeds: also the nets "
                                                                          "found under --out)"),
              seeds: Optional[int] = typer.Option(None, "--seeds", help="motor: also run the whole pipeline for this "
                                                                        "many identification seeds (1100, 1101, ...) and "
                                                                        "report per seed"),
              update_repo: bool = typer.Option(False, "--update-repo", help="Write the report to docs/<what> (docs/"
                                               "reproduce for columns) and, motor and chemostat without --reuse-nets, "
                                               "the nets, tuning and SSDs to the checkout's committed files"),
              multistep_forward: bool = typer.Option(False, "--multistep-forward", help="motor: the forward nets "
                                                     "refined for multi-step prediction (as `identify "
                                                     "--multistep-forward`); with --reuse-nets the inverse nets, data "
                                                     "and tuning are kept and only the forward nets fitted again (the "
                                                     "committed ones into --out/pipeline, the seeds' in place)"),
              first_seed: Optional[int] = typer.Option(None, "--first-seed", help="motor --seeds N: the first "
                                                       "identification seed (default 1100, the study's; e.g. 1110 "
                                                       "for ten seeds its choices were not made on)")) -> None:
    """columns: Tables 6.1-6.4 with GMC_NN and PI_FF (and the GMC variants: dynamic compensation, Fig. 6.3;
    ratio feedforward around the net) on dask; Tables 6.5-6.7 side by side, figures, verdicts on findings 1-8 (docs/sources.md D10). motor: the identification (as `neurocosim identify`), NARX_Inverse rebuilt
    around the new inverse net, the Ziegler-Nichols tuning of its PID, then tests R1-R5 (direct inverse, with its parallel PID,
    with the integral correction; with --seeds N all of it again per identification seed):
    steady-state error, overshoot and the Table 2 error bands beside the paper's. chemostat: the
    identification (as `neurocosim identify chemostat`), NARX_Chemostat rebuilt around the new nets,
    the Ziegler-Nichols tuning of its PID, then the sine, pulse, feed-step, noise and mismatch tests
    with direct inverse, inverse + PID and IMC: tracking ISE and the IMC/direct ratios. The new nets,
    build and tuning of motor and chemostat go under --out (committed ones: --update-repo)."""
    from .components import resolve, systems

    if update_repo:
        if out is not None:
            raise typer.BadParameter("give --out or --update-repo (the committed report folders), not both")
        _written(None, True, "docs", Path())                # refused outside a checkout

    pipelines = {s.name: s.reproduce for s in systems() if s.reproduce}
    if what not in pipelines:
        raise typer.BadParameter(f"what must be one of {', '.join(repr(n) for n in pipelines)}")
    if multistep_forward and what != "motor":
        raise typer.BadParameter("--multistep-forward is for the motor")
    if first_seed is not None and what != "motor":
        raise typer.BadParameter("--first-seed is for the motor", param_hint="--first-seed")
    try:
        resolve(pipelines[what])(out, reuse_nets=reuse_nets, seeds=seeds, scheduler=scheduler, workers=workers,
                                 echo=typer.echo, **({"update_repo": True} if update_repo else {}),
                                 **({"multistep_forward": True} if multistep_forward else {}),
                                 **({"first_seed": first_seed} if first_seed is not None else {}))
    except ValueError as exc:
        if not any(flag in str(exc) for flag in ("--seeds", "--multistep-forward", "--first-seed")):
            raise
        raise typer.BadParameter(str(exc)) from None


@app.command()
def tune(column: Optional[List[str]] = typer.Option(None, help="LabColumn and/or HighPurityColumn (default: both)"),
         controller: str = typer.Option("PI_FF", help="PI_FF (ZN + detuning search, S1 §6.1), GMC_NN "
                                                      "(raise K1 to oscillation, back off; raise K2, S1 §5.2.1), NN_MBC, "
                                                      "GMC_ETA (their GMC law, the same procedure) or "
                                                      "NARX_Inverse / NARX_Chemostat (Ziegler-Nichols of the parallel PID, S2 Fig. 15)"),
         out: Path = typer.Option(Path("results/tune"), help="Folder for the packed SSPs and the tuning record"),
         scheduler: Optional[str] = typer.Option(None, help="Address of an existing dask scheduler"),
         workers: Optional[int] = typer.Option(None, help="Workers of the local cluster (default: all cores)"),
         update_repo: bool = typer.Option(False, "--update-repo", help="Record the tuning in the checkout's "
                                                                       "ssp/tuning/ (the committed one)")) -> None:
    """Tune a controller on its column's Chapter VI tests; the record (date, every score) goes to
    --out, with --update-repo to ssp/tuning/, from where `neurocosim make-ssps` writes it into the
    closed-loop SSPs."""
    _check_columns(column)
    from .components import resolve, systems

    tuners = {name: tuner for s in systems() for name, tuner in s.tuners.items()}
    if controller not in tuners:
        raise typer.BadParameter(f"controller must be one of {sorted(tuners)}")
    record = {"record_dir": _written(None, True, "ssp/tuning", out)} if update_repo else {}
    resolve(tuners[controller])(column or None, out, scheduler=scheduler, workers=workers, echo=typer.echo, **record)


@app.command()
def sweep(test: Optional[str] = typer.Option(None, help="Chapter VI test: 6.1, 6.2, 6.3 or 6.4 (default 6.1)"),
          controller: Optional[str] = typer.Option(None, help="GMC_NN (default), PI_FF, NN_MBC, GMC_ETA or a GMC "
                                                              "variant (GMC_NN_ratio, GMC_NN_compensated for 6.1)"),
          seeds: int = typer.Option(20, help="Number of disturbance/noise seeds"),
          all_tests: bool = typer.Option(False, "--all", help="Every test `reproduce` runs (all tables, controllers "
                                                              "and variants), and sweep.md with all of them"),
          out: Optional[Path] = typer.Option(None, help="Folder for the packed SSPs and the summaries "
                                                        "(default: results/sweep)"),
          update_repo: bool = typer.Option(False, "--update-repo", help="With --all: sweep.md into the checkout's "
                                                                        "docs/reproduce/ (the committed one)"),
          scheduler: Optional[str] = typer.Option(None, help="Address of an existing dask scheduler"),
          workers: Optional[int] = typer.Option(None, help="Workers of the local cluster (default: all cores)")) -> None:
    """One Chapter VI test over many seeds on dask: mean ± std of every metric per window."""
    from .experiments.columns.sweep import all_sweeps, sweep as run, sweep_all

    if seeds < 1:
        raise typer.BadParameter("seeds >= 1", param_hint="--seeds")
    if update_repo and not all_tests:
        raise typer.BadParameter("--update-repo writes docs/reproduce/sweep.md: give --all with it")
    if all_tests:
        import contextlib
        import tempfile

        if test is not None or controller is not None:
            raise typer.BadParameter("--all runs every test and controller: give --all or --test/--controller")
        folder = _written(out, update_repo, "docs/reproduce", Path("results/sweep"))
        # the committed folder gets sweep.md only, the runs go to a temporary one
        with tempfile.TemporaryDirectory() if update_repo else contextlib.nullcontext(str(folder)) as runs:
            sweep_all(seeds, Path(runs), scheduler=scheduler, workers=workers, echo=typer.echo,
                      md_path=folder / "sweep.md")
        return
    test, controller = test or "6.1", controller or "GMC_NN"
    known = all_sweeps()
    if (test, controller) not in known:
        tests = sorted({t for t, _ in known})
        if test not in tests:
            raise typer.BadParameter(f"unknown test {test!r}: one of {', '.join(tests)}", param_hint="--test")
        here = [c for t, c in known if t == test]
        hint = " (sweep runs the controllers' committed parameters; overrides: `neurocosim stress`)" if "[" in controller else ""
        raise typer.BadParameter(f"test {test} has no controller {controller!r}: one of {', '.join(here)}{hint}",
                                 param_hint="--controller")
    run(test, controller, seeds, out or Path("results/sweep"), scheduler=scheduler, workers=workers, echo=typer.echo)


@app.command()
def stress(column: Optional[List[str]] = typer.Option(None, help="LabColumn and/or HighPurityColumn (default: both)"),
           controllers: str = typer.Option(",".join(("GMC_NN", "GMC_NN_ratio", "NN_MBC", "GMC_ETA", "PI_FF")),
                                           help="Comma-separated controllers (GMC_NN, GMC_NN_ratio, NN_MBC, GMC_ETA, "
                                                "PI_FF), each "
                                                "optionally with parameter overrides: GMC_NN[targetBox=0.5]"),
           runs: int = typer.Option(50, help="Scenarios per column"),
           seed: int = typer.Option(1, help="Seed of the scenario draws"),
           only: Optional[str] = typer.Option(None, help="Comma-separated run numbers: run only these of the "
                                                         "--runs drawn scenarios (e.g. the failing ones)"),
           out: Path = typer.Option(None, help="Folder for report.md, scenarios, results, figures (default: "
                                               "results/stress; --update-repo: docs/stress)"),
           scheduler: Optional[str] = typer.Option(None, help="Address of an existing dask scheduler"),
           workers: Optional[int] = typer.Option(None, help="Workers of the local cluster (default: all cores)"),
           update_repo: bool = typer.Option(False, "--update-repo", help=UPDATE_REPO)) -> None:
    """The column controllers on seeded scenarios drawn across the operating range (F, z steps,
    setpoint steps, stronger drifts and noise): share of runs in control, ISE and valve travel
    percentiles, head-to-head against PI_FF, the worst runs' figures."""
    _check_columns(column)
    import re

    from .experiments.columns.stress import parse_controller, stress as run

    names = [c.strip() for c in re.split(r",(?![^\[]*\])", controllers) if c.strip()]
    try:
        for c in names:
            parse_controller(c)
    except ValueError as exc:
        raise typer.BadParameter(str(exc))
    if runs < 1:
        raise typer.BadParameter("runs >= 1")
    picked = None
    if only is not None:
        try:
            picked = sorted({int(r) for r in only.split(",") if r.strip()})
        except ValueError:
            raise typer.BadParameter(f"--only {only!r}: comma-separated run numbers")
        if not picked or picked[0] < 0 or picked[-1] >= runs:
            raise typer.BadParameter(f"--only {only!r}: run numbers 0..{runs - 1}")
        if update_repo:
            raise typer.BadParameter("--only with --update-repo would overwrite docs/stress with a subset")
    out = _written(out, update_repo, "docs/stress", Path("results/stress"))
    run(column or ["LabColumn", "HighPurityColumn"], names, runs, seed, out, scheduler=scheduler, workers=workers,
        echo=typer.echo, only=picked)


@app.command("make-ssps")
def make_ssps(out: Path = typer.Option(None, help="Folder (default: results/ssp; --update-repo: ssp/)"),
              pack: bool = typer.Option(True, help="Also pack <name>.ssp with the built FMI 2 FMUs (--fmus)"),
              update_repo: bool = typer.Option(False, "--update-repo", help="Write the checkout's committed "
                                               "ssp/<name>/SystemStructure.ssd (and ssp/<name>.ssp, git-ignored)")) -> None:
    """Write the S1 §4.3 open-loop SSPs (both columns, steps in L, V, F, z), the S1
    closed-loop SSPs (Tables 6.1-6.4 x GMC_NN, PI_FF), the motor tests R1-R5 (S3 §5.2 x
    NARX, NARX_PID) and the chemostat tests (S2 Figs. 18-20 x direct, PID, IMC): <out>/<name>/
    SystemStructure.ssd (the same as the committed ones in ssp/) and <out>/<name>.ssp."""
    from .components import resolve, systems

    folder = _written(out, update_repo, "ssp", Path("results/ssp"))
    for writer in [w for s in systems() for w in s.ssp_writers]:     # each system's SSPs, in registry order
        for path in resolve(writer)(folder, pack):
            typer.echo(f"  {path}")


@app.command()
def run(ssp: Path = typer.Argument(..., help="The .ssp archive, unpacked SSP folder or .ssd file"),
        stop: Optional[str] = typer.Option(None, help="Stop time, e.g. 60h, 90min, 3600 (default: the SSP's)"),
        step: Optional[str] = typer.Option(None, help="Communication step of the master, e.g. 60s, 25ms "
                                                      "(default: the smallest stepSize its FMUs declare)"),
        out: Path = typer.Option(Path("results/run"), help="Folder for results.csv, results.npz, report.json, figures"),
        output: Optional[List[str]] = typer.Option(None, "--output", help="component.variable to record (default: all outputs)"),
        parameter: Optional[List[str]] = typer.Option(None, "--set", help="component.variable=value start-value overrides"),
        algorithm: str = typer.Option("gauss-seidel", help="gauss-seidel or jacobi"),
        lenient: bool = typer.Option(False, "--lenient", help="Warn about --set values and SSP bindings that cannot "
                                                              "act (unknown name, connected input) instead of refusing"),
        plot: bool = typer.Option(False, "--plot", help="Write a PNG of the recorded signals"),
        plot_all: bool = typer.Option(False, "--plot-all", help="With --plot: also the constant Boolean channels")) -> None:
    """Simulate an SSP with the neurocosim master (progress bar, summary, optional figure).
    Ctrl-C (SIGINT) or SIGTERM ends the run with the files finished and status "interrupted"."""
    import time as wallclock

    from tqdm import tqdm

    from .durations import human_duration, parse_duration
    from .master import SimulationError, SimulationInterrupted, simulate_ssp
    from .plotting import plot_result

    def duration(text: str, option: str) -> float:
        try:
            value = parse_duration(text)
        except ValueError as exc:
            raise typer.BadParameter(str(exc), param_hint=option)
        if not value > 0:
            raise typer.BadParameter(f"{text!r} must be positive", param_hint=option)
        return value

    stop_s = duration(stop, "--stop") if stop else None
    step_s = duration(step, "--step") if step else None
    if algorithm not in ("gauss-seidel", "jacobi"):
        raise typer.BadParameter(f"{algorithm!r}: use gauss-seidel or jacobi", param_hint="--algorithm")
    if not ssp.exists():
        raise typer.BadParameter(f"{ssp} does not exist (give an .ssp archive, an unpacked SSP folder or an "
                                 ".ssd file)", param_hint="SSP")
    overrides = {}
    for item in parameter or []:
        key, sep, value = item.partition("=")
        words = {"true": True, "false": False}
        try:
            overrides[key.strip()] = words[value.strip().lower()] if value.strip().lower() in words else float(value)
        except ValueError:
            raise typer.BadParameter(f"{item!r}: use component.variable=value with a number (or true/false) "
                                     "as the value", param_hint="--set")
        if not sep or not key.strip():
            raise typer.BadParameter(f"{item!r}: use component.variable=value", param_hint="--set")
    report: dict = {}
    bar = None
    scale = [3600.0]                            # s per unit of the progress bar

    def progress(t: float) -> None:             # the bar appears once the run steps (no bar on refusals)
        nonlocal bar
        if bar is None:
            unit, scale[0] = ("h", 3600.0) if report["stop_time"] >= 7200.0 else ("s", 1.0)
            bar = tqdm(total=report["stop_time"] / scale[0], unit=unit, unit_scale=False, desc=report["system"],
                       bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} " + unit + " [{elapsed}<{remaining}]")
        bar.update(t / scale[0] - bar.n)

    started = wallclock.perf_counter()
    code = 0
    try:
        result = simulate_ssp(ssp, stop_time=stop_s, step_size=step_s, parameters=overrides,
                              output=output or None, algorithm=algorithm, out_dir=out, progress=progress,
                              report=report, lenient=lenient)
        status = "finished"
    except SimulationInterrupted as exc:
        result, code = exc.result, 128 + exc.signal
        status = f"interrupted ({exc.report['signal']}) at t = {human_duration(exc.report['time'])}"
    except SimulationError as exc:
        result, status, code = exc.result, f"FAILED: {exc}", 1
    except ValueError as exc:
        if "stop_time must be given" in str(exc):
            raise typer.BadParameter("the SSP has no DefaultExperiment stopTime: give --stop", param_hint="--stop")
        raise
    finally:
        if bar is not None:
            bar.close()
    wall = wallclock.perf_counter() - started
    simulated = float(result["time"][-1] - result["time"][0]) if len(result) else 0.0
    typer.echo(f"{report.get('system', ssp)}: {status}")
    typer.echo(f"  {len(result)} points recorded, {human_duration(simulated)} simulated in {wall:.2f} s "
               f"(real-time factor {simulated / wall if wall > 0 else float('inf'):.3g})")
    typer.echo(f"  results: {out / 'results.csv'}, {out / 'results.npz'}, {out / 'report.json'}")
    if plot and len(result):
        typer.echo(f"  figure: {plot_result(result, out / 'signals.png', title=str(report.get('system', '')), report=report, all_channels=plot_all)}")
    if code:
        raise typer.Exit(code)


# `neurocosim check`: the compliance and misuse suite for any FMU (neurocosim/check/)
from .check.command import check as _check  # noqa: E402

app.command("check")(_check)


def main() -> None:
    """The command with short error messages and exit status 2/1 (`cli_errors`); --debug: tracebacks."""
    from .cli_errors import run_app

    raise SystemExit(run_app(app))


if __name__ == "__main__":
    main()
