"""The plan of a sweep: every grid point as a validated case, before
anything runs.

:func:`plan_sweep` resolves the base case and ``[set]``, refuses two keys
that set one case value ("One value, one owner", docs/sweeps.md), and builds
and validates the case of every grid point, naming the axis and the grid
point of one that is invalid. A case's id (its file stem) is the hash of its
whole TOML.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import os
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from flexfin.errors import CaseError
from flexfin.sweep.errors import SweepError
from flexfin.sweep.spec import (
    MAX_CASES,
    NAME,
    SweepSpec,
    parse_spec,
    read_sweep_file,
    scalar_kind,
    short,
)

__all__ = ["SweepAxis", "SweepCase", "SweepPlan", "case_id", "plan_sweep", "case_from_toml"]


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
            if scalar_kind(values[0]) == "table":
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
        return case_from_toml(self.case_toml)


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


def case_id(case_toml: str, solver: str = "nonlinear") -> str:
    """The file stem of a case: ``case-`` and 16 hex digits of its TOML's
    SHA-256 (for the linear model, of the TOML and the solver's name, so the
    two models' results of one case never share a file)."""
    text = case_toml if solver == "nonlinear" else f"{case_toml}\n# solver = {solver}\n"
    return "case-" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def case_from_toml(text: str):
    """The validated :class:`flexfin.case.Case` of a case's TOML text."""
    from flexfin.case import case_from_dict

    return case_from_dict(tomllib.loads(text))


def flatten_set(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'foil': {'panels': 40}, 'hinge[0]': {...}} -> {'foil.panels': 40, 'hinge[0]': {...}}.

    Plain table names are walked into; a key with an index or a dot is a
    path already and keeps its (table) value whole. A path reached twice
    (``"foil.panels" = 41`` beside ``foil = {panels = 40}``) is refused:
    one of the two would be dropped without a word.
    """
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, Mapping) and NAME.fullmatch(key) and key != "hinge":
            items = flatten_set(value, path).items()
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


def _refuse_axis_overlaps(spec: SweepSpec, source: str) -> None:
    """Refuse a sweep in which one value of the case is set twice.

    Two axes (or two keys of one zipped axis) that reach a common case value
    would label the grid with values that one of them overrides; so would
    two [set] keys (refused by :func:`base_case`). [set] is applied to the
    base before the axes, so an axis wins over a [set] key it covers, and
    the grid's labels say so.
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


def _key_matches(axis_key: str, error_path: str) -> bool:
    """Does a case error at ``error_path`` come from setting ``axis_key``?"""
    if not error_path:
        return False
    pattern = re.escape(axis_key).replace(r"\[\*\]", r"\[\d+\]")
    return re.fullmatch(pattern + r"(\..*|\[.*)?", error_path) is not None


def base_case(spec, base_dir: Path, fail: Callable[[str, str], Exception]):
    """The base case of a sweep or optimization file: ``spec.base`` (a case
    file name, relative to ``base_dir``, or a table of case keys) with
    ``spec.set`` applied. Two [set] keys that reach one case value are
    refused. ``fail(where, reason)`` makes the error to raise."""
    from flexfin.case import case_from_dict, load_case

    if isinstance(spec.base, str):
        path = Path(spec.base)
        if not path.is_absolute():
            path = base_dir / path
        where, read = f'base = "{spec.base}"', lambda: load_case(path)
    else:
        where, read = "[base]", lambda: case_from_dict(spec.base)
    try:
        base = read()
    except CaseError as err:
        raise fail(where, str(err)) from None
    try:
        updates = flatten_set(spec.set)
    except ValueError as err:
        raise fail("[set]", str(err)) from None
    clash = _first_overlap([(k, v, "[set]") for k, v in updates.items()])
    if clash is not None:
        (a, _), (b, _) = clash
        raise fail("[set]", f"sets the same case value twice (keys {a!r} and {b!r})")
    try:
        return base.with_updates(updates) if updates else base
    except CaseError as err:
        raise fail("[set]", str(err)) from None


def _resolve_base(spec: SweepSpec, source: str, base_dir: Path):
    _refuse_axis_overlaps(spec, source)
    return base_case(spec, base_dir,
                     lambda where, reason: SweepError(f"sweep error: {source}: {where}: {reason}"))


def _format_value(v: Any) -> str:
    if isinstance(v, float):
        return repr(v) if len(repr(v)) <= 10 else f"{v:.6g}"
    if isinstance(v, str):
        return f'"{v}"'
    return short(v)


def plan_sweep(sweep: str | os.PathLike | Mapping[str, Any] | SweepSpec, *,
               base_dir: str | os.PathLike | None = None,
               max_cases: int | None = MAX_CASES) -> SweepPlan:
    """Validate a sweep and every case of its grid; nothing runs.

    ``sweep`` is a sweep file, a dict as read from one, or a
    :class:`SweepSpec`. A relative ``base`` path is taken from the sweep
    file's folder (or ``base_dir``, default the working directory, for a
    dict). Raises :class:`SweepError` naming the axis and the case; a grid
    of more than ``max_cases`` points (None: no limit) is refused at once.
    """
    spec, source, text, folder = _read(sweep, base_dir, max_cases)
    base = _resolve_base(spec, source, folder)
    base_toml = base.to_toml()
    axes = tuple(_resolved(axis) for axis in spec.axis)
    return SweepPlan(spec=spec, source=source, text=text, base_toml=base_toml,
                     axes=axes, cases=_grid_cases(base, axes, source, spec.solver))


def _read(sweep: str | os.PathLike | Mapping[str, Any] | SweepSpec,
          base_dir: str | os.PathLike | None,
          max_cases: int | None) -> tuple[SweepSpec, str, str, Path]:
    """(spec, source for messages, TOML text for the copy, folder of ``base``)."""
    if isinstance(sweep, (str, os.PathLike)):
        path = Path(sweep)
        spec, text = read_sweep_file(path, max_cases)
        return spec, str(path), text, Path(base_dir) if base_dir is not None else path.parent
    import tomli_w

    source = "<spec>"
    spec = parse_spec(sweep, source, max_cases)
    text = tomli_w.dumps(spec.model_dump(mode="python", exclude_none=True))
    return spec, source, text, Path(base_dir) if base_dir is not None else Path.cwd()


def _resolved(axis) -> SweepAxis:
    """An ``[[axis]]`` of the file as the plan holds it."""
    members = axis.members
    return SweepAxis(
        name=axis.dim, keys=tuple(m.key for m in members),
        values=tuple(tuple(m.resolved()) for m in members),
        key_names=tuple(axis.dim if axis.zip is None else m.coord_name for m in members),
        labels=tuple(axis.labels) if axis.labels is not None else None)


def _grid_cases(base, axes: Sequence[SweepAxis], source: str,
                solver: str = "nonlinear") -> tuple[SweepCase, ...]:
    """Every grid point, the last axis varying fastest, as a validated case."""
    shape = tuple(a.size for a in axes)
    total = math.prod(shape)
    cases = []
    for flat, index in enumerate(itertools.product(*(range(n) for n in shape))):
        values, updates = _grid_point(axes, index)
        try:
            case = base.with_updates(updates)
        except CaseError as err:
            raise _invalid_case(err, axes, index, f"{flat + 1} of {total}", source) from None
        if solver == "linear":
            _refuse_unlinearizable(case, axes, index, f"{flat + 1} of {total}", source)
        toml_text = case.to_toml()
        cases.append(SweepCase(index=tuple(index), values=values, updates=updates,
                               case_toml=toml_text, id=case_id(toml_text, solver)))
    _refuse_one_case_twice(cases, axes, source)
    return tuple(cases)


def _refuse_one_case_twice(cases: Sequence[SweepCase], axes: Sequence[SweepAxis],
                           source: str) -> None:
    """Two grid points whose cases are one (values the case reads alike,
    e.g. two spellings of a name) would show one result under two labels."""
    first: dict[str, SweepCase] = {}
    for case in cases:
        other = first.setdefault(case.id, case)
        if other is case:
            continue
        where = [f'"{a.name}" = {_format_value(a.coordinate(i))} and '
                 f"{_format_value(a.coordinate(j))}"
                 for a, i, j in zip(axes, other.index, case.index) if i != j]
        raise SweepError(f"sweep error: {source}: axis {'; axis '.join(where)} give one and "
                         "the same case (one result under two labels): give each value once")


def _grid_point(axes: Sequence[SweepAxis], index: Sequence[int]) -> tuple[dict, dict]:
    """(coordinate name -> value, case key -> value) at one grid index."""
    updates: dict[str, Any] = {}
    values: dict[str, Any] = {}
    for axis, i in zip(axes, index):
        values[axis.name] = axis.coordinate(i)
        for key, vals in zip(axis.keys, axis.values):
            updates[key] = vals[i]
        for name, vals in axis.extra_coords():
            values[name] = vals[i]
    return values, updates


def _invalid_case(err: CaseError, axes: Sequence[SweepAxis], index: Sequence[int],
                  which: str, source: str) -> SweepError:
    """The refusal of an invalid grid point: the axis (or axes) to blame,
    the grid point's coordinates and the case error."""
    culprits = [a for a in axes if any(_key_matches(k, err.path) for k in a.keys)]
    where = (f"axis \"{culprits[0].name}\"" if len(culprits) == 1 else
             "axes " + ", ".join(f'"{a.name}"' for a in (culprits or axes)))
    coords = ", ".join(f"{a.name} = {_format_value(a.coordinate(i))}"
                       for a, i in zip(axes, index))
    reason = str(err).removeprefix("case error: ")
    return SweepError(f"sweep error: {source}: {where} gives an invalid case "
                      f"{which} ({coords}): {reason}")


def _refuse_unlinearizable(case, axes, index, which: str, source: str) -> None:
    """A ``solver = "linear"`` sweep: every grid point must be a case the
    linear model represents (refused before anything runs, like an invalid one)."""
    from flexfin.linear import check_linearizable

    try:
        check_linearizable(case)
    except CaseError as err:
        raise _invalid_case(err, axes, index, which, source) from None
