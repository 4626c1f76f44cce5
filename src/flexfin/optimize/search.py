"""The search: scipy's differential evolution on the design box, Deb's
feasibility rules for the constraints, the epsilon-constraint method for a
Pareto pair, and the nonlinear confirmation of linear-model optima.

Why differential evolution (``scipy.optimize.differential_evolution``): the
problems are bounded, few-variable (1-10), multimodal (a one-hinge foil has
a resonance ridge in (lambda, Pi_k); two hinges have two modes) and their
evaluations are batches that run in parallel; DE is a global, derivative-
free, seeded (reproducible) population method whose every generation is one
batch (``workers`` = our evaluator, ``updating = "deferred"``), it takes
integer variables (``integrality``), and scipy is already a dependency and
well kept. A gradient method would need the gradients of a time-domain run,
a Bayesian optimizer another library and its own cost per step.

Constraints: DE minimizes an energy; a feasible design's energy is the
objective (negated to maximize), an infeasible one's 1e6 (1 + its total
relative violation), a failed or invalid case's 1e9. So a feasible design
always beats an infeasible one and of two infeasible ones the less violating
wins: the feasibility rules (Deb 2000; Lampinen 2002) that scipy applies to
its own ``constraints``, here folded into the energy because scipy evaluates
those one design at a time, outside the parallel batch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from flexfin.optimize.budget import (
    BudgetPlan,
    BudgetSpent,
    generations,
    plan_budget,
    population_size,
)
from flexfin.optimize.evaluate import Evaluation, Evaluator
from flexfin.optimize.problem import Problem
from flexfin.optimize.spec import Constraint

__all__ = ["Record", "SearchOutcome", "energy", "violation", "run_search", "nondominated"]

INFEASIBLE = 1e6
FAILED = 1e9


@dataclasses.dataclass(frozen=True)
class Record:
    """One evaluation as the history lists it."""

    phase: str          # "search" | "confirm"
    run: int            # which DE run (Pareto: 0 = goal 1, 1 = goal 2, 2... = epsilon levels)
    generation: int     # DE generation (0 = the initial population); -1 for confirmations
    evaluation: Evaluation
    feasible: bool
    violation: float


@dataclasses.dataclass
class SearchOutcome:
    """What :func:`run_search` found."""

    records: list[Record]
    best: Record | None                  # the optimum (Pareto: the knee of the front)
    front: list[Record]                  # Pareto: the non-dominated feasible designs
    confirmations: list[tuple[Record, Record]]   # (linear, nonlinear) pairs
    feasible: bool
    closest: Record | None               # when nothing is feasible: the least violating
    corrections: dict[str, float] = dataclasses.field(default_factory=dict)


def violation(ev: Evaluation, constraints: Sequence[Constraint]) -> float:
    """Total relative violation of the constraints (inf for a failed case)."""
    if not ev.ok or any(c.metric not in ev.metrics for c in constraints):
        return math.inf
    return float(sum(c.violation(ev.metrics[c.metric]) for c in constraints))


def energy(ev: Evaluation, goal: str, sense: int, constraints: Sequence[Constraint],
           scale: Correction | None = None) -> float:
    """What DE minimizes (module docstring); ``scale``: the linear model's
    correction toward the nonlinear one (:class:`Correction`)."""
    if scale is not None:
        ev = scale.apply(ev)
    v = violation(ev, constraints)
    if not math.isfinite(v) or goal not in ev.metrics or not math.isfinite(ev.metrics[goal]):
        return FAILED
    if v > 0:
        return INFEASIBLE * (1.0 + v)
    return -sense * ev.metrics[goal]


def _differential_evolution(problem: Problem, evaluator: Evaluator, model: str, goal: str,
                            sense: int, constraints: Sequence[Constraint], budget: int,
                            seed: int, run: int, records: list[Record],
                            scale: Correction | None = None) -> None:
    """One seeded DE run of at most ``budget`` evaluations (scipy makes
    size (1 + maxiter) of them; a batch that would pass the evaluator's
    budget stops the run); appends its records."""
    from scipy.optimize import differential_evolution

    multiplier, size = population_size(problem)
    maxiter = generations(budget, size)
    if maxiter < 0:
        return  # not one population left (plan_budget refuses such a file)
    bounds = [v.search_bounds for v in problem.variables]
    integrality = [v.integer for v in problem.variables]
    state = {"generation": 0}

    def batch(_func, xs):
        designs = [problem.values(x) for x in xs]
        evaluations = evaluator.evaluate(designs, model)
        out = []
        for ev in evaluations:
            v = violation(ev, problem.constraints)
            records.append(Record("search", run, state["generation"], ev, v == 0.0, v))
            out.append(energy(ev, goal, sense, constraints, scale))
        state["generation"] += 1
        return out

    try:
        differential_evolution(_never_called, bounds, workers=batch, updating="deferred",
                               seed=seed, maxiter=maxiter, popsize=multiplier, polish=False,
                               init="latinhypercube", tol=1e-4, mutation=(0.5, 1.0),
                               recombination=0.7, integrality=integrality if any(integrality)
                               else None)
    except BudgetSpent:
        pass  # the budget is a hard limit: the run ends with what it has


def _never_called(x):  # DE calls our batch function instead (workers=batch)
    raise AssertionError("the objective is evaluated in batches")


def _goal_record(records: Sequence[Record], goal: str, sense: int,
                 constraints: Sequence[Constraint], model: str,
                 scale: Correction | None = None) -> Record | None:
    """The lowest-energy record of ``model`` (None if none)."""
    pool = [r for r in records if r.evaluation.model == model]
    if not pool:
        return None
    return min(pool, key=lambda r: energy(r.evaluation, goal, sense, constraints, scale))


def nondominated(records: Sequence[Record], goal: Sequence[str],
                 senses: Sequence[int]) -> list[Record]:
    """The feasible records no other feasible record beats in both goals,
    sorted by the first goal (one per distinct pair of values)."""
    feasible = [r for r in records if r.feasible and all(g in r.evaluation.metrics for g in goal)]
    points = np.array([[s * r.evaluation.metrics[g] for g, s in zip(goal, senses)]
                       for r in feasible]).reshape(-1, 2)
    order = np.lexsort((-points[:, 1], -points[:, 0])) if len(points) else []
    front, best_second = [], -math.inf
    seen = set()
    for i in order:
        if points[i, 1] > best_second:
            key = (round(points[i, 0], 12), round(points[i, 1], 12))
            if key not in seen:
                front.append(feasible[i])
                seen.add(key)
            best_second = points[i, 1]
    return front[::-1]


def knee(front: Sequence[Record], goal: Sequence[str], senses: Sequence[int]) -> Record | None:
    """The front's knee: the design farthest from the line through its two
    ends, in goals scaled to [0, 1] (a balanced design for best.toml)."""
    if not front:
        return None
    if len(front) <= 2:
        return front[len(front) // 2]
    p = np.array([[s * r.evaluation.metrics[g] for g, s in zip(goal, senses)] for r in front])
    span = np.ptp(p, axis=0)
    span[span == 0] = 1.0
    q = (p - p.min(axis=0)) / span
    a, b = q[0], q[-1]
    e = b - a
    d = np.abs(e[0] * (q[:, 1] - a[1]) - e[1] * (q[:, 0] - a[0])) / max(np.linalg.norm(e), 1e-12)
    return front[int(np.argmax(d))]


def _epsilon_runs(problem: Problem, evaluator: Evaluator, records: list[Record],
                  scale: Correction | None = None, first_run: int = 0) -> None:
    """The Pareto pair by epsilon constraints: each goal alone, then the
    second goal with the first held at levels between the two optima."""
    opt = problem.spec.optimizer
    model = problem.search_model
    (g1, g2), (s1, s2) = problem.goal, problem.senses
    share = _plan(problem, evaluator).run_share
    cons = problem.constraints
    r0 = first_run
    _differential_evolution(problem, evaluator, model, g1, s1, cons, share, opt.seed, r0,
                            records, scale)
    _differential_evolution(problem, evaluator, model, g2, s2, cons, share, opt.seed + 1,
                            r0 + 1, records, scale)
    top = _goal_record([r for r in records if r.run == r0], g1, s1, cons, model, scale)
    other = _goal_record([r for r in records if r.run == r0 + 1], g2, s2, cons, model, scale)
    if top is None or other is None or max(
            energy(top.evaluation, g1, s1, cons, scale),
            energy(other.evaluation, g2, s2, cons, scale)) >= INFEASIBLE:
        return
    fix = scale.apply if scale is not None else (lambda ev: ev)
    hi, lo = fix(top.evaluation).metrics[g1], fix(other.evaluation).metrics[g1]
    for j, level in enumerate(np.linspace(lo, hi, opt.pareto_points + 2)[1:-1]):
        bound = Constraint(g1, ">=" if s1 > 0 else "<=", float(level))
        _differential_evolution(problem, evaluator, model, g2, s2, cons + (bound,), share,
                                opt.seed + 2 + j, r0 + 2 + j, records, scale)


def _plan(problem: Problem, evaluator: Evaluator) -> BudgetPlan:
    return evaluator.budget.plan if evaluator.budget is not None else plan_budget(problem)


def _within(evaluator: Evaluator, model: str, items: list) -> list:
    """The first items the budget of ``model`` still allows (all of them by
    construction of the plan; the guard keeps the limit hard)."""
    if evaluator.budget is None:
        return items
    return items[:max(0, evaluator.budget.remaining(model))]


def _distinct(records: Sequence[Record], problem: Problem, count: int) -> list[Record]:
    """Up to ``count`` records, in the given order, at least 2 % of the box
    apart (normalized search coordinates): the candidates to confirm."""
    lows = np.array([v.search_bounds[0] for v in problem.variables])
    spans = np.array([v.search_bounds[1] - v.search_bounds[0] for v in problem.variables])

    def coords(r: Record) -> np.ndarray:
        s = [math.log10(r.evaluation.values[v.name]) if v.log else r.evaluation.values[v.name]
             for v in problem.variables]
        return (np.array(s, dtype=float) - lows) / spans

    chosen: list[Record] = []
    for r in records:
        c = coords(r)
        if all(np.linalg.norm(c - coords(o)) > 0.02 for o in chosen):
            chosen.append(r)
        if len(chosen) == count:
            break
    return chosen


def _confirm(problem: Problem, evaluator: Evaluator, candidates: Sequence[Record],
             records: list[Record]) -> list[tuple[Record, Record]]:
    """Run the candidates with the time-domain solver (one parallel batch)."""
    candidates = _within(evaluator, "nonlinear", list(candidates))
    evaluations = evaluator.evaluate([r.evaluation.values for r in candidates], "nonlinear")
    pairs = []
    for r, ev in zip(candidates, evaluations):
        v = violation(ev, problem.constraints)
        confirmed = Record("confirm", -1, -1, ev, v == 0.0, v)
        records.append(confirmed)
        pairs.append((r, confirmed))
    return pairs


def _scaled(record: Record, problem: Problem, scale: Correction | None) -> Record:
    """The record with its metrics times the correction ``scale``."""
    if scale is None:
        return record
    ev = scale.apply(record.evaluation)
    v = violation(ev, problem.constraints)
    return dataclasses.replace(record, evaluation=ev, feasible=v == 0.0, violation=v)


STENCIL = 0.1
"""Offset of the stencil designs, as a fraction of each variable's range."""


def _stencil(problem: Problem, centre: Record) -> list[dict[str, float | int]]:
    """Designs offset from ``centre`` by +-STENCIL of each variable's range
    (one-sided at a bound): confirmed beside it, they give the correction
    its local trend, so that the next round's optimum can move."""
    out = []
    for i, var in enumerate(problem.variables):
        lo, hi = var.search_bounds
        x = [math.log10(centre.evaluation.values[v.name]) if v.log
             else float(centre.evaluation.values[v.name]) for v in problem.variables]
        for step in (-STENCIL, STENCIL):
            y = list(x)
            y[i] = x[i] + step * (hi - lo)
            if lo <= y[i] <= hi:
                out.append(problem.values(y))
    return out


def _candidates(problem: Problem, search: Sequence[Record],
                scale: Correction | None, done: set[str]) -> list[Record]:
    """The linear designs the time-domain solver confirms next: the best
    distinct ones (scalar goal) or designs spread along the linear front
    (Pareto), by the corrected linear metrics, none confirmed before."""
    count = problem.spec.optimizer.confirm
    fresh = [r for r in search if r.evaluation.id not in done and r.evaluation.ok]
    scaled = [_scaled(r, problem, scale) for r in fresh]
    if problem.pareto:
        front = nondominated(scaled, problem.goal, problem.senses)
        if len(front) > count:
            picks = np.unique(np.round(np.linspace(0, len(front) - 1, count)).astype(int))
            front = [front[i] for i in picks]
        chosen = front
    elif scale is not None and problem.constraints:
        chosen = _margin_ladder(problem, scaled, count)
    else:
        goal, sense = problem.goal[0], problem.senses[0]
        ranked = sorted(scaled, key=lambda r: energy(r.evaluation, goal, sense,
                                                     problem.constraints))
        chosen = _distinct(ranked, problem, count)
    raw = {r.evaluation.id: r for r in fresh}
    return [raw[r.evaluation.id] for r in chosen]


MARGIN = 0.03
"""Step of the constraint margins of a corrected round's candidates."""


def _tightened(c: Constraint, margin: float) -> Constraint:
    shift = margin * max(abs(c.bound), 1e-9)
    return Constraint(c.metric, c.op, c.bound + shift if c.op == ">=" else c.bound - shift)


def _margin_ladder(problem: Problem, scaled: Sequence[Record], count: int) -> list[Record]:
    """A corrected round's candidates under constraints: the best corrected
    design with the constraints as given, then with them tightened by
    MARGIN, 2 MARGIN, ...: the corrected model is not exact, so its optimum
    sits on the constraint and misses it half the time; the tighter ones
    give the time-domain solver designs just inside."""
    goal, sense = problem.goal[0], problem.senses[0]
    chosen: list[Record] = []
    for j in range(count):
        cons = [_tightened(c, j * MARGIN) for c in problem.constraints]
        ranked = sorted(scaled, key=lambda r: energy(r.evaluation, goal, sense, cons))
        chosen = _distinct(chosen + ranked, problem, len(chosen) + 1)
    return chosen


def _with_stencil(problem: Problem, evaluator: Evaluator, candidates: list[Record],
                  done: set[str], records: list[Record]) -> list[Record]:
    """The candidates and the stencil around the first (best) one, each
    stencil design evaluated by the linear model first (a pair needs both)."""
    if problem.pareto or not candidates:
        return candidates
    designs = _within(evaluator, "linear", _stencil(problem, candidates[0]))
    evaluations = evaluator.evaluate(designs, "linear")
    have = {r.evaluation.id for r in candidates} | done
    extra = []
    for ev in evaluations:
        if ev.ok and ev.id not in have:
            have.add(ev.id)
            v = violation(ev, problem.constraints)
            extra.append(Record("stencil", -1, -1, ev, v == 0.0, v))
    records.extend(extra)
    return candidates + extra


def _box_coordinates(problem: Problem, values: Mapping[str, float]) -> np.ndarray:
    """A design's search coordinates scaled to [0, 1] on the box."""
    out = []
    for v in problem.variables:
        lo, hi = v.search_bounds
        x = math.log10(values[v.name]) if v.log else float(values[v.name])
        out.append((x - lo) / (hi - lo))
    return np.array(out)


@dataclasses.dataclass
class Correction:
    """The linear model corrected toward the time-domain solver: for each
    metric the problem reads, log(nonlinear / linear) at the confirmed
    designs, interpolated over the box (a linear radial basis function, with
    a linear trend once there are enough points: it extrapolates the trend
    the confirmations show), clipped to the measured range widened by half
    of it. The multiplicative output correction of multi-fidelity
    optimization (space mapping's simplest form): the next linear search
    then aims where the time-domain solver meets the constraints."""

    problem: Problem
    points: np.ndarray                      # (m, n) box coordinates
    log_ratio: dict[str, np.ndarray]        # metric -> (m,)

    def __post_init__(self) -> None:
        from scipy.interpolate import RBFInterpolator

        m, n = self.points.shape
        self._fits = {}
        for name, y in self.log_ratio.items():
            span = float(np.ptp(y))
            bounds = (float(y.min()) - 0.5 * span, float(y.max()) + 0.5 * span)
            fit = None
            if m >= 2:
                for degree in ((1, 0) if m >= n + 2 else (0,)):
                    try:
                        fit = RBFInterpolator(self.points, y, kernel="linear", degree=degree)
                        break
                    except (np.linalg.LinAlgError, ValueError):
                        continue
            self._fits[name] = (fit, float(np.mean(y)), bounds)

    def factors(self, values: Mapping[str, float]) -> dict[str, float]:
        x = _box_coordinates(self.problem, values)[None, :]
        out = {}
        for name, (fit, mean, (lo, hi)) in self._fits.items():
            y = float(fit(x)[0]) if fit is not None else mean
            out[name] = math.exp(min(max(y, lo), hi))
        return out

    def apply(self, ev: Evaluation) -> Evaluation:
        f = self.factors(ev.values)
        return dataclasses.replace(ev, metrics={k: v * f.get(k, 1.0)
                                                for k, v in ev.metrics.items()})


def _correction(problem: Problem, pairs: Sequence[tuple[Record, Record]]) -> Correction | None:
    """The correction from every confirmed (linear, nonlinear) pair."""
    names = dict.fromkeys(problem.goal + tuple(c.metric for c in problem.constraints))
    good = [(a, b) for a, b in pairs if b.evaluation.ok]
    ratios: dict[str, list[float]] = {}
    keep = []
    for a, b in good:
        row = {}
        for name in names:
            la, nb = a.evaluation.metrics.get(name), b.evaluation.metrics.get(name)
            if la and nb is not None and nb / la > 0:
                row[name] = math.log(nb / la)
        if len(row) == len(names):
            keep.append(a)
            for name, value in row.items():
                ratios.setdefault(name, []).append(value)
    if not keep:
        return None
    points = np.array([_box_coordinates(problem, a.evaluation.values) for a in keep])
    return Correction(problem, points, {k: np.array(v) for k, v in ratios.items()})


def _search_round(problem: Problem, evaluator: Evaluator, records: list[Record],
                  scale: Correction | None, first_run: int) -> None:
    opt = problem.spec.optimizer
    if problem.pareto:
        _epsilon_runs(problem, evaluator, records, scale, first_run)
    else:
        _differential_evolution(problem, evaluator, problem.search_model, problem.goal[0],
                                problem.senses[0], problem.constraints,
                                _plan(problem, evaluator).run_share, opt.seed, first_run,
                                records, scale)


def _factors_at(scale: Correction | None, best: Record | None) -> dict[str, float]:
    """The correction's factors at the optimum (for the summary)."""
    if scale is None or best is None:
        return {}
    return scale.factors(best.evaluation.values)


def run_search(problem: Problem, evaluator: Evaluator) -> SearchOutcome:
    """Search; for linear-then-nonlinear, confirm the best candidates with
    the time-domain solver, then ``refine`` more rounds of linear search with
    the linear metrics corrected by what the confirmations measured; at
    most ``budget`` evaluations in all (flexfin.optimize.budget)."""
    records: list[Record] = _Reported(problem, evaluator.monitor)
    opt = problem.spec.optimizer
    staged = problem.model == "linear-then-nonlinear"
    rounds = 1 + (opt.refine if staged else 0)
    confirmations: list[tuple[Record, Record]] = []
    scale: Correction | None = None
    for round_ in range(rounds):
        start = len(records)
        # run = 100 x round + run; the seeds repeat every round, so the
        # initial populations come from the journal
        _search_round(problem, evaluator, records, scale, 100 * round_)
        if not staged:
            break
        done = {b.evaluation.id for _a, b in confirmations} | \
               {a.evaluation.id for a, _b in confirmations}
        candidates = _candidates(problem, records[start:], scale, done)
        if round_ < rounds - 1:  # a corrected round follows: give it a local trend
            candidates = _with_stencil(problem, evaluator, candidates, done, records)
        if not candidates:
            break
        confirmations += _confirm(problem, evaluator, candidates, records)
        scale = _correction(problem, confirmations)
    if staged:
        final = [pair[1] for pair in confirmations]
    else:
        final = [r for r in records if r.phase == "search"]
    front = nondominated(final, problem.goal, problem.senses) if problem.pareto else []
    feasible = [r for r in final if r.feasible]
    if problem.pareto:
        best = knee(front, problem.goal, problem.senses)
    else:
        goal, sense = problem.goal[0], problem.senses[0]
        best = min(feasible, key=lambda r: energy(r.evaluation, goal, sense, ()), default=None)
    closest = None
    if not feasible:
        done_ = [r for r in final if math.isfinite(r.violation)]
        closest = min(done_, key=lambda r: r.violation, default=None)
    return SearchOutcome(records=list(records), best=best, front=front, confirmations=confirmations,
                         feasible=bool(feasible), closest=closest,
                         corrections=_factors_at(scale, best))


class _Reported(list):
    """The records list, telling the progress bar the best design so far
    as records are added (every phase appends here, so none is missed):
    for one goal the best feasible value per model, for a Pareto pair the
    best of each goal over the feasible designs."""

    def __init__(self, problem: Problem, monitor):
        super().__init__()
        self.problem = problem
        self.monitor = monitor
        self.top: dict[tuple[str, str], float] = {}   # (model, goal) -> best value

    def append(self, record: Record) -> None:
        super().append(record)
        self._note(record)

    def extend(self, records) -> None:
        for record in records:
            self.append(record)

    def _note(self, record: Record) -> None:
        if self.monitor is None or not record.feasible:
            return
        ev, changed = record.evaluation, False
        for goal, sense in zip(self.problem.goal, self.problem.senses):
            value = ev.metrics.get(goal)
            key = (ev.model, goal)
            if value is not None and (key not in self.top or sense * value > sense * self.top[key]):
                self.top[key] = value
                changed = True
        if changed:
            self.monitor.set_best(self._text())

    def _text(self) -> str:
        model = "nonlinear" if any(m == "nonlinear" for m, _g in self.top) else "linear"
        name = "time-domain" if model == "nonlinear" else "linear"
        values = ", ".join(f"{g} {self.top[(model, g)]:.4g}" for g in self.problem.goal
                           if (model, g) in self.top)
        return f"best {values} ({name})"
