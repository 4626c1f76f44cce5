"""Evaluating designs, cached on disk.

Every evaluated design is one line of ``evaluations.jsonl`` in the output
folder (case id, model, variables, metrics or the failure): the search's
memory. A rerun into the same folder reads it back, and the seeded search
then asks for the same designs in the same order, so a killed optimization
resumes where it stopped. Nonlinear evaluations run through the sweep's
executors (local process pool or Dask, :func:`flexfin.sweep.executors.run_tasks`)
and leave one NetCDF per case in ``cases/``, named by the case's id as in a
sweep folder; a case whose file is there is never run again.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from flexfin.errors import CaseError

__all__ = ["Evaluation", "EvaluationStore", "Evaluator", "JOURNAL", "CASES"]

JOURNAL = "evaluations.jsonl"
CASES = "cases"


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """One design as a model saw it."""

    id: str                          # case id (hash of the case TOML and the model)
    model: str                       # "linear" | "nonlinear"
    values: dict[str, float | int]   # variable name -> case value
    status: str                      # "done" | "failed" (solver) | "invalid" (case refused)
    #                                  | "crashed" (its worker died: rerun next time)
    metrics: dict[str, float]
    error: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "done"

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), allow_nan=True)


class EvaluationStore:
    """The journal of evaluations (``folder/evaluations.jsonl``), or memory
    only when ``folder`` is None."""

    def __init__(self, folder: Path | None):
        self.folder = folder
        self._known: dict[tuple[str, str], Evaluation] = {}
        if folder is not None and (folder / JOURNAL).exists():
            for line in (folder / JOURNAL).read_text(encoding="utf-8").splitlines():
                try:
                    data = json.loads(line)
                    ev = Evaluation(**data)
                except (ValueError, TypeError):
                    continue  # a line cut by a kill: evaluated again
                self._known[(ev.model, ev.id)] = ev

    def get(self, model: str, case_id: str) -> Evaluation | None:
        return self._known.get((model, case_id))

    def add(self, evaluations: Sequence[Evaluation]) -> None:
        new = [ev for ev in evaluations
               if (ev.model, ev.id) not in self._known and ev.status != "crashed"]
        for ev in new:
            self._known[(ev.model, ev.id)] = ev
        if self.folder is not None and new:
            append_lines(self.folder / JOURNAL, "".join(ev.to_json() + "\n" for ev in new))

    def __len__(self) -> int:
        return len(self._known)


def append_lines(path: Path, text: str) -> None:
    """Append whole lines to ``path``, never through a symbolic link
    (``O_NOFOLLOW``); a write that fails (a full disk) is cut back to the
    file's former end, so no half line is left for the next append to
    glue onto."""
    import os

    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags, 0o644)
    try:
        end = os.fstat(fd).st_size
        data = text.encode("utf-8")
        try:
            while data:
                data = data[os.write(fd, data):]
        except OSError:
            os.ftruncate(fd, end)
            raise
    finally:
        os.close(fd)


def _finite_metrics(metrics: Mapping[str, Any]) -> dict[str, float]:
    """The finite numeric metrics (an undefined one, e.g. eta at Cp <= 0, is
    left out: a goal or constraint that needs it ranks the design as failed)."""
    return {k: float(v) for k, v in metrics.items()
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)}


class Evaluator:
    """Evaluates batches of designs of a problem by one model, through the
    store; counts what it ran and what it reused."""

    def __init__(self, problem, store: EvaluationStore, *, workers: int | None = None,
                 client=None, progress: bool = False, budget=None, monitor=None):
        self.problem = problem
        self.store = store
        self.workers = workers
        self.client = client
        self.progress = progress
        # budget: a flexfin.optimize.budget.Budget (None: no limit), charged
        # before a batch runs; monitor: the SearchProgress bar (or None)
        self.budget = budget
        self.monitor = monitor
        self.ran = {"linear": 0, "nonlinear": 0}
        self.reused = {"linear": 0, "nonlinear": 0}
        self.seconds = {"linear": 0.0, "nonlinear": 0.0}

    # -- one batch -----------------------------------------------------
    def evaluate(self, designs: Sequence[Mapping[str, float | int]], model: str) -> list[Evaluation]:
        """The evaluations of ``designs`` (variable name -> value) by
        ``model``, in order; new ones are run (nonlinear ones in parallel).

        Every design asked counts against the budget (BudgetSpent, nothing
        run, when the batch would exceed it), whether run or read back.
        """
        from flexfin.sweep.plan import case_id

        if self.budget is not None:
            self.budget.charge(model, len(designs))
        start = time.perf_counter()
        out: list[Evaluation | tuple[str, dict]] = []
        todo: dict[str, tuple[dict, Any]] = {}
        for values in designs:
            values = dict(values)
            try:
                case = self.problem.case(values)
            except CaseError as err:
                out.append(Evaluation(id="invalid", model=model, values=values, status="invalid",
                                      metrics={}, error=str(err)))
                continue
            cid = case_id(case.to_toml(), model)
            known = self.store.get(model, cid)
            if known is not None:
                self.reused[model] += 1
                out.append(dataclasses.replace(known, values=values))
                continue
            out.append((cid, values))
            todo.setdefault(cid, (values, case))
        fresh: dict[str, Evaluation] = {}
        if todo:
            run = self._run_linear if model == "linear" else self._run_nonlinear
            fresh = run(todo)
            self.store.add(list(fresh.values()))
            self.ran[model] += len(fresh)
        result = [ev if isinstance(ev, Evaluation)
                  else dataclasses.replace(fresh[ev[0]], values=ev[1])
                  for ev in out]
        seconds = time.perf_counter() - start
        self.seconds[model] += seconds
        if self.monitor is not None:
            self.monitor.evaluated(model, len(designs), seconds, len(fresh))
        return result

    # -- the linear model: in this process, ~15 ms a design ------------
    def _run_linear(self, todo: Mapping[str, tuple[dict, Any]]) -> dict[str, Evaluation]:
        from flexfin.linear import linear_metrics

        out = {}
        for cid, (values, case) in todo.items():
            try:
                metrics = _finite_metrics(linear_metrics(case))
                out[cid] = Evaluation(cid, "linear", values, "done", metrics)
            except (CaseError, ArithmeticError, ValueError, RuntimeError) as err:
                # e.g. a singular system: the design is recorded as failed
                out[cid] = Evaluation(cid, "linear", values, "failed", {},
                                      f"{type(err).__name__}: {err}")
        return out

    # -- the time-domain solver: the sweep's executors -----------------
    def _run_nonlinear(self, todo: Mapping[str, tuple[dict, Any]]) -> dict[str, Evaluation]:
        from flexfin.results.result import read_summary
        from flexfin.sweep.executors import run_tasks
        from flexfin.sweep.progress import Progress
        from flexfin.sweep.store import read_error
        from flexfin.sweep.task import Task

        folder = self._cases_folder()
        tasks = []
        for cid, (values, case) in todo.items():
            if read_summary(folder / f"{cid}.nc", cid) is not None:
                continue  # run before a kill, not yet in the journal
            record = read_error(folder / f"{cid}.error.json")
            if record is not None and record.get("kind") in ("simulation", "error"):
                continue  # failed for good (the sweep's rule): not rerun
            tasks.append(Task(id=cid, case_toml=case.to_toml(), folder=str(folder.resolve()),
                              attrs={"sweep_name": self.problem.name, "sweep_case_id": cid,
                                     "sweep_values_json": json.dumps(values),
                                     "sweep_updates_json": json.dumps(
                                         self.problem.updates(values))}))
        if tasks:
            # under the optimization's bar, each finished case moves it
            bar = self.monitor.case_bar() if self.monitor is not None else \
                Progress(len(tasks), 0, self.progress, desc=f"{self.problem.name} nonlinear")
            try:
                run_tasks(tasks, bar, client=self.client, workers=self.workers)
            finally:
                bar.close()
        out = {}
        for cid, (values, _case) in todo.items():
            summary = read_summary(folder / f"{cid}.nc", cid)
            if summary is not None:
                metrics = {k: v for k, v in summary.items() if math.isfinite(v)}
                out[cid] = Evaluation(cid, "nonlinear", values, "done", metrics)
                continue
            record = read_error(folder / f"{cid}.error.json") or {}
            status = "failed" if record.get("kind") in ("simulation", "error") else "crashed"
            out[cid] = Evaluation(cid, "nonlinear", values, status, {},
                                  str(record.get("message", "no result"))[:300])
        return out

    def _cases_folder(self) -> Path:
        if self.store.folder is None:
            raise CaseError("optimizer.model", self.problem.model,
                            "nonlinear evaluations need an output folder (out_dir)")
        folder = self.store.folder / CASES
        folder.mkdir(exist_ok=True)
        return folder
