"""The evaluation budget: ``[optimizer] budget`` is a hard limit on the
number of evaluations (designs asked of a model, a design asked twice
counted twice), split before the search starts and enforced at the one
place designs are evaluated (:meth:`Budget.charge`).

The split (docs/optimize.md, "Budget"):

* ``linear`` / ``nonlinear``: every evaluation is of that model; a scalar
  goal gets one DE run of ``budget``, a Pareto pair ``pareto_points + 2``
  runs of ``budget // runs`` each.
* ``linear-then-nonlinear``: ``budget`` counts the evaluations of both
  models. The time-domain confirmations are set aside first: at most
  ``confirm`` per round, plus (scalar goal) a stencil of 2 per variable in
  every round that a corrected one follows,

      N_nonlinear = confirm (refine + 1) + 2 n refine,

  and the rest, ``budget - N_nonlinear``, is the linear model's: the
  stencils' linear evaluations (2 n refine) and the searches, split evenly
  over the ``refine + 1`` rounds.

A DE run of population P (designs per generation) and share B makes
P (1 + maxiter) <= B evaluations with ``maxiter = B // P - 1``; a share
below one population is refused before anything runs (one line naming
``optimizer.budget`` and the smallest budget that works).
"""

from __future__ import annotations

import dataclasses
import math

from flexfin.optimize.problem import Problem
from flexfin.optimize.spec import OptimizeError

__all__ = ["BudgetPlan", "Budget", "BudgetSpent", "plan_budget", "population_size",
           "generations"]


class BudgetSpent(Exception):
    """Raised inside a search when its next batch would exceed the budget
    (caught by the search, which then stops: never seen by a user)."""


def population_size(problem: Problem) -> tuple[int, int]:
    """(scipy's popsize multiplier, designs per generation): the file's
    ``population`` or max(10, 5 n) designs for n variables."""
    n = len(problem.variables)
    wanted = problem.spec.optimizer.population or max(10, 5 * n)
    multiplier = max(1, math.ceil(wanted / n))
    return multiplier, multiplier * n


def generations(share: int, size: int) -> int:
    """DE's ``maxiter`` for a run of at most ``share`` evaluations with
    ``size`` designs per generation: size (1 + maxiter) <= share."""
    return share // size - 1


@dataclasses.dataclass(frozen=True)
class BudgetPlan:
    """How ``budget`` is split: the limit per model, and each DE run's share."""

    budget: int
    limits: dict[str, int]       # model -> most evaluations of it
    search_share: int            # evaluations of one round's search (all its DE runs)
    run_share: int               # evaluations of one DE run
    runs: int                    # DE runs per round (Pareto: pareto_points + 2)
    rounds: int                  # linear-then-nonlinear: refine + 1
    stencil: int                 # linear-then-nonlinear: stencil designs per refined round

    def describe(self) -> str:
        """The split in words (printed by ``flexfin optimize`` and in the docs)."""
        runs = f"{self.runs} DE runs of <= {self.run_share}" if self.runs > 1 \
            else f"DE <= {self.run_share}"
        if "nonlinear" in self.limits and "linear" in self.limits:
            return (f"budget {self.budget}: <= {self.limits['nonlinear']} time-domain "
                    f"confirmations, <= {self.limits['linear']} linear evaluations "
                    f"({self.rounds} rounds, each {runs}"
                    f"{f', {self.stencil} stencil' if self.stencil else ''})")
        (model, limit), = self.limits.items()
        name = "time-domain runs" if model == "nonlinear" else "linear evaluations"
        return f"budget {self.budget}: <= {limit} {name} ({runs})"


def plan_budget(problem: Problem) -> BudgetPlan:
    """The split of ``problem``'s budget (module docstring); OptimizeError
    when a DE run's share would be below one population."""
    opt = problem.spec.optimizer
    n = len(problem.variables)
    _mult, size = population_size(problem)
    runs = opt.pareto_points + 2 if problem.pareto else 1
    staged = problem.model == "linear-then-nonlinear"
    rounds = 1 + (opt.refine if staged else 0)
    stencil = 2 * n if staged and not problem.pareto and rounds > 1 else 0
    if staged:
        nonlinear = opt.confirm * rounds + stencil * (rounds - 1)
        linear = opt.budget - nonlinear
        search = (linear - stencil * (rounds - 1)) // rounds
        limits = {"linear": linear, "nonlinear": nonlinear}
        smallest = nonlinear + stencil * (rounds - 1) + rounds * runs * size
    else:
        search = opt.budget
        limits = {problem.model: opt.budget}
        smallest = runs * size
    share = search // runs if search > 0 else 0
    if share < size:
        what = (f"{rounds} rounds of {runs} DE run(s) of one population ({size} designs) "
                f"and {limits.get('nonlinear', 0)} time-domain confirmations" if staged
                else f"{runs} DE run(s) of one population ({size} designs) each")
        raise OptimizeError(f"optimize error: {problem.source}: optimizer.budget = "
                            f"{opt.budget}: must be >= {smallest} for this problem ({what}); "
                            "raise it, or lower population, pareto_points, confirm or refine")
    return BudgetPlan(opt.budget, limits, search, share, runs, rounds, stencil)


class Budget:
    """Evaluations charged so far, per model, against the plan's limits."""

    def __init__(self, plan: BudgetPlan):
        self.plan = plan
        self.used = {model: 0 for model in plan.limits}

    def remaining(self, model: str) -> int:
        return self.plan.limits.get(model, 0) - self.used.get(model, 0)

    def charge(self, model: str, count: int) -> None:
        """Count ``count`` evaluations of ``model``; BudgetSpent (nothing
        counted) when they would exceed its limit."""
        if count > self.remaining(model):
            raise BudgetSpent(f"{count} {model} evaluations asked, {self.remaining(model)} left")
        self.used[model] = self.used.get(model, 0) + count

    @property
    def total_used(self) -> int:
        return sum(self.used.values())
