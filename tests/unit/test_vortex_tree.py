"""The tree sum of point vortices (kernels.vortex_velocity_tree) equals the
direct sum to rounding: stated bound 1e-12 of the largest induced speed, on
random clouds, on wavy sheets with targets inside the cores, and on a real
rolled-up wake of the paper's 5-degree pitching foil."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.fluid.wake import Wake
from flexfin.kernels import vortex_velocity_direct, vortex_velocity_sum, vortex_velocity_tree
from flexfin.simulation.loop import simulate

# Compiles FMM and tree-walk kernels that `flexfin warmup` leaves out. All
# such tests run in one xdist worker (--dist loadgroup): each kernel then
# compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-fmm")

BOUND = 1e-12


def _check(targets, positions, gamma, core):
    direct = vortex_velocity_direct(targets, positions, gamma, core)
    tree = vortex_velocity_tree(targets, positions, gamma, core)
    error = np.max(np.abs(tree - direct)) / np.max(np.abs(direct))
    assert error < BOUND, error
    return error


@pytest.mark.parametrize("n", [100, 1000, 3000])
def test_a_random_cloud(n):
    rng = np.random.default_rng(n)
    positions = rng.normal(size=(n, 2))
    gamma = rng.normal(size=n)
    targets = rng.normal(size=(500, 2)) * 2.0
    _check(targets, positions, gamma, 0.05)


@pytest.mark.parametrize("core", [0.0, 1e-3, 0.05, 0.5])
def test_a_wavy_sheet_at_its_own_nodes_and_inside_the_cores(core):
    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 10.0, 4000)
    positions = np.column_stack([x, 0.3 * np.sin(3 * x)])
    gamma = 0.01 * rng.normal(size=x.size)
    near = positions[::7] + 0.5 * core * rng.normal(size=positions[::7].shape)
    targets = np.concatenate([positions, near])
    if core == 0.0:
        targets = near + 1e-3  # off the vortices: a coreless vortex is singular there
    _check(targets, positions, gamma, core)


def test_a_rolled_up_wake_of_the_paper_kinematics():
    case = case_from_dict({"foil": {"panels": 60},
                           "solver": {"steps_per_cycle": 60, "max_cycles": 4, "min_cycles": 4}})
    ds = simulate(case, progress=False).dataset
    nodes = np.column_stack([ds["wake_x"].values, ds["wake_y"].values])
    wake = Wake(nodes=nodes, mu=np.append(ds["wake_mu"].values, 0.0), n_nodes=nodes.shape[0])
    gamma = wake.node_vortices()
    core = 0.05 * case.foil.chord
    _check(nodes, nodes, gamma, core)


def test_short_sums_stay_exact():
    """Below the FMM's switches (kernels/dispatch.py) the public sum is the
    direct one, bit for bit (the tree is an exact reference, never picked)."""
    rng = np.random.default_rng(3)
    small = rng.normal(size=(200, 2))
    g = rng.normal(size=200)
    assert np.array_equal(vortex_velocity_sum(small, small, g, 0.05),
                          vortex_velocity_direct(small, small, g, 0.05))


def _spiral_sheet(n, turns=3.0):
    """Nodes of a sheet rolled into a spiral, in shedding order (the way a
    wake's consecutive nodes wind back on themselves)."""
    s = np.linspace(0.0, 1.0, n)
    r = 0.02 + 0.08 * s
    phi = 2 * np.pi * turns * s
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def test_the_spatial_order_is_a_permutation_that_splits_at_medians():
    from flexfin.kernels.tree import _LEAF, _spatial_order

    nodes = _spiral_sheet(3000)
    # the leaf size passed as the kernels pass it (one compiled version)
    order = _spatial_order(nodes[:, 0].copy(), nodes[:, 1].copy(), np.int64(_LEAF))
    assert np.array_equal(np.sort(order), np.arange(nodes.shape[0]))
    # the first split: the wider side (x) at its median
    x = nodes[order, 0]
    assert np.max(x[:1500]) <= np.min(x[1500:])
    assert not np.array_equal(order, np.arange(nodes.shape[0]))
    short = nodes[:_LEAF]  # a single leaf is left as it is
    assert np.array_equal(_spatial_order(short[:, 0].copy(), short[:, 1].copy(),
                                         np.int64(_LEAF)), np.arange(_LEAF))


def test_the_wake_potential_of_a_rolled_up_sheet_equals_the_panel_by_panel_sum():
    """doublet_potential_tree regroups the panels in space: on a spiral sheet
    in shedding order it still equals the matrix-vector product to 1e-12 of
    the terms' sizes (targets on a body-like circle inside the spiral and
    on the sheet's own mid-points)."""
    from flexfin.kernels import doublet_potential_matrix, doublet_potential_tree

    nodes = _spiral_sheet(2500)
    q1, q2 = nodes[1:], nodes[:-1]
    mu = np.random.default_rng(9).normal(size=q1.shape[0])
    ang = np.linspace(0.0, 2 * np.pi, 300, endpoint=False)
    targets = np.concatenate([0.01 * np.column_stack([np.cos(ang), np.sin(ang)]),
                              0.5 * (q1[::5] + q2[::5]) + 1e-5])
    dm = doublet_potential_matrix(targets, q1, q2)
    scale = np.abs(dm * mu).sum(axis=1)
    error = np.abs(doublet_potential_tree(targets, q1, q2, mu) - dm @ mu) / scale
    assert np.max(error) < BOUND, np.max(error)


@pytest.mark.parametrize("n", [1, 2, 63, 64, 65, 130, 361, 363, 2000])
def test_the_self_sum_equals_the_direct_sum_at_every_block_edge(n):
    """vortex_self_velocity takes each pair once (blocks of 64, two parts
    of equal work from 363 vortices on): the direct sum with the vortices
    as their own targets to 1e-13 of the largest speed, cores overlapping."""
    from flexfin.kernels import vortex_self_velocity

    rng = np.random.default_rng(n)
    positions = rng.normal(size=(n, 2)) * 0.05
    gamma = rng.normal(size=n)
    direct = vortex_velocity_direct(positions, positions, gamma, 0.01)
    pairs = vortex_self_velocity(positions, gamma, 0.01)
    scale = max(np.max(np.abs(direct)), 1e-300)
    assert np.max(np.abs(pairs - direct)) <= 1e-13 * scale


def test_the_self_sum_of_a_rolled_up_wake_and_its_dispatch():
    from flexfin.kernels import dispatch, vortex_self_sum, vortices

    case = case_from_dict({"foil": {"panels": 60},
                           "solver": {"steps_per_cycle": 60, "max_cycles": 4, "min_cycles": 4}})
    ds = simulate(case, progress=False).dataset
    nodes = np.column_stack([ds["wake_x"].values, ds["wake_y"].values])
    wake = Wake(nodes=nodes, mu=np.append(ds["wake_mu"].values, 0.0), n_nodes=nodes.shape[0])
    gamma = wake.node_vortices()
    core = 0.05 * case.foil.chord
    direct = vortex_velocity_direct(nodes, nodes, gamma, core)
    error = np.max(np.abs(vortex_self_sum(nodes, gamma, core) - direct)) / np.max(np.abs(direct))
    assert error < 1e-13, error  # 240 nodes: below the FMM's switch, the pairs-once sum
    assert nodes.shape[0] < dispatch.SELF_FMM_NODES
    assert np.array_equal(vortex_self_sum(nodes, gamma, core),
                          vortices.vortex_self_velocity(nodes, gamma, core))
