"""The optimization file (``flexfin optimize OPT.toml``): its pydantic
models, reading it, and its refusals as one line (:class:`OptimizeError`).

The format, key by key, is docs/optimize.md. Only the file's structure is
checked here; :mod:`flexfin.optimize.problem` checks every variable against
the base case (its key, its allowed range, the model's reach).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from flexfin.case.tomlmodel import (
    BOUNDS,
    TYPE_NAMES,
    StrictModel,
    field_at,
    first_error,
    join_path,
    pydantic_message,
    read_toml,
    unknown_key,
)
from flexfin.errors import FlexfinError
from flexfin.results.metrics import SWIM_KEYS
from flexfin.results.result import CORRECTED_KEYS, INFO_KEYS, METRIC_KEYS
from flexfin.sweep.spec import base_file_or_table

__all__ = ["OptimizeError", "OBJECTIVE_METRICS", "HISTORY_FIELDS", "RESERVED_NAMES",
           "reserved_name", "Constraint", "Variable", "Objective",
           "OptimizerConfig", "OptimizeSpec", "parse_spec", "read_optimize_file"]

OBJECTIVE_METRICS = METRIC_KEYS + ("Cp_damping",) + SWIM_KEYS
"""Metrics an objective, a constraint or a Pareto pair may name: those both
solvers give (docs/outputs.md), and a free swimmer's (time domain, a base
case with [swim])."""

_CONSTRAINT = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*(>=|<=)\s*"
                         r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

HISTORY_FIELDS = ("evaluation", "model", "phase", "run", "generation", "status", "case_id",
                  "feasible", "violation")
"""The history Dataset's own variables beside the design variables and metrics."""

RESERVED_NAMES = frozenset(OBJECTIVE_METRICS + CORRECTED_KEYS + INFO_KEYS + HISTORY_FIELDS)
_PER_HINGE = re.compile(r"deflection_(amplitude|phase_deg)_\d+")


def reserved_name(name: str) -> bool:
    """Is ``name`` a metric, a run fact or a history field (history.nc's
    variables share one namespace with the design variables)?"""
    return name in RESERVED_NAMES or _PER_HINGE.fullmatch(name) is not None


class OptimizeError(FlexfinError):
    """A refused optimization file, or a search that found no feasible
    design (one line; exit code 2 on the command line)."""


def _metric(name: str) -> str:
    if name not in OBJECTIVE_METRICS:
        raise ValueError(f"unknown metric {name!r} (allowed: {', '.join(OBJECTIVE_METRICS)})")
    return name


@dataclasses.dataclass(frozen=True)
class Constraint:
    """``metric >= bound`` or ``metric <= bound``."""

    metric: str
    op: str
    bound: float

    @classmethod
    def parse(cls, text: str) -> Constraint:
        match = _CONSTRAINT.fullmatch(text)
        if match is None:
            raise ValueError(f"constraint {text!r} must read METRIC >= NUMBER or "
                             "METRIC <= NUMBER (e.g. \"Ct >= 1.0\")")
        bound = float(match.group(3))
        if not math.isfinite(bound):
            # 1e400 reads as inf: a bound no design can violate (or meet).
            raise ValueError(f"constraint {text!r}: the bound {match.group(3)} is not a finite "
                             f"number (allowed: |bound| <= {sys.float_info.max:.4g})")
        return cls(_metric(match.group(1)), match.group(2), bound)

    def violation(self, value: float) -> float:
        """How far ``value`` lies on the wrong side, relative to the bound
        (0 when met): Deb's feasibility rules compare these."""
        scale = max(abs(self.bound), 1e-9)
        gap = self.bound - value if self.op == ">=" else value - self.bound
        return max(0.0, gap / scale)

    def __str__(self) -> str:
        return f"{self.metric} {self.op} {self.bound:g}"


class Variable(StrictModel):
    """One ``[[variable]]``: a case key (as a sweep axis takes it) and its bounds."""

    key: str = Field(min_length=1)
    min: float
    max: float
    name: str | None = None
    log: bool = False

    @field_validator("name")
    @classmethod
    def _identifier(cls, name):
        if name is not None and not _NAME.fullmatch(name):
            raise ValueError(f"name {name!r} must be an identifier (letters, digits, _)")
        if name is not None and reserved_name(name):
            raise ValueError(f"name {name!r} is taken by a metric or a history field of "
                             "history.nc; choose another")
        return name

    @model_validator(mode="after")
    def _ordered(self) -> Variable:
        if not self.min < self.max:
            raise ValueError(f"min = {self.min:g} must be < max = {self.max:g}")
        if self.log and self.min <= 0:
            raise ValueError("log = true needs min > 0")
        return self

    @property
    def dim(self) -> str:
        from flexfin.sweep.spec import default_name

        return self.name or default_name(self.key)


class Objective(StrictModel):
    """``[objective]``: maximize or minimize one metric, or a Pareto pair."""

    maximize: str | None = None
    minimize: str | None = None
    pareto: list[str] | None = None
    # "max" or "min" per Pareto metric (default: maximize both)
    sense: list[Literal["max", "min"]] | None = None
    constraints: list[str] = Field(default_factory=list)

    @field_validator("maximize", "minimize")
    @classmethod
    def _known(cls, name):
        return None if name is None else _metric(name)

    @field_validator("pareto")
    @classmethod
    def _pair(cls, names):
        if names is None:
            return None
        if len(names) != 2 or names[0] == names[1]:
            raise ValueError("pareto must name two different metrics, e.g. "
                             "[\"Ct\", \"eta_actuator\"]")
        return [_metric(n) for n in names]

    @field_validator("constraints")
    @classmethod
    def _parsable(cls, texts):
        for text in texts:
            Constraint.parse(text)
        return texts

    @model_validator(mode="after")
    def _one_goal(self) -> Objective:
        goals = [g for g in (self.maximize, self.minimize, self.pareto) if g is not None]
        if len(goals) != 1:
            raise ValueError("give exactly one of maximize = \"METRIC\", minimize = \"METRIC\" "
                             "or pareto = [\"METRIC\", \"METRIC\"]")
        if self.sense is not None and (self.pareto is None or len(self.sense) != 2):
            raise ValueError("sense = [\"max\"|\"min\", \"max\"|\"min\"] goes with pareto only")
        return self

    @property
    def parsed_constraints(self) -> tuple[Constraint, ...]:
        return tuple(Constraint.parse(text) for text in self.constraints)

    @property
    def metrics(self) -> tuple[str, ...]:
        """Every metric the objective and its constraints read."""
        goal = self.pareto or [self.maximize or self.minimize]
        return tuple(goal) + tuple(c.metric for c in self.parsed_constraints)


class OptimizerConfig(StrictModel):
    """``[optimizer]``: the model that evaluates designs, the budget, the seed."""

    model: Literal["linear", "nonlinear", "linear-then-nonlinear"] = "linear"
    budget: int = Field(300, ge=10, le=1_000_000)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    population: int | None = Field(None, ge=5, le=1000)
    confirm: int = Field(3, ge=1, le=200)
    refine: int = Field(2, ge=0, le=20)
    pareto_points: int = Field(6, ge=2, le=50)


class OptimizeSpec(StrictModel):
    """A whole optimization file (docs/optimize.md)."""

    name: str | None = None
    description: str | None = None
    base: str | dict[str, Any] = Field(default_factory=dict)
    set: dict[str, Any] = Field(default_factory=dict)
    variable: list[Variable] = Field(min_length=1, max_length=32)
    objective: Objective
    optimizer: OptimizerConfig = Field(default_factory=OptimizerConfig)

    _base_kind = field_validator("base", mode="before")(base_file_or_table)

    @model_validator(mode="after")
    def _distinct(self) -> OptimizeSpec:
        seen: dict[str, str] = {}
        for var in self.variable:
            for label in (var.key, var.dim):
                if label in seen:
                    raise ValueError(f"variable {label!r} is given twice")
                seen[label] = var.key
        return self


_TYPES = TYPE_NAMES | {"list_type": "an array [...]", "dict_type": "a table",
                       "finite_number": "a finite number"}


def _spec_error(exc: ValidationError, source: str) -> OptimizeError:
    err = first_error(exc)
    loc = [p for p in err["loc"] if p not in ("str", "dict[str,any]")]
    where = join_path(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        owner, _ = field_at(OptimizeSpec, loc)
        reason = unknown_key(owner)
    elif kind == "missing":
        reason = "required key"
    elif kind == "too_short" and loc == ["variable"]:
        reason = "an optimization needs at least one [[variable]]"
    elif kind == "list_type" and loc == ["variable"]:
        reason = "must be an array of tables: write [[variable]], not [variable]"
    elif kind in BOUNDS:
        bound = next(iter(err.get("ctx", {}).values()), "")
        reason = f"must be {BOUNDS[kind]} {bound}"
    elif kind in _TYPES:
        reason = f"must be {_TYPES[kind]}"
    else:
        reason = pydantic_message(err)
    if "input" in err and kind not in ("value_error", "assertion_error", "missing") \
            and not isinstance(err["input"], (dict, list)):
        where = f"{where} = {err['input']!r}"
    return OptimizeError(f"optimize error: {source}: {where}: {reason}" if where
                         else f"optimize error: {source}: {reason}")


def parse_spec(data: Any, source: str = "<spec>") -> OptimizeSpec:
    """Validate an optimization as read from TOML (an OptimizeSpec is returned as is)."""
    if isinstance(data, OptimizeSpec):
        return data
    if not isinstance(data, Mapping):
        raise OptimizeError(f"optimize error: {source}: an optimization must be a table of keys")
    try:
        return OptimizeSpec.model_validate(dict(data))
    except ValidationError as exc:
        raise _spec_error(exc, source) from None


def read_optimize_file(path: str | os.PathLike) -> tuple[OptimizeSpec, str]:
    """The validated spec of a file, and the file's text."""
    name = str(path)
    # The case file's reader: a FIFO, a device or a file over 1 MiB refused.
    data, text = read_toml(path, "optimization",
                           lambda reason: OptimizeError(f"optimize error: {name}: {reason}"))
    return parse_spec(data, name), text
