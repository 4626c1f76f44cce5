""":func:`optimize`: read the file, check the problem, search (resuming
from the folder's journal), confirm, write the folder, return the history."""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from flexfin.optimize.budget import Budget, plan_budget
from flexfin.optimize.evaluate import EvaluationStore, Evaluator
from flexfin.optimize.output import (
    check_folder,
    history_dataset,
    summary,
    write_manifest,
    write_outputs,
)
from flexfin.optimize.problem import Problem, build_problem, passive_mass_ratio
from flexfin.optimize.progress import SearchProgress
from flexfin.optimize.search import run_search
from flexfin.optimize.spec import OptimizeError, OptimizeSpec, parse_spec, read_optimize_file

__all__ = ["optimize", "load_problem", "InfeasibleError", "OptimizeWarning"]

MASS_WARNING = 0.005
"""Passive mass per unit length over rho c above which the paper's eta (and
Cp) differ from the energy efficiency by more than ~2 %."""


class OptimizeWarning(UserWarning):
    """An objective that an optimizer would exploit (the paper's eta on a
    foil whose passive parts have mass)."""


class InfeasibleError(OptimizeError):
    """No evaluated design met the constraints; ``dataset`` holds the
    history, the folder the closest design (summary.json)."""

    def __init__(self, message: str, dataset=None):
        super().__init__(message)
        self.dataset = dataset


def load_problem(spec: str | os.PathLike | Mapping[str, Any] | OptimizeSpec,
                 base_dir: str | os.PathLike | None = None) -> tuple[Problem, str]:
    """(the checked Problem, the spec's TOML text); nothing runs."""
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        parsed, text = read_optimize_file(path)
        folder = Path(base_dir) if base_dir is not None else path.parent
        return build_problem(parsed, str(path), folder), text
    import tomli_w

    parsed = parse_spec(spec, "<spec>")
    text = tomli_w.dumps(parsed.model_dump(mode="python", exclude_none=True))
    folder = Path(base_dir) if base_dir is not None else Path.cwd()
    return build_problem(parsed, "<spec>", folder), text


def _efficiency_warnings(problem: Problem) -> list[str]:
    """Warn when the goal or a constraint reads the paper's eta / Cp on a
    foil with massive passive parts (docs/studies/efficiency.md)."""
    used = {m for m in problem.goal + tuple(c.metric for c in problem.constraints)
            if m in ("eta", "Cp", "Cp_prime")}
    if not used:
        return []
    ratio = passive_mass_ratio(problem.base)
    if ratio <= MASS_WARNING:
        return []
    names = ", ".join(sorted(used))
    return [f"warning: {problem.source}: the objective uses {names} on a foil whose passive "
            f"parts have mass (m/(rho c) = {ratio:.3g}): the paper's Cp leaves out the power "
            "spent through their inertia, so an optimizer can exploit it; use eta_actuator "
            "and Cp_actuator (the energy efficiency)"]


def optimize(spec: str | os.PathLike | Mapping[str, Any] | OptimizeSpec,
             out_dir: str | os.PathLike | None = None, *, workers: int | None = None,
             scheduler: str | None = None, progress: bool | None = False,
             base_dir: str | os.PathLike | None = None, figures: bool = True,
             connect_timeout: float = 5.0, security: Any = None):
    """Run an optimization (docs/optimize.md); return the history Dataset.

    Parameters
    ----------
    spec : an optimization file, a dict as read from one, or an OptimizeSpec.
    out_dir : the output folder (new, empty, or this optimization's: a rerun
        resumes from its journal). None: a temporary folder, removed after.
    workers, scheduler : where nonlinear evaluations run (as run_sweep).
    progress : a bar on stderr (designs of the budget, the best so far, the
        time left); None: only when stderr is a terminal.
    figures : write front.png and deflection.png.

    The Dataset has dim ``evaluation`` (every evaluation in order: the
    variables, the metrics, ``model``, ``phase``, ``run``, ``generation``,
    ``status``, ``feasible``, ``violation``, ``case_id``) and attrs
    ``summary_json`` (what summary.json holds) and ``best_json``.
    Raises OptimizeError (bad input, one line), InfeasibleError (after the
    search: no design met the constraints, with the closest one).
    """
    problem, text = load_problem(spec, base_dir)
    plan_budget(problem)  # a budget too small for one population: refused before any work
    notes = _efficiency_warnings(problem)
    for note in notes:
        warnings.warn(note, OptimizeWarning, stacklevel=2)
    with contextlib.ExitStack() as stack:
        if out_dir is None:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="flexfin-opt-")))
        else:
            folder = Path(out_dir)
        return _optimize_into(problem, text, folder, notes, workers, scheduler, progress,
                              figures, connect_timeout, security)


def _optimize_into(problem: Problem, text: str, folder: Path, notes: list[str], workers,
                   scheduler, progress, figures: bool, connect_timeout: float, security):
    import json

    from flexfin.sweep.errors import SweepFolderError
    from flexfin.sweep.executors import connect
    from flexfin.sweep.store import folder_lock, make_folder, remove_temp_files

    if workers is not None and workers < 0:
        raise OptimizeError(f"optimize error: workers = {workers}: must be >= 0")
    try:
        make_folder(folder)
    except SweepFolderError as err:
        raise SweepFolderError(str(err).replace("sweep error", "optimize error")) from None
    check_folder(folder)
    client = None
    if scheduler and problem.model != "linear":
        client = connect(scheduler, connect_timeout, security)
    start = time.perf_counter()
    try:
        with folder_lock(folder):
            if (folder / "cases").is_dir():
                remove_temp_files(folder / "cases")
            write_manifest(folder, problem, text)
            store = EvaluationStore(folder)
            budget = Budget(plan_budget(problem))
            monitor = SearchProgress(budget, progress, desc=problem.name)
            evaluator = Evaluator(problem, store, workers=workers, client=client,
                                  progress=bool(progress), budget=budget, monitor=monitor)
            try:
                outcome = run_search(problem, evaluator)
            finally:
                monitor.close()
            counts = {"run": evaluator.ran, "reused": evaluator.reused,
                      "seconds": {k: round(v, 3) for k, v in evaluator.seconds.items()},
                      "total": len(outcome.records),
                      "wall_time_s": round(time.perf_counter() - start, 3)}
            info = summary(problem, outcome, counts, notes)
            attrs = {"name": problem.name, "model": problem.model,
                     "goal": json.dumps(list(problem.goal)),
                     "constraints": json.dumps([str(c) for c in problem.constraints]),
                     "summary_json": json.dumps(info), "best_json": json.dumps(info["best"]),
                     "budget_split": budget.plan.describe(), "folder": str(folder)}
            dataset = history_dataset(problem, outcome, attrs)
            write_outputs(folder, problem, outcome, info, dataset)
            if figures:
                _figures(folder, problem, outcome, dataset)
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
    if not outcome.feasible:
        raise InfeasibleError(_infeasible_message(problem, outcome), dataset)
    return dataset


def _infeasible_message(problem: Problem, outcome) -> str:
    cons = ", ".join(str(c) for c in problem.constraints)
    closest = outcome.closest
    where = f"optimize error: {problem.source}: no design met the constraints ({cons}) in " \
            f"{len(outcome.records)} evaluations"
    if closest is None:
        return where + "; every evaluation failed (see summary.json)"
    ev = closest.evaluation
    values = ", ".join(f"{k} = {v:.4g}" for k, v in ev.values.items())
    got = ", ".join(f"{c.metric} = {ev.metrics[c.metric]:.4g}" for c in problem.constraints
                    if c.metric in ev.metrics)
    return f"{where}; the closest ({ev.model}): {values} with {got} (summary.json \"closest\")"


def _figures(folder: Path, problem: Problem, outcome, dataset) -> None:
    from flexfin.optimize.figures import paper_designs, plot_deflection, plot_front

    metrics = problem.goal + tuple(c.metric for c in problem.constraints)
    efficiency = "eta" if "eta" in metrics and "eta_actuator" not in metrics else "eta_actuator"
    best = outcome.best.evaluation if outcome.best is not None else None
    model = best.model if best is not None else problem.search_model
    paper = paper_designs(problem.base, model)
    goal = " and ".join(f"{'max' if s > 0 else 'min'} {g}"
                        for g, s in zip(problem.goal, problem.senses))
    cons = "; ".join(str(c) for c in problem.constraints)
    title = f"{problem.name}: {goal}{'; ' + cons if cons else ''} ({problem.model})"
    plot_front(folder / "front.png", dataset, [r.evaluation.id for r in outcome.front],
               best.id if best is not None else None, efficiency, paper, title)
    if best is not None and problem.case(best.values).hinges:
        values = ", ".join(f"{k} = {v:.3g}" for k, v in best.values.items())
        run_file = folder / "cases" / f"{best.id}.nc" if best.model == "nonlinear" else None
        plot_deflection(folder / "deflection.png", problem.case(best.values),
                        f"optimum ({values}), {best.model} model", run_file)
