"""Sweeps: a grid of cases, run in local processes or on a Dask cluster,
resumable, with one NetCDF file per case and a combined xarray Dataset.

The sweep file, the output folder and the combined Dataset are described in
docs/sweeps.md; running on local cores or a cluster in docs/cluster.md.

One module per concept:

* :mod:`~flexfin.sweep.spec`: the sweep file (pydantic models, reading, refusals);
* :mod:`~flexfin.sweep.plan`: every grid point as a validated case, case ids;
* :mod:`~flexfin.sweep.store`: the output folder (manifest, lock, temporary
  files) and provenance;
* :mod:`~flexfin.sweep.task`: one case as a worker runs it;
* :mod:`~flexfin.sweep.executors`: in-process, local process pool, Dask;
* :mod:`~flexfin.sweep.progress`: the progress bar;
* :mod:`~flexfin.sweep.dataset`: :func:`open_sweep`;
* here: :func:`run_sweep`, which ties them together.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from flexfin.sweep.dataset import open_sweep
from flexfin.sweep.errors import (
    DiskFullError,
    SchedulerError,
    SweepError,
    SweepFolderError,
    is_disk_full,
    write_error_text,
)
from flexfin.sweep.executors import connect, quiet_dask_logs, run_tasks
from flexfin.sweep.plan import SweepAxis, SweepCase, SweepPlan, case_id, flatten_set, plan_sweep
from flexfin.sweep.progress import Progress
from flexfin.sweep.spec import (
    MAX_CASES,
    Axis,
    AxisKey,
    Range,
    SweepSpec,
    load_sweep,
)
from flexfin.sweep.store import (
    cases_to_run,
    check_folder,
    folder_lock,
    git_commit,
    make_folder,
    remove_temp_files,
    write_manifest,
)
from flexfin.sweep.task import Task, run_linear

# NOTE: numpy, xarray and the solver are imported inside functions, in every
# module of this package. A local worker process imports the package first,
# and must set its thread counts (NUMBA_NUM_THREADS, OMP_NUM_THREADS, ...)
# before numpy or numba load.

__all__ = [
    "SweepError",
    "SweepFolderError",
    "DiskFullError",
    "SchedulerError",
    "MAX_CASES",
    "Range",
    "AxisKey",
    "Axis",
    "SweepSpec",
    "SweepAxis",
    "SweepCase",
    "SweepPlan",
    "load_sweep",
    "plan_sweep",
    "run_sweep",
    "open_sweep",
    "case_id",
    "flatten_set",
    "git_commit",
]


def run_sweep(sweep: str | os.PathLike | Mapping[str, Any] | SweepSpec,
              out_dir: str | os.PathLike, workers: int | None = None,
              scheduler: str | None = None, progress: bool | None = None, *,
              retry_failed: bool = False, connect_timeout: float = 5.0,
              base_dir: str | os.PathLike | None = None,
              runner: Callable[[Any], Any] | None = None,
              security: Any = None, max_cases: int | None = MAX_CASES,
              force: bool = False):
    """Run every case of a sweep not yet done in ``out_dir``; return
    :func:`open_sweep` of it.

    Parameters
    ----------
    sweep : a sweep file, a dict as read from one, or a :class:`SweepSpec`.
    out_dir : the sweep's folder (created); rerunning into it resumes. It
        must be new, empty, or this sweep's (see docs/sweeps.md).
    workers : local worker processes; default one per core (at most one per
        case); 0 runs the cases in this process. Ignored with ``scheduler``.
    scheduler : a Dask scheduler address (``tcp://HOST:PORT``,
        ``tls://HOST:PORT``) or scheduler file; the cases then run on that
        cluster, one task each.
    progress : a tqdm bar on stderr; None shows it only on a terminal.
    retry_failed : also rerun cases that failed with a simulation error.
    connect_timeout : seconds to reach the scheduler before SchedulerError.
    base_dir : where a relative ``base`` is, for a dict or spec.
    runner : what runs a case (default :func:`flexfin.simulation.loop.simulate`,
        or :func:`flexfin.sweep.task.run_linear` for ``solver = "linear"``):
        a picklable module-level function of a Case that returns a Result.
    security : a :class:`distributed.security.Security` for a ``tls://``
        scheduler; None takes Dask's configuration (``distributed.comm.tls``).
    max_cases : the most grid points accepted (None: no limit).
    force : write into a folder that holds another sweep (its manifest is
        replaced; its case files stay).

    The whole grid is validated before anything runs (:class:`SweepError`);
    a failing case is recorded and does not stop the others; a full disk
    stops the sweep (:class:`DiskFullError`). The returned Dataset's attrs
    ``cases_run``, ``cases_reused`` and ``cases_kept_failed`` say what this
    call did.
    """
    if isinstance(out_dir, str) and not out_dir.strip():
        raise SweepFolderError('sweep error: the output folder is "": give a folder name')
    plan = plan_sweep(sweep, base_dir=base_dir, max_cases=max_cases)
    if runner is None and plan.spec.solver == "linear":
        runner = run_linear
    if workers is not None and workers < 0:
        raise SweepError(f"sweep error: workers = {workers}: must be >= 0")
    client = connect(scheduler, connect_timeout, security) if scheduler else None
    folder = Path(out_dir)
    try:
        make_folder(folder)
        check_folder(folder, plan, force)  # before the lock file is made there
        with folder_lock(folder):
            tasks, reused, kept = _prepare(plan, folder, runner, retry_failed, force)
            _run(tasks, reused + kept, plan.name, folder, client, workers, progress)
    finally:
        if client is not None:
            with contextlib.suppress(Exception), quiet_dask_logs():
                client.close(timeout=5)
    result = open_sweep(folder)
    result.attrs.update({"cases_run": len(tasks), "cases_reused": reused,
                         "cases_kept_failed": kept})
    return result


def _run(tasks: list[Task], skipped: int, name: str, folder: Path, client, workers,
         progress) -> None:
    """Run the tasks with a progress bar; after a local run that stopped
    (a full disk, Ctrl-C), remove what its stopped workers left."""
    bar = Progress(len(tasks), skipped, progress, desc=name)
    try:
        run_tasks(tasks, bar, client=client, workers=workers)
    except BaseException:
        if client is None:  # our workers are gone
            remove_temp_files(folder)
        raise
    finally:
        bar.close()


def _prepare(plan: SweepPlan, folder: Path, runner, retry_failed: bool,
             force: bool) -> tuple[list[Task], int, int]:
    """Check the folder again (we hold its lock now), clear what a killed
    run left, write the manifest; the tasks to run, cases done, failures kept."""
    check_folder(folder, plan, force)
    remove_temp_files(folder)
    try:
        write_manifest(folder, plan)
    except OSError as err:
        error = DiskFullError if is_disk_full(err) else SweepFolderError
        raise error(f"sweep error: cannot write the manifest into {folder}: "
                    f"{write_error_text(err)}") from None
    todo, reused, kept = cases_to_run(plan, folder, retry_failed)
    return _tasks(plan, todo, folder, runner), reused, kept


def _tasks(plan: SweepPlan, todo: Sequence[SweepCase], folder: Path,
           runner: Callable[[Any], Any] | None) -> list[Task]:
    """What the workers get: each case's TOML, the folder, the attributes its file gets."""
    absolute = str(folder.resolve())
    return [Task(id=c.id, case_toml=c.case_toml, folder=absolute, runner=runner,
                 attrs={"sweep_name": plan.name, "sweep_case_id": c.id,
                        "sweep_index_json": json.dumps(list(c.index)),
                        "sweep_values_json": json.dumps(c.values),
                        "sweep_updates_json": json.dumps(c.updates)})
            for c in todo]
