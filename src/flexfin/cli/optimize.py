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
from flexfin.cli.sweep import (
    ConnectTimeoutOption,
    _no_workers_with_scheduler,
    _sweep_exit_codes,
)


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
    connect_timeout: ConnectTimeoutOption = 5.0,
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
    from flexfin.fast_start import defer_dask_probe, defer_numpy_f2py

    defer_numpy_f2py()  # scipy's import would load it for nothing (fast_start.py)
    if scheduler is None:  # evaluated here and in local workers: no dask array
        defer_dask_probe()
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
                                  progress=None if not quiet else False, figures=figures,
                                  connect_timeout=connect_timeout)
        except OptimizeError as err:
            _say_warnings(caught)
            fail(str(err), EXIT_CASE)
    _say_warnings(caught)
    if not quiet:
        _report(json.loads(ds.attrs["summary_json"]), folder, ds.attrs.get("budget_split"))


def _say_warnings(caught) -> None:
    seen = set()
    for w in caught:
        text = str(w.message)
        if text not in seen and text.startswith("warning:"):
            typer.echo(text, err=True)
            seen.add(text)


def _report(info: dict, folder: Path, split: str | None = None) -> None:
    """The summary in words (flexfin.optimize.report)."""
    from flexfin.optimize.report import summary_lines

    for line in summary_lines(info, folder, split):
        typer.echo(line, err=True)
