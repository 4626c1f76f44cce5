"""The exact near fields of the fast multipole sums (``fmm``): the pairs
of a target leaf and a source leaf that are too close for series, summed
one by one with the exact formulas (Rankine vortices, source panels,
doublet panels and their end vortices), and the roll-up's vortex leaves
on themselves and on each other, each pair once.  The loops over one
leaf's points are innermost and without branches or library calls where
that is possible, so that they vectorize (a doublet panel's angle by the
arctangent's series where the panel is far from the target, atan2
afterwards where not: ``panels._panel_angle``'s test)."""

from __future__ import annotations

import math

from numba import njit

from flexfin.kernels.panels import TWO_PI, _far_angle, _is_far, _source_terms

# The roll-up's leaves are loaded into scratch rows padded to a multiple of
# this with points of zero strength far away (at _FAR, metres), so that the
# vectorized loops over them run without a scalar remainder (leaves of 37
# or 38 points in the rigid paper-resolution wake: the cross pairs 4 %
# faster).
_LANES = 4
_FAR = 1.0e10


@njit(cache=True, nogil=True, error_model="numpy")
def _near_vortices(targets, i0, i1, q1, gamma, j0, j1, eps2, buf, out):
    """Rankine vortices j0 <= j < j1 at targets i0 <= i < i1 (at most
    _FMM_LEAF), one by one; the loop over targets is innermost so that it
    vectorizes.  ``buf``: (4, _FMM_LEAF) scratch."""
    n = i1 - i0
    px = buf[0]
    py = buf[1]
    vx = buf[2]
    vy = buf[3]
    for k in range(n):
        px[k] = targets[i0 + k, 0]
        py[k] = targets[i0 + k, 1]
        vx[k] = 0.0
        vy[k] = 0.0
    for j in range(j0, j1):
        xj = q1[j, 0]
        yj = q1[j, 1]
        gj = gamma[j]
        for k in range(n):
            dx = px[k] - xj
            dy = py[k] - yj
            w = gj / max(dx * dx + dy * dy, eps2)
            vx[k] -= w * dy
            vy[k] += w * dx
    for k in range(n):
        out[i0 + k] += complex(vx[k], -vy[k]) / TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _near_sources(targets, i0, i1, q1, q2, strength, tx, ty, j0, j1, out):
    """Source panels j0 <= j < j1 at targets i0 <= i < i1, one by one, with
    the exact formulas (F = u - i v; the subtended angles as
    :func:`panels._panel_angle`, the series where the panel is far)."""
    for i in range(i0, i1):
        px = targets[i, 0]
        py = targets[i, 1]
        vx = 0.0
        vy = 0.0
        for j in range(j0, j1):
            ax = q1[j, 0]
            ay = q1[j, 1]
            bx = q2[j, 0]
            by = q2[j, 1]
            ut, un = _source_terms(px, py, ax, ay, bx, by)
            vx += strength[j] * (ut * tx[j] - un * ty[j])
            vy += strength[j] * (ut * ty[j] + un * tx[j])
        out[i] += complex(vx, -vy) / TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _add_near_angles(ax, ay, bx, by, sj, px, py, n, phi):
    """phi[k] += sj times the angle the panel (a, b) subtends at target k
    (k < n), by atan2, for the targets the panel is not far from (the
    series' pass of :func:`_near_doublets` left those out)."""
    for k in range(n):
        r1x = ax - px[k]
        r1y = ay - py[k]
        r2x = bx - px[k]
        r2y = by - py[k]
        cross = r1x * r2y - r1y * r2x
        dot = r1x * r2x + r1y * r2y
        if not _is_far(cross, dot):
            phi[k] += sj * math.atan2(cross, dot)


@njit(cache=True, nogil=True, error_model="numpy")
def _near_doublets(targets, i0, i1, q1, q2, strength, j0, j1, buf, out):
    """Doublet panels j0 <= j < j1 at targets i0 <= i < i1 (at most
    _FMM_LEAF): i phi, each target's sum over the panels in their order.
    The loop over targets is innermost and without branches or library
    calls, so that it vectorizes: each panel's angle by the arctangent's
    series where the panel is far from the target (:func:`panels._panel_angle`'s
    test), and atan2 afterwards, target by target, where it is not (few:
    a wake panel is short against its distance to the body's points)."""
    n = i1 - i0
    px = buf[0]
    py = buf[1]
    phi = buf[2]
    for k in range(n):
        px[k] = targets[i0 + k, 0]
        py[k] = targets[i0 + k, 1]
        phi[k] = 0.0
    for j in range(j0, j1):
        ax = q1[j, 0]
        ay = q1[j, 1]
        bx = q2[j, 0]
        by = q2[j, 1]
        sj = strength[j]
        misses = 0
        for k in range(n):
            r1x = ax - px[k]
            r1y = ay - py[k]
            r2x = bx - px[k]
            r2y = by - py[k]
            cross = r1x * r2y - r1y * r2x
            dot = r1x * r2x + r1y * r2y
            far = _is_far(cross, dot)
            phi[k] += sj * _far_angle(cross / dot) if far else 0.0
            misses += 0 if far else 1
        if misses > 0:
            _add_near_angles(ax, ay, bx, by, sj, px, py, n, phi)
    for k in range(n):
        out[i0 + k] += complex(0.0, phi[k] / TWO_PI)


@njit(cache=True, nogil=True, error_model="numpy")
def _near_doublets_gradient(targets, i0, i1, q1, q2, strength, j0, j1, buf, out, dout):
    """Doublet panels j0 <= j < j1 at targets i0 <= i < i1 (at most
    _FMM_LEAF), one by one: i phi into ``out`` (the angles as
    :func:`_near_doublets`), and F' = sum_j c_j [1 / (z - Q1_j) - 1 / (z -
    Q2_j)], c_j = -mu_j / (2 pi), into ``dout`` (the panel's end vortices,
    exact: no core).  Targets innermost, as in :func:`_near_doublets`;
    ``buf``: (6, _FMM_LEAF) scratch."""
    n = i1 - i0
    px = buf[0]
    py = buf[1]
    phi = buf[2]
    fr = buf[3]  # sum_j mu_j [1 / (z - Q1_j) - 1 / (z - Q2_j)], real and imaginary parts
    fi = buf[4]
    for k in range(n):
        px[k] = targets[i0 + k, 0]
        py[k] = targets[i0 + k, 1]
        phi[k] = 0.0
        fr[k] = 0.0
        fi[k] = 0.0
    for j in range(j0, j1):
        ax = q1[j, 0]
        ay = q1[j, 1]
        bx = q2[j, 0]
        by = q2[j, 1]
        sj = strength[j]
        misses = 0
        for k in range(n):
            r1x = ax - px[k]
            r1y = ay - py[k]
            r2x = bx - px[k]
            r2y = by - py[k]
            cross = r1x * r2y - r1y * r2x
            dot = r1x * r2x + r1y * r2y
            far = _is_far(cross, dot)
            phi[k] += sj * _far_angle(cross / dot) if far else 0.0
            misses += 0 if far else 1
            # z - Q = -r: 1 / (z - Q) = -(r_x - i r_y) / |r|^2
            r1 = r1x * r1x + r1y * r1y
            r2 = r2x * r2x + r2y * r2y
            fr[k] += sj * (-r1x / r1 + r2x / r2)
            fi[k] -= sj * (-r1y / r1 + r2y / r2)
        if misses > 0:
            _add_near_angles(ax, ay, bx, by, sj, px, py, n, phi)
    for k in range(n):
        out[i0 + k] += complex(0.0, phi[k] / TWO_PI)
        dout[i0 + k] -= complex(fr[k], fi[k]) / TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _leaf_pairs(pos, gamma, i0, i1, eps2, buf, acc):
    """Rankine vortices of one leaf on each other, into acc (times 2 pi),
    K(d) = (-d_y, d_x) / max(|d|^2, eps^2); a vortex induces nothing on
    itself (d = 0: the test also keeps eps = 0 from 0 / 0).  Every vortex
    on all the leaf's points, twice the pairs of taking each pair once but
    in a loop that vectorizes (0.29 -> 0.13 ms for the 128 leaves of the
    rigid paper-resolution wake at 4800 nodes).  ``buf``: (5, _FMM_LEAF)
    scratch."""
    n = i1 - i0
    m = (n + _LANES - 1) // _LANES * _LANES
    px = buf[0]
    py = buf[1]
    vx = buf[3]
    vy = buf[4]
    for k in range(n):
        px[k] = pos[i0 + k, 0]
        py[k] = pos[i0 + k, 1]
    for k in range(n, m):
        px[k] = _FAR
        py[k] = _FAR
    vx[:m] = 0.0
    vy[:m] = 0.0
    for j in range(i0, i1):
        xj = pos[j, 0]
        yj = pos[j, 1]
        gj = gamma[j]
        for k in range(m):
            dx = px[k] - xj
            dy = py[k] - yj
            r2 = dx * dx + dy * dy
            w = gj / max(r2, eps2) if r2 > 0.0 else 0.0
            vx[k] -= w * dy
            vy[k] += w * dx
    for k in range(n):
        acc[i0 + k, 0] += vx[k]
        acc[i0 + k, 1] += vy[k]


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _cross_pairs(pos, gamma, i0, i1, j0, j1, eps2, buf, acc):
    """Two disjoint leaves' Rankine vortices on each other, each pair once,
    into acc (times 2 pi).  The loop over the first leaf is innermost so
    that it vectorizes (its sums reassociated: rounding-level changes; its
    points padded with far ones of zero strength, ``_LANES``).
    ``buf``: (5, _FMM_LEAF) scratch."""
    n = i1 - i0
    px = buf[0]
    py = buf[1]
    gi = buf[2]
    vx = buf[3]
    vy = buf[4]
    m = (n + _LANES - 1) // _LANES * _LANES
    for k in range(n):
        px[k] = pos[i0 + k, 0]
        py[k] = pos[i0 + k, 1]
        gi[k] = gamma[i0 + k]
        vx[k] = 0.0
        vy[k] = 0.0
    for k in range(n, m):
        px[k] = _FAR
        py[k] = _FAR
        gi[k] = 0.0
        vx[k] = 0.0
        vy[k] = 0.0
    for j in range(j0, j1):
        xj = pos[j, 0]
        yj = pos[j, 1]
        gj = gamma[j]
        sx = 0.0
        sy = 0.0
        for k in range(m):
            dx = px[k] - xj
            dy = py[k] - yj
            w = 1.0 / max(dx * dx + dy * dy, eps2)
            vx[k] -= gj * w * dy
            vy[k] += gj * w * dx
            sx += gi[k] * w * dy
            sy -= gi[k] * w * dx
        acc[j, 0] += sx
        acc[j, 1] += sy
    for k in range(n):
        acc[i0 + k, 0] += vx[k]
        acc[i0 + k, 1] += vy[k]
