"""The free wake's bookkeeping (flexfin.fluid.wake): shedding, the Kutta panel,
and Kelvin's theorem for the vortices the panels stand for."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.fluid.wake import Wake


def _shed(strengths, dt=0.01, speed=1.0) -> Wake:
    """A wake that has shed one panel per strength, convected at ``speed``."""
    te = np.array([0.1, 0.0])
    wake = Wake.start(len(strengths) + 3, te + [speed * dt, 0.0], te)
    for mu in strengths:
        wake.attach(te, np.array([1.0, 0.0]))
        wake.set_kutta_strength(mu)
        m = wake.n_nodes
        wake.convect(np.tile([speed, 0.0], (m - 1, 1)), 0.3 * speed * dt, dt)
    wake.attach(te, np.array([1.0, 0.0]))
    return wake


def test_a_new_wake_is_one_kutta_panel_at_the_trailing_edge():
    te = np.array([0.1, 0.0])
    wake = Wake.start(10, np.array([0.11, 0.0]), te)
    q1, q2 = wake.kutta_panel()
    np.testing.assert_array_equal(q1[0], te)
    np.testing.assert_array_equal(q2[0], [0.11, 0.0])
    assert wake.free_panels()[2].size == 0


def test_shed_panels_keep_their_strength_and_move_with_the_flow():
    wake = _shed([1.0, -2.0, 0.5], dt=0.01)
    q1, q2, mu = wake.free_panels()
    np.testing.assert_array_equal(mu, [1.0, -2.0, 0.5])
    # Each node went downstream by U dt a step: the oldest is furthest.
    assert np.all(np.diff(wake.nodes[: wake.n_nodes, 0]) < 0)
    np.testing.assert_allclose(q2[:, 1], 0.0)


def test_the_kutta_panel_lies_along_the_bisector_with_its_length():
    wake = _shed([1.0], dt=0.01, speed=1.0)
    q1, q2 = wake.kutta_panel()
    np.testing.assert_allclose(q2[0] - q1[0], [0.3 * 0.01, 0.0])


def test_node_vortices_carry_no_net_circulation():
    wake = _shed([1.0, -2.0, 0.5, 3.0])
    wake.set_kutta_strength(-1.7)
    assert wake.node_vortices().sum() == pytest.approx(0.0, abs=1e-15)
    # The TE node's vortex (-mu_K) is the body's bound circulation; all
    # the rest, the shed circulation, balances it: +mu_K.
    assert wake.free_circulation() == pytest.approx(-1.7)


def test_the_free_vortices_leave_the_kutta_panel_out():
    wake = _shed([1.0, -2.0])
    wake.set_kutta_strength(5.0)
    positions, gamma = wake.free_node_vortices()
    assert positions.shape[0] == gamma.size == wake.n_nodes - 1
    assert gamma.sum() == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(gamma, [1.0, -3.0, 2.0])


def test_a_full_wake_says_so():
    wake = Wake.start(3, np.array([0.11, 0.0]), np.array([0.1, 0.0]))
    wake.convect(np.zeros((1, 2)), 0.001, 0.01)
    with pytest.raises(RuntimeError, match="capacity"):
        wake.convect(np.zeros((2, 2)), 0.001, 0.01)
