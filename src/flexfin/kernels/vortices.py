"""Sums of point vortices with a Rankine core (formula: the package docstring)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from flexfin.kernels.panels import _PARALLEL_VORTEX_PAIRS, TWO_PI
from flexfin.kernels.series import _LEAF, _SERIES_TOL, _cluster_far, _needed_terms, _tree_series
from flexfin.kernels.tree import _panel_tree, _spatial_order

# Targets per block in vortex_velocity_sum (the vectorized inner loop).
_BLOCK = 64


@njit(cache=True, nogil=True, error_model="numpy")
def _vortex_block(targets, positions, gamma, eps2, i0, i1, out):
    """Velocity at targets i0 <= i < i1 (at most _BLOCK of them).  The loop
    over targets is innermost so that it vectorizes; each target still sums
    its vortices in order, so the result is that of the plain double loop."""
    nb = i1 - i0
    px = np.empty(_BLOCK)
    py = np.empty(_BLOCK)
    vx = np.zeros(_BLOCK)
    vy = np.zeros(_BLOCK)
    for k in range(nb):
        px[k] = targets[i0 + k, 0]
        py[k] = targets[i0 + k, 1]
    for j in range(positions.shape[0]):
        xj = positions[j, 0]
        yj = positions[j, 1]
        gj = gamma[j]
        for k in range(nb):
            dx = px[k] - xj
            dy = py[k] - yj
            r2 = max(dx * dx + dy * dy, eps2)
            w = gj / r2
            vx[k] -= w * dy
            vy[k] += w * dx
    for k in range(nb):
        out[i0 + k, 0] = vx[k] / TWO_PI
        out[i0 + k, 1] = vy[k] / TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _zeros_2d(a, b):
    """np.zeros((a, b)) made in a serial function: inside a ``parallel=True``
    function numba turns np.zeros into a parallel loop of its own, which
    wakes the threads at every call, even on the serial path of a small sum."""
    return np.zeros((a, b))


@njit(cache=True, nogil=True, error_model="numpy")
def _zeros_3d(a, b, c):
    """np.zeros((a, b, c)) made in a serial function (see :func:`_zeros_2d`)."""
    return np.zeros((a, b, c))


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def vortex_velocity_direct(targets, positions, gamma, core_radius):
    """(P, 2) velocity [m/s] induced at each target by point vortices of
    circulation ``gamma`` [m^2/s] at ``positions``, each with a Rankine core of
    radius ``core_radius`` [m] (solid-body rotation inside the core): the
    plain double sum, blocked so that the inner loop over targets vectorizes."""
    n_t = targets.shape[0]
    n_v = positions.shape[0]
    eps2 = core_radius * core_radius
    out = np.empty((n_t, 2))
    n_blocks = (n_t + _BLOCK - 1) // _BLOCK
    if n_t * n_v < _PARALLEL_VORTEX_PAIRS:
        for b in range(n_blocks):
            _vortex_block(targets, positions, gamma, eps2, b * _BLOCK,
                          min((b + 1) * _BLOCK, n_t), out)
    else:
        for b in prange(n_blocks):
            _vortex_block(targets, positions, gamma, eps2, b * _BLOCK,
                          min((b + 1) * _BLOCK, n_t), out)
    return out


# ---- a wake on itself: each pair once ---------------------------------------
@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _pair_tile(positions, gamma, eps2, i0, i1, j0, j1, acc):
    """Add the interactions between the vortices i0 <= i < i1 (at most
    _BLOCK) and j0 <= j < j1 (a disjoint range) to both sides, times 2 pi:

        acc_i += Gamma_j K(x_i - x_j),  acc_j -= Gamma_i K(x_i - x_j),
        K(d) = (-d_y, d_x) / max(|d|^2, eps^2)

    (K is odd, so one kernel value serves the pair).  The loop over i is
    innermost and vectorizes; the sums over i for each j are reassociated
    for that (rounding-level differences from a sum in order)."""
    nb = i1 - i0
    px = np.empty(_BLOCK)
    py = np.empty(_BLOCK)
    gi = np.empty(_BLOCK)
    vx = np.zeros(_BLOCK)
    vy = np.zeros(_BLOCK)
    for k in range(nb):
        px[k] = positions[i0 + k, 0]
        py[k] = positions[i0 + k, 1]
        gi[k] = gamma[i0 + k]
    for j in range(j0, j1):
        xj = positions[j, 0]
        yj = positions[j, 1]
        gj = gamma[j]
        sx = 0.0
        sy = 0.0
        for k in range(nb):
            dx = px[k] - xj
            dy = py[k] - yj
            w = 1.0 / max(dx * dx + dy * dy, eps2)
            vx[k] -= gj * w * dy
            vy[k] += gj * w * dx
            sx += gi[k] * w * dy
            sy -= gi[k] * w * dx
        acc[j, 0] += sx
        acc[j, 1] += sy
    for k in range(nb):
        acc[i0 + k, 0] += vx[k]
        acc[i0 + k, 1] += vy[k]


@njit(cache=True, nogil=True, error_model="numpy")
def _self_rows(positions, gamma, eps2, b0, b1, n_blocks, acc):
    """Blocks of rows b0 <= b < b1 against themselves and every later block
    (each pair once) into ``acc`` (times 2 pi); within a block the
    vortices interact by the plain sum, the self-term being zero."""
    n = positions.shape[0]
    for b in range(b0, b1):
        i0 = b * _BLOCK
        i1 = min(i0 + _BLOCK, n)
        for i in range(i0, i1):  # the diagonal block: pairs i < j inside it
            for j in range(i + 1, i1):
                dx = positions[i, 0] - positions[j, 0]
                dy = positions[i, 1] - positions[j, 1]
                w = 1.0 / max(dx * dx + dy * dy, eps2)
                acc[i, 0] -= gamma[j] * w * dy
                acc[i, 1] += gamma[j] * w * dx
                acc[j, 0] += gamma[i] * w * dy
                acc[j, 1] -= gamma[i] * w * dx
        for c in range(b + 1, n_blocks):
            _pair_tile(positions, gamma, eps2, i0, i1, c * _BLOCK,
                       min((c + 1) * _BLOCK, n), acc)


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def vortex_self_velocity(positions, gamma, core_radius):
    """(M, 2) velocity [m/s] induced at each of M Rankine vortices by all
    the others: :func:`vortex_velocity_direct` with the vortices as their
    own targets (a vortex induces nothing on itself, its core being
    solid-body rotation about it), taking each pair once (half the work).

    The rows are cut into two parts of equal work (the pairs form a
    triangle), each with its own accumulator, summed at the end."""
    n = positions.shape[0]
    eps2 = core_radius * core_radius
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    # Part 0 takes the first rows, which own the most pairs: equal areas of
    # the triangle split at 1 - 1/sqrt(2) of the rows.
    cut = min(n_blocks, max(1, int(round(n_blocks * (1.0 - 1.0 / math.sqrt(2.0))))))
    acc = _zeros_3d(2, n, 2)  # not np.zeros here: in a parallel function it is a parallel loop
    if n * n < 2 * _PARALLEL_VORTEX_PAIRS:
        _self_rows(positions, gamma, eps2, np.int64(0), n_blocks, n_blocks, acc[0])
    else:
        for part in prange(2):
            if part == 0:
                _self_rows(positions, gamma, eps2, np.int64(0), cut, n_blocks, acc[0])
            else:
                _self_rows(positions, gamma, eps2, cut, n_blocks, n_blocks, acc[1])
    out = np.empty((n, 2))
    for i in range(n):
        out[i, 0] = (acc[0, i, 0] + acc[1, i, 0]) / TWO_PI
        out[i, 1] = (acc[0, i, 1] + acc[1, i, 1]) / TWO_PI
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def vortex_self_velocity_twin(positions, gamma, core_radius):
    """:func:`vortex_self_velocity`'s numbers, bit for bit, in the calling
    thread alone and without the GIL: its two parts of rows, each with its
    own accumulator, summed one after the other and added at the end as
    there.  For a second Python thread that takes the sum off the main
    thread with the main thread's own result (``fluid.PanelSystem``)."""
    n = positions.shape[0]
    eps2 = core_radius * core_radius
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    cut = min(n_blocks, max(1, int(round(n_blocks * (1.0 - 1.0 / math.sqrt(2.0))))))
    acc = np.zeros((2, n, 2))
    if n * n < 2 * _PARALLEL_VORTEX_PAIRS:
        _self_rows(positions, gamma, eps2, np.int64(0), n_blocks, n_blocks, acc[0])
    else:
        _self_rows(positions, gamma, eps2, np.int64(0), cut, n_blocks, acc[0])
        _self_rows(positions, gamma, eps2, cut, n_blocks, n_blocks, acc[1])
    out = np.empty((n, 2))
    for i in range(n):
        out[i, 0] = (acc[0, i, 0] + acc[1, i, 0]) / TWO_PI
        out[i, 1] = (acc[0, i, 1] + acc[1, i, 1]) / TWO_PI
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def vortex_self_velocity_serial(positions, gamma, core_radius):
    """:func:`vortex_self_velocity` in the calling thread alone and without
    the GIL (each pair once, the rows in one pass; no parallel region: for
    a second Python thread, see ``fmm_self.vortex_self_fmm_serial``)."""
    n = positions.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    acc = np.zeros((n, 2))
    _self_rows(positions, gamma, core_radius * core_radius, np.int64(0), n_blocks, n_blocks,
               acc)
    for i in range(n):
        acc[i, 0] /= TWO_PI
        acc[i, 1] /= TWO_PI
    return acc


# ---- long wakes: a tree of clusters ----------------------------------------
# (Superseded for long wakes by the FMM, kernels/fmm.py; kept as an exact
# reference: its series are summed to rounding.)


@njit(cache=True, nogil=True, error_model="numpy")
def _vortex_velocity_at(px, py, positions, gamma, eps2, eps, tree, need, series):
    """Velocity (u, v) at (px, py) of the vortices by a tree walk: a cluster
    far enough (rho < 1/2) and with the target outside every core in it
    (|w| >= R + eps, where the Rankine core is exactly a point vortex) is
    taken by its series; the others are opened down to leaves, which are
    summed vortex by vortex with the core."""
    start, stop, skip, centre, radius = tree
    vx = 0.0  # vortex by vortex, times 2 pi
    vy = 0.0
    far = complex(0.0, 0.0)  # series part, u - i v
    c = 0
    while c < start.shape[0]:
        wx = px - centre[c, 0]
        wy = py - centre[c, 1]
        clear = wx * wx + wy * wy >= (radius[c] + eps) ** 2
        used = False
        if clear:
            used, value = _cluster_far(px, py, c, centre, radius, need, series)
        if used:
            far += value
            c = skip[c]
        elif stop[c] - start[c] <= _LEAF:
            for j in range(start[c], stop[c]):
                dx = px - positions[j, 0]
                dy = py - positions[j, 1]
                w = gamma[j] / max(dx * dx + dy * dy, eps2)
                vx -= w * dy
                vy += w * dx
            c = skip[c]
        else:
            c += 1
    return vx / TWO_PI + far.real, vy / TWO_PI - far.imag


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def vortex_velocity_tree(targets, positions, gamma, core_radius):
    """:func:`vortex_velocity_direct` in O(P log M) for M vortices: clusters of
    vortices near one another (a k-d order, :func:`_spatial_order`) far
    from a target enter through their series of sum_j Gamma_j / (z - z_j),

        u - i v = (-i / 2 pi) sum_k A_k / w^(k+1),  A_k = sum_j Gamma_j (z_j - z0)^k,

    truncated where the tail bound rho^p / (1 - rho) sum_j |Gamma_j| / (2 pi |w|)
    falls below 1e-16 of the terms' size (the panel sums' rule): the result
    equals the direct sum to rounding."""
    n_t = targets.shape[0]
    n_v = positions.shape[0]
    out = _zeros_2d(n_t, 2)  # (serial: see vortex_self_velocity)
    if n_v == 0 or n_t == 0:
        return out
    # Clusters by position, not along the sheet (see _spatial_order).
    order = _spatial_order(np.ascontiguousarray(positions[:, 0]),
                           np.ascontiguousarray(positions[:, 1]), np.int64(_LEAF))
    positions = positions[order]
    gamma = gamma[order]
    tree = _panel_tree(positions, positions, np.int64(_LEAF))
    need = _needed_terms(targets, *tree, _SERIES_TOL, np.int64(_LEAF))
    coef = np.empty(n_v, dtype=np.complex128)
    for j in range(n_v):
        coef[j] = complex(0.0, -gamma[j] / TWO_PI)
    series = _tree_series(positions, positions, coef, tree[0], tree[1], tree[2], tree[3],
                          need, np.bool_(True), np.int64(_LEAF))
    eps = core_radius
    for i in prange(n_t):
        out[i, 0], out[i, 1] = _vortex_velocity_at(targets[i, 0], targets[i, 1], positions,
                                                   gamma, eps * eps, eps, tree, need, series)
    return out
