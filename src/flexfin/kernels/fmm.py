"""Fast multipole sums (2D, complex variables) with a stated error bound:
the wake's vortices on themselves (the roll-up), the wake on the body and
the body on the wake, in O((P + M) p^2) instead of O(P M).

What is summed
--------------
Every sum is ``F(z) = sum_j c_j G_j(z)`` with a complex kernel of one of
three kinds (z = x + i y; the package docstring derives the panel forms):

* ``KIND_VORTEX``: point vortices, ``G_j = 1 / (z - z_j)``, c_j = -i Gamma_j / (2 pi),
  F = u - i v (Rankine core of radius eps in the near field);
* ``KIND_SOURCE``: source panels, ``G_j = ln((z - Q1_j)/(z - Q2_j))``,
  c_j = sigma_j conj(t_j) / (2 pi), F = u - i v;
* ``KIND_DOUBLET``: doublet panels, the same ``G_j``, c_j = -mu_j / (2 pi),
  phi = Im F (a panel's subtended angle: the pair of opposite vortices at
  its ends; for a cluster far away the series has no branch cut).

Algorithm (a dual-tree FMM)
---------------------------
Sources and targets each get a k-d tree of clusters (discs of radius r
about centre z0: each index range halved at its median along the wider
side of its box, :func:`tree._spatial_order`, and ``tree._panel_tree``).
Upward: each source cluster's multipole series

    F_S(z) = sum_{k>=1} a_k / (z - z_s)^k,
    points: a_k = sum_j c_j (z_j - z_s)^(k-1),
    panels: a_k = (1/k) sum_j c_j [(Q2_j - z_s)^k - (Q1_j - z_s)^k]

(children's series shifted to the parent's centre, M2M, exact for the terms
kept).  A dual walk of the two trees takes a (target cluster T, source
cluster S) pair, d = |z_t - z_s|, either

* far: its error bound below, with some p <= ``_P_MAX`` terms, is under
  ``tol`` and the target disc clears every Rankine core (d - r_s - r_t >=
  eps, where the core is exactly a point vortex): S's series becomes a
  local (Taylor) series about z_t (M2L, D = z_t - z_s),

      b_l = (-1/D)^l sum_{k=1}^{p} C(k+l-1, l) a_k / D^k,   l < p;

* both leaves: summed pair by pair with the exact formulas (core, panel
  angles and jumps untouched; ``kernels/near.py``);
* else the wider cluster is split.

Downward: local series are shifted to the children (L2L, exact: a
polynomial moved) and evaluated at the targets of the leaves (L2P).

Error bound (stated, and tested in tests/unit/test_fast_sums.py)
-----------------------------------------------------------------
With A_S = sum_{j in S} |c_j| (points) or sum_j |c_j| l_j (panels, l_j the
length), |a_k| <= A_S r_s^(k-1).  For a target z in T, the error of the
far pair is the local tail of the exact field plus the local part of the
multipole tail, each a geometric series (the second: the local
coefficients of sum_{k>p} a_k / (z - z_s)^k, bounded term by term and
summed over all l by sum_l C(k+l-1, l) x^l = (1 - x)^-k, x = r_t / d):

    |F_S(z) - L_p M_p F_S(z)| <= A_S [ q_t^p / ((1 - q_t)(d - r_s))
                                       + q_s^p / ((1 - q_s)(d - r_t)) ],
    q_t = r_t / (d - r_s),  q_s = r_s / (d - r_t).

A pair is taken far with the fewest p that bring the bracket under
``tol / d``.  Each source is in one far cluster at most, with
|z - z_j| <= d + r_s + r_t < 2 d (q_t, q_s < 1), so at every target

    |F_fast(z) - F_direct(z)| <= 2 tol sum_j |c_j| w_j / |z - z_j|   (+ rounding),

w_j = 1 (points) or l_j (panels): ``tol`` is relative to the sum of the
sizes of the terms.  ``FMM_TOL`` is the default (chosen in
docs/performance.md, "Fast multipole sums", from the paper-resolution run).

The gradient (``doublet_potential_gradient_fmm``)
-------------------------------------------------
A doublet panel's velocity is that of its end vortices: with W = -i F the
complex potential (Re W = Im F = phi), u - i v = W' = -i F'.  The far
field of F' is the derivative of the same local series,
sum_l l b_l u^(l-1) (one pass gives both), the near field the end
vortices' exact velocities (no core).  Differentiating the two tails
above term by term (|beta_l| <= A_S / (d - r_s)^(l+1) for the exact
field's Taylor coefficients; sum_l l C(k+l-1, l) x^(l-1) = k (1 - x)^-(k+1)):

    |F_S'(z) - (L_p M_p F_S)'(z)| <= A_S [ q_t^(p-1) (p (1 - q_t) + q_t) / ((1 - q_t)^2 (d - r_s)^2)
                       + q_s^p ((p + 1)(1 - q_s) + q_s) / ((1 - q_s)^2 (d - r_t)^2) ],

and a far pair takes the fewest p that bring both this bracket under
``tol / d^2`` and the potential's under ``tol / d`` (the gradient's needs
one term more, mostly).  With |z - z_j| < 2 d as above, at every target

    |grad_fast(z) - grad_direct(z)| <= 4 tol sum_j |c_j| l_j / |z - z_j|^2   (+ rounding).

The order of the sources
------------------------
The clusters are the halves of index ranges of the sources in k-d order
(:func:`kd_order`).  Any permutation gives sums within the bound (each
cluster's centre and radius come from its members' positions); an order
that no longer matches the positions only gives wider clusters, fewer far
pairs and a slower call.  The ``*_in_order`` entry points take the order
of their sources from the caller: a wake keeps one order of its nodes for
the roll-up, its potential and its gradient on the body, and from step to
step (``flexfin.fluid.wake``, ``Wake.free_node_order``); the other entry points
order their sources themselves.

Cost: p^2 per far pair, a leaf's pairs in the near field.  From
``_PARALLEL_FMM_PAIRS`` (target, source) pairs and ``_PARALLEL_FMM_TARGETS``
targets the walk runs in two threads: the target tree's two halves
(disjoint outputs), or for the roll-up's symmetric walk two shares of seed
pairs, each thread with its own accumulators, summed before the downward
pass (``rollup_velocity_fmm_in_order`` gives each share half the body's
sum on the wake too).  The ordering, tree building, upward and downward
passes are serial (for the wake's potential on the body the upward pass
over the wake's panels is a third of a call).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from flexfin.kernels.near import (
    _cross_pairs,
    _leaf_pairs,
    _near_doublets,
    _near_doublets_gradient,
    _near_sources,
    _near_vortices,
)
from flexfin.kernels.panels import TWO_PI, _panel_frames
from flexfin.kernels.series import _add_panel_series, _add_point_series, _add_shifted_series
from flexfin.kernels.tree import (
    _panel_tree,
    _panels_and_vortices_series,
    _spatial_order,
    _walk_targets,
)

KIND_VORTEX = 0
KIND_SOURCE = 1
KIND_DOUBLET = 2
# Doublet panels' potential and its gradient in one pass (F and F').
KIND_DOUBLET_GRADIENT = 3

# Default bound ``tol`` (relative to the sum of the terms' sizes, above).
# At 1e-6 the rigid paper-resolution run's eta moved by 1.6e-6 relative
# to the exact sums (over the 1e-6); 1e-8 costs 10-20 % more per
# call (docs/performance.md, "Fast multipole sums").
FMM_TOL = 1.0e-8
# Most series terms a far pair may use; a pair needing more is split.
_P_MAX = 24
# Clusters of at most this many points or panels are leaves (a multiple of
# near._LANES: the near fields pad a leaf to one in scratch rows this long).
_FMM_LEAF = 48
# Calls with fewer (target, source) pairs than this walk in one thread, and
# calls with fewer targets than _PARALLEL_FMM_TARGETS too: the body's 700
# collocation points in two threads took longer than in one (the wake's
# potential 2.4 against 2.1 ms, its gradient 1.81 against 1.45 ms at 6400
# nodes: waking the second thread and the halves' imbalance).
_PARALLEL_FMM_PAIRS = 1_000_000
_PARALLEL_FMM_TARGETS = 2000
# Depth-first stack of (target, source) cluster pairs: the walk holds at
# most about (depth of both trees) x 2 pairs.
_STACK = 4096


@njit(cache=True, nogil=True, error_model="numpy")
def _binomials(n):
    """Table C[m, k] = binomial(m, k), 0 <= k <= m < n (floats)."""
    c = np.zeros((n, n))
    for m in range(n):
        c[m, 0] = 1.0
        for k in range(1, m + 1):
            c[m, k] = c[m - 1, k - 1] + c[m - 1, k]
    return c


@njit(cache=True, nogil=True, error_model="numpy")
def _upward(points, q1, q2, coef, size, tree, leaf, binom):
    """Multipole series (n_clusters, _P_MAX), a_k at index k - 1, of every
    cluster, and A_S (the bound's weight): ``size`` is |c_j| w_j."""
    start, stop, skip, centre, radius = tree
    n_c = start.shape[0]
    mult = np.zeros((n_c, _P_MAX), dtype=np.complex128)
    weight = np.zeros(n_c)
    for c in range(n_c - 1, -1, -1):
        cx = centre[c, 0]
        cy = centre[c, 1]
        if stop[c] - start[c] <= leaf:
            if points:
                _add_point_series(q1, coef, start[c], stop[c], cx, cy, _P_MAX, mult[c])
            else:
                _add_panel_series(q1, q2, coef, start[c], stop[c], cx, cy, _P_MAX, mult[c])
            for j in range(start[c], stop[c]):
                weight[c] += size[j]
        else:
            left = c + 1
            for child in (left, skip[left]):
                delta = complex(centre[child, 0] - cx, centre[child, 1] - cy)
                _add_shifted_series(mult[child], delta, binom, _P_MAX, mult[c])
                weight[c] += weight[child]
    return mult, weight


@njit(cache=True, nogil=True, error_model="numpy")
def _terms_needed(d, rs, rt, tol, p_max):
    """Fewest p <= p_max with the far pair's bound under tol / d, else 0."""
    if d <= rs + rt:
        return 0
    qt = rt / (d - rs)
    qs = rs / (d - rt)
    ft = 1.0 / ((1.0 - qt) * (1.0 - rs / d))  # times d: the bound relative to A_S / d
    fs = 1.0 / ((1.0 - qs) * (1.0 - rt / d))
    pt = qt
    ps = qs
    for p in range(1, p_max + 1):
        if pt * ft + ps * fs <= tol:
            return p
        pt *= qt
        ps *= qs
    return 0


@njit(cache=True, nogil=True, error_model="numpy")
def _gradient_terms_needed(d, rs, rt, tol, p_max):
    """Fewest p <= p_max with the far pair's gradient bound (module
    docstring, "The gradient") under tol / d^2, else 0."""
    if d <= rs + rt:
        return 0
    qt = rt / (d - rs)
    qs = rs / (d - rt)
    ft = 1.0 / ((1.0 - qt) * (1.0 - rs / d)) ** 2  # times d^2: relative to A_S / d^2
    fs = 1.0 / ((1.0 - qs) * (1.0 - rt / d)) ** 2
    pt = 1.0  # qt^(p - 1)
    ps = qs  # qs^p
    for p in range(1, p_max + 1):
        if (pt * (p * (1.0 - qt) + qt) * ft + ps * ((p + 1) * (1.0 - qs) + qs) * fs) <= tol:
            return p
        pt *= qt
        ps *= qs
    return 0


@njit(cache=True, nogil=True, error_model="numpy")
def _m2l_matrix(n):
    """M[k, l] = C(k + l, l): the M2L weights of a_(k+1) / D^(k+1) in b_l
    (rows contiguous in l, so that the M2L loop over l vectorizes)."""
    c = _binomials(2 * n)
    m = np.empty((n, n))
    for k in range(n):
        for l in range(n):
            m[k, l] = c[k + l, l]
    return m


@njit(cache=True, nogil=True, error_model="numpy")
def _m2l(a, dx, dy, p, m2l, work, local):
    """Add to ``local`` (b_l, l < p) the Taylor series about the target
    centre of the multipole series ``a`` (p terms), D = dx + i dy:
    b_l = (-1/D)^l sum_k C(k+l, l) a_(k+1) / D^(k+1) (0-based k).
    ``work``: (2, _P_MAX) scratch rows."""
    inv = 1.0 / complex(dx, dy)
    e = inv
    br = work[0]
    bi = work[1]
    for l in range(p):
        br[l] = 0.0
        bi[l] = 0.0
    for k in range(p):
        ek = a[k] * e  # a_(k+1) / D^(k+1)
        e = e * inv
        er = ek.real
        ei = ek.imag
        row = m2l[k]
        for l in range(p):
            br[l] += row[l] * er
            bi[l] += row[l] * ei
    sign = -inv
    factor = complex(1.0, 0.0)
    for l in range(p):
        local[l] += complex(br[l], bi[l]) * factor
        factor = factor * sign


@njit(cache=True, nogil=True, error_model="numpy")
def _shift_local(b, dx, dy, p, out):
    """Add the polynomial sum_l b_l u^l (l < p) re-centred by delta =
    dx + i dy (u = u' + delta) to out: repeated Horner steps (exact)."""
    c = b[:p].copy()
    delta = complex(dx, dy)
    for k in range(p - 1):
        for j in range(p - 2, k - 1, -1):
            c[j] += delta * c[j + 1]
    for j in range(p):
        out[j] += c[j]


@njit(cache=True, nogil=True, error_model="numpy")
def _downward(targets, tree, local, terms, out, dout):
    """Shift the local series down the target tree (parents, of lower
    preorder index, before their children) and add them at the leaves'
    targets (L2L, L2P); where ``dout`` is not empty, their derivatives
    there too (F', the same polynomial differentiated)."""
    start, stop, skip, centre, radius = tree
    work = np.empty((6, _FMM_LEAF))
    for c in range(start.shape[0]):
        p = terms[c]
        if p == 0:
            continue
        if stop[c] - start[c] > _FMM_LEAF:
            left = c + 1
            for child in (left, skip[left]):
                _shift_local(local[c], centre[child, 0] - centre[c, 0],
                             centre[child, 1] - centre[c, 1], p, local[child])
                terms[child] = max(terms[child], p)
        else:
            _evaluate_local(targets, start[c], stop[c], centre[c, 0], centre[c, 1], local[c], p,
                            work, out, dout)


@njit(cache=True, nogil=True, error_model="numpy")
def _evaluate_local(targets, i0, i1, cx, cy, b, p, work, out, dout):
    """Add sum_l b_l u^l (l < p, u = z - (cx + i cy)) at targets i0 <= i <
    i1 (at most _FMM_LEAF) to ``out`` and, where ``dout`` is not empty, its
    derivative to ``dout``: Horner's rule with the loop over the targets
    innermost (it vectorizes; one target's chain of complex products is
    latency-bound), the complex products written out as numba forms them
    (the same bits).  ``work``: (6, _FMM_LEAF) scratch."""
    n = i1 - i0
    ur = work[0]
    ui = work[1]
    ar = work[2]
    ai = work[3]
    dr = work[4]
    di = work[5]
    top = b[p - 1]
    for k in range(n):
        ur[k] = targets[i0 + k, 0] - cx
        ui[k] = targets[i0 + k, 1] - cy
        ar[k] = top.real
        ai[k] = top.imag
        dr[k] = 0.0
        di[k] = 0.0
    gradient = dout.shape[0] > 0
    for l in range(p - 2, -1, -1):
        br = b[l].real
        bi = b[l].imag
        if gradient:  # the derivative's Horner step, before acc moves on
            for k in range(n):
                xr = dr[k] * ur[k] - di[k] * ui[k]
                xi = dr[k] * ui[k] + di[k] * ur[k]
                dr[k] = xr + ar[k]
                di[k] = xi + ai[k]
        for k in range(n):
            xr = ar[k] * ur[k] - ai[k] * ui[k]
            xi = ar[k] * ui[k] + ai[k] * ur[k]
            ar[k] = xr + br
            ai[k] = xi + bi
    for k in range(n):
        out[i0 + k] += complex(ar[k], ai[k])
        if gradient:
            dout[i0 + k] += complex(dr[k], di[k])


@njit(cache=True, nogil=True, error_model="numpy")
def _far_terms(tree_t, t, tree_s, s, eps, tol):
    """(p, dx, dy): the terms a far pair (target cluster t, source cluster
    s) needs, 0 if it is not far (the bound, and every Rankine core clear
    of the target disc), and D = z_t - z_s."""
    dx = tree_t[3][t, 0] - tree_s[3][s, 0]
    dy = tree_t[3][t, 1] - tree_s[3][s, 1]
    d = math.sqrt(dx * dx + dy * dy)
    rs = tree_s[4][s]
    rt = tree_t[4][t]
    if d - rs - rt < eps:
        return 0, dx, dy
    return _terms_needed(d, rs, rt, tol, _P_MAX), dx, dy


@njit(cache=True, nogil=True, error_model="numpy")
def _walk(kind, root_t, targets, q1, q2, strength, tx, ty, eps, tol, ttree, stree, mult, weight,
          m2l, local, terms, out, dout):
    """The dual walk from (target cluster root_t, source root): far pairs
    into ``local`` (M2L), leaf pairs into ``out`` (and, for
    ``KIND_DOUBLET_GRADIENT``, ``dout``) one by one.  Writes only to
    root_t's subtree (its clusters and targets)."""
    points = kind == KIND_VORTEX
    s_start, s_stop, s_skip = stree[0], stree[1], stree[2]
    t_start, t_stop, t_skip = ttree[0], ttree[1], ttree[2]
    work = np.empty((2, _P_MAX))
    buf = np.empty((6, _FMM_LEAF))
    stack_t = np.empty(_STACK, dtype=np.int64)
    stack_s = np.empty(_STACK, dtype=np.int64)
    stack_t[0] = root_t
    stack_s[0] = 0
    top = 1
    while top > 0:
        top -= 1
        t = stack_t[top]
        s = stack_s[top]
        if weight[s] == 0.0:
            continue  # no strength: nothing to add (a wake's zero panels)
        p, dx, dy = _far_terms(ttree, t, stree, s, eps, tol)
        if p > 0 and kind == KIND_DOUBLET_GRADIENT:
            # enough terms for the gradient's bound too (one more, mostly)
            pg = _gradient_terms_needed(math.sqrt(dx * dx + dy * dy), stree[4][s], ttree[4][t],
                                        tol, _P_MAX)
            p = max(p, pg) if pg > 0 else 0
        if p > 0:
            _m2l(mult[s], dx, dy, p, m2l, work, local[t])
            terms[t] = max(terms[t], p)
            continue
        t_leaf = t_stop[t] - t_start[t] <= _FMM_LEAF
        s_leaf = s_stop[s] - s_start[s] <= _FMM_LEAF
        if t_leaf and s_leaf:
            if points:
                _near_vortices(targets, t_start[t], t_stop[t], q1, strength,
                               s_start[s], s_stop[s], eps * eps, buf, out)
            elif kind == KIND_DOUBLET_GRADIENT:
                _near_doublets_gradient(targets, t_start[t], t_stop[t], q1, q2, strength,
                                        s_start[s], s_stop[s], buf, out, dout)
            elif kind == KIND_SOURCE:
                _near_sources(targets, t_start[t], t_stop[t], q1, q2, strength, tx, ty,
                              s_start[s], s_stop[s], out)
            else:
                _near_doublets(targets, t_start[t], t_stop[t], q1, q2, strength, s_start[s],
                               s_stop[s], buf, out)
            continue
        if top + 2 > _STACK:
            raise RuntimeError("fmm: pair stack overflow")
        if s_leaf or (not t_leaf and ttree[4][t] >= stree[4][s]):
            stack_t[top] = t + 1
            stack_s[top] = s
            stack_t[top + 1] = t_skip[t + 1]
            stack_s[top + 1] = s
        else:
            stack_t[top] = t
            stack_s[top] = s + 1
            stack_t[top + 1] = t
            stack_s[top + 1] = s_skip[s + 1]
        top += 2


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def _walk_halves(kind, targets, q1, q2, strength, tx, ty, eps, tol, ttree, stree, mult, weight,
                 m2l, local, terms, out, dout):
    """The dual walk of the target tree's two halves, one per thread (they
    write to disjoint targets and clusters).  Nothing else in this parallel
    function: every array expression of a ``parallel=True`` function is a
    parallel loop of its own, which wakes the threads (on a busy machine a
    wait of milliseconds each)."""
    for part in prange(2):
        root = 1 if part == 0 else ttree[2][1]
        _walk(kind, root, targets, q1, q2, strength, tx, ty, eps, tol, ttree, stree, mult, weight,
              m2l, local, terms, out, dout)


@njit(cache=True, nogil=True, error_model="numpy")
def _fmm(kind, targets, q1, q2, strength, tx, ty, coef, size, eps, tol):
    """F at every target (targets and sources already in k-d order), and
    F' for ``KIND_DOUBLET_GRADIENT`` (else an empty array): upward pass,
    dual walk, downward pass (module docstring).  Large calls walk the
    target tree's two halves in two threads (they write to disjoint
    targets and clusters)."""
    n_t = targets.shape[0]
    out = np.zeros(n_t, dtype=np.complex128)
    dout = np.zeros(n_t if kind == KIND_DOUBLET_GRADIENT else 0, dtype=np.complex128)
    m2l = _m2l_matrix(_P_MAX)
    stree = _panel_tree(q1, q2, _FMM_LEAF)
    ttree = _panel_tree(targets, targets, _FMM_LEAF)
    mult, weight = _upward(kind == KIND_VORTEX, q1, q2, coef, size, stree, _FMM_LEAF,
                           _binomials(_P_MAX))
    n_ct = ttree[0].shape[0]
    local = np.zeros((n_ct, _P_MAX), dtype=np.complex128)
    terms = np.zeros(n_ct, dtype=np.int64)
    if n_ct == 1 or n_t * q1.shape[0] < _PARALLEL_FMM_PAIRS or n_t < _PARALLEL_FMM_TARGETS:
        _walk(kind, 0, targets, q1, q2, strength, tx, ty, eps, tol, ttree, stree, mult, weight,
              m2l, local, terms, out, dout)
    else:
        _walk_halves(kind, targets, q1, q2, strength, tx, ty, eps, tol, ttree, stree, mult,
                     weight, m2l, local, terms, out, dout)
    _downward(targets, ttree, local, terms, out, dout)
    return out, dout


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
    stack_a[:top] = seed_a
    stack_b[:top] = seed_b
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


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def _self_walk_shares(parts, seed_a, seed_b, n0, pos, gamma, eps, tol, tree, mult, weight, m2l,
                      acc, local, terms):
    """The symmetric walk's ``parts`` shares of seed pairs (share 0 the
    first ``n0``), one per thread, each into its own accumulators.  Only
    the loop over the shares in this parallel function (see
    :func:`_walk_halves`)."""
    for part in prange(parts):
        lo = 0 if part == 0 else n0
        hi = n0 if part == 0 else seed_a.shape[0]
        _self_walk(seed_a[lo:hi], seed_b[lo:hi], pos, gamma, eps, tol, tree, mult, weight, m2l,
                   acc[part], local[part], terms[part])


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def _rollup_shares(parts, seed_a, seed_b, n0, pos, gamma, eps, tol, tree, mult, weight, m2l,
                   acc, local, terms, targets, b1, b2, sigma, gamma_b, tx, ty, btree, need,
                   series, body):
    """:func:`_self_walk_shares` in two shares (one of them empty where
    ``parts`` is 1), each share also summing the body's velocity at every
    other chunk of targets (``tree.body_velocity_tree``'s walk, serial)."""
    for part in prange(2):
        if part < parts:
            lo = 0 if part == 0 else n0
            hi = n0 if part == 0 else seed_a.shape[0]
            _self_walk(seed_a[lo:hi], seed_b[lo:hi], pos, gamma, eps, tol, tree, mult, weight,
                       m2l, acc[part], local[part], terms[part])
        _walk_targets(part, 2, targets, b1, b2, sigma, tx, ty, gamma_b, btree, need, series,
                      body)


@njit(cache=True, nogil=True, error_model="numpy")
def _self_setup(pos, coef, size, max_parts):
    """What the symmetric walk needs: the tree, the multipole series, the
    share count (two from ``_PARALLEL_FMM_PAIRS`` pairs where ``max_parts``
    is 2, else one), the seed pairs
    (:func:`_self_seeds`, share 0's first, each share in its own order)
    and zeroed accumulators per share."""
    n = pos.shape[0]
    tree = _panel_tree(pos, pos, _FMM_LEAF)
    mult, weight = _upward(True, pos, pos, coef, size, tree, _FMM_LEAF, _binomials(_P_MAX))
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


@njit(cache=True, nogil=True, error_model="numpy")
def _fmm_self(pos, gamma, coef, size, eps, tol):
    """u - i v at each vortex of all of them (k-d order): one tree, and a
    symmetric walk that takes each pair of clusters once, both ways (the
    bound is symmetric in r_s, r_t: one p serves the two M2L).  Large sums
    split the walk into seed pairs shared by two threads, each with its
    own accumulators (summed at the end)."""
    tree, mult, weight, parts, seed_a, seed_b, n0, acc, local, terms = _self_setup(pos, coef,
                                                                                   size, 2)
    _self_walk_shares(parts, seed_a, seed_b, n0, pos, gamma, eps, tol, tree, mult, weight,
                      _m2l_matrix(_P_MAX), acc, local, terms)
    return _self_finish(pos, tree, parts, acc, local, terms)


@njit(cache=True, nogil=True, error_model="numpy")
def _rollup(pos, g, coef, size, eps, tol, targets, b1, b2, sigma, gamma_b, body_tol):
    """The roll-up's two sums in one parallel region: (F = u - i v at the
    vortices ``pos`` (k-d order) of all of them, as :func:`_fmm_self`;
    (n, 2) velocity at ``targets`` (the same vortices in the caller's
    order) of the body's source panels and end vortices, as
    ``tree.body_velocity_tree``).  Two shares, each in one thread and each
    with serial kernels only (numba's workqueue layer aborts on nested
    parallel regions): the self walk's seed pairs split by estimated work
    (:func:`_self_seeds`) and every other target of the body's sum.  The
    same arithmetic as the two calls apart, at any number of threads."""
    tree, mult, weight, parts, seed_a, seed_b, n0, acc, local, terms = _self_setup(pos, coef,
                                                                                   size, 2)
    tx, ty, btree, need, series = _panels_and_vortices_series(targets, b1, b2, sigma, gamma_b,
                                                              body_tol)
    body = np.empty((targets.shape[0], 2))
    _rollup_shares(parts, seed_a, seed_b, n0, pos, g, eps, tol, tree, mult, weight,
                   _m2l_matrix(_P_MAX), acc, local, terms, targets, b1, b2, sigma, gamma_b, tx, ty,
                   btree, need, series, body)
    return _self_finish(pos, tree, parts, acc, local, terms), body


@njit(cache=True, nogil=True, error_model="numpy")
def kd_order(points):
    """(n,) the k-d order of ``points`` (n, 2), a permutation: each index
    range of the FMM's trees halved at its median along the wider side of
    its box (:func:`tree._spatial_order`, leaves of ``_FMM_LEAF``).  The
    ``*_in_order`` sums take such an order of their sources (computed once
    for all the sums of a step, or kept from the last step: any permutation
    gives the same sums to within the bound, since every cluster's centre
    and radius come from the positions; a worse one is only slower)."""
    return _spatial_order(points[:, 0], points[:, 1], _FMM_LEAF)


@njit(cache=True, nogil=True, error_model="numpy")
def _unorder(order, values):
    out = np.empty_like(values)
    for i in range(order.shape[0]):
        out[order[i]] = values[i]
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _ordered_vortices(positions, gamma, order):
    """(positions, gamma, coef, size) of point vortices taken in ``order``:
    the FMM's coefficients c_j = -i Gamma_j / (2 pi) and bound weights
    |Gamma_j| / (2 pi)."""
    p = positions[order]
    g = gamma[order]
    coef = np.empty(g.shape[0], dtype=np.complex128)
    for j in range(g.shape[0]):
        coef[j] = complex(0.0, -g[j] / TWO_PI)
    return p, g, coef, np.abs(g) / TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _velocity(f):
    """(n, 2) (u, v) from F = u - i v."""
    res = np.empty((f.shape[0], 2))
    for i in range(f.shape[0]):
        res[i, 0] = f[i].real
        res[i, 1] = -f[i].imag
    return res


@njit(cache=True, nogil=True, error_model="numpy")
def vortex_velocity_fmm(targets, positions, gamma, core_radius, tol=FMM_TOL):
    """(P, 2) velocity [m/s] at ``targets`` of point vortices (circulation
    ``gamma`` [m^2/s], Rankine core ``core_radius`` [m]) by the FMM: within
    2 tol sum_j |Gamma_j| / (2 pi |z - z_j|) of the direct sum at each target."""
    return vortex_velocity_fmm_in_order(targets, positions, gamma, core_radius, tol,
                                        kd_order(positions))


@njit(cache=True, nogil=True, error_model="numpy")
def vortex_velocity_fmm_in_order(targets, positions, gamma, core_radius, tol, order):
    """:func:`vortex_velocity_fmm` with the vortices taken in ``order`` (a
    permutation of them, :func:`kd_order`)."""
    n_t = targets.shape[0]
    if n_t == 0 or positions.shape[0] == 0:
        return np.zeros((n_t, 2))
    t_order = kd_order(targets)
    s_sorted, g, coef, size = _ordered_vortices(positions, gamma, order)
    dummy = np.empty(0)
    f, _ = _fmm(KIND_VORTEX, targets[t_order], s_sorted, s_sorted, g, dummy, dummy, coef, size,
                core_radius, tol)
    return _velocity(_unorder(t_order, f))


@njit(cache=True, nogil=True, error_model="numpy")
def vortex_self_fmm(positions, gamma, core_radius, tol=FMM_TOL):
    """(M, 2) velocity [m/s] at each of M Rankine vortices induced by all
    of them (the roll-up; a vortex induces nothing on itself) by the FMM,
    with one k-d order and one tree for targets and sources: within
    2 tol sum_j |Gamma_j| / (2 pi |z - z_j|) of the direct sum."""
    return vortex_self_fmm_in_order(positions, gamma, core_radius, tol, kd_order(positions))


@njit(cache=True, nogil=True, error_model="numpy")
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


@njit(cache=True, nogil=True, error_model="numpy")
def rollup_velocity_fmm_in_order(positions, gamma, core_radius, tol, order, q1, q2, sigma,
                                 body_gamma, body_tol=1e-16):
    """((M, 2) the velocity [m/s] at each of M Rankine vortices of all of
    them, as :func:`vortex_self_fmm_in_order`; (M, 2) the velocity there of
    a body's source panels (q1, q2, ``sigma`` [m/s]) and its end vortices
    ``body_gamma`` [m^2/s] at q1 (no core), as ``tree.body_velocity_tree``
    with its series bound ``body_tol``) in one parallel region of two
    balanced shares (:func:`_rollup`): the same numbers as the two calls,
    faster in two threads.  At least one vortex and one body panel."""
    p, g, coef, size = _ordered_vortices(positions, gamma, order)
    f, body = _rollup(p, g, coef, size, core_radius, tol, positions, q1, q2, sigma, body_gamma,
                      body_tol)
    return _velocity(_unorder(order, f)), body


@njit(cache=True, nogil=True, error_model="numpy")
def _panel_order(q1, q2):
    """k-d order of panels by mid-point."""
    return _spatial_order(0.5 * (q1[:, 0] + q2[:, 0]), 0.5 * (q1[:, 1] + q2[:, 1]), _FMM_LEAF)


@njit(cache=True, nogil=True, error_model="numpy")
def source_velocity_fmm(targets, q1, q2, sigma, tol=FMM_TOL):
    """(P, 2) velocity [m/s] at ``targets`` of source panels (strengths
    ``sigma`` [m/s]) by the FMM: within 2 tol sum_j |sigma_j| l_j /
    (2 pi |z - z_j|) of the panel-by-panel sum at each target."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros((n_t, 2))
    t_order = kd_order(targets)
    s_order = _panel_order(q1, q2)
    a = q1[s_order]
    b = q2[s_order]
    s = sigma[s_order]
    length, tx, ty = _panel_frames(a, b)
    coef = np.empty(s.shape[0], dtype=np.complex128)
    for j in range(s.shape[0]):
        coef[j] = complex(s[j] * tx[j], -s[j] * ty[j]) / TWO_PI
    size = np.abs(s) * length / TWO_PI
    f, _ = _fmm(KIND_SOURCE, targets[t_order], a, b, s, tx, ty, coef, size, 0.0, tol)
    return _velocity(_unorder(t_order, f))


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_fmm(targets, q1, q2, mu, tol=FMM_TOL):
    """(P,) potential at ``targets`` of doublet panels (strengths ``mu``
    [m^2/s]) by the FMM: within 2 tol sum_j |mu_j| l_j / (2 pi |z - z_j|)
    of the panel-by-panel sum at each target."""
    return doublet_potential_fmm_in_order(targets, q1, q2, mu, tol, _panel_order(q1, q2))


@njit(cache=True, nogil=True, error_model="numpy")
def _doublet_fmm(kind, targets, q1, q2, mu, tol, order):
    """F (and F' for ``KIND_DOUBLET_GRADIENT``) of doublet panels taken in
    ``order``, at the targets in their own order."""
    t_order = kd_order(targets)
    a = q1[order]
    b = q2[order]
    m = mu[order]
    length, tx, ty = _panel_frames(a, b)
    coef = np.empty(m.shape[0], dtype=np.complex128)
    for j in range(m.shape[0]):
        coef[j] = complex(-m[j] / TWO_PI, 0.0)
    size = np.abs(m) * length / TWO_PI
    f, df = _fmm(kind, targets[t_order], a, b, m, tx, ty, coef, size, 0.0, tol)
    return _unorder(t_order, f), (_unorder(t_order, df) if df.shape[0] > 0 else df)


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_fmm_in_order(targets, q1, q2, mu, tol, order):
    """:func:`doublet_potential_fmm` with the panels taken in ``order`` (a
    permutation of them: :func:`kd_order` of their mid-points or of one end
    each, as a wake's panels share the order of its nodes)."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros(n_t)
    f, _ = _doublet_fmm(KIND_DOUBLET, targets, q1, q2, mu, tol, order)
    return f.imag.copy()


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_gradient_fmm(targets, q1, q2, mu, tol=FMM_TOL):
    """((P,) potential, (P, 2) its gradient [m/s]) at ``targets`` of doublet
    panels (strengths ``mu`` [m^2/s]) in one FMM pass: the potential within
    2 tol sum_j |mu_j| l_j / (2 pi |z - z_j|) of the panel-by-panel sum,
    the gradient (the panels' end vortices, +mu_j at Q2_j, -mu_j at Q1_j,
    no core) within 4 tol sum_j |mu_j| l_j / (2 pi |z - z_j|^2) of their
    direct sum, at each target (module docstring, "The gradient")."""
    return doublet_potential_gradient_fmm_in_order(targets, q1, q2, mu, tol,
                                                   _panel_order(q1, q2))


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_gradient_fmm_in_order(targets, q1, q2, mu, tol, order):
    """:func:`doublet_potential_gradient_fmm` with the panels taken in
    ``order`` (as :func:`doublet_potential_fmm_in_order`)."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros(n_t), np.zeros((n_t, 2))
    f, df = _doublet_fmm(KIND_DOUBLET_GRADIENT, targets, q1, q2, mu, tol, order)
    # W = -i F is the complex potential (Re W = Im F = phi): u - i v = W' = -i F'
    grad = np.empty((n_t, 2))
    for i in range(n_t):
        grad[i, 0] = df[i].imag
        grad[i, 1] = df[i].real
    return f.imag.copy(), grad
