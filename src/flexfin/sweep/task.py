"""One case as a worker runs it: a :class:`Task` (plain data, cheap to send
to a spawned process or a Dask worker), :func:`run_case_task` (the workers'
entry point, found by its name when unpickled), and the ``.error.json``
record of a case that failed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import math
import os
import socket
import time
import traceback
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexfin._version import __version__
from flexfin.errors import FlexfinWarning, SimulationError
from flexfin.results.result import read_summary
from flexfin.sweep.errors import is_disk_full, write_error_text
from flexfin.sweep.plan import case_from_toml
from flexfin.sweep.store import git_state, write_atomic

__all__ = ["Task", "run_case_task", "keep_outcome", "error_record", "record_failure",
           "crash_outcome"]


@dataclasses.dataclass(frozen=True)
class Task:
    """What a worker needs for one case: plain data, cheap to send anywhere."""

    id: str
    case_toml: str
    folder: str
    attrs: dict[str, str]
    runner: Callable[[Any], Any] | None = None

    @property
    def nc_path(self) -> Path:
        return Path(self.folder) / f"{self.id}.nc"

    @property
    def error_path(self) -> Path:
        return Path(self.folder) / f"{self.id}.error.json"

    def staged_path(self, stage: str) -> Path:
        """Where a worker of the run ``stage`` writes this case's result: a
        temporary name (``case-<id>.nc.<stage>.tmp``), made the case file by
        the sweep holding the folder's lock (:func:`keep_outcome`), removed
        by the next run otherwise (:func:`flexfin.sweep.store.remove_temp_files`)."""
        return Path(self.folder) / f"{self.id}.nc.{stage}.tmp"


def error_record(task: Task, kind: str, err: BaseException | None, message: str,
                 tb: str = "", wall_time: float = math.nan) -> dict[str, Any]:
    """The ``.error.json`` record of a failed case (``kind``: "simulation",
    "error" or "crash"; see docs/sweeps.md)."""
    commit, _ = git_state()
    return {"id": task.id, "status": "failed", "kind": kind,
            "error_type": type(err).__name__ if err is not None else "",
            "message": message, "traceback": tb,
            "values": json.loads(task.attrs.get("sweep_values_json", "{}")),
            "host": socket.gethostname(), "pid": os.getpid(),
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "wall_time_s": wall_time if math.isfinite(wall_time) else None,
            "flexfin_version": __version__, "git_commit": commit}


def record_failure(task: Task, record: dict[str, Any]) -> dict[str, Any]:
    """Write the record next to the case's result (best effort); return it."""
    with contextlib.suppress(OSError):
        write_atomic(task.error_path, json.dumps(record, indent=1))
    return record


def run_linear(case):
    """One case by the linear frequency-domain model, as a
    :class:`~flexfin.results.result.Result` (a sweep's ``solver = "linear"``): the
    metrics of ``flexfin run`` plus each hinge's ``deflection_amplitude_<i>``
    [rad] and ``deflection_phase_deg_<i>``; info ``steps = 0``."""
    from flexfin.linear import linear_metrics, solve_linear
    from flexfin.results.result import Result

    start = time.perf_counter()
    result = solve_linear(case)
    metrics = linear_metrics(case, result)
    info = {"cycles": 0.0, "steps": 0, "fsi_iterations_mean": 0.0,
            "wall_time_s": time.perf_counter() - start, "solver": "linear"}
    return Result(metrics=metrics, info=info, dataset=result.to_dataset())


def run_case_task(task: Task, stage: str | None = None) -> dict[str, Any]:
    """Run one case and write its .nc (or its .error.json); return a summary.

    Never raises for a failure of the case itself: every Exception becomes
    an error record, so one case never stops the others.

    With a ``stage`` (a Dask worker, which may outlive the sweep that sent
    it the case) nothing final is written here: the result goes to
    :meth:`Task.staged_path` (the outcome says ``"staged": True``) and a
    failure's record is only returned; the sweep, holding the folder lock,
    keeps them (:func:`keep_outcome`). A worker that finishes after the
    sweep stopped so leaves only a temporary file, which no resume takes
    for a finished case.
    """
    done = read_summary(task.nc_path, task.id)
    if done is not None:  # already there (a rerun after a lost pool): keep it
        return {"id": task.id, "status": "done", "metrics": done, "reused": True}
    start = time.perf_counter()
    try:
        case = case_from_toml(task.case_toml)
        if task.runner is not None:
            runner = task.runner
        else:
            from flexfin.simulation.loop import simulate

            # No per-case bar: drawn by a worker on the sweep's terminal it
            # would overwrite the sweep's own bar (sweep/progress.py).
            runner = functools.partial(simulate, progress=False)
            if case.swim is not None and not case.speed_given:
                from flexfin.linear import swim_start

                # A swimmer without fluid.speed starts at the linear model's
                # speed (or at f c where it has none); the file's start_speed says which.
                case = swim_start(case)
        # The sweep's Dataset holds `periodic` per case; a warning printed by
        # a worker would only break the sweep's progress bar.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FlexfinWarning)
            result = runner(case)
    except Exception as err:
        kind = "simulation" if isinstance(err, SimulationError) else "error"
        record = error_record(task, kind, err, f"{type(err).__name__}: {err}",
                              traceback.format_exc(limit=20), time.perf_counter() - start)
        return record if stage else record_failure(task, record)
    target = task.staged_path(stage) if stage else task.nc_path
    try:
        commit, dirty = git_state()
        result.dataset.attrs.update(task.attrs)
        # The id the file is named by: a resume checks it (results.read_summary).
        result.dataset.attrs.update({"sweep_case_id": task.id, "case_toml": task.case_toml,
                                     "flexfin_version": __version__,
                                     "git_commit": commit, "git_dirty": dirty,
                                     "sweep_host": socket.gethostname()})
        result.to_netcdf(target)
    except Exception as err:  # cannot write: retried on the next run
        message = f"cannot write {target}: {write_error_text(err)}"
        record = error_record(task, "crash", err, message, traceback.format_exc(limit=20),
                              time.perf_counter() - start)
        if is_disk_full(err):  # the sweep stops (every case would fail so): nothing written
            return record | {"disk_full": message}
        return record if stage else record_failure(task, record)
    metrics = {k: float(v) for k, v in result.metrics.items()}
    info = {k: v for k, v in result.info.items() if isinstance(v, (int, float))}
    outcome = {"id": task.id, "status": "done", "metrics": metrics | info}
    if stage:
        return outcome | {"staged": True}
    with contextlib.suppress(OSError):
        task.error_path.unlink()
    return outcome


def keep_outcome(task: Task, outcome: dict[str, Any], stage: str) -> dict[str, Any]:
    """Make a staged outcome of :func:`run_case_task` final: the sweep that
    holds the folder lock renames the staged result to the case file (and
    removes an old error record), or writes the failure's record. A staged
    file that is gone (removed by hand) leaves the case to the next run."""
    outcome = dict(outcome)
    if outcome.pop("staged", False):
        try:
            os.replace(task.staged_path(stage), task.nc_path)
        except OSError as err:
            return crash_outcome(task, err, f"cannot keep the result {task.staged_path(stage)}: "
                                 f"{write_error_text(err)}")
        with contextlib.suppress(OSError):
            task.error_path.unlink()
        return outcome
    if outcome.get("status") == "failed" and not outcome.get("disk_full"):
        return record_failure(task, outcome)
    return outcome  # done before (reused), or a full disk (nothing is written)


def crash_outcome(task: Task, err: BaseException | None, message: str) -> dict[str, Any]:
    """Record a case whose worker died or could not answer (retried next run)."""
    return record_failure(task, error_record(task, "crash", err, message))
