"""``flexfin figures``, ``flexfin validate`` and ``flexfin animate``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from flexfin.cli.app import app
from flexfin.cli.common import (
    EXIT_CASE,
    EXIT_CHECK,
    EXIT_OUTPUT,
    EXIT_SIMULATION,
    _report_failure,
    fail,
    load_case_or_exit,
)
from flexfin.cli.outputs import (
    ANIMATION_SUFFIXES,
    NETCDF_SUFFIXES,
    check_output_file,
    check_output_folder,
)
from flexfin.cli.sweep import ConnectTimeoutOption, _no_workers_with_scheduler, _sweep_exit_codes
from flexfin.errors import CaseError, SimulationError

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


def _with_coupling(config, coupling: str):
    import dataclasses

    if coupling not in ("iqn", "aitken"):
        fail(f"error: --coupling {coupling}: must be iqn or aitken", EXIT_CASE)
    return dataclasses.replace(config, coupling=coupling)


def checkout_docs_figures() -> Optional[Path]:
    """docs/figures of the flexfin checkout this package runs from (an
    editable install or PYTHONPATH=src); None for an installed wheel."""
    root = Path(__file__).resolve().parents[3]  # cli/ -> flexfin/ -> src/ -> the checkout
    if (root / "pyproject.toml").is_file() and (root / "docs" / "index.md").is_file():
        return root / "docs" / "figures"
    return None


def _figures_folder(output: Optional[Path], into_docs: bool) -> Path:
    """Where ``flexfin figures`` writes: -o, the checkout's docs/figures
    (--into-docs, only asked for: it replaces the documentation's figures),
    or ./figures."""
    if not into_docs:
        return output if output is not None else Path("figures")
    if output is not None:
        fail("error: --into-docs writes into the checkout's docs/figures; give it or -o, "
             "not both", EXIT_CASE)
    docs = checkout_docs_figures()
    if docs is None:
        fail("error: --into-docs: this flexfin is not run from a checkout (no docs/ beside "
             "src/flexfin); give -o FOLDER", EXIT_CASE)
    return docs


def _study(what: str, quick: bool, output: Path, workers, scheduler, coupling: str,
           retry_failed: bool, sweeps: Optional[Path], quiet: bool,
           connect_timeout: float) -> None:
    """``flexfin figures`` and ``flexfin validate``: run the study ``what``
    with the sweep command's exit codes; exit 3 when some cases failed."""
    from flexfin.studies import paper as paper_figures
    from flexfin.studies import runner as studies
    from flexfin.studies import validation

    if what == "figures":
        config = studies.quick_config() if quick else studies.full_config()
        run_all, see = paper_figures.make_figures, (f"figures_data.json (failed_cases) and "
                                                     f"{output}/sweeps")
    else:
        config = studies.quick_validation_config() if quick else studies.full_validation_config()
        run_all, see = validation.run_validation, "the report"
    config = _with_coupling(config, coupling)
    _no_workers_with_scheduler(workers, scheduler)
    check_output_folder(output, "-o/--output")
    check_output_folder(sweeps, "--sweeps")
    log = (lambda message: None) if quiet else (lambda message: typer.echo(message, err=True))
    with _sweep_exit_codes(output, what, sweeps if sweeps is not None else output / "sweeps"):
        data = run_all(output, config, workers=workers, scheduler=scheduler,
                       progress=False if quiet else None, log=log, retry_failed=retry_failed,
                       sweeps_dir=sweeps, connect_timeout=connect_timeout)
    if data["failed_cases"]:
        typer.echo(f"{len(data['failed_cases'])} cases not done; see {see}", err=True)
        raise typer.Exit(EXIT_SIMULATION)
    if what == "validation":
        _say_verdicts(data, output, quiet)


def _say_verdicts(data: dict, output: Path, quiet: bool) -> None:
    """One line per check (error, tolerance, verdict; only the failed ones
    with --quiet), a summary line; exit 5 when a check is outside its tolerance."""
    failed = [c for c in data["checks"] if c["verdict"] != "pass"]
    for c in data["checks"]:
        if quiet and c["verdict"] == "pass":
            continue
        error = "n/a" if c["error"] is None else f"{100 * c['error']:+.2f} %"
        typer.echo(f"{c['verdict']:<17}  {c['check']}: error {error}, tolerance "
                   f"{100 * c['tolerance']:.2g} %", err=True)
    mode = data["mode"]
    if failed:
        typer.echo(f"validation ({mode}): {len(failed)} of {len(data['checks'])} checks "
                   f"outside tolerance; see {output / 'validation_report.md'}", err=True)
        raise typer.Exit(EXIT_CHECK)
    if not quiet:
        typer.echo(f"validation ({mode}): all {len(data['checks'])} checks within tolerance",
                   err=True)


@app.command()
def figures(
    quick: Annotated[bool, typer.Option(
        "--quick", help="A coarse grid (3 lambdas x 4 Pi_k, 4 wake models, 3 stiffnesses of "
                        "each EI(x) profile; 60 panels, 60 steps per cycle, 3 cycles): "
                        "every figure in about a minute, not converged.")] = False,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Folder of the figures (default: ./figures); the cases go "
                               "into OUTPUT/sweeps/ (run again to resume).",
        show_default=False)] = None,
    into_docs: Annotated[bool, typer.Option(
        "--into-docs", help="Write into the docs/figures folder of this flexfin checkout "
                            "(the documentation's figures, replaced); instead of -o.")] = False,
    workers: WorkersOption = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="Run the cases on this Dask cluster (tcp://HOST:PORT or a "
                            "scheduler file).")] = None,
    connect_timeout: ConnectTimeoutOption = 5.0,
    coupling: CouplingOption = "iqn",
    retry_failed: RetryOption = False,
    sweeps: SweepsOption = None,
    quiet: StudyQuietOption = False,
) -> None:
    """Run the studies (what is missing) and draw their figures.

    Full mode runs, each sweep at its example file's resolution (150 panels,
    150 steps per cycle unless the file says otherwise):

    \b
    1. the paper's studies (examples/paper_one_hinge.toml,
       paper_two_hinges.toml, the convergence and Moore studies):
       fig2_convergence.png ... fig7_deflections.png, snapshot.png;
    2. the wake-model evidence (examples/wake_sensitivity*.toml,
       about 230 cases, up to 300 panels and steps): wake_sensitivity.png;
    3. the graded-flexibility study (examples/graded_profiles.toml,
       5 EI(x) profiles x 12 stiffnesses of an 8-hinge plate, 60 cases, and
       the linear model's coupled modes): graded_profiles.png;
    4. the [beam] plate against the flexible-plate theory
       (flexfin.theory.plate; the linear model over S and four small-amplitude
       time-domain runs, not cached): plate_theory.png;

    and writes figures_data.json into OUTPUT. Time on 2 idle cores, estimated
    (a whole full run was not timed): the paper's studies (142 cases on the
    refined grids; 46 minutes measured at load ~11, perhaps 15-20 idle),
    the evidence about 15 (from per-case times), the graded study about 9
    (measured alone: 554 s, 2 workers, load ~3), the plate theory's time-domain
    runs about 4 (375 s at load ~6): 45-50 minutes, several
    times that on a loaded machine; a rerun resumes (cases are cached in
    OUTPUT/sweeps). --quick: 53 cases (15 of them graded) and the linear
    model, 40 s measured on 2 cores at load ~1.2. Exit codes as for sweep;
    3 when some cases failed (the figures are drawn with gaps).
    """
    folder = _figures_folder(output, into_docs)
    _study("figures", quick, folder, workers, scheduler, coupling, retry_failed, sweeps, quiet,
           connect_timeout)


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
    connect_timeout: ConnectTimeoutOption = 5.0,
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

    Each check is stated with its tolerance on |relative error| and a
    verdict (pass / outside tolerance): full mode Garrick's Ct and Cp 5 %,
    the rigid limit 0.5 %, the energy balance 1 % (docs/validation.md);
    --quick, a smoke check at coarse resolution, Ct 30 %, Cp 15 %, 1 % and
    2 %; eta's follows from Ct's and Cp's. Exit codes as for sweep, and 5
    when a check is outside its tolerance.
    """
    _study("validation", quick, output, workers, scheduler, coupling, retry_failed, sweeps, quiet,
           connect_timeout)


def _saved_animation(from_nc: Path, cycles: int, say):
    """What ``animate --from`` shows: (the result, its saved frames of the
    last CYCLES cycles, None), or (None, None, its case) to run again."""
    from flexfin.results.result import open_result
    from flexfin.studies.animate import has_frames, saved_frames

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
        "--save", help="Also write the result with the frames as NetCDF (.nc).")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress or messages.")] = False,
) -> None:
    """Animate the foil and its wake over the last cycle(s) of a run (MP4, GIF fallback)."""
    if (case is None) == (from_nc is None):
        fail("error: give either a CASE file or --from OUT.nc", EXIT_CASE)
    say = (lambda message: None) if quiet else (lambda message: typer.echo(message, err=True))
    stem = (case or from_nc).stem
    target = output if output is not None else Path("out") / f"{stem}.mp4"
    check_output_file(target, "-o/--output", ANIMATION_SUFFIXES, "the animation is MP4 or GIF")
    check_output_file(save, "--save", NETCDF_SUFFIXES, "the result is NetCDF")
    if from_nc is not None:
        result, frames, the_case = _saved_animation(from_nc, cycles, say)
    else:
        result, frames, the_case = None, None, load_case_or_exit(case, require_motion=True)
    from flexfin.studies import animate as movie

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
    try:
        written = movie.render_run(result, frames, target, name=stem, fps=fps, log=say)
    except OSError as err:
        fail(f"error: cannot write {target}: {err}", EXIT_OUTPUT)
    say(f"animation ({len(frames)} frames) written to {written}")
