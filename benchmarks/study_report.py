"""The paper's whole study at its resolution against the default resolution:
what the resolution changes in each claim, and what the study cost.

Usage::

    python benchmarks/study_report.py --one DIR --two DIR [--two-dask DIR | --two-on dask]
        [--log FILE] [--default-one DIR] [--default-two DIR] [--rigid FILE] [--json FILE]
        [--write-docs [--stage]]

``--one`` / ``--two``: the sweep folders of ``examples/paper_one_hinge_fine.toml``
and ``paper_two_hinges_fine.toml`` (700 panels, 800 steps per cycle);
``--two-dask``: the same two-hinge sweep run on a Dask cluster; ``--two-on
dask``: ``--two`` itself ran on the Dask cluster, with no pool run (its
wall is the log's ``two-hinge dask`` entry).  The default
resolution (150 x 150) is read from ``--default-one`` / ``--default-two``
(default: ``docs/figures/sweeps/one_hinge`` and ``two_hinges``, the folders
``flexfin figures`` left there) or, where a folder is missing, from
``docs/figures/figures_data.json`` (metrics only: no settling, cycles or
times).  ``--log``: the study's log (lines ``start <sweep> <UTC time> load
a b c commit X`` and ``end <sweep> rc=N wall=S s <UTC time> load a b c``,
as the study's driver script wrote them; docs/performance.md) for the sweeps' wall times.
``--rigid``: a rigid result file at the paper's resolution (for eta over the
rigid eta).

Works on a study still running: every number says how many cases it rests
on, and the cases not yet in are listed.  The peaks are those of
``flexfin figures`` (:func:`flexfin.studies.paper.resonance_peak`: the grid's
maximum and the vertex of the parabola through it and its neighbours; the
claims by :func:`flexfin.studies.paper.paper_claims`).  ``--write-docs``
replaces the marked section of docs/studies/paper.md ("At the paper's
resolution") and the marked body of docs/performance.md's section "The
paper's whole study at its resolution";
``--stage`` also stages exactly those regions on top of HEAD's version of
each file (another engineer's uncommitted edits to it stay unstaged).
Reads result files' attributes only: light on the CPU.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import re
import subprocess
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexfin.studies.paper import paper_claims, resonance_peak

ROOT = Path(__file__).resolve().parents[1]
RESULTS_MD = ROOT / "docs" / "studies" / "paper.md"
PERFORMANCE_MD = ROOT / "docs" / "performance.md"
FIGURES_DATA = ROOT / "docs" / "figures" / "figures_data.json"
DEFAULT_ONE = ROOT / "docs" / "figures" / "sweeps" / "one_hinge"
DEFAULT_TWO = ROOT / "docs" / "figures" / "sweeps" / "two_hinges"

RESULTS_START = "<!-- paper_resolution_study:start -->"
RESULTS_END = "<!-- paper_resolution_study:end -->"
RESULTS_HEADING = "## At the paper's resolution (700 panels, 800 steps per cycle)"
CLAIMS_HEADING = "## The paper's claims"
CLAIMS_POINTER = ("(The same claims at the paper's resolution, 700 panels and 800 steps "
                  "per cycle: section \"At the paper's resolution\" above.)")
COST_START = "<!-- paper_study_cost:start -->"
COST_END = "<!-- paper_study_cost:end -->"
COST_HEADING = "### The paper's whole study at its resolution"

ONE_DIMS = ("lambda", "pi_k")
TWO_DIMS = ("pi_k",)
COMPARED = ("Ct", "Cp", "eta", "A_star")
EQUAL_PI_K = np.linspace(0.05, 1.0, 12)
"""The paper's twelve equally spaced Pi_k (the refined grids hold them)."""
DIP_DEPTH = 0.02
"""A local minimum splits a curve into two peaks only when both sides rise
above it by this fraction of its value (a wobble of a flat curve does not)."""


# --------------------------------------------------------------------------
# Reading the sweeps
# --------------------------------------------------------------------------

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
    """A sweep folder by :func:`flexfin.open_sweep` (None if it holds no
    manifest yet: the sweep has not started)."""
    from flexfin import open_sweep
    from flexfin.sweep import SweepError

    if not (Path(folder) / "cases.json").is_file():
        return None
    try:
        ds = open_sweep(folder).transpose(*dims)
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
    import h5py

    counts: dict[str, int] = {}
    for name in files:
        try:
            with h5py.File(folder / str(name), "r") as f:
                commit, dirty = (_text(f.attrs.get("git_commit", "unknown")),
                                 _text(f.attrs.get("git_dirty", "unknown")))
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


# --------------------------------------------------------------------------
# Peaks, claims and changes
# --------------------------------------------------------------------------

def curve_peaks(x: np.ndarray, y: np.ndarray) -> tuple[list[dict], list[dict]]:
    """The peaks of a curve with more than one (a two-hinge A*), and the
    dips between them.

    The grid is split at each interior local minimum that both sides rise
    above by ``DIP_DEPTH`` of its value; each part's peak is
    :func:`resonance_peak` (grid maximum, parabola through it and its
    neighbours), each dip the same of -y.  Returns (peaks, dips) as dicts
    ``{"grid", "parabolic", "value"}``; NaNs (cases not in) are skipped as
    minima but kept in place.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    finite = np.nonzero(np.isfinite(y))[0]
    dips = [j for a, j, b in zip(finite, finite[1:], finite[2:])
            if y[j] < y[a] and y[j] < y[b] and _deep(y, j)]
    bounds = [0, *dips, len(y) - 1]
    peaks = [_as_value(resonance_peak(x[a:b + 1], y[a:b + 1]))
             for a, b in zip(bounds[:-1], bounds[1:])]
    lows = []
    for j in dips:
        low = _as_value(resonance_peak(x[j - 1:j + 2], -y[j - 1:j + 2]))
        lows.append({**low, "value": -low["value"]})
    return peaks, lows


def _deep(y: np.ndarray, j: int) -> bool:
    """Both sides of y[j] reach above it by DIP_DEPTH of |y[j]|."""
    left, right = np.nanmax(y[:j]), np.nanmax(y[j + 1:])
    return min(left, right) - y[j] > DIP_DEPTH * abs(y[j])


def _as_value(peak: Mapping[str, Any]) -> dict[str, Any]:
    """resonance_peak's dict with its maximum under "value" (any curve)."""
    return {"grid": peak["grid"], "parabolic": peak["parabolic"], "value": peak["A_star_max"]}


def equal_grid_index(pi_k: np.ndarray) -> np.ndarray | None:
    """Where the twelve equally spaced Pi_k sit on a grid (None: not all there)."""
    idx = [int(np.argmin(np.abs(pi_k - p))) for p in EQUAL_PI_K]
    return np.array(idx) if np.allclose(pi_k[idx], EQUAL_PI_K, atol=1e-9) else None


def one_hinge_summary(sweep: Sweep, rigid_eta: float | None = None,
                      among: np.ndarray | None = None) -> dict[str, Any]:
    """Per lambda: the A* and Ct peaks, Ct over the twelve equally spaced
    Pi_k, eta at the grid's ends and whether it rises monotonically, A* at
    the last Pi_k, Ct at the first, cases in and unsettled (also among the
    grid points of the mask ``among``: the other resolution's cases in);
    and the claims of :func:`paper_claims` over the grid.  A row with a
    case not in has no peaks (the missing case may hold one)."""
    lambdas, pi_k = sweep.coords["lambda"], sweep.coords["pi_k"]
    a_star, ct, eta = sweep.get("A_star"), sweep.get("Ct"), sweep.get("eta")
    complete = [bool(np.all(sweep.done[i])) for i in range(len(lambdas))]
    # A row with cases not in has no peak yet: a missing case may hold it.
    resonance = {f"{lam:g}": resonance_peak(pi_k, a_star[i])
                 for i, lam in enumerate(lambdas) if complete[i]}
    one = {"lambda": lambdas, "pi_k": pi_k, "Ct": ct, "eta": eta,
           "rigid": {"eta": rigid_eta} if rigid_eta else {}}
    claims = paper_claims(one, {"pi_k": np.array([]), "Ct": np.array([])}, resonance,
                          {"grid": None})
    equal = equal_grid_index(pi_k)
    no_peak = {"grid": None, "parabolic": None, "value": None}
    rows = {}
    for i, lam in enumerate(lambdas):
        key = f"{lam:g}"
        rows[key] = {
            "cases": int(np.sum(sweep.done[i])), "of": len(pi_k),
            "missing_pi_k": [float(p) for p, d in zip(pi_k, sweep.done[i]) if not d],
            "A_star_peak": _as_value(resonance[key]) if complete[i] else no_peak,
            "Ct_peak": _as_value(resonance_peak(pi_k, ct[i])) if complete[i] else no_peak,
            "Ct_mean_equal_12": (float(np.mean(ct[i][equal]))
                                 if equal is not None and np.all(np.isfinite(ct[i][equal]))
                                 else None),
            "eta_first": _finite(eta[i][0]), "eta_last": _finite(eta[i][-1]),
            "eta_monotonic": (claims["eta_increasing_with_pi_k_per_lambda"][key] if complete[i]
                              else _rises_so_far(eta[i])),
            "A_star_last": _finite(a_star[i][-1]), "Ct_first": _finite(ct[i][0]),
            "unsettled": unsettled(sweep, (i,)),
            "unsettled_among": (None if among is None else unsettled(sweep, (i,), among)),
        }
    every = all(complete)
    return {"per_lambda": rows, "complete": every,
            "eta_max": claims.get("eta_max_one_hinge") if every else None,
            "eta_max_over_rigid": claims.get("eta_max_over_rigid") if every else None,
            "resonance_spread": claims["resonance_pi_k_spread"] if every else None}


def _rises_so_far(values: np.ndarray) -> bool | None:
    """Whether a row with cases missing rises throughout: False once two of
    its cases in fall, else undecided (None)."""
    v = values[np.isfinite(values)]
    return False if v.size > 1 and np.any(np.diff(v) <= 0) else None


def two_hinge_summary(sweep: Sweep, one: Sweep | None) -> dict[str, Any]:
    """The two-hinge curve's A* peaks and dip, Ct peaks, eta at the ends,
    and where it beats every one-hinge foil in Ct (Pi_k > 0.3,
    :func:`paper_claims`)."""
    pi_k = sweep.coords["pi_k"]
    a_peaks, a_dips, ct_peaks = [], [], []
    if np.all(sweep.done):  # a case not in may hold a peak
        a_peaks, a_dips = curve_peaks(pi_k, sweep.get("A_star"))
        ct_peaks, _ = curve_peaks(pi_k, sweep.get("Ct"))
    beats = None
    if one is not None and np.all(one.done):  # a one-hinge case not in may beat it
        ones = {"lambda": one.coords["lambda"], "pi_k": one.coords["pi_k"], "Ct": one.get("Ct"),
                "eta": one.get("eta"), "rigid": {}}
        claims = paper_claims(ones, {"pi_k": pi_k, "Ct": sweep.get("Ct")}, {}, {"grid": None})
        beats = claims["two_hinge_Ct_vs_best_one_hinge_pi_k_gt_0.3"]
    eta = sweep.get("eta")
    return {"cases": int(np.sum(sweep.done)), "of": sweep.done.size,
            "missing_pi_k": [float(p) for p, d in zip(pi_k, sweep.done) if not d],
            "A_star_peaks": a_peaks, "A_star_dips": a_dips, "Ct_peaks": ct_peaks,
            "eta_first": _finite(eta[0]), "eta_last": _finite(eta[-1]),
            "beats_every_one_hinge_at": (None if beats is None else
                                         [k for k, v in beats.items() if v["two_beats_all"]]),
            "compared_with_one_hinge_at": None if beats is None else list(beats),
            "unsettled": unsettled(sweep, ())}


def unsettled(sweep: Sweep, index: tuple, among: np.ndarray | None = None) -> int | None:
    """Cases done (and in ``among``, a mask on the grid, if given) that
    reached max_cycles unsettled (info periodic = false); None when the
    source does not record it."""
    periodic = sweep.get("periodic")[index]
    done = sweep.done[index] if among is None else (sweep.done & among)[index]
    if not np.any(np.isfinite(periodic[done])):
        return None
    return int(np.sum(done & (periodic == 0)))


def relative_changes(paper: Sweep, default: Sweep,
                     keys: Sequence[str] = COMPARED) -> dict[str, dict[str, Any]]:
    """Per metric, (paper - default) / |default| over the cases done at
    both resolutions: the median of its size, the same over the cases
    settled (periodic) at both, the largest (signed) and where."""
    both = paper.done & default.done
    settled = both & (paper.get("periodic") == 1) & (default.get("periodic") == 1)
    out = {}
    for key in keys:
        with np.errstate(divide="ignore", invalid="ignore"):
            change = (paper.get(key) - default.get(key)) / np.abs(default.get(key))
        ok = both & np.isfinite(change)
        if not np.any(ok):
            out[key] = {"cases": 0}
            continue
        size = np.where(ok, np.abs(change), -np.inf)
        worst = np.unravel_index(int(np.argmax(size)), size.shape)
        out[key] = {"cases": int(ok.sum()), "median_abs": float(np.median(np.abs(change[ok]))),
                    "median_signed": float(np.median(change[ok])),
                    "settled_cases": int(np.sum(settled & ok)),
                    "median_abs_settled": (float(np.median(np.abs(change[settled & ok])))
                                           if np.any(settled & ok) else None),
                    "max_signed": float(change[worst]), "where": paper.where(worst)}
    return out


def run_facts(sweep: Sweep) -> dict[str, Any]:
    """Cases done / failed / missing (with the failures' messages),
    unsettled, coupling fallbacks (steps IQN handed to Aitken) and the
    cost per case: cycles and wall time (median, max, sum)."""
    done = sweep.done
    fallback = sweep.get("fsi_fallback_steps")[done]
    cycles, wall = sweep.get("cycles")[done], sweep.get("wall_time_s")[done]
    return {"done": int(done.sum()), "of": int(done.size),
            "failed": [{"where": sweep.where(i), "error": str(sweep.errors[i])}
                       for i in zip(*np.nonzero(sweep.status == "failed"))],
            "missing": int(np.sum(sweep.status == "missing")),
            "unsettled": unsettled(sweep, ()),
            "max_cycles": sweep.max_cycles,
            "at_max_cycles": (int(np.sum(sweep.get("cycles")[done] >= sweep.max_cycles))
                              if sweep.max_cycles else None),
            "fallback_cases": int(np.sum(fallback > 0)) if np.any(np.isfinite(fallback)) else None,
            "fallback_steps": int(np.nansum(fallback)) if np.any(np.isfinite(fallback)) else None,
            "cycles": _stats(cycles), "wall_s": _stats(wall), "code": sweep.code,
            "steps_per_case": _stats(sweep.get("steps")[done]),
            "iterations_per_step": _stats(sweep.get("fsi_iterations_mean")[done])}


def _stats(values: np.ndarray) -> dict[str, float] | None:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return None
    return {"median": float(np.median(v)), "max": float(v.max()), "min": float(v.min()),
            "sum": float(v.sum()), "n": int(v.size)}


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def missing_cases(sweep: Sweep) -> list[str]:
    """The grid points not done, grouped by the first axis (one line each)."""
    if sweep.dims == TWO_DIMS:
        missing = [f"{p:.3g}" for p, d in zip(sweep.coords["pi_k"], sweep.done) if not d]
        return [f"Pi_k {', '.join(missing)}"] if missing else []
    lines = []
    for i, lam in enumerate(sweep.coords["lambda"]):
        missing = [f"{p:.3g}" for p, d in zip(sweep.coords["pi_k"], sweep.done[i]) if not d]
        if len(missing) == len(sweep.coords["pi_k"]):
            lines.append(f"lambda {lam:g}: all {len(missing)}")
        elif missing:
            lines.append(f"lambda {lam:g}: Pi_k {', '.join(missing)}")
    return lines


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


# --------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------

def _f(value, digits: int = 3) -> str:
    """A number to ``digits`` significant digits, '-' for none."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}"


def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:+.1f} %"


def _size(value) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def _pair(a, b, fmt: Callable[[Any], str] = _f) -> str:
    """``default / paper`` of one quantity."""
    return f"{fmt(a)} / {fmt(b)}"


def _peak(p: Mapping[str, Any] | None) -> str:
    """``Pi_k (value)`` of a peak."""
    return "-" if not p or p["grid"] is None else f"{p['grid']:.2f} ({p['value']:.3g})"


def _rel(a, b) -> float | None:
    return None if a is None or b is None or a == 0 else (b - a) / abs(a)


def _falls(values: Sequence[float | None]) -> str | None:
    """Whether a sequence (over lambda) falls throughout (None: a value missing)."""
    if len(values) < 2 or any(v is None for v in values):
        return None
    return "yes" if np.all(np.diff(values) < 0) else "no"


def _rises(values: Sequence[float | None]) -> str | None:
    if len(values) < 2 or any(v is None for v in values):
        return None
    return "yes" if np.all(np.diff(values) > 0) else "no"


def _coverage(paper: Sweep | None, name: str) -> str:
    if paper is None:
        return f"{name}: not started"
    done, total = int(paper.done.sum()), paper.done.size
    failed = int(np.sum(paper.status == "failed"))
    text = f"{name}: {done} of {total} cases in" + (f" ({failed} failed)" if failed else "")
    missing = missing_cases(paper)
    return text + (f"; not yet in: {'; '.join(missing)}" if missing else "")


def render_results(report: Mapping[str, Any]) -> str:
    """The body of docs/studies/paper.md's section (markdown)."""
    d1, p1 = report["default_one"], report["paper_one"]
    d2, p2 = report.get("default_two"), report.get("paper_two")
    lines = [RESULTS_HEADING, "",
             f"`python benchmarks/study_report.py` ({report['created']}, flexfin "
             f"{report['commit']}): the sweeps of `examples/paper_one_hinge_fine.toml` and "
             f"`paper_two_hinges_fine.toml` ({report['paper_resolution']}, the same refined "
             f"Pi_k grids) against the default "
             f"resolution of the sections above ({report['default_resolution']}; "
             f"{report['default_source']}). Each cell: **default / paper resolution**.",
             "", f"Cases: {report['coverage_one']}; {report['coverage_two']}.", ""]
    if report.get("partial"):
        lines += ["**Partial: the study was still running.** A lambda (or the two-hinge "
                  "curve) with a case not in shows no peak (the missing case may hold it), "
                  "a claim that needs every lambda reads \"-\", and the per-case changes "
                  "rest on the cases in at both resolutions; rerun the script when the study "
                  "completes.", ""]
    if p1 is not None:
        lines += _one_hinge_tables(d1, p1, report.get("changes_one_per_lambda") or {}) + [""]
    if p2 is not None and d2 is not None:
        lines += _two_hinge_table(d2, p2) + [""]
    lines += _claims_lines(report) + [""]
    lines += _changes_table(report) + [""]
    lines += _settling_table(report) + [""]
    lines += ["**How much the resolution changes each claim.**", "",
              *_prose(report)]
    return _wrap(lines)


def _wrap(lines: Sequence[str], width: int = 78) -> str:
    """Markdown lines with the prose wrapped (tables and headings as they are)."""
    import textwrap

    out = []
    for line in lines:
        if not line or line.startswith(("|", "#", "<!--")):
            out.append(line)
        else:
            indent = "  " if line.startswith("* ") else ""
            # a number keeps its unit: no break before " %" or " s"
            kept = re.sub(r"(\d) (%|s\b|min\b|h\b)", "\\1\u00a0\\2", line)
            out.append(textwrap.fill(kept, width, subsequent_indent=indent,
                                     break_long_words=False,
                                     break_on_hyphens=False).replace("\u00a0", " "))
    return "\n".join(out)


def _one_hinge_tables(d: Mapping[str, Any], p: Mapping[str, Any],
                      changes: Mapping[str, Any]) -> list[str]:
    lines = ["One hinge, per lambda: A* peak on the grid (its value), the parabola's vertex, "
             "and the peak's height; unsettled = cases that reached `max_cycles` with "
             "`periodic` false (the default's count in brackets: among the cases in at the "
             "paper's resolution).", "",
             "| lambda | cases in | A* peak: Pi_k (A*) | parabola | height change | "
             "peak Ct: Pi_k (Ct) | Ct change | unsettled |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for lam, pr in p["per_lambda"].items():
        dr = d["per_lambda"].get(lam, {})
        da, pa = dr.get("A_star_peak", {}), pr["A_star_peak"]
        dc, pc = dr.get("Ct_peak", {}), pr["Ct_peak"]
        lines.append(
            f"| {lam} | {pr['cases']} / {pr['of']} | {_peak(da)} / {_peak(pa)} | "
            f"{_pair(da.get('parabolic'), pa['parabolic'])} | "
            f"{_pct(_rel(da.get('value'), pa['value']))} | {_peak(dc)} / {_peak(pc)} | "
            f"{_pct(_rel(dc.get('value'), pc['value']))} | "
            f"{_int(dr.get('unsettled'))}{_bracket(dr.get('unsettled_among'))}"
            f" / {_int(pr['unsettled'])} |")
    lines += ["", "Thrust and efficiency over the grid: Ct averaged over the twelve equally "
              "spaced Pi_k (0.05-1), eta at Pi_k = 0.05 and 1, whether eta rises with Pi_k "
              "throughout (on the cases in), A* at Pi_k = 1 and Ct at 0.05; the last two "
              "columns: the per-case change (paper - default) / |default| of this lambda's "
              "cases in, median size (largest).", "",
              "| lambda | Ct mean (12 Pi_k) | eta at 0.05 | eta at 1 | eta rises throughout | "
              "A* at 1 | Ct at 0.05 | Ct per case | eta per case |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for lam, pr in p["per_lambda"].items():
        dr = d["per_lambda"].get(lam, {})
        ch = changes.get(lam, {})
        lines.append(
            f"| {lam} | {_pair(dr.get('Ct_mean_equal_12'), pr['Ct_mean_equal_12'])} | "
            f"{_pair(dr.get('eta_first'), pr['eta_first'])} | "
            f"{_pair(dr.get('eta_last'), pr['eta_last'])} | "
            f"{_pair(dr.get('eta_monotonic'), pr['eta_monotonic'], _yes)} | "
            f"{_pair(dr.get('A_star_last'), pr['A_star_last'])} | "
            f"{_pair(dr.get('Ct_first'), pr['Ct_first'])} | {_change(ch.get('Ct'))} | "
            f"{_change(ch.get('eta'))} |")
    return lines


def _change(c: Mapping[str, Any] | None) -> str:
    """``median size (largest)`` of a relative_changes entry."""
    if not c or not c["cases"]:
        return "-"
    return f"{_size(c['median_abs'])} ({_pct(c['max_signed'])})"


def _median_max(stats: Mapping[str, float] | None, fmt: str) -> str:
    """``median, max`` of :func:`_stats`, each by ``fmt``."""
    return "-" if not stats else f"{fmt.format(stats['median'])}, {fmt.format(stats['max'])}"


def _code(code: Mapping[str, int] | None) -> str:
    return "-" if not code else ", ".join(f"{k}: {n}" for k, n in code.items())


def _bracket(value) -> str:
    return "" if value is None else f" ({value})"


def _int(value) -> str:
    return "-" if value is None else str(int(value))


def _yes(value) -> str:
    return "-" if value is None else ("yes" if value else "no")


def _two_hinge_table(d: Mapping[str, Any], p: Mapping[str, Any]) -> list[str]:
    rows = [("cases in", f"{d['cases']} of {d['of']}", f"{p['cases']} of {p['of']}")]
    for name, key in (("A* peak", "A_star_peaks"), ("A* dip", "A_star_dips"),
                      ("Ct peak", "Ct_peaks")):
        for k in range(max(len(d[key]), len(p[key]))):
            dk = d[key][k] if k < len(d[key]) else None
            pk = p[key][k] if k < len(p[key]) else None
            rows.append((f"{name} {k + 1}: Pi_k (value); parabola",
                         _peak_text(dk), _peak_text(pk)))
    rows += [("eta at Pi_k 0.05 / 1", _pair(d["eta_first"], d["eta_last"]),
              _pair(p["eta_first"], p["eta_last"])),
             ("beats every one-hinge foil in Ct at Pi_k (of those > 0.3)",
              _beats(d), _beats(p)),
             ("unsettled", _int(d["unsettled"]), _int(p["unsettled"]))]
    lines = ["Two hinges (0.2, 0.7, equal Pi_k): the peaks of A* and Ct on either side of "
             "the A* dip.", "", "| quantity | default | paper resolution |",
             "| --- | --- | --- |"]
    return lines + [f"| {a} | {b} | {c} |" for a, b, c in rows]


def _beats(summary: Mapping[str, Any] | None) -> str:
    """Where two hinges beat every one-hinge foil ('-' until both are in)."""
    if not summary or summary["beats_every_one_hinge_at"] is None:
        return "-"
    return (", ".join(f"{float(k):.2f}" for k in summary["beats_every_one_hinge_at"])
            or "none") \
        + f" (of {len(summary['compared_with_one_hinge_at'])})"


def _peak_text(p: Mapping[str, Any] | None) -> str:
    if not p or p["grid"] is None:
        return "-"
    return f"{_peak(p)}; {_f(p['parabolic'])}"


def _per_lambda(summary: Mapping[str, Any] | None, key: str, sub: str | None = None) -> list:
    if summary is None:
        return []
    rows = summary["per_lambda"].values()
    return [(r[key] or {}).get(sub) if sub else r[key] for r in rows]


def _claims_table(report: Mapping[str, Any]) -> list[str]:
    """The paper's claims that the grid decides, at both resolutions."""
    d1, p1, d2, p2 = (report["default_one"], report["paper_one"], report.get("default_two"),
                      report.get("paper_two"))
    rows = []

    def row(claim, fn):
        rows.append((claim, fn(d1, d2), fn(p1, p2) if p1 is not None else None))

    row("A* peak Pi_k per lambda (parabola)", lambda o, t: _all_or_none(
        _per_lambda(o, "A_star_peak", "parabolic")))
    row("spread of the grid peaks over lambda",
        lambda o, t: None if o["resonance_spread"] is None else _f(o["resonance_spread"]))
    row("resonance falls with lambda (parabola)",
        lambda o, t: _falls(_per_lambda(o, "A_star_peak", "parabolic")))
    row("A* peak height falls with lambda (damping grows)",
        lambda o, t: _falls(_per_lambda(o, "A_star_peak", "value")))
    row("A* at Pi_k = 1 rises with lambda", lambda o, t: _rises(_per_lambda(o, "A_star_last")))
    row("peak Ct falls with lambda", lambda o, t: _falls(_per_lambda(o, "Ct_peak", "value")))
    row("Ct mean (12 Pi_k) falls with lambda",
        lambda o, t: _falls(_per_lambda(o, "Ct_mean_equal_12")))
    row("Ct at Pi_k = 0.05 rises with lambda (the rigid-end exception)",
        lambda o, t: _rises(_per_lambda(o, "Ct_first")))
    row("eta rises throughout for lambda = 0.6, 0.8",
        lambda o, t: _all_or_none([o["per_lambda"].get(k, {}).get("eta_monotonic")
                                   for k in ("0.6", "0.8")], _yes))
    row("best eta (paper's): value at lambda, Pi_k", lambda o, t: (
        None if not o.get("eta_max") else
        f"{_f(o['eta_max']['eta'])} at {o['eta_max']['lambda']:g}, {o['eta_max']['pi_k']:.2f}"
        + (f" ({_f(o['eta_max_over_rigid'])} x rigid)" if o.get("eta_max_over_rigid") else "")))
    row("two hinges: A* peaks at Pi_k (parabola)", lambda o, t: (
        None if t is None or not t["A_star_peaks"] else
        ", ".join(_f(pk["parabolic"] or pk["grid"]) for pk in t["A_star_peaks"])))
    row("two hinges beat every one-hinge foil in Ct at Pi_k > 0.3",
        lambda o, t: None if t is None or t["beats_every_one_hinge_at"] is None else _beats(t))
    return rows


def _all_or_none(values: Sequence[Any], fmt: Callable[[Any], str] = _f) -> str | None:
    """The values joined ('-' for one missing: a row not complete), None
    when all are missing."""
    if all(v is None for v in values):
        return None
    return ", ".join("-" if v is None else fmt(v) for v in values)


def _decided(cell: str | None) -> bool:
    """A claims cell with every value in."""
    return cell is not None and "-" not in cell.split(", ")


def _claims_lines(report: Mapping[str, Any]) -> list[str]:
    return ["The claims of \"The paper's claims\" below that the grid decides (\"-\": "
            "not all its cases in):", "", "| claim | default | paper resolution |",
            "| --- | --- | --- |",
            *[f"| {c} | {d or '-'} | {p or '-'} |" for c, d, p in _claims_table(report)]]


def _changes_table(report: Mapping[str, Any]) -> list[str]:
    lines = ["Per case, (paper - default) / |default| over the cases in at both resolutions "
             "(\"settled\": both runs periodic):", "",
             "| study | metric | cases | median size | median size, settled (cases) | "
             "median (signed) | largest | where |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for study, key in (("one hinge", "changes_one"), ("two hinges", "changes_two")):
        for metric, c in (report.get(key) or {}).items():
            if not c["cases"]:
                continue
            lines.append(f"| {study} | {metric} | {c['cases']} | {_size(c['median_abs'])} | "
                         f"{_size(c['median_abs_settled'])} ({c['settled_cases']}) | "
                         f"{_pct(c['median_signed'])} | {_pct(c['max_signed'])} | "
                         f"{c['where']} |")
    return lines


def _settling_table(report: Mapping[str, Any]) -> list[str]:
    lines = ["The runs: cases done / failed / not yet in, how many ran to `max_cycles` and "
             "how many of those stopped there unsettled (`periodic` false), cases with "
             "coupling fallback steps (IQN handing a step to Aitken; steps in all), cycles "
             "per case (median, max).", "",
             "| study | resolution | done / failed / not in | at max_cycles | unsettled | "
             "fallback cases (steps) | cycles median, max | code (commit: cases) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for label, key in (("one hinge", "one"), ("two hinges", "two"),
                       ("two hinges, Dask", "two_dask")):
        for res, facts in (("default", report["facts"].get(f"default_{key}")),
                           ("paper", report["facts"].get(f"paper_{key}"))):
            if facts is None:
                continue
            cyc = facts["cycles"]
            lines.append(
                f"| {label} | {res} | {facts['done']} / {len(facts['failed'])} / "
                f"{facts['missing']} | {_int(facts['at_max_cycles'])} "
                f"({'-' if facts['max_cycles'] is None else facts['max_cycles']}) | "
                f"{_int(facts['unsettled'])} | "
                f"{_int(facts['fallback_cases'])} ({_int(facts['fallback_steps'])}) | "
                f"{_median_max(cyc, '{:g}')} | {_code(facts['code'])} |")
    failed = [f"{k}: {f['where']}: {f['error']}" for k, v in report["facts"].items()
              if v is not None for f in v["failed"]]
    if failed:
        lines += ["", "Failed: " + "; ".join(failed)]
    return lines


def _prose(report: Mapping[str, Any]) -> list[str]:
    """Sentences from the numbers: per claim, how far its quantity moved."""
    return [*_one_hinge_prose(report), *_two_hinge_prose(report), *_per_case_prose(report),
            _trend_prose(report), *_settling_prose(report)]


def _moves(report: Mapping[str, Any], get: Callable[[Mapping[str, Any]], Any],
           relative: bool) -> str | None:
    """``lambda L: default -> paper (change)`` for every lambda with both."""
    d1, p1 = report["default_one"], report["paper_one"]
    parts = []
    for lam, pr in (p1 or {}).get("per_lambda", {}).items():
        a, b = get(d1["per_lambda"].get(lam, {})), get(pr)
        if a is None or b is None:
            continue
        change = _pct(_rel(a, b)) if relative else f"{b - a:+.3f}"
        parts.append(f"lambda {lam}: {_f(a)} -> {_f(b)} ({change})")
    return "; ".join(parts) or None


def _one_hinge_prose(report: Mapping[str, Any]) -> list[str]:
    def peak(name, sub):
        return lambda r: (r.get(name) or {}).get(sub)

    items = (("Resonance (A* peak, parabola's Pi_k)", peak("A_star_peak", "parabolic"), False),
             ("A* peak height", peak("A_star_peak", "value"), True),
             ("Peak Ct", peak("Ct_peak", "value"), True),
             ("Peak Ct's Pi_k (grid)", peak("Ct_peak", "grid"), False),
             ("Ct over the twelve equally spaced Pi_k", lambda r: r.get("Ct_mean_equal_12"),
              True),
             ("eta at Pi_k = 1", lambda r: r.get("eta_last"), True))
    out = []
    for name, get, relative in items:
        moves = _moves(report, get, relative)
        if moves:
            out.append(f"* {name}: {moves}.")
    return out


def _two_hinge_prose(report: Mapping[str, Any]) -> list[str]:
    d, p = report.get("default_two"), report.get("paper_two")
    if not d or not p or not p["A_star_peaks"]:
        return []
    pairs = [f"{_peak_text(a)} -> {_peak_text(b)}" for a, b in
             zip(d["A_star_peaks"] + d["A_star_dips"], p["A_star_peaks"] + p["A_star_dips"])]
    counts = (f"{len(d['A_star_peaks'])} -> {len(p['A_star_peaks'])} A* peaks, "
              f"{len(d['A_star_dips'])} -> {len(p['A_star_dips'])} dips")
    return [f"* Two hinges: {counts}; peaks then dips, Pi_k (A*); parabola: "
            + "; ".join(pairs) + "."]


def _per_case_prose(report: Mapping[str, Any]) -> list[str]:
    out = []
    for study, key in (("one hinge", "changes_one"), ("two hinges", "changes_two")):
        ch = report.get(key) or {}
        parts = [f"{m} {_size(c['median_abs'])} (largest {_pct(c['max_signed'])}, "
                 f"{c['where']})" for m, c in ch.items() if c["cases"]]
        if parts:
            out.append(f"* Per case, {study}, median size of the change: " + "; ".join(parts)
                       + ".")
    return out


def _trend_prose(report: Mapping[str, Any]) -> str:
    rows = _claims_table(report)
    decided = [(c, d, p) for c, d, p in rows if _decided(d) and _decided(p)]
    trends = [(c, d, p) for c, d, p in decided if set(d.split(", ")) <= {"yes", "no"}]
    differ = [f"{c} ({d} -> {p})" for c, d, p in trends if d != p]
    return (f"* Claim rows decided at both resolutions: {len(decided)} of {len(rows)}; of "
            f"their {len(trends)} yes/no trends "
            + (f"these read differently: {'; '.join(differ)}." if differ
               else ("every one reads the same." if trends else "none decided yet.")))


def _settling_prose(report: Mapping[str, Any]) -> list[str]:
    out = []
    for study, key in (("one hinge", "one"), ("two hinges", "two")):
        d, p = report["facts"].get(f"default_{key}"), report["facts"].get(f"paper_{key}")
        if not d or not p or d["unsettled"] is None or p["unsettled"] is None:
            continue
        out.append(f"* Unsettled at max_cycles, {study}: {d['unsettled']} of {d['done']} at "
                   f"the default resolution, {p['unsettled']} of {p['done']} at the paper's.")
    return out


def render_cost(report: Mapping[str, Any]) -> str:
    """The body of docs/performance.md's section on the study's cost (markdown)."""
    cost = report["cost"]
    if report.get("two_on") == "dask":
        how = ("the sweeps `flexfin sweep examples/paper_one_hinge_fine.toml -w 2` (90 cases, "
               "the local process pool), then `paper_two_hinges_fine.toml` (18 cases) on a "
               "local Dask cluster (scheduler + 2 single-thread workers on 127.0.0.1, "
               "`--scheduler tcp://127.0.0.1:8786`), one after the other on this 2-core "
               f"machine. Cases: {report['coverage_one']}; {report['coverage_two']}.")
    else:
        how = ("the sweeps `flexfin sweep examples/paper_one_hinge_fine.toml -w 2` (90 cases) "
               "and `paper_two_hinges_fine.toml -w 2` (18 cases), then the two-hinge file "
               "again on a local Dask cluster (scheduler + 2 single-thread workers on "
               "127.0.0.1, `--scheduler tcp://127.0.0.1:8786`), one after the other on this "
               f"2-core machine. Cases: {report['coverage_one']}; {report['coverage_two']}; "
               f"{report['coverage_dask']}.")
    lines = [f"`python benchmarks/study_report.py` ({report['created']}, flexfin "
             f"{report['commit']}); {how}", "",
             "| sweep | cases in | cycles per case: median, max | wall per case: median, "
             "max | sum of case walls (one worker) | sweep wall (log) | speed-up (sum / "
             "wall) | load at start, end |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in cost["rows"]:
        lines.append(row)
    lines += [""] + [f"* {s}" for s in cost["notes"]]
    return _wrap(lines)


def cost_summary(report: Mapping[str, Any], log: Mapping[str, Any],
                 sweeps: Mapping[str, Sweep | None]) -> dict[str, Any]:
    """Table rows and notes of the cost: per sweep the cases' cycles and
    wall times, the sweep's wall from the log, the speed-up; Dask against
    the pool on the same cases; the paper resolution against the default
    per case; the time left on a partial study."""
    facts = report["facts"]
    two_on_dask = report.get("two_on") == "dask"
    entries = (("one hinge, pool (2 workers)", "paper_one", "one-hinge pool", None),
               ("two hinges, Dask (2 workers)" if two_on_dask else "two hinges, pool (2 workers)",
                "paper_two", "two-hinge dask" if two_on_dask else "two-hinge pool",
                "one-hinge pool"),
               *(() if two_on_dask else (("two hinges, Dask (2 workers)", "paper_two_dask",
                                          "two-hinge dask", "two-hinge pool"),)),
               ("for comparison: one hinge, default resolution", "default_one", None, None),
               ("for comparison: two hinges, default resolution", "default_two", None, None))
    rows, notes, walls = [], [], {}
    for label, key, what, after in entries:
        f = facts.get(key)
        entry = sweep_wall(log, what, after) if what else None
        walls[key] = entry
        if (f is None or not f["wall_s"]) and entry is None:
            continue
        w, c = (f or {}).get("wall_s"), (f or {}).get("cycles")
        wall_text = "-" if entry is None else (
            f"{entry['wall_s']:.0f} s" + (" (running)" if entry.get("running") else "")
            + (f", rc {entry['rc']}" if entry.get("rc") else ""))
        speed = (w["sum"] / entry["wall_s"]) if w and entry and entry["wall_s"] > 0 else None
        loads = "-" if entry is None else f"{entry.get('load_start') or '-'}; " \
                                          f"{entry.get('load_end') or '-'}"
        rows.append(
            f"| {label} | {'-' if f is None else str(f['done']) + ' of ' + str(f['of'])} | "
            f"{_median_max(c, '{:g}')} | {_median_max(w, '{:.0f} s')} | "
            f"{'-' if not w else '{:.0f} s ({:.2f} h)'.format(w['sum'], w['sum'] / 3600)} | "
            f"{wall_text} | "
            f"{_f(speed)}{' (so far)' if entry and entry.get('running') else ''} | {loads} |")
        if f and entry and entry.get("running") and f["missing"] and w:
            low, high = time_left(sweeps[key], sweeps.get(key.replace("paper", "default")
                                                          .replace("_dask", "")))
            notes.append(f"{label}: running; {f['missing']} cases not in; on 2 workers about "
                         f"{low / 60:.0f}-{high / 60:.0f} min more (the cases in: wall per "
                         f"cycle times the default's cycles of each case left, to the "
                         f"median case time each). The cases in flight are not in the sum "
                         f"of case walls, so the speed-up so far reads low.")
    short = {"paper_one": "one hinge, paper resolution", "paper_two": "two hinges, paper "
             f"resolution ({'Dask' if two_on_dask else 'pool'})",
             "paper_two_dask": "the same on Dask",
             "default_one": "one hinge, default", "default_two": "two hinges, default"}
    its = [f"{name}: {f['iterations_per_step']['median']:.2f} "
           f"({f['iterations_per_step']['min']:.2f}-{f['iterations_per_step']['max']:.2f})"
           for key, name in short.items()
           if (f := facts.get(key)) and f.get("iterations_per_step")]
    if its:
        notes.append("Coupling iterations per step, median over the cases (range): "
                     + "; ".join(its) + ".")
    notes += (["Dask against the pool on the same cases: not measured (the two-hinge grid ran "
               "on the Dask cluster only, the one-hinge grid on the pool; compare their "
               "speed-ups, sum of case walls / sweep wall, in the table)."]
              if two_on_dask else _dask_notes(sweeps, walls))
    notes += _resolution_cost_notes(sweeps)
    if not notes:
        notes.append("(no further notes)")
    return {"rows": rows, "notes": notes}


def time_left(paper: Sweep, default: Sweep | None, workers: int = 2) -> tuple[float, float]:
    """Seconds left for the cases of ``paper`` not done, on ``workers``:
    (each at the median wall per cycle of the cases in times the cycles
    its case ran at the default resolution, each at the median wall per
    case).  Wall per cycle grows with the wake, and the paper's resolution
    has so far run more cycles than the default's: both are rough."""
    done, left = paper.done, ~paper.done
    wall, cycles = paper.get("wall_time_s")[done], paper.get("cycles")[done]
    per_cycle = float(np.median(wall / cycles))
    if default is not None and default.done.shape == paper.done.shape:
        c = default.get("cycles")[left]
        c = np.where(np.isfinite(c), c, np.median(cycles))
    else:
        c = np.full(int(left.sum()), np.median(cycles))
    by_cycles, by_case = per_cycle * float(np.sum(c)), float(np.median(wall)) * int(left.sum())
    return min(by_cycles, by_case) / workers, max(by_cycles, by_case) / workers


def _dask_notes(sweeps, walls) -> list[str]:
    pool, dask = sweeps.get("paper_two"), sweeps.get("paper_two_dask")
    if pool is None or dask is None:
        return ["Dask against the pool: not measured yet (the Dask sweep has not run)."]
    both = pool.done & dask.done
    if not np.any(both):
        return ["Dask against the pool: no case in both yet."]
    ratio = dask.get("wall_time_s")[both] / pool.get("wall_time_s")[both]
    diff = max(float(np.nanmax(np.abs(dask.get(k)[both] - pool.get(k)[both])
                               / np.abs(pool.get(k)[both]))) for k in COMPARED)
    text = (f"Dask against the pool, the same {int(both.sum())} two-hinge cases: case wall time "
            f"Dask / pool median {np.median(ratio):.3f} (range {ratio.min():.3f}-"
            f"{ratio.max():.3f}); largest relative difference of Ct, Cp, eta, A* {diff:.1e}")
    wp, wd = walls.get("paper_two"), walls.get("paper_two_dask")
    if wp and wd and not wp.get("running") and not wd.get("running"):
        text += f"; sweep wall Dask / pool {wd['wall_s'] / wp['wall_s']:.3f}"
    return [text + "."]


def _resolution_cost_notes(sweeps) -> list[str]:
    notes = []
    for name, p, d in (("one hinge", "paper_one", "default_one"),
                       ("two hinges", "paper_two", "default_two")):
        ps, ds = sweeps.get(p), sweeps.get(d)
        if ps is None or ds is None or ps.done.shape != ds.done.shape:
            continue
        both = ps.done & ds.done & np.isfinite(ds.get("wall_time_s"))
        if not np.any(both):
            continue
        per_cycle = (ps.get("wall_time_s") / ps.get("cycles"))[both] \
            / (ds.get("wall_time_s") / ds.get("cycles"))[both]
        cycles = ps.get("cycles")[both] - ds.get("cycles")[both]
        notes.append(f"{name}, paper resolution against the default on the same "
                     f"{int(both.sum())} cases: wall per cycle {np.median(per_cycle):.0f}x "
                     f"(median; the default sweep ran at load ~11 on 2 cores, so this "
                     f"ratio is a lower bound), cycles run {np.median(cycles):+g} (median "
                     f"difference; paper - default).")
    return notes


# --------------------------------------------------------------------------
# The report, and the docs
# --------------------------------------------------------------------------

def build_report(sweeps: Mapping[str, Sweep | None], log: Mapping[str, Any],
                 rigid_eta: float | None = None, commit: str = "",
                 created: str = "", two_on: str = "pool") -> dict[str, Any]:
    """Every number of the two docs sections, from the studies read;
    ``two_on``: where the two-hinge sweep of ``--two`` ran ("pool", or
    "dask" when it ran on the Dask cluster only, without a pool run)."""
    d1, p1 = sweeps["default_one"], sweeps.get("paper_one")
    d2, p2 = sweeps.get("default_two"), sweeps.get("paper_two")
    for a, b in ((p1, d1), (p2, d2), (sweeps.get("paper_two_dask"), p2)):
        _check_same_grid(a, b)
    report: dict[str, Any] = {
        "created": created, "commit": commit, "two_on": two_on,
        "default_resolution": d1.resolution, "default_source": _source_text(d1, d2),
        "paper_resolution": p1.resolution if p1 is not None else "700 x 800",
        "default_one": one_hinge_summary(d1, among=p1.done if p1 is not None
                                         and p1.done.shape == d1.done.shape else None),
        "paper_one": one_hinge_summary(p1, rigid_eta) if p1 is not None else None,
        "default_two": two_hinge_summary(d2, d1) if d2 is not None else None,
        "paper_two": two_hinge_summary(p2, p1) if p2 is not None else None,
        "changes_one": relative_changes(p1, d1) if p1 is not None else None,
        "changes_two": relative_changes(p2, d2) if p2 is not None and d2 is not None else None,
        "changes_one_per_lambda": (
            {f"{lam:g}": relative_changes(p1.row(i), d1.row(i))
             for i, lam in enumerate(d1.coords["lambda"])}
            if p1 is not None and p1.done.shape == d1.done.shape else {}),
        "facts": {k: run_facts(s) if s is not None else None for k, s in sweeps.items()},
        "coverage_one": _coverage(p1, "one hinge"),
        "coverage_two": _coverage(p2, "two hinges"),
        "coverage_dask": _coverage(sweeps.get("paper_two_dask"), "two hinges on Dask"),
    }
    report["partial"] = any(s is None or not np.all(s.done)
                            for k, s in sweeps.items() if k.startswith("paper_"))
    report["cost"] = cost_summary(report, log, sweeps)
    return report


def _check_same_grid(a: Sweep | None, b: Sweep | None) -> None:
    """Two studies compared case by case must share their grid."""
    if a is None or b is None:
        return
    same = a.dims == b.dims and all(a.coords[d].shape == b.coords[d].shape
                                    and np.allclose(a.coords[d], b.coords[d]) for d in a.dims)
    if not same:
        raise SystemExit(f"error: {a.source} and {b.source}: different grids "
                         f"({', '.join(f'{d} {len(a.coords[d])}' for d in a.dims)} against "
                         f"{', '.join(f'{d} {len(b.coords[d])}' for d in b.dims)} values); "
                         "both must be the refined grids of examples/paper_*.toml")


def _source_text(d1: Sweep, d2: Sweep | None) -> str:
    names = {_short(d1.source)} | ({_short(d2.source)} if d2 is not None else set())
    return "read from " + " and ".join(sorted(names))


def _short(path: str) -> str:
    try:
        return "`" + str(Path(path).resolve().relative_to(ROOT)) + "`"
    except ValueError:
        return f"`{path}`"


def replace_region(text: str, start: str, end: str, body: str, anchor: str,
                   before: bool) -> str:
    """``text`` with the lines between ``start`` and ``end`` replaced by
    ``body``; without the markers, the marked block goes in at ``anchor``
    (before it, or in place of what follows it up to the next heading)."""
    block = f"{start}\n{body.strip()}\n{end}"
    if start in text:
        head, _, rest = text.partition(start)
        if end not in rest:
            raise SystemExit(f"error: {start} without {end}")
        return head + block + rest.partition(end)[2]
    if text.count(anchor) != 1:
        raise SystemExit(f"error: cannot place the section: {anchor!r} found "
                         f"{text.count(anchor)} times")
    head, _, rest = text.partition(anchor)
    if before:
        return f"{head}{block}\n\n{anchor}{rest}"
    nxt = re.search(r"^#{1,3} ", rest, flags=re.M)
    tail = rest[nxt.start():] if nxt else ""
    return f"{head}{anchor}\n\n{block}\n\n{tail}"


def with_claims_pointer(text: str) -> str:
    """The claims table's one-line pointer to the new section (once)."""
    if CLAIMS_POINTER in text or CLAIMS_HEADING + "\n\n" not in text:
        return text
    return text.replace(CLAIMS_HEADING + "\n\n", f"{CLAIMS_HEADING}\n\n{CLAIMS_POINTER}\n\n", 1)


def doc_edits(report: Mapping[str, Any]) -> dict[Path, Callable[[str], str]]:
    """Per docs file, the function that puts this report's regions in."""
    results = render_results(report)
    cost = render_cost(report)
    return {
        RESULTS_MD: lambda t: with_claims_pointer(replace_region(
            t, RESULTS_START, RESULTS_END, results, CLAIMS_HEADING, before=True)),
        PERFORMANCE_MD: lambda t: replace_region(t, COST_START, COST_END, cost, COST_HEADING,
                                                 before=False),
    }


def write_docs(report: Mapping[str, Any], stage: bool) -> None:
    """Apply the regions to the working tree (and, with ``stage``, to HEAD's
    version of each file, staged: only this report's regions)."""
    for path, edit in doc_edits(report).items():
        path.write_text(edit(path.read_text(encoding="utf-8")), encoding="utf-8")
        print(f"wrote {path.relative_to(ROOT)}")
        if stage:
            rel = str(path.relative_to(ROOT))
            head = _git("show", f"HEAD:{rel}")
            sha = _git("hash-object", "-w", "--stdin", input=edit(head)).strip()
            _git("update-index", "--add", "--cacheinfo", f"100644,{sha},{rel}")
            print(f"staged {rel} (HEAD + this report's regions)")


def _git(*args: str, input: str | None = None) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, input=input, capture_output=True,
                          text=True, check=True).stdout


def _commit() -> str:
    try:
        return _git("rev-parse", "--short", "HEAD").strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"


def load_sweeps(args) -> dict[str, Sweep | None]:
    """The studies of the command line, the default ones by folder or JSON."""
    def default(folder, which, dims):
        if folder and Path(folder).is_dir():
            found = read_sweep(Path(folder), dims, f"default {which}")
            if found is not None:
                return found
        return from_figures_data(Path(args.figures_data), which, f"default {which}")

    sweeps = {"default_one": default(args.default_one, "one_hinge", ONE_DIMS),
              "default_two": default(args.default_two, "two_hinges", TWO_DIMS),
              "paper_one": read_sweep(Path(args.one), ONE_DIMS, "paper one hinge"),
              "paper_two": read_sweep(Path(args.two), TWO_DIMS, "paper two hinges")}
    if args.two_dask:
        sweeps["paper_two_dask"] = read_sweep(Path(args.two_dask), TWO_DIMS, "paper two, Dask")
    return sweeps


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one", required=True, help="one-hinge sweep folder (paper resolution)")
    parser.add_argument("--two", required=True, help="two-hinge sweep folder (paper resolution)")
    parser.add_argument("--two-dask", help="the two-hinge sweep run on Dask")
    parser.add_argument("--two-on", choices=("pool", "dask"), default="pool",
                        help="where the --two sweep ran: the local pool (default) or, without "
                             "a pool run, the Dask cluster (its wall from the log's "
                             "'two-hinge dask' entry)")
    parser.add_argument("--log", help="the study's log (sweep wall times)")
    parser.add_argument("--default-one", default=str(DEFAULT_ONE))
    parser.add_argument("--default-two", default=str(DEFAULT_TWO))
    parser.add_argument("--figures-data", default=str(FIGURES_DATA))
    parser.add_argument("--rigid", help="a rigid result file at the paper's resolution")
    parser.add_argument("--json", help="write every number of the report to this file")
    parser.add_argument("--write-docs", action="store_true")
    parser.add_argument("--stage", action="store_true", help="with --write-docs: git-stage "
                        "only the regions written, on top of HEAD")
    args = parser.parse_args(argv)
    rigid_eta = None
    if args.rigid:
        from flexfin.results.result import read_summary
        summary = read_summary(args.rigid)
        if summary is None:
            raise SystemExit(f"error: --rigid {args.rigid}: not a finished result file")
        rigid_eta = summary["eta"]
    now = dt.datetime.now(dt.timezone.utc)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    report = build_report(load_sweeps(args), read_log(args.log, now), rigid_eta, _commit(),
                          f"{now:%Y-%m-%d %H:%M} UTC, load {load}", args.two_on)
    print(render_results(report))
    print()
    print(render_cost(report))
    if args.json:
        from flexfin.studies.runner import write_json
        write_json(Path(args.json), report)
    if args.write_docs:
        write_docs(report, args.stage)
    return report


if __name__ == "__main__":
    main()
