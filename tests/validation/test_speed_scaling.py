"""The dimensionless problem does not depend on the units of speed.

A case at U = 0.1, 1 and 10 m/s with the same reduced frequency k = f c / U
and the same Pi_k (the spring scales with f^2) is one dimensionless problem:
every coefficient, the periodicity verdict and the cycle count must agree.
"""

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import Simulation, simulate
from flexfin.simulation.record import Record


def _run(speed: float, hinged: bool):
    d = {"fluid": {"speed": speed},
         "foil": {"panels": 60},
         "motion": {"frequency": 2.87 * speed / 0.1, "pitch_amplitude_deg": 5.0},
         "solver": {"steps_per_cycle": 40, "min_cycles": 3, "max_cycles": 8}}
    if hinged:
        # The paper's Aitken scheme, converged far below the 1e-9 asserted:
        # rounding that differs with the units (the scaled arithmetic: 1e-16
        # at the first step) then stays below 1e-10 in the hinge angle over
        # the run.  IQN's least squares on reused secants amplifies it to
        # ~1e-8 by the sixth cycle (measured; two runs at one speed are
        # identical to the bit), which is IQN's rounding, not the units.
        d["hinge"] = [{"position": 0.6, "pi_k": 0.3}]
        d["solver"].update(coupling="aitken", fsi_tolerance=1e-12)
    return simulate(case_from_dict(d), progress=False)


@pytest.mark.parametrize("hinged", [False, True], ids=["rigid", "one hinge"])
def test_one_case_at_three_speeds_gives_one_answer(hinged):
    """Same verdict, same cycle count, coefficients equal to 1e-9 (relative)."""
    runs = {u: _run(u, hinged) for u in (0.1, 1.0, 10.0)}
    ref = runs[0.1]
    for result in runs.values():
        assert result.info["periodic"] == ref.info["periodic"]
        assert result.info["cycles"] == ref.info["cycles"]
        for key in ("Ct", "Cp", "Cp_actuator", "eta", "A_star", "St", "Ct_prime", "Cp_prime"):
            assert result.metrics[key] == pytest.approx(ref.metrics[key], rel=1e-9, abs=1e-12)


def test_the_periodicity_verdict_on_one_coefficient_history_is_the_same_at_every_speed():
    """One history of Ct(t), Cp(t) and y_TE / c, made dimensional at three
    speeds (thrust in N/m, power in W/m), is judged alike.  The history is
    one whose thrust's cycle means (0.0200, 0.0206, 0.0201) change by
    0.3 % of 0.05 Cp (Cp = 4): settled against the documented floor
    max(|Ct|, 0.05 |Cp|), though not against |Ct| alone.
    Judged on N and W the floor became 0.05 U |Cp| and the verdict moved
    with U."""
    spc, cycles = 40, 3
    n = spc * cycles
    phase = 2 * np.pi * np.arange(n) / spc
    ct = np.repeat([0.0200, 0.0206, 0.0201], spc) + 0.5 * np.sin(2 * phase)
    cp = 4.0 + np.sin(2 * phase)
    verdicts = []
    for speed in (0.1, 1.0, 10.0):
        sim = Simulation(case_from_dict({
            "fluid": {"speed": speed}, "foil": {"panels": 40},
            "motion": {"frequency": 2.87 * speed / 0.1, "pitch_amplitude_deg": 5.0},
            "solver": {"steps_per_cycle": spc, "min_cycles": 3, "max_cycles": cycles}}))
        q = 0.5 * sim.density * speed**2 * sim.case.foil.chord
        rec = Record.allocate(n, 1)
        rec.force[:, 0] = -ct * q
        rec.power[:] = cp * q * speed
        rec.te[:, 1] = 0.1 * sim.case.foil.chord * np.sin(phase)
        verdicts.append(sim._finished(rec, n))
    assert verdicts == [True, True, True]
