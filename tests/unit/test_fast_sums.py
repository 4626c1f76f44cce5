"""The fast multipole sums (kernels/fmm.py, fmm_self.py) against the exact sums.

Stated bound (fmm_expansions module docstring): at every target

    |F_fmm(z) - F_exact(z)| <= 2 tol sum_j |c_j| w_j / |z - z_j|   (+ rounding),

w_j = 1 for point vortices, the panel length for panels.  Each test asserts
that bound target by target (with 1e-13 of the terms' size for rounding),
and the issue's measure, the largest difference relative to the largest
value, under tol; on random clouds, on wavy sheets with targets inside the
Rankine cores, on a spiral sheet with targets on its panels, and on a real
rolled-up wake of the 5-degree pitching foil."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin import kernels
from flexfin.case import case_from_dict
from flexfin.kernels import dispatch, tree
from flexfin.kernels.fmm_expansions import (
    _FMM_LEAF,
    _P_MAX,
    FMM_TOL,
    _m2l,
    _m2l_matrix,
    _shift_local,
)
from flexfin.simulation.loop import simulate

# Compiles FMM and tree-walk kernels that `flexfin warmup` leaves out. All
# such tests run in one xdist worker (--dist loadgroup): each kernel then
# compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-fmm")

TWO_PI = 2.0 * np.pi
ROUNDING = 1e-13


def _vortex_scale(targets, positions, gamma):
    """sum_j |Gamma_j| / (2 pi |z - z_j|) at each target (a vortex on the
    target itself left out: it induces nothing there)."""
    r = np.hypot(targets[:, None, 0] - positions[None, :, 0],
                 targets[:, None, 1] - positions[None, :, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(r > 0.0, np.abs(gamma)[None, :] / (TWO_PI * r), 0.0)
    return terms.sum(axis=1)


def _panel_scale(targets, q1, q2, strength):
    """sum_j |s_j| l_j / (2 pi |z - z_j|), z_j the panel's nearer end
    (|z - z_j| >= the distance to any point of the panel's disc, up to l_j)."""
    length = np.hypot(*(q2 - q1).T)
    r = np.minimum(np.hypot(targets[:, None, 0] - q1[None, :, 0], targets[:, None, 1] - q1[None, :, 1]),
                   np.hypot(targets[:, None, 0] - q2[None, :, 0], targets[:, None, 1] - q2[None, :, 1]))
    return (np.abs(strength * length)[None, :] / (TWO_PI * np.maximum(r, 1e-300))).sum(axis=1)


def _assert_within_bound(fast, exact, scale, tol):
    """The stated bound at every target, and the issue's relative measure."""
    diff = np.abs(fast - exact) if fast.ndim == 1 else np.hypot(*(fast - exact).T)
    limit = 2.0 * tol * scale + ROUNDING * (scale + np.max(np.abs(exact)))
    assert np.all(diff <= limit), np.max(diff / limit)
    relative = np.max(diff) / np.max(np.abs(exact))
    assert relative <= tol, relative
    return relative


def _wavy_sheet(n, seed=7):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 10.0, n)
    return np.column_stack([x, 0.3 * np.sin(3 * x)]), 0.01 * rng.normal(size=n)


@pytest.mark.parametrize("tol", [1e-4, 1e-6, 1e-10])
def test_a_random_cloud_on_separate_targets(tol):
    rng = np.random.default_rng(1)
    positions = rng.normal(size=(1500, 2))
    gamma = rng.normal(size=1500)
    targets = rng.normal(size=(400, 2)) * 2.0
    exact = kernels.vortex_velocity_direct(targets, positions, gamma, 0.05)
    fast = kernels.vortex_velocity_fmm(targets, positions, gamma, 0.05, tol)
    _assert_within_bound(fast, exact, _vortex_scale(targets, positions, gamma), tol)


@pytest.mark.parametrize("core", [0.0, 1e-3, 0.05, 0.5])
def test_a_wavy_sheet_on_itself_and_at_targets_inside_the_cores(core):
    positions, gamma = _wavy_sheet(2000)
    tol = 1e-6
    if core > 0.0:  # the roll-up: the nodes on themselves, each pair once
        exact = kernels.vortex_self_velocity(positions, gamma, core)
        fast = kernels.vortex_self_fmm(positions, gamma, core, tol)
        _assert_within_bound(fast, exact, _vortex_scale(positions, positions, gamma), tol)
    rng = np.random.default_rng(3)
    near = positions[::5] + 0.5 * max(core, 1e-3) * rng.normal(size=positions[::5].shape)
    exact = kernels.vortex_velocity_direct(near, positions, gamma, core)
    fast = kernels.vortex_velocity_fmm(near, positions, gamma, core, tol)
    _assert_within_bound(fast, exact, _vortex_scale(near, positions, gamma), tol)


def test_the_fmm_approximates_and_its_error_follows_the_tolerance():
    """Not the direct sum in disguise: a loose tolerance leaves a visible
    error, a tight one a smaller, both within their bounds."""
    positions, gamma = _wavy_sheet(2000, seed=11)
    exact = kernels.vortex_self_velocity(positions, gamma, 0.01)
    scale = _vortex_scale(positions, positions, gamma)
    loose = _assert_within_bound(kernels.vortex_self_fmm(positions, gamma, 0.01, 1e-3),
                                 exact, scale, 1e-3)
    tight = _assert_within_bound(kernels.vortex_self_fmm(positions, gamma, 0.01, 1e-9),
                                 exact, scale, 1e-9)
    assert loose > 1e-9
    assert tight < 1e-3 * loose


def _spiral_sheet(n, turns=3.0):
    s = np.linspace(0.0, 1.0, n)
    r = 0.02 + 0.08 * s
    phi = 2 * np.pi * turns * s
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_panel_sums_of_a_spiral_sheet_at_a_body_and_on_the_sheet(tol):
    """Doublet potential and source velocity: targets on a body-like circle
    inside the spiral and just off the sheet's own panels (the near field's
    exact angles and jumps)."""
    nodes = _spiral_sheet(2500)
    q1, q2 = nodes[1:], nodes[:-1]
    rng = np.random.default_rng(9)
    mu = rng.normal(size=q1.shape[0])
    ang = np.linspace(0.0, 2 * np.pi, 300, endpoint=False)
    targets = np.concatenate([0.01 * np.column_stack([np.cos(ang), np.sin(ang)]),
                              0.5 * (q1[::5] + q2[::5]) + 1e-5])
    scale = _panel_scale(targets, q1, q2, mu)
    exact = kernels.doublet_potential_matrix(targets, q1, q2) @ mu
    _assert_within_bound(kernels.doublet_potential_fmm(targets, q1, q2, mu, tol), exact, scale, tol)
    exact = kernels.source_velocity_tree(targets, q1, q2, mu)
    _assert_within_bound(kernels.source_velocity_fmm(targets, q1, q2, mu, tol), exact, scale, tol)


@pytest.fixture(scope="module")
def rolled_up_wake():
    """A rolled-up wake of the 5-degree pitching foil (4 cycles, 150 steps
    per cycle: 600 nodes) and its case."""
    case = case_from_dict({"foil": {"panels": 60},
                           "solver": {"steps_per_cycle": 150, "max_cycles": 4, "min_cycles": 4}})
    assert case.motion.pitch_amplitude_deg == 5.0
    ds = simulate(case, progress=False).dataset
    nodes = np.column_stack([ds["wake_x"].values, ds["wake_y"].values])
    mu = ds["wake_mu"].values
    gamma = np.zeros(nodes.shape[0])
    gamma[:-1] += mu
    gamma[1:] -= mu
    return case, nodes, mu, gamma


def _thin_body_colloc(chord):
    """Collocation points of a thin closed body (half-thickness 0.005 m,
    sine-shaped) over one chord at the wake's start: targets for the
    wake's sums on a body."""
    x = np.linspace(0.0, chord, 200)
    body = np.concatenate([np.column_stack([x, 0.005 * np.sin(np.pi * x / chord)]),
                           np.column_stack([x[::-1], -0.005 * np.sin(np.pi * x[::-1] / chord)])])
    return 0.5 * (body[1:] + body[:-1])


def test_a_real_rolled_up_wake(rolled_up_wake):
    case, nodes, mu, gamma = rolled_up_wake
    core = 0.05 * case.foil.chord
    tol = FMM_TOL
    exact = kernels.vortex_self_velocity(nodes, gamma, core)
    fast = kernels.vortex_self_fmm(nodes, gamma, core, tol)
    _assert_within_bound(fast, exact, _vortex_scale(nodes, nodes, gamma), tol)
    # the wake's potential and gradient on a body's collocation points
    colloc = _thin_body_colloc(case.foil.chord)
    q1, q2 = nodes[1:], nodes[:-1]
    exact = kernels.doublet_potential_tree(colloc, q1, q2, mu)
    _assert_within_bound(kernels.doublet_potential_fmm(colloc, q1, q2, mu, tol), exact,
                         _panel_scale(colloc, q1, q2, mu), tol)
    exact = kernels.vortex_velocity_direct(colloc, nodes, gamma, 0.0)
    _assert_within_bound(kernels.vortex_velocity_fmm(colloc, nodes, gamma, 0.0, tol), exact,
                         _vortex_scale(colloc, nodes, gamma), tol)


def test_the_sums_switch_to_the_fmm_by_size(monkeypatch):
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(300, 2))
    g = rng.normal(size=300)
    q1, q2 = pos[1:], pos[:-1]
    targets = rng.normal(size=(50, 2))
    tol = FMM_TOL
    assert np.array_equal(kernels.vortex_self_sum(pos, g, 0.05), kernels.vortex_self_velocity(pos, g, 0.05))
    monkeypatch.setattr(dispatch, "SELF_FMM_NODES", 300)
    monkeypatch.setattr(dispatch, "VORTEX_FMM_PAIRS", 50 * 300)
    monkeypatch.setattr(dispatch, "DOUBLET_FMM_PAIRS", 50 * 299)
    monkeypatch.setattr(dispatch, "SOURCE_FMM_PAIRS", 50 * 299)
    assert np.array_equal(kernels.vortex_self_sum(pos, g, 0.05), kernels.vortex_self_fmm(pos, g, 0.05, tol))
    assert np.array_equal(kernels.vortex_velocity_sum(targets, pos, g, 0.05),
                          kernels.vortex_velocity_fmm(targets, pos, g, 0.05, tol))
    assert np.array_equal(kernels.doublet_potential_sum(targets, q1, q2, g[1:]),
                          kernels.doublet_potential_fmm(targets, q1, q2, g[1:], tol))
    assert np.array_equal(kernels.source_velocity_sum(targets, q1, q2, g[1:]),
                          kernels.source_velocity_fmm(targets, q1, q2, g[1:], tol))
    # one fewer: the exact sums
    assert np.array_equal(kernels.vortex_self_sum(pos[:299], g[:299], 0.05),
                          kernels.vortex_self_velocity(pos[:299], g[:299], 0.05))
    assert np.array_equal(kernels.vortex_velocity_sum(targets[:49], pos, g, 0.05),
                          kernels.vortex_velocity_direct(targets[:49], pos, g, 0.05))
    assert np.array_equal(kernels.doublet_potential_sum(targets[:49], q1, q2, g[1:]),
                          kernels.doublet_potential_tree(targets[:49], q1, q2, g[1:]))


def test_degenerate_inputs():
    empty = np.zeros((0, 2))
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    g = np.array([1.0, -1.0])
    assert kernels.vortex_velocity_fmm(empty, p, g, 0.1, 1e-6).shape == (0, 2)
    assert kernels.vortex_velocity_fmm(p, empty, np.zeros(0), 0.1, 1e-6).tolist() == [[0.0, 0.0]] * 2
    assert kernels.vortex_self_fmm(empty, np.zeros(0), 0.1, 1e-6).shape == (0, 2)
    assert kernels.doublet_potential_fmm(p, empty, empty, np.zeros(0), 1e-6).tolist() == [0.0, 0.0]
    # two vortices, each at the other's core edge and beyond: the direct values
    np.testing.assert_allclose(kernels.vortex_self_fmm(p, g, 0.5, 1e-6),
                               kernels.vortex_self_velocity(p, g, 0.5), rtol=0, atol=1e-15)
    # coincident vortices and zero strengths
    same = np.zeros((200, 2))
    out = kernels.vortex_self_fmm(same, np.ones(200), 0.1, 1e-6)
    assert np.array_equal(out, np.zeros((200, 2)))
    zero = kernels.vortex_self_fmm(np.random.default_rng(0).normal(size=(500, 2)), np.zeros(500), 0.1, 1e-6)
    assert np.array_equal(zero, np.zeros((500, 2)))


def test_series_pieces_m2l_and_the_local_shift():
    """M2L of one vortex's series equals its Taylor series; shifting a
    local polynomial is exact (the two approximation-free steps)."""
    p = 20
    zs, zt, zj = 0.0 + 0.0j, 3.0 + 1.0j, 0.2 - 0.1j
    a = np.array([zj ** k for k in range(_P_MAX)], dtype=complex)  # 1/(z - zj) about zs
    local = np.zeros(_P_MAX, dtype=complex)
    work = np.empty((2, _P_MAX))
    d = zt - zs
    _m2l(a, d.real, d.imag, p, _m2l_matrix(_P_MAX), work, local)
    exact = np.array([-1.0 / (zj - zt) ** (l + 1) for l in range(p)])
    np.testing.assert_allclose(local[:p], exact, rtol=1e-9, atol=0)
    b = np.random.default_rng(2).normal(size=p) + 0j
    delta = 0.3 - 0.2j
    out = np.zeros(p, dtype=complex)
    _shift_local(b, delta.real, delta.imag, p, out)
    u = 0.1 + 0.05j
    assert abs(np.polyval(out[::-1], u) - np.polyval(b[::-1], u + delta)) < 1e-13


def test_the_kd_order_splits_at_medians():
    nodes = _spiral_sheet(3000)
    order = tree._spatial_order(nodes[:, 0].copy(), nodes[:, 1].copy(), _FMM_LEAF)
    assert np.array_equal(np.sort(order), np.arange(3000))
    x = nodes[order, 0]  # the first split: the wider side (x) at its median
    assert np.max(x[:1500]) <= np.min(x[1500:])
    y = nodes[order[:1500], 1]  # the left half's split at its median too (one of x, y)
    xl = nodes[order[:1500], 0]
    key = y if np.ptp(y) > np.ptp(xl) else xl
    assert np.max(key[:750]) <= np.min(key[750:])


def _gradient_scales(targets, q1, q2, mu):
    """sum_j |mu_j| l_j / (2 pi |z - z_j|^2) (the gradient's bound, z_j the
    panel's nearer end) and sum_j |mu_j| (1/|z - Q1_j| + 1/|z - Q2_j|) / (2 pi)
    (the end vortices' sizes, for rounding) at each target."""
    length = np.hypot(*(q2 - q1).T)
    r1 = np.hypot(targets[:, None, 0] - q1[None, :, 0], targets[:, None, 1] - q1[None, :, 1])
    r2 = np.hypot(targets[:, None, 0] - q2[None, :, 0], targets[:, None, 1] - q2[None, :, 1])
    near = np.minimum(r1, r2)
    bound = (np.abs(mu * length)[None, :] / (TWO_PI * near ** 2)).sum(axis=1)
    sizes = (np.abs(mu)[None, :] * (1.0 / r1 + 1.0 / r2) / TWO_PI).sum(axis=1)
    return bound, sizes


def _end_vortex_velocity(targets, q1, q2, mu):
    """The doublet panels' velocity: +mu_j at Q2_j, -mu_j at Q1_j, no core."""
    return kernels.vortex_velocity_direct(targets, np.concatenate([q2, q1]),
                                          np.concatenate([mu, -mu]), 0.0)


def _assert_gradient_within_bound(fast, exact, bound, sizes, tol):
    """4 tol sum_j |mu_j| l_j / (2 pi |z - z_j|^2) at every target
    (fmm_expansions docstring, "The gradient"), and the largest difference
    relative to the largest value under tol."""
    diff = np.hypot(*(fast - exact).T)
    limit = 4.0 * tol * bound + ROUNDING * (sizes + np.max(np.abs(exact)))
    assert np.all(diff <= limit), np.max(diff / limit)
    relative = np.max(diff) / np.max(np.abs(exact))
    assert relative <= tol, relative
    return relative


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_potential_and_gradient_in_one_pass_on_a_spiral_sheet(tol):
    """The frozen wake's one pass (doublet_potential_gradient_fmm): the
    potential as doublet_potential_fmm's bound, the gradient within its own
    bound of the panels' end vortices, at a body-like circle inside the
    spiral and just off the sheet's panels."""
    nodes = _spiral_sheet(2500)
    q1, q2 = nodes[1:], nodes[:-1]
    mu = np.random.default_rng(9).normal(size=q1.shape[0])
    ang = np.linspace(0.0, 2 * np.pi, 300, endpoint=False)
    targets = np.concatenate([0.01 * np.column_stack([np.cos(ang), np.sin(ang)]),
                              0.5 * (q1[::5] + q2[::5]) + 1e-5])
    phi, grad = kernels.doublet_potential_gradient_fmm(targets, q1, q2, mu, tol)
    exact = kernels.doublet_potential_matrix(targets, q1, q2) @ mu
    _assert_within_bound(phi, exact, _panel_scale(targets, q1, q2, mu), tol)
    # the potential is the same series as doublet_potential_fmm's, with as
    # many terms or more (the gradient's bound may want one more)
    alone = kernels.doublet_potential_fmm(targets, q1, q2, mu, tol)
    assert np.max(np.abs(phi - alone)) <= 2.0 * tol * np.max(_panel_scale(targets, q1, q2, mu))
    _assert_gradient_within_bound(grad, _end_vortex_velocity(targets, q1, q2, mu),
                                  *_gradient_scales(targets, q1, q2, mu), tol)


def test_the_gradient_approximates_and_follows_the_tolerance():
    nodes = _spiral_sheet(2500, turns=2.0)
    q1, q2 = nodes[1:], nodes[:-1]
    mu = np.random.default_rng(4).normal(size=q1.shape[0])
    targets = np.random.default_rng(5).uniform(-0.12, 0.12, size=(400, 2))
    exact = _end_vortex_velocity(targets, q1, q2, mu)
    scales = _gradient_scales(targets, q1, q2, mu)
    loose = _assert_gradient_within_bound(
        kernels.doublet_potential_gradient_fmm(targets, q1, q2, mu, 1e-4)[1], exact, *scales, 1e-4)
    tight = _assert_gradient_within_bound(
        kernels.doublet_potential_gradient_fmm(targets, q1, q2, mu, 1e-10)[1], exact, *scales,
        1e-10)
    assert loose > 1e-10
    assert tight < 1e-3 * loose


def test_the_frozen_wake_sums_of_a_real_rolled_up_wake(rolled_up_wake):
    """The potential and the gradient of the real wake's panels at a body,
    in one pass, against the exact sums; the gradient is the wake's node
    vortices' velocity (the panels' end vortices merged at the nodes)."""
    case, nodes, mu, gamma = rolled_up_wake
    colloc = _thin_body_colloc(case.foil.chord)
    q1, q2 = nodes[1:], nodes[:-1]
    tol = FMM_TOL
    order = kernels.kd_order(0.5 * (q1 + q2))
    phi, grad = kernels.doublet_potential_gradient_fmm_in_order(colloc, q1, q2, mu, tol, order)
    _assert_within_bound(phi, kernels.doublet_potential_tree(colloc, q1, q2, mu),
                         _panel_scale(colloc, q1, q2, mu), tol)
    exact = kernels.vortex_velocity_direct(colloc, nodes, gamma, 0.0)
    np.testing.assert_allclose(exact, _end_vortex_velocity(colloc, q1, q2, mu), rtol=0,
                               atol=1e-12 * np.max(np.abs(exact)))
    _assert_gradient_within_bound(grad, exact, *_gradient_scales(colloc, q1, q2, mu), tol)
    assert np.array_equal(grad, kernels.doublet_potential_gradient_fmm(colloc, q1, q2, mu, tol)[1])


def test_the_frozen_wake_sum_switches_to_the_fmm_by_size(monkeypatch):
    nodes = _spiral_sheet(301)
    q1, q2 = nodes[1:], nodes[:-1]
    mu = np.random.default_rng(6).normal(size=300)
    targets = np.random.default_rng(7).uniform(-0.2, 0.2, size=(50, 2))
    phi, grad = kernels.doublet_potential_gradient_sum(targets, q1, q2, mu)
    assert np.array_equal(phi, kernels.doublet_potential_tree(targets, q1, q2, mu))
    assert np.array_equal(grad, _end_vortex_velocity(targets, q1, q2, mu))
    monkeypatch.setattr(dispatch, "DOUBLET_FMM_PAIRS", 50 * 300)
    phi, grad = kernels.doublet_potential_gradient_sum(targets, q1, q2, mu)
    fast = kernels.doublet_potential_gradient_fmm(targets, q1, q2, mu, FMM_TOL)
    assert np.array_equal(phi, fast[0]) and np.array_equal(grad, fast[1])


def test_the_rollup_in_two_shares_gives_the_two_sums_bit_for_bit(monkeypatch):
    """rollup_sums (the body's terms and the wake's self FMM sharing two
    threads) against the two sums apart, with one thread and with two."""
    import numba

    positions, gamma = _wavy_sheet(2400, seed=13)
    positions = 0.05 * positions
    body = np.column_stack([np.linspace(-0.02, 0.0, 120), 0.002 * np.sin(np.arange(120))])
    q1, q2 = body[:-1], body[1:]
    rng = np.random.default_rng(14)
    sigma, body_gamma = rng.normal(size=119), 1e-3 * rng.normal(size=119)
    order = kernels.kd_order(positions)
    apart = (kernels.body_velocity_sum(positions, q1, q2, sigma, body_gamma),
             kernels.vortex_self_fmm_in_order(positions, gamma, 1e-3, FMM_TOL, order))
    threads = numba.get_num_threads()
    try:
        for n in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(n)
            together = kernels.rollup_sums(positions, gamma, 1e-3, order, q1, q2, sigma, body_gamma)
            assert np.array_equal(together[0], apart[0]) and np.array_equal(together[1], apart[1])
    finally:
        numba.set_num_threads(threads)
    # below the switch: the two sums apart
    monkeypatch.setattr(dispatch, "SELF_FMM_NODES", 2401)
    small = kernels.rollup_sums(positions, gamma, 1e-3, order, q1, q2, sigma, body_gamma)
    assert np.array_equal(small[1], kernels.vortex_self_velocity(positions, gamma, 1e-3))


def test_the_one_thread_entry_points_give_the_fmm_bit_for_bit(monkeypatch):
    """The doublet FMM's ``*_serial`` entry points (no parallel walk to
    compile) against the general ones where the walk is in one thread, and
    the dispatcher's choice between them by size."""
    from flexfin.kernels import fmm

    nodes = _spiral_sheet(301)
    q1, q2 = nodes[1:], nodes[:-1]
    mu = np.random.default_rng(6).normal(size=300)
    targets = np.random.default_rng(7).uniform(-0.2, 0.2, size=(50, 2))
    order = fmm.panel_order(q1, q2)
    assert fmm.serial_fmm(50, 300)
    assert np.array_equal(fmm.doublet_potential_fmm_in_order_serial(targets, q1, q2, mu, FMM_TOL, order),
                          fmm.doublet_potential_fmm_in_order_parallel(targets, q1, q2, mu, FMM_TOL,
                                                                      order))
    serial = fmm.doublet_potential_gradient_fmm_in_order_serial(targets, q1, q2, mu, FMM_TOL, order)
    general = fmm.doublet_potential_gradient_fmm_in_order_parallel(targets, q1, q2, mu, FMM_TOL,
                                                                   order)
    assert np.array_equal(serial[0], general[0]) and np.array_equal(serial[1], general[1])
    # The dispatcher: the one-thread entry points below the parallel walk's
    # size (as at a body's collocation points), the general ones from it.
    called = []
    for name in ("doublet_potential_fmm_in_order_serial", "doublet_potential_fmm_in_order_parallel",
                 "doublet_potential_gradient_fmm_in_order_serial",
                 "doublet_potential_gradient_fmm_in_order_parallel"):
        kernel = getattr(fmm, name)
        monkeypatch.setattr(fmm, name, lambda *a, _k=kernel, _n=name: called.append(_n) or _k(*a))
    monkeypatch.setattr(dispatch, "DOUBLET_FMM_PAIRS", 0)
    assert np.array_equal(kernels.doublet_potential_sum(targets, q1, q2, mu), general[0])
    assert np.array_equal(kernels.doublet_potential_gradient_sum(targets, q1, q2, mu)[1], general[1])
    many = np.random.default_rng(8).uniform(-0.2, 0.2, size=(fmm._PARALLEL_FMM_TARGETS, 2))
    wide = np.concatenate([nodes, nodes[::-1] + 0.01])  # enough panels for the pairs' switch
    w1, w2 = wide[1:], wide[:-1]
    wmu = np.random.default_rng(9).normal(size=w1.shape[0])
    assert not fmm.serial_fmm(many.shape[0], w1.shape[0])
    phi = kernels.doublet_potential_sum(many, w1, w2, wmu)
    phi_grad = kernels.doublet_potential_gradient_sum(many, w1, w2, wmu)
    assert called == ["doublet_potential_fmm_in_order_serial",
                      "doublet_potential_gradient_fmm_in_order_serial",
                      "doublet_potential_fmm_in_order_parallel",
                      "doublet_potential_gradient_fmm_in_order_parallel"]
    # the two walks (two halves, one thread) pick their far pairs apart:
    # each within the FMM's bound of the exact sum
    one = fmm.doublet_potential_gradient_fmm_in_order_serial(many, w1, w2, wmu, FMM_TOL,
                                                            fmm.panel_order(w1, w2))
    exact = kernels.doublet_potential_tree(many, w1, w2, wmu)
    scale = _panel_scale(many, w1, w2, wmu)
    for potential in (phi, phi_grad[0], one[0]):
        _assert_within_bound(potential, exact, scale, FMM_TOL)


def test_the_one_thread_vortex_fmm_gives_the_fmm_bit_for_bit(monkeypatch):
    """The vortex FMM's one-thread entry point against the general one, at
    targets that walk in one thread, and taken by the dispatcher there."""
    from flexfin.kernels import fmm

    positions, gamma = _wavy_sheet(400, seed=11)
    targets = np.random.default_rng(12).uniform(0.0, 10.0, size=(80, 2))
    order = kernels.kd_order(positions)
    serial = fmm.vortex_velocity_fmm_in_order_serial(targets, positions, gamma, 0.05, FMM_TOL, order)
    assert np.array_equal(serial, fmm.vortex_velocity_fmm_in_order_parallel(targets, positions, gamma,
                                                                            0.05, FMM_TOL, order))
    monkeypatch.setattr(dispatch, "VORTEX_FMM_PAIRS", 0)
    called = []
    kernel = fmm.vortex_velocity_fmm_in_order_serial
    monkeypatch.setattr(fmm, "vortex_velocity_fmm_in_order_serial",
                        lambda *a: called.append(1) or kernel(*a))
    assert np.array_equal(kernels.vortex_velocity_sum(targets, positions, gamma, 0.05), serial)
    assert called == [1]
