"""Benchmark of ``flexfin optimize`` (its speed targets).

Usage::

    python benchmarks/bench_optimize.py [--repeats N] [--workers 2] [--json PATH|-]
                                        [--skip-nonlinear]

* ``linear 6 variables``: ``examples/optimize_graded_table.toml`` (a [beam]
  of 8 elements, EI(x) a free six-point table: S and five ratios), max
  eta_actuator subject to Ct >= 1, budget 600, linear model, into a fresh
  folder each repeat (nothing cached). Target: < 60 s.
* ``confirm 10 nonlinear``: ``examples/optimize_one_hinge.toml`` as
  linear-then-nonlinear with ``confirm = 10, refine = 0``: its linear
  search, then the 10 best distinct designs by the time-domain solver
  (150 panels, 150 steps per cycle, IQN) on ``--workers`` local processes.
  Reported: the confirmation's own wall time (summary.json
  evaluations.seconds.nonlinear) and the whole run's. Target: < 600 s on 2.

Each run goes into a new temporary folder. Medians of ``--repeats`` runs go
to stdout (and ``--json``); docs/performance.md, "The linear model and optimization", quotes a run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _spec(name: str, **optimizer) -> dict:
    data = tomllib.loads((EXAMPLES / name).read_text())
    data["base"] = str(EXAMPLES / data["base"])
    data["optimizer"] = data.get("optimizer", {}) | optimizer
    return data


def linear_six(workers: int) -> dict:
    from flexfin.optimize import optimize

    spec = _spec("optimize_graded_table.toml")
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        ds = optimize(spec, Path(tmp) / "o", figures=False)
        wall = time.perf_counter() - start
    info = json.loads(ds.attrs["summary_json"])
    return {"wall_s": wall, "evaluations": int(ds.sizes["evaluation"]),
            "linear_run": info["evaluations"]["run"]["linear"],
            "best_eta_actuator": info["best"]["metrics"]["eta_actuator"],
            "best_Ct": info["best"]["metrics"]["Ct"]}


def confirm_ten(workers: int) -> dict:
    from flexfin.optimize import optimize

    spec = _spec("optimize_one_hinge.toml", confirm=10, refine=0)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        try:
            ds = optimize(spec, Path(tmp) / "o", workers=workers, figures=False)
            info = json.loads(ds.attrs["summary_json"])
        except Exception as err:  # an infeasible confirmation still timed
            info = json.loads((Path(tmp) / "o" / "summary.json").read_text())
            info["error"] = str(err)
        wall = time.perf_counter() - start
    return {"wall_s": wall, "nonlinear_s": info["evaluations"]["seconds"]["nonlinear"],
            "nonlinear_run": info["evaluations"]["run"]["nonlinear"],
            "linear_s": info["evaluations"]["seconds"]["linear"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", default=None)
    parser.add_argument("--skip-nonlinear", action="store_true")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict]] = {"linear 6 variables": []}
    if not args.skip_nonlinear:
        runs["confirm 10 nonlinear"] = []
    for _ in range(args.repeats):
        runs["linear 6 variables"].append(linear_six(args.workers))
        if not args.skip_nonlinear:
            runs["confirm 10 nonlinear"].append(confirm_ten(args.workers))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out = {"machine": {"cpus": os.cpu_count(), "load_1min_at_end": load},
           "workers": args.workers, "repeats": args.repeats, "runs": runs,
           "medians": {name: {key: statistics.median(r[key] for r in rows)
                              for key in rows[0] if isinstance(rows[0][key], (int, float))}
                       for name, rows in runs.items()}}
    for name, med in out["medians"].items():
        print(f"{name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in med.items()))
    print(f"load average (1 min) at the end: {load:.1f} on {os.cpu_count()} cores")
    if args.json:
        text = json.dumps(out, indent=1)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
