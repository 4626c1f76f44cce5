"""The bent foil's influence blocks are reused while the chain's shape
stays within ``PanelMethod.reuse_angle`` of the shape they were computed
at (fluid.REUSE_ANGLE, 1e-6 rad: a time step's coupling iterates), and
recomputed exactly beyond it; a whole run with the reuse matches one
without it to 1e-6 relative in Ct, Cp and eta (measured ~1e-8, the
coupling tolerance's own noise), while reusing across steps does not."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexfin import kernels
from flexfin.case import load_case
from flexfin.fluid.panel_method import REUSE_ANGLE, PanelMethod
from flexfin.foil.body import body_state, make_layout
from flexfin.foil.geometry import build_foil
from flexfin.simulation.loop import Simulation

# The exact run (a module-scoped fixture) is made once: the module runs in one
# xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("influence-reuse")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
RESULTS = 1e-6  # relative, Ct, Cp, eta


def _solver_and_layout(panels=120):
    geometry = build_foil(0.1, "teardrop", 0.1, panels, (0.6,))
    return PanelMethod(geometry, density=1000.0, speed=0.1), make_layout(geometry, 0.01)


def _body(layout, front, rear, le=(0.0, 0.0)):
    return body_state(layout, np.asarray(le, float), np.zeros(2), np.array([front, rear]),
                      np.zeros(2))


def test_blocks_are_kept_within_the_reuse_angle_and_exact_beyond_it():
    solver, layout = _solver_and_layout()
    bent = math.radians(3.0)
    d0, s0, _ = solver.body_influence(_body(layout, 0.0, bent))
    kept_d, kept_s = d0.copy(), s0.copy()
    # a coupling iterate's wiggle: the same arrays, untouched
    d1, s1, _ = solver.body_influence(_body(layout, 0.0, bent + 0.5 * REUSE_ANGLE))
    assert np.array_equal(d1, kept_d) and np.array_equal(s1, kept_s)
    # the whole foil moved rigidly (turned and carried): still the same shape
    d2, _, _ = solver.body_influence(_body(layout, 0.2, 0.2 + bent, le=(0.03, -0.01)))
    assert np.array_equal(d2, kept_d)
    # beyond the reuse angle: every entry as a fresh computation at that pose
    body = _body(layout, 0.0, bent + 3.0 * REUSE_ANGLE)
    d3, s3, _ = solver.body_influence(body)
    fresh_d, fresh_s = kernels.panel_potential_matrices(body.colloc, body.nodes[:-1],
                                                        body.nodes[1:])
    assert not np.array_equal(d3, kept_d)
    assert np.max(np.abs(d3 - fresh_d)) < 1e-13
    assert np.max(np.abs(s3 - fresh_s)) < 1e-13 * np.max(np.abs(fresh_s))


def _metrics(reuse_angle, coupling="iqn"):
    case = load_case(EXAMPLES / "one_hinge.toml").with_updates(
        {"hinge[0].position": 0.8, "solver.max_cycles": 2, "solver.min_cycles": 2,
         "solver.coupling": coupling})
    sim = Simulation(case)
    sim.fluid.reuse_angle = reuse_angle
    result = sim.run(progress=False)
    return np.array([result.metrics[k] for k in ("Ct", "Cp", "eta")])


@pytest.fixture(scope="module")
def exact_metrics():
    return _metrics(0.0)


@pytest.mark.parametrize("coupling", ["iqn", "aitken"])
def test_a_run_reusing_the_blocks_within_a_step_matches_the_exact_one(coupling, exact_metrics):
    exact = exact_metrics if coupling == "iqn" else _metrics(0.0, coupling)
    reused = _metrics(REUSE_ANGLE, coupling)
    assert np.all(np.abs(reused / exact - 1.0) < RESULTS)


def test_reusing_the_blocks_across_steps_would_be_seen(exact_metrics):
    """The comparison above can fail: blocks kept over several steps (the
    hinge turns by ~1e-2 rad a step here) move the results past the bound."""
    stale = _metrics(0.05)
    assert np.max(np.abs(stale / exact_metrics - 1.0)) > 10 * RESULTS


def test_near_wake_panels_are_those_with_an_end_within_reach():
    """fluid._near_panels (kernels.panels_near_points) against all (end,
    point) distances."""
    from flexfin.fluid.near_wake import _near_panels

    rng = np.random.default_rng(5)
    points = np.column_stack([np.linspace(0.0, 0.1, 300), 0.005 * rng.normal(size=300)])
    ends = np.column_stack([rng.uniform(-0.02, 0.3, 801), rng.normal(scale=0.02, size=801)])
    q1, q2 = ends[:-1], ends[1:]
    reach = 0.005
    got = _near_panels(points, q1, q2, reach)

    def close(e):
        return np.min(np.hypot(*(e[:, None, :] - points[None, :, :]).T), axis=0) < reach
    expected = close(q1) | close(q2)
    assert 20 < expected.sum() < 780  # some panels near, most far
    np.testing.assert_array_equal(got, expected)
    assert not _near_panels(points, q1[:0], q2[:0], reach).any()


def test_a_steps_first_solve_starts_from_the_potentials_extrapolated_in_time():
    """PotentialHistory.extrapolated: exact for a quadratic history once three
    steps exist (then linear, then constant); d mu/dt still from two."""
    from flexfin.fluid.surface_flow import PotentialHistory

    dt = 0.01
    history = PotentialHistory(dt)
    assert history.extrapolated() is None

    def mu(t):
        return np.array([1.0 + 2.0 * t - 30.0 * t * t, -0.5 * t * t])

    history.push(mu(0.0))
    np.testing.assert_array_equal(history.extrapolated(), mu(0.0))
    history.push(mu(dt))
    np.testing.assert_allclose(history.extrapolated(), 2 * mu(dt) - mu(0.0), rtol=0, atol=1e-15)
    history.push(mu(2 * dt))
    np.testing.assert_allclose(history.extrapolated(), mu(3 * dt), rtol=0, atol=1e-14)
    assert history.steps == 3
    # second-order backward difference of the last two (exact for a quadratic)
    np.testing.assert_allclose(history.rate(mu(3 * dt)), [2.0 - 60.0 * 3 * dt, -3 * dt],
                               rtol=1e-12)
