"""The leading-edge suction parameter (LESP) of a panel solution.

Ramesh, Gopalarathnam, Granlund, Ol & Edwards (J. Fluid Mech. 751, 2014)
govern leading-edge vortex shedding by the LESP, which in unsteady
thin-aerofoil theory is A_0, the coefficient of the leading-edge
singularity of the bound vorticity,

    gamma(theta) = 2 U [A_0 (1 + cos theta) / sin theta + sum_n A_n sin(n theta)],
    x = (c / 2)(1 - cos theta),

so that near the leading edge the thin plate's surface speeds are
u = U (1 +- A_0 sqrt(c / x)) (upper +, lower -): the square-root flow around
the edge, whose suction force is pi rho c U^2 A_0^2 per unit span.

**Panel-method form.**  A section with a rounded nose (radius r << c) has
no singularity: the square-root flow turns round the nose.  Matching the
nose's local flow to the outer thin-aerofoil flow (the parabola y^2 = 2 r x
in the map z = zeta^2 / 2 has the exact solution
q = U (xi + A_0 sqrt(2 c)) / sqrt(xi^2 + r), y = xi sqrt(r)) gives the slip
speed at the nose's vertex, the section's foremost point on the chord line,

    q_LE = A_0 U sqrt(2 c / r):

proportional to A_0, with a factor that depends on the nose's shape only.
flexfin therefore defines

    LESP = q_LE / (kappa U),                                            (L1)

q_LE [m/s] the slip speed (fluid velocity minus the body's, along the
surface tangent, positive from the lower surface round the nose to the
upper one) at the leading-edge node, the inverse-distance mean of the two
panels that meet there, U the stream speed, and kappa the section's own
factor, from one steady solve of the same panels in a unit cross-flow
(thin-aerofoil theory: A_0 = alpha in steady flow at incidence alpha):

    kappa = q_LE(steady, incidence alpha) / (U alpha).                  (L2)

For a thin plate LESP is A_0 (checked against Theodorsen's A_0 in
``tests/validation/test_lesp.py``); for a NACA section kappa is near
sqrt(2 c / r) (r = 1.1019 t^2 c).  The same nose inner flow is quasi-steady
on the scale r / U, so (L1) holds in unsteady flow with the same kappa.
Positive LESP: flow round the leading edge from below (incidence nose up).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flexfin import kernels
from flexfin.fluid.surface_flow import FluidSolution, surface_loads
from flexfin.foil.body import BodyState
from flexfin.kernels.panels import _atan2

# Far, old leading-edge vortices are merged pairwise (amalgamate): both
# farther than AMALGAMATE_DISTANCE chords from the chord line, closer to
# each other than AMALGAMATE_SPREAD times that distance.
AMALGAMATE_DISTANCE = 0.3
AMALGAMATE_SPREAD = 0.1

# Free leading-edge vortices are kept at least this many of their nearest
# panel's lengths off the surface (LeadingEdgeShedding.stand_off).
STAND_OFF = 1.0

# The steady calibration's wake: one straight panel this many chords long
# behind the trailing edge (its far-end vortex's velocity at the nose is
# 1 / (2 pi 1e4) of the bound vortex's: below 2e-5 of kappa).
_STEADY_WAKE_CHORDS = 1.0e4


def leading_edge_index(n_panels: int) -> int:
    """Node index of the leading edge (panels n - 1 and n meet there, n = N/2:
    :mod:`flexfin.foil.geometry`, the lower surface runs forward to it)."""
    return n_panels // 2


def leading_edge_slip(body: BodyState, sol: FluidSolution) -> float:
    """q_LE [m/s] of (L1): the slip speed at the leading-edge node, the two
    adjacent panels' tangential slip (v - v_body) . t interpolated to the
    node by their half lengths (their mid-points lie l/2 either side)."""
    return _edge_slip(sol.velocity, body.panel_vel, body.tangent, body.length,
                      leading_edge_index(body.length.size))


@njit(cache=True, nogil=True, error_model="numpy")
def _edge_slip(v, w, t, length, n):
    """:func:`leading_edge_slip` of the velocities ``v`` at the panels
    (N, 2), the panels' own ``w``, tangents ``t`` and lengths, the leading
    edge at node ``n``: (v - w) . t at panels n - 1 and n (as
    einsum("ij,ij->i") forms it for one row) taken to the node."""
    q0 = (v[n - 1, 0] - w[n - 1, 0]) * t[n - 1, 0] + (v[n - 1, 1] - w[n - 1, 1]) * t[n - 1, 1]
    q1 = (v[n, 0] - w[n, 0]) * t[n, 0] + (v[n, 1] - w[n, 1]) * t[n, 1]
    return _to_node(length, n, q0, q1)


@njit(cache=True, inline="always", error_model="numpy")
def _to_node(length, n, q0, q1):
    """The leading-edge node's value of q0 (panel n - 1) and q1 (panel n),
    interpolated by the two panels' half lengths."""
    l0, l1 = length[n - 1], length[n]
    return (q0 * l1 + q1 * l0) / (l0 + l1)


def steady_slip_factor(body: BodyState) -> float:
    """kappa of (L2) for the panels of ``body`` (placed at rest, chord along
    +x): the steady flow in the unit cross-flow (0, 1) m/s with the Kutta
    panel along +x (a straight wake, ``_STEADY_WAKE_CHORDS`` long) and the
    explicit Kutta condition, q_LE of that flow per unit incidence."""
    colloc, q1, q2 = body.colloc, body.nodes[:-1], body.nodes[1:]
    doublet, source = kernels.panel_potential_matrices(colloc, q1, q2)
    chord = float(np.ptp(body.nodes[:, 0]))
    te = body.nodes[0]
    kutta = kernels.doublet_potential_matrix(
        colloc, te[None, :], (te + np.array([_STEADY_WAKE_CHORDS * chord, 0.0]))[None, :])[:, 0]
    e = np.zeros(body.length.size)
    e[-1], e[0] = 1.0, -1.0
    cross = np.array([0.0, 1.0])
    sigma = -body.normal @ cross
    mu = np.linalg.solve(doublet + np.outer(kutta, e), -(source @ sigma))
    sol = surface_loads(body, mu, sigma, float(mu[-1] - mu[0]), np.zeros_like(mu), cross, 1.0)
    return leading_edge_slip(body, sol)


def lesp(body: BodyState, sol: FluidSolution, kappa: float, speed: float) -> float:
    """LESP (L1) of one solution: q_LE / (kappa U), U = ``speed`` [m/s]."""
    return leading_edge_slip(body, sol) / (kappa * speed)


def potential_slip(body: BodyState, mu: np.ndarray, freestream: np.ndarray,
                   cut: bool) -> float:
    """q_LE [m/s] of :func:`leading_edge_slip` from the surface potential
    alone, (U + d mu/ds t + sigma n - v) . t = (U - v) . t + d mu/ds at the
    two panels (``cut``: d mu/ds one-sided there, the shedding foil's), for
    the decision to shed before the step's loads are formed."""
    return _potential_slip(mu, body.panel_vel, body.tangent, body.length,
                           float(freestream[0]), float(freestream[1]),
                           leading_edge_index(body.length.size), cut)


@njit(cache=True, nogil=True, error_model="numpy")
def _potential_slip(mu, w, t, length, u0, u1, n, cut):
    """:func:`potential_slip` on the arrays (the stream (u0, u1), the
    leading edge at node ``n``)."""
    d0, d1 = _edge_derivative(length, mu, n, cut)
    q0 = (u0 - w[n - 1, 0]) * t[n - 1, 0] + (u1 - w[n - 1, 1]) * t[n - 1, 1] + d0
    q1 = (u0 - w[n, 0]) * t[n, 0] + (u1 - w[n, 1]) * t[n, 1] + d1
    return _to_node(length, n, q0, q1)


@njit(cache=True, inline="always", error_model="numpy")
def _edge_derivative(length, v, n, cut):
    """d v/ds at the two panels n - 1 and n that meet at the leading edge
    (node n), as :func:`surface_derivative` takes it on the whole surface,
    the same operations on scalars: the three-point difference on the
    mid-points' arc lengths, or with the cut the one-sided parabola through
    each panel and the two behind it on its side of the node."""
    l0, l1, l2 = length[n - 3], length[n - 2], length[n - 1]
    l3, l4, l5 = length[n], length[n + 1], length[n + 2]
    v0, v1, v2 = v[n - 3], v[n - 2], v[n - 1]
    v3, v4, v5 = v[n], v[n + 1], v[n + 2]
    if cut:
        a, b = 0.5 * (l0 + l1), 0.5 * (l1 + l2)
        ab = a + b
        d0 = -_one_sided_at(-ab, -a, -0.0, v2, v1, v0)
        a, b = 0.5 * (l3 + l4), 0.5 * (l4 + l5)
        return d0, _one_sided_at(0.0, a, a + b, v3, v4, v5)
    s1 = 0.5 * (l0 + l1)
    s2 = s1 + 0.5 * (l1 + l2)
    s3 = s2 + 0.5 * (l2 + l3)
    s4 = s3 + 0.5 * (l3 + l4)
    return (_central(s2 - s1, s3 - s2, v1, v2, v3),
            _central(s3 - s2, s4 - s3, v2, v3, v4))


@njit(cache=True, inline="always", error_model="numpy")
def _one_sided_at(s0, s1, s2, f0, f1, f2):
    """``surface_flow._one_sided`` on scalars: the derivative at s0 of the
    parabola through (s0, f0), (s1, f1), (s2, f2)."""
    h1 = s1 - s0
    h2 = s2 - s0
    return (-(h1 + h2) / (h1 * h2) * f0 + h2 / (h1 * (h2 - h1)) * f1
            - h1 / (h2 * (h2 - h1)) * f2)


@njit(cache=True, inline="always", error_model="numpy")
def _central(hm, hp, f0, f1, f2):
    """The three-point derivative at the middle point of spacings hm, hp
    (:func:`surface_derivative`'s interior formula)."""
    return (-hp / (hm * (hm + hp)) * f0 + (hp - hm) / (hm * hp) * f1
            + hm / (hp * (hm + hp)) * f2)


def leading_edge_slip_response(body: BodyState, dmu: np.ndarray) -> float:
    """dq_LE [m/s]: the change of :func:`leading_edge_slip` when the surface
    potential changes by ``dmu`` (N,) [m^2/s] and nothing else does (the
    slip is (U + d mu/ds t + sigma n - v) . t: affine in mu, its part in mu
    the tangential d mu/ds, taken one-sided at the leading edge's cut)."""
    return _slip_response(body.length, dmu, leading_edge_index(body.length.size))


@njit(cache=True, nogil=True, error_model="numpy")
def _slip_response(length, dmu, n):
    """:func:`leading_edge_slip_response` on the arrays."""
    d0, d1 = _edge_derivative(length, dmu, n, np.bool_(True))
    return _to_node(length, n, d0, d1)


# ---------------------------------------------------------------------------
# Shedding: the leading-edge wake
# ---------------------------------------------------------------------------
#
# The shed vorticity is a second chain of doublet panels, attached at the
# leading-edge node as the trailing-edge wake is at the trailing edge
# (:class:`flexfin.fluid.wake.Wake`, the same storage): its attached panel
# runs from the leading edge to the release point and carries the whole
# shed circulation so far, mu_A; each older panel keeps the strength it had
# when it was freed, so that a node's vortex (the difference of the
# strengths of its two panels) is the circulation shed at one step.  A
# doublet sheet has no net circulation: the body's surface potential jumps
# by mu_A at the leading edge (its node vortex cancels the attached panel's
# end vortex there), so body + trailing-edge wake + leading-edge vortices
# carry zero circulation together (Kelvin) by construction.


# outward_cut_potential: targets in groups of _GROUP; a vortex farther than
# _FAR_RADII group radii from a group's centre is summed there by
# _SERIES_TERMS terms of a series (ratio at most 1 / _FAR_RADII).
_GROUP = 16
_FAR_RADII = 3.0
_SERIES_TERMS = 26


@njit(cache=True, nogil=True, error_model="numpy")
def _mid_chunks(mids):
    """(centre (C, 2), radius (C,)) of the chunks of _GROUP consecutive
    panel mid-points (a disc about each chunk's mean holding its points,
    its radius rounded up by a few ulps), for :func:`_nearest_mid`."""
    n = mids.shape[0]
    c_count = (n + _GROUP - 1) // _GROUP
    centre = np.empty((c_count, 2))
    radius = np.empty(c_count)
    for c in range(c_count):
        j0, j1 = c * _GROUP, min(n, (c + 1) * _GROUP)
        cx, cy = 0.0, 0.0
        for j in range(j0, j1):
            cx += mids[j, 0]
            cy += mids[j, 1]
        cx, cy = cx / (j1 - j0), cy / (j1 - j0)
        r2 = 0.0
        for j in range(j0, j1):
            r2 = max(r2, (mids[j, 0] - cx) ** 2 + (mids[j, 1] - cy) ** 2)
        centre[c, 0], centre[c, 1] = cx, cy
        radius[c] = math.sqrt(r2) * (1.0 + 1e-15)
    return centre, radius


@njit(cache=True, nogil=True, error_model="numpy")
def _nearest_mid(px, py, mids, centre, radius):
    """(j, squared distance) of the panel mid-point nearest to (px, py):
    the first j of the smallest squared distance, as a scan of all of
    them finds it.  The chunks (:func:`_mid_chunks`) that cannot hold a
    point nearer than one of the chunk whose centre is nearest are
    skipped (their disc's nearest point farther, with a margin of
    5e-12 of the distances for the rounding of the test, which only
    skips: the answer is the scan's)."""
    c_count = centre.shape[0]
    guess, near2 = 0, np.inf
    for c in range(c_count):
        d2 = (px - centre[c, 0]) ** 2 + (py - centre[c, 1]) ** 2
        if d2 < near2:
            guess, near2 = c, d2
    bound = np.inf
    for j in range(guess * _GROUP, min(mids.shape[0], (guess + 1) * _GROUP)):
        bound = min(bound, (px - mids[j, 0]) ** 2 + (py - mids[j, 1]) ** 2)
    reach = math.sqrt(bound)
    best, jb = np.inf, 0
    for c in range(c_count):
        d2 = (px - centre[c, 0]) ** 2 + (py - centre[c, 1]) ** 2
        if d2 > (radius[c] + reach) ** 2 * (1.0 + 1e-11):
            continue
        for j in range(c * _GROUP, min(mids.shape[0], (c + 1) * _GROUP)):
            d2 = (px - mids[j, 0]) ** 2 + (py - mids[j, 1]) ** 2
            if d2 < best:
                best, jb = d2, j
    return jb, best


@njit(cache=True, nogil=True, error_model="numpy")
def _cut_directions(mids, positions, last_direction):
    """(M, 2) each vortex's cut direction: from the nearest panel mid-point
    to it (the last vortex's: ``last_direction``)."""
    m = positions.shape[0]
    out = np.empty((m, 2))
    centre, radius = _mid_chunks(mids)
    for k in range(m - 1):
        j, best = _nearest_mid(positions[k, 0], positions[k, 1], mids, centre, radius)
        bx, by = positions[k, 0] - mids[j, 0], positions[k, 1] - mids[j, 1]
        norm = math.sqrt(best)
        if norm > 0.0:
            out[k, 0], out[k, 1] = bx / norm, by / norm
        else:
            out[k, 0], out[k, 1] = 1.0, 0.0
    out[m - 1, 0], out[m - 1, 1] = last_direction[0], last_direction[1]
    return out


@njit(cache=True, inline="always", error_model="numpy")
def _cut_angle(px, py, dx, dy):
    """The angle of (px, py) from (-dx, -dy), in (-pi, pi]: its jump on +d."""
    return _atan2(-(dx * py - dy * px), -(dx * px + dy * py))


@njit(cache=True, nogil=True, error_model="numpy")
def outward_cut_potential(targets, mids, positions, gamma, last_direction):
    """(P,) sum_k gamma_k theta_k(x) / (2 pi) at the targets: point vortices
    (counterclockwise positive) each with its branch cut along the ray from
    it straight away from the body, the direction from the nearest of the
    body's panel mid-points ``mids`` to it (the last vortex's along
    ``last_direction``, unit).  theta_k is the angle of x - x_k from the
    ray's opposite, in (-pi, pi]: continuous off the ray, which leaves the
    body's outline near x_k and runs away from it (:func:`_outward_sum`)."""
    return _outward_sum(targets, positions, gamma,
                        _cut_directions(mids, positions, last_direction))


@njit(cache=True, nogil=True, error_model="numpy")
def _outward_sum(targets, positions, gamma, d):
    """:func:`outward_cut_potential` with the cut directions ``d`` (M, 2).

    The targets (collocation points, in order along the surface) are taken
    in groups of _GROUP; a vortex farther than _FAR_RADII group radii R from
    a group's centre c0 is summed there by the continuation of theta_k from
    c0 (its ray runs away from the body and crosses no segment c0-x inside
    it): theta_k(x) = theta_k(c0) + Im log(1 + w u_k), w = x - c0,
    u_k = 1 / (c0 - x_k), |w u_k| <= 1 / _FAR_RADII, so that the far
    vortices give sum_k gamma_k theta_k(c0) + Im sum_n b_n w^n,
    b_n = (-1)^(n+1) / n sum_k gamma_k u_k^n, to the fewest terms p whose
    first one left out is below (1 / _FAR_RADII)^27 / 27 ~ 5e-15 of
    sum |gamma| at the group's largest ratio rho = R / |c0 - x_k|
    (rho^(p+1) / (p + 1) at most that: _SERIES_TERMS = 26 terms at
    rho = 1 / _FAR_RADII, 15 at rho = 0.15); the near ones angle by angle.
    The loops run over independent elements, so that they vectorize: the
    angles at the centre over the vortices, a near vortex's over the
    group's targets (:func:`_near_angles`), the sums b_n over the far
    vortices (:func:`_far_powers`), the series' Horner steps over the
    targets; the angles by :func:`_atan2`."""
    n, m = targets.shape[0], positions.shape[0]
    out = np.zeros(n)
    factor = np.empty(_SERIES_TERMS + 1)  # (-1)^(q+1) / q
    sign = 1.0
    for q in range(1, _SERIES_TERMS + 1):
        factor[q] = sign / q
        sign = -sign
    bound = (1.0 / _FAR_RADII) ** (_SERIES_TERMS + 1) / (_SERIES_TERMS + 1)
    xs, ys = positions[:, 0].copy(), positions[:, 1].copy()
    dx, dy = d[:, 0].copy(), d[:, 1].copy()
    tx, ty = targets[:, 0].copy(), targets[:, 1].copy()
    ex, ey, e2, angle = np.empty(m), np.empty(m), np.empty(m), np.empty(m)  # ex, ey: u_k
    ur, ui, pr, pi_ = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    br, bi = np.zeros(_SERIES_TERMS + 1), np.zeros(_SERIES_TERMS + 1)
    wr, wi, sr, si = np.empty(_GROUP), np.empty(_GROUP), np.empty(_GROUP), np.empty(_GROUP)
    for g0 in range(0, n, _GROUP):
        g1 = min(g0 + _GROUP, n)
        cx, cy = 0.0, 0.0
        for i in range(g0, g1):
            cx += tx[i]
            cy += ty[i]
        cx, cy = cx / (g1 - g0), cy / (g1 - g0)
        radius2 = 0.0
        for i in range(g0, g1):
            radius2 = max(radius2, (tx[i] - cx) ** 2 + (ty[i] - cy) ** 2)
        far2 = _FAR_RADII * _FAR_RADII * radius2
        for k in range(m):
            ax = cx - xs[k]
            ay = cy - ys[k]
            a2 = ax * ax + ay * ay
            e2[k] = a2
            angle[k] = _cut_angle(ax, ay, dx[k], dy[k])
            ex[k] = ax / a2  # u = 1 / (c0 - x_k)
            ey[k] = -ay / a2
        base = 0.0
        n_far = np.int64(0)
        nearest2 = np.inf
        for k in range(m):
            if e2[k] > far2:
                base += gamma[k] * angle[k]
                ur[n_far] = ex[k]
                ui[n_far] = ey[k]
                pr[n_far] = gamma[k]
                pi_[n_far] = 0.0
                n_far += 1
                nearest2 = min(nearest2, e2[k])
            else:
                _near_angles(out[g0:g1], tx[g0:g1], ty[g0:g1], xs[k], ys[k], dx[k], dy[k],
                             gamma[k])
        p = 0
        if n_far > 0:
            rho = math.sqrt(radius2 / nearest2)
            term = rho
            p = 1
            while p < _SERIES_TERMS and term * rho / (p + 1) > bound:
                term *= rho
                p += 1
            _far_powers(ur, ui, pr, pi_, n_far, p, factor, br, bi)
        ng = g1 - g0
        for i in range(ng):
            wr[i] = tx[g0 + i] - cx
            wi[i] = ty[g0 + i] - cy
            sr[i] = 0.0
            si[i] = 0.0
        for q in range(p, 0, -1):
            cr, ci = br[q], bi[q]
            for i in range(ng):
                ar = sr[i] + cr
                ai = si[i] + ci
                sr[i] = ar * wr[i] - ai * wi[i]
                si[i] = ar * wi[i] + ai * wr[i]
        for i in range(ng):
            out[g0 + i] = (out[g0 + i] + base + si[i]) / (2.0 * math.pi)
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _near_angles(out, tx, ty, px, py, dx, dy, gamma):
    """out += gamma theta(x) of the vortex at (px, py), cut along (dx, dy),
    at the targets (tx, ty) (a group's, as views)."""
    for i in range(out.shape[0]):
        out[i] += gamma * _cut_angle(tx[i] - px, ty[i] - py, dx, dy)


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _far_powers(ur, ui, pr, pi_, n_far, p, factor, br, bi):
    """b_q = factor_q sum_f gamma_f u_f^q, q = 1 .. p, into (br, bi) from
    the far vortices' u_f (ur, ui) and gamma_f (pr, with pi_ zero; both
    overwritten by the powers): each sum over the vortices reassociated,
    so that it vectorizes (rounding)."""
    for q in range(1, p + 1):
        acc_r = 0.0
        acc_i = 0.0
        for f in range(n_far):
            xr = pr[f] * ur[f] - pi_[f] * ui[f]
            xi = pr[f] * ui[f] + pi_[f] * ur[f]
            pr[f] = xr
            pi_[f] = xi
            acc_r += xr
            acc_i += xi
        br[q] = factor[q] * acc_r
        bi[q] = factor[q] * acc_i


@njit(cache=True, nogil=True, error_model="numpy")
def _stand_off(points, count, nodes, mids, normals, lengths, factor):
    """Move each of the first ``count`` points that lies closer than
    ``factor`` times its nearest panel's length above that panel's line
    out along its normal to that height (in place).  Only the points in
    the body's bounding box widened by ``factor`` times its longest
    panel are tested (no other can be that close)."""
    reach = factor * np.max(lengths)
    low_x, low_y = np.min(nodes[:, 0]) - reach, np.min(nodes[:, 1]) - reach
    high_x, high_y = np.max(nodes[:, 0]) + reach, np.max(nodes[:, 1]) + reach
    centre, radius = _mid_chunks(mids)
    for k in range(count):
        x, y = points[k, 0], points[k, 1]
        if x < low_x or x > high_x or y < low_y or y > high_y:
            continue
        jb = _nearest_mid(x, y, mids, centre, radius)[0]
        height = (x - mids[jb, 0]) * normals[jb, 0] + (y - mids[jb, 1]) * normals[jb, 1]
        need = factor * lengths[jb]
        if height < need:
            points[k, 0] += (need - height) * normals[jb, 0]
            points[k, 1] += (need - height) * normals[jb, 1]


@njit(cache=True, nogil=True, error_model="numpy")
def _shed_vortex_potential(colloc, mids, normals, lengths, body_nodes, wake_nodes, wake_mu, m,
                           last_direction, factor):
    """((N,) the free vortices' part of :meth:`LeadingEdgeShedding.potential`
    at ``colloc``, (m - 1, 2) the chain's first m - 1 nodes held off the
    body): the nodes copied, the first m - 2 held off the surface as
    :func:`_stand_off` holds them, node k's vortex mu_k - mu_(k-1) (as
    ``Wake.node_vortices`` forms it; node m - 2's the remainder -mu_(m-3)),
    and :func:`outward_cut_potential` of them, each cut direction from the
    nearest mid-point that the stand-off found where it left the node in
    place (the same search, done once)."""
    nodes = wake_nodes[:m - 1].copy()
    gamma = np.empty(m - 1)
    gamma[0] = wake_mu[0]
    for k in range(1, m - 1):
        gamma[k] = wake_mu[k] - wake_mu[k - 1]
    gamma[m - 2] = -wake_mu[m - 3]
    reach = factor * np.max(lengths)
    low_x, low_y = np.min(body_nodes[:, 0]) - reach, np.min(body_nodes[:, 1]) - reach
    high_x, high_y = np.max(body_nodes[:, 0]) + reach, np.max(body_nodes[:, 1]) + reach
    centre, radius = _mid_chunks(mids)
    d = np.empty((m - 1, 2))
    for k in range(m - 2):
        x, y = nodes[k, 0], nodes[k, 1]
        found = False
        if not (x < low_x or x > high_x or y < low_y or y > high_y):
            jb, best = _nearest_mid(x, y, mids, centre, radius)
            height = (x - mids[jb, 0]) * normals[jb, 0] + (y - mids[jb, 1]) * normals[jb, 1]
            need = factor * lengths[jb]
            if height < need:
                nodes[k, 0] += (need - height) * normals[jb, 0]
                nodes[k, 1] += (need - height) * normals[jb, 1]
            else:
                found = True
        if not found:
            jb, best = _nearest_mid(nodes[k, 0], nodes[k, 1], mids, centre, radius)
        bx, by = nodes[k, 0] - mids[jb, 0], nodes[k, 1] - mids[jb, 1]
        norm = math.sqrt(best)
        if norm > 0.0:
            d[k, 0], d[k, 1] = bx / norm, by / norm
        else:
            d[k, 0], d[k, 1] = 1.0, 0.0
    d[m - 2, 0], d[m - 2, 1] = last_direction[0], last_direction[1]
    return _outward_sum(colloc, nodes, gamma, d), nodes


@njit(cache=True, nogil=True, error_model="numpy")
def _amalgamation_pairs(nodes, mu, count, le, te, distance, spread):
    """The first nodes k of the disjoint pairs (k, k + 1) that
    :meth:`LeadingEdgeShedding.amalgamate` merges among the first
    ``count`` nodes of the chain (``nodes``, panel strengths ``mu``; node
    k's vortex mu_k - mu_(k-1)), oldest first; each pair's node k + 1
    moved to the pair's circulation-weighted centroid (in place)."""
    cx, cy = te[0] - le[0], te[1] - le[1]
    length2 = cx * cx + cy * cy
    length = math.sqrt(length2)
    gamma = np.empty(count)
    dist = np.empty(count)
    for k in range(count):
        gamma[k] = mu[k] - (mu[k - 1] if k > 0 else 0.0)
        px, py = nodes[k, 0] - le[0], nodes[k, 1] - le[1]
        along = min(max((px * cx + py * cy) / length2, 0.0), 1.0)
        dist[k] = math.hypot(px - along * cx, py - along * cy)
    chosen = np.empty(count, dtype=np.int64)
    found = 0
    for k in range(count - 1):
        near = min(dist[k], dist[k + 1])
        spacing = math.hypot(nodes[k + 1, 0] - nodes[k, 0], nodes[k + 1, 1] - nodes[k, 1])
        if near > distance * length and gamma[k] * gamma[k + 1] > 0.0 \
                and spacing < spread * near and (found == 0 or k > chosen[found - 1] + 1):
            chosen[found] = k
            found += 1
    for i in range(found):
        k = chosen[i]
        g = gamma[k] + gamma[k + 1]
        nodes[k + 1, 0] = (gamma[k] * nodes[k, 0] + gamma[k + 1] * nodes[k + 1, 0]) / g
        nodes[k + 1, 1] = (gamma[k] * nodes[k, 1] + gamma[k + 1] * nodes[k + 1, 1]) / g
    return chosen[:found].copy()


@njit(cache=True, nogil=True, error_model="numpy")
def _after_rollup(nodes, mu, count, pairs_count, body_nodes, mids, normals, lengths, factor, le,
                  te, distance, spread):
    """What :meth:`LeadingEdgeShedding.advance` does after moving the
    vortices, in one call: :func:`_stand_off` of the first ``count`` nodes
    (in place), the indices of those then inside the body (its nodes' loop),
    and where there are none :func:`_amalgamation_pairs` of the first
    ``pairs_count`` (empty where there are: the merges come first)."""
    _stand_off(nodes, count, body_nodes, mids, normals, lengths, factor)
    found = inside_polygon(nodes[:count], body_nodes[:-1])
    inside = np.flatnonzero(found)
    if inside.size > 0:
        return inside, np.empty(0, dtype=np.int64)
    return inside, _amalgamation_pairs(nodes, mu, pairs_count, le, te, distance, spread)


def release_direction(body: BodyState, sign: float) -> np.ndarray:
    """Unit vector of the attached panel from the leading edge: half-way
    between straight ahead of the chord (-e) and the chord's normal on the
    side the flow turns to (sign of LESP; +: the upper side), 45 deg from
    each, clear of a round nose (whose tangent at the vertex is the normal)."""
    return _release_direction(body.nodes, leading_edge_index(body.length.size), float(sign))


@njit(cache=True, nogil=True, error_model="numpy")
def _release_direction(nodes, n, sign):
    """:func:`release_direction` from the body's ``nodes``, the leading edge
    at node ``n`` (the operations of e = c / |c|, d = -e + sign (-e_y, e_x),
    d / |d| on the two components)."""
    cx, cy = nodes[0, 0] - nodes[n, 0], nodes[0, 1] - nodes[n, 1]
    h = math.hypot(cx, cy)
    ex, ey = cx / h, cy / h
    dx, dy = -ex + sign * -ey, -ey + sign * ex
    h = math.hypot(dx, dy)
    out = np.empty(2)
    out[0], out[1] = dx / h, dy / h
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def inside_polygon(points: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """(P,) whether each point lies inside the closed polygon ``loop`` (K, 2)
    (even-odd ray casting to +x; only the points in its bounding box
    tested).  The edges' crossings are counted without branches (an edge
    that does not span the point's height counts nothing, whatever its
    quotient), so that the loop over the edges vectorizes."""
    found = np.zeros(points.shape[0], dtype=np.bool_)
    k = loop.shape[0]
    ax, ay = loop[:, 0].copy(), loop[:, 1].copy()
    bx, by = np.empty(k), np.empty(k)
    bx[:k - 1], by[:k - 1] = ax[1:], ay[1:]
    bx[k - 1], by[k - 1] = ax[0], ay[0]
    low_x, low_y = ax.min(), ay.min()
    high_x, high_y = ax.max(), ay.max()
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        if px < low_x or px > high_x or py < low_y or py > high_y:
            continue
        crossings = 0
        for j in range(k):
            spans = (ay[j] > py) != (by[j] > py)
            left = px < ax[j] + (py - ay[j]) * (bx[j] - ax[j]) / (by[j] - ay[j])
            crossings += spans & left
        found[i] = crossings % 2 == 1
    return found


def push_outside(points: np.ndarray, body: BodyState, offset: float) -> np.ndarray:
    """``points`` with those inside the body moved to ``offset`` [m] outside
    the surface along the normal of the nearest panel mid-point (a free
    vortex convected into a thick body would break its Dirichlet condition;
    its circulation is kept)."""
    inside = inside_polygon(points, body.nodes[:-1])
    if not inside.any():
        return points
    out = points.copy()
    for i in np.flatnonzero(inside):
        j = int(np.argmin(np.hypot(*(body.mid - points[i]).T)))
        out[i] = body.mid[j] + offset * body.normal[j]
    return out


class LeadingEdgeShedding:
    """The LESP criterion's shedding for one rigid foil (docs/separation.md).

    At every step the flow is solved with the leading-edge wake as it
    stands (its attached panel at the shed circulation so far, mu_A).  Where
    |LESP| exceeds ``critical``, a new vortex is released at the attached
    panel's far end with the strength dGamma that brings |LESP| back to the
    critical value: LESP is affine in dGamma (the release point fixed, the
    panel system linear), so the secant through dGamma = 0 and one trial
    strength gives it exactly,

        dGamma = dGamma_t (s LESP_crit - LESP(0)) / (LESP(dGamma_t) - LESP(0)),
        s = sign LESP(0),

    and the step's surface potential is mu(0) + (dGamma / dGamma_t)
    (mu(dGamma_t) - mu(0)) (two solves instead of one).  The attached panel
    lies along :func:`release_direction`, 0.5 max(|q_LE|, U) dt long (the
    first LEV of Ramesh et al. 2014 sits half a step's travel from the edge
    at the edge's flow speed).  The vortices are not amalgamated: a step
    that sheds adds one (a step that does not, none), so their count is at
    most the run's steps, except that a vortex the roll-up carries into the
    body is merged with its younger neighbour (:meth:`_merge_entered`)."""

    def __init__(self, critical: float, kappa: float, capacity: int, core_radius: float):
        self.critical = critical
        self.kappa = kappa
        self.capacity = capacity
        self.core_radius = core_radius
        self.wake = None  # the leading-edge Wake, None until the first shedding
        self.mu_attached = 0.0  # mu_A [m^2/s]: the circulation shed so far (sign: panel's)
        self.shed = False  # whether this step released a vortex
        self.sign = 1.0  # the side of the last release
        self.first_shed_step: int | None = None
        self.history: list[float] = []  # LESP at every step
        # mu_A after every step [m^2/s]: the circulation shed so far
        self.circulation_history: list[float] = []
        self.merged = 0  # vortices amalgamated after entering the body
        self.amalgamated = 0  # far vortices merged pairwise (amalgamate)
        # What the last potential() found, for the step's later uses: the
        # attached panel's unit potential (colloc, its two nodes, column),
        # the free nodes held off that body (body, node count, nodes).
        self._unit = None
        self._held = None
        self.last_slip = None  # (solution, q_LE [m/s]) of the last evaluation

    @property
    def active(self) -> bool:
        return self.wake is not None

    def cut(self, body: BodyState) -> int | None:
        """The node where the surface potential jumps (the leading edge) once shedding began."""
        return leading_edge_index(body.length.size) if self.active else None

    def place(self, body: BodyState, length: float, sign: float | None = None) -> None:
        """Lay the attached panel from this body's leading edge, ``length`` [m]
        along the release direction of the side ``sign`` (default: the last
        release's, ``self.sign``)."""
        le = body.nodes[leading_edge_index(body.length.size)]
        self.wake.kutta_length = length
        self.wake.attach(le, release_direction(body, self.sign if sign is None else sign))

    @staticmethod
    def first_panel(body: BodyState, sign: float, length: float):
        """(leading edge, far end) (1, 2) each [m]: the attached panel the
        first release lays (:meth:`start`)."""
        le = body.nodes[leading_edge_index(body.length.size)]
        return le[None, :], (le + length * release_direction(body, sign))[None, :]

    def potential(self, body: BodyState) -> np.ndarray:
        """(N,) the potential [m^2/s] of the shed vorticity at ``body``'s
        collocation points: the attached panel (strength mu_A, from the
        leading edge to its far end A) and every other node's vortex as a
        point vortex whose branch cut runs straight out from the body
        (:func:`outward_cut_potential`), A's remainder -mu_(m-3) with its cut
        along the attached panel's direction.  The sum is the chain's
        potential where no chain panel crosses the body; where one would (a
        vortex freed long ago joined by a chord-long panel to the edge, after
        steps without release), the chain's cut would cross the collocation
        points and the surface potential jump there: the outward cuts never
        meet the body."""
        if not self.active:
            return np.zeros(body.colloc.shape[0])
        w, m = self.wake, self.wake.n_nodes
        le, far = w.nodes[m - 1], w.nodes[m - 2]
        unit = kernels.doublet_potential_matrix(body.colloc, w.nodes[m - 1:m],
                                                w.nodes[m - 2:m - 1])[:, 0]
        self._unit = (body.colloc, w.nodes[m - 2:m].tolist(), unit)
        phi = w.mu[m - 2] * unit
        if m < 3:
            return phi
        ray = far - le
        # The free vortices held off this body's surface (stand_off, on a
        # copy: a coupling iterate's body may have moved onto one since the
        # roll-up; commit applies it to the step's own body, from here);
        # A's vortex is the remainder -mu_(m-3), its cut along the panel.
        free, nodes = _shed_vortex_potential(
            body.colloc, body.mid, body.normal, body.length, body.nodes, w.nodes, w.mu, m,
            ray / np.hypot(ray[0], ray[1]), STAND_OFF)
        self._held = (body, m, nodes)
        return phi + free

    def _chain_potential(self, colloc: np.ndarray) -> np.ndarray:
        """The chain of doublet panels' own potential at ``colloc`` (the free
        panels' cuts moved off the body by :func:`cut_correction` where it
        can): :meth:`potential` plus a constant where no panel crosses the
        body (for the tests)."""
        from flexfin.fluid.near_wake import cut_correction

        m = self.wake.n_nodes
        q1, q2, mu = self.wake.nodes[1:m], self.wake.nodes[:m - 1], self.wake.mu[:m - 1]
        phi = kernels.doublet_potential_sum(colloc, q1, q2, mu)
        return phi + cut_correction(colloc, q1[:-1], q2[:-1], mu[:-1])

    def attached_unit_potential(self, colloc: np.ndarray, panel=None) -> np.ndarray:
        """(N,) the attached panel's potential per unit strength at ``colloc``;
        ``panel``: its (leading edge, far end) where the wake is not open yet
        (:meth:`first_panel`)."""
        if panel is None:
            m = self.wake.n_nodes
            kept = self._unit
            if kept is not None and kept[0] is colloc and \
                    kept[1] == self.wake.nodes[m - 2:m].tolist():
                return kept[2]  # the last potential's, of the same panel at the same points
            panel = self.wake.nodes[m - 1:m], self.wake.nodes[m - 2:m - 1]
        return kernels.doublet_potential_matrix(colloc, *panel)[:, 0]

    def start(self, body: BodyState, sign: float, length: float) -> None:
        """Open the leading-edge wake (the first shedding): one attached panel."""
        from flexfin.fluid.wake import Wake

        le = body.nodes[leading_edge_index(body.length.size)]
        self.sign = sign
        self.wake = Wake.start(self.capacity, le + length * release_direction(body, sign), le)
        self.wake.kutta_length = length

    def free_vortices(self):
        """(positions, circulations) of the leading-edge wake's nodes but the
        one on the leading edge (m - 1, 2), (m - 1,)."""
        m = self.wake.n_nodes
        return self.wake.nodes[:m - 1], self.wake.node_vortices()[:m - 1]

    def circulation(self) -> float:
        """Counterclockwise circulation of the shed leading-edge vortices [m^2/s]."""
        return self.wake.free_circulation() if self.active else 0.0

    def advance(self, velocity: np.ndarray, body: BodyState, length: float, dt: float) -> None:
        """Move the free vortices (``velocity`` at the m - 1 free nodes [m/s],
        forward Euler), out of the body where they entered it; after a
        release the attached panel's far end is freed and a new attached
        panel opens at mu_A, else that end (no vortex on it) stays for the
        next :meth:`place`."""
        w = self.wake
        m = w.n_nodes
        if self.shed:
            w.convect(velocity, length, dt)
            w.mu[w.n_nodes - 2] = self.mu_attached
            moved = slice(0, m - 1)
        else:
            w.nodes[:m - 2] += dt * velocity[:m - 2]
            w.kutta_length = length
            moved = slice(0, m - 2)
        # stand_off, the test for vortices inside the body and, where none
        # is, amalgamate's pairs, in one compiled pass (_after_rollup)
        n = leading_edge_index(body.length.size)
        inside, chosen = _after_rollup(
            w.nodes, w.mu, moved.stop, w.n_nodes - 2, body.nodes, body.mid, body.normal,
            body.length, STAND_OFF, body.nodes[n], body.nodes[0], AMALGAMATE_DISTANCE,
            AMALGAMATE_SPREAD)
        if inside.size:
            self._merge_inside(inside)
            self.amalgamate(body, w.n_nodes - 2)
        else:
            self._merge_pairs(chosen)
        w.node_order = w.panel_order = None

    def amalgamate(self, body: BodyState, count: int) -> None:
        """Merge far, old vortices pairwise (of the first ``count`` nodes,
        the attached panel's far end and the edge left out): neighbours k,
        k + 1 in the chain (shed one after the other) of one sign, both
        farther than AMALGAMATE_DISTANCE chords from the chord line and
        closer to each other than AMALGAMATE_SPREAD times that distance,
        become one vortex gamma_k + gamma_(k+1) at their circulation-weighted
        centroid (circulation and impulse sum gamma x kept; the pairs
        disjoint, taken from the oldest).  The merged vortex's velocity at
        the body differs from the pair's by O((s / d)^2) of it (s the pair's
        spacing, d the distance), its potential's gradient likewise."""
        if count < 2:
            return
        w = self.wake
        n = leading_edge_index(body.length.size)
        self._merge_pairs(_amalgamation_pairs(w.nodes, w.mu, count, body.nodes[n], body.nodes[0],
                                              AMALGAMATE_DISTANCE, AMALGAMATE_SPREAD))

    def _merge_pairs(self, chosen: np.ndarray) -> None:
        """Remove the first node of each pair ``chosen`` (:meth:`amalgamate`)."""
        for k in chosen[::-1]:  # the youngest first: the indices below stay valid
            self._remove_node(int(k))
            self.amalgamated += 1

    def _remove_node(self, k: int) -> None:
        """Remove node k and panel k of the chain: node k + 1's vortex
        becomes gamma_k + gamma_(k+1), at node k + 1's place (where
        :meth:`amalgamate` put it)."""
        w = self.wake
        m = w.n_nodes
        w.nodes[k:m - 1] = w.nodes[k + 1:m].copy()
        w.mu[k:m - 2] = w.mu[k + 1:m - 1].copy()
        w.mu[m - 2] = 0.0
        w.n_nodes = m - 1

    def stand_off(self, body: BodyState, count: int) -> None:
        """Move each of the first ``count`` free vortices that lies closer
        to the surface than STAND_OFF panel lengths out along the nearest
        panel's normal to that distance (from the panel's line;
        circulation kept).  Closer than about a panel length, a vortex sees
        the panels' discrete potential, not the surface: the surface
        potential's derivative between two collocation points then follows
        the vortex's position, not the flow (measured: vortices a quarter to
        two thirds of a panel length from a 60-panel hinged foil's surface made the lift jump by
        Cl ~ 300 between two coupling iterates 0.02 rad apart, and the
        coupling did not converge)."""
        self._stand_off(self.wake.nodes, body, count)

    def hold_off(self, body: BodyState) -> None:
        """:meth:`stand_off` of the free vortices (all but the attached
        panel's far end) off ``body``: the copy that the last
        :meth:`potential` held off it, where that was this body and these
        nodes (rows 0 .. m - 3, which no place() moves), else afresh."""
        m = self.wake.n_nodes
        held = self._held
        if held is not None and held[0] is body and held[1] == m:
            self.wake.nodes[:m - 2] = held[2][:m - 2]
        else:
            self.stand_off(body, m - 2)
        self._held = None

    @staticmethod
    def _stand_off(nodes: np.ndarray, body: BodyState, count: int) -> None:
        """:meth:`stand_off` on the first ``count`` rows of ``nodes`` (in place)."""
        _stand_off(nodes, count, body.nodes, body.mid, body.normal, body.length, STAND_OFF)

    def _merge_entered(self, body: BodyState, count: int) -> None:
        """Amalgamate each of the first ``count`` nodes that the roll-up
        carried into the body with its younger neighbour (node k and panel k
        removed: node k + 1's vortex becomes gamma_k + gamma_(k+1), at its
        place; circulation kept).  A vortex inside a thick body would break
        its Dirichlet condition."""
        self._merge_inside(np.flatnonzero(inside_polygon(
            np.ascontiguousarray(self.wake.nodes[:count]), body.nodes[:-1])))

    def _merge_inside(self, inside: np.ndarray) -> None:
        """Merge the nodes ``inside`` (ascending) with their younger neighbours."""
        for k in inside[::-1]:  # the youngest first: the indices below stay valid
            self._remove_node(int(k))
            self.merged += 1

    def variables(self, steps: int) -> dict:
        """The Dataset's leading-edge histories over the first ``steps``
        steps: ``lesp`` (L1, after the step's release) and
        ``lev_circulation`` (the circulation shed so far) [m^2/s]."""
        return {
            "lesp": ("time", np.asarray(self.history[:steps], dtype=float),
                     {"units": "1", "long_name": "leading-edge suction parameter "
                      "q_LE / (kappa U) after the step's release (held at +-lesp_critical "
                      "while shedding)"}),
            "lev_circulation": ("time", np.asarray(self.circulation_history[:steps], dtype=float),
                                {"units": "m^2/s", "long_name": "counterclockwise circulation "
                                 "of the vortices shed from the leading edge so far"})}

    def info(self) -> dict[str, float]:
        """Run facts: the vortices shed (count, circulation [m^2/s]), the
        largest |LESP|, the first step that shed (-1: none)."""
        count = 0
        if self.active:
            count = int(np.count_nonzero(self.free_vortices()[1]))
        return {"lev_count": count, "lev_circulation": self.circulation(),
                "lesp_max": float(np.max(np.abs(self.history))) if self.history else 0.0,
                "lesp_first_shed_step": -1 if self.first_shed_step is None
                else self.first_shed_step}
