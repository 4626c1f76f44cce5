"""Tests of flexfin.kernels against plain NumPy references written from the
formulas (kernel_references.py); the physical checks of the panel
singularities are in test_kernels_physics.py, the fast inner loops in
test_kernels_loops.py.

References (independent of the kernels' algebra):

* source potential: Katz & Plotkin (2001) Eq. 10.18 in the panel's own frame
  (x along the panel from Q1, y along n), and composite Gauss-Legendre
  quadrature of (1/2 pi) ln|P - Q(s)| along the panel;
* doublet potential: (1/2 pi) * integral of n.(P - Q)/|P - Q|^2 (quadrature)
  and its closed form, the difference of the angles seen from the panel ends;
* velocities: central finite differences of the potentials, the closed forms
  of Katz & Plotkin Eqs. 10.19-10.20 and quadrature of (P - Q)/|P - Q|^2;
* point vortex with a Rankine core: solid-body rotation inside, 1/r outside.

Tolerances: each kernel matches the NumPy closed form to 1e-12.  A single
influence is compared relative to its own size (absolute where it is O(1));
a sum over panels is compared relative to S = sum_j |strength_j| |influence_j|,
the size of the terms summed (a sum that cancels cannot be more accurate
than its terms).  Quadrature and finite differences are compared at the
tolerance their own error allows, stated at each assertion.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_references import (  # (tests/unit is on the path)
    EXTENDED,
    FAR,
    REF_TWO_PI,
    SETS,
    TOL,
    TWO_PI,
    clockwise_body,
    distance_to_panels,
    fd_gradient,
    local_coords,
    panel_sets,
    quad_doublet_potential,
    quad_source_potential,
    quad_source_velocity,
    random_panels,
    ref_doublet_potential,
    ref_source_potential,
    ref_source_velocity,
    ref_vortex_velocity,
    targets_around,
    wake_panels,
)

from flexfin import kernels
from flexfin.kernels.tree import _LEAF, _panel_tree, _spatial_order

# Compiles FMM and tree-walk kernels that `flexfin warmup` leaves out. All
# such tests run in one xdist worker (--dist loadgroup): each kernel then
# compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-fmm")

# --------------------------------------------------------------------------
# The references agree with one another
# --------------------------------------------------------------------------

def test_references_closed_forms_match_quadrature():
    rng = np.random.default_rng(1)
    q1, q2 = random_panels(6, rng)
    p = targets_around(q1, q2, rng, n_near=40, n_far=40)
    keep = distance_to_panels(p, q1, q2) > 0.1 * np.hypot(*(q2 - q1).T).min()
    p = p[keep]
    # Composite 16-point Gauss with 200 sub-intervals: the integrands are
    # smooth on each sub-interval at this distance; 1e-11 is far above its error.
    np.testing.assert_allclose(ref_source_potential(p, q1, q2), quad_source_potential(p, q1, q2),
                               rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(ref_doublet_potential(p, q1, q2), quad_doublet_potential(p, q1, q2),
                               rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(ref_source_velocity(p, q1, q2), quad_source_velocity(p, q1, q2),
                               rtol=1e-10, atol=1e-11)


def test_reference_source_velocity_is_gradient_of_potential():
    rng = np.random.default_rng(2)
    q1, q2 = random_panels(5, rng)
    p = targets_around(q1, q2, rng, n_near=30, n_far=30)
    dist = distance_to_panels(p, q1, q2)
    p, dist = p[dist > 1e-3], dist[dist > 1e-3]
    grad = fd_gradient(lambda x: ref_source_potential(x, q1, q2), p, 1e-4 * dist)
    # central differences, h = 1e-4 d: truncation ~1e-8 relative
    np.testing.assert_allclose(grad, ref_source_velocity(p, q1, q2), rtol=1e-6, atol=1e-8)


# --------------------------------------------------------------------------
# Each kernel against the NumPy closed forms
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", SETS)
def test_panel_potential_matrices_match_closed_forms(name):
    q1, q2 = panel_sets(10)[name]
    rng = np.random.default_rng(11)
    p = targets_around(q1, q2, rng)
    doublet, source = kernels.panel_potential_matrices(p, q1, q2)
    ref_d = ref_doublet_potential(p, q1, q2)
    ref_s = ref_source_potential(p, q1, q2)
    # doublet influences are angles / 2 pi in [-1/2, 1/2]: absolute 1e-12,
    # and relative 1e-12 where they are not tiny
    np.testing.assert_allclose(doublet, ref_d, rtol=TOL, atol=TOL)
    x, y, length = local_coords(p, q1, q2)
    scale = length * (1.0 + np.abs(np.log(np.hypot(x, y) + length)))
    assert np.max(np.abs(source - ref_s) / scale) < TOL


@pytest.mark.parametrize("name", SETS)
def test_doublet_potential_matrix_matches_closed_form(name):
    q1, q2 = panel_sets(12)[name]
    p = targets_around(q1, q2, np.random.default_rng(13))
    out = kernels.doublet_potential_matrix(p, q1, q2)
    np.testing.assert_allclose(out, ref_doublet_potential(p, q1, q2), rtol=TOL, atol=TOL)
    np.testing.assert_array_equal(out, kernels.panel_potential_matrices(p, q1, q2)[0])


@pytest.mark.parametrize("name", SETS)
def test_doublet_potential_sum_matches_closed_form(name):
    q1, q2 = panel_sets(14)[name]
    rng = np.random.default_rng(15)
    p = targets_around(q1, q2, rng, n_far=400, far=FAR)
    mu = rng.normal(size=q1.shape[0])
    terms = mu * ref_doublet_potential(p, q1, q2)
    out = kernels.doublet_potential_sum(p, q1, q2, mu)
    scale = np.abs(terms).sum(axis=1)
    assert np.max(np.abs(out - terms.sum(axis=1)) / scale) < TOL


@pytest.mark.parametrize("name", SETS)
def test_source_velocity_sum_matches_closed_form(name):
    q1, q2 = panel_sets(16)[name]
    rng = np.random.default_rng(17)
    p = targets_around(q1, q2, rng, n_far=400, far=FAR)
    sigma = rng.normal(size=q1.shape[0])
    terms = sigma[None, :, None] * ref_source_velocity(p, q1, q2)
    out = kernels.source_velocity_sum(p, q1, q2, sigma)
    scale = np.hypot(terms[..., 0], terms[..., 1]).sum(axis=1)
    err = np.hypot(*(out - terms.sum(axis=1)).T)
    assert np.max(err / scale) < TOL


def test_source_velocity_sum_of_a_moving_body_on_its_wake():
    """The case the solver runs: sources of a pitching body (sum sigma l ~ 0,
    so the far field cancels to a dipole) on a wake; also compared relative
    to the largest velocity, and point by point where it does not cancel."""
    nodes = clockwise_body(150, bend=0.1)
    q1, q2 = nodes[:-1], nodes[1:]
    d = q2 - q1
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    mid = 0.5 * (q1 + q2)
    panel_vel = 3.0 * np.column_stack([-(mid[:, 1]), mid[:, 0] - 0.02])  # rotation about x = 0.02
    sigma = np.einsum("ij,ij->i", normal, panel_vel - [0.1, 0.0])
    rng = np.random.default_rng(18)
    wq1, _ = wake_panels(2000, rng, start=(0.1, 0.0))
    p = wq1
    terms = sigma[None, :, None] * ref_source_velocity(p, q1, q2)
    ref = terms.sum(axis=1)
    out = kernels.source_velocity_sum(p, q1, q2, sigma)
    scale = np.hypot(terms[..., 0], terms[..., 1]).sum(axis=1)
    err = np.hypot(*(out - ref).T)
    assert np.max(err / scale) < TOL
    assert np.max(err) < TOL * np.max(np.hypot(*ref.T))


@pytest.mark.parametrize("eps", [0.0, 0.003])
def test_vortex_velocity_sum_matches_closed_form(eps):
    rng = np.random.default_rng(19)
    x = np.vstack([wake_panels(400, rng)[0], rng.uniform(-0.05, 0.15, (50, 2))])
    gamma = rng.normal(size=x.shape[0])
    p = np.vstack([x[::7] + rng.uniform(-0.004, 0.004, (x[::7].shape[0], 2)),
                   rng.uniform(-0.5, 0.5, (100, 2))])
    ref, scale = ref_vortex_velocity(p, x, gamma, eps)
    out = kernels.vortex_velocity_sum(p, x, gamma, eps)
    err = np.hypot(*(out - ref).T)
    assert np.max(err / scale) < TOL


def test_chained_and_unchained_panels_give_identical_potentials():
    """panel_potential_matrices reuses the logarithm at nodes shared by
    consecutive panels; a reordered (unchained) set must give the same bits."""
    nodes = clockwise_body(120, rng=np.random.default_rng(20), jitter=0.5)
    q1, q2 = nodes[:-1], nodes[1:]
    p = targets_around(q1, q2, np.random.default_rng(21))
    perm = np.random.default_rng(22).permutation(q1.shape[0])
    d_chain, s_chain = kernels.panel_potential_matrices(p, q1, q2)
    d_perm, s_perm = kernels.panel_potential_matrices(p, q1[perm], q2[perm])
    np.testing.assert_array_equal(d_chain[:, perm], d_perm)
    np.testing.assert_array_equal(s_chain[:, perm], s_perm)


def test_sums_agree_with_matrices():
    q1, q2 = panel_sets(23)["wake"]
    rng = np.random.default_rng(24)
    p = clockwise_body(100)[:-1]
    mu = rng.normal(size=q1.shape[0])
    dm = kernels.doublet_potential_matrix(p, q1, q2)
    scale = np.abs(dm * mu).sum(axis=1)
    assert np.max(np.abs(kernels.doublet_potential_sum(p, q1, q2, mu) - dm @ mu) / scale) < TOL


def test_vectorized_doublet_tree_is_the_tree_to_rounding():
    """doublet_potential_tree_vectorized (a school's wakes on its bodies:
    the leaves' angles by the branchless arctangent) against
    doublet_potential_tree, at targets on and around a body and in the
    wake's path: the same sums to rounding of the terms' sizes."""
    from flexfin.kernels.tree import doublet_potential_tree_vectorized

    q1, q2 = panel_sets(23)["wake"]
    rng = np.random.default_rng(26)
    p = np.vstack([clockwise_body(100)[:-1], targets_around(q1, q2, rng)])
    mu = rng.normal(size=q1.shape[0])
    scale = np.abs(kernels.doublet_potential_matrix(p, q1, q2) * mu).sum(axis=1)
    exact = kernels.doublet_potential_tree(p, q1, q2, mu)
    fast = doublet_potential_tree_vectorized(p, q1, q2, mu)
    assert np.max(np.abs(fast - exact) / scale) < 1e-14  # rounding, as the series tests
    few = p[:20]  # below dispatch.DOUBLET_FMM_PAIRS: the tree
    np.testing.assert_array_equal(
        kernels.doublet_potential_sum(few, q1, q2, mu, vectorized=True),
        doublet_potential_tree_vectorized(few, q1, q2, mu))


def test_source_velocity_is_gradient_of_source_potential():
    nodes = clockwise_body(80)
    q1, q2 = nodes[:-1], nodes[1:]
    rng = np.random.default_rng(25)
    p = targets_around(q1, q2, rng, n_near=40, n_far=60)
    dist = distance_to_panels(p, q1, q2)
    p, dist = p[dist > 1e-4], dist[dist > 1e-4]
    sigma = rng.normal(size=q1.shape[0])

    def phi(x):
        return kernels.panel_potential_matrices(x, q1, q2)[1] @ sigma

    grad = fd_gradient(phi, p, 1e-4 * dist)
    vel = kernels.source_velocity_sum(p, q1, q2, sigma)
    scale = np.abs(sigma).sum() * np.max(np.hypot(*ref_source_velocity(p, q1, q2).T), axis=0)
    # central differences at h = 1e-4 d: ~1e-8 of the terms
    assert np.max(np.hypot(*(grad - vel).T) / scale) < 1e-6


@pytest.mark.skipif(not EXTENDED, reason="needs an extended-precision reference")
@pytest.mark.parametrize("kind", ["source", "doublet"])
def test_far_field_series_is_exact_to_rounding_at_the_acceptance_limit(kind):
    """Targets on circles about the clusters of the kernels' own grouping, at
    R/|w| just inside and outside the limit where the series takes over and
    far beyond: the error stays at rounding (1e-14 of the terms' sizes,
    against the 1e-12 asked), on both sides of the switch.  A doublet's term
    size is taken as that of its complex potential, |ln((z - Q2)/(z - Q1))|
    / 2 pi, of which the potential is the imaginary part: seen edge-on the
    angle alone can vanish, and no summation can be accurate relative to it."""
    nodes = clockwise_body(300, rng=np.random.default_rng(40), jitter=0.5, bend=0.3)
    q1, q2 = nodes[:-1], nodes[1:]
    if kind == "doublet":  # doublet_potential_sum groups the panels in space first
        mid = 0.5 * (q1 + q2)
        order = _spatial_order(mid[:, 0].copy(), mid[:, 1].copy(), np.int64(_LEAF))
        start, stop, skip, centre, radius = _panel_tree(q1[order], q2[order], np.int64(_LEAF))
    else:
        start, stop, skip, centre, radius = _panel_tree(q1, q2, np.int64(_LEAF))
    ang = np.linspace(0, TWO_PI, 13)[:-1]
    e = np.column_stack([np.cos(ang), np.sin(ang)])
    clusters = [c for c in range(start.size) if stop[c] - start[c] > _LEAF][:4]
    p = np.vstack([centre[c] + radius[c] / rho * e for c in clusters
                   for rho in (0.5 * (1 + 1e-9), 0.5 * (1 - 1e-9), 0.45, 0.3, 0.1, 0.01, 1e-4)])
    strength = np.random.default_rng(41).normal(size=q1.shape[0])
    if kind == "source":
        terms = strength[None, :, None] * ref_source_velocity(p, q1, q2)
        err = np.hypot(*(kernels.source_velocity_sum(p, q1, q2, strength) - terms.sum(axis=1)).T)
        scale = np.hypot(terms[..., 0], terms[..., 1]).sum(axis=1)
    else:
        terms = strength * ref_doublet_potential(p, q1, q2)
        err = np.abs(kernels.doublet_potential_sum(p, q1, q2, strength) - terms.sum(axis=1))
        x, y, length = local_coords(p, q1, q2)
        log_ratio = 0.5 * np.log(((x - length) ** 2 + y**2) / (x**2 + y**2)) / REF_TWO_PI
        scale = (np.abs(strength) * np.hypot(log_ratio, terms / strength)).sum(axis=1)
    assert np.max(err / scale) < 1e-14


def test_serial_and_parallel_paths_agree():
    """Small calls run serially, large ones in parallel: the same bits for
    the matrix and vortex kernels; rounding level for the grouped sums
    (their series length depends on where all the targets lie)."""
    nodes = clockwise_body(60)
    q1, q2 = nodes[:-1], nodes[1:]
    rng = np.random.default_rng(42)
    few = targets_around(q1, q2, rng, n_near=5, n_far=5)
    many = np.vstack([few, targets_around(q1, q2, rng, n_near=200, n_far=300)])
    n = few.shape[0]
    for a, b in zip(kernels.panel_potential_matrices(few, q1, q2),
                    kernels.panel_potential_matrices(many, q1, q2)):
        np.testing.assert_array_equal(a, b[:n])
    np.testing.assert_array_equal(kernels.doublet_potential_matrix(few, q1, q2),
                                  kernels.doublet_potential_matrix(many, q1, q2)[:n])
    g = rng.normal(size=q1.shape[0])
    np.testing.assert_array_equal(kernels.vortex_velocity_sum(few, q1, g, 0.001),
                                  kernels.vortex_velocity_sum(many, q1, g, 0.001)[:n])
    one_by_one = np.vstack([kernels.vortex_velocity_sum(many[i:i + 1], q1, g, 0.001)
                            for i in range(many.shape[0])])
    np.testing.assert_array_equal(one_by_one, kernels.vortex_velocity_sum(many, q1, g, 0.001))
    terms = g[None, :, None] * ref_source_velocity(few, q1, q2)
    scale = np.hypot(terms[..., 0], terms[..., 1]).sum(axis=1)
    a = kernels.source_velocity_sum(few, q1, q2, g)
    b = kernels.source_velocity_sum(many, q1, q2, g)[:n]
    assert np.max(np.hypot(*(a - b).T) / scale) < 1e-14


def test_empty_inputs():
    q = np.zeros((0, 2))
    p = np.array([[0.1, 0.2]])
    assert kernels.doublet_potential_sum(p, q, q, np.zeros(0)).tolist() == [0.0]
    assert kernels.source_velocity_sum(p, q, q, np.zeros(0)).tolist() == [[0.0, 0.0]]
    assert kernels.vortex_velocity_sum(p, q, np.zeros(0), 0.1).tolist() == [[0.0, 0.0]]
    nodes = clockwise_body(20)
    assert kernels.source_velocity_sum(q, nodes[:-1], nodes[1:], np.ones(20)).shape == (0, 2)
    assert kernels.doublet_potential_sum(q, nodes[:-1], nodes[1:], np.ones(20)).shape == (0,)


def test_source_velocity_at_a_panel_end_point_is_finite():
    nodes = clockwise_body(40)
    out = kernels.source_velocity_sum(nodes[5:6].copy(), nodes[:-1], nodes[1:], np.ones(40))
    assert np.all(np.isfinite(out))
