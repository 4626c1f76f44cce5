"""Fast multipole sums (2D, complex variables) with a stated error bound,
of sources at targets apart from them: the wake on the body and the body
on the wake, in O((P + M) p^2) instead of O(P M); the k-d order of the
sources, and the dual walk of a target and a source tree.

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
Upward: each source cluster's multipole series about its centre z_s
(children's series shifted to the parent's centre, M2M, exact for the
terms kept).  A dual walk of the two trees takes a (target cluster T,
source cluster S) pair, d = |z_t - z_s|, either

* far: its error bound, with some p <= ``_P_MAX`` terms, is under
  ``tol`` and the target disc clears every Rankine core (d - r_s - r_t >=
  eps, where the core is exactly a point vortex): S's series becomes a
  local (Taylor) series about z_t (M2L);
* both leaves: summed pair by pair with the exact formulas (core, panel
  angles and jumps untouched; ``kernels/near.py``);
* else the wider cluster is split.

Downward: local series are shifted to the children (L2L, exact: a
polynomial moved) and evaluated at the targets of the leaves (L2P).
The series, their shifts and the error bound of a far pair (of the
potential and of the gradient, ``doublet_potential_gradient_fmm``) are
in ``kernels/fmm_expansions.py``: at every target

    |F_fast(z) - F_direct(z)| <= 2 tol sum_j |c_j| w_j / |z - z_j|   (+ rounding),

w_j = 1 (points) or l_j (panels).  The symmetric walk of a wake's
vortices on themselves (the roll-up) is in ``kernels/fmm_self.py``.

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
order their sources themselves.  Those that take the ``*_in_order`` kernel
with an order they make are Python functions, not kernels: numba compiles
every callee's code once more into each kernel that calls it, so a kernel
that only wraps another costs about a fifth of that one's compile again.

Cost: p^2 per far pair, a leaf's pairs in the near field.  From
``_PARALLEL_FMM_PAIRS`` (target, source) pairs and ``_PARALLEL_FMM_TARGETS``
targets the walk runs in two threads: the target tree's two halves
(disjoint outputs), or for the roll-up's symmetric walk two shares of seed
pairs, each thread with its own accumulators, summed before the downward
pass (``fmm_self.rollup_velocity_fmm_in_order`` gives each share half the body's
sum on the wake too).  The ordering, tree building, upward and downward
passes are serial (for the wake's potential on the body the upward pass
over the wake's panels is a third of a call).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flexfin.kernels.fmm_expansions import (
    _FMM_LEAF,
    _P_MAX,
    FMM_TOL,
    _binomials,
    _downward,
    _far_terms,
    _gradient_terms_needed,
    _m2l,
    _m2l_matrix,
    _upward,
)
from flexfin.kernels.near import (
    _near_doublets,
    _near_doublets_gradient,
    _near_sources,
    _near_vortices,
)
from flexfin.kernels.panels import TWO_PI, _panel_frames
from flexfin.kernels.tree import _panel_tree, _spatial_order
from flexfin.kernels.two_threads import in_two

KIND_VORTEX = 0
KIND_SOURCE = 1
KIND_DOUBLET = 2
# Doublet panels' potential and its gradient in one pass (F and F').
KIND_DOUBLET_GRADIENT = 3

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


@njit(cache=True, nogil=True, error_model="numpy")
def _fmm_setup(points, gradient, targets, q1, q2, coef, size):
    """What the walk of :func:`_fmm` starts from: the zeroed outputs (F,
    and F' where ``gradient``), the M2L matrix, the source and target
    trees, the sources' multipole series and weights (upward pass; point
    sources where ``points``), and the target clusters' zeroed local series
    and term counts.  Typed flags, not the kind: one compiled version for
    every kind."""
    n_t = targets.shape[0]
    out = np.zeros(n_t, dtype=np.complex128)
    dout = np.zeros(n_t if gradient else 0, dtype=np.complex128)
    leaf = np.int64(_FMM_LEAF)
    stree = _panel_tree(q1, q2, leaf)
    ttree = _panel_tree(targets, targets, leaf)
    mult, weight = _upward(points, q1, q2, coef, size, stree, leaf,
                           _binomials(np.int64(_P_MAX)))
    n_ct = ttree[0].shape[0]
    local = np.zeros((n_ct, _P_MAX), dtype=np.complex128)
    terms = np.zeros(n_ct, dtype=np.int64)
    return out, dout, _m2l_matrix(_P_MAX), stree, ttree, mult, weight, local, terms


def _fmm(kind, targets, q1, q2, strength, tx, ty, coef, size, eps, tol):
    """F at every target (targets and sources already in k-d order), and
    F' for ``KIND_DOUBLET_GRADIENT`` (else an empty array): upward pass,
    dual walk, downward pass (module docstring).  Large calls walk the
    target tree's two halves in two threads (they write to disjoint
    targets and clusters; ``two_threads.in_two``: the compiled walk of
    one thread for each half, no parallel region to compile)."""
    out, dout, m2l, stree, ttree, mult, weight, local, terms = _fmm_setup(
        np.bool_(kind == KIND_VORTEX), np.bool_(kind == KIND_DOUBLET_GRADIENT), targets, q1, q2,
        coef, size)
    kind = np.int64(kind)
    eps = float(eps)
    tol = float(tol)

    def walk(root):
        _walk(kind, np.int64(root), targets, q1, q2, strength, tx, ty, eps, tol, ttree, stree,
              mult, weight, m2l, local, terms, out, dout)

    if serial_fmm(targets.shape[0], q1.shape[0]) or ttree[0].shape[0] == 1:
        walk(0)
    else:
        in_two(lambda: walk(1), lambda: walk(ttree[2][1]))
    _downward(targets, ttree, local, terms, out, dout)
    return out, dout


@njit(cache=True, nogil=True, error_model="numpy")
def serial_fmm(n_targets, n_sources):
    """True when an FMM call of ``n_targets`` targets and ``n_sources``
    sources walks in one thread (:data:`_PARALLEL_FMM_PAIRS`,
    :data:`_PARALLEL_FMM_TARGETS`): the calls the doublet FMM's
    ``*_serial`` entry points serve with the same numbers."""
    return (n_targets * n_sources < _PARALLEL_FMM_PAIRS
            or n_targets < _PARALLEL_FMM_TARGETS)


@njit(cache=True, nogil=True, error_model="numpy")
def kd_order(points):
    """(n,) the k-d order of ``points`` (n, 2), a permutation: each index
    range of the FMM's trees halved at its median along the wider side of
    its box (:func:`tree._spatial_order`, leaves of ``_FMM_LEAF``).  The
    ``*_in_order`` sums take such an order of their sources (computed once
    for all the sums of a step, or kept from the last step: any permutation
    gives the same sums to within the bound, since every cluster's centre
    and radius come from the positions; a worse one is only slower)."""
    return _spatial_order(np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
                          np.int64(_FMM_LEAF))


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


def vortex_velocity_fmm(targets, positions, gamma, core_radius, tol=FMM_TOL):
    """(P, 2) velocity [m/s] at ``targets`` of point vortices (circulation
    ``gamma`` [m^2/s], Rankine core ``core_radius`` [m]) by the FMM: within
    2 tol sum_j |Gamma_j| / (2 pi |z - z_j|) of the direct sum at each target."""
    return vortex_velocity_fmm_in_order(targets, positions, gamma, core_radius, tol,
                                        kd_order(positions))


def vortex_velocity_fmm_in_order_parallel(targets, positions, gamma, core_radius, tol, order):
    """The kernel of :func:`vortex_velocity_fmm_in_order` that walks the
    target tree's halves in two threads from ``_PARALLEL_FMM_PAIRS`` pairs
    and ``_PARALLEL_FMM_TARGETS`` targets (:func:`_fmm`; a Python function
    over the compiled passes, as every FMM entry point that may walk in
    two threads)."""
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
def vortex_velocity_fmm_in_order_serial(targets, positions, gamma, core_radius, tol, order):
    """:func:`vortex_velocity_fmm_in_order` walked in the calling thread
    alone: its numbers where :func:`serial_fmm` holds (``kernels.dispatch``
    takes it there), and no parallel walk in its compiled code (the passes
    called from here, as in :func:`_doublet_fmm_serial`)."""
    n_t = targets.shape[0]
    if n_t == 0 or positions.shape[0] == 0:
        return np.zeros((n_t, 2))
    t_order = kd_order(targets)
    s_sorted, g, coef, size = _ordered_vortices(positions, gamma, order)
    at = targets[t_order]
    dummy = np.empty(0)
    out, dout, m2l, stree, ttree, mult, weight, local, terms = _fmm_setup(
        np.bool_(True), np.bool_(False), at, s_sorted, s_sorted, coef, size)
    _walk(KIND_VORTEX, np.int64(0), at, s_sorted, s_sorted, g, dummy, dummy, core_radius, tol,
          ttree, stree, mult, weight, m2l, local, terms, out, dout)
    _downward(at, ttree, local, terms, out, dout)
    return _velocity(_unorder(t_order, out))


@njit(cache=True, nogil=True, error_model="numpy")
def panel_order(q1, q2):
    """(n,) the k-d order of panels by their mid-points (:func:`kd_order`)."""
    return _spatial_order(0.5 * (q1[:, 0] + q2[:, 0]), 0.5 * (q1[:, 1] + q2[:, 1]),
                          np.int64(_FMM_LEAF))


@njit(cache=True, nogil=True, error_model="numpy")
def _source_panels(q1, q2, sigma):
    """Source panels in their k-d order as the FMM's sources: (ends a, b,
    strengths, tangents tx, ty, coefficients c_j = sigma_j conj(t_j) /
    (2 pi), bound weights |sigma_j| l_j / (2 pi))."""
    s_order = panel_order(q1, q2)
    a = q1[s_order]
    b = q2[s_order]
    s = sigma[s_order]
    length, tx, ty = _panel_frames(a, b)
    coef = np.empty(s.shape[0], dtype=np.complex128)
    for j in range(s.shape[0]):
        coef[j] = complex(s[j] * tx[j], -s[j] * ty[j]) / TWO_PI
    return a, b, s, tx, ty, coef, np.abs(s) * length / TWO_PI


def source_velocity_fmm(targets, q1, q2, sigma, tol=FMM_TOL):
    """(P, 2) velocity [m/s] at ``targets`` of source panels (strengths
    ``sigma`` [m/s]) by the FMM: within 2 tol sum_j |sigma_j| l_j /
    (2 pi |z - z_j|) of the panel-by-panel sum at each target."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros((n_t, 2))
    t_order = kd_order(targets)
    a, b, s, tx, ty, coef, size = _source_panels(q1, q2, sigma)
    f, _ = _fmm(KIND_SOURCE, targets[t_order], a, b, s, tx, ty, coef, size, 0.0, tol)
    return _velocity(_unorder(t_order, f))


def doublet_potential_fmm(targets, q1, q2, mu, tol=FMM_TOL):
    """(P,) potential at ``targets`` of doublet panels (strengths ``mu``
    [m^2/s]) by the FMM: within 2 tol sum_j |mu_j| l_j / (2 pi |z - z_j|)
    of the panel-by-panel sum at each target."""
    return doublet_potential_fmm_in_order(targets, q1, q2, mu, tol, panel_order(q1, q2))


@njit(cache=True, nogil=True, error_model="numpy")
def _doublet_sources(q1, q2, mu, order):
    """Doublet panels taken in ``order`` as the FMM's sources: (ends a, b,
    strengths, tangents tx, ty, coefficients c_j = -mu_j / (2 pi), bound
    weights |mu_j| l_j / (2 pi))."""
    a = q1[order]
    b = q2[order]
    m = mu[order]
    length, tx, ty = _panel_frames(a, b)
    coef = np.empty(m.shape[0], dtype=np.complex128)
    for j in range(m.shape[0]):
        coef[j] = complex(-m[j] / TWO_PI, 0.0)
    return a, b, m, tx, ty, coef, np.abs(m) * length / TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _unordered(t_order, f, df):
    """F (and F' where it was summed) back in the targets' own order."""
    return _unorder(t_order, f), (_unorder(t_order, df) if df.shape[0] > 0 else df)


def _doublet_fmm(kind, targets, q1, q2, mu, tol, order):
    """F (and F' for ``KIND_DOUBLET_GRADIENT``) of doublet panels taken in
    ``order``, at the targets in their own order."""
    t_order = kd_order(targets)
    a, b, m, tx, ty, coef, size = _doublet_sources(q1, q2, mu, order)
    f, df = _fmm(kind, targets[t_order], a, b, m, tx, ty, coef, size, 0.0, tol)
    return _unordered(t_order, f, df)


@njit(cache=True, nogil=True, error_model="numpy")
def _doublet_fmm_serial(kind, targets, q1, q2, mu, tol, order):
    """:func:`_doublet_fmm` walked in the calling thread alone, whatever
    the size: the same numbers where :func:`serial_fmm` holds, and no
    parallel walk in its compiled code.  The passes are called from here,
    not through :func:`_fmm`: numba compiles every callee's code into each
    caller once more (a thin layer costs a fifth of what is under it)."""
    t_order = kd_order(targets)
    a, b, m, tx, ty, coef, size = _doublet_sources(q1, q2, mu, order)
    at = targets[t_order]
    out, dout, m2l, stree, ttree, mult, weight, local, terms = _fmm_setup(
        np.bool_(False), np.bool_(kind == KIND_DOUBLET_GRADIENT), at, a, b, coef, size)
    _walk(kind, np.int64(0), at, a, b, m, tx, ty, 0.0, tol, ttree, stree, mult, weight, m2l,
          local, terms, out, dout)
    _downward(at, ttree, local, terms, out, dout)
    return _unordered(t_order, out, dout)


def doublet_potential_fmm_in_order_parallel(targets, q1, q2, mu, tol, order):
    """The kernel of :func:`doublet_potential_fmm_in_order` that may walk in
    two threads (as :func:`vortex_velocity_fmm_in_order_parallel`)."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros(n_t)
    f, _ = _doublet_fmm(KIND_DOUBLET, targets, q1, q2, mu, tol, order)
    return f.imag.copy()


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_fmm_in_order_serial(targets, q1, q2, mu, tol, order):
    """:func:`doublet_potential_fmm_in_order` walked in one thread: its
    numbers where :func:`serial_fmm` holds (``kernels.dispatch`` takes it
    there), without a parallel walk to compile."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros(n_t)
    f, _ = _doublet_fmm_serial(KIND_DOUBLET, targets, q1, q2, mu, tol, order)
    return f.imag.copy()


def doublet_potential_gradient_fmm(targets, q1, q2, mu, tol=FMM_TOL):
    """((P,) potential, (P, 2) its gradient [m/s]) at ``targets`` of doublet
    panels (strengths ``mu`` [m^2/s]) in one FMM pass: the potential within
    2 tol sum_j |mu_j| l_j / (2 pi |z - z_j|) of the panel-by-panel sum,
    the gradient (the panels' end vortices, +mu_j at Q2_j, -mu_j at Q1_j,
    no core) within 4 tol sum_j |mu_j| l_j / (2 pi |z - z_j|^2) of their
    direct sum, at each target (``kernels/fmm_expansions.py``, "The
    gradient")."""
    return doublet_potential_gradient_fmm_in_order(targets, q1, q2, mu, tol,
                                                   panel_order(q1, q2))


@njit(cache=True, nogil=True, error_model="numpy")
def _potential_and_gradient(f, df):
    """(phi, (n, 2) grad phi) from F and F' of doublet panels."""
    # W = -i F is the complex potential (Re W = Im F = phi): u - i v = W' = -i F'
    grad = np.empty((f.shape[0], 2))
    for i in range(f.shape[0]):
        grad[i, 0] = df[i].imag
        grad[i, 1] = df[i].real
    return f.imag.copy(), grad


def doublet_potential_gradient_fmm_in_order_parallel(targets, q1, q2, mu, tol, order):
    """The kernel of :func:`doublet_potential_gradient_fmm_in_order` that
    may walk in two threads (as :func:`vortex_velocity_fmm_in_order_parallel`)."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros(n_t), np.zeros((n_t, 2))
    f, df = _doublet_fmm(KIND_DOUBLET_GRADIENT, targets, q1, q2, mu, tol, order)
    return _potential_and_gradient(f, df)


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_gradient_fmm_in_order_serial(targets, q1, q2, mu, tol, order):
    """:func:`doublet_potential_gradient_fmm_in_order` walked in one thread
    (as :func:`doublet_potential_fmm_in_order_serial`)."""
    n_t = targets.shape[0]
    if n_t == 0 or q1.shape[0] == 0:
        return np.zeros(n_t), np.zeros((n_t, 2))
    f, df = _doublet_fmm_serial(KIND_DOUBLET_GRADIENT, targets, q1, q2, mu, tol, order)
    return _potential_and_gradient(f, df)


def _by_size(serial, parallel, n_targets, n_sources):
    """The kernel of an FMM call: ``serial`` where :func:`serial_fmm` holds
    (the same numbers; no parallel walk to compile), else ``parallel``."""
    return serial if serial_fmm(n_targets, n_sources) else parallel


def vortex_velocity_fmm_in_order(targets, positions, gamma, core_radius, tol, order):
    """:func:`vortex_velocity_fmm` with the vortices taken in ``order`` (a
    permutation of them, :func:`kd_order`): the one-thread kernel or the one
    that may walk in two threads, by size (:func:`_by_size`)."""
    kernel = _by_size(vortex_velocity_fmm_in_order_serial, vortex_velocity_fmm_in_order_parallel,
                      targets.shape[0], positions.shape[0])
    return kernel(targets, positions, gamma, core_radius, tol, order)


def doublet_potential_fmm_in_order(targets, q1, q2, mu, tol, order):
    """:func:`doublet_potential_fmm` with the panels taken in ``order`` (a
    permutation of them: :func:`kd_order` of their mid-points or of one end
    each, as a wake's panels share the order of its nodes), by size as
    :func:`vortex_velocity_fmm_in_order`."""
    kernel = _by_size(doublet_potential_fmm_in_order_serial,
                      doublet_potential_fmm_in_order_parallel, targets.shape[0], q1.shape[0])
    return kernel(targets, q1, q2, mu, tol, order)


def doublet_potential_gradient_fmm_in_order(targets, q1, q2, mu, tol, order):
    """:func:`doublet_potential_gradient_fmm` with the panels taken in
    ``order`` (as :func:`doublet_potential_fmm_in_order`)."""
    kernel = _by_size(doublet_potential_gradient_fmm_in_order_serial,
                      doublet_potential_gradient_fmm_in_order_parallel, targets.shape[0],
                      q1.shape[0])
    return kernel(targets, q1, q2, mu, tol, order)
