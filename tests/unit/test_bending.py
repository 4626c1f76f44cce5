"""How a flexible foil bends (flexfin.structure.bending) and what a run stores of it:
deflection of the chord line, hinge curvature, bending energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.results.result import last_cycles
from flexfin.simulation.loop import simulate
from flexfin.structure import bending

# The hinged run (a module-scoped fixture) is made once: the module runs in one
# xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("bending-run")

TINY = {"steps_per_cycle": 20, "max_cycles": 8, "min_cycles": 2}


@pytest.fixture(scope="module")
def one_hinge_run():
    """A damped hinge at x/c = 0.6 that reaches its periodic state in a second."""
    case = case_from_dict({"foil": {"panels": 40}, "solver": TINY,
                           "hinge": [{"position": 0.6, "pi_k": 0.3, "damping": 1e-3}]})
    return case, simulate(case, progress=False)


def test_bending_energy_by_hand():
    # phi = (0.3 - 0.1, 0.2 - 0.3) = (0.2, -0.1): E = (2 * 0.04 + 5 * 0.01) / 2.
    theta = np.array([[0.1, 0.3, 0.2], [0.5, 0.5, 0.5]])
    energy = bending.bending_energy(theta, [2.0, 5.0])
    np.testing.assert_allclose(energy, [0.065, 0.0], rtol=0, atol=1e-15)
    assert bending.bending_energy(theta[:, :1], []).tolist() == [0.0, 0.0]


def test_a_run_stores_the_springs_energy(one_hinge_run):
    case, result = one_hinge_run
    ds = result.dataset
    k = case.hinge_stiffnesses[0]
    by_hand = 0.5 * k * ds["hinge_deflection"].values[:, 0] ** 2
    np.testing.assert_allclose(ds["bending_energy"].values, by_hand, rtol=1e-12, atol=0)
    assert ds["bending_energy"].attrs["units"] == "J/m"
    assert np.max(by_hand) > 0


def test_a_rigid_foil_does_not_bend():
    # Any chain whose elements share one angle, and a rigid run's one element.
    theta = np.full((3, 4), 0.3) + np.arange(3)[:, None]
    w = bending.deflection(theta, [0.0, 0.2, 0.5, 0.7, 1.0], 0.1, np.linspace(0, 1, 11))
    np.testing.assert_array_equal(w, 0.0)
    rigid = simulate(case_from_dict({"foil": {"panels": 40}, "solver": TINY}), progress=False)
    ds = rigid.dataset
    w = bending.deflection(ds["theta"].values, [0.0, 1.0], ds.attrs["chord"],
                           np.linspace(0, 1, 11))
    np.testing.assert_array_equal(w, 0.0)
    assert "deflection" not in ds  # nothing bends: nothing stored


def test_one_hinge_deflection_is_the_straight_line_geometry():
    lam, chord, theta0, phi = 0.6, 0.1, 0.2, -0.15
    x = np.linspace(0, 1, 41)
    w = bending.deflection([[theta0, theta0 + phi]], [0.0, lam, 1.0], chord, x)[0]
    expected = np.where(x > lam, (x - lam) * chord * math.sin(phi), 0.0)
    np.testing.assert_allclose(w, expected, rtol=0, atol=1e-15)


def test_two_elements_bent_twice_by_hand():
    # Joints at 0.2, 0.7 of a 1 m chord; elements at 0, 0.1, 0.3 rad.
    w = bending.deflection([[0.0, 0.1, 0.3]], [0.0, 0.2, 0.7, 1.0], 1.0, [0.2, 0.7, 1.0])[0]
    np.testing.assert_allclose(w, [0.0, 0.5 * math.sin(0.1),
                                   0.5 * math.sin(0.1) + 0.3 * math.sin(0.3)], rtol=1e-14)


def test_the_stored_tip_deflection_is_the_trailing_edges_distance_from_the_driven_line(
        one_hinge_run):
    # Independent: the TE of the body the flow solver saw, against the
    # driven element's line through the LE (pitch about the LE, no heave:
    # the LE stays at the origin).
    _, result = one_hinge_run
    ds = result.dataset
    th0 = ds["theta"].values[:, 0]
    normal_distance = -np.sin(th0) * ds["te_x"].values + np.cos(th0) * ds["te_y"].values
    w_te = ds["deflection"].sel(chord_x=1.0).values
    np.testing.assert_allclose(w_te, normal_distance, rtol=0, atol=1e-12)
    assert np.max(np.abs(w_te)) > 0.05 * ds.attrs["chord"]  # it does bend
    # Ahead of the hinge nothing moves relative to the driven line.
    assert np.all(ds["deflection"].sel(chord_x=slice(0, 0.6)).values == 0.0)
    assert ds["chord_x"].attrs["units"] == "1"


def test_curvature_is_the_hinge_angle_over_its_share(one_hinge_run):
    _, result = one_hinge_run
    ds = result.dataset
    share = 0.5 * (1.0 - 0.6) * ds.attrs["chord"]  # a root hinge: half its element
    np.testing.assert_allclose(ds["curvature"].values[:, 0],
                               ds["hinge_deflection"].values[:, 0] / share, rtol=1e-12)
    assert ds["curvature"].attrs["units"] == "1/m"


def test_the_bending_energy_does_not_drift_over_a_periodic_cycle(one_hinge_run):
    _, result = one_hinge_run
    assert result.info["periodic"] is True
    ds = result.dataset
    window = last_cycles(ds)
    energy, time = ds["bending_energy"].values, ds["time"].values
    rate = np.gradient(energy, time)[window]
    # Mean of dE/dt over a cycle: 0 in the periodic state, against its
    # typical size (the springs exchange ~0.2 W/m with the flow here).
    assert abs(np.mean(rate)) < 0.01 * np.mean(np.abs(rate))
