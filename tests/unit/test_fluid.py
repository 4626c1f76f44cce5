"""One fluid solve (flexfin.fluid.panel_method): surface differentiation, the time
derivative of the potential, and the steady flow about a symmetric foil."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.fluid.panel_method import PanelMethod
from flexfin.fluid.surface_flow import PotentialHistory, surface_derivative
from flexfin.fluid.wake import Wake
from flexfin.foil.body import body_state, make_layout
from flexfin.foil.geometry import build_foil


def test_the_surface_derivative_is_second_order_on_a_nonuniform_loop():
    def error(n):
        rng = np.random.default_rng(0)
        length = (1.0 + 0.5 * rng.random(n)) / n  # +-25 % jitter in panel length
        s = np.concatenate([[0.0], np.cumsum(0.5 * (length[:-1] + length[1:]))])
        return np.max(np.abs(surface_derivative(np.sin(3 * s), length) - 3 * np.cos(3 * s)))

    order = np.log2(error(200) / error(400))
    assert order == pytest.approx(2.0, abs=0.3)


def test_the_potential_rate_is_exact_for_a_quadratic_in_time():
    dt = 0.1
    history = PotentialHistory(dt)
    mu = lambda t: np.array([t**2, 3.0 - t])  # noqa: E731
    assert np.all(history.rate(mu(0.0)) == 0.0)  # nothing known yet
    history.push(mu(0.0))
    np.testing.assert_allclose(history.rate(mu(dt)), [dt, -1.0])  # first order
    history.push(mu(dt))
    np.testing.assert_allclose(history.rate(mu(2 * dt)), [4 * dt, -1.0], atol=1e-12)


@pytest.fixture(scope="module")
def steady():
    """A symmetric foil at rest at zero incidence in a stream of 1 m/s."""
    geometry = build_foil(1.0, "naca0012", 0.12, 200)
    body = body_state(make_layout(geometry, 0.01), np.zeros(2), np.zeros(2),
                      np.zeros(1), np.zeros(1))
    te = body.nodes[0]
    wake = Wake.start(4, te + np.array([1e-3, 0.0]), te)
    solver = PanelMethod(geometry, density=1.0, speed=1.0)
    history = PotentialHistory(1e-3)
    sol = solver.solve(body, wake, solver.wake_potential(body.colloc, wake), history)
    history.push(sol.mu)
    sol = solver.solve(body, wake, solver.wake_potential(body.colloc, wake), history)
    return body, sol


def test_a_symmetric_foil_at_zero_incidence_carries_no_circulation_or_lift(steady):
    body, sol = steady
    assert abs(sol.mu_kutta) < 1e-10
    assert abs(sol.force[1]) < 1e-10


def test_the_steady_flow_is_tangent_to_the_surface_and_nearly_drag_free(steady):
    body, sol = steady
    normal_flow = np.einsum("ij,ij->i", sol.velocity, body.normal)
    np.testing.assert_allclose(normal_flow, 0.0, atol=1e-12)
    # d'Alembert: the discretization's drag is a small fraction of q c t.
    assert abs(sol.force[0]) < 2e-3 * 0.5 * 0.12
    # Stagnation at the nose: the pressure there is close to q = 0.5.
    assert np.max(sol.pressure) == pytest.approx(0.5, rel=0.02)
