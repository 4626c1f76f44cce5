"""The pitch ramp-hold with leading-edge shedding against the published
computation.

Reference: the CFD lift history of a flat plate pitched about its leading
edge to 45 deg (Re = 1000) that Ramesh, Gopalarathnam, Granlund, Ol &
Edwards (J. Fluid Mech. 751, 2014) compare their LESP model with,
distributed with the authors' code (UnsteadyFlowSolvers.jl,
JFM_sims/comp_eld_45.dat; C_l = 2 x its normal-to-stream force column).
Its kinematics, read from the same file: alpha from 0 to 45 deg at
pi/4 rad per convective time (K = alpha' c / (2 U) = pi/8) from t* = 1,
the Eldredge smoothing (a = 11 gives its alpha within 0.12 deg).  Its
numbers: peak C_l = 6.03 at t* = 1.62 (during the ramp), mean C_l over the
hold t* in [2.5, 4.5] = 2.15.  LESP_crit = 0.11 (Ramesh et al.'s value for
the flat plate at Re = 1000).

Tolerances: 15 % on both, the size of the model's own resolution change
(the peak moves by 5 % from 50 to 100 steps per convective time) plus what
an inviscid model leaves out against a Re = 1000 computation; the attached
model must be clearly above (its hold mean more than 50 % over the CFD's).
Measured (teardrop t/c = 0.03, 200 panels, 100 steps per c/U): peak 6.48
(+7.4 %), hold mean 2.25 (+4.6 %); attached: 6.34 and 3.96 (+84 %).
"""

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate

# The leading-edge shedding kernels compile in one xdist worker, not in both
# at once (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("numba-lesp")


CFD_PEAK, CFD_HOLD = 6.03, 2.15


def lift(leading_edge: str):
    case = case_from_dict({
        "fluid": {"speed": 0.1}, "foil": {"chord": 0.1, "thickness": 0.03, "panels": 200},
        "motion": {"type": "ramp_hold", "ramp_amplitude_deg": 45.0, "ramp_rate": math.pi / 8,
                   "ramp_smoothing": 11.0, "ramp_start": 1.0},
        "solver": {"steps_per_cycle": 100, "end_time": 4.6, "leading_edge": leading_edge,
                   "lesp_critical": 0.11}})
    ds = simulate(case, progress=False).dataset
    t, cl = ds["time"].values, ds["Cl"].values  # t* = t U / c with U / c = 1 /s
    peak = float(np.max(cl[(t >= 1.0) & (t <= 2.2)]))
    hold = float(np.mean(cl[(t >= 2.5) & (t <= 4.5)]))
    return peak, hold


@pytest.mark.slow
def test_ramp_hold_lift_against_the_published_computation():
    peak, hold = lift("lesp")
    assert abs(peak / CFD_PEAK - 1.0) < 0.15
    assert abs(hold / CFD_HOLD - 1.0) < 0.15
    _, attached_hold = lift("attached")
    assert attached_hold > 1.5 * CFD_HOLD
