"""What the paper's whole study left on disk, read back: its sweep
folders, ``docs/figures/figures_data.json`` and the study's log.

This module owns :class:`Sweep` (one study on its grid: metrics and run
facts per grid point, NaN where a case is not done), the readers of a sweep
folder (:func:`read_sweep`, by :func:`flexfin.sweep.dataset.open_sweep`,
with the code versions stamped on the result files) and of
``figures_data.json`` (:func:`from_figures_data`: metrics only), and the
log's wall times per sweep (:func:`read_log`, :func:`sweep_wall`).  The
numbers computed from them are :mod:`flexfin.studies.report`'s.
"""

from __future__ import annotations

import datetime as dt
import json
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexfin.sweep.dataset import open_sweep, python_name
from flexfin.sweep.errors import SweepError

ONE_DIMS = ("lambda", "pi_k")
TWO_DIMS = ("pi_k",)


@dataclass(frozen=True)
class Sweep:
    """One study on its grid: metrics and run facts per grid point (NaN
    where a case is not done), the cases' status, and the resolution."""

    label: str
    dims: tuple[str, ...]
    coords: dict[str, np.ndarray]
    data: dict[str, np.ndarray]
    status: np.ndarray
    errors: np.ndarray
    resolution: str
    source: str
    max_cycles: int | None = None
    code: dict[str, int] | None = None  # "commit[ (dirty)]" -> cases run with it

    @property
    def done(self) -> np.ndarray:
        return self.status == "done"

    def get(self, key: str) -> np.ndarray:
        """A variable on the grid (all NaN when the source lacks it)."""
        return self.data.get(key, np.full(self.status.shape, np.nan))

    def row(self, i: int) -> Sweep:
        """Row ``i`` of a one-hinge grid (one lambda) as a sweep over Pi_k."""
        return Sweep(f"{self.label}, lambda {self.coords['lambda'][i]:g}", TWO_DIMS,
                     {"pi_k": self.coords["pi_k"]}, {k: v[i] for k, v in self.data.items()},
                     self.status[i], self.errors[i], self.resolution, self.source,
                     self.max_cycles)

    def where(self, index) -> str:
        """A grid point as text, ``lambda 0.2, Pi_k 0.26``."""
        index = np.atleast_1d(index)
        return ", ".join(f"{'Pi_k' if d == 'pi_k' else d} {self.coords[d][i]:.3g}"
                         for d, i in zip(self.dims, index))


def read_sweep(folder: Path, dims: Sequence[str], label: str) -> Sweep | None:
    """A sweep folder by :func:`flexfin.sweep.dataset.open_sweep` (None if it holds no
    manifest yet: the sweep has not started)."""
    if not (Path(folder) / "cases.json").is_file():
        return None
    try:
        # The Dataset names an axis called like a Python keyword with "_".
        ds = open_sweep(folder).rename({python_name(d): d for d in dims
                                        if python_name(d) != d}).transpose(*dims)
    except SweepError as err:
        raise SystemExit(f"error: {label}: {err}") from None
    except ValueError:  # transpose: not this study's axes
        raise SystemExit(f"error: {label}: {folder} is not a sweep over "
                         f"{' x '.join(dims)}") from None
    skip = {"status", "error", "file"}
    data = {k: np.asarray(ds[k].values, dtype=float) for k in ds.data_vars if k not in skip}
    return Sweep(label, tuple(dims), {d: np.asarray(ds[d].values, dtype=float) for d in dims},
                 data, np.asarray(ds["status"].values, dtype=str),
                 np.asarray(ds["error"].values, dtype=str),
                 _resolution(ds.attrs.get("base_case_toml", "")), str(folder),
                 _max_cycles(ds.attrs.get("base_case_toml", "")),
                 _code_versions(Path(folder), ds["file"].values[ds["status"].values == "done"]))


def _code_versions(folder: Path, files: Sequence[str]) -> dict[str, int]:
    """How many case files each code version wrote: the ``git_commit`` and
    ``git_dirty`` attributes a sweep worker stamps on its results (the
    worker's checkout when it first wrote one; "dirty": uncommitted edits
    in the working tree it imported from)."""
    from flexfin.results.netcdf import read_attributes

    counts: dict[str, int] = {}
    for name in files:
        try:
            attrs = read_attributes(folder / str(name))
            commit, dirty = (_text(attrs.get("git_commit", "unknown")),
                             _text(attrs.get("git_dirty", "unknown")))
        except OSError:
            continue
        key = commit[:7] + (" (dirty)" if dirty == "true" else "")
        counts[key] = counts.get(key, 0) + 1
    return counts


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _max_cycles(case_toml: str) -> int | None:
    try:
        return int(tomllib.loads(case_toml)["solver"]["max_cycles"])
    except (tomllib.TOMLDecodeError, KeyError, ValueError):
        return None


def _resolution(case_toml: str) -> str:
    """``panels x steps per cycle`` of a sweep's base case."""
    try:
        case = tomllib.loads(case_toml)
        return (f"{case['foil']['panels']} panels, {case['solver']['steps_per_cycle']} steps "
                f"per cycle, coupling `{case['solver'].get('coupling', 'aitken')}`")
    except (tomllib.TOMLDecodeError, KeyError):
        return "?"


def from_figures_data(path: Path, which: str, label: str) -> Sweep:
    """The one- or two-hinge study of ``figures_data.json`` (``which``
    "one_hinge" / "two_hinges"): metrics only, done where A* is finite."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    study = data[which]
    pi_k = np.asarray(study["pi_k"], dtype=float)
    if which == "one_hinge":
        lambdas = np.asarray(study["lambda"], dtype=float)
        curves = [study["curves"][f"{lam:g}"] for lam in lambdas]
        values = {k: np.array([c[k] for c in curves], dtype=float) for k in curves[0]}
        dims, coords = ONE_DIMS, {"lambda": lambdas, "pi_k": pi_k}
    else:
        values = {k: np.asarray(v, dtype=float) for k, v in study["curve"].items()}
        dims, coords = TWO_DIMS, {"pi_k": pi_k}
    status = np.where(np.isfinite(values["A_star"]), "done", "missing")
    res = data.get("resolution")
    return Sweep(label, dims, coords, values, status, np.full(status.shape, ""),
                 "150 panels, 150 steps per cycle, coupling `iqn`" if res == "examples' default"
                 else str(res), str(path))


def load_sweeps(one: Path, two: Path, default_one: Path | None, default_two: Path | None,
                figures_data: Path, two_dask: Path | None = None) -> dict[str, Sweep | None]:
    """The paper-resolution sweeps (None where a folder holds no manifest
    yet) and the default ones: by folder, or from ``figures_data`` where a
    folder is missing."""
    def default(folder, which, dims):
        if folder and Path(folder).is_dir():
            found = read_sweep(Path(folder), dims, f"default {which}")
            if found is not None:
                return found
        return from_figures_data(Path(figures_data), which, f"default {which}")

    sweeps = {"default_one": default(default_one, "one_hinge", ONE_DIMS),
              "default_two": default(default_two, "two_hinges", TWO_DIMS),
              "paper_one": read_sweep(Path(one), ONE_DIMS, "paper one hinge"),
              "paper_two": read_sweep(Path(two), TWO_DIMS, "paper two hinges")}
    if two_dask:
        sweeps["paper_two_dask"] = read_sweep(Path(two_dask), TWO_DIMS, "paper two, Dask")
    return sweeps


# --------------------------------------------------------------------------
# The study's log (wall times of the sweeps)
# --------------------------------------------------------------------------

_START = re.compile(r"^start (?P<what>.+?) (?P<time>\d{4}-\d\d-\d\dT[\d:]+) load "
                    r"(?P<load>[\d. ]+?)(?: commit (?P<commit>\S+))?$")
_END = re.compile(r"^end (?P<what>.+?) rc=(?P<rc>-?\d+) wall=(?P<wall>[\d.]+) s "
                  r"(?P<time>\d{4}-\d\d-\d\dT[\d:]+) load (?P<load>[\d. ]+)$")


def read_log(path: Path | None, now: dt.datetime | None = None) -> dict[str, dict[str, Any]]:
    """Each sweep of the log: start, end, wall (s), exit code and the load
    averages (1, 5, 15 min) at its start and end.  A sweep without a start
    line starts where the one before it ended; one without an end line is
    ``running`` with its wall time so far (to ``now``)."""
    if path is None or not Path(path).is_file():
        return {}
    sweeps: dict[str, dict[str, Any]] = {}
    previous: dict[str, Any] | None = None
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if m := _START.match(line.strip()):
            previous = {"start": _utc(m["time"]), "load_start": m["load"].strip(),
                        "commit": m["commit"]}
        elif m := _END.match(line.strip()):
            wall, end = float(m["wall"]), _utc(m["time"])
            entry = {"start": end - dt.timedelta(seconds=wall), "load_start": None,
                     **(previous or {}), "end": end, "wall_s": wall, "rc": int(m["rc"]),
                     "load_end": m["load"].strip(), "running": False}
            sweeps[m["what"]] = entry
            previous = None
    if previous is not None:
        elapsed = ((now or dt.datetime.now(dt.timezone.utc)) - previous["start"]).total_seconds()
        sweeps["(running)"] = {**previous, "end": None, "wall_s": elapsed, "running": True}
    return sweeps


def _utc(text: str) -> dt.datetime:
    return dt.datetime.fromisoformat(text).replace(tzinfo=dt.timezone.utc)


def sweep_wall(log: Mapping[str, Mapping[str, Any]], what: str,
               after: str | None = None) -> dict[str, Any] | None:
    """The log's entry of sweep ``what``; a sweep still running is the
    open entry when the sweep ``after`` it (or nothing) has ended."""
    if what in log:
        return dict(log[what])
    running = log.get("(running)")
    if running is not None and (after is None or after in log):
        return dict(running)
    return None
