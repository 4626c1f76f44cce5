"""The fast multipole sum of point vortices on themselves (a wake's
roll-up): one k-d tree for targets and sources and a symmetric walk that
takes each pair of clusters once, both ways (the far-pair bound of
``kernels/fmm_expansions.py`` is symmetric in the two radii: one p serves
the two M2L), and the roll-up's two sums (the wake on itself, the body on
the wake) in two balanced shares, one per thread.  Within the bound
of ``kernels/fmm.py``: 2 tol sum_j |Gamma_j| / (2 pi |z - z_j|) of the
direct sum at each vortex.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flexfin.kernels.fmm import (
    _PARALLEL_FMM_PAIRS,
    _STACK,
    _ordered_vortices,
    _unorder,
    _velocity,
    kd_order,
)
from flexfin.kernels.fmm_expansions import (
    _FMM_LEAF,
    _P_MAX,
    FMM_TOL,
    _binomials,
    _downward,
    _far_terms,
    _m2l,
    _m2l_matrix,
    _upward,
)
from flexfin.kernels.near import _cross_pairs, _leaf_pairs
from flexfin.kernels.panels import TWO_PI
from flexfin.kernels.tree import _panel_tree, _panels_and_vortices_series, _walk_targets
from flexfin.kernels.two_threads import in_two


@njit(cache=True, nogil=True, error_model="numpy")
def _split_pair(tree, a, b, out_a, out_b, k):
    """Write the pairs that (a, b) splits into at out[k:], return their
    count: a cluster with itself gives its halves with themselves and with
    each other (3), two clusters the wider one's halves with the other (2),
    two leaves nothing (0)."""
    start, stop, skip = tree[0], tree[1], tree[2]
    a_leaf = stop[a] - start[a] <= _FMM_LEAF
    b_leaf = stop[b] - start[b] <= _FMM_LEAF
    if a == b:
        if a_leaf:
            return 0
        left = a + 1
        right = skip[left]
        out_a[k] = left
        out_b[k] = left
        out_a[k + 1] = right
        out_b[k + 1] = right
        out_a[k + 2] = left
        out_b[k + 2] = right
        return 3
    if a_leaf and b_leaf:
        return 0
    if b_leaf or (not a_leaf and tree[4][a] >= tree[4][b]):
        out_a[k] = a + 1
        out_b[k] = b
        out_a[k + 1] = skip[a + 1]
        out_b[k + 1] = b
    else:
        out_a[k] = a
        out_b[k] = b + 1
        out_a[k + 1] = a
        out_b[k + 1] = skip[b + 1]
    return 2


@njit(cache=True, nogil=True, error_model="numpy")
def _self_walk(seed_a, seed_b, pos, gamma, eps, tol, tree, mult, weight, m2l, acc, local, terms):
    """The symmetric walk from the seed pairs: each pair of clusters once,
    far pairs by two M2L (into ``local``), leaf pairs one by one (into
    ``acc``, times 2 pi)."""
    start, stop = tree[0], tree[1]
    work = np.empty((2, _P_MAX))
    buf = np.empty((5, _FMM_LEAF))
    stack_a = np.empty(_STACK, dtype=np.int64)
    stack_b = np.empty(_STACK, dtype=np.int64)
    top = seed_a.shape[0]
    for k in range(top):  # (not a slice copy: that compiles numba's error message)
        stack_a[k] = seed_a[k]
        stack_b[k] = seed_b[k]
    while top > 0:
        top -= 1
        a = stack_a[top]
        b = stack_b[top]
        if a == b and stop[a] - start[a] <= _FMM_LEAF:
            _leaf_pairs(pos, gamma, start[a], stop[a], eps * eps, buf, acc)
            continue
        if a != b:
            p, dx, dy = _far_terms(tree, a, tree, b, eps, tol)
            if p > 0:
                if weight[b] > 0.0:
                    _m2l(mult[b], dx, dy, p, m2l, work, local[a])
                    terms[a] = max(terms[a], p)
                if weight[a] > 0.0:
                    _m2l(mult[a], -dx, -dy, p, m2l, work, local[b])
                    terms[b] = max(terms[b], p)
                continue
            if stop[a] - start[a] <= _FMM_LEAF and stop[b] - start[b] <= _FMM_LEAF:
                _cross_pairs(pos, gamma, start[a], stop[a], start[b], stop[b], eps * eps, buf,
                             acc)
                continue
        if top + 3 > _STACK:
            raise RuntimeError("fmm: pair stack overflow")
        top += _split_pair(tree, a, b, stack_a, stack_b, top)


@njit(cache=True, nogil=True, error_model="numpy")
def _self_seeds(tree, n_seeds):
    """About n_seeds pairs that together cover (root, root), split from it
    widest first, and their share (0 or 1) of two threads by estimated work
    (pairs of vortices, a cluster with itself half its square): the two
    threads' walks then write to different accumulators."""
    start, stop = tree[0], tree[1]
    cap = 3 * n_seeds + 3
    sa = np.zeros(cap, dtype=np.int64)
    sb = np.zeros(cap, dtype=np.int64)
    count = 1
    while count < n_seeds:
        widest = -1
        width = 0
        for k in range(count):
            w = (stop[sa[k]] - start[sa[k]]) + (stop[sb[k]] - start[sb[k]])
            if w > width and not (stop[sa[k]] - start[sa[k]] <= _FMM_LEAF
                                  and stop[sb[k]] - start[sb[k]] <= _FMM_LEAF):
                widest = k
                width = w
        if widest < 0:
            break
        a = sa[widest]
        b = sb[widest]
        sa[widest] = sa[count - 1]
        sb[widest] = sb[count - 1]
        count -= 1
        count += _split_pair(tree, a, b, sa, sb, count)
    cost = np.empty(count)
    for k in range(count):
        na = stop[sa[k]] - start[sa[k]]
        nb = stop[sb[k]] - start[sb[k]]
        cost[k] = 0.5 * na * na if sa[k] == sb[k] else float(na * nb)
    share = np.zeros(count, dtype=np.int64)
    load = np.zeros(2)
    for k in np.argsort(-cost):
        share[k] = 0 if load[0] <= load[1] else 1
        load[share[k]] += cost[k]
    return sa[:count].copy(), sb[:count].copy(), share


def _walk_shares(parts, seed_a, seed_b, n0, pos, gamma, eps, tol, tree, mult, weight, acc,
                 local, terms, also=None):
    """The symmetric walk's ``parts`` shares of seed pairs (share 0 the
    first ``n0``), each into its own accumulators, two at once
    (``two_threads.in_two``: the one-thread walk for each share, so that
    nothing of the walk compiles twice); ``also(part)``, where given, is
    called after share ``part``'s walk in its thread, for parts 0 and 1
    even where ``parts`` is 1 (the roll-up's body sum)."""
    m2l = _m2l_matrix(np.int64(_P_MAX))
    eps = float(eps)
    tol = float(tol)

    def share(part):
        if part < parts:
            lo = 0 if part == 0 else n0
            hi = n0 if part == 0 else seed_a.shape[0]
            _self_walk(seed_a[lo:hi], seed_b[lo:hi], pos, gamma, eps, tol, tree, mult, weight,
                       m2l, acc[part], local[part], terms[part])
        if also is not None:
            also(part)

    if parts == 1 and also is None:
        share(0)
    else:
        in_two(lambda: share(0), lambda: share(1))


@njit(cache=True, nogil=True, error_model="numpy")
def _self_setup(pos, coef, size, max_parts):
    """What the symmetric walk needs: the tree, the multipole series, the
    share count (two from ``_PARALLEL_FMM_PAIRS`` pairs where ``max_parts``
    is 2, else one), the seed pairs
    (:func:`_self_seeds`, share 0's first, each share in its own order)
    and zeroed accumulators per share."""
    n = pos.shape[0]
    leaf = np.int64(_FMM_LEAF)
    tree = _panel_tree(pos, pos, leaf)
    mult, weight = _upward(np.bool_(True), pos, pos, coef, size, tree, leaf,
                           _binomials(np.int64(_P_MAX)))
    n_c = tree[0].shape[0]
    parts = 2 if max_parts > 1 and n * n >= _PARALLEL_FMM_PAIRS and n_c > 1 else 1
    seed_a, seed_b, share = _self_seeds(tree, 24 if parts == 2 else 1)
    first = np.argsort(share, kind="mergesort")  # stable: each share's seeds as they came
    n0 = 0
    for k in range(share.shape[0]):
        n0 += share[k] == 0
    acc = np.zeros((parts, n, 2))
    local = np.zeros((parts, n_c, _P_MAX), dtype=np.complex128)
    terms = np.zeros((parts, n_c), dtype=np.int64)
    return tree, mult, weight, parts, seed_a[first], seed_b[first], n0, acc, local, terms


@njit(cache=True, nogil=True, error_model="numpy")
def _self_finish(pos, tree, parts, acc, local, terms):
    """The shares' accumulators summed, and the downward pass: F = u - i v."""
    n = pos.shape[0]
    for part in range(1, parts):
        acc[0] += acc[part]
        local[0] += local[part]
        for c in range(tree[0].shape[0]):
            terms[0, c] = max(terms[0, c], terms[part, c])
    out = np.empty(n, dtype=np.complex128)
    for i in range(n):
        out[i] = complex(acc[0, i, 0], -acc[0, i, 1]) / TWO_PI
    _downward(pos, tree, local[0], terms[0], out, np.empty(0, dtype=np.complex128))
    return out


def _fmm_self(pos, gamma, coef, size, eps, tol):
    """u - i v at each vortex of all of them (k-d order): one tree, and a
    symmetric walk that takes each pair of clusters once, both ways (the
    bound is symmetric in r_s, r_t: one p serves the two M2L).  Large sums
    split the walk into seed pairs shared by two threads, each with its
    own accumulators (summed at the end)."""
    tree, mult, weight, parts, seed_a, seed_b, n0, acc, local, terms = _self_setup(
        pos, coef, size, np.int64(2))
    _walk_shares(parts, seed_a, seed_b, n0, pos, gamma, eps, tol, tree, mult, weight, acc, local,
                 terms)
    return _self_finish(pos, tree, parts, acc, local, terms)


def _rollup(pos, g, coef, size, eps, tol, targets, b1, b2, sigma, gamma_b, body_tol):
    """The roll-up's two sums in two threads: (F = u - i v at the
    vortices ``pos`` (k-d order) of all of them, as :func:`_fmm_self`;
    (n, 2) velocity at ``targets`` (the same vortices in the caller's
    order) of the body's source panels and end vortices, as
    ``tree.body_velocity_tree``).  Two shares, each in one thread: the
    self walk's seed pairs split by estimated work (:func:`_self_seeds`)
    and every other chunk of targets of the body's sum.  The same
    arithmetic as the two calls apart, at any number of threads."""
    tree, mult, weight, parts, seed_a, seed_b, n0, acc, local, terms = _self_setup(
        pos, coef, size, np.int64(2))
    tx, ty, btree, need, series = _panels_and_vortices_series(targets, b1, b2, sigma, gamma_b,
                                                              float(body_tol))
    body = np.empty((targets.shape[0], 2))

    def body_share(part):
        _walk_targets(np.int64(part), np.int64(2), targets, b1, b2, sigma, tx, ty, gamma_b, btree,
                      need, series, None, body)

    _walk_shares(parts, seed_a, seed_b, n0, pos, g, eps, tol, tree, mult, weight, acc, local,
                 terms, also=body_share)
    return _self_finish(pos, tree, parts, acc, local, terms), body


def vortex_self_fmm(positions, gamma, core_radius, tol=FMM_TOL):
    """(M, 2) velocity [m/s] at each of M Rankine vortices induced by all
    of them (the roll-up; a vortex induces nothing on itself) by the FMM,
    with one k-d order and one tree for targets and sources: within
    2 tol sum_j |Gamma_j| / (2 pi |z - z_j|) of the direct sum."""
    return vortex_self_fmm_in_order(positions, gamma, core_radius, tol, kd_order(positions))


def vortex_self_fmm_in_order(positions, gamma, core_radius, tol, order):
    """:func:`vortex_self_fmm` with the vortices taken in ``order`` (a
    permutation of them, :func:`kd_order`)."""
    n = positions.shape[0]
    if n == 0:
        return np.zeros((n, 2))
    p, g, coef, size = _ordered_vortices(positions, gamma, order)
    return _velocity(_unorder(order, _fmm_self(p, g, coef, size, core_radius, tol)))


@njit(cache=True, nogil=True, error_model="numpy")
def vortex_self_fmm_serial(positions, gamma, core_radius, tol=FMM_TOL):
    """:func:`vortex_self_fmm` in the calling thread alone and without the
    GIL: its own k-d order, one tree and one symmetric walk from the root
    pair, all serial (no parallel region: it is meant for a second Python
    thread, alongside the solver's other work, and numba's workqueue layer
    does not take parallel regions from two threads at once).  Within the
    same bound of the direct sum."""
    n = positions.shape[0]
    if n == 0:
        return np.zeros((n, 2))
    order = kd_order(positions)
    p, g, coef, size = _ordered_vortices(positions, gamma, order)
    tree, mult, weight, parts, seed_a, seed_b, n0, acc, local, terms = _self_setup(p, coef, size, 1)
    _self_walk(seed_a, seed_b, p, g, core_radius, tol, tree, mult, weight, _m2l_matrix(_P_MAX),
               acc[0], local[0], terms[0])
    return _velocity(_unorder(order, _self_finish(p, tree, parts, acc, local, terms)))


def rollup_velocity_fmm_in_order(positions, gamma, core_radius, tol, order, q1, q2, sigma,
                                 body_gamma, body_tol=1e-16):
    """((M, 2) the velocity [m/s] at each of M Rankine vortices of all of
    them, as :func:`vortex_self_fmm_in_order`; (M, 2) the velocity there of
    a body's source panels (q1, q2, ``sigma`` [m/s]) and its end vortices
    ``body_gamma`` [m^2/s] at q1 (no core), as ``tree.body_velocity_tree``
    with its series bound ``body_tol``) in two balanced shares, one per
    thread (:func:`_rollup`): the same numbers as the two calls, faster
    in two threads.  At least one vortex and one body panel."""
    p, g, coef, size = _ordered_vortices(positions, gamma, order)
    f, body = _rollup(p, g, coef, size, core_radius, tol, positions, q1, q2, sigma, body_gamma,
                      body_tol)
    return _velocity(_unorder(order, f)), body

