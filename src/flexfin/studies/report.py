"""The paper's whole study at its resolution against the default
resolution: the numbers behind ``benchmarks/study_report.py``.

This module owns every number of the report, computed from the studies as
:mod:`flexfin.studies.report_data` reads them back: the resonance peaks (the
grid's maximum and the vertex of the parabola through it and its
neighbours, :func:`flexfin.studies.paper.resonance_peak`) and the two-hinge
curve's peaks and dips (:func:`curve_peaks`); the paper's claims
(:func:`flexfin.studies.paper.paper_claims`) per resolution; the per-case
relative changes (paper - default) / |default| (:func:`relative_changes`);
the run facts (cases done, unsettled at ``max_cycles``, coupling fallbacks,
cycles and wall time per case, :func:`run_facts`); and the cost
(:func:`cost_numbers`: each sweep's wall from the study's log, the speed-up
= sum of case walls / sweep wall, Dask against the pool, the paper
resolution against the default per cycle, the time left on a partial
study).  :func:`build_report` gathers them into one dict, with the coverage
and cost lines worded by :mod:`flexfin.studies.report_format`, which also
turns the dict into Markdown and writes it into the docs.

Works on a study still running: every number says how many cases it rests
on, and the cases not yet in are listed.  Reads result files' attributes
only: light on the CPU.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from flexfin.studies import report_format
from flexfin.studies.paper import paper_claims, resonance_peak
from flexfin.studies.report_data import TWO_DIMS, Sweep, sweep_wall

COMPARED = ("Ct", "Cp", "eta", "A_star")
EQUAL_PI_K = np.linspace(0.05, 1.0, 12)
"""The paper's twelve equally spaced Pi_k (the refined grids hold them)."""
DIP_DEPTH = 0.02
"""A local minimum splits a curve into two peaks only when both sides rise
above it by this fraction of its value (a wobble of a flat curve does not)."""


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
# The cost
# --------------------------------------------------------------------------

def _cost_entries(two_on_dask: bool) -> tuple[tuple[str, str, str | None, str | None], ...]:
    """The cost table's rows: (label, sweep key, the log's entry, the
    entry that runs before it)."""
    two = (("two hinges, Dask (2 workers)", "paper_two", "two-hinge dask", "one-hinge pool")
           if two_on_dask else
           ("two hinges, pool (2 workers)", "paper_two", "two-hinge pool", "one-hinge pool"))
    dask = () if two_on_dask else (("two hinges, Dask (2 workers)", "paper_two_dask",
                                    "two-hinge dask", "two-hinge pool"),)
    return (("one hinge, pool (2 workers)", "paper_one", "one-hinge pool", None), two, *dask,
            ("for comparison: one hinge, default resolution", "default_one", None, None),
            ("for comparison: two hinges, default resolution", "default_two", None, None))


def cost_numbers(facts: Mapping[str, Any], log: Mapping[str, Any],
                 sweeps: Mapping[str, Sweep | None], two_on_dask: bool) -> dict[str, Any]:
    """The study's cost: per sweep its run facts, its log entry, the
    speed-up (sum of case walls / sweep wall) and, on a sweep still
    running, the time left (:func:`time_left`, s); the coupling iterations
    per step; Dask against the pool on the same cases
    (:func:`dask_against_pool`; None when the two-hinge grid ran on Dask
    only); the paper resolution against the default (:func:`resolution_cost`)."""
    rows, walls = [], {}
    for label, key, what, after in _cost_entries(two_on_dask):
        f = facts.get(key)
        entry = sweep_wall(log, what, after) if what else None
        walls[key] = entry
        if (f is None or not f["wall_s"]) and entry is None:
            continue
        w = (f or {}).get("wall_s")
        speed = (w["sum"] / entry["wall_s"]) if w and entry and entry["wall_s"] > 0 else None
        left = None
        if f and entry and entry.get("running") and f["missing"] and w:
            left = time_left(sweeps[key], sweeps.get(key.replace("paper", "default")
                                                     .replace("_dask", "")))
        rows.append({"label": label, "facts": f, "log": entry, "speed_up": speed,
                     "time_left_s": left})
    short = {"paper_one": "one hinge, paper resolution", "paper_two": "two hinges, paper "
             f"resolution ({'Dask' if two_on_dask else 'pool'})",
             "paper_two_dask": "the same on Dask",
             "default_one": "one hinge, default", "default_two": "two hinges, default"}
    iterations = [(name, f["iterations_per_step"]) for key, name in short.items()
                  if (f := facts.get(key)) and f.get("iterations_per_step")]
    return {"rows": rows, "iterations_per_step": iterations, "two_on_dask": two_on_dask,
            "dask": None if two_on_dask else dask_against_pool(sweeps, walls),
            "resolution": resolution_cost(sweeps)}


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


def dask_against_pool(sweeps: Mapping[str, Sweep | None],
                      walls: Mapping[str, Mapping[str, Any] | None]) -> dict[str, Any] | None:
    """The two-hinge cases run both on the pool and on Dask: case wall
    time Dask / pool (median, min, max), the largest relative difference
    of Ct, Cp, eta, A* between the two, and the sweeps' wall Dask / pool
    (None while either runs).  None when either sweep is missing."""
    pool, dask = sweeps.get("paper_two"), sweeps.get("paper_two_dask")
    if pool is None or dask is None:
        return None
    both = pool.done & dask.done
    if not np.any(both):
        return {"cases": 0}
    ratio = dask.get("wall_time_s")[both] / pool.get("wall_time_s")[both]
    diff = max(float(np.nanmax(np.abs(dask.get(k)[both] - pool.get(k)[both])
                               / np.abs(pool.get(k)[both]))) for k in COMPARED)
    wp, wd = walls.get("paper_two"), walls.get("paper_two_dask")
    sweep_ratio = (wd["wall_s"] / wp["wall_s"]
                   if wp and wd and not wp.get("running") and not wd.get("running") else None)
    return {"cases": int(both.sum()),
            "wall_ratio": {"median": float(np.median(ratio)), "min": float(ratio.min()),
                           "max": float(ratio.max())},
            "largest_difference": diff, "sweep_wall_ratio": sweep_ratio}


def resolution_cost(sweeps: Mapping[str, Sweep | None]) -> list[dict[str, Any]]:
    """Per study, on the cases done at both resolutions: the median of
    (wall / cycles) at the paper's over the same at the default's, and the
    median of cycles run (paper - default)."""
    out = []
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
        out.append({"study": name, "cases": int(both.sum()),
                    "wall_per_cycle_ratio": float(np.median(per_cycle)),
                    "cycles_difference": float(np.median(cycles))})
    return out


# --------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------

def coverage(paper: Sweep | None) -> dict[str, Any] | None:
    """Cases done, in all, failed, and the cases not in (None: not started)."""
    if paper is None:
        return None
    return {"done": int(paper.done.sum()), "of": paper.done.size,
            "failed": int(np.sum(paper.status == "failed")), "missing": missing_cases(paper)}


def build_report(sweeps: Mapping[str, Sweep | None], log: Mapping[str, Any],
                 rigid_eta: float | None = None, commit: str = "",
                 created: str = "", two_on: str = "pool") -> dict[str, Any]:
    """Every number of the two docs sections, from the studies read;
    ``two_on``: where the two-hinge sweep of ``--two`` ran ("pool", or
    "dask" when it ran on the Dask cluster only, without a pool run).
    The cases' coverage and the cost come as the lines of
    :mod:`flexfin.studies.report_format` (as the JSON file keeps them)."""
    d1, p1 = sweeps["default_one"], sweeps.get("paper_one")
    d2, p2 = sweeps.get("default_two"), sweeps.get("paper_two")
    for a, b in ((p1, d1), (p2, d2), (sweeps.get("paper_two_dask"), p2)):
        _check_same_grid(a, b)
    text = report_format.coverage_text
    report: dict[str, Any] = {
        "created": created, "commit": commit, "two_on": two_on,
        "default_resolution": d1.resolution,
        "default_source": report_format.source_text([s.source for s in (d1, d2)
                                                     if s is not None]),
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
        "coverage_one": text(coverage(p1), "one hinge"),
        "coverage_two": text(coverage(p2), "two hinges"),
        "coverage_dask": text(coverage(sweeps.get("paper_two_dask")), "two hinges on Dask"),
    }
    report["partial"] = any(s is None or not np.all(s.done)
                            for k, s in sweeps.items() if k.startswith("paper_"))
    report["cost"] = report_format.cost_text(
        cost_numbers(report["facts"], log, sweeps, two_on == "dask"))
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
