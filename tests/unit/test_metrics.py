"""Cycle averages and coefficients (flexfin.results.metrics) on signals whose means
and amplitudes are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexfin.foil.kinematics import PitchHeave, rigid_te_amplitude
from flexfin.results.metrics import coefficients, cycle_mean, periodic

SPC = 64  # samples per cycle


def _cycles(n_cycles: int, f: float = 2.0) -> np.ndarray:
    return np.arange(n_cycles * SPC) / (SPC * f)


def test_the_cycle_mean_of_a_harmonic_signal_is_exact():
    t = _cycles(3)
    w = 2 * math.pi * 2.0
    signal = 0.7 + 2.0 * np.sin(w * t) + 0.5 * np.cos(3 * w * t)
    assert cycle_mean(signal, SPC) == pytest.approx(0.7, abs=1e-13)
    assert cycle_mean(signal, SPC, cycle=0) == pytest.approx(0.7, abs=1e-13)


def test_coefficients_follow_their_definitions():
    rho, U, c, f = 1000.0, 0.1, 0.1, 2.0
    t = _cycles(2, f)
    w = 2 * math.pi * f
    te_amp = 0.01  # half of the peak-to-peak excursion
    thrust = 0.3 + np.sin(2 * w * t)
    power = 1.2 + np.cos(2 * w * t)
    m = coefficients(thrust=thrust, power=power, power_fluid=power, power_actuator=1.5 * power,
                     power_damping=0.2 * power, te_y=te_amp * np.cos(w * t),
                     steps_per_cycle=SPC, density=rho, speed=U, chord=c, frequency=f,
                     rigid_amplitude=0.04)
    q = 0.5 * rho * U**2 * c
    A = 2 * te_amp
    assert m["Ct"] == pytest.approx(0.3 / q)
    assert m["Cp"] == pytest.approx(1.2 / (q * U))
    assert m["eta"] == pytest.approx(0.3 / (1.2 / U))
    assert m["eta_actuator"] == pytest.approx(m["eta"] / 1.5)
    assert m["Cp_damping"] == pytest.approx(0.2 * m["Cp"])
    assert m["A"] == pytest.approx(A)
    assert m["A_star"] == pytest.approx(A / 0.04)
    assert m["St"] == pytest.approx(f * A / U)
    assert m["Ct_prime"] == pytest.approx(0.3 / (0.5 * rho * A**2 * f**2 * c))
    assert m["Cp_prime"] == pytest.approx(1.2 / (0.5 * rho * U * A**2 * f**2 * c))


def test_a_vanishing_power_gives_nan_efficiency_not_an_error():
    t = _cycles(1)
    zero = np.zeros_like(t)
    m = coefficients(thrust=zero + 1.0, power=zero, power_fluid=zero, power_actuator=zero,
                     power_damping=zero, te_y=zero, steps_per_cycle=SPC, density=1.0,
                     speed=1.0, chord=1.0, frequency=1.0, rigid_amplitude=1.0)
    assert math.isnan(m["eta"]) and math.isnan(m["eta_actuator"])
    assert math.isnan(m["Ct_prime"])  # A = 0


@pytest.mark.parametrize("theta_deg", [1.0, 5.0, 20.0])
def test_the_rigid_te_amplitude_of_pitch_about_the_le_is_2c_sin_theta0(theta_deg):
    motion = PitchHeave(frequency=1.0, pitch_amplitude=math.radians(theta_deg))
    assert rigid_te_amplitude(motion, 0.1) == pytest.approx(
        2 * 0.1 * math.sin(math.radians(theta_deg)), rel=1e-5)


def test_the_rigid_te_amplitude_follows_the_pose_with_heave_and_a_pivot():
    """Pitch about a pivot behind the LE plus heave out of phase: the
    vectorized TE height equals the pose's LE height + c sin(theta) sampled
    at the same instants (and heave alone gives 2 h0)."""
    motion = PitchHeave(frequency=1.3, pitch_amplitude=0.3, heave_amplitude=0.02,
                        heave_phase=1.2, pivot=0.03)
    t = np.arange(2048) / (2048 * motion.frequency)
    y = [motion.pose(ti).le[1] + 0.1 * math.sin(motion.pose(ti).angle) for ti in t]
    assert rigid_te_amplitude(motion, 0.1) == pytest.approx(max(y) - min(y), rel=1e-12)
    heave = PitchHeave(frequency=0.7, pitch_amplitude=0.0, heave_amplitude=0.05)
    assert rigid_te_amplitude(heave, 0.1) == pytest.approx(0.1, rel=1e-6)


def test_periodicity_needs_two_cycles_whose_means_agree():
    t = _cycles(3)
    steady = {"thrust": 1.0 + np.sin(2 * math.pi * 2.0 * t)}
    assert periodic(steady, SPC, 0.005)
    assert not periodic({"thrust": steady["thrust"][:SPC + 5]}, SPC, 0.005)
    drifting = {"thrust": steady["thrust"] + 0.01 * np.arange(t.size) / SPC}
    assert not periodic(drifting, SPC, 0.005)


def _with_cycle_means(means):
    """A series whose full cycles have the given means (an oscillation on top)."""
    t = _cycles(len(means))
    return np.repeat(np.asarray(means, float), SPC) + np.sin(2 * math.pi * 2.0 * t)


def test_one_small_change_after_a_large_one_is_not_periodic():
    # The lambda = 0 run at Pi_k = 0.22: Ct 3.02, 3.16, 3.18 in cycles 3-5,
    # then drifting on to 4.05 by cycle 20.  The last change (0.5 %) alone
    # would pass; the one before it (4.6 %) does not.
    assert not periodic({"thrust": _with_cycle_means([3.02, 3.1625, 3.1777])}, SPC, 0.005)
    assert periodic({"thrust": _with_cycle_means([3.175, 3.1765, 3.1777])}, SPC, 0.005)


def test_a_slow_geometric_approach_is_not_periodic_until_what_is_left_is_small():
    # Means 1 - a r^k with r = 0.9: each change 0.4 % of the mean, yet
    # 3.6 % still to come (d r / (1 - r) = 9 d).
    a, r = 0.04, 0.9
    slow = [1.0 - a * r**k for k in (0, 1, 2)]
    assert abs(slow[2] - slow[1]) < 0.005 * slow[2]
    assert not periodic({"thrust": _with_cycle_means(slow)}, SPC, 0.005)
    fast = [1.0 - a * 0.2**k for k in (2, 3, 4)]  # r = 0.2: 0.007 % left
    assert periodic({"thrust": _with_cycle_means(fast)}, SPC, 0.005)


def test_a_thrust_through_zero_is_judged_against_the_power():
    t = _cycles(3)
    thrust = 1e-6 * np.arange(t.size) / SPC      # tiny drift of a vanishing mean
    power = 1.0 + 0.0 * t
    assert periodic({"thrust": thrust, "power": power}, SPC, 0.005)


def test_a_growing_amplitude_is_not_periodic_though_the_means_are():
    """The trailing edge's peak-to-peak A_1, A_2, A_3 = 0.10, 0.11, 0.12 c:
    Ct and Cp settled, yet the run is not periodic."""
    t = _cycles(3)
    coefficients = {"Ct": 1.0 + np.sin(2 * math.pi * 2.0 * t), "Cp": 4.0 + 0.0 * t}
    growing = 0.05 * (1.0 + 0.1 * np.floor(t * 2.0)) * np.sin(2 * math.pi * 2.0 * t)
    assert periodic(coefficients, SPC, 0.005)
    assert not periodic(coefficients, SPC, 0.005, amplitude=growing)
    steady = 0.05 * np.sin(2 * math.pi * 2.0 * t)
    assert periodic(coefficients, SPC, 0.005, amplitude=steady)
    assert periodic(coefficients, SPC, 0.005, amplitude=0.0 * t)  # a TE at rest
