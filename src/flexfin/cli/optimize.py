"""``flexfin optimize``: a design optimization (docs/optimize.md)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer

from flexfin.cli.app import app
from flexfin.cli.common import EXIT_CASE, fail, sigterm_as_interrupt
from flexfin.cli.outputs import check_output_folder
from flexfin.cli.sweep import _no_workers_with_scheduler, _sweep_exit_codes


@app.command()
@sigterm_as_interrupt()
def optimize(
    opt_file: Annotated[Path, typer.Argument(help="Optimization file (TOML).",
                                             show_default=False)],
    output: Annotated[Optional[str], typer.Option(
        "-o", "--output",
        help="Output folder (default: out/<file name>): new, empty, or this "
             "optimization's. Run again into it to resume.")] = None,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", "-w", min=0,
        help="Local worker processes for nonlinear evaluations (default: one per "
             "core); 0 runs them in this process.")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler",
        help="Run nonlinear evaluations on the Dask cluster of this scheduler "
             "(tcp://HOST:PORT, tls://HOST:PORT, or a scheduler file).")] = None,
    figures: Annotated[bool, typer.Option(
        "--figures/--no-figures", help="Write front.png and deflection.png.")] = True,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress bar or summary.")] = False,
) -> None:
    """Optimize a design (OPT_FILE: a base case, design variables with
    bounds, an objective, the optimizer's settings); resumable.

    Writes best.toml (ready for flexfin run), summary.json, history.nc and
    the figures into the output folder. Exit codes: 0 done, 1 the folder
    cannot be written, 2 a file to fix or no design met the constraints (the
    closest is named), 4 the scheduler cannot be reached, 130 interrupted.
    """
    from flexfin.optimize import OptimizeError
    from flexfin.optimize import optimize as run_optimization

    _no_workers_with_scheduler(workers, scheduler)
    if output is not None and not output.strip():
        fail('error: -o "": give the output folder', EXIT_CASE)
    folder = Path(output) if output is not None else Path("out") / opt_file.stem
    check_output_folder(folder, "-o/--output")
    with warnings.catch_warnings(record=True) as caught, \
            _sweep_exit_codes(folder, "optimization", folder):
        warnings.simplefilter("always")
        try:
            ds = run_optimization(opt_file, folder, workers=workers, scheduler=scheduler,
                                  progress=None if not quiet else False, figures=figures)
        except OptimizeError as err:
            _say_warnings(caught)
            fail(str(err), EXIT_CASE)
    _say_warnings(caught)
    if not quiet:
        _report(json.loads(ds.attrs["summary_json"]), folder)


def _say_warnings(caught) -> None:
    seen = set()
    for w in caught:
        text = str(w.message)
        if text not in seen and text.startswith("warning:"):
            typer.echo(text, err=True)
            seen.add(text)


def _report(info: dict, folder: Path) -> None:
    """A few lines: the optimum, the confirmations, where the files are."""
    best = info.get("best") or {}
    values = ", ".join(f"{k} = {v:.4g}" for k, v in best.get("variables", {}).items())
    metrics = best.get("metrics", {})
    shown = ", ".join(f"{k} = {metrics[k]:.4g}" for k in
                      dict.fromkeys(info["goal"] + ["Ct", "eta_actuator", "A_star"])
                      if metrics.get(k) is not None)
    counts = info["evaluations"]
    typer.echo(f"optimize {info['name']}: best ({best.get('model')}): {values}: {shown}",
               err=True)
    for pair in info.get("confirmations", [])[:10]:
        diff = pair["relative_difference_linear_minus_nonlinear"]
        text = ", ".join(f"{k} {v:+.0%}" for k, v in diff.items() if v is not None)
        typer.echo(f"  confirmed {', '.join(f'{k} = {v:.3g}' for k, v in pair['variables'].items())}: "
                   f"linear - nonlinear: {text or pair.get('nonlinear_error', '')}", err=True)
    if info.get("front"):
        typer.echo(f"  Pareto front: {len(info['front'])} designs (front.json)", err=True)
    typer.echo(f"  {counts['total']} evaluations (run: {counts['run']}, reused: "
               f"{counts['reused']}) in {counts['wall_time_s']:.1f} s -> {folder}/best.toml",
               err=True)
