"""Tests of flexfin.kernels against plain NumPy references written from the
formulas, and physical checks of the panel singularities.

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

from flexfin import kernels
from flexfin.kernels.tree import _LEAF, _panel_tree, _spatial_order

try:  # optional: the property tests below run only with hypothesis
    from hypothesis import given, settings
    from hypothesis import strategies as st

    HAVE_HYPOTHESIS = True
except ImportError:  # pragma: no cover
    HAVE_HYPOTHESIS = False

TWO_PI = 2.0 * np.pi
TOL = 1e-12
# The closed-form references are evaluated in extended precision where the
# platform has it (x86-64: 64-bit mantissa): the angle-difference form of
# Katz & Plotkin loses ~r/l ulps far from a panel, which double precision
# could not afford at 1e-12.  Without it, far targets are kept closer.
REF = np.longdouble
EXTENDED = np.finfo(REF).eps < 1e-18
REF_TWO_PI = REF(2) * np.arccos(REF(-1))
FAR = 100.0 if EXTENDED else 2.0


# --------------------------------------------------------------------------
# Geometry for the tests
# --------------------------------------------------------------------------

def clockwise_body(n, a=0.05, b=0.006, rng=None, jitter=0.0, bend=0.0):
    """(n+1, 2) nodes of a closed clockwise loop (an ellipse of semi-axes a,
    b, centred at x = a), from the trailing edge along the lower side to the
    nose and back along the upper side; the last node repeats the first.
    ``bend`` turns the rear half about the mid-chord (a flexed foil)."""
    phi = -TWO_PI * np.arange(n + 1) / n
    x = a + a * np.cos(phi)
    y = b * np.sin(phi)
    if rng is not None and jitter:
        x[1:-1] += jitter * a / n * rng.uniform(-1, 1, n - 1)
        y[1:-1] += jitter * b / n * rng.uniform(-1, 1, n - 1)
    if bend:
        rear = x > a
        dx, dy = x[rear] - a, y[rear]
        x[rear] = a + np.cos(bend) * dx - np.sin(bend) * dy
        y[rear] = np.sin(bend) * dx + np.cos(bend) * dy
    nodes = np.column_stack([x, y])
    nodes[-1] = nodes[0]
    return nodes


def wake_panels(m, rng, start=(0.1, 0.0), step=0.0005, wiggle=0.3):
    """Wake-like chain of m panels trailing in +x from ``start``, stored as
    flexfin's wake stores them: panel k runs from node k+1 to node k."""
    angles = wiggle * np.cumsum(rng.normal(size=m)) / np.sqrt(m)
    steps = step * (1.0 + 0.2 * rng.uniform(-1, 1, m))
    nodes = np.empty((m + 1, 2))
    nodes[0] = start
    nodes[1:, 0] = start[0] + np.cumsum(steps * np.cos(angles))
    nodes[1:, 1] = start[1] + np.cumsum(steps * np.sin(angles))
    nodes = nodes[::-1].copy()  # oldest (far downstream) first
    return nodes[1:], nodes[:-1]


def random_panels(k, rng, size=0.1):
    """k unrelated panels in a box of ``size``."""
    q1 = rng.uniform(-size, size, (k, 2))
    length = size * rng.uniform(0.01, 0.2, k)
    ang = rng.uniform(0, TWO_PI, k)
    q2 = q1 + length[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    return q1, q2


def targets_around(q1, q2, rng, n_near=60, n_far=200, far=30.0):
    """Targets near the panels (off them by 1e-3 to 1 panel lengths) and
    far away (up to ``far`` times the size of the set)."""
    centre = 0.5 * (q1 + q2).mean(axis=0)
    size = np.max(np.hypot(*(np.vstack([q1, q2]) - centre).T))
    j = rng.integers(0, q1.shape[0], n_near)
    d = q2[j] - q1[j]
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    s = rng.uniform(-0.5, 1.5, n_near)
    off = length * 10.0 ** rng.uniform(-3, 0, n_near) * rng.choice([-1, 1], n_near)
    near = q1[j] + s[:, None] * d + off[:, None] * n
    r = size * 10.0 ** rng.uniform(0, np.log10(far), n_far)
    a = rng.uniform(0, TWO_PI, n_far)
    far_pts = centre + np.column_stack([r * np.cos(a), r * np.sin(a)])
    return np.vstack([near, far_pts])


# --------------------------------------------------------------------------
# NumPy references (pairs: targets (P, 2) x panels (K, 2) -> (P, K))
# --------------------------------------------------------------------------

def local_coords(p, q1, q2):
    """Target coordinates in each panel's frame: x along t from Q1, y along n;
    and the panel lengths.  Shapes (P, K), (P, K), (K,), in the reference
    precision."""
    p, q1, q2 = (np.asarray(a, dtype=REF) for a in (p, q1, q2))
    d = q2 - q1
    length = np.hypot(d[:, 0], d[:, 1])
    t = d / length[:, None]
    rel = p[:, None, :] - q1[None, :, :]
    x = rel[..., 0] * t[:, 0] + rel[..., 1] * t[:, 1]
    y = -rel[..., 0] * t[:, 1] + rel[..., 1] * t[:, 0]
    return x, y, length


def ref_doublet_potential(p, q1, q2):
    """Closed form: (1/2 pi) (atan2(y, x - l) - atan2(y, x)) in the panel
    frame (the angle between the rays to the two ends, no wrap for y != 0)."""
    x, y, length = local_coords(p, q1, q2)
    return (np.arctan2(y, x - length) - np.arctan2(y, x)) / REF_TWO_PI


def ref_source_potential(p, q1, q2):
    """Katz & Plotkin Eq. 10.18 in the panel frame, unit strength."""
    x, y, length = local_coords(p, q1, q2)
    x2 = x - length
    r1sq = x * x + y * y
    r2sq = x2 * x2 + y * y
    theta = np.arctan2(y, x2) - np.arctan2(y, x)
    return (x * np.log(r1sq) - x2 * np.log(r2sq) - 2 * length + 2 * y * theta) / (2 * REF_TWO_PI)


def ref_source_velocity(p, q1, q2):
    """Katz & Plotkin Eqs. 10.19-10.20 in the panel frame, rotated back:
    (P, K, 2) velocity of each unit-strength source panel."""
    x, y, length = local_coords(p, q1, q2)
    x2 = x - length
    u = np.log((x * x + y * y) / (x2 * x2 + y * y)) / (2 * REF_TWO_PI)
    v = (np.arctan2(y, x2) - np.arctan2(y, x)) / REF_TWO_PI
    d = np.asarray(q2, dtype=REF) - np.asarray(q1, dtype=REF)
    t = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    return np.stack([u * t[:, 0] - v * t[:, 1], u * t[:, 1] + v * t[:, 0]], axis=-1)


def ref_vortex_velocity(p, x, gamma, eps):
    """(P, 2) velocity of point vortices with a Rankine core of radius eps,
    written piecewise: solid-body rotation inside, potential vortex outside."""
    p, x, gamma = (np.asarray(a, dtype=REF) for a in (p, x, gamma))
    d = p[:, None, :] - x[None, :, :]
    r = np.hypot(d[..., 0], d[..., 1])
    inside = r < eps
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(inside, gamma * r / (REF_TWO_PI * eps**2 if eps > 0 else 1),
                         gamma / (REF_TWO_PI * r))
        ex = np.where(r > 0, -d[..., 1] / r, 0.0)
        ey = np.where(r > 0, d[..., 0] / r, 0.0)
    vx = speed * ex
    vy = speed * ey
    scale = np.abs(speed).sum(axis=1)
    return np.column_stack([vx.sum(axis=1), vy.sum(axis=1)]).astype(float), scale.astype(float)


def gauss_panel(q1, q2, n_sub=200, order=16):
    """Composite Gauss-Legendre nodes Q(s) and weights ds on each panel:
    (K, M, 2), (K, M)."""
    xg, wg = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, 1.0, n_sub + 1)
    mid = 0.5 * (edges[:-1, None] + edges[1:, None])
    half = 0.5 * (edges[1:, None] - edges[:-1, None])
    s = (mid + half * xg).ravel()
    w = (half * wg).ravel()
    d = q2 - q1
    length = np.hypot(d[:, 0], d[:, 1])
    pts = q1[:, None, :] + s[None, :, None] * d[:, None, :]
    return pts, w[None, :] * length[:, None]


def quad_source_potential(p, q1, q2):
    pts, w = gauss_panel(q1, q2)
    r = np.hypot(p[:, None, None, 0] - pts[None, ..., 0], p[:, None, None, 1] - pts[None, ..., 1])
    return (np.log(r) * w).sum(axis=-1) / TWO_PI


def quad_doublet_potential(p, q1, q2):
    pts, w = gauss_panel(q1, q2)
    d = q2 - q1
    n = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    rx = p[:, None, None, 0] - pts[None, ..., 0]
    ry = p[:, None, None, 1] - pts[None, ..., 1]
    normal_dist = n[None, :, None, 0] * rx + n[None, :, None, 1] * ry
    return (normal_dist / (rx**2 + ry**2) * w).sum(axis=-1) / TWO_PI


def quad_source_velocity(p, q1, q2):
    pts, w = gauss_panel(q1, q2)
    rx = p[:, None, None, 0] - pts[None, ..., 0]
    ry = p[:, None, None, 1] - pts[None, ..., 1]
    r2 = rx**2 + ry**2
    return np.stack([(rx / r2 * w).sum(-1), (ry / r2 * w).sum(-1)], axis=-1) / TWO_PI


def fd_gradient(f, p, h):
    """Central differences of f (targets -> (P, ...)) with steps h (P,)."""
    ex = np.zeros_like(p)
    ex[:, 0] = h
    ey = np.zeros_like(p)
    ey[:, 1] = h
    shape = (-1,) + (1,) * (f(p).ndim - 1)
    hh = h.reshape(shape)
    return np.stack([(f(p + ex) - f(p - ex)) / (2 * hh),
                     (f(p + ey) - f(p - ey)) / (2 * hh)], axis=-1)


def distance_to_panels(p, q1, q2):
    """(P,) distance from each target to the nearest panel."""
    x, y, length = local_coords(p, q1, q2)
    s = np.clip(x, 0, length)
    return np.min(np.hypot(x - s, y), axis=1).astype(float)


def panel_sets(seed):
    """Panel sets exercising every path of the kernels: a closed body
    (chained), a flexed and jittered body, a long wake (chained the other
    way round) and unrelated panels."""
    rng = np.random.default_rng(seed)
    body = clockwise_body(150)
    flexed = clockwise_body(200, rng=rng, jitter=0.5, bend=0.4)
    wq1, wq2 = wake_panels(700, rng)
    rq1, rq2 = random_panels(90, rng)
    return {
        "body": (body[:-1], body[1:]),
        "flexed": (flexed[:-1], flexed[1:]),
        "wake": (wq1, wq2),
        "random": (rq1, rq2),
    }


SETS = ["body", "flexed", "wake", "random"]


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
        order = _spatial_order(mid[:, 0].copy(), mid[:, 1].copy())
        start, stop, skip, centre, radius = _panel_tree(q1[order], q2[order])
    else:
        start, stop, skip, centre, radius = _panel_tree(q1, q2)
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


# --------------------------------------------------------------------------
# Physical checks
# --------------------------------------------------------------------------

def _panel_frame(q1, q2):
    d = q2 - q1
    length = np.hypot(d[:, 0], d[:, 1])
    t = d / length[:, None]
    return t, np.column_stack([-t[:, 1], t[:, 0]]), length


def test_doublet_potential_jumps_by_one_across_the_panel():
    q1, q2 = random_panels(20, np.random.default_rng(30))
    t, n, length = _panel_frame(q1, q2)
    s = np.random.default_rng(31).uniform(0.05, 0.95, 20)
    on = q1 + s[:, None] * (q2 - q1)
    h = 1e-10 * length
    plus = np.diag(kernels.doublet_potential_matrix(on + h[:, None] * n, q1, q2))
    minus = np.diag(kernels.doublet_potential_matrix(on - h[:, None] * n, q1, q2))
    # the angle differs from +-pi by about 2h/(s l) + 2h/((1-s) l) <= 1e-8
    np.testing.assert_allclose(plus, 0.5, atol=1e-8)
    np.testing.assert_allclose(minus, -0.5, atol=1e-8)
    np.testing.assert_allclose(plus - minus, 1.0, atol=2e-8)


@pytest.mark.parametrize("bend", [0.0, 0.5])
def test_closed_clockwise_polygon_doublets_sum_to_minus_one_inside(bend):
    nodes = clockwise_body(150, rng=np.random.default_rng(32), jitter=0.5, bend=bend)
    q1, q2 = nodes[:-1], nodes[1:]
    inside = np.array([[0.05, 0.0], [0.02, 0.001], [0.08, -0.0005], [0.0005, 0.0]])
    if bend:
        inside = inside[[0, 1, 3]]
    outside = np.array([[0.05, 0.05], [-0.01, 0.0], [0.5, 0.3], [30.0, -2.0], [0.05, -0.0061]])
    ones = np.ones(q1.shape[0])
    # sum of signed angles: -2 pi inside (clockwise), 0 outside; rounding only
    matrix = kernels.doublet_potential_matrix
    np.testing.assert_allclose(matrix(inside, q1, q2).sum(axis=1), -1.0, atol=1e-13)
    np.testing.assert_allclose(matrix(outside, q1, q2).sum(axis=1), 0.0, atol=1e-13)
    np.testing.assert_allclose(kernels.doublet_potential_sum(inside, q1, q2, ones), -1.0, atol=1e-13)
    np.testing.assert_allclose(kernels.doublet_potential_sum(outside, q1, q2, ones), 0.0, atol=1e-13)


def test_source_velocity_normal_jump_equals_strength():
    q1, q2 = random_panels(15, np.random.default_rng(33))
    t, n, length = _panel_frame(q1, q2)
    sigma = np.random.default_rng(34).uniform(0.5, 2.0, 15)
    on = 0.5 * (q1 + q2)
    h = 1e-10 * length
    for j in range(15):
        one = (q1[j:j + 1], q2[j:j + 1], sigma[j:j + 1])
        vp = kernels.source_velocity_sum(on[j:j + 1] + h[j] * n[j], *one)[0]
        vm = kernels.source_velocity_sum(on[j:j + 1] - h[j] * n[j], *one)[0]
        # normal component: +sigma/2 above, -sigma/2 below; tangential continuous
        assert (vp - vm) @ n[j] == pytest.approx(sigma[j], rel=1e-8)
        assert vp @ n[j] == pytest.approx(0.5 * sigma[j], rel=1e-8)
        assert abs((vp - vm) @ t[j]) < 1e-8 * sigma[j]


def test_doublet_panel_velocity_equals_two_end_vortices():
    q1, q2 = random_panels(8, np.random.default_rng(35))
    rng = np.random.default_rng(36)
    for j in range(8):
        a, b = q1[j:j + 1], q2[j:j + 1]
        p = targets_around(a, b, rng, n_near=20, n_far=20)
        dist = distance_to_panels(p, a, b)
        p, dist = p[dist > 1e-3 * np.hypot(*(b - a)[0])], dist[dist > 1e-3 * np.hypot(*(b - a)[0])]
        grad = fd_gradient(lambda x: kernels.doublet_potential_matrix(x, a, b)[:, 0], p, 1e-4 * dist)
        vort = kernels.vortex_velocity_sum(p, np.vstack([b, a]), np.array([1.0, -1.0]), 0.0)
        # central differences at h = 1e-4 d: ~1e-8 relative
        np.testing.assert_allclose(grad, vort, rtol=1e-6, atol=1e-6 * np.max(np.abs(vort)))


def test_rankine_core_solid_body_inside_potential_outside_continuous():
    eps = 0.01
    gamma = 2.5
    x = np.array([[0.3, -0.2]])
    ang = np.random.default_rng(37).uniform(0, TWO_PI, 50)
    e = np.column_stack([np.cos(ang), np.sin(ang)])
    for r in [0.1 * eps, 0.5 * eps, 0.99 * eps]:
        d = (x + r * e) - x  # the offsets as represented
        v = kernels.vortex_velocity_sum(x + r * e, x, np.array([gamma]), eps)
        expect = gamma / (TWO_PI * eps**2) * np.column_stack([-d[:, 1], d[:, 0]])
        np.testing.assert_allclose(v, expect, rtol=1e-13)  # solid-body rotation
        np.testing.assert_allclose(np.hypot(*v.T), gamma * r / (TWO_PI * eps**2), rtol=1e-11)
    for r in [1.01 * eps, 3 * eps, 100 * eps]:
        d = (x + r * e) - x
        v = kernels.vortex_velocity_sum(x + r * e, x, np.array([gamma]), eps)
        expect = gamma / (TWO_PI * np.hypot(*d.T) ** 2)[:, None] * np.column_stack([-d[:, 1], d[:, 0]])
        np.testing.assert_allclose(v, expect, rtol=1e-13)  # 1/r
        np.testing.assert_allclose(np.hypot(*v.T), gamma / (TWO_PI * r), rtol=1e-11)
    v_in = kernels.vortex_velocity_sum(x + eps * (1 - 1e-12) * e, x, np.array([gamma]), eps)
    v_out = kernels.vortex_velocity_sum(x + eps * (1 + 1e-12) * e, x, np.array([gamma]), eps)
    np.testing.assert_allclose(v_in, v_out, rtol=1e-11)  # continuous at r = eps
    np.testing.assert_allclose(np.hypot(*v_out.T), gamma / (TWO_PI * eps), rtol=1e-11)
    centre = kernels.vortex_velocity_sum(x, x, np.array([gamma]), eps)
    assert np.all(centre == 0.0)


def test_source_panel_flux_out_of_a_closed_body():
    """Unit sources on a closed loop: the outward flux through a large circle
    is the total strength sum(sigma l) (mass conservation)."""
    nodes = clockwise_body(100, rng=np.random.default_rng(38), jitter=0.5)
    q1, q2 = nodes[:-1], nodes[1:]
    sigma = np.random.default_rng(39).uniform(0.5, 1.5, 100)
    _, _, length = _panel_frame(q1, q2)
    ang = (np.arange(2000) + 0.5) * TWO_PI / 2000
    radius = 0.2
    e = np.column_stack([np.cos(ang), np.sin(ang)])
    v = kernels.source_velocity_sum(np.array([0.05, 0.0]) + radius * e, q1, q2, sigma)
    flux = np.sum(np.einsum("ij,ij->i", v, e)) * radius * TWO_PI / 2000
    # midpoint rule on a periodic analytic integrand: spectrally accurate
    assert flux == pytest.approx(np.sum(sigma * length), rel=1e-12)


if HAVE_HYPOTHESIS:
    coords = st.floats(-1.0, 1.0, allow_nan=False)

    @settings(max_examples=60, deadline=None)
    @given(ax=coords, ay=coords, bx=coords, by=coords, s=st.floats(0.05, 0.95),
           log_h=st.floats(-9, -1), sigma=st.floats(0.1, 10.0))
    def test_property_jumps_across_a_random_panel(ax, ay, bx, by, s, log_h, sigma):
        q1 = np.array([[ax, ay]])
        q2 = np.array([[bx, by]])
        if not np.hypot(bx - ax, by - ay) > 1e-3:
            return
        t, n, length = _panel_frame(q1, q2)
        on = q1 + s * (q2 - q1)
        h = 10.0**log_h * length[0]
        side = np.vstack([on + h * n, on - h * n])
        phi = kernels.doublet_potential_matrix(side, q1, q2)[:, 0]
        # potential jump 1 up to the angle the panel ends subtend
        bound = 1.01 * 2 * h / (min(s, 1 - s) * length[0]) / np.pi + 1e-14
        assert abs(phi[0] - phi[1] - 1.0) <= bound
        assert phi[0] > 0 > phi[1]
        v = kernels.source_velocity_sum(side, q1, q2, np.array([sigma]))
        assert abs((v[0] - v[1]) @ n[0] - sigma) <= sigma * bound

    @settings(max_examples=40, deadline=None)
    @given(seed=st.integers(0, 2**32 - 1), n=st.integers(20, 300),
           far=st.floats(1.5, 1e3 if EXTENDED else 2.0))
    def test_property_source_velocity_sum_random_chains(seed, n, far):
        rng = np.random.default_rng(seed)
        nodes = clockwise_body(n, rng=rng, jitter=0.8, bend=rng.uniform(-0.6, 0.6))
        q1, q2 = nodes[:-1], nodes[1:]
        p = targets_around(q1, q2, rng, n_near=20, n_far=40, far=far)
        sigma = rng.normal(size=n)
        terms = sigma[None, :, None] * ref_source_velocity(p, q1, q2)
        out = kernels.source_velocity_sum(p, q1, q2, sigma)
        scale = np.hypot(terms[..., 0], terms[..., 1]).sum(axis=1)
        assert np.max(np.hypot(*(out - terms.sum(axis=1)).T) / scale) < TOL
        mu = rng.normal(size=n)
        dterms = mu * ref_doublet_potential(p, q1, q2)
        dout = kernels.doublet_potential_sum(p, q1, q2, mu)
        assert np.max(np.abs(dout - dterms.sum(axis=1)) / np.abs(dterms).sum(axis=1)) < TOL


def test_update_panel_potentials_refreshes_exactly_the_cross_group_entries():
    """Entries between different groups (or touching a group < 0) equal the
    full matrices; entries within one group are left untouched."""
    from flexfin.kernels import panel_potential_matrices, update_panel_potentials
    rng = np.random.default_rng(7)
    theta = np.linspace(0, 2 * np.pi, 41)
    nodes = np.column_stack([np.cos(theta), 0.3 * np.sin(theta)]) + 0.01 * rng.standard_normal((41, 2))
    nodes[-1] = nodes[0]
    q1, q2 = nodes[:-1], nodes[1:]
    targets = 0.5 * (q1 + q2) * 0.97
    group = np.repeat(np.array([0, 1, 2, 3]), 10).astype(np.int64)
    group[[9, 10]] = -1
    d_full, s_full = panel_potential_matrices(targets, q1, q2)
    d = np.full_like(d_full, 7.0)
    s = np.full_like(s_full, 7.0)
    update_panel_potentials(targets, q1, q2, group, d, s)
    same = (group[:, None] == group[None, :]) & (group[:, None] >= 0)
    assert np.all(d[same] == 7.0) and np.all(s[same] == 7.0)
    assert np.allclose(d[~same], d_full[~same], rtol=0, atol=1e-13)
    assert np.allclose(s[~same], s_full[~same], rtol=0, atol=1e-13)


def test_the_update_by_row_shares_from_two_threads_is_the_one_call_update():
    """update_panel_potential_rows over any split of the rows, and
    fluid.PanelMethod.update_block_rows's RowShare claimed by two threads
    at once, give the one-call update's entries bit for bit (each row the
    same loops), every row once."""
    import threading

    from flexfin.fluid.panel_method import RowShare
    from flexfin.kernels import update_panel_potential_rows, update_panel_potentials
    rng = np.random.default_rng(9)
    theta = np.linspace(0, 2 * np.pi, 61)
    nodes = np.column_stack([np.cos(theta), 0.2 * np.sin(theta)]) + 0.01 * rng.standard_normal((61, 2))
    nodes[-1] = nodes[0]
    q1, q2 = nodes[:-1], nodes[1:]
    targets = 0.5 * (q1 + q2) * 0.98
    group = np.repeat(np.array([0, 1, 2]), 20).astype(np.int64)
    group[[19, 20, 39, 40]] = -1
    ref_d, ref_s = np.full((60, 60), 3.0), np.full((60, 60), 3.0)
    update_panel_potentials(targets, q1, q2, group, ref_d, ref_s)
    d, s = np.full((60, 60), 3.0), np.full((60, 60), 3.0)
    for i0, i1 in ((0, 7), (7, 8), (8, 41), (41, 60)):
        update_panel_potential_rows(targets, q1, q2, group, d, s, i0, i1)
    assert np.array_equal(d, ref_d) and np.array_equal(s, ref_s)
    share = RowShare(60, 7)
    claimed = []

    def work():
        while (rows := share.claim()) is not None:
            claimed.append(rows)
            update_panel_potential_rows(targets, q1, q2, group, d2, s2, *rows)
            share.finish(rows)

    d2, s2 = np.full((60, 60), 3.0), np.full((60, 60), 3.0)
    helpers = [threading.Thread(target=work) for _ in range(2)]
    for h in helpers:
        h.start()
    for h in helpers:
        h.join()
    assert sorted(claimed) == [(i, min(i + 7, 60)) for i in range(0, 60, 7)]
    assert np.array_equal(d2, ref_d) and np.array_equal(s2, ref_s)
    assert share.claim() is None
    share.wait()  # every row reported done: returns at once
    failed = RowShare(10, 4)
    failed.claim()
    failed.fail(ValueError("a row failed"))
    assert failed.claim() is None
    with pytest.raises(ValueError, match="a row failed"):
        failed.wait()


def test_update_panel_potentials_on_panels_that_do_not_chain():
    """Runs whose panels do not meet end to end (groups 0 and 2 here) take
    the panel-by-panel path, a chained run (group 1) the vectorized one:
    the entries between groups equal the full matrices in both, those
    within a group stay untouched."""
    from flexfin.kernels import panel_potential_matrices, update_panel_potentials
    rng = np.random.default_rng(8)
    q1 = rng.uniform(-1.0, 1.0, size=(30, 2))
    q2 = q1 + rng.normal(scale=0.2, size=(30, 2))
    q1[10:20] = np.cumsum(rng.normal(scale=0.1, size=(10, 2)), axis=0)
    q2[10:19] = q1[11:20]
    targets = 0.5 * (q1 + q2) + rng.normal(scale=0.01, size=(30, 2))
    group = np.repeat(np.array([0, 1, 2]), 10).astype(np.int64)
    ref_d, ref_s = panel_potential_matrices(targets, q1, q2)
    d, s = np.zeros((30, 30)), np.zeros((30, 30))
    update_panel_potentials(targets, q1, q2, group, d, s)
    same = group[:, None] == group[None, :]
    assert np.allclose(d[~same], ref_d[~same], rtol=0, atol=1e-13)
    assert np.allclose(s[~same], ref_s[~same], rtol=0, atol=1e-13)
    assert np.all(d[same] == 0.0) and np.all(s[same] == 0.0)


def test_the_vectorizable_logarithm_is_libms_to_rounding():
    """kernels.panels._log_inplace (the influence update's log r^2) within
    2.5e-16 of math.log (relative, absolute near x = 1) from the floor
    1e-300 to 1e300, at the mantissa's halving point sqrt 2 and at 1."""
    import math

    from flexfin.kernels.panels import _log_inplace
    rng = np.random.default_rng(3)
    x = np.concatenate([np.exp(rng.uniform(-690.0, 690.0, 20000)),
                        1.0 + rng.uniform(-1e-3, 1e-3, 2000),
                        [1e-300, 1.0, math.sqrt(2.0), np.nextafter(math.sqrt(2.0), 2.0),
                         np.nextafter(math.sqrt(2.0), 0.0), 2.0, 0.5, 1e300]])
    ref = np.array([math.log(v) for v in x])
    out = x.copy()
    _log_inplace(out, np.empty(x.size, dtype=np.int64), x.size)
    assert np.all(np.abs(out - ref) <= 2.5e-16 * np.maximum(np.abs(ref), 1.0))


def test_the_panels_across_a_polygon_are_those_of_the_vectorized_test():
    """kernels.panels_across_loop (cut_correction's search, one compiled
    pass) against near_wake's all-pairs numpy test: random segments about
    a thin ellipse, with zero strengths, horizontal segments and segments
    whose boxes miss the body's among them; the same indices."""
    from flexfin.fluid.near_wake import _cross_loop

    rng = np.random.default_rng(21)
    th = np.linspace(0.0, 2.0 * np.pi, 300, endpoint=False)
    loop = np.column_stack([np.cos(th), 0.1 * np.sin(th)])
    q1 = rng.uniform(-2.0, 2.0, size=(4000, 2)) * [1.0, 0.3]
    q2 = q1 + rng.normal(scale=0.6, size=(4000, 2))
    q2[::17, 1] = q1[::17, 1]  # horizontal: left alone
    mu = rng.normal(size=4000)
    mu[::13] = 0.0  # no strength: left alone
    lo, hi = loop.min(axis=0), loop.max(axis=0)
    boxes = (np.all(np.minimum(q1, q2) <= hi, axis=1) & np.all(np.maximum(q1, q2) >= lo, axis=1)
             & (mu != 0.0) & (q1[:, 1] != q2[:, 1]))
    near = np.flatnonzero(boxes)
    expected = near[_cross_loop(q1[near], q2[near], loop)]
    found = kernels.panels_across_loop(q1, q2, mu, loop)
    assert 100 < expected.size < near.size  # crossing, and box-overlapping but not crossing
    assert np.array_equal(found, expected)
    assert kernels.panels_across_loop(q1[:0], q2[:0], mu[:0], loop).size == 0


def test_the_fmm_near_field_of_doublet_panels_is_the_exact_angle_sum():
    """near._near_doublets and _near_doublets_gradient (targets innermost,
    the series angle where a panel is far, atan2 where not) against the
    panel-by-panel atan2 sums and end-vortex velocities: targets far from,
    next to, behind and on the line of short and long panels."""
    import math

    from flexfin.kernels import near
    rng = np.random.default_rng(12)
    q1 = rng.uniform(-1.0, 1.0, size=(40, 2))
    q2 = q1 + rng.normal(scale=0.05, size=(40, 2))
    q2[:5] = q1[:5] + rng.normal(scale=1.0, size=(5, 2))  # long panels: near angles
    mu = rng.normal(size=40)
    targets = np.vstack([rng.uniform(-1.5, 1.5, size=(40, 2)),
                         0.5 * (q1[:4] + q2[:4]),  # on a panel's line, between its ends
                         2.0 * q2[4:8] - q1[4:8]])  # on the line, beyond an end
    ref = np.zeros(targets.shape[0])
    ref_grad = np.zeros(targets.shape[0], dtype=complex)
    for i, (px, py) in enumerate(targets):
        for j in range(40):
            r1 = q1[j] - (px, py)
            r2 = q2[j] - (px, py)
            ref[i] += mu[j] * math.atan2(r1[0] * r2[1] - r1[1] * r2[0], r1 @ r2)
            z = complex(px, py)
            ref_grad[i] += -mu[j] / (2 * math.pi) * (1 / (z - complex(*q1[j])) - 1 / (z - complex(*q2[j])))
    ref /= 2 * math.pi
    for lo, hi in ((0, 44), (44, 48)):
        out = np.zeros(targets.shape[0], dtype=complex)
        dout = np.zeros(targets.shape[0], dtype=complex)
        near._near_doublets(targets, lo, hi, q1, q2, mu, 0, 40, np.empty((6, 48)), out)
        assert np.allclose(out.imag[lo:hi], ref[lo:hi], rtol=0, atol=1e-14)
        out[:] = 0.0
        near._near_doublets_gradient(targets, lo, hi, q1, q2, mu, 0, 40, np.empty((6, 48)), out,
                                    dout)
        assert np.allclose(out.imag[lo:hi], ref[lo:hi], rtol=0, atol=1e-14)
        assert np.allclose(dout[lo:hi], ref_grad[lo:hi], rtol=1e-12, atol=1e-12)


def _rankine_pairs(pos, gamma, eps):
    """Reference: (n, 2) velocity times 2 pi of Rankine vortices on each
    other, pair by pair in NumPy (a vortex on itself: nothing)."""
    d = pos[:, None, :] - pos[None, :, :]
    r2 = np.einsum("ijk,ijk->ij", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(r2 > 0.0, gamma[None, :] / np.maximum(r2, eps * eps), 0.0)
    return np.column_stack([-(w * d[:, :, 1]).sum(axis=1), (w * d[:, :, 0]).sum(axis=1)])


@pytest.mark.parametrize("eps", [0.0, 0.02])
def test_the_rollup_near_field_leaves_on_themselves_and_on_each_other(eps):
    """near._leaf_pairs (every vortex on the whole leaf, padded to
    near._LANES with far points of no strength) and _cross_pairs (each pair
    once, both ways) against pair-by-pair sums, for leaves of every size
    up to the FMM's 48 (padded or not), cores that cover neighbours, and a
    core of zero (no 0 / 0 at a vortex itself)."""
    from flexfin.kernels import fmm, near

    rng = np.random.default_rng(3)
    pos = rng.uniform(-0.1, 0.1, size=(96, 2))
    gamma = rng.normal(size=96)
    for n in (1, 3, 4, 37, 38, fmm._FMM_LEAF):
        leaf = slice(48, 48 + n)
        ref = _rankine_pairs(pos[leaf], gamma[leaf], eps)
        acc = np.zeros((96, 2))
        near._leaf_pairs(pos, gamma, 48, 48 + n, eps * eps, np.empty((5, fmm._FMM_LEAF)), acc)
        scale = np.abs(ref).max()
        assert np.all(np.isfinite(acc))
        assert np.allclose(acc[leaf], ref, rtol=0, atol=1e-13 * scale)
        assert not acc[:48].any() and not acc[48 + n:].any()
        for m in (1, 5, 48):  # a second leaf before it
            both = np.r_[0:m, 48:48 + n]
            ref = _rankine_pairs(pos[both], gamma[both], eps)
            ref -= np.vstack([_rankine_pairs(pos[:m], gamma[:m], eps),
                              _rankine_pairs(pos[leaf], gamma[leaf], eps)])
            acc = np.zeros((96, 2))
            near._cross_pairs(pos, gamma, 48, 48 + n, 0, m, eps * eps,
                              np.full((5, fmm._FMM_LEAF), np.nan), acc)
            assert np.allclose(acc[both], ref, rtol=0, atol=1e-13 * np.abs(ref).max())
            assert not acc[m:48].any() and not acc[48 + n:].any()


def test_the_local_series_at_a_leaf_by_horner_across_the_targets():
    """fmm._evaluate_local (Horner's rule, the loop over the targets
    innermost) gives the polynomial sum_l b_l u^l and its derivative at
    each target to rounding, added to what was there."""
    from flexfin.kernels import fmm

    rng = np.random.default_rng(8)
    targets = rng.uniform(-0.2, 0.2, size=(45, 2))
    b = rng.normal(size=24) + 1j * rng.normal(size=24)
    u = targets[:, 0] - 0.03 + 1j * (targets[:, 1] + 0.01)
    for p in (1, 2, 24):
        ref = np.polyval(b[:p][::-1], u)
        dref = np.polyval(np.polyder(b[:p][::-1]), u) if p > 1 else 0 * u
        out = np.ones(45, dtype=complex)
        dout = np.ones(45, dtype=complex)
        fmm._evaluate_local(targets, 2, 45, 0.03, -0.01, b, p, np.empty((6, 48)), out, dout)
        assert np.allclose(out[2:], 1 + ref[2:], rtol=1e-14, atol=1e-14 * np.abs(ref).max())
        assert np.allclose(dout[2:], 1 + dref[2:], rtol=1e-14, atol=1e-13 * np.abs(dref).max() + 1e-14)
        assert np.all(out[:2] == 1) and np.all(dout[:2] == 1)
        # without the derivative: the same values, bit for bit
        alone = np.zeros(45, dtype=complex)
        with_derivative = np.zeros(45, dtype=complex)
        fmm._evaluate_local(targets, 0, 45, 0.03, -0.01, b, p, np.empty((6, 48)), alone,
                            np.empty(0, dtype=complex))
        fmm._evaluate_local(targets, 0, 45, 0.03, -0.01, b, p, np.empty((6, 48)),
                            with_derivative, np.zeros(45, dtype=complex))
        assert np.array_equal(alone, with_derivative)
