"""What free swimming costs: the time per step of a free swimmer against
the same foil held at its swimming speed.

Usage::

    python benchmarks/bench_swim.py [--repeats N] [--panels N] [--steps N]

For a rigid foil and the one-hinge foil (lambda 0.4, Pi_k 0.3), each
swimming at m* = 0.5 and 1 (quadratic drag, Cd 0.5, S_w / c 2, started at
its own swimming speed), and the same foil held at that speed: the median
wall time per step over ``--repeats`` runs of 4 cycles each (in this
process, after one warm-up run that compiles the kernels), the coupling
evaluations per step, and the ratio swim / held of the medians, measured
alternately so that the machine's drift falls on both.  Prints a table;
the load average before and after is in its last line.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings

from flexfin.case import case_from_dict
from flexfin.errors import NotPeriodicWarning
from flexfin.simulation.loop import simulate


def _case(hinged: bool, mass: float | None, speed: float, panels: int, steps: int):
    d = {"fluid": {"speed": speed}, "foil": {"panels": panels},
         "motion": {"frequency": 2.87, "pitch_amplitude_deg": 5.0},
         "solver": {"steps_per_cycle": steps, "min_cycles": 4, "max_cycles": 4,
                    "coupling": "iqn"}}
    if hinged:
        d["hinge"] = [{"position": 0.4, "pi_k": 0.3}]
    if mass is not None:
        d["swim"] = {"mass_ratio": mass, "drag_coefficient": 0.5, "wetted_area_ratio": 2.0}
    return case_from_dict(d)


def _timed(case) -> tuple[float, float]:
    """(wall time per step [s], coupling evaluations per step)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotPeriodicWarning)
        start = time.perf_counter()
        result = simulate(case, progress=False)
        wall = time.perf_counter() - start
    return wall / result.info["steps"], result.info["fsi_iterations_mean"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--panels", type=int, default=150)
    parser.add_argument("--steps", type=int, default=100)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    print(f"{'foil':10s} {'m*':>5s} {'U_s m/s':>8s} {'held ms':>8s} {'swim ms':>8s} "
          f"{'ratio':>6s} {'evals held':>10s} {'evals swim':>10s}")
    for hinged in (False, True):
        for mass in (0.5, 1.0):
            settle = _case(hinged, mass, 0.12, args.panels, args.steps).with_updates(
                {"solver.max_cycles": 12})
            speed = simulate(settle, progress=False).metrics["swim_speed"]
            swim, held = (_case(hinged, mass, speed, args.panels, args.steps),
                          _case(hinged, None, speed, args.panels, args.steps))
            _timed(swim), _timed(held)  # warm-up
            times = {"swim": [], "held": []}
            evals = {}
            for _ in range(args.repeats):
                for name, case in (("held", held), ("swim", swim)):
                    per_step, evals[name] = _timed(case)
                    times[name].append(per_step)
            t_held, t_swim = (statistics.median(times[k]) for k in ("held", "swim"))
            print(f"{'one hinge' if hinged else 'rigid':10s} {mass:5.2f} {speed:8.4f} "
                  f"{1e3 * t_held:8.3f} {1e3 * t_swim:8.3f} {t_swim / t_held:6.2f} "
                  f"{evals['held']:10.2f} {evals['swim']:10.2f}")
    print(f"{args.panels} panels, {args.steps} steps per cycle, 4 cycles, medians of "
          f"{args.repeats}; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after")


if __name__ == "__main__":
    main()
