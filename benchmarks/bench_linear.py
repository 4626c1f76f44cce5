"""Benchmark of the linear frequency-domain model against the time domain.

Usage::

    python benchmarks/bench_linear.py [--repeats N] [--case PATH] [--json PATH|-]

On one case (default ``examples/one_hinge.toml``: lambda = 0.4, Pi_k = 0.3,
150 panels) it times, in rounds that alternate the tasks so that a change
of the machine's load hits them alike:

* ``solve_linear``: one linear solve, the model build included;
* ``map 200 x 200``: ``linear_map`` over 200 Pi_k (0.02-1.5, geometric)
  x 200 reduced frequencies f c / U (0.25-5), the build included;
* ``modes``: the coupled modes and each mode's resonant Pi_k;
* ``time domain``: ``flexfin.simulate`` of the same case, IQN coupling, to
  periodicity (the case's own solver settings).

Reported: the median wall time of each and its ratio to the time-domain
run's median from the same rounds.  Numbers go to stdout (and ``--json``);
docs/linear.md quotes a run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def tasks(case):
    from flexfin.linear import solve_linear
    from flexfin.linear.maps import linear_map
    from flexfin.linear.modal import modes
    from flexfin.simulation.loop import simulate

    pi_k = np.geomspace(0.02, 1.5, 200)
    k = np.linspace(0.25, 5.0, 200)
    return {
        "solve_linear": lambda: solve_linear(case),
        "map 200 x 200": lambda: linear_map(case, pi_k=pi_k, reduced_frequency=k),
        "modes": lambda: modes(case),
        "time domain": lambda: simulate(case, progress=False),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--case", default=str(ROOT / "examples" / "one_hinge.toml"))
    parser.add_argument("--json", default=None, help="write the numbers as JSON (- for stdout)")
    args = parser.parse_args(argv)
    from flexfin.case import load_case

    case = load_case(args.case)
    jobs = tasks(case)
    for job in jobs.values():  # warm-up: numba caches, imports
        job()
    times = {name: [] for name in jobs}
    for _ in range(args.repeats):
        for name, job in jobs.items():
            start = time.perf_counter()
            job()
            times[name].append(time.perf_counter() - start)
    median = {name: statistics.median(v) for name, v in times.items()}
    reference = median["time domain"]
    print(f"case: {args.case} ({case.foil.panels} panels, {case.solver.steps_per_cycle} steps/cycle)")
    print(f"{'task':<16}{'median [s]':>12}{'/ time domain':>16}")
    for name, value in median.items():
        print(f"{name:<16}{value:>12.4f}{value / reference:>16.4f}")
    if args.json:
        text = json.dumps({"case": args.case, "repeats": args.repeats, "median_s": median,
                           "all_s": times}, indent=2)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
