"""Cost of a [beam] plate against its number of hinges.

Usage::

    python benchmarks/bench_beam.py [--repeats N] [--cycles N] [--hinges 1 2 4 ...]

A uniform plate (S = 300, mass_ratio 1, cosine hinges, the paper's k = 2.87
and 5 deg pitch about the LE) at the default resolution (150 panels, 150
steps per cycle; 300 panels for N = 64, whose shortest element needs them),
run for a fixed number of cycles with IQN-ILS and with the paper's Aitken
scheme, against the one-hinge example (``examples/one_hinge.toml``, IQN) in
the same rounds: every round runs every case once, alternating, so a change
of the machine's load hits them alike.  Reported per case: the median
milliseconds per step, its ratio to the one-hinge example's median from
the same rounds, coupling iterations (evaluations) per step and fallback
steps.  The issue's targets: iterations per step that do not grow with N,
and an N = 32 step within 3x the one-hinge step.  Prints one JSON line per
case and a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def plate(hinges: int, coupling: str, cycles: int):
    from flexfin.case import case_from_dict

    return case_from_dict({
        "beam": {"S": 300.0, "hinges": hinges, "spacing": "cosine", "mass_ratio": 1.0},
        "foil": {"panels": 300 if hinges > 32 else 150},
        "motion": {"pitch_amplitude_deg": 5.0},
        "solver": {"steps_per_cycle": 150, "max_cycles": cycles, "min_cycles": cycles,
                   "coupling": coupling}})


def one_hinge(cycles: int):
    from flexfin.case import load_case

    return load_case(ROOT / "examples" / "one_hinge.toml").with_updates({
        "solver.max_cycles": cycles, "solver.min_cycles": cycles, "foil.panels": 150,
        "solver.steps_per_cycle": 150, "solver.coupling": "iqn"})


def timed(case) -> tuple[float, dict]:
    from flexfin.simulation.loop import simulate

    start = time.perf_counter()
    result = simulate(case, progress=False)
    return time.perf_counter() - start, result.info


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cycles", type=int, default=1)
    ap.add_argument("--hinges", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32, 64])
    ap.add_argument("--couplings", nargs="+", default=["iqn", "aitken"])
    args = ap.parse_args(argv)
    cases = {("one-hinge example", "iqn"): one_hinge(args.cycles)}
    for coupling in args.couplings:
        for n in args.hinges:
            cases[(f"plate N = {n}", coupling)] = plate(n, coupling, args.cycles)
    for case in cases.values():  # compile and warm the caches
        timed(case.with_updates({"solver.max_cycles": 1, "solver.min_cycles": 1}))
    per_step = {key: [] for key in cases}
    info = {}
    for _ in range(args.repeats):
        for key, case in cases.items():
            seconds, info[key] = timed(case)
            per_step[key].append(1e3 * seconds / info[key]["steps"])
    ref = statistics.median(per_step[("one-hinge example", "iqn")])
    rows = []
    for (name, coupling), times in per_step.items():
        i = info[(name, coupling)]
        row = {"case": name, "coupling": coupling, "ms_per_step": statistics.median(times),
               "ratio_to_one_hinge": statistics.median(times) / ref,
               "iterations_per_step": i.get("fsi_iterations_mean", float("nan")),
               "fallback_steps": i.get("fsi_fallback_steps", 0), "panels": i.get("panels")}
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| case | coupling | panels | ms/step (median) | / one-hinge | iterations/step | fallbacks |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['coupling']} | {r['panels']} | {r['ms_per_step']:.2f} | "
              f"{r['ratio_to_one_hinge']:.2f} | {r['iterations_per_step']:.2f} | "
              f"{r['fallback_steps']} |")


if __name__ == "__main__":
    main()
