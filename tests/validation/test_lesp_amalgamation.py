"""Amalgamation of far leading-edge vortices (fluid/leading_edge.py,
``LeadingEdgeShedding.amalgamate``): its effect on the loads, against the
same runs without it (AMALGAMATE_DISTANCE moved out of reach).

Tolerance: 0.5 % on the mean lift and thrust.  Measured: the 45 deg
ramp-hold's hold-mean Cl -3.3e-4 and Ct -3.7e-4 (140 against 357 vortices
at the end); a rigid foil pitched 8 deg about its leading edge at k = 1
(LESP_crit = 0.05), mean |Cl| +4.4e-5, Ct -7.9e-5, Cp +7.7e-5 (143 against
269 vortices).
"""

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.fluid import leading_edge
from flexfin.simulation.loop import Simulation

# The leading-edge shedding kernels compile in one xdist worker, not in both
# at once (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("numba-lesp")



def ramp():
    return case_from_dict({
        "fluid": {"speed": 0.1}, "foil": {"chord": 0.1, "thickness": 0.03, "panels": 200},
        "motion": {"type": "ramp_hold", "ramp_amplitude_deg": 45.0, "ramp_rate": math.pi / 8,
                   "ramp_smoothing": 11.0, "ramp_start": 1.0},
        "solver": {"steps_per_cycle": 100, "end_time": 4.6, "leading_edge": "lesp",
                   "lesp_critical": 0.11}})


def pitching():
    return case_from_dict({
        "foil": {"panels": 120},
        "motion": {"frequency": 1.0, "pivot": 0.0, "pitch_amplitude_deg": 8.0},
        "solver": {"steps_per_cycle": 60, "max_cycles": 6, "min_cycles": 6,
                   "leading_edge": "lesp", "lesp_critical": 0.05}})


def loads(case, ramp_hold):
    """((mean lift, mean thrust) coefficients, vortex count): over the hold
    for the ramp-hold, over the last two cycles (|Cl|) for the pitching foil."""
    sim = Simulation(case)
    result = sim.run(progress=False)
    if ramp_hold:
        m = result.metrics
        means = (m["Cl_hold"], m["Ct_hold"])
    else:
        cl = result.dataset["Cl"].values[-120:]
        means = (float(np.mean(np.abs(cl))), result.metrics["Ct"])
    return np.array(means), result.info["lev_count"]


@pytest.mark.slow
@pytest.mark.parametrize("make,ramp_hold", [(ramp, True), (pitching, False)],
                         ids=["ramp_hold", "pitching"])
def test_amalgamation_changes_the_mean_loads_by_under_half_a_percent(make, ramp_hold,
                                                                     monkeypatch):
    merged, merged_count = loads(make(), ramp_hold)
    monkeypatch.setattr(leading_edge, "AMALGAMATE_DISTANCE", 1e9)
    kept, kept_count = loads(make(), ramp_hold)
    assert merged_count < 0.7 * kept_count
    np.testing.assert_allclose(merged, kept, rtol=5e-3)
