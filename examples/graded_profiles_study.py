"""Graded flexibility study (docs/studies/graded.md): five
EI(x) profiles of an 8-hinge plate (examples/graded_plate.toml).

1. The linear model over the root stiffness S: where A* peaks (the first
   resonance) for each profile.
2. The first coupled natural frequency f1 at S = 100 (scaled as sqrt(S)):
   S* = 100 (f / f1)^2, where the proposed Pi_eff = f / f1 is 1.
3. The time-domain runs at 5 deg at Pi_eff = 0.5 ... 1.2 (S = S* / Pi_eff^2).

    python examples/graded_profiles_study.py            # all three (~5 min)
    python examples/graded_profiles_study.py --linear   # 1 and 2 (~15 s)

Prints one JSON line per result.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

from flexfin.case import load_case
from flexfin.errors import SimulationError
from flexfin.linear.maps import linear_metrics
from flexfin.linear.modal import first_coupled_mode
from flexfin.linear.model import build_model
from flexfin.simulation.loop import simulate

BASE = load_case(Path(__file__).with_name("graded_plate.toml"))
PROFILES = {
    "uniform": {"beam.profile": "uniform"},
    "linear_0.25": {"beam.profile": "linear", "beam.tip_ratio": 0.25},
    "power_1": {"beam.profile": "power", "beam.exponent": 1.0},
    "power_2": {"beam.profile": "power", "beam.exponent": 2.0},
    "power_3": {"beam.profile": "power", "beam.exponent": 3.0},
}


def first_resonance(profile) -> float:
    """S of the A* peak at the largest S (a parabola in log S)."""
    s = np.logspace(0.3, 3.0, 28)
    a = np.array([linear_metrics(BASE.with_updates({**profile, "beam.S": float(x)}))["A_star"]
                  for x in s])
    peaks = [i for i in range(1, s.size - 1) if a[i - 1] < a[i] > a[i + 1]]
    i = peaks[-1]
    c = np.polyfit(np.log(s[i - 1:i + 2]), a[i - 1:i + 2], 2)
    return math.exp(-c[1] / (2 * c[0]))


def coupled_s_star(profile) -> float:
    """S at which the first coupled natural frequency meets the drive."""
    case = BASE.with_updates({**profile, "beam.S": 100.0})
    model = build_model(case)
    f1 = first_coupled_mode(model).natural_frequency
    return 100.0 * (case.motion.frequency / f1) ** 2


def main(linear_only: bool) -> None:
    s_star = {}
    for name, profile in PROFILES.items():
        s_star[name] = coupled_s_star(profile)
        print(json.dumps({"profile": name, "S_peak_linear": first_resonance(profile),
                          "S_star": s_star[name]}), flush=True)
    if linear_only:
        return
    for pi in (0.5, 0.7, 0.85, 1.0, 1.2):
        for name, profile in PROFILES.items():
            case = BASE.with_updates({**profile, "beam.S": s_star[name] / pi ** 2,
                                      "solver.max_cycles": 6, "solver.min_cycles": 3})
            row = {"profile": name, "pi_eff": pi, "S": s_star[name] / pi ** 2}
            try:
                result = simulate(case, progress=False)
                row |= {k: result.metrics[k] for k in ("Ct", "Cp", "eta", "eta_actuator", "A_star")}
                row |= {"periodic": result.info["periodic"]}
            except SimulationError as err:
                row["stopped"] = str(err)[:160]
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main("--linear" in sys.argv[1:])
