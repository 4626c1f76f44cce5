"""Far-field series of panel and point sums about a cluster's centre:
how many terms a cluster needs for a truncation bound, the series of its
panels or points (accumulated in vectorized blocks), their shift to a
parent cluster, and their value at a far target (the package docstring
derives them).  The trees that hold the clusters and the walks that use
the series are in ``tree``; the FMM (``fmm``) builds on both."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# A cluster is replaced by its series at targets farther than radius/_RHO_MAX.
_RHO_MAX = 0.5
# Bound on the truncation error, relative to sum_j |c_j| l_j / |w|, times
# (1 + rho) (which makes it relative to the sum of the terms' sizes).
_SERIES_TOL = 1.0e-16
# Series coefficients stored per cluster: enough for rho = _RHO_MAX (55).
_N_TERMS = math.ceil(math.log(_SERIES_TOL * (1.0 - _RHO_MAX) / (1.0 + _RHO_MAX))
                     / math.log(_RHO_MAX))
# Clusters of at most _LEAF panels are summed panel by panel (they carry
# no series).
_LEAF = 16


@njit(cache=True, nogil=True, error_model="numpy")
def _series_terms(rho, tol=_SERIES_TOL):
    """Fewest terms p with rho^p (1 + rho) / (1 - rho) <= tol."""
    if rho <= 0.0:
        return 1
    p = math.ceil(math.log(tol * (1.0 - rho) / (1.0 + rho)) / math.log(rho))
    return min(max(int(p), 1), _N_TERMS)


@njit(cache=True, nogil=True, error_model="numpy")
def _targets_disc(targets):
    """(cx, cy, R): a disc holding every target (the centroid, the largest
    distance from it, widened by a part in 1e12 against rounding)."""
    n_t = targets.shape[0]
    tcx = 0.0
    tcy = 0.0
    for i in range(n_t):
        tcx += targets[i, 0]
        tcy += targets[i, 1]
    tcx /= n_t
    tcy /= n_t
    r2 = 0.0
    for i in range(n_t):
        r2 = max(r2, (targets[i, 0] - tcx) ** 2 + (targets[i, 1] - tcy) ** 2)
    spread = math.sqrt(r2) * (1.0 + 1e-12) + 1e-300
    return tcx, tcy, spread


@njit(cache=True, nogil=True, error_model="numpy")
def _needed_terms(targets, start, stop, skip, centre, radius, tol, leaf):
    """Number of series terms each cluster must carry for these targets,
    for a truncation error under ``tol`` (relative, as _SERIES_TOL); the
    tree's leaves hold at most ``leaf`` panels.

    From the disc holding all targets: 0 where no target can be far enough
    (and no ancestor needs it), else enough terms for the nearest possible
    target (those for rho = _RHO_MAX when that may be at the acceptance
    limit: _N_TERMS at the default tol).  A parent's
    series is built from its children's, so children carry at least as
    many terms as their parent.  Only the cost depends on this estimate,
    never the result: evaluation uses at most the terms carried, and a
    cluster that carries none is opened.
    """
    n_c = start.shape[0]
    tcx, tcy, spread = _targets_disc(targets)
    need = np.zeros(n_c, dtype=np.int64)
    for c in range(n_c):
        if stop[c] - start[c] <= leaf:
            continue
        d = math.sqrt((centre[c, 0] - tcx) ** 2 + (centre[c, 1] - tcy) ** 2)
        own = 0
        if radius[c] < _RHO_MAX * (d + spread):
            nearest = d - spread
            if nearest > 0.0 and radius[c] < _RHO_MAX * nearest:
                own = _series_terms(radius[c] / nearest, tol)
            else:
                own = _series_terms(_RHO_MAX, tol)
        need[c] = max(need[c], own)
        left = c + 1
        if stop[left] - start[left] > leaf:
            need[left] = max(need[left], need[c])
        right = skip[left]
        if stop[right] - start[right] > leaf:
            need[right] = max(need[right], need[c])
    return need


# Panels or points per block in the series' accumulation (the vectorized
# inner loop runs over a block).
_SERIES_BLOCK = 64


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _add_panel_series(q1, q2, coef, a, b, cx, cy, n_terms, out):
    """Add B_k = (1/k) sum_j coef_j [(Q2_j - z0)^k - (Q1_j - z0)^k],
    k = 1..n_terms, of panels a <= j < b about z0 = (cx, cy) to out.

    (Q2 - z0)^k - (Q1 - z0)^k is built by D_{k+1} = (Q2 - z0) D_k
    + (Q1 - z0)^k (Q2 - Q1), free of cancellation.  The panels go in
    blocks, each term's recurrence advanced for the whole block at once
    (real and imaginary parts apart), so that the loop over the panels
    vectorizes; the sum over them is reassociated for that (rounding).
    """
    w = np.empty((12, _SERIES_BLOCK))
    for c0 in range(a, b, _SERIES_BLOCK):
        n = min(b - c0, _SERIES_BLOCK)
        dr, di, pr, pi_ = w[0], w[1], w[2], w[3]
        ar, ai, br, bi = w[4], w[5], w[6], w[7]
        er, ei, cr, ci = w[8], w[9], w[10], w[11]
        for j in range(n):
            k = c0 + j
            er[j] = q2[k, 0] - q1[k, 0]  # Q2 - Q1
            ei[j] = q2[k, 1] - q1[k, 1]
            ar[j] = q1[k, 0] - cx  # Q1 - z0
            ai[j] = q1[k, 1] - cy
            br[j] = q2[k, 0] - cx  # Q2 - z0
            bi[j] = q2[k, 1] - cy
            cr[j] = coef[k].real
            ci[j] = coef[k].imag
            dr[j] = er[j]  # D_1
            di[j] = ei[j]
            pr[j] = 1.0  # (Q1 - z0)^0
            pi_[j] = 0.0
        for t in range(n_terms):
            sr = 0.0
            si = 0.0
            for j in range(n):
                sr += cr[j] * dr[j] - ci[j] * di[j]
                si += cr[j] * di[j] + ci[j] * dr[j]
                xr = pr[j] * ar[j] - pi_[j] * ai[j]
                xi = pr[j] * ai[j] + pi_[j] * ar[j]
                pr[j] = xr
                pi_[j] = xi
                yr = br[j] * dr[j] - bi[j] * di[j] + xr * er[j] - xi * ei[j]
                yi = br[j] * di[j] + bi[j] * dr[j] + xr * ei[j] + xi * er[j]
                dr[j] = yr
                di[j] = yi
            out[t] += complex(sr, si) / (t + 1)


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _add_point_series(points, coef, a, b, cx, cy, n_terms, out):
    """Add A_k = sum_j coef_j (z_j - z0)^k, k = 0..n_terms-1, of points
    a <= j < b about z0 = (cx, cy) to out: sum_j coef_j / (z - z_j) =
    sum_k A_k / w^(k+1), w = z - z0.  In blocks, as
    :func:`_add_panel_series` (the sum over the points reassociated)."""
    w = np.empty((4, _SERIES_BLOCK))
    for c0 in range(a, b, _SERIES_BLOCK):
        n = min(b - c0, _SERIES_BLOCK)
        zr, zi, tr, ti = w[0], w[1], w[2], w[3]
        for j in range(n):
            zr[j] = points[c0 + j, 0] - cx
            zi[j] = points[c0 + j, 1] - cy
            tr[j] = coef[c0 + j].real
            ti[j] = coef[c0 + j].imag
        for k in range(n_terms):
            sr = 0.0
            si = 0.0
            for j in range(n):
                sr += tr[j]
                si += ti[j]
                xr = tr[j] * zr[j] - ti[j] * zi[j]
                ti[j] = tr[j] * zi[j] + ti[j] * zr[j]
                tr[j] = xr
            out[k] += complex(sr, si)


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _add_shifted_series(child, delta, binom, n_terms, out):
    """Add to out the first n_terms of the series ``child`` (about z1)
    re-expanded about z0, delta = z1 - z0:
    B'_k = sum_{m<=k} C(k-1, m-1) delta^(k-m) B_m (exact for the terms
    kept: B'_k needs only B_1..B_k; each sum over m reassociated, so that
    it vectorizes: rounding)."""
    dpow = np.empty(n_terms, dtype=np.complex128)
    dpow[0] = 1.0
    for k in range(1, n_terms):
        dpow[k] = dpow[k - 1] * delta
    for k in range(n_terms):
        acc = complex(0.0, 0.0)
        for m in range(k + 1):
            acc += child[m] * (binom[k, m] * dpow[k - m])
        out[k] += acc


@njit(cache=True, nogil=True, error_model="numpy")
def _tree_series(q1, q2, coef, start, stop, skip, centre, need, points, leaf):
    """(n_clusters, _N_TERMS) series coefficients B_k (k <= need[c]) of the
    clusters, children before parents; the rest of the table stays zero.

    ``points``: the elements are points q1 (q2 unused) with the series
    A_k = sum_j coef_j (z_j - z0)^k of sum_j coef_j / (z - z_j), k >= 0
    (point vortices); else panels, with :func:`_add_panel_series`.  Both
    re-expand about a parent's centre the same way.  The tree's leaves
    hold at most ``leaf`` elements."""
    n_c = start.shape[0]
    series = np.zeros((n_c, _N_TERMS), dtype=np.complex128)
    binom = np.zeros((_N_TERMS, _N_TERMS))
    for k in range(_N_TERMS):
        binom[k, 0] = 1.0
        for m in range(1, k + 1):
            binom[k, m] = binom[k - 1, m - 1] + (binom[k - 1, m] if m < k else 0.0)
    for c in range(n_c - 1, -1, -1):
        p = need[c]
        if p == 0:
            continue
        cx = centre[c, 0]
        cy = centre[c, 1]
        left = c + 1
        for child in (left, skip[left]):
            if stop[child] - start[child] <= leaf and points:
                _add_point_series(q1, coef, start[child], stop[child], cx, cy, p, series[c])
            elif stop[child] - start[child] <= leaf:
                _add_panel_series(q1, q2, coef, start[child], stop[child], cx, cy, p, series[c])
            else:
                delta = complex(centre[child, 0] - cx, centre[child, 1] - cy)
                _add_shifted_series(series[child], delta, binom, p, series[c])
    return series


@njit(cache=True, inline="always", error_model="numpy")
def _cluster_far(px, py, c, centre, radius, need, series):
    """Series value at (px, py) of cluster c, and whether the target is far
    enough from it (rho < _RHO_MAX) for the series to be used."""
    wx = px - centre[c, 0]
    wy = py - centre[c, 1]
    w2 = wx * wx + wy * wy
    if need[c] == 0 or not radius[c] * radius[c] < _RHO_MAX * _RHO_MAX * w2:
        return False, complex(0.0, 0.0)
    p = min(_series_terms(radius[c] / math.sqrt(w2), _SERIES_TOL), need[c])
    q = complex(wx / w2, -wy / w2)  # 1 / w
    acc = series[c, p - 1]
    for k in range(p - 2, -1, -1):
        acc = acc * q + series[c, k]
    return True, acc * q
