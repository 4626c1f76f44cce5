"""Sweeps: a grid of cases, run in local processes or on a Dask cluster,
resumable, with one NetCDF file per case and a combined xarray Dataset.

The sweep file
==============
A sweep file is TOML. It names a base case and the axes of the grid; every
point of the grid is the base case with the axis values set (keys are the
dotted paths of :meth:`flexfin.case.Case.with_updates`)::

    name = "one_hinge_study"          # optional label (default: the file name)
    description = "..."               # optional
    base = "one_hinge.toml"           # a case file, relative to this file,
                                      # or an inline [base] table of case keys
                                      # (left out: the default case)

    [set]                             # optional: fixed changes to the base
    "solver.steps_per_cycle" = 300    # dotted keys (quoted) ...
    foil = { panels = 300 }           # ... or nested tables: the same thing

    [[axis]]                          # one table per axis; the grid is their
    name = "lambda"                   # product, the last axis varying fastest
    key = "hinge[0].position"
    values = [0.0, 0.2, 0.4, 0.6, 0.8]

    [[axis]]
    name = "pi_k"
    key = "hinge[0].pi_k"
    range = { start = 0.05, stop = 1.0, num = 12 }   # linspace; log = true: geomspace

Axis keys
    ``key`` is any case key: ``motion.frequency``, ``hinge[0].pi_k``,
    ``hinge[*].pi_k`` (every hinge gets the value: the paper's two-hinge
    study, one shared Pi_k), ``foil.section``, or ``hinge`` itself, whose
    values are whole lists of hinge tables (``[]`` = a rigid foil)::

        [[axis]]
        key = "hinge"
        values = [[], [{ position = 0.4, pi_k = 0.3 }]]
        labels = ["rigid", "hinged"]   # required when values are tables

Axis values
    Exactly one of ``values`` (a non-empty list: numbers, strings, booleans,
    or tables/lists with ``labels``) or ``range`` (``start``, ``stop``,
    ``num`` >= 1, optional ``log = true``; both ends included). The values
    on one axis must be distinct (or have distinct ``labels``).

Zipped axes
    Keys that move together form one axis: a ``zip`` list of
    ``{key, values | range, name?}`` of equal lengths, with a ``name``::

        [[axis]]
        name = "pi_k"
        zip = [{ key = "hinge[0].pi_k", range = { start = 0.05, stop = 1.0, num = 12 } },
               { key = "hinge[1].pi_k", range = { start = 0.05, stop = 1.0, num = 12 } }]

Names
    Each axis is a dimension of the combined Dataset, named ``name``
    (default: the key made an identifier, ``hinge[0].pi_k`` ->
    ``hinge0_pi_k``, ``hinge[*].pi_k`` -> ``hinge_pi_k``). Its coordinate
    holds the ``labels`` if given, else the values of its (first) key; each
    key of a zipped axis is also a coordinate along it (named by its
    ``name`` or its key), and a labelled axis of plain values keeps them as
    ``<name>_value``.

One value, one owner
    No case value may be set twice, because the one applied last would win
    while the grid kept the other's labels. Refused: two axes (or two keys
    of a zipped axis) whose keys reach a common value: the same key, a
    table or list and a key inside it (``hinge`` and ``hinge[0].pi_k``,
    ``foil`` and ``foil.panels``), a wildcard and an index (``hinge[*].pi_k``
    and ``hinge[0].pi_k``), a hinge's ``pi_k`` and ``stiffness``, a NACA
    ``foil.section`` (it brings its thickness) and ``foil.thickness``; the
    same within ``[set]`` (``"foil.panels" = 41`` beside ``foil = {panels =
    40}``). ``[set]`` is applied to the base before the axes: an axis may
    refine a ``[set]`` table (``[set] hinge = [...]`` with an axis on
    ``hinge[0].pi_k``) or override a ``[set]`` key (a shared resolution in
    ``[set]``, one axis over ``solver.steps_per_cycle``); the grid's labels
    are the axis values, which the cases hold.

Unknown keys anywhere in the sweep file are refused; so is an axis key that
the case does not have, an empty axis, and any grid point that is not a
valid case. All of that is checked before anything runs
(:class:`SweepError`, naming the axis and the case; the command line exits 2).

The output folder
=================
``cases.json``
    the manifest: the axes, the base case, and for every grid point its
    index, axis values, the case keys it sets and its case id.
``sweep.toml``, ``base.toml``
    a copy of the sweep file and the resolved base case.
``case-<hash>.nc``
    one result per case (:meth:`flexfin.results.Result.to_netcdf`, written
    under a temporary name and renamed when complete). ``<hash>`` is taken
    from the case's whole TOML (defaults included), so the same case always
    has the same file, even when the grid is edited. Its attributes add ``case_toml``,
    ``flexfin_version``, ``git_commit`` (``"unknown"`` outside a git
    checkout), ``git_dirty``, ``sweep_name``, ``sweep_case_id`` and
    ``sweep_values_json`` (the axis values) to the solver's.
``case-<hash>.error.json``
    a case that failed: the error's type and message, a traceback, the axis
    values, host and time.

Resuming
========
A case is done when its ``.nc`` exists and opens. Running the same sweep
again into the same folder runs only what is not done. A case that failed
with a :class:`~flexfin.errors.SimulationError` (a property of the case: the
solver is deterministic) is kept as failed unless ``retry_failed`` (the
command's ``--retry-failed``); a case whose worker died or that hit any
other error is retried. Only one sweep at a time writes into a folder (a
lock file, ``.lock``); a run killed at any moment leaves at most temporary
files, which the next run removes and :func:`open_sweep` never reads.

Running
=======
Locally, cases run in worker processes (the ``spawn`` start method), one
per core by default, each worker with ``cores // workers`` numba/BLAS
threads unless ``NUMBA_NUM_THREADS`` etc. are set; a worker exits when its
parent dies. ``workers=0`` runs the cases one after the other in the calling
process (for debugging). A worker that dies (out of memory, a crash in
compiled code) takes its pool down: the cases it was running are run again
one at a time to find the culprit, which is recorded as failed.

With ``scheduler`` (``tcp://HOST:PORT``, or the path of a Dask scheduler
file) the cases are submitted to that Dask cluster, one task per case. The
workers write the result files themselves, so the output folder must be on
a file system they share with the caller; see docs/cluster.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import os
import re
import socket
import subprocess
import sys
import time
import tomllib
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from flexfin._version import __version__
from flexfin.errors import CaseError, FlexfinError, SimulationError
from flexfin.results import INFO_KEYS, METRIC_KEYS, read_summary

# NOTE: numpy, xarray and the solver are imported inside functions. A local
# worker process imports this module first, and must set its thread counts
# (NUMBA_NUM_THREADS, OMP_NUM_THREADS, ...) before numpy or numba load.

__all__ = [
    "SweepError",
    "SweepFolderError",
    "SchedulerError",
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
    "git_commit",
]

MANIFEST = "cases.json"
SWEEP_COPY = "sweep.toml"
BASE_COPY = "base.toml"
LOCK = ".lock"
MANIFEST_FORMAT = "flexfin-sweep-1"
TEMP_SUFFIXES = (".tmp",)

RESERVED_NAMES = frozenset(METRIC_KEYS + INFO_KEYS + ("status", "error", "file", "case_id"))

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


# --------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------

class SweepError(FlexfinError):
    """A sweep file or spec that flexfin refuses, or an unusable output folder.

    The message is one line: ``sweep error: <file>: <what is wrong>``.
    """


class SweepFolderError(SweepError):
    """The output folder cannot be created."""


class SchedulerError(FlexfinError):
    """The Dask scheduler cannot be reached, or the connection was lost."""


# --------------------------------------------------------------------------
# The sweep file (pydantic models)
# --------------------------------------------------------------------------

class _Model(BaseModel):
    # strict: TOML has types, so "0.1" for a number or 12.0 for a count is
    # a mistake, not something to coerce (ints are still fine as floats).
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class Range(_Model):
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


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _scalar_kind(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if _is_number(v):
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
    kinds = {_scalar_kind(v) for v in values}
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
    return text if _NAME.fullmatch(text) else f"axis_{text}"


def _check_name(name: str | None) -> str | None:
    if name is None:
        return None
    if not _NAME.fullmatch(name):
        raise ValueError(f"name {name!r} must be an identifier (letters, digits, _)")
    if name in RESERVED_NAMES:
        raise ValueError(f"name {name!r} is taken by a result variable; choose another")
    return name


class _ValueSource(_Model):
    """Fields shared by an axis and a zipped key: a name, values or a range."""

    name: str | None = None
    values: list[Any] | None = None
    range: Range | None = None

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
    def coord_name(self) -> str:
        return self.name or default_name(self.key)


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
        if self.labels is not None:
            if len(self.labels) != size:
                raise ValueError(f"{len(self.labels)} labels for {size} values")
            if len(set(self.labels)) != size:
                raise ValueError("labels must be distinct")
        else:
            first = self.members[0].resolved()
            if _scalar_kind(first[0]) == "table":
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
    def title(self) -> str:
        """How messages name the axis."""
        return f'"{self.dim}"'


class SweepSpec(_Model):
    """A whole sweep file (see the module docstring)."""

    name: str | None = None
    description: str | None = None
    base: str | dict[str, Any] = Field(default_factory=dict)
    set: dict[str, Any] = Field(default_factory=dict)
    axis: list[Axis] = Field(min_length=1)

    @field_validator("base", mode="before")
    @classmethod
    def _base_kind(cls, base):
        if not isinstance(base, (str, Mapping)):
            raise ValueError('base must be a case file name (base = "case.toml") '
                             "or a table of case keys ([base])")
        return base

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

def _join_loc(loc: Sequence[Any]) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    import typing

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]


def _model_at(loc: Sequence[Any]) -> type[BaseModel] | None:
    """The model owning the key at ``loc`` (for 'allowed keys' in messages)."""
    model: type[BaseModel] | None = SweepSpec
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part) if model is not None else None
        if field is None:
            return None
        found = _models_in(field.annotation)
        model = found[0] if found else None
    return model


def _short(value: Any) -> str:
    text = json.dumps(value, default=str) if not isinstance(value, str) else f'"{value}"'
    return text if len(text) <= 60 else text[:57] + "..."


_BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
           "less_than_equal": "<="}
_TYPES = {"int_type": "an integer", "float_type": "a number", "string_type": "a string",
          "bool_type": "true or false", "list_type": "an array [...]",
          "dict_type": "a table", "finite_number": "a finite number"}


def _spec_error(exc: ValidationError, data: Any, source: str) -> SweepError:
    err = exc.errors(include_url=False)[0]
    loc = [p for p in err["loc"] if p not in ("str", "dict[str,any]")]
    where = _join_loc(loc)
    # Name the axis, not just its index.
    if len(loc) >= 2 and loc[0] == "axis" and isinstance(loc[1], int):
        try:
            raw = data["axis"][loc[1]]
            label = raw.get("name") or raw.get("key")
            if label:
                where = f'axis[{loc[1]}] ("{label}")' + where[len(f"axis[{loc[1]}]"):]
        except (KeyError, IndexError, TypeError, AttributeError):
            pass
    kind = err["type"]
    msg = str(err.get("msg", "invalid"))
    msg = re.sub(r"^(Value error|Assertion failed), ", "", msg)
    msg = msg[:1].lower() + msg[1:]
    if kind == "extra_forbidden":
        owner = _model_at(loc[:-1])
        allowed = ", ".join(owner.model_fields) if owner is not None else ""
        msg = f"unknown key (allowed: {allowed})" if allowed else "unknown key"
    elif kind == "missing":
        msg = "required key"
    elif kind == "too_short" and loc == ["axis"]:
        msg = "a sweep needs at least one [[axis]]"
    elif kind == "list_type" and loc == ["axis"]:
        msg = "must be an array of tables: write [[axis]], not [axis]"
    elif kind in _BOUNDS:
        ctx = err.get("ctx", {})
        bound = next(iter(ctx.values()), "")
        msg = f"must be {_BOUNDS[kind]} {bound}"
    elif kind in _TYPES:
        msg = f"must be {_TYPES[kind]}"
    if "input" in err and kind not in ("value_error", "assertion_error", "missing") \
            and not isinstance(err["input"], (dict, list)):
        where = f"{where} = {_short(err['input'])}"
    return SweepError(f"sweep error: {source}: {where}: {msg}" if where
                      else f"sweep error: {source}: {msg}")


def _parse_spec(data: Any, source: str) -> SweepSpec:
    if isinstance(data, SweepSpec):
        return data
    if not isinstance(data, Mapping):
        raise SweepError(f"sweep error: {source}: a sweep must be a table of keys")
    try:
        return SweepSpec.model_validate(dict(data))
    except ValidationError as exc:
        raise _spec_error(exc, data, source) from None


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a sweep file (structure only; see :func:`plan_sweep`)."""
    return _read_sweep_file(Path(path))[0]


def _read_sweep_file(path: Path) -> tuple[SweepSpec, str]:
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(f"sweep error: {name}: no such file") from None
    except IsADirectoryError:
        raise SweepError(f"sweep error: {name}: is a directory, not a sweep file") from None
    except OSError as exc:
        raise SweepError(f"sweep error: {name}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SweepError(f"sweep error: {name}: not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"sweep error: {name}: invalid TOML: {exc}") from None
    return _parse_spec(data, name), text


# --------------------------------------------------------------------------
# The plan: every grid point as a validated case
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class SweepAxis:
    """A resolved axis: its dimension, coordinate and the keys it sets."""

    name: str
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]     # per key, the values along the axis
    key_names: tuple[str, ...]              # coordinate name of each key
    labels: tuple[str, ...] | None

    @property
    def size(self) -> int:
        return len(self.values[0])

    def coordinate(self, i: int) -> Any:
        return self.labels[i] if self.labels is not None else self.values[0][i]

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "size": self.size,
                "labels": list(self.labels) if self.labels is not None else None,
                "keys": [{"key": k, "name": n, "values": list(v)}
                         for k, n, v in zip(self.keys, self.key_names, self.values)]}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> SweepAxis:
        return cls(name=data["name"], keys=tuple(k["key"] for k in data["keys"]),
                   values=tuple(tuple(k["values"]) for k in data["keys"]),
                   key_names=tuple(k["name"] for k in data["keys"]),
                   labels=tuple(data["labels"]) if data.get("labels") is not None else None)

    def extra_coords(self) -> list[tuple[str, tuple[Any, ...]]]:
        """Coordinates along the axis beside the dimension's own."""
        out = []
        for i, (name, values) in enumerate(zip(self.key_names, self.values)):
            if _scalar_kind(values[0]) == "table":
                continue
            if self.labels is None and i == 0 and name == self.name:
                continue  # it is the dimension coordinate
            if name == self.name:
                name = f"{self.name}_value"
            out.append((name, values))
        return out


@dataclasses.dataclass(frozen=True)
class SweepCase:
    """One grid point."""

    index: tuple[int, ...]           # position on the grid
    values: dict[str, Any]           # coordinate name -> value
    updates: dict[str, Any]          # case key -> value set on the base
    case_toml: str
    id: str                          # "case-<hash>": the file stem

    @property
    def file(self) -> str:
        return f"{self.id}.nc"

    @property
    def error_file(self) -> str:
        return f"{self.id}.error.json"

    def case(self):
        """The validated :class:`flexfin.case.Case`."""
        return _case_from_toml(self.case_toml)


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: the spec, the resolved axes and every case."""

    spec: SweepSpec
    source: str                      # file name or "<spec>", for messages
    text: str                        # TOML of the sweep, for the copy
    base_toml: str
    axes: tuple[SweepAxis, ...]
    cases: tuple[SweepCase, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.size for a in self.axes)

    @property
    def name(self) -> str:
        return self.spec.name or (Path(self.source).stem if self.source != "<spec>" else "sweep")


def case_id(case_toml: str) -> str:
    """The file stem of a case: ``case-`` and 16 hex digits of its TOML's SHA-256."""
    return "case-" + hashlib.sha256(case_toml.encode("utf-8")).hexdigest()[:16]


def _case_from_toml(text: str):
    from flexfin.case import case_from_dict

    return case_from_dict(tomllib.loads(text))


def _flatten_set(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'foil': {'panels': 40}, 'hinge[0]': {...}} -> {'foil.panels': 40, 'hinge[0]': {...}}.

    Plain table names are walked into; a key with an index or a dot is a
    path already and keeps its (table) value whole. A path reached twice
    (``"foil.panels" = 41`` beside ``foil = {panels = 40}``) is refused:
    one of the two would be dropped without a word.
    """
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, Mapping) and _NAME.fullmatch(key) and key != "hinge":
            items = _flatten_set(value, path).items()
        else:
            items = [(path, value)]
        for flat_key, flat_value in items:
            if flat_key in out:
                raise ValueError(f'"{flat_key}" is set twice')
            out[flat_key] = flat_value
    return out


def _first_overlap(keys: Sequence[tuple[str, Any, str]]):
    """The first pair of (key, values, owner) entries whose keys reach a
    common case value, or None. Keys that are not case paths are skipped
    here: planning refuses them, naming their axis."""
    from flexfin.case import updates_overlap

    for i, (key, values, owner) in enumerate(keys):
        for other, other_values, other_owner in keys[:i]:
            try:
                if updates_overlap(key, other, values, other_values):
                    return (other, other_owner), (key, owner)
            except CaseError:
                continue
    return None


def _refuse_overlaps(spec: SweepSpec, updates: Mapping[str, Any], source: str) -> None:
    """Refuse a sweep in which one value of the case is set twice.

    Two axes (or two keys of one zipped axis) that reach a common case value
    would label the grid with values that one of them overrides; so would
    two [set] keys. [set] is applied to the base before the axes, so an axis
    wins over a [set] key it covers, and the grid's labels say so.
    """
    axis_keys = [(m.key, m.resolved(), f"axis {axis.title}")
                 for axis in spec.axis for m in axis.members]
    clash = _first_overlap(axis_keys)
    if clash is not None:
        (a, a_owner), (b, b_owner) = clash
        same = a_owner == b_owner
        where = f"{a_owner} sets" if same else f"{a_owner} and {b_owner} set"
        raise SweepError(f"sweep error: {source}: {where} the same case value "
                         f"(keys {a!r} and {b!r}); one would override the other "
                         "while the grid kept both labels")
    set_keys = [(k, v, "[set]") for k, v in updates.items()]
    clash = _first_overlap(set_keys)
    if clash is not None:
        (a, _), (b, _) = clash
        raise SweepError(f"sweep error: {source}: [set] sets the same case value twice "
                         f"(keys {a!r} and {b!r})")



def _key_matches(axis_key: str, error_path: str) -> bool:
    """Does a case error at ``error_path`` come from setting ``axis_key``?"""
    if not error_path:
        return False
    pattern = re.escape(axis_key).replace(r"\[\*\]", r"\[\d+\]")
    return re.fullmatch(pattern + r"(\..*|\[.*)?", error_path) is not None


def _resolve_base(spec: SweepSpec, source: str, base_dir: Path):
    from flexfin.case import case_from_dict, load_case

    if isinstance(spec.base, str):
        path = Path(spec.base)
        if not path.is_absolute():
            path = base_dir / path
        try:
            base = load_case(path)
        except CaseError as err:
            raise SweepError(f"sweep error: {source}: base = \"{spec.base}\": {err}") from None
    else:
        try:
            base = case_from_dict(spec.base)
        except CaseError as err:
            raise SweepError(f"sweep error: {source}: [base]: {err}") from None
    try:
        updates = _flatten_set(spec.set)
    except ValueError as err:
        raise SweepError(f"sweep error: {source}: [set]: {err}") from None
    _refuse_overlaps(spec, updates, source)
    if updates:
        try:
            base = base.with_updates(updates)
        except CaseError as err:
            raise SweepError(f"sweep error: {source}: [set]: {err}") from None
    return base


def _format_value(v: Any) -> str:
    if isinstance(v, float):
        return repr(v) if len(repr(v)) <= 10 else f"{v:.6g}"
    if isinstance(v, str):
        return f'"{v}"'
    return _short(v)


def plan_sweep(sweep: str | os.PathLike | Mapping[str, Any] | SweepSpec, *,
               base_dir: str | os.PathLike | None = None) -> SweepPlan:
    """Validate a sweep and every case of its grid; nothing runs.

    ``sweep`` is a sweep file, a dict as read from one, or a
    :class:`SweepSpec`. A relative ``base`` path is taken from the sweep
    file's folder (or ``base_dir``, default the working directory, for a
    dict). Raises :class:`SweepError` naming the axis and the case.
    """
    import tomli_w

    if isinstance(sweep, (str, os.PathLike)):
        path = Path(sweep)
        spec, text = _read_sweep_file(path)
        source = str(path)
        folder = Path(base_dir) if base_dir is not None else path.parent
    else:
        source = "<spec>"
        spec = _parse_spec(sweep, source)
        text = tomli_w.dumps(spec.model_dump(mode="python", exclude_none=True))
        folder = Path(base_dir) if base_dir is not None else Path.cwd()
    base = _resolve_base(spec, source, folder)
    base_toml = base.to_toml()

    axes = []
    for axis in spec.axis:
        members = axis.members
        axes.append(SweepAxis(
            name=axis.dim, keys=tuple(m.key for m in members),
            values=tuple(tuple(m.resolved()) for m in members),
            key_names=tuple(axis.dim if axis.zip is None else m.coord_name for m in members),
            labels=tuple(axis.labels) if axis.labels is not None else None))

    shape = tuple(a.size for a in axes)
    total = math.prod(shape)
    cases = []
    for flat, index in enumerate(itertools.product(*(range(n) for n in shape))):
        updates: dict[str, Any] = {}
        values: dict[str, Any] = {}
        for axis, i in zip(axes, index):
            values[axis.name] = axis.coordinate(i)
            for key, vals in zip(axis.keys, axis.values):
                updates[key] = vals[i]
            for name, vals in axis.extra_coords():
                values[name] = vals[i]
        try:
            case = base.with_updates(updates)
        except CaseError as err:
            culprits = [a for a in axes if any(_key_matches(k, err.path) for k in a.keys)]
            where = (f"axis \"{culprits[0].name}\"" if len(culprits) == 1 else
                     "axes " + ", ".join(f'"{a.name}"' for a in (culprits or axes)))
            coords = ", ".join(f"{a.name} = {_format_value(a.coordinate(i))}"
                               for a, i in zip(axes, index))
            reason = str(err).removeprefix("case error: ")
            raise SweepError(f"sweep error: {source}: {where} gives an invalid case "
                             f"{flat + 1} of {total} ({coords}): {reason}") from None
        toml_text = case.to_toml()
        cases.append(SweepCase(index=tuple(index), values=values, updates=updates,
                               case_toml=toml_text, id=case_id(toml_text)))
    return SweepPlan(spec=spec, source=source, text=text, base_toml=base_toml,
                     axes=tuple(axes), cases=tuple(cases))


# --------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------

@functools.lru_cache(maxsize=1)
def _git_state() -> tuple[str, str]:
    """(commit, dirty) of the git checkout holding this package, or 'unknown'."""
    here = Path(__file__).resolve().parent

    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "-C", str(here), *args], capture_output=True,
                              text=True, timeout=10, stdin=subprocess.DEVNULL)

    try:
        head = git("rev-parse", "HEAD")
        # Trust only a repository that tracks this very file, not one that
        # happens to enclose an installed copy (a venv inside a project).
        tracked = git("ls-files", "--error-unmatch", "__init__.py")
        if head.returncode or tracked.returncode:
            return "unknown", "unknown"
        status = git("status", "--porcelain", "--untracked-files=no")
        dirty = "unknown" if status.returncode else ("true" if status.stdout.strip() else "false")
        return head.stdout.strip(), dirty
    except (OSError, subprocess.SubprocessError):
        return "unknown", "unknown"


def git_commit() -> str:
    """``git rev-parse HEAD`` of flexfin's own checkout, or ``"unknown"``."""
    return _git_state()[0]


# --------------------------------------------------------------------------
# Files of the output folder
# --------------------------------------------------------------------------

def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _read_error(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """Hold ``folder/.lock`` (flock) while a sweep writes there."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    path = folder / LOCK
    with open(path, "a+") as handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"sweep error: {folder}: another flexfin sweep is writing there "
                             f"(it holds {path}); wait for it or choose another folder") from None
        except OSError:
            pass  # a file system without locks (some NFS set-ups): go on
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(f"{socket.gethostname()} {os.getpid()}\n")
            handle.flush()
        except OSError:
            pass
        yield


def _remove_temp_files(folder: Path) -> int:
    """Remove what a killed run left half-written (we hold the folder lock)."""
    removed = 0
    for path in folder.iterdir():
        if path.name.endswith(TEMP_SUFFIXES) and path.name.startswith(
                ("case-", MANIFEST, SWEEP_COPY, BASE_COPY)):
            with contextlib.suppress(OSError):
                path.unlink()
                removed += 1
    return removed


def _write_manifest(folder: Path, plan: SweepPlan) -> None:
    header = f"# copy of {plan.source}, as run by flexfin {__version__}\n"
    _write_atomic(folder / SWEEP_COPY, header + plan.text)
    _write_atomic(folder / BASE_COPY, plan.base_toml)
    manifest = {
        "format": MANIFEST_FORMAT,
        "flexfin_version": __version__,
        "name": plan.name,
        "description": plan.spec.description,
        "source": plan.source,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "shape": list(plan.shape),
        "axes": [a.to_json() for a in plan.axes],
        "base_case_toml": plan.base_toml,
        "cases": [{"index": list(c.index), "id": c.id, "file": c.file,
                   "values": c.values, "updates": c.updates} for c in plan.cases],
    }
    _write_atomic(folder / MANIFEST, json.dumps(manifest, indent=1))


# --------------------------------------------------------------------------
# One case (what a worker runs)
# --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Task:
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


def _error_record(task: _Task, kind: str, err: BaseException | None, message: str,
                  tb: str = "", wall_time: float = math.nan) -> dict[str, Any]:
    commit, _ = _git_state()
    return {"id": task.id, "status": "failed", "kind": kind,
            "error_type": type(err).__name__ if err is not None else "",
            "message": message, "traceback": tb,
            "values": json.loads(task.attrs.get("sweep_values_json", "{}")),
            "host": socket.gethostname(), "pid": os.getpid(),
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "wall_time_s": wall_time if math.isfinite(wall_time) else None,
            "flexfin_version": __version__, "git_commit": commit}


def _record_failure(task: _Task, record: dict[str, Any]) -> dict[str, Any]:
    with contextlib.suppress(OSError):
        _write_atomic(task.error_path, json.dumps(record, indent=1))
    return record


def _run_case_task(task: _Task) -> dict[str, Any]:
    """Run one case and write its .nc (or its .error.json); return a summary.

    Never raises for a failure of the case itself: every Exception becomes
    an error record, so one case never stops the others.
    """
    done = read_summary(task.nc_path)
    if done is not None:  # already there (a rerun after a lost pool): keep it
        return {"id": task.id, "status": "done", "metrics": done, "reused": True}
    start = time.perf_counter()
    try:
        case = _case_from_toml(task.case_toml)
        if task.runner is not None:
            runner = task.runner
        else:
            from flexfin.simulation import simulate as runner
        result = runner(case)
    except Exception as err:
        kind = "simulation" if isinstance(err, SimulationError) else "error"
        return _record_failure(task, _error_record(
            task, kind, err, f"{type(err).__name__}: {err}", traceback.format_exc(limit=20),
            time.perf_counter() - start))
    try:
        commit, dirty = _git_state()
        result.dataset.attrs.update(task.attrs)
        result.dataset.attrs.update({"case_toml": task.case_toml, "flexfin_version": __version__,
                                     "git_commit": commit, "git_dirty": dirty,
                                     "sweep_host": socket.gethostname()})
        result.to_netcdf(task.nc_path)
    except Exception as err:  # cannot write: retried on the next run
        return _record_failure(task, _error_record(
            task, "crash", err, f"cannot write {task.nc_path}: {type(err).__name__}: {err}",
            traceback.format_exc(limit=20), time.perf_counter() - start))
    with contextlib.suppress(OSError):
        task.error_path.unlink()
    metrics = {k: float(v) for k, v in result.metrics.items()}
    info = {k: v for k, v in result.info.items() if isinstance(v, (int, float))}
    return {"id": task.id, "status": "done", "metrics": metrics | info}


# --------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------

def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class _Progress:
    """One tqdm bar: cases finished of those to run; running, failed, ETA."""

    def __init__(self, total: int, skipped: int, show: bool | None, desc: str):
        if show is None:
            show = bool(getattr(sys.stderr, "isatty", lambda: False)())
        self.total = total
        self.skipped = skipped
        self.done = 0
        self.failed = 0
        self.running = 0
        self.start = time.monotonic()
        self.bar = None
        if show and total:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="case", file=sys.stderr,
                            dynamic_ncols=True, leave=True,
                            bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| [{elapsed}{postfix}]")
            self._postfix()

    def _postfix(self) -> None:
        if self.bar is None:
            return
        finished = self.done + self.failed
        if finished:
            rate = (time.monotonic() - self.start) / finished
            eta = _clock(rate * (self.total - finished))
        else:
            eta = "?"
        parts = [f"running={self.running}", f"failed={self.failed}"]
        if self.skipped:
            parts.append(f"skipped={self.skipped}")
        parts.append(f"eta={eta}")
        self.bar.set_postfix_str(", ".join(parts), refresh=True)

    def tick(self, running: int) -> None:
        self.running = running
        self._postfix()

    def finished(self, outcome: Mapping[str, Any]) -> None:
        if outcome.get("status") == "done":
            self.done += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self._postfix()

    def close(self) -> None:
        if self.bar is not None:
            self.running = 0
            self._postfix()
            self.bar.close()


# --------------------------------------------------------------------------
# Executors
# --------------------------------------------------------------------------

def _cpu_count() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


_THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                "MKL_NUM_THREADS")


def _watch_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(70)  # the sweep was killed: do not go on alone
        time.sleep(0.25)


def _worker_init(parent: int, threads: int) -> None:
    """Local worker set-up: thread counts, no SIGINT, exit with the parent."""
    import signal
    import threading

    for var in _THREAD_VARS:
        os.environ.setdefault(var, str(threads))
    # Ctrl-C is the parent's to handle: it stops the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="flexfin-parent-watch").start()


def _crash_outcome(task: _Task, err: BaseException | None, message: str) -> dict[str, Any]:
    return _record_failure(task, _error_record(task, "crash", err, message))


def _run_inline(tasks: Sequence[_Task], progress: _Progress) -> None:
    for task in tasks:
        progress.tick(1)
        progress.finished(_run_case_task(task))


def _terminate(pool) -> None:
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _run_pool(tasks: Sequence[_Task], workers: int, progress: _Progress) -> None:
    """Run the tasks in ``workers`` spawned processes, at most one queued per
    worker (so 'running' is true). A pool that breaks (a worker died) is
    replaced; the cases it was running are rerun one at a time, and the one
    that kills its worker alone is recorded as failed."""
    import concurrent.futures as cf
    import multiprocessing
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context("spawn")
    threads = max(1, _cpu_count() // workers)

    def new_pool():
        return cf.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                      initializer=_worker_init,
                                      initargs=(os.getpid(), threads))

    queue = deque(tasks)
    suspects: deque[_Task] = deque()
    inflight: dict[cf.Future, tuple[_Task, bool]] = {}
    pool = new_pool()
    try:
        while queue or suspects or inflight:
            if suspects:
                if not inflight:  # a suspect runs alone
                    task = suspects.popleft()
                    inflight[pool.submit(_run_case_task, task)] = (task, True)
            else:
                while queue and len(inflight) < workers:
                    task = queue.popleft()
                    inflight[pool.submit(_run_case_task, task)] = (task, False)
            progress.tick(len(inflight))
            done, _ = cf.wait(list(inflight), timeout=0.5, return_when=cf.FIRST_COMPLETED)
            broken = False
            for future in done:
                task, alone = inflight.pop(future)
                try:
                    outcome = future.result()
                except BrokenProcessPool as err:
                    broken = True
                    if not alone:
                        suspects.append(task)
                        continue
                    outcome = _crash_outcome(
                        task, err, "the worker process running this case died (killed, out of "
                        "memory, or a crash in compiled code)")
                except Exception as err:  # e.g. a result that cannot be sent back
                    outcome = _crash_outcome(task, err, f"{type(err).__name__}: {err}")
                progress.finished(outcome)
            if broken:
                for task, _alone in inflight.values():
                    suspects.append(task)
                inflight.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


def _connect(address: str, timeout: float):
    """A dask.distributed Client of the scheduler at ``address`` (or file)."""
    try:
        import logging

        from dask.distributed import Client
    except ImportError:
        raise SchedulerError("scheduler error: a Dask scheduler needs dask.distributed "
                             "(pip install 'dask[distributed]')") from None
    use_file = address.endswith(".json") or (os.path.sep in address and "://" not in address)
    kwargs = {"scheduler_file": address} if use_file else {"address": address}
    quiet = [logging.getLogger(n) for n in ("distributed.client", "distributed.comm",
                                            "distributed.core")]
    levels = [log.level for log in quiet]
    for log in quiet:  # the error below says it once, clearly
        log.setLevel(logging.CRITICAL)
    try:
        return Client(**kwargs, timeout=timeout, set_as_default=False)
    except Exception as err:
        what = "scheduler file" if use_file else "scheduler"
        raise SchedulerError(f"scheduler error: cannot reach the Dask {what} {address} within "
                             f"{timeout:g} s: {type(err).__name__}: {err}") from None
    finally:
        for log, level in zip(quiet, levels):
            log.setLevel(level)


def _run_dask(client, tasks: Sequence[_Task], progress: _Progress) -> None:
    """One Dask task per case; the workers write the files."""
    import uuid

    token = uuid.uuid4().hex[:8]
    futures = {client.submit(_run_case_task, task, key=f"flexfin-{task.id}-{token}",
                             pure=False): task for task in tasks}
    pending = set(futures)
    lost = 0
    threads, asked = 0, -math.inf
    try:
        while pending:
            if client.status not in ("running", "connecting", "newly-created"):
                raise SchedulerError(f"scheduler error: lost the Dask scheduler "
                                     f"({client.status}); {len(pending)} cases did not run: "
                                     "run the sweep again to resume")
            if time.monotonic() - asked > 2.0:
                with contextlib.suppress(Exception):
                    threads = sum(client.nthreads().values())
                asked = time.monotonic()
            progress.tick(min(len(pending), threads))
            done = [f for f in pending if f.done()]
            if not done:
                time.sleep(0.2)
                continue
            for future in done:
                pending.discard(future)
                task = futures[future]
                if future.status == "cancelled":
                    lost += 1
                    continue
                try:
                    outcome = future.result()
                except Exception as err:  # KilledWorker, an import error on the worker, ...
                    outcome = _crash_outcome(task, err, f"{type(err).__name__}: {err}")
                progress.finished(outcome)
    finally:
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(list(pending))
    if lost:
        raise SchedulerError(f"scheduler error: the scheduler cancelled {lost} cases; "
                             "run the sweep again to resume")


# --------------------------------------------------------------------------
# run_sweep and open_sweep
# --------------------------------------------------------------------------

def _to_run(plan: SweepPlan, folder: Path, retry_failed: bool) -> tuple[list[SweepCase], int, int]:
    """(cases to run, one per id; how many are done; failures kept as they are)."""
    todo: list[SweepCase] = []
    seen: set[str] = set()
    done = kept = 0
    for case in plan.cases:
        if case.id in seen:
            continue
        seen.add(case.id)
        if read_summary(folder / case.file) is not None:
            done += 1
            continue
        record = _read_error(folder / case.error_file)
        if record is not None and not retry_failed and record.get("kind") in ("simulation",
                                                                              "error"):
            kept += 1
            continue
        todo.append(case)
    return todo, done, kept


def run_sweep(sweep: str | os.PathLike | Mapping[str, Any] | SweepSpec,
              out_dir: str | os.PathLike, workers: int | None = None,
              scheduler: str | None = None, progress: bool | None = None, *,
              retry_failed: bool = False, connect_timeout: float = 5.0,
              base_dir: str | os.PathLike | None = None,
              runner: Callable[[Any], Any] | None = None):
    """Run every case of a sweep not yet done in ``out_dir``; return
    :func:`open_sweep` of it.

    Parameters
    ----------
    sweep : a sweep file, a dict as read from one, or a :class:`SweepSpec`.
    out_dir : the sweep's folder (created); rerunning into it resumes.
    workers : local worker processes; default one per core (at most one per
        case); 0 runs the cases in this process. Ignored with ``scheduler``.
    scheduler : a Dask scheduler address (``tcp://HOST:PORT``) or scheduler
        file; the cases then run on that cluster, one task each.
    progress : a tqdm bar on stderr; None shows it only on a terminal.
    retry_failed : also rerun cases that failed with a simulation error.
    connect_timeout : seconds to reach the scheduler before SchedulerError.
    base_dir : where a relative ``base`` is, for a dict or spec.
    runner : what runs a case (default :func:`flexfin.simulation.simulate`):
        a picklable module-level function of a Case that returns a Result.

    The whole grid is validated before anything runs (:class:`SweepError`);
    a failing case is recorded and does not stop the others. The returned
    Dataset's attrs ``cases_run``, ``cases_reused`` and ``cases_kept_failed``
    say what this call did.
    """
    plan = plan_sweep(sweep, base_dir=base_dir)
    if workers is not None and workers < 0:
        raise SweepError(f"sweep error: workers = {workers}: must be >= 0")
    client = _connect(scheduler, connect_timeout) if scheduler else None
    folder = Path(out_dir)
    try:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise SweepFolderError(f"sweep error: cannot create {folder}: "
                             f"{err.strerror or err}") from None
        with _folder_lock(folder):
            _remove_temp_files(folder)
            _write_manifest(folder, plan)
            todo, reused, kept = _to_run(plan, folder, retry_failed)
            absolute = str(folder.resolve())
            tasks = [_Task(id=c.id, case_toml=c.case_toml, folder=absolute, runner=runner,
                           attrs={"sweep_name": plan.name, "sweep_case_id": c.id,
                                  "sweep_index_json": json.dumps(list(c.index)),
                                  "sweep_values_json": json.dumps(c.values),
                                  "sweep_updates_json": json.dumps(c.updates)})
                     for c in todo]
            bar = _Progress(len(tasks), reused + kept, progress, desc=plan.name)
            try:
                if not tasks:
                    pass
                elif client is not None:
                    _run_dask(client, tasks, bar)
                elif workers == 0:
                    _run_inline(tasks, bar)
                else:
                    n = min(workers or _cpu_count(), len(tasks))
                    _run_pool(tasks, n, bar)
            finally:
                bar.close()
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
    result = open_sweep(folder)
    result.attrs.update({"cases_run": len(tasks), "cases_reused": reused,
                         "cases_kept_failed": kept})
    return result


def _coord_array(values: Sequence[Any]):
    import numpy as np

    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(_is_number(v) for v in values):
        return np.array(values, dtype=float if any(isinstance(v, float) for v in values)
                        else np.int64)
    return np.array([str(v) for v in values], dtype=str)


def open_sweep(path: str | os.PathLike):
    """The results of a sweep folder as one xarray Dataset on its grid.

    One dimension per axis (coordinates as described in this module's
    docstring); a variable for every metric (SPEC Sec. 5) and run fact
    (cycles, steps, fsi_iterations_mean, wall_time_s), NaN where a case
    failed or has not run; ``status`` ("done", "failed" or "missing"),
    ``error`` (the message of a failed case, else "") and ``file`` (the
    case's result file in the folder). Reads only finished files; works
    while a sweep is still running.
    """
    import numpy as np
    import xarray as xr

    folder = Path(path)
    try:
        manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"sweep error: {folder}: not a sweep folder (no {MANIFEST})") from None
    except (OSError, ValueError) as err:
        raise SweepError(f"sweep error: {folder / MANIFEST}: cannot read: {err}") from None
    if manifest.get("format") != MANIFEST_FORMAT:
        raise SweepError(f"sweep error: {folder / MANIFEST}: unknown format "
                         f"{manifest.get('format')!r}")
    axes = [SweepAxis.from_json(a) for a in manifest["axes"]]
    dims = tuple(a.name for a in axes)
    shape = tuple(a.size for a in axes)
    status = np.full(shape, "missing", dtype=object)
    error = np.full(shape, "", dtype=object)
    files = np.full(shape, "", dtype=object)
    cache: dict[str, tuple[str, dict[str, float] | None, str]] = {}
    for case in manifest["cases"]:
        index = tuple(case["index"])
        cid = case["id"]
        files[index] = case["file"]
        if cid not in cache:
            found = read_summary(folder / case["file"])
            if found is not None:
                cache[cid] = ("done", found, "")
            else:
                record = _read_error(folder / f"{cid}.error.json")
                cache[cid] = (("failed", None, str(record.get("message", "")))
                              if record is not None else ("missing", None, ""))
        state, _values, message = cache[cid]
        status[index] = state
        error[index] = message
    # Every metric any case has (a newer solver may add some), in SPEC order first.
    found = {k for _s, values, _m in cache.values() for k in (values or {})}
    names = list(METRIC_KEYS) + sorted(found - set(METRIC_KEYS) - set(INFO_KEYS)) \
        + list(INFO_KEYS)
    data = {k: np.full(shape, np.nan) for k in names}
    for case in manifest["cases"]:
        values = cache[case["id"]][1]
        for key, value in (values or {}).items():
            data[key][tuple(case["index"])] = value
    coords: dict[str, Any] = {}
    for axis in axes:
        coords[axis.name] = xr.Variable(
            axis.name, _coord_array([axis.coordinate(i) for i in range(axis.size)]),
            attrs={"keys": ", ".join(axis.keys)})
        for name, values in axis.extra_coords():
            coords[name] = xr.Variable(axis.name, _coord_array(values), attrs={
                "key": axis.keys[axis.key_names.index(name)] if name in axis.key_names
                else axis.keys[0]})
    variables = {k: (dims, v) for k, v in data.items()}
    variables["status"] = (dims, status.astype(str))
    variables["error"] = (dims, error.astype(str))
    variables["file"] = (dims, files.astype(str))
    ds = xr.Dataset(variables, coords=coords, attrs={
        "sweep_name": manifest.get("name") or "",
        "sweep_dir": str(folder.resolve()),
        "flexfin_version": manifest.get("flexfin_version", ""),
        "base_case_toml": manifest.get("base_case_toml", ""),
    })
    return ds
