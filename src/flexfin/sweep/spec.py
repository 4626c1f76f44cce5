"""The sweep file: its pydantic models, reading it, and its refusals as one
line (:class:`~flexfin.sweep.errors.SweepError`).

The format, key by key, is docs/sweeps.md. Only the structure of the file is
checked here; :mod:`flexfin.sweep.plan` builds and checks every case.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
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
from flexfin.results.result import CORRECTED_KEYS, INFO_KEYS, METRIC_KEYS
from flexfin.sweep.errors import SweepError

__all__ = ["RESERVED_NAMES", "MAX_CASES", "Range", "AxisKey", "Axis", "SweepSpec",
           "default_name", "load_sweep", "parse_spec", "read_sweep_file", "check_grid_size",
           "scalar_kind", "is_number", "short"]

RESERVED_NAMES = frozenset(METRIC_KEYS + CORRECTED_KEYS + INFO_KEYS + ("status", "error", "file", "case_id"))

NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
"""An identifier: what axis and coordinate names must be."""

MAX_CASES = 100_000
"""The most grid points a sweep may have unless asked for more (``max_cases``,
``flexfin sweep --max-cases``): every point is planned, validated and listed
in the manifest before anything runs (about 0.1 ms and 350 bytes each)."""


# --------------------------------------------------------------------------
# The models
# --------------------------------------------------------------------------

class Range(StrictModel):
    """``{start, stop, num, log}``: num values from start to stop, both included."""

    start: float
    stop: float
    num: int = Field(ge=1)
    log: bool = False

    @model_validator(mode="after")
    def _positive_for_log(self) -> Range:
        if self.log and not (self.start > 0 and self.stop > 0):
            raise ValueError("log = true needs start > 0 and stop > 0")
        if self.num == 1 and self.start != self.stop:
            raise ValueError("num = 1 needs start == stop (or give values = [...])")
        return self

    def values(self) -> list[float]:
        import numpy as np

        if self.log:
            out = np.geomspace(self.start, self.stop, self.num)
        else:
            out = np.linspace(self.start, self.stop, self.num)
        out = [float(v) for v in out]
        out[0], out[-1] = float(self.start), float(self.stop)  # exact ends
        return out


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def scalar_kind(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if is_number(v):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, (list, dict)):
        return "table"
    return type(v).__name__


def _check_values(values: list[Any]) -> list[Any]:
    """Non-empty, one kind of value; ints become floats when floats are there."""
    if not values:
        raise ValueError("empty axis: give at least one value")
    kinds = {scalar_kind(v) for v in values}
    if len(kinds) > 1:
        raise ValueError("values of one axis must be all numbers, all strings, all booleans "
                         f"or all tables/lists (got {', '.join(sorted(kinds))})")
    kind = kinds.pop()
    if kind not in ("boolean", "number", "string", "table"):
        raise ValueError(f"values must be numbers, strings, booleans or tables, not {kind}")
    if kind == "number":
        if any(isinstance(v, float) for v in values):
            values = [float(v) for v in values]
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            raise ValueError("values must be finite numbers")
    return values


def default_name(key: str) -> str:
    """An identifier from a key path: 'hinge[0].pi_k' -> 'hinge0_pi_k'."""
    text = key.replace("[*]", "").replace("[", "").replace("]", "").replace(".", "_")
    text = re.sub(r"[^A-Za-z0-9_]", "_", text)
    return text if NAME.fullmatch(text) else f"axis_{text}"


def _check_name(name: str | None) -> str | None:
    if name is None:
        return None
    if not NAME.fullmatch(name):
        raise ValueError(f"name {name!r} must be an identifier (letters, digits, _)")
    if name in RESERVED_NAMES:
        raise ValueError(f"name {name!r} is taken by a result variable; choose another")
    return name


def _as_the_case_reads(data: Any) -> Any:
    """An axis or zipped key as read, its ``foil.section`` names as the case
    reads them (" NACA0012" -> "naca0012"): compared so, two spellings of
    one section are one value (refused as a duplicate), and the coordinate
    agrees with the case."""
    if not isinstance(data, Mapping) or data.get("key") != "foil.section" \
            or not isinstance(data.get("values"), list):
        return data
    from flexfin.case.fields import section_name  # here: flexfin.case loads numpy

    return dict(data) | {"values": [section_name(v) if isinstance(v, str) else v
                                    for v in data["values"]]}


class _ValueSource(StrictModel):
    """Fields shared by an axis and a zipped key: a name, values or a range."""

    name: str | None = None
    values: list[Any] | None = None
    range: Range | None = None

    _normalized = model_validator(mode="before")(_as_the_case_reads)

    @field_validator("name")
    @classmethod
    def _name_ok(cls, name):
        return _check_name(name)

    @field_validator("values")
    @classmethod
    def _values_ok(cls, values):
        return None if values is None else _check_values(values)


class AxisKey(_ValueSource):
    """One key of a zipped axis: ``{key, values | range, name?}``."""

    key: str = Field(min_length=1)

    @model_validator(mode="after")
    def _one_source(self) -> AxisKey:
        if (self.values is None) == (self.range is None):
            raise ValueError(f"key {self.key!r}: give exactly one of values = [...] or "
                             "range = {start, stop, num}")
        return self

    def resolved(self) -> list[Any]:
        return list(self.values) if self.values is not None else self.range.values()

    @property
    def size(self) -> int:
        return len(self.values) if self.values is not None else self.range.num

    @property
    def coord_name(self) -> str:
        return self.name or default_name(self.key)


def _refuse_repeated_points(members: Sequence[AxisKey]) -> None:
    """Two points of one axis that set the same values (labelled or not)
    would run one case under two labels."""
    columns = [m.resolved() for m in members]
    seen: dict[str, int] = {}
    for i, point in enumerate(zip(*columns)):
        text = json.dumps(point, sort_keys=True)
        if text in seen:
            shown = point[0] if len(point) == 1 else list(point)
            raise ValueError(f"value {short(shown)} appears twice on the axis (points "
                             f"{seen[text]} and {i}, compared as the case reads them)")
        seen[text] = i


class Axis(_ValueSource):
    """One ``[[axis]]``: a key with values or a range, or a ``zip`` of keys."""

    key: str | None = Field(None, min_length=1)
    labels: list[str] | None = None
    zip: list[AxisKey] | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Axis:
        if self.zip is not None:
            if self.key is not None or self.values is not None or self.range is not None:
                raise ValueError("a zipped axis gives its keys in zip = [...]; "
                                 "leave key, values and range out")
            if not self.zip:
                raise ValueError("empty axis: zip = [] names no key")
            if self.name is None:
                raise ValueError("a zipped axis needs a name")
            sizes = {m.key: len(m.resolved()) for m in self.zip}
            if len(set(sizes.values())) > 1:
                text = ", ".join(f"{k}: {n}" for k, n in sizes.items())
                raise ValueError(f"zipped keys must have as many values each ({text})")
        else:
            if self.key is None:
                raise ValueError("give key = \"...\" (a case key) or zip = [...]")
            if (self.values is None) == (self.range is None):
                raise ValueError("give exactly one of values = [...] or range = {start, stop, num}")
        size = len(self.members[0].resolved())
        _refuse_repeated_points(self.members)
        if self.labels is not None:
            if len(self.labels) != size:
                raise ValueError(f"{len(self.labels)} labels for {size} values")
            if len(set(self.labels)) != size:
                raise ValueError("labels must be distinct")
        else:
            first = self.members[0].resolved()
            if scalar_kind(first[0]) == "table":
                raise ValueError("values are tables or lists: give labels = [...] "
                                 "(one string per value) to name them")
            if len({json.dumps(v, sort_keys=True) for v in first}) != len(first):
                dup = next(v for i, v in enumerate(first) if v in first[:i])
                raise ValueError(f"value {dup!r} appears twice on the axis")
        return self

    @property
    def members(self) -> list[AxisKey]:
        """The keys this axis sets (one, unless zipped)."""
        if self.zip is not None:
            return list(self.zip)
        return [AxisKey(key=self.key, values=self.values, range=self.range)]

    @property
    def dim(self) -> str:
        return self.name or default_name(self.key)

    @property
    def size(self) -> int:
        return self.members[0].size

    @property
    def title(self) -> str:
        """How messages name the axis."""
        return f'"{self.dim}"'


def base_file_or_table(cls, base):
    """The ``base`` of a sweep or optimization file: a case file name or a
    table of case keys (a pydantic ``before`` validator)."""
    if not isinstance(base, (str, Mapping)):
        raise ValueError('base must be a case file name (base = "case.toml") '
                         "or a table of case keys ([base])")
    return base


class SweepSpec(StrictModel):
    """A whole sweep file (docs/sweeps.md)."""

    name: str | None = None
    description: str | None = None
    base: str | dict[str, Any] = Field(default_factory=dict)
    set: dict[str, Any] = Field(default_factory=dict)
    axis: list[Axis] = Field(min_length=1)
    # "linear": every grid point by the small-amplitude frequency-domain
    # model (flexfin.linear) instead of the time-domain solver.
    solver: Literal["nonlinear", "linear"] = "nonlinear"

    _base_kind = field_validator("base", mode="before")(base_file_or_table)

    @model_validator(mode="after")
    def _distinct(self) -> SweepSpec:
        names: dict[str, str] = {}
        keys: dict[str, str] = {}
        for axis in self.axis:
            for member in axis.members:
                if member.key in keys:
                    raise ValueError(f"key {member.key!r} is set by two axes "
                                     f"({keys[member.key]} and {axis.title})")
                keys[member.key] = axis.title
            coords = [axis.dim]
            if axis.zip is not None:
                coords += [m.coord_name for m in axis.zip if m.coord_name != axis.dim]
            for coord in coords:
                if coord in names:
                    raise ValueError(f"name {coord!r} is used twice (axes {names[coord]} "
                                     f"and {axis.title}); give the axes distinct names")
                names[coord] = axis.title
        return self


# --------------------------------------------------------------------------
# Reading a sweep: pydantic errors -> one-line SweepError
# --------------------------------------------------------------------------

def short(value: Any) -> str:
    """A value as a message quotes it: JSON, or a quoted string, cut at 60."""
    text = json.dumps(value, default=str) if not isinstance(value, str) else f'"{value}"'
    return text if len(text) <= 60 else text[:57] + "..."


_TYPES = TYPE_NAMES | {"list_type": "an array [...]", "dict_type": "a table",
                       "finite_number": "a finite number"}


def _spec_error(exc: ValidationError, data: Any, source: str) -> SweepError:
    """The first pydantic error as one line naming the key (and its axis)."""
    err = first_error(exc)
    loc = [p for p in err["loc"] if p not in ("str", "dict[str,any]")]
    where = _name_the_axis(join_path(loc), loc, data)
    kind = err["type"]
    msg = _spec_reason(err, loc)
    if "input" in err and kind not in ("value_error", "assertion_error", "missing") \
            and not isinstance(err["input"], (dict, list)):
        where = f"{where} = {short(err['input'])}"
    return SweepError(f"sweep error: {source}: {where}: {msg}" if where
                      else f"sweep error: {source}: {msg}")


def _name_the_axis(where: str, loc: Sequence[Any], data: Any) -> str:
    """``axis[1].values`` -> ``axis[1] ("pi_k").values``: the axis by its name."""
    if len(loc) >= 2 and loc[0] == "axis" and isinstance(loc[1], int):
        try:
            raw = data["axis"][loc[1]]
            label = raw.get("name") or raw.get("key")
            if label:
                where = f'axis[{loc[1]}] ("{label}")' + where[len(f"axis[{loc[1]}]"):]
        except (KeyError, IndexError, TypeError, AttributeError):
            pass
    return where


def _spec_reason(err: Mapping[str, Any], loc: Sequence[Any]) -> str:
    """What is wrong at ``loc``, in sweep-file terms."""
    kind = err["type"]
    if kind == "extra_forbidden":
        owner, _ = field_at(SweepSpec, loc)
        return unknown_key(owner)
    if kind == "missing":
        return "required key"
    if kind == "too_short" and loc == ["axis"]:
        return "a sweep needs at least one [[axis]]"
    if kind == "list_type" and loc == ["axis"]:
        return "must be an array of tables: write [[axis]], not [axis]"
    if kind in BOUNDS:
        ctx = err.get("ctx", {})
        bound = next(iter(ctx.values()), "")
        return f"must be {BOUNDS[kind]} {bound}"
    if kind in _TYPES:
        return f"must be {_TYPES[kind]}"
    return pydantic_message(err)


def parse_spec(data: Any, source: str, max_cases: int | None = MAX_CASES) -> SweepSpec:
    """Validate a sweep as read from TOML (or a SweepSpec, returned as is).

    A grid of more than ``max_cases`` points (None: no limit) is refused
    first, from the axes' lengths alone, before any value is built.
    """
    if isinstance(data, SweepSpec):
        check_grid_size([axis.size for axis in data.axis], source, max_cases)
        return data
    if not isinstance(data, Mapping):
        raise SweepError(f"sweep error: {source}: a sweep must be a table of keys")
    axes = data.get("axis")
    if isinstance(axes, list):
        check_grid_size([_raw_size(axis) for axis in axes], source, max_cases)
    try:
        return SweepSpec.model_validate(dict(data))
    except ValidationError as exc:
        raise _spec_error(exc, data, source) from None


def _raw_size(axis: Any) -> int:
    """The length of an ``[[axis]]`` as read (1 where the structure is wrong:
    validation says why)."""
    if not isinstance(axis, Mapping):
        return 1
    zipped = axis.get("zip")
    if isinstance(zipped, list) and zipped and isinstance(zipped[0], Mapping):
        axis = zipped[0]
    values, span = axis.get("values"), axis.get("range")
    if isinstance(values, list):
        return max(1, len(values))
    if isinstance(span, Mapping) and is_number(span.get("num")) and span["num"] >= 1:
        return int(span["num"])
    return 1


def check_grid_size(sizes: Sequence[int], source: str, max_cases: int | None) -> None:
    """Refuse a grid of more than ``max_cases`` points, saying its size."""
    total = math.prod(sizes)
    if max_cases is not None and total > max_cases:
        shape = " x ".join(str(n) for n in sizes)
        raise SweepError(f"sweep error: {source}: the grid has {shape} = {total:,} points, "
                         f"more than the limit of {max_cases:,}; split the sweep, or raise "
                         "the limit (flexfin sweep --max-cases N, run_sweep(max_cases=N))")


def load_sweep(path: str | os.PathLike, *, max_cases: int | None = MAX_CASES) -> SweepSpec:
    """Read and validate a sweep file (structure only; see :func:`plan_sweep`)."""
    return read_sweep_file(Path(path), max_cases)[0]


def read_sweep_file(path: Path, max_cases: int | None = MAX_CASES) -> tuple[SweepSpec, str]:
    """The validated sweep of a file, and the file's text."""
    name = str(path)
    # The case file's reader: a FIFO, a device or a file over 1 MiB refused.
    data, text = read_toml(path, "sweep",
                           lambda reason: SweepError(f"sweep error: {name}: {reason}"))
    if _looks_like_a_case(data):
        tables = ", ".join(f"[[{t}]]" if isinstance(data[t], list) else f"[{t}]"
                           for t in _CASE_TABLES if isinstance(data.get(t), (dict, list)))
        raise SweepError(f"sweep error: {name}: looks like a case file (it has {tables} and no "
                         f"[[axis]]); `flexfin run {name}` runs it, and a sweep file names it "
                         f'as base = "{path.name}" beside one or more [[axis]] tables')
    return parse_spec(data, name, max_cases), text


# Tables of a case file that a sweep file never has at its top level (a
# sweep's own `solver` is a string: "nonlinear" or "linear").
_CASE_TABLES = ("foil", "fluid", "motion", "solver", "hinge", "beam")


def _looks_like_a_case(data: dict[str, Any]) -> bool:
    """A file with no ``axis`` and a case file's tables: a case given to ``sweep``."""
    return "axis" not in data and any(
        isinstance(data.get(t), (dict, list)) for t in _CASE_TABLES)
