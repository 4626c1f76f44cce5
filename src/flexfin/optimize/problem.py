"""The optimization problem: the base case, the design variables checked
against it, and a design (a point of the search box) as a case.

A design variable is any case key a sweep axis accepts (``hinge[0].pi_k``,
``hinge[*].pi_k``, ``beam.S``, ``beam.exponent``), or one control point's
EI ratio of a ``[beam]`` table (``beam.table[2]``). Its bounds must give
valid cases: each bound is applied to the base alone, and the case error
(which names the key's allowed range) is the refusal.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexfin.errors import CaseError
from flexfin.optimize.spec import Constraint, OptimizeError, OptimizeSpec

__all__ = ["DesignVariable", "Problem", "build_problem", "LINEAR_MODELS"]

LINEAR_MODELS = ("linear", "linear-then-nonlinear")
"""Models whose search runs on the linear frequency-domain model."""

_TABLE_POINT = re.compile(r"beam\.table\[(\d+)\]")


@dataclasses.dataclass(frozen=True)
class DesignVariable:
    """One design variable: case key, bounds, search scale.

    The search works on s = log10(value) for ``log`` variables (stiffness-
    like keys spanning decades), else on the value itself; ``integer``
    variables (``beam.hinges``) are rounded to whole numbers.
    """

    name: str
    key: str
    low: float
    high: float
    log: bool = False
    integer: bool = False

    @property
    def search_bounds(self) -> tuple[float, float]:
        if self.log:
            return math.log10(self.low), math.log10(self.high)
        return self.low, self.high

    def value(self, s: float) -> float | int:
        """The case value at search coordinate s (clipped to the bounds)."""
        v = 10.0 ** s if self.log else float(s)
        v = min(max(v, self.low), self.high)
        return int(round(v)) if self.integer else v


@dataclasses.dataclass(frozen=True)
class Problem:
    """What the search needs: base case, variables, goal, constraints."""

    spec: OptimizeSpec
    source: str
    base: Any                                # flexfin.case.Case
    variables: tuple[DesignVariable, ...]
    constraints: tuple[Constraint, ...]
    goal: tuple[str, ...]                    # one metric, or the Pareto pair
    senses: tuple[int, ...]                  # +1 maximize, -1 minimize, per goal metric
    model: str

    @property
    def name(self) -> str:
        return self.spec.name or (Path(self.source).stem if self.source != "<spec>"
                                  else "optimize")

    @property
    def pareto(self) -> bool:
        return len(self.goal) == 2

    @property
    def search_model(self) -> str:
        return "linear" if self.model in LINEAR_MODELS else "nonlinear"

    def values(self, s: Sequence[float]) -> dict[str, float | int]:
        """Variable name -> case value at a point of the search box."""
        return {v.name: v.value(x) for v, x in zip(self.variables, s)}

    def updates(self, values: Mapping[str, float | int]) -> dict[str, Any]:
        """Case key -> value for one design (table points merged into one table)."""
        return design_updates(self.base, self.variables, values)

    def case(self, values: Mapping[str, float | int]):
        """The validated case of one design (CaseError if the combination is
        invalid, e.g. two hinges crossing)."""
        return self.base.with_updates(self.updates(values))


def design_updates(base, variables: Sequence[DesignVariable],
                   values: Mapping[str, float | int]) -> dict[str, Any]:
    updates: dict[str, Any] = {}
    table = None
    for var in variables:
        point = _TABLE_POINT.fullmatch(var.key)
        if point is None:
            updates[var.key] = values[var.name]
            continue
        if table is None:
            table = [list(row) for row in (base.beam.table or [])]
        table[int(point.group(1))][1] = float(values[var.name])
    if table is not None:
        updates["beam.table"] = table
    return updates


# --------------------------------------------------------------------------
# Building the problem: the base case, then every variable against it
# --------------------------------------------------------------------------

def _fail(source: str, where: str, reason: str) -> OptimizeError:
    return OptimizeError(f"optimize error: {source}: {where}: {reason}")


def resolve_base(spec: OptimizeSpec, source: str, base_dir: Path):
    """The base case with ``[set]`` applied (as a sweep's)."""
    from flexfin.sweep.plan import base_case

    return base_case(spec, base_dir, lambda where, reason: _fail(source, where, reason))


def _base_value(base, key: str) -> Any:
    """The base case's value at a key path (the first hinge's for [*]),
    or None when the case leaves it unset."""
    point = _TABLE_POINT.fullmatch(key)
    if point is not None:
        return None
    node: Any = base.to_dict()
    for segment in key.split("."):
        match = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\d+|\*)\])*)", segment)
        if match is None or not isinstance(node, Mapping) or match.group(1) not in node:
            return None
        node = node[match.group(1)]
        for index in re.findall(r"\[(\d+|\*)\]", match.group(2)):
            if not isinstance(node, list) or not node:
                return None
            i = 0 if index == "*" else int(index)
            if i >= len(node):
                return None
            node = node[i]
    return node


def _check_table_point(base, key: str, where: str, source: str) -> None:
    index = int(_TABLE_POINT.fullmatch(key).group(1))
    beam = base.beam
    if beam is None or beam.profile != "table" or beam.table is None:
        raise _fail(source, where, f'{key} needs a base case with [beam] profile = "table" '
                    "and a table")
    if index >= len(beam.table):
        raise _fail(source, where, f"{key}: the base's beam.table has {len(beam.table)} "
                    f"points (0 to {len(beam.table) - 1})")


def _variable(var, i: int, base, source: str, model: str) -> DesignVariable:
    """One [[variable]] checked against the base case."""
    where = f'variable[{i}] ("{var.dim}")'
    if _TABLE_POINT.fullmatch(var.key):
        _check_table_point(base, var.key, where, source)
        integer = False
    else:
        current = _base_value(base, var.key)
        if isinstance(current, (bool, str, list, dict)):
            raise _fail(source, where, f"{var.key} is not a number (the base has "
                        f"{current!r}); a design variable must be a numeric key")
        integer = isinstance(current, int)
    if model in LINEAR_MODELS and var.key.startswith("solver."):
        raise _fail(source, where, f"the linear model does not represent {var.key} (a time-"
                    "domain solver setting it ignores); use model = \"nonlinear\"")
    variable = DesignVariable(name=var.dim, key=var.key, low=var.min, high=var.max,
                              log=var.log, integer=integer)
    for bound, value in (("min", var.min), ("max", var.max)):
        value = int(round(value)) if integer else value
        try:
            case = base.with_updates(design_updates(base, [variable], {var.dim: value}))
        except CaseError as err:
            raise _fail(source, where, f"{bound} = {value:g} is outside what the key allows: "
                        f"{err}") from None
        if model in LINEAR_MODELS:
            from flexfin.linear import check_linearizable

            try:
                check_linearizable(case)
            except CaseError as err:
                raise _fail(source, where, f"{bound} = {value:g}: the linear model cannot "
                            f"represent this case: {err}") from None
    return variable


def _overlap_key(key: str) -> str:
    """The key a variable sets, as the overlap rule compares it: a table
    point ``beam.table[i]`` is a part of ``beam.table``."""
    return "beam.table" if _TABLE_POINT.fullmatch(key) else key


def _refuse_overlaps(variables: Sequence[DesignVariable], source: str) -> None:
    """The sweeps' rule (docs/sweeps.md, "One value, one owner"): two
    variables that reach one case value are refused (``hinge[*].pi_k`` and
    ``hinge[1].pi_k``; ``beam.table[1]`` and ``beam.table[01]``, one point;
    ``beam.table`` and a point of it), else best.toml would hold one
    variable's value where summary.json reports the other's."""
    from flexfin.case import updates_overlap

    for i, var in enumerate(variables):
        for other in variables[:i]:
            points = [_TABLE_POINT.fullmatch(k) for k in (var.key, other.key)]
            if all(points):
                clash = int(points[0].group(1)) == int(points[1].group(1))
            else:
                clash = updates_overlap(_overlap_key(var.key), _overlap_key(other.key))
            if clash:
                raise OptimizeError(f"optimize error: {source}: variables \"{other.name}\" and "
                                    f"\"{var.name}\" set the same case value (keys "
                                    f"{other.key!r} and {var.key!r}); give each value one "
                                    "variable")


def build_problem(spec: OptimizeSpec, source: str, base_dir: Path) -> Problem:
    """Check the spec against its base case; the Problem the search solves."""
    base = resolve_base(spec, source, base_dir)
    model = spec.optimizer.model
    if model in LINEAR_MODELS:
        from flexfin.linear import check_linearizable

        try:
            check_linearizable(base)
        except CaseError as err:
            raise _fail(source, "base", f"the linear model cannot represent it: {err}") from None
    variables = tuple(_variable(v, i, base, source, model) for i, v in enumerate(spec.variable))
    _refuse_overlaps(variables, source)
    objective = spec.objective
    if objective.pareto is not None:
        goal = tuple(objective.pareto)
        senses = tuple(+1 if s == "max" else -1 for s in (objective.sense or ["max", "max"]))
    elif objective.maximize is not None:
        goal, senses = (objective.maximize,), (+1,)
    else:
        goal, senses = (objective.minimize,), (-1,)
    _swimming_metrics_need_a_swimmer(base, goal, objective.parsed_constraints, source)
    return Problem(spec=spec, source=source, base=base, variables=variables,
                   constraints=objective.parsed_constraints, goal=goal, senses=senses,
                   model=model)


def _swimming_metrics_need_a_swimmer(base, goal, constraints, source: str) -> None:
    """A free swimmer's metric (``swim_speed``, ``cost_of_transport``, ...)
    as a goal or constraint needs a base case with [swim]."""
    from flexfin.results.metrics import SWIM_KEYS

    named = list(goal) + [c.metric for c in constraints]
    wanted = [m for m in named if m in SWIM_KEYS]
    if wanted and getattr(base, "swim", None) is None:
        raise _fail(source, "objective", f"{wanted[0]} is a free swimmer's metric: the base "
                    "case needs a [swim] table")


def passive_mass_ratio(case) -> float:
    """The passive elements' mean mass per unit length over rho c (0 for a
    rigid foil): what makes the paper's ``eta`` overstate the energy
    efficiency (docs/studies/efficiency.md; at rho_s = rho and
    t/c = 0.1 the ratio is ~0.05 and Cp falls ~25 % short of Cp_actuator)."""
    if not case.hinges:
        return 0.0
    from flexfin.fluid.discretization import panel_count
    from flexfin.foil.geometry import build_foil
    from flexfin.structure.chain import make_chain

    foil = case.foil
    hinges = tuple(h.position for h in case.hinges)
    chain = make_chain(case, build_foil(foil.chord, foil.section, foil.thickness,
                                        panel_count(case), hinges))
    length = float(np.sum(chain.lengths[1:]))
    return float(np.sum(chain.mass[1:]) / (case.fluid.density * foil.chord * length))
