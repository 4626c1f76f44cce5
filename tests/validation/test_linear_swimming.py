"""The linear model's swimming speed (flexfin.linear.swim) against two
independent results: Garrick's thrust meeting the drag law for a thin
rigid plate, and the time-domain swimmer's own equilibrium at 1 deg.

The speed solves T_lin(U) = D(U) with T_lin the linear model's mean thrust
of the foil held at U (docs/swimming.md, "The linear model's speed")."""

import math
import warnings

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.errors import LinearRangeWarning, NotPeriodicWarning
from flexfin.linear import linear_swim
from flexfin.simulation.loop import simulate
from flexfin.theory import garrick

CHORD, F = 0.1, 2.87


def plate_swimmer(*, cd, panels=300, thickness=0.02, pitch=0.2, speed=0.1, mass=0.01, spc=40,
                  cycles=4):
    """A rigid teardrop pitching about its LE, propelling a body of
    quadratic drag on S_w = c (mass m* = ``mass``; foil density 10 kg/m^3)."""
    return case_from_dict({
        "fluid": {"speed": speed},
        "foil": {"panels": panels, "thickness": thickness, "density": 10.0},
        "motion": {"frequency": F, "pitch_amplitude_deg": pitch},
        "solver": {"steps_per_cycle": spc, "min_cycles": cycles, "max_cycles": cycles,
                   "coupling": "iqn"},
        "swim": {"mass_ratio": mass, "drag_coefficient": cd, "wetted_area_ratio": 1.0}})


def garrick_ct(k, theta0):
    """Garrick's Ct of the plate pitched by theta0 [rad] about its LE at k = f c / U."""
    return float(garrick(chord=CHORD, speed=F * CHORD / k, frequency=F,
                         pitch_amplitude=theta0).Ct)


@pytest.mark.parametrize("k_garrick", [1.0, 2.0, 4.0])
def test_a_thin_plate_swims_where_garricks_thrust_meets_the_drag(k_garrick):
    """t/c 0.02 at 300 panels, 0.2 deg: Cd S_w / c set to Garrick's Ct at
    k = 1, 2, 4, so Garrick's swimmer swims at U = f c / k.  The linear
    U_s is within 2 % (measured +0.12, -0.42, -1.24 %): at these panels the
    linear Ct is +0.2 to -1.8 % from Garrick's at k = 1-3 (docs/linear.md,
    "Rigid thin foil against Garrick"), and a Ct error e moves U_s by
    about e / gamma, gamma = d ln Ct / d ln k ~ 1.5-2 here.  The balance
    itself holds to rounding in the reported metrics."""
    theta0 = math.radians(0.2)
    case = plate_swimmer(cd=garrick_ct(k_garrick, theta0))
    swim = linear_swim(case)
    expected = F * CHORD / k_garrick
    assert swim.speed == pytest.approx(expected, rel=0.02)
    assert swim.metrics["Ct"] == pytest.approx(swim.metrics["Cd_body"], rel=1e-8)
    assert abs(swim.info["balance_error"]) < 1e-8


def time_domain_equilibrium(case, near, spc):
    """The speed at which the time-domain swimmer's mean acceleration
    vanishes: two swimmers started 3 % below and above ``near``, their mean
    dU/dt over the last two of four cycles interpolated to zero [m/s]
    (independent of the swimmer's slow time constant)."""
    rows = []
    for start in (0.97 * near, 1.03 * near):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotPeriodicWarning)
            u = simulate(case.with_updates({"fluid.speed": start}), progress=False).dataset["U"]
        u = u.values
        rate = (np.mean(u[-spc:]) - np.mean(u[-3 * spc:-2 * spc])) / (2.0 / F)
        rows.append((float(np.mean(u[-2 * spc:])), rate))
    (u1, a1), (u2, a2) = rows
    assert a1 > 0.0 > a2  # below it speeds up, above it slows down
    return u1 - a1 * (u2 - u1) / (a2 - a1)


def test_the_time_domain_swimmer_settles_at_the_linear_speed_at_one_degree():
    """A rigid teardrop (t/c 0.1, 150 panels, 100 steps a cycle) pitched by
    1 deg about its LE (St 0.07 at U_s), m* = 0.05, Cd S_w / c = Garrick's
    Ct at k = 2.  The time-domain swimmer's equilibrium against

    * the linear U_s with the time domain's steady panel drag taken off
      the thrust (``panel_drag=True``, Cd_disc = 7.1e-4, 3.4 % of the
      thrust): measured -0.24 %, within 1 % (the time domain's Ct at 100
      steps a cycle is 1-3 % from the linear one, docs/linear.md, and U_s
      moves by about half of it);
    * the linear model's own U_s (no panel drag): measured -1.9 %, within 3 %
      (the panel drag's share, about half of 3.4 %, on top of the above)."""
    spc = 100
    cd = garrick_ct(2.0, math.radians(1.0))
    case = plate_swimmer(cd=cd, panels=150, thickness=0.1, pitch=1.0, mass=0.05, spc=spc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinearRangeWarning)  # St 0.07 > 0.06
        own = linear_swim(case).speed
        biased = linear_swim(case, panel_drag=True).speed
    equilibrium = time_domain_equilibrium(case, biased, spc)
    assert equilibrium == pytest.approx(biased, rel=0.01)
    assert equilibrium == pytest.approx(own, rel=0.03)
