"""What the linear model's swimming speed costs (flexfin.linear.linear_swim).

Usage::

    python benchmarks/bench_linear_swim.py [--repeats N]

For examples/swim_one_hinge.toml (150 panels, one hinge), a rigid thin
plate (t/c 0.02, 300 panels, root at k = 2), a slow swimmer whose root lies
in the second band (k > 4: a second model), and a refused case (the drag
above the thrust at every k: the whole scan), the median wall time of
``linear_swim`` over ``--repeats`` calls (after one warm-up call), with
its evaluations of the thrust-drag excess and the models built; and, for
scale, one ``solve_linear`` of the held foil.  The load average before and
after is in the last line.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
import warnings
from pathlib import Path

from flexfin.case import case_from_dict, load_case
from flexfin.errors import CaseError, LinearRangeWarning
from flexfin.linear import linear_swim, solve_linear
from flexfin.linear.swim import held_case
from flexfin.theory import garrick

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _plate(cd: float, panels: int = 300, thickness: float = 0.02):
    return case_from_dict({
        "foil": {"panels": panels, "thickness": thickness, "density": 10.0},
        "motion": {"frequency": 2.87, "pitch_amplitude_deg": 0.2},
        "swim": {"mass_ratio": 0.01, "drag_coefficient": cd, "wetted_area_ratio": 1.0}})


def _garrick_cd(k: float) -> float:
    return float(garrick(chord=0.1, speed=0.287 / k, frequency=2.87,
                         pitch_amplitude=math.radians(0.2)).Ct)


def _time(fn, repeats: int):
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    warnings.simplefilter("ignore", LinearRangeWarning)
    load = os.getloadavg()[0]
    cases = {"swim_one_hinge.toml": load_case(EXAMPLES / "swim_one_hinge.toml"),
             "thin plate, k_s = 2": _plate(_garrick_cd(2.0)),
             "thin plate, k_s = 6": _plate(_garrick_cd(6.0)),
             "refused (Cd 10)": _plate(10.0, panels=150, thickness=0.1)}
    print("| case | linear_swim [ms] | evaluations | models built | U_s [m/s] | k_s "
          "| one solve_linear [ms] |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, case in cases.items():
        def run(case=case):
            try:
                return linear_swim(case)
            except CaseError as err:
                return err
        wall, out = _time(run, args.repeats)
        if isinstance(out, CaseError):
            print(f"| {name} | {1e3 * wall:.1f} | (refused: {out.path}) | | | | |")
            continue
        held = held_case(case, out.speed)
        once, _ = _time(lambda held=held: solve_linear(held), args.repeats)
        print(f"| {name} | {1e3 * wall:.1f} | {out.info['evaluations']} | "
              f"{out.info['bands_built']} | {out.speed:.5g} | {out.reduced_frequency:.4g} | "
              f"{1e3 * once:.1f} |")
    print(f"load average {load:.2f} -> {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
