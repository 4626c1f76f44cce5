"""The ``flexfin`` command line (typer).

Commands are thin: each loads its input, calls the library and reports. The
shared pieces (case loading, exit codes, JSON output) are module functions so
that later commands (``sweep``, ``figures``, ``validate``, ``animate``) reuse
them. The solver and plotting modules are imported inside the commands, so
``flexfin --version`` and case errors answer at once, without numba.

Exit codes: 0 success, 1 an output file could not be written, 2 a case the
user must fix (:class:`~flexfin.errors.CaseError`; also typer's usage
errors), 3 a simulation that stopped (:class:`~flexfin.errors.SimulationError`).
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, NoReturn, Optional

import typer

from flexfin._version import __version__
from flexfin.errors import CaseError, SimulationError
from flexfin.results import INFO_KEYS, METRIC_KEYS

EXIT_OUTPUT = 1
EXIT_CASE = 2
EXIT_SIMULATION = 3


app = typer.Typer(
    name="flexfin",
    help="Flexible fish-fin-like foils: 2D boundary element method with hinged elements.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
)


# --------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------

def fail(message: str, code: int) -> NoReturn:
    """Print one line on stderr and leave with ``code`` (no traceback)."""
    typer.echo(message, err=True)
    raise typer.Exit(code)


def load_case_or_exit(path: Path, *, require_motion: bool = False):
    """The validated case in ``path``, or exit 2 with the CaseError's line
    (``require_motion``: as for :func:`flexfin.case.load_case`)."""
    from flexfin.case import load_case

    try:
        return load_case(path, require_motion=require_motion)
    except CaseError as err:
        fail(str(err), EXIT_CASE)


def json_number(value: Any) -> Any:
    """A JSON-ready number: numpy scalars to Python, NaN and inf to None."""
    if isinstance(value, bool) or value is None:
        return value
    if hasattr(value, "item"):  # numpy scalar
        value = value.item()
    if isinstance(value, int):
        return value
    value = float(value)
    return value if math.isfinite(value) else None


def emit_json(obj: dict[str, Any]) -> None:
    """Print ``obj`` as one line of strict JSON (the last line of stdout);
    strings and lists of strings are kept, every other value is a number."""
    clean = {key: v if isinstance(v, (str, list)) else json_number(v) for key, v in obj.items()}
    typer.echo(json.dumps(clean, allow_nan=False))


def _format(value: Any) -> str:
    if value is None:
        return "n/a"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def print_table(summary: dict[str, Any], undefined: dict[str, str] | None = None) -> None:
    """A short human-readable table of the metrics and run facts; a key of
    ``undefined`` shows its reason ("n/a (power <= 0: ...)") instead."""
    undefined = undefined or {}
    keys = [k for k in METRIC_KEYS if k in summary]
    keys += [k for k in summary if k not in keys and k not in INFO_KEYS]
    keys += [k for k in INFO_KEYS if k in summary]
    width = max((len(k) for k in keys), default=0)
    for key in keys:
        typer.echo(f"{key:<{width}}  {undefined.get(key) or _format(summary[key])}")


def printed_summary(summary: dict[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
    """The summary as ``run`` prints it: every value a JSON number, None
    where it is undefined or meaningless (:func:`flexfin.metrics.undefined_metrics`),
    and those keys with their reasons."""
    from flexfin.metrics import undefined_metrics

    numbers = {key: json_number(value) for key, value in summary.items()}
    undefined = undefined_metrics(numbers)
    return {key: None if key in undefined else v for key, v in numbers.items()}, undefined


def partial_path(output: Path) -> Path:
    """Where a failed run's partial result goes: out.nc -> out.partial.nc."""
    return output.with_name(f"{output.stem}.partial{output.suffix or '.nc'}")


def write_result(result, output: Path) -> None:
    """Save a Result as NetCDF, or exit 1 with one line if the file cannot be
    written (a full disk, a read-only folder: no temporary file is left)."""
    from flexfin.sweep.errors import write_error_text

    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        result.to_netcdf(output)
    except OSError as err:
        fail(f"error: cannot write {output}: {write_error_text(err)}", EXIT_OUTPUT)


def write_figure(result, figure: Path) -> None:
    """Draw the final foil and wake to ``figure`` (PNG), or exit 1 with one
    line if it cannot be written."""
    from flexfin.plots import plot_snapshot
    from flexfin.sweep.errors import write_error_text

    try:
        figure.parent.mkdir(parents=True, exist_ok=True)
        plot_snapshot(result, figure)
    except OSError as err:
        fail(f"error: cannot write {figure}: {write_error_text(err)}", EXIT_OUTPUT)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"flexfin {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    version: Annotated[Optional[bool], typer.Option(
        "--version", callback=_version, is_eager=True,
        help="Show the flexfin version and exit.")] = None,
) -> None:
    """Flexible fish-fin-like foils: 2D boundary element method with hinged elements."""


# --------------------------------------------------------------------------
# flexfin run
# --------------------------------------------------------------------------

def _report_failure(err: SimulationError, output: Optional[Path], quiet: bool) -> NoReturn:
    """Say where and why the run stopped, save what it had, exit 3."""
    typer.echo(str(err), err=True)
    if output is not None and err.partial is not None:
        target = partial_path(output)
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            err.partial.to_netcdf(target)
            if not quiet:
                typer.echo(f"partial result written to {target}", err=True)
        except Exception as save_err:  # the run already failed; say so, keep exit 3
            typer.echo(f"could not save the partial result to {target}: {save_err}", err=True)
    raise typer.Exit(EXIT_SIMULATION)


@app.command()
def run(
    case: Annotated[Path, typer.Argument(help="Case file (TOML).", show_default=False)],
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Write the result as NetCDF to this file.")] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the metrics and run facts as one JSON object (last line).")] = False,
    figure: Annotated[Optional[Path], typer.Option(
        "--figure", help="Draw the final foil and wake to this PNG file.")] = None,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress bar, table or file messages.")] = False,
) -> None:
    """Run one simulation of CASE and report its cycle-averaged metrics.

    A metric that is undefined or meaningless (not finite; an efficiency
    from an input power <= 0 or above 1 in magnitude) is printed as
    "n/a (reason)" in the table and as null in the JSON object, whose
    "warnings" list names each with its reason.
    """
    the_case = load_case_or_exit(case, require_motion=True)
    from flexfin.simulation import simulate

    try:
        # None lets the solver show a progress bar only on a terminal.
        result = simulate(the_case, progress=False if quiet else None)
    except SimulationError as err:
        _report_failure(err, output, quiet)
    fallbacks = result.info.get("fsi_fallback_steps", 0)
    if fallbacks and not quiet:
        typer.echo(f"note: in {fallbacks} step(s) the IQN coupling did not converge and the "
                   "paper's Aitken scheme took over (same tolerance)", err=True)
    if output is not None:
        write_result(result, output)
        if not quiet:
            typer.echo(f"result written to {output}", err=True)
    if figure is not None:
        write_figure(result, figure)
        if not quiet:
            typer.echo(f"figure written to {figure}", err=True)
    summary, undefined = printed_summary(result.summary())
    if as_json:
        emit_json({**summary, "warnings": [f"{key}: {why}" for key, why in undefined.items()]})
    elif not quiet:
        print_table(summary, undefined)


# --------------------------------------------------------------------------
# flexfin sweep
# --------------------------------------------------------------------------

EXIT_SCHEDULER = 4  # sweep only: the Dask scheduler cannot be reached or was lost
EXIT_INTERRUPTED = 130


@app.command()
def sweep(
    sweep_file: Annotated[Path, typer.Argument(help="Sweep file (TOML).", show_default=False)],
    output: Annotated[Optional[str], typer.Option(
        "-o", "--output",
        help="Folder of the sweep's results (default: out/<sweep file name>): new, empty, "
             "or this sweep's. Run again into the same folder to resume.")] = None,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", "-w", min=0,
        help="Local worker processes (default: one per core); 0 runs the cases "
             "in this process.")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler",
        help="Run the cases on the Dask cluster of this scheduler "
             "(tcp://HOST:PORT, tls://HOST:PORT, or a scheduler file).")] = None,
    tls_ca_file: Annotated[Optional[Path], typer.Option(
        "--tls-ca-file", help="TLS: the CA certificate(s) of the cluster (PEM).")] = None,
    tls_cert: Annotated[Optional[Path], typer.Option(
        "--tls-cert", help="TLS: this client's certificate (PEM).")] = None,
    tls_key: Annotated[Optional[Path], typer.Option(
        "--tls-key", help="TLS: this client's private key (PEM), if not in --tls-cert.")] = None,
    retry_failed: Annotated[bool, typer.Option(
        "--retry-failed",
        help="Also rerun cases that failed with a simulation error (cases whose "
             "worker died are always rerun).")] = False,
    max_cases: Annotated[int, typer.Option(
        "--max-cases", min=1, help="Refuse a grid of more points than this.")] = 100_000,
    force: Annotated[bool, typer.Option(
        "--force", help="Write into a folder that holds another sweep (its manifest is "
                        "replaced; its case files stay).")] = False,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress bar or summary.")] = False,
) -> None:
    """Run a grid of cases (SWEEP_FILE: base case and axes); resumable.

    One NetCDF file per case goes into the output folder with a manifest;
    flexfin.open_sweep(folder) reads them back as one xarray Dataset.
    Exit codes: 0 every case done, 1 the folder cannot be written (a full
    disk), 2 a sweep or case to fix (nothing ran), 3 some cases failed (the
    others ran), 4 the scheduler cannot be reached or was lost, 130 interrupted.
    """
    from flexfin.sweep import run_sweep
    from flexfin.sweep.executors import tls_security

    _no_workers_with_scheduler(workers, scheduler)
    if output is not None and not output.strip():
        fail('error: -o "": give the folder of the sweep\'s results', EXIT_CASE)
    folder = Path(output) if output is not None else Path("out") / sweep_file.stem
    with _sweep_exit_codes(folder, "sweep", folder):
        security = tls_security(scheduler, tls_ca_file, tls_cert, tls_key)
        ds = run_sweep(sweep_file, folder, workers=workers, scheduler=scheduler,
                       progress=False if quiet else None, retry_failed=retry_failed,
                       security=security, max_cases=max_cases, force=force)
    _report_sweep(ds, folder, quiet)


def _report_sweep(ds, folder: Path, quiet: bool) -> None:
    """The sweep's one-line summary; exit 3 if some cases are not done."""
    status = ds["status"].values.ravel().tolist()
    total = len(status)
    done, failed = status.count("done"), status.count("failed")
    if not quiet:
        typer.echo(f"sweep {ds.attrs.get('sweep_name', '')}: {done} of {total} cases done "
                   f"({ds.attrs['cases_run']} run now), {failed} failed, "
                   f"{total - done - failed} missing -> {folder}", err=True)
        if failed:
            typer.echo(f"failed cases: see {folder}/*.error.json; rerun with "
                       "--retry-failed to try them again", err=True)
    if failed or done < total:
        raise typer.Exit(EXIT_SIMULATION)


@contextlib.contextmanager
def _sweep_exit_codes(folder: Path, what: str, kept_in: Path):
    """Map the errors of a sweep-based command to one stderr line and the
    sweep command's exit codes (shared by sweep, figures and validate)."""
    from flexfin.sweep import SchedulerError, SweepError, SweepFolderError

    try:
        yield
    except SweepFolderError as err:
        fail(str(err), EXIT_OUTPUT)
    except (SweepError, CaseError) as err:
        fail(str(err), EXIT_CASE)
    except SchedulerError as err:
        fail(str(err), EXIT_SCHEDULER)
    except OSError as err:
        from flexfin.sweep.errors import write_error_text

        fail(f"error: cannot write the {what} into {folder}: {write_error_text(err)}",
             EXIT_OUTPUT)
    except KeyboardInterrupt:
        fail(f"interrupted: finished cases are kept in {kept_in}; run the same "
             "command again to resume", EXIT_INTERRUPTED)


def _no_workers_with_scheduler(workers, scheduler) -> None:
    if scheduler is not None and workers is not None:
        fail("error: --workers is for local runs; with --scheduler the cluster's "
             "workers run the cases", EXIT_CASE)


# Options shared by the study commands (figures, validate).
WorkersOption = Annotated[Optional[int], typer.Option(
    "--workers", "-w", min=0,
    help="Local worker processes (default: one per core); 0 runs the cases in this process.")]
CouplingOption = Annotated[str, typer.Option(
    "--coupling", help="Coupling scheme of the flexible cases: iqn or aitken (a case "
                       "whose iqn coupling stalls is rerun with aitken).")]
RetryOption = Annotated[bool, typer.Option(
    "--retry-failed", help="Also rerun cases that failed in an earlier run into OUTPUT.")]
SweepsOption = Annotated[Optional[Path], typer.Option(
    "--sweeps", help="Folder of the cases' sweeps (default OUTPUT/sweeps).")]
StudyQuietOption = Annotated[bool, typer.Option(
    "--quiet", "-q", help="No progress bars or messages.")]


# --------------------------------------------------------------------------
# flexfin figures / validate / animate
# --------------------------------------------------------------------------

def _with_coupling(config, coupling: str):
    import dataclasses

    if coupling not in ("iqn", "aitken"):
        fail(f"error: --coupling {coupling}: must be iqn or aitken", EXIT_CASE)
    return dataclasses.replace(config, coupling=coupling)


def _study(what: str, quick: bool, output: Path, workers, scheduler, coupling: str,
           retry_failed: bool, sweeps: Optional[Path], quiet: bool) -> None:
    """``flexfin figures`` and ``flexfin validate``: run the study ``what``
    with the sweep command's exit codes; exit 3 when some cases failed."""
    from flexfin import paper_figures, studies, validation

    if what == "figures":
        config = studies.quick_config() if quick else studies.full_config()
        run_all, see = paper_figures.make_figures, (f"figures_data.json (failed_cases) and "
                                                     f"{output}/sweeps")
    else:
        config = studies.quick_validation_config() if quick else studies.full_validation_config()
        run_all, see = validation.run_validation, "the report"
    config = _with_coupling(config, coupling)
    _no_workers_with_scheduler(workers, scheduler)
    log = (lambda message: None) if quiet else (lambda message: typer.echo(message, err=True))
    with _sweep_exit_codes(output, what, sweeps if sweeps is not None else output / "sweeps"):
        data = run_all(output, config, workers=workers, scheduler=scheduler,
                       progress=False if quiet else None, log=log, retry_failed=retry_failed,
                       sweeps_dir=sweeps)
    if data["failed_cases"]:
        typer.echo(f"{len(data['failed_cases'])} cases not done; see {see}", err=True)
        raise typer.Exit(EXIT_SIMULATION)


@app.command()
def figures(
    quick: Annotated[bool, typer.Option(
        "--quick", help="A coarse grid (3 lambdas x 4 Pi_k, 60 panels, 60 steps per cycle, "
                        "3 cycles): every figure in a few minutes, not converged.")] = False,
    output: Annotated[Path, typer.Option(
        "-o", "--output", help="Folder of the figures; the cases go into OUTPUT/sweeps/ "
                               "(run again to resume).")] = Path("docs/figures"),
    workers: WorkersOption = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="Run the cases on this Dask cluster (tcp://HOST:PORT or a "
                            "scheduler file).")] = None,
    coupling: CouplingOption = "iqn",
    retry_failed: RetryOption = False,
    sweeps: SweepsOption = None,
    quiet: StudyQuietOption = False,
) -> None:
    """Run the paper's studies (what is missing) and draw Figs. 2-7.

    Writes fig2_convergence.png, fig3_moore.png, fig4_one_hinge.png,
    fig5_one_hinge_prime.png, fig6_two_hinges.png, fig7_deflections.png,
    snapshot.png and figures_data.json into OUTPUT. Full mode uses
    examples/paper_one_hinge.toml and paper_two_hinges.toml at their
    resolution (about 10 minutes on 2 cores). Exit codes as for sweep; 3 when some cases failed
    (the figures are drawn with gaps).
    """
    _study("figures", quick, output, workers, scheduler, coupling, retry_failed, sweeps, quiet)


@app.command()
def validate(
    output: Annotated[Path, typer.Option(
        "-o", "--output", help="Folder of the report and plots; the cases go into "
                               "OUTPUT/sweeps/.")] = Path("out/validation"),
    quick: Annotated[bool, typer.Option(
        "--quick", help="Coarse resolution (Garrick 200 panels and 80 steps per cycle, "
                        "flexible cases 60 and 60): a minute or two, not converged.")] = False,
    workers: WorkersOption = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="Run the cases on this Dask cluster.")] = None,
    coupling: CouplingOption = "iqn",
    retry_failed: RetryOption = False,
    sweeps: SweepsOption = None,
    quiet: StudyQuietOption = False,
) -> None:
    """Run the validation suite and write OUTPUT/validation_report.md.

    Garrick (pure heave and pure pitch of a thin foil at small amplitude,
    600 panels and 300 steps per cycle), the rigid limit of a very stiff
    hinge and the energy balance of a damped hinge; tables of BEM against
    the reference with relative errors, validation_garrick.png,
    validation_energy.png and validation_data.json.
    """
    _study("validation", quick, output, workers, scheduler, coupling, retry_failed, sweeps, quiet)


def _saved_animation(from_nc: Path, cycles: int, say):
    """What ``animate --from`` shows: (the result, its saved frames of the
    last CYCLES cycles, None), or (None, None, its case) to run again."""
    from flexfin.animate import has_frames, saved_frames
    from flexfin.results import open_result

    try:
        result = open_result(from_nc)
    except (OSError, ValueError) as err:
        fail(f"error: cannot read {from_nc}: {err}", EXIT_OUTPUT)
    if has_frames(result.dataset):
        return result, saved_frames(result.dataset, cycles), None
    if "case_toml" not in result.dataset.attrs:
        fail(f"error: {from_nc} has neither frames nor a case to rerun", EXIT_CASE)
    import tomllib

    from flexfin.case import case_from_dict

    try:
        the_case = case_from_dict(tomllib.loads(result.dataset.attrs["case_toml"]))
    except CaseError as err:
        fail(f"{from_nc}: {err}", EXIT_CASE)
    say(f"{from_nc} has no saved frames: running its case again")
    return None, None, the_case


@app.command()
def animate(
    case: Annotated[Optional[Path], typer.Argument(
        help="Case file (TOML); leave out with --from.", show_default=False)] = None,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="MP4 file (default out/<name>.mp4); a .gif name gives a "
                               "GIF.")] = None,
    fps: Annotated[float, typer.Option("--fps", min=1.0, help="Frames per second.")] = 30.0,
    cycles: Annotated[int, typer.Option(
        "--cycles", min=1, help="Animate the last CYCLES cycles of the run.")] = 1,
    frames_per_cycle: Annotated[int, typer.Option(
        "--frames-per-cycle", min=1,
        help="Frames per cycle (at most the steps per cycle).")] = 60,
    from_nc: Annotated[Optional[Path], typer.Option(
        "--from", help="Animate this NetCDF instead: its saved frames (from --save), or "
                       "else its case (rerun).")] = None,
    save: Annotated[Optional[Path], typer.Option(
        "--save", help="Also write the result with the frames as NetCDF.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress or messages.")] = False,
) -> None:
    """Animate the foil and its wake over the last cycle(s) of a run (MP4, GIF fallback)."""
    if (case is None) == (from_nc is None):
        fail("error: give either a CASE file or --from OUT.nc", EXIT_CASE)
    say = (lambda message: None) if quiet else (lambda message: typer.echo(message, err=True))
    if from_nc is not None:
        result, frames, the_case = _saved_animation(from_nc, cycles, say)
    else:
        result, frames, the_case = None, None, load_case_or_exit(case, require_motion=True)
    from flexfin import animate as movie

    if the_case is not None:
        try:
            result, frames = movie.record(the_case, cycles=cycles, frames_per_cycle=frames_per_cycle,
                                          progress=False if quiet else None)
        except SimulationError as err:
            _report_failure(err, None, quiet)
        if save is not None:
            try:
                movie.save_with_frames(result, frames, save)
            except OSError as err:
                fail(f"error: cannot write {save}: {err}", EXIT_OUTPUT)
            say(f"result and frames written to {save}")
    stem = (case or from_nc).stem
    target = output if output is not None else Path("out") / f"{stem}.mp4"
    try:
        written = movie.render_run(result, frames, target, name=stem, fps=fps, log=say)
    except OSError as err:
        fail(f"error: cannot write {target}: {err}", EXIT_OUTPUT)
    say(f"animation ({len(frames)} frames) written to {written}")


def main() -> None:
    """Entry point of ``python -m flexfin`` and ``python -m flexfin.cli``."""
    app(prog_name="flexfin")


if __name__ == "__main__":
    main()
