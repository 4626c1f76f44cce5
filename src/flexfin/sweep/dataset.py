"""A sweep folder read back as one xarray Dataset on the grid of its axes
(:func:`open_sweep`; the variables and coordinates are docs/sweeps.md)."""

from __future__ import annotations

import keyword
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from flexfin.results.result import INFO_KEYS, METRIC_KEYS, read_summary, variable_meta
from flexfin.sweep.plan import SweepAxis
from flexfin.sweep.spec import is_number
from flexfin.sweep.store import read_error, read_manifest

__all__ = ["open_sweep", "python_name"]


def python_name(name: str) -> str:
    """The Dataset name of a sweep axis or coordinate: ``name`` itself,
    or, where it is a Python keyword (``lambda``), ``name`` + "_"
    (``lambda_``), so that ``ds.sel(lambda_=0.2)`` is valid Python. Axis
    names are identifiers already (the sweep file's rule)."""
    return f"{name}_" if keyword.iskeyword(name) else name


_STRING_META = {"status": '"done", "failed" or "missing"',
                "error": "the message of a failed case, else empty",
                "file": "the case's result file in the sweep folder"}

# (status, metrics and run facts or None, error message) of one case id
_State = tuple[str, "dict[str, float] | None", str]


def open_sweep(path: str | os.PathLike):
    """The results of a sweep folder as one xarray Dataset on its grid.

    One dimension per axis, named as the axis (a Python keyword with "_"
    appended: ``lambda_``, :func:`python_name`), its coordinate's attribute
    ``key`` the case key path (docs/sweeps.md); a
    variable for every metric (docs/theory.md Sec. 3) and run fact (cycles,
    steps, fsi_iterations_mean, wall_time_s), NaN where a case failed or has
    not run; ``status`` ("done", "failed" or "missing"), ``error`` (the
    message of a failed case, else "") and ``file`` (the case's result file
    in the folder). Reads only finished files; works while a sweep is still
    running. Every metric and run fact carries ``units`` and
    ``long_name`` as in a run's file.
    """
    import xarray as xr

    folder = Path(path)
    manifest = read_manifest(folder)
    axes = [SweepAxis.from_json(a) for a in manifest["axes"]]
    dims = tuple(python_name(a.name) for a in axes)
    shape = tuple(a.size for a in axes)
    states = _case_states(folder, manifest["cases"])
    variables = _grid_variables(manifest["cases"], states, dims, shape)
    return xr.Dataset(variables, coords=_coordinates(axes), attrs={
        "sweep_name": manifest.get("name") or "",
        "sweep_dir": str(folder.resolve()),
        "flexfin_version": manifest.get("flexfin_version", ""),
        "base_case_toml": manifest.get("base_case_toml", ""),
    })


def _case_states(folder: Path, cases: Sequence[Mapping[str, Any]]) -> dict[str, _State]:
    """What the folder holds for each case id: done, failed or missing."""
    states: dict[str, _State] = {}
    for case in cases:
        cid = case["id"]
        if cid in states:
            continue
        found = read_summary(folder / case["file"], cid)
        if found is not None:
            states[cid] = ("done", found, "")
        else:
            record = read_error(folder / f"{cid}.error.json")
            states[cid] = (("failed", None, str(record.get("message", "")))
                           if record is not None else ("missing", None, ""))
    return states


def _grid_variables(cases: Sequence[Mapping[str, Any]], states: Mapping[str, _State],
                    dims: tuple[str, ...], shape: tuple[int, ...]) -> dict[str, Any]:
    """The metrics, run facts, status, error and file of every grid point."""
    import numpy as np

    status = np.full(shape, "missing", dtype=object)
    error = np.full(shape, "", dtype=object)
    files = np.full(shape, "", dtype=object)
    for case in cases:
        index = tuple(case["index"])
        files[index] = case["file"]
        state, _values, message = states[case["id"]]
        status[index] = state
        error[index] = message
    # Every metric any case has (a newer solver may add some), in METRIC_KEYS order first.
    found = {k for _s, values, _m in states.values() for k in (values or {})}
    names = list(METRIC_KEYS) + sorted(found - set(METRIC_KEYS) - set(INFO_KEYS)) \
        + list(INFO_KEYS)
    # A run fact named like an axis (info["panels"] on a "panels" axis) is
    # that axis's coordinate already: a variable too would clash with it.
    names = [k for k in names if k not in dims]
    data = {k: np.full(shape, np.nan) for k in names}
    for case in cases:
        values = states[case["id"]][1]
        for key, value in (values or {}).items():
            if key in data:
                data[key][tuple(case["index"])] = value
    variables = {k: (dims, v, _attrs(k)) for k, v in data.items()}
    variables["status"] = (dims, status.astype(str), {"long_name": _STRING_META["status"]})
    variables["error"] = (dims, error.astype(str), {"long_name": _STRING_META["error"]})
    variables["file"] = (dims, files.astype(str), {"long_name": _STRING_META["file"]})
    return variables


def _attrs(key: str) -> dict[str, str]:
    """units and long_name of a metric or run fact, as in a run's file."""
    meta = variable_meta(key)
    return {} if meta is None else {"units": meta[0], "long_name": meta[1]}


def _coordinates(axes: Sequence[SweepAxis]) -> dict[str, Any]:
    """Each axis's coordinate, and the further coordinates along it."""
    import xarray as xr

    coords: dict[str, Any] = {}
    for axis in axes:
        dim = python_name(axis.name)
        keys = ", ".join(axis.keys)
        coords[dim] = xr.Variable(
            dim, _coord_array([axis.coordinate(i) for i in range(axis.size)]),
            attrs={"key": keys, "keys": keys, "axis_name": axis.name,
                   "long_name": f"sweep axis {axis.name!r} ({keys})"})
        for name, values in axis.extra_coords():
            key = (axis.keys[axis.key_names.index(name)] if name in axis.key_names
                   else axis.keys[0])
            coords[python_name(name)] = xr.Variable(dim, _coord_array(values), attrs={
                "key": key, "long_name": f"{key} along sweep axis {axis.name!r}"})
    return coords


def _coord_array(values: Sequence[Any]):
    """Booleans, numbers (float if any is) or else strings, as a numpy array."""
    import numpy as np

    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(is_number(v) for v in values):
        return np.array(values, dtype=float if any(isinstance(v, float) for v in values)
                        else np.int64)
    return np.array([str(v) for v in values], dtype=str)
