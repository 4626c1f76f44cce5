"""``flexfin sweep``: a grid of cases, locally or on a Dask cluster."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated, Optional

import typer

from flexfin.cli.app import app
from flexfin.cli.common import (
    EXIT_CASE,
    EXIT_INTERRUPTED,
    EXIT_OUTPUT,
    EXIT_SCHEDULER,
    EXIT_SIMULATION,
    fail,
    sigterm_as_interrupt,
)
from flexfin.cli.outputs import check_output_folder
from flexfin.errors import CaseError

# --connect-timeout of the commands that take --scheduler (sweep, optimize,
# figures, validate).
ConnectTimeoutOption = Annotated[float, typer.Option(
    "--connect-timeout", min=0.1, metavar="SECONDS",
    help="With --scheduler: how long to wait for the Dask scheduler to answer "
         "before giving up (exit 4).")]


@app.command()
@sigterm_as_interrupt()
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
    connect_timeout: ConnectTimeoutOption = 5.0,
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
    from flexfin.fast_start import defer_dask_probe, defer_numpy_f2py

    defer_numpy_f2py()  # scipy's import would load it for nothing (fast_start.py)
    if scheduler is None:  # a local sweep makes no dask array: no dask probes
        defer_dask_probe()
    from flexfin.sweep import run_sweep
    from flexfin.sweep.executors import tls_security

    _no_workers_with_scheduler(workers, scheduler)
    if output is not None and not output.strip():
        fail('error: -o "": give the folder of the sweep\'s results', EXIT_CASE)
    folder = Path(output) if output is not None else Path("out") / sweep_file.stem
    check_output_folder(folder, "-o/--output")
    with _sweep_exit_codes(folder, "sweep", folder):
        security = tls_security(scheduler, tls_ca_file, tls_cert, tls_key)
        ds = run_sweep(sweep_file, folder, workers=workers, scheduler=scheduler,
                       progress=False if quiet else None, retry_failed=retry_failed,
                       security=security, max_cases=max_cases, force=force,
                       connect_timeout=connect_timeout)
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
    """Refuse --workers with --scheduler, and a --scheduler without
    dask.distributed (exit 4), before anything runs."""
    if scheduler is not None and workers is not None:
        fail("error: --workers is for local runs; with --scheduler the cluster's "
             "workers run the cases", EXIT_CASE)
    if scheduler is not None:
        from flexfin.sweep import SchedulerError
        from flexfin.sweep.executors import require_distributed

        try:
            require_distributed()
        except SchedulerError as err:
            fail(str(err), EXIT_SCHEDULER)


# --------------------------------------------------------------------------
