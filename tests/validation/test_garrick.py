"""The rigid foil against Garrick/Theodorsen small-amplitude theory.

Linear theory is the limit of small amplitude and vanishing thickness, so
the comparisons use a thin teardrop (t/c = 0.02) and amplitudes that keep the
output Strouhal number near St = f A / U = 0.02 (heave h0/c = 0.01/k, pitch
theta0 = asin(0.01/k), k = f c / U): larger amplitudes at high frequency
depart from linear theory through the wake's own nonlinearity (measured in
docs/validation.md). Pure pitch about the LE is compared from k = 0.5 up:
at k = 0.25 the linear thrust is within 1% of Cp from its sign change
(k = 0.20), so a relative thrust error there says nothing.
"""

import math

import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate
from flexfin.theory import garrick

CHORD, SPEED = 0.1, 0.1
ST = 0.02


def compare(kind, k, panels, steps, thickness=0.02, cycles=4, scale=1.0, wake="free"):
    f = k * SPEED / CHORD
    half = scale * ST / (2.0 * k)  # A/2 over c
    if kind == "heave":
        motion = {"frequency": f, "pitch_amplitude_deg": 0.0, "heave_amplitude": half * CHORD}
        theory = garrick(chord=CHORD, speed=SPEED, frequency=f, pitch_amplitude=0.0,
                         heave_amplitude=half * CHORD)
    else:
        theta0 = math.asin(half)
        motion = {"frequency": f, "pitch_amplitude_deg": math.degrees(theta0)}
        theory = garrick(chord=CHORD, speed=SPEED, frequency=f, pitch_amplitude=theta0)
    case = case_from_dict({"foil": {"panels": panels, "thickness": thickness}, "motion": motion,
                           "solver": {"steps_per_cycle": steps, "max_cycles": cycles,
                                      "min_cycles": cycles, "wake": wake}})
    m = simulate(case, progress=False).metrics
    return m["Ct"] / theory.Ct - 1.0, m["Cp"] / theory.Cp - 1.0


# Compiles FMM kernels that `flexfin warmup` leaves out: in the one xdist
# worker of all such tests (--dist loadgroup), so that each compiles once.
@pytest.mark.xdist_group("numba-fmm")
def test_heave_matches_garrick_at_moderate_resolution():
    """Fast check: k = 1, 300 panels, 200 steps per cycle (measured: Ct -4%,
    Cp +3%; both within the issue's 5%)."""
    ct_err, cp_err = compare("heave", 1.0, panels=300, steps=200)
    assert abs(ct_err) < 0.05
    assert abs(cp_err) < 0.05


# Compiles FMM kernels that `flexfin warmup` leaves out: in the one xdist
# worker of all such tests (--dist loadgroup), so that each compiles once.
@pytest.mark.xdist_group("numba-fmm")
def test_a_prescribed_wake_matches_garrick_like_the_free_wake():
    """At small amplitude the wake's roll-up is a second-order effect, so
    the prescribed wake (shed vortices drift at U) must meet Garrick as the
    free wake does: heave at k = 1, within 5 %, and within 1 % of the free
    wake's answer (measured: Ct -3.7 % / -4.1 %, Cp +3.4 % / +3.3 %,
    prescribed / free)."""
    free = compare("heave", 1.0, panels=300, steps=200)
    prescribed = compare("heave", 1.0, panels=300, steps=200, wake="prescribed")
    for err_free, err_prescribed in zip(free, prescribed):
        assert abs(err_prescribed) < 0.05
        assert abs(err_prescribed - err_free) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("kind,k", [("heave", 0.25), ("heave", 0.5), ("heave", 1.0),
                                    ("heave", 2.0), ("heave", 3.0), ("pitch", 0.5),
                                    ("pitch", 1.0), ("pitch", 2.0), ("pitch", 3.0)])
def test_garrick_across_frequencies(kind, k):
    ct_err, cp_err = compare(kind, k, panels=600, steps=200 if k < 1 else 300)
    assert abs(ct_err) < 0.05
    assert abs(cp_err) < 0.05


@pytest.mark.slow
def test_error_shrinks_with_amplitude():
    """Pitch at k = 3: the power error falls as the amplitude goes to zero
    (nonlinear wake effects), halving at least from St = 0.1 to 0.02."""
    big = compare("pitch", 3.0, panels=600, steps=300, scale=5.0)[1]
    small = compare("pitch", 3.0, panels=600, steps=300)[1]
    assert abs(small) < 0.5 * abs(big)
