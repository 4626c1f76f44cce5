"""Analytic kinematics of the driven element."""

import math

import numpy as np
import pytest

from flexfin.foil.kinematics import PitchHeave


@pytest.fixture
def motion():
    return PitchHeave(frequency=2.0, pitch_amplitude=math.radians(7), heave_amplitude=0.01,
                      heave_phase=math.radians(60), pivot=0.03)


def test_pivot_stays_on_its_heave_line(motion):
    for t in np.linspace(0, 0.5, 7):
        p = motion.pose(t)
        pivot = p.le + 0.03 * np.array([math.cos(p.angle), math.sin(p.angle)])
        assert pivot[0] == pytest.approx(0.03)
        assert pivot[1] == pytest.approx(0.01 * math.sin(2 * math.pi * 2 * t + math.radians(60)))


def test_velocity_and_acceleration_are_derivatives(motion):
    h = 1e-6
    for t in (0.0, 0.13, 0.31):
        a, b, c = motion.pose(t - h), motion.pose(t), motion.pose(t + h)
        assert np.allclose((c.le - a.le) / (2 * h), b.le_vel, atol=1e-7)
        assert np.allclose((c.le_vel - a.le_vel) / (2 * h), b.le_acc, atol=1e-6)
        assert (c.angle - a.angle) / (2 * h) == pytest.approx(b.rate, rel=1e-7, abs=1e-9)
        assert (c.rate - a.rate) / (2 * h) == pytest.approx(b.accel, rel=1e-6, abs=1e-7)


def test_driven_arrays_match_pose(motion):
    t = np.linspace(0, 1, 11)
    th, thd, thdd, acc = motion.driven_arrays(t)
    for i, ti in enumerate(t):
        p = motion.pose(ti)
        assert th[i] == pytest.approx(p.angle) and thd[i] == pytest.approx(p.rate)
        assert thdd[i] == pytest.approx(p.accel)
        assert np.allclose(acc[i], p.le_acc)
