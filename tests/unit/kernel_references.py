"""Geometry and NumPy references shared by the kernel tests (test_kernels*.py):
panel sets, closed forms in extended precision, quadrature and finite
differences written from the formulas, independent of the kernels' algebra
(the references and tolerances are described in test_kernels.py)."""

from __future__ import annotations

import numpy as np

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
