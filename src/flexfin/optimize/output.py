"""The optimization's output folder: the history Dataset, ``best.toml``,
``summary.json``, ``front.json``, the manifest and the folder's checks.

Layout (docs/optimize.md, "The output folder")::

    OUT/optimize.json       manifest: format, name, the spec's text, the base case
    OUT/optimize.toml       copy of the optimization file; OUT/base.toml the base case
    OUT/evaluations.jsonl   every evaluation (the cache a rerun resumes from)
    OUT/cases/case-*.nc     nonlinear evaluations, one NetCDF each (as a sweep's)
    OUT/history.nc          the history as one Dataset (dim "evaluation")
    OUT/best.toml           the optimum as a case file, ready for flexfin run
    OUT/summary.json        the best design's variables and metrics, the front,
                            the linear/nonlinear differences, counts and times
    OUT/front.json          Pareto: the non-dominated designs
    OUT/front.png, OUT/deflection.png   figures
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from flexfin._version import __version__
from flexfin.optimize.evaluate import CASES, JOURNAL
from flexfin.optimize.search import Record, SearchOutcome
from flexfin.optimize.spec import HISTORY_FIELDS, OptimizeError

__all__ = ["MANIFEST", "FORMAT", "check_folder", "write_manifest", "history_dataset",
           "summary", "write_outputs"]

MANIFEST = "optimize.json"
FORMAT = "flexfin-optimize-1"
_OWN = {MANIFEST, "optimize.toml", "base.toml", JOURNAL, CASES, "history.nc", "best.toml",
        "summary.json", "front.json", "front.png", "deflection.png", ".lock"}


def check_folder(folder: Path) -> None:
    """A new or empty folder, or an optimization's (a rerun resumes there),
    without symbolic links in it or in ``cases/``: the journal is appended
    to, so a link would make flexfin write into the file it points to,
    outside the folder (the sweep's ``.lock`` is refused so too)."""
    _refuse_links(folder)
    if (folder / MANIFEST).is_file():
        try:
            manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise OptimizeError(f"optimize error: {folder / MANIFEST}: cannot read: {err}") \
                from None
        if manifest.get("format") != FORMAT:
            raise OptimizeError(f"optimize error: {folder}: {MANIFEST} is not an optimization's "
                                "manifest; choose another folder with -o")
        return
    foreign = sorted(p.name for p in folder.iterdir() if p.name not in _OWN
                     and not p.name.endswith(".tmp"))
    if foreign:
        raise OptimizeError(f"optimize error: {folder}: holds files that are not an "
                            f"optimization's ({', '.join(foreign[:3])}); choose a new or empty "
                            "folder with -o")


def _refuse_links(folder: Path) -> None:
    cases = folder / CASES
    entries = list(folder.iterdir())
    if cases.is_dir() and not cases.is_symlink():
        entries += list(cases.iterdir())
    link = next((p for p in sorted(entries) if p.is_symlink()), None)
    if link is not None:
        raise OptimizeError(f"optimize error: {folder}: {link} is a symbolic link; flexfin "
                            "does not follow links inside a result folder: remove it, or "
                            "choose another folder")


def write_manifest(folder: Path, problem, text: str) -> None:
    from flexfin.sweep.store import write_atomic

    manifest = {"format": FORMAT, "flexfin_version": __version__, "name": problem.name,
                "source": problem.source, "model": problem.model,
                "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "variables": [v.__dict__ for v in problem.variables],
                "base_case_toml": problem.base.to_toml()}
    write_atomic(folder / MANIFEST, json.dumps(manifest, indent=1))
    write_atomic(folder / "optimize.toml", f"# copy of {problem.source}\n{text}")
    write_atomic(folder / "base.toml", problem.base.to_toml())


def _metric_names(records) -> list[str]:
    names: list[str] = []
    for r in records:
        for key in r.evaluation.metrics:
            if key not in names:
                names.append(key)
    return names


def history_dataset(problem, outcome: SearchOutcome, attrs: dict[str, Any]):
    """Every evaluation in the order made: variables, metrics, model, phase,
    DE run and generation, status, feasibility."""
    import xarray as xr

    records = outcome.records
    n = len(records)
    dim = "evaluation"
    data: dict[str, Any] = {}
    for v in problem.variables:
        data[v.name] = (dim, np.array([r.evaluation.values[v.name] for r in records], dtype=float),
                        {"case_key": v.key, "min": v.low, "max": v.high})
    for key in _metric_names(records):
        # A metric never replaces a design variable or a history field
        # (names are refused at load; a solver's new run fact is kept apart).
        name = key if key not in data and key not in HISTORY_FIELDS else f"metric_{key}"
        data[name] = (dim, np.array([r.evaluation.metrics.get(key, math.nan) for r in records],
                                    dtype=float))
    data["model"] = (dim, np.array([r.evaluation.model for r in records], dtype=str))
    data["phase"] = (dim, np.array([r.phase for r in records], dtype=str))
    data["run"] = (dim, np.array([r.run for r in records], dtype=np.int64))
    data["generation"] = (dim, np.array([r.generation for r in records], dtype=np.int64))
    data["status"] = (dim, np.array([r.evaluation.status for r in records], dtype=str))
    data["case_id"] = (dim, np.array([r.evaluation.id for r in records], dtype=str))
    data["feasible"] = (dim, np.array([r.feasible for r in records], dtype=bool))
    data["violation"] = (dim, np.array([r.violation if math.isfinite(r.violation) else np.nan
                                        for r in records], dtype=float))
    ds = xr.Dataset(data, coords={dim: np.arange(n)})
    ds.attrs.update(attrs)
    return ds


def _design(problem, record: Record | None) -> dict[str, Any] | None:
    if record is None:
        return None
    ev = record.evaluation
    return {"variables": dict(ev.values), "updates": problem.updates(ev.values),
            "model": ev.model, "case_id": ev.id, "feasible": record.feasible,
            "metrics": {k: _number(v) for k, v in ev.metrics.items()}}


def _number(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _differences(pairs) -> list[dict[str, Any]]:
    """Linear against nonlinear metrics of each confirmed design."""
    out = []
    for lin, non in pairs:
        lm, nm = lin.evaluation.metrics, non.evaluation.metrics
        diff = {k: _number((lm[k] - nm[k]) / abs(nm[k])) if nm.get(k) else None
                for k in ("Ct", "eta_actuator", "eta", "Cp_actuator", "A_star") if k in lm and k in nm}
        out.append({"variables": dict(lin.evaluation.values),
                    "linear": {k: _number(v) for k, v in lm.items()},
                    "nonlinear": {k: _number(v) for k, v in nm.items()},
                    "nonlinear_status": non.evaluation.status,
                    "nonlinear_error": non.evaluation.error,
                    "relative_difference_linear_minus_nonlinear": diff})
    return out


def summary(problem, outcome: SearchOutcome, counts: dict[str, Any],
            warnings: list[str]) -> dict[str, Any]:
    opt = problem.spec.optimizer
    return {"format": FORMAT, "flexfin_version": __version__, "name": problem.name,
            "model": problem.model, "goal": list(problem.goal),
            "sense": ["max" if s > 0 else "min" for s in problem.senses],
            "constraints": [str(c) for c in problem.constraints],
            "budget": opt.budget, "seed": opt.seed,
            "variables": [{"name": v.name, "key": v.key, "min": v.low, "max": v.high,
                           "log": v.log, "integer": v.integer} for v in problem.variables],
            "feasible": outcome.feasible, "best": _design(problem, outcome.best),
            "closest": _design(problem, outcome.closest),
            "front": [_design(problem, r) for r in outcome.front],
            "confirmations": _differences(outcome.confirmations),
            "linear_corrections": outcome.corrections,
            "evaluations": counts, "warnings": warnings}


def write_outputs(folder: Path, problem, outcome: SearchOutcome, info: dict[str, Any],
                  dataset) -> None:
    """history.nc, summary.json, best.toml, front.json."""
    from flexfin.results.netcdf import write_netcdf
    from flexfin.sweep.store import write_atomic

    # Built in memory, written with plain file I/O: a full disk is one
    # OSError, never HDF5 failing to close a half-written file (a crash).
    write_netcdf(dataset, folder / "history.nc")
    write_atomic(folder / "summary.json", json.dumps(info, indent=1))
    if outcome.front:
        write_atomic(folder / "front.json", json.dumps(info["front"], indent=1))
    best = outcome.best
    if best is not None:
        ev = best.evaluation
        metrics = ", ".join(f"{k} = {ev.metrics[k]:.4g}" for k in
                            dict.fromkeys(problem.goal + ("Ct", "eta_actuator"))
                            if k in ev.metrics)
        header = (f"# best design of the optimization \"{problem.name}\" ({ev.model} model):\n"
                  f"# {', '.join(f'{k} = {v:.6g}' for k, v in ev.values.items())}\n"
                  f"# {metrics}\n# flexfin run best.toml\n")
        write_atomic(folder / "best.toml", header + problem.case(ev.values).to_toml())
