"""The k-d orders a wake keeps of its free nodes and panels
(wake.Wake.free_node_order, free_panel_order): one order for all the sums
of a step; the sums in it, in an order made before the nodes moved, or in
any order stay within the FMM's bound."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin import kernels
from flexfin.fluid.wake import Wake

# Compiles FMM and tree-walk kernels that `flexfin warmup` leaves out. All
# such tests run in one xdist worker (--dist loadgroup): each kernel then
# compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-fmm")


def _grown_wake(steps, seed=0):
    """A wake shed for ``steps`` steps with a wavy drift (no solver)."""
    rng = np.random.default_rng(seed)
    w = Wake.start(steps + 3, np.array([0.101, 0.0]), np.array([0.1, 0.0]))
    for n in range(steps):
        te = np.array([0.1, 0.01 * np.sin(0.3 * n)])
        w.attach(te, np.array([1.0, 0.0]))
        w.set_kutta_strength(0.01 * rng.normal())
        m = w.n_nodes
        vel = np.column_stack([np.ones(m - 1), 0.05 * np.sin(30.0 * w.nodes[: m - 1, 0])])
        w.free_node_order()  # a step's sums ask for the order before the roll-up
        w.convect(vel, 1e-3, 1e-3)
    return w


def test_one_order_a_step_made_afresh_once_the_wake_grows():
    w = _grown_wake(40)
    nodes = w.free_node_order()
    panels = w.free_panel_order()
    assert w.free_node_order() is nodes  # the step's sums share one array
    assert w.free_panel_order() is panels
    m = w.n_nodes
    assert np.array_equal(nodes, kernels.kd_order(w.nodes[: m - 1]))
    mid = 0.5 * (w.nodes[1:m - 1] + w.nodes[:m - 2])
    assert np.array_equal(panels, kernels.kd_order(mid))
    w.convect(np.full((m - 1, 2), 0.01), 1e-3, 1e-3)
    assert np.array_equal(w.free_node_order(), kernels.kd_order(w.nodes[:m]))
    assert w.free_panel_order().size == m - 1


@pytest.mark.parametrize("scramble", [False, True])
def test_sums_in_a_kept_or_a_scrambled_order_stay_within_the_bound(scramble):
    """A stale order (kept while the nodes moved) or even a random one
    only makes the clusters wider: the FMM's bound holds."""
    w = _grown_wake(2000, seed=3)
    m = w.n_nodes
    order = w.free_node_order()
    panel_order = w.free_panel_order()
    # the nodes move on after the orders were made
    w.nodes[: m - 1] += 0.002 * np.sin(40.0 * w.nodes[: m - 1, ::-1])
    if scramble:
        order = np.random.default_rng(1).permutation(m - 1)
        panel_order = np.random.default_rng(2).permutation(m - 2)
    nodes = w.nodes[: m - 1]
    gamma = w.node_vortices()[: m - 1]
    core = 5e-4
    tol = 1e-8
    exact = kernels.vortex_self_velocity(nodes, gamma, core)
    fast = kernels.vortex_self_fmm_in_order(nodes, gamma, core, tol, order)
    r = np.hypot(nodes[:, None, 0] - nodes[None, :, 0], nodes[:, None, 1] - nodes[None, :, 1])
    with np.errstate(divide="ignore"):
        scale = np.where(r > 0, np.abs(gamma)[None, :] / (2 * np.pi * r), 0.0).sum(axis=1)
    diff = np.hypot(*(fast - exact).T)
    assert np.all(diff <= 2 * tol * scale + 1e-13 * (scale + np.max(np.abs(exact))))
    assert 0.0 < np.max(diff)  # an approximation, not the direct sum
    # the potential of the free panels
    q1, q2, mu = w.free_panels()
    body = np.column_stack([np.linspace(0.0, 0.1, 300), 0.004 * np.sin(np.linspace(0, 6, 300))])
    exact = kernels.doublet_potential_tree(body, q1, q2, mu)
    fast = kernels.doublet_potential_fmm_in_order(body, q1, q2, mu, tol, panel_order)
    length = np.hypot(*(q2 - q1).T)
    rp = np.minimum(np.hypot(body[:, None, 0] - q1[None, :, 0], body[:, None, 1] - q1[None, :, 1]),
                    np.hypot(body[:, None, 0] - q2[None, :, 0], body[:, None, 1] - q2[None, :, 1]))
    pscale = (np.abs(mu * length)[None, :] / (2 * np.pi * rp)).sum(axis=1)
    limit = 2 * tol * pscale + 1e-13 * (pscale + np.max(np.abs(exact)))
    assert np.all(np.abs(fast - exact) <= limit)


def test_the_sums_in_the_kd_order_equal_the_self_ordering_calls():
    w = _grown_wake(600, seed=5)
    m = w.n_nodes
    nodes, gamma = w.nodes[: m - 1], w.node_vortices()[: m - 1]
    order = kernels.kd_order(nodes)
    assert np.array_equal(kernels.vortex_self_fmm_in_order(nodes, gamma, 1e-3, 1e-8, order),
                          kernels.vortex_self_fmm(nodes, gamma, 1e-3, 1e-8))
    targets = nodes[::7] + 1e-4
    fast = kernels.vortex_velocity_fmm_in_order(targets, nodes, gamma, 0.0, 1e-8, order)
    assert np.array_equal(fast, kernels.vortex_velocity_fmm(targets, nodes, gamma, 0.0, 1e-8))


def _orders_made(monkeypatch, fmm_from_start: bool) -> int:
    """How many k-d orders a short rigid run makes, with the dispatch
    switches as shipped or moved so that every sum takes the FMM."""
    import flexfin.fluid.wake as wake_module
    from flexfin.case import load_case
    from flexfin.kernels import dispatch
    from flexfin.simulation.loop import simulate

    if fmm_from_start:
        for name in ("SELF_FMM_NODES", "VORTEX_FMM_PAIRS", "DOUBLET_FMM_PAIRS"):
            monkeypatch.setattr(dispatch, name, 1)
    made = []
    kept = wake_module._kept_order

    def counting(kept_before, count, points):
        new = kept(kept_before, count, points)
        if new is not kept_before:
            made.append(count)
        return new

    monkeypatch.setattr(wake_module, "_kept_order", counting)
    case = load_case("examples/baseline.toml").with_updates(
        {"foil.panels": 40, "solver.steps_per_cycle": 20, "solver.max_cycles": 1,
         "solver.min_cycles": 1})
    simulate(case, progress=False)
    return len(made)


def test_a_run_whose_sums_stay_exact_makes_no_order(monkeypatch):
    """The orders are for the FMM only: made lazily, at the first sum of a
    step that takes it; a small run's exact sums make none, and a run whose
    sums all take the FMM makes a node and a panel order at most steps."""
    assert _orders_made(monkeypatch, fmm_from_start=False) == 0
    assert _orders_made(monkeypatch, fmm_from_start=True) >= 2 * 15
