"""Trees of panel sums: a binary tree of clusters of consecutive panels
(or points, in a k-d order), and the tree walks of ``source_velocity_sum``,
the body's terms on the wake and ``doublet_potential_sum``, which take a
far cluster by its series (``series``, derived in the package
docstring)."""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange

from flexfin.kernels.panels import (
    _PARALLEL_PAIRS,
    TWO_PI,
    _atan2,
    _panel_frames,
    _source_terms,
    _subtended_angle,
)
from flexfin.kernels.series import (
    _LEAF,
    _N_TERMS,
    _RHO_MAX,
    _SERIES_TOL,
    _add_panel_series,
    _add_point_series,
    _add_shifted_series,
    _cluster_far,
    _needed_terms,
    _series_terms,
    _targets_disc,
    _tree_series,
)
from flexfin.kernels.two_threads import in_two

# The body's velocity on the wake (the roll-up's body terms) walks its
# targets in two threads from this many (target, panel) pairs.
_PARALLEL_BODY_PAIRS = 500_000


@njit(cache=True, nogil=True, error_model="numpy")
def _panel_tree(q1, q2, leaf=_LEAF):
    """Binary tree of contiguous panel index ranges, stored in preorder.

    Returns (start, stop, skip, centre, radius): cluster c holds the panels
    start[c] <= j < stop[c]; it is a leaf when it holds at most ``leaf``
    panels, else its children are c + 1 and skip[c + 1]; skip[c] is the
    first cluster after c's subtree.  Every end point of its panels lies in
    the disc of ``radius[c]`` about ``centre[c]`` (so do the panels).
    """
    n_p = q1.shape[0]
    cap = 2 * n_p + 1
    start = np.empty(cap, dtype=np.int64)
    stop = np.empty(cap, dtype=np.int64)
    stack_a = np.empty(cap, dtype=np.int64)
    stack_b = np.empty(cap, dtype=np.int64)
    stack_a[0] = 0
    stack_b[0] = n_p
    top = 1
    n_c = 0
    while top > 0:
        top -= 1
        a = stack_a[top]
        b = stack_b[top]
        start[n_c] = a
        stop[n_c] = b
        n_c += 1
        if b - a > leaf:
            m = (a + b) // 2
            # Right half below the left one: the left is visited next.
            stack_a[top] = m
            stack_b[top] = b
            stack_a[top + 1] = a
            stack_b[top + 1] = m
            top += 2
    skip = np.empty(n_c, dtype=np.int64)
    for c in range(n_c - 1, -1, -1):
        if stop[c] - start[c] <= leaf:
            skip[c] = c + 1
        else:
            skip[c] = skip[skip[c + 1]]
    centre = np.empty((n_c, 2))
    radius = np.empty(n_c)
    for c in range(n_c):
        sx = 0.0
        sy = 0.0
        for j in range(start[c], stop[c]):
            sx += q1[j, 0] + q2[j, 0]
            sy += q1[j, 1] + q2[j, 1]
        cnt = 2.0 * (stop[c] - start[c])
        cx = sx / cnt
        cy = sy / cnt
        r2 = 0.0
        for j in range(start[c], stop[c]):
            r2 = max(r2, (q1[j, 0] - cx) ** 2 + (q1[j, 1] - cy) ** 2,
                     (q2[j, 0] - cx) ** 2 + (q2[j, 1] - cy) ** 2)
        centre[c, 0] = cx
        centre[c, 1] = cy
        # Rounded up by a few ulps so that the disc surely holds the panels.
        radius[c] = math.sqrt(r2) * (1.0 + 1e-15)
    return start[:n_c].copy(), stop[:n_c].copy(), skip, centre, radius


@njit(cache=True, nogil=True, error_model="numpy")
def _select(key, other, idx, a, b, m):
    """Reorder key[a:b] so that key[m] is the value of rank m - a in it,
    with no larger key before m and no smaller after (quickselect, O(b - a)
    on average: the k-d order needs medians, not a sort), moving ``other``
    and ``idx`` alike (the points' other coordinate and their indices)."""
    lo = a
    hi = b - 1
    while lo < hi:
        mid = (lo + hi) // 2
        # median of three as the pivot, against sorted input
        x0 = key[lo]
        x1 = key[mid]
        x2 = key[hi]
        pivot = max(min(x0, x1), min(max(x0, x1), x2))
        i = lo
        j = hi
        while i <= j:
            while key[i] < pivot:
                i += 1
            while key[j] > pivot:
                j -= 1
            if i <= j:
                t = key[i]
                key[i] = key[j]
                key[j] = t
                t = other[i]
                other[i] = other[j]
                other[j] = t
                k = idx[i]
                idx[i] = idx[j]
                idx[j] = k
                i += 1
                j -= 1
        if m <= j:
            hi = j
        elif m >= i:
            lo = i
        else:
            return


@njit(cache=True, nogil=True, error_model="numpy")
def _spatial_order(x, y, leaf=_LEAF):
    """Permutation that makes every cluster of :func:`_panel_tree` (halves
    of index ranges, down to ``leaf``) a cell in space: each range is split
    at its median along the wider side of its bounding box (a k-d tree).

    A wake's nodes in shedding order are neighbours along the sheet, but a
    rolled-up sheet winds back on itself and crowds its nodes into the
    vortex cores: clusters of consecutive nodes then overlap, and fewer
    are far from a target.  Measured on a real 8-cycle wake at 800 steps
    per cycle (6400 nodes), one thread: the vortex tree 66 -> 41 ms, the
    wake's potential on 700 collocation points 11.4 -> 6.1 ms.  Sums are
    order-independent, so the kernels permute their points (or panels, by
    mid-point) into this order first.  Medians by selection, not sorting
    (6400 wake nodes: ~0.3 ms instead of 2 ms), on copies of the
    coordinates kept in the order as it forms (contiguous reads instead of
    gathers through the permutation: 0.39 -> 0.32 ms at 4800 nodes, the
    same permutation).
    """
    n = x.shape[0]
    order = np.arange(n)
    xs = x.copy()
    ys = y.copy()
    stack_a = np.empty(2 * n + 2, dtype=np.int64)
    stack_b = np.empty(2 * n + 2, dtype=np.int64)
    stack_a[0] = 0
    stack_b[0] = n
    top = 1
    while top > 0:
        top -= 1
        a = stack_a[top]
        b = stack_b[top]
        if b - a <= leaf:
            continue
        x_lo = np.inf
        x_hi = -np.inf
        y_lo = np.inf
        y_hi = -np.inf
        for k in range(a, b):
            x_lo = min(x_lo, xs[k])
            x_hi = max(x_hi, xs[k])
            y_lo = min(y_lo, ys[k])
            y_hi = max(y_hi, ys[k])
        m = (a + b) // 2
        if x_hi - x_lo >= y_hi - y_lo:
            _select(xs, ys, order, a, b, m)
        else:
            _select(ys, xs, order, a, b, m)
        stack_a[top] = a
        stack_b[top] = m
        stack_a[top + 1] = m
        stack_b[top + 1] = b
        top += 2
    return order


@njit(cache=True, nogil=True, error_model="numpy")
def _source_velocity_at(px, py, q1, q2, sigma, tx, ty, gamma, tree, need, series):
    """Velocity (u, v) at (px, py) of the source panels and, where
    ``gamma`` is not empty, of point vortices gamma_j at the panels' first
    ends q1_j (no core; their series is in ``series`` too) (tree walk)."""
    start, stop, skip, centre, radius = tree
    vortices = gamma.shape[0] > 0
    vx = 0.0  # panel by panel, times 2 pi
    vy = 0.0
    far = complex(0.0, 0.0)  # series part, u - i v
    c = 0
    while c < start.shape[0]:
        used, value = _cluster_far(px, py, c, centre, radius, need, series)
        if used:
            far += value
            c = skip[c]
        elif stop[c] - start[c] <= _LEAF:
            for j in range(start[c], stop[c]):
                ax = q1[j, 0]
                ay = q1[j, 1]
                bx = q2[j, 0]
                by = q2[j, 1]
                ut, un = _source_terms(px, py, ax, ay, bx, by)
                vx += sigma[j] * (ut * tx[j] - un * ty[j])
                vy += sigma[j] * (ut * ty[j] + un * tx[j])
                if vortices:
                    # Gamma (-dy, dx) / r^2, as vortex_velocity_direct with no core
                    w = gamma[j] / ((px - ax) ** 2 + (py - ay) ** 2)
                    vx -= w * (py - ay)
                    vy += w * (px - ax)
            c = skip[c]
        else:
            c += 1
    return vx / TWO_PI + far.real, vy / TWO_PI - far.imag


def source_velocity_tree(targets, q1, q2, sigma):
    """(P, 2) velocity [m/s] induced at each target by source panels of
    strengths ``sigma`` [m/s]: the exact constant-strength panel formula,
    with far clusters of panels taken by their series, summed to rounding
    (module docstring; ``dispatch.source_velocity_sum`` picks it or the FMM)."""
    return _panels_and_vortices_tree(targets, q1, q2, sigma, np.empty(0))


def body_velocity_tree(targets, q1, q2, sigma, gamma, tol=_SERIES_TOL, threads=2):
    """(P, 2) velocity [m/s] at each target of source panels (strengths
    ``sigma`` [m/s]) plus point vortices of circulation ``gamma`` [m^2/s]
    (no core) at the panels' first ends ``q1``: a body's sources and its
    doublet panels' end vortices on the wake in one walk of one tree.  A
    cluster's series is the sum of its panels' series,
    B_k = (1/k) sum_j c_j [(Q2_j - z0)^k - (Q1_j - z0)^k], c_j = sigma_j
    conj(t_j) / (2 pi), and its vortices',
    A_(k-1) = sum_j (-i Gamma_j / (2 pi)) (Q1_j - z0)^(k-1), both of
    w^-k (w = z - z0) and both shifted to a parent alike; truncated and
    accepted as the source tree's (summed to rounding, module docstring).
    With ``tol`` above 1e-16 each cluster carries only the terms that
    bound its truncation error by ``tol`` times the sum of the terms'
    sizes at any target (``need``; the evaluation uses at most those): a
    cheaper sum within that bound of the exact one.  From
    ``_PARALLEL_BODY_PAIRS`` pairs the targets are shared by two threads,
    unless ``threads`` < 2 (the same numbers: each chunk of targets is
    summed alike by either thread)."""
    return _panels_and_vortices_tree(targets, q1, q2, sigma, gamma, tol, threads)


@njit(cache=True, nogil=True, error_model="numpy")
def _panels_and_vortices_series(targets, q1, q2, sigma, gamma, tol=_SERIES_TOL):
    """(tx, ty, tree, need, series): what the walks of
    :func:`body_velocity_tree` at ``targets`` need (``gamma`` empty: the
    source panels alone; ``tol`` the truncation bound); at least one panel
    and one target."""
    n_p = q1.shape[0]
    length, tx, ty = _panel_frames(q1, q2)
    tree = _panel_tree(q1, q2, np.int64(_LEAF))
    need = _needed_terms(targets, *tree, tol, np.int64(_LEAF))
    coef = np.empty(n_p, dtype=np.complex128)
    for j in range(n_p):
        coef[j] = complex(sigma[j] * tx[j], -sigma[j] * ty[j]) / TWO_PI
    series = _tree_series(q1, q2, coef, tree[0], tree[1], tree[2], tree[3], need,
                          np.bool_(False), np.int64(_LEAF))
    if gamma.shape[0] > 0:
        vortex_coef = np.empty(n_p, dtype=np.complex128)
        for j in range(n_p):
            vortex_coef[j] = complex(0.0, -gamma[j] / TWO_PI)
        # the series are linear in the strengths: the two tables add
        series += _tree_series(q1, q2, vortex_coef, tree[0], tree[1], tree[2], tree[3], need,
                               np.bool_(True), np.int64(_LEAF))
    return tx, ty, tree, need, series


def body_velocity_near_tree(targets, q1, q2, sigma, gamma, tol=_SERIES_TOL, threads=2):
    """:func:`body_velocity_tree` for targets that crowd the body (a
    leading-edge vortex a few tenths of a chord off the surface, a wake
    rolled up beside it): the leaves' panels too are taken by a series
    where a target is far from the leaf (:func:`_near_series`), instead of
    panel by panel, and each far cluster by the terms ``tol`` needs at the
    target (:func:`_near_velocity_at`).  The same truncation bound for
    every cluster; the sum differs from :func:`body_velocity_tree`'s within
    it.  From ``_PARALLEL_BODY_PAIRS`` pairs in two threads, unless
    ``threads`` < 2 (the same numbers)."""
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    if n_p == 0 or n_t == 0:
        return np.zeros((n_t, 2))
    limits = _term_limits(float(tol))
    if threads < 2 or n_t * n_p < _PARALLEL_BODY_PAIRS:
        return _walk_near_tree_serial(targets, q1, q2, sigma, gamma, float(tol), limits)
    return _walk_near_tree_in_two(targets, q1, q2, sigma, gamma, float(tol), limits)


@functools.lru_cache(maxsize=8)
def _term_limits(tol: float) -> np.ndarray:
    """(_N_TERMS + 1,) limit[p]^2, limit[p] the largest rho (below
    _RHO_MAX, found by bisection) at which p terms satisfy the truncation
    bound rho^p (1 + rho) / (1 - rho) <= tol (limit[0] = 0): the fewest
    terms at rho are the first p with rho^2 <= limit[p]^2, found without
    logarithms (:func:`_terms_from`)."""
    limit = np.zeros(_N_TERMS + 1)
    for p in range(1, _N_TERMS + 1):
        lo, hi = 0.0, _RHO_MAX
        if hi**p * (1.0 + hi) / (1.0 - hi) <= tol:
            limit[p] = hi
            continue
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid == lo or mid == hi:
                break
            if mid**p * (1.0 + mid) / (1.0 - mid) <= tol:
                lo = mid
            else:
                hi = mid
        limit[p] = lo
    return limit * limit


def _panels_and_vortices_tree(targets, q1, q2, sigma, gamma, tol=_SERIES_TOL, threads=2):
    """The tree walk of :func:`body_velocity_tree`; ``gamma`` empty: the
    source panels alone; ``threads`` < 2: in the calling thread alone.
    The choice of walk is made here, in Python, so that a run whose sums
    stay below ``_PARALLEL_BODY_PAIRS`` never compiles the parallel one
    (measured: 3.7 s of a 35-s first compile); both give the same numbers."""
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    if n_p == 0 or n_t == 0:
        return np.zeros((n_t, 2))
    if threads < 2 or n_t * n_p < _PARALLEL_BODY_PAIRS:
        return _walk_tree_serial(targets, q1, q2, sigma, gamma, float(tol))
    return _walk_tree_in_two(targets, q1, q2, sigma, gamma, float(tol))


@njit(cache=True, nogil=True, error_model="numpy")
def _walk_tree_serial(targets, q1, q2, sigma, gamma, tol):
    """:func:`_panels_and_vortices_tree` in the calling thread (at least
    one panel and one target)."""
    out = np.empty((targets.shape[0], 2))
    tx, ty, tree, need, series = _panels_and_vortices_series(targets, q1, q2, sigma, gamma, tol)
    _walk_targets(0, 1, targets, q1, q2, sigma, tx, ty, gamma, tree, need, series, None, out)
    return out


def _walk_tree_in_two(targets, q1, q2, sigma, gamma, tol):
    """:func:`_panels_and_vortices_tree` in two threads, every other chunk
    of targets each (the wake's nodes run downstream, so both get near and
    far ones; ``two_threads.in_two``: the one-thread walk for each share,
    no parallel region to compile).  At least one panel and one target."""
    out = np.empty((targets.shape[0], 2))
    tx, ty, tree, need, series = _panels_and_vortices_series(targets, q1, q2, sigma, gamma,
                                                             float(tol))

    def share(first):
        _walk_targets(np.int64(first), np.int64(2), targets, q1, q2, sigma, tx, ty, gamma, tree,
                      need, series, None, out)

    in_two(lambda: share(0), lambda: share(1))
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _near_series(targets, q1, q2, sigma, gamma, tol):
    """(tx, ty, tree, need, series) for :func:`body_velocity_near_tree`:
    as :func:`_panels_and_vortices_series` forms them, and besides a
    series for every leaf that a target may take as far (from the disc
    that holds the targets, as ``series._needed_terms`` tests the other
    clusters: the terms for the nearest point of that disc), about its own
    centre.  The panels' B_k and the vortices' A_(k-1) go into one table
    before a child's series is shifted to its parent (one shift, not one
    per table: rounding)."""
    n_p = q1.shape[0]
    length, tx, ty = _panel_frames(q1, q2)
    tree = _panel_tree(q1, q2, np.int64(_LEAF))
    start, stop, skip, centre, radius = tree
    need = _needed_terms(targets, start, stop, skip, centre, radius, tol, np.int64(_LEAF))
    tcx, tcy, spread = _targets_disc(targets)
    n_c = start.shape[0]
    for c in range(n_c):
        if stop[c] - start[c] > _LEAF:
            continue
        d = math.sqrt((centre[c, 0] - tcx) ** 2 + (centre[c, 1] - tcy) ** 2)
        if radius[c] < _RHO_MAX * (d + spread):
            nearest = d - spread
            if nearest > 0.0 and radius[c] < _RHO_MAX * nearest:
                need[c] = _series_terms(radius[c] / nearest, tol)
            else:
                need[c] = _series_terms(_RHO_MAX, tol)
    coef = np.empty(n_p, dtype=np.complex128)
    for j in range(n_p):
        coef[j] = complex(sigma[j] * tx[j], -sigma[j] * ty[j]) / TWO_PI
    vortices = gamma.shape[0] > 0
    vortex_coef = np.empty(n_p if vortices else 0, dtype=np.complex128)
    for j in range(vortex_coef.shape[0]):
        vortex_coef[j] = complex(0.0, -gamma[j] / TWO_PI)
    series = np.zeros((n_c, _N_TERMS), dtype=np.complex128)
    binomial = _BINOMIAL.copy()  # an array of the call's own, as _tree_series passes
    for c in range(n_c - 1, -1, -1):
        p = need[c]
        if p == 0:
            continue
        cx = centre[c, 0]
        cy = centre[c, 1]
        if stop[c] - start[c] <= _LEAF:
            _add_panel_series(q1, q2, coef, start[c], stop[c], cx, cy, p, series[c])
            if vortices:
                _add_point_series(q1, vortex_coef, start[c], stop[c], cx, cy, p, series[c])
            continue
        left = c + 1
        for child in (left, skip[left]):
            if need[child] >= p:  # shifted (a leaf's too, where it carries enough terms)
                delta = complex(centre[child, 0] - cx, centre[child, 1] - cy)
                _add_shifted_series(series[child], delta, binomial, p, series[c])
            else:
                _add_panel_series(q1, q2, coef, start[child], stop[child], cx, cy, p, series[c])
                if vortices:
                    _add_point_series(q1, vortex_coef, start[child], stop[child], cx, cy, p,
                                      series[c])
    return tx, ty, tree, need, series


def _binomial_table() -> np.ndarray:
    """(_N_TERMS, _N_TERMS) C(k, m) for the series' shifts, as _tree_series
    makes them at each call."""
    binom = np.zeros((_N_TERMS, _N_TERMS))
    for k in range(_N_TERMS):
        binom[k, 0] = 1.0
        for m in range(1, k + 1):
            binom[k, m] = binom[k - 1, m - 1] + (binom[k - 1, m] if m < k else 0.0)
    return binom


_BINOMIAL = _binomial_table()


@njit(cache=True, nogil=True, error_model="numpy")
def _walk_near_tree_serial(targets, q1, q2, sigma, gamma, tol, limits):
    """:func:`body_velocity_near_tree` in the calling thread."""
    out = np.empty((targets.shape[0], 2))
    tx, ty, tree, need, series = _near_series(targets, q1, q2, sigma, gamma, tol)
    _walk_targets(np.int64(0), np.int64(1), targets, q1, q2, sigma, tx, ty, gamma, tree,
                  need, series, limits, out)
    return out


def _walk_near_tree_in_two(targets, q1, q2, sigma, gamma, tol, limits):
    """:func:`body_velocity_near_tree` in two threads, every other chunk
    each (as :func:`_walk_tree_in_two`)."""
    out = np.empty((targets.shape[0], 2))
    tx, ty, tree, need, series = _near_series(targets, q1, q2, sigma, gamma, float(tol))

    def share(first):
        _walk_targets(np.int64(first), np.int64(2), targets, q1, q2, sigma, tx, ty, gamma,
                      tree, need, series, limits, out)

    in_two(lambda: share(0), lambda: share(1))
    return out


@njit(cache=True, inline="always", error_model="numpy")
def _terms_from(rho2, limits2):
    """The fewest terms p (1 <= p < limits2.size) with rho^2 <= limits2[p],
    rho^2 = ``rho2`` (the last where none is enough), by bisection (the
    limits rise with p)."""
    lo, hi = 1, limits2.shape[0] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if rho2 <= limits2[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True, nogil=True, error_model="numpy")
def _near_velocity_at(px, py, q1, q2, sigma, tx, ty, gamma, tree, need, series, limits):
    """:func:`_source_velocity_at` for :func:`body_velocity_near_tree`: a
    far cluster takes the terms that ``limits`` gives at its rho (the
    run's bound, not rounding's), at most its own, summed by Horner's rule
    in four independent chains (the powers k = 0, 1, 2, 3 mod 4, in
    1 / w^4)."""
    start, stop, skip, centre, radius = tree
    vx = 0.0  # panel by panel, times 2 pi
    vy = 0.0
    far = complex(0.0, 0.0)  # series part, u - i v
    c = 0
    while c < start.shape[0]:
        wx = px - centre[c, 0]
        wy = py - centre[c, 1]
        w2 = wx * wx + wy * wy
        r2 = radius[c] * radius[c]
        if need[c] > 0 and r2 < _RHO_MAX * _RHO_MAX * w2:
            p = min(_terms_from(r2 / w2, limits), need[c])
            q = complex(wx / w2, -wy / w2)  # 1 / w
            x = q * q
            y = x * x
            # sum_k a_k q^k in four chains, k = 4 j + r (r = 0 .. 3) in powers
            # of q^4, to the first multiple of four at or past p (the table
            # holds the terms past p, or zeros: _N_TERMS > 38)
            c0 = complex(0.0, 0.0)
            c1 = complex(0.0, 0.0)
            c2 = complex(0.0, 0.0)
            c3 = complex(0.0, 0.0)
            for k in range(4 * ((p - 1) // 4), -1, -4):
                c0 = c0 * y + series[c, k]
                c1 = c1 * y + series[c, k + 1]
                c2 = c2 * y + series[c, k + 2]
                c3 = c3 * y + series[c, k + 3]
            far += (c0 + q * c1 + x * (c2 + q * c3)) * q
            c = skip[c]
        elif stop[c] - start[c] <= _LEAF:
            for j in range(start[c], stop[c]):
                ax = q1[j, 0]
                ay = q1[j, 1]
                bx = q2[j, 0]
                by = q2[j, 1]
                ut, un = _source_terms(px, py, ax, ay, bx, by)
                vx += sigma[j] * (ut * tx[j] - un * ty[j])
                vy += sigma[j] * (ut * ty[j] + un * tx[j])
                if gamma.shape[0] > 0:
                    w = gamma[j] / ((px - ax) ** 2 + (py - ay) ** 2)
                    vx -= w * (py - ay)
                    vy += w * (px - ax)
            c = skip[c]
        else:
            c += 1
    return vx / TWO_PI + far.real, vy / TWO_PI - far.imag


# The body's terms on the wake are summed in chunks of this many targets:
# a chunk whose targets are all far from the whole body takes the root
# cluster's series at all of them at once (:func:`_root_series_at`).
_CHUNK = 64


@njit(cache=True, nogil=True, error_model="numpy")
def _walk_targets(first, stride, targets, q1, q2, sigma, tx, ty, gamma, tree, need, series,
                  limits, out):
    """The velocity at the targets of chunks first, first + stride, ...
    (``_CHUNK`` consecutive targets each): :func:`_source_velocity_at`
    where ``limits`` is None, else :func:`_near_velocity_at` with those
    term limits (numba compiles only the branch the argument's type takes).
    A chunk all of whose targets are far from the root cluster by
    :func:`series._cluster_far`'s test takes the root's series there in one
    vectorized pass instead."""
    n_t = targets.shape[0]
    start, stop, skip, centre, radius = tree
    acc = np.empty((4, _CHUNK))
    for chunk in range(first, (n_t + _CHUNK - 1) // _CHUNK, stride):
        i0 = chunk * _CHUNK
        i1 = min(n_t, i0 + _CHUNK)
        p = _root_terms(targets, i0, i1, centre, radius, need)
        if p > 0:
            _root_series_at(targets, i0, i1, centre, series, p, acc, out)
            continue
        for i in range(i0, i1):
            if limits is None:
                out[i, 0], out[i, 1] = _source_velocity_at(
                    targets[i, 0], targets[i, 1], q1, q2, sigma, tx, ty, gamma, tree, need,
                    series)
            else:
                out[i, 0], out[i, 1] = _near_velocity_at(
                    targets[i, 0], targets[i, 1], q1, q2, sigma, tx, ty, gamma, tree, need,
                    series, limits)


@njit(cache=True, nogil=True, error_model="numpy")
def _root_terms(targets, i0, i1, centre, radius, need):
    """The series terms the root cluster takes at targets i0 .. i1 - 1 by
    :func:`series._cluster_far` (the most of theirs), or 0 when one of
    them is not far enough from it."""
    if need[0] == 0:
        return 0
    r2_max = radius[0] * radius[0] / (_RHO_MAX * _RHO_MAX)
    w2_min = np.inf
    for i in range(i0, i1):
        wx = targets[i, 0] - centre[0, 0]
        wy = targets[i, 1] - centre[0, 1]
        w2 = wx * wx + wy * wy
        if not r2_max < w2:
            return 0
        w2_min = min(w2_min, w2)
    return min(_series_terms(radius[0] / math.sqrt(w2_min), _SERIES_TOL), need[0])


@njit(cache=True, nogil=True, error_model="numpy")
def _root_series_at(targets, i0, i1, centre, series, p, acc, out):
    """The root cluster's series of ``p`` terms at targets i0 .. i1 - 1,
    (u, v) into ``out``: Horner's rule with the loop over the targets
    innermost (the chain of products of one target is latency-bound, the
    targets' chains are independent and vectorize).  ``acc``: (4,
    _CHUNK) scratch."""
    n = i1 - i0
    qr = acc[0]
    qi = acc[1]
    ar = acc[2]
    ai = acc[3]
    for k in range(n):
        wx = targets[i0 + k, 0] - centre[0, 0]
        wy = targets[i0 + k, 1] - centre[0, 1]
        w2 = wx * wx + wy * wy
        qr[k] = wx / w2  # 1 / w
        qi[k] = -wy / w2
        ar[k] = series[0, p - 1].real
        ai[k] = series[0, p - 1].imag
    for term in range(p - 2, -1, -1):
        br = series[0, term].real
        bi = series[0, term].imag
        for k in range(n):
            r = ar[k] * qr[k] - ai[k] * qi[k] + br
            ai[k] = ar[k] * qi[k] + ai[k] * qr[k] + bi
            ar[k] = r
    for k in range(n):
        # F = acc / w = u - i v
        out[i0 + k, 0] = ar[k] * qr[k] - ai[k] * qi[k]
        out[i0 + k, 1] = -(ar[k] * qi[k] + ai[k] * qr[k])


@njit(cache=True, nogil=True, error_model="numpy")
def _doublet_potential_at(px, py, q1, q2, mu, tree, need, series):
    """Potential at (px, py) of the doublet panels (tree walk)."""
    start, stop, skip, centre, radius = tree
    near = 0.0  # panel by panel, times 2 pi
    far = 0.0
    c = 0
    while c < start.shape[0]:
        used, value = _cluster_far(px, py, c, centre, radius, need, series)
        if used:
            far += value.imag
            c = skip[c]
        elif stop[c] - start[c] <= _LEAF:
            for j in range(start[c], stop[c]):
                near += mu[j] * _subtended_angle(px, py, q1[j, 0], q1[j, 1], q2[j, 0], q2[j, 1])
            c = skip[c]
        else:
            c += 1
    return near / TWO_PI + far


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_tree(targets, q1, q2, mu):
    """(P,) potential at each target of doublet panels of strengths ``mu``
    (``dispatch.doublet_potential_sum`` picks this or the FMM).

    This is the wake-on-body term of the Dirichlet condition; it is evaluated
    once per time step (the free wake is frozen within a step).  Far
    clusters of panels are taken by their series, summed to rounding
    (module docstring).
    """
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    if n_p == 0 or n_t == 0:
        return np.zeros(n_t)
    out = np.empty(n_t)
    # Clusters by position, not along a rolled-up sheet (_spatial_order).
    order = _spatial_order(0.5 * (q1[:, 0] + q2[:, 0]), 0.5 * (q1[:, 1] + q2[:, 1]),
                           np.int64(_LEAF))
    q1 = q1[order]
    q2 = q2[order]
    mu = mu[order]
    tree = _panel_tree(q1, q2, np.int64(_LEAF))
    need = _needed_terms(targets, *tree, _SERIES_TOL, np.int64(_LEAF))
    coef = np.empty(n_p, dtype=np.complex128)
    for j in range(n_p):
        coef[j] = -mu[j] / TWO_PI
    series = _tree_series(q1, q2, coef, tree[0], tree[1], tree[2], tree[3], need,
                          np.bool_(False), np.int64(_LEAF))
    if n_t * n_p < _PARALLEL_PAIRS:
        for i in range(n_t):
            out[i] = _doublet_potential_at(targets[i, 0], targets[i, 1], q1, q2, mu, tree, need, series)
    else:
        for i in prange(n_t):
            out[i] = _doublet_potential_at(targets[i, 0], targets[i, 1], q1, q2, mu, tree, need, series)
    return out


# doublet_potential_tree_vectorized's leaves: at most this many panels
# (measured, 449 panels on the 300 points of a tandem 2 chords apart after
# 3 cycles: 0.32 ms at 64, 0.59 at 16, 0.49 at 32, 0.33 at 128; the pair's
# 0.19 against 0.39 at 16: a leaf's panels cost less in a vectorized loop
# than a series of up to _N_TERMS terms).
_VECTOR_LEAF = 64


@njit(cache=True, nogil=True, error_model="numpy")
def _doublet_potential_at_vectorized(px, py, x1, y1, x2, y2, mu, tree, need, series, work):
    """:func:`_doublet_potential_at` with each leaf's angles in a loop that
    vectorizes (the branchless :func:`panels._atan2`, into ``work``), then
    summed in the panels' order; (x1, y1), (x2, y2): the panels' end points'
    coordinates, contiguous; leaves of at most ``_VECTOR_LEAF`` panels."""
    start, stop, skip, centre, radius = tree
    near = 0.0  # panel by panel, times 2 pi
    far = 0.0
    c = 0
    while c < start.shape[0]:
        used, value = _cluster_far(px, py, c, centre, radius, need, series)
        if used:
            far += value.imag
            c = skip[c]
        elif stop[c] - start[c] <= _VECTOR_LEAF:
            j0 = start[c]
            n = stop[c] - j0
            ax = x1[j0:j0 + n]
            ay = y1[j0:j0 + n]
            bx = x2[j0:j0 + n]
            by = y2[j0:j0 + n]
            m = mu[j0:j0 + n]
            for k in range(n):
                r1x = ax[k] - px
                r1y = ay[k] - py
                r2x = bx[k] - px
                r2y = by[k] - py
                work[k] = m[k] * _atan2(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y)
            for k in range(n):
                near += work[k]
            c = skip[c]
        else:
            c += 1
    return near / TWO_PI + far


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_tree_vectorized(targets, q1, q2, mu):
    """:func:`doublet_potential_tree` with the panels of the leaves taken
    panel by panel in loops that vectorize: each panel's angle by the
    branchless arctangent (:func:`panels._atan2`, within a few units in
    the last place of atan2), leaves of at most ``_VECTOR_LEAF`` panels,
    the series summed to rounding as there, so within rounding of it.
    For a school's wakes, one body's wake passing another body near
    enough that many of its leaves are taken panel by panel there
    (measured, a tandem 2 chords apart after 3 cycles, 449 panels on 300
    points: 0.32 against 1.00 ms; a side-by-side pair 1 chord apart: 0.19
    against 0.48 ms)."""
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    if n_p == 0 or n_t == 0:
        return np.zeros(n_t)
    out = np.empty(n_t)
    leaf = np.int64(_VECTOR_LEAF)
    order = _spatial_order(0.5 * (q1[:, 0] + q2[:, 0]), 0.5 * (q1[:, 1] + q2[:, 1]), leaf)
    q1 = q1[order]
    q2 = q2[order]
    mu = mu[order]
    tree = _panel_tree(q1, q2, leaf)
    need = _needed_terms(targets, *tree, _SERIES_TOL, leaf)
    coef = np.empty(n_p, dtype=np.complex128)
    for j in range(n_p):
        coef[j] = -mu[j] / TWO_PI
    series = _tree_series(q1, q2, coef, tree[0], tree[1], tree[2], tree[3], need,
                          np.bool_(False), leaf)
    x1 = q1[:, 0].copy()
    y1 = q1[:, 1].copy()
    x2 = q2[:, 0].copy()
    y2 = q2[:, 1].copy()
    work = np.empty(_VECTOR_LEAF)
    for i in range(n_t):
        out[i] = _doublet_potential_at_vectorized(targets[i, 0], targets[i, 1], x1, y1, x2, y2,
                                                  mu, tree, need, series, work)
    return out
