"""Single constant-strength panels and the influence matrices of the body
(conventions and formulas: the package docstring)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

TWO_PI = 2.0 * math.pi
# Squared distance under which a target is taken to sit on a panel end point:
# the logarithm there is integrable but infinite, so it is floored.
_TINY_R2 = 1e-300

# Calls with fewer (target, panel) pairs than this run serially: waking the
# threads costs more than the work (and far more on a loaded machine).
_PARALLEL_PAIRS = 4096
# The same for (target, vortex) pairs, each some 20 times cheaper.
_PARALLEL_VORTEX_PAIRS = 65536


@njit(cache=True, inline="always", error_model="numpy")
def _subtended_angle(px, py, ax, ay, bx, by):
    r1x = ax - px
    r1y = ay - py
    r2x = bx - px
    r2y = by - py
    return math.atan2(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y)


@njit(cache=True, error_model="numpy")
def _panel_frames(q1, q2):
    """Length and unit tangent of each panel: (K,), (K,), (K,)."""
    n_p = q1.shape[0]
    length = np.empty(n_p)
    tx = np.empty(n_p)
    ty = np.empty(n_p)
    for j in range(n_p):
        dx = q2[j, 0] - q1[j, 0]
        dy = q2[j, 1] - q1[j, 1]
        length[j] = math.sqrt(dx * dx + dy * dy)
        tx[j] = dx / length[j]
        ty[j] = dy / length[j]
    return length, tx, ty


@njit(cache=True, error_model="numpy")
def _potential_row(px, py, q1, q2, length, tx, ty, chained, group, own_group, doublet, source):
    """Row of panel_potential_matrices for the target (px, py).  Panels with
    ``group[j] == own_group >= 0`` are skipped (their entries are kept)."""
    log_r2sq = 0.0
    previous_done = False
    for j in range(q1.shape[0]):
        if own_group >= 0 and group[j] == own_group:
            previous_done = False
            continue
        ax = q1[j, 0]
        ay = q1[j, 1]
        bx = q2[j, 0]
        by = q2[j, 1]
        r1x = ax - px
        r1y = ay - py
        r2x = bx - px
        r2y = by - py
        theta = math.atan2(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y)
        if chained[j] and previous_done:
            log_r1sq = log_r2sq  # the same node as panel j - 1's second end
        else:
            log_r1sq = math.log(max(r1x * r1x + r1y * r1y, _TINY_R2))
        log_r2sq = math.log(max(r2x * r2x + r2y * r2y, _TINY_R2))
        previous_done = True
        u1 = tx[j] * r1x + ty[j] * r1y
        u2 = tx[j] * r2x + ty[j] * r2y
        y = -ty[j] * (px - ax) + tx[j] * (py - ay)
        doublet[j] = theta / TWO_PI
        source[j] = (0.5 * u2 * log_r2sq - 0.5 * u1 * log_r1sq - length[j] + y * theta) / TWO_PI


@njit(cache=True, error_model="numpy")
def _chained(q1, q2):
    """True where panel j starts at the end point of panel j - 1."""
    n_p = q1.shape[0]
    chained = np.empty(n_p, dtype=np.bool_)
    for j in range(n_p):
        chained[j] = j > 0 and q1[j, 0] == q2[j - 1, 0] and q1[j, 1] == q2[j - 1, 1]
    return chained


@njit(cache=True, parallel=True, error_model="numpy")
def panel_potential_matrices(targets, q1, q2):
    """Doublet and source potential influence of every panel on every target.

    Parameters
    ----------
    targets : (P, 2) points [m]; q1, q2 : (K, 2) panel end points [m].

    Returns
    -------
    doublet, source : (P, K) arrays; ``doublet[i, j]`` is the potential at
    target i of panel j with unit doublet strength [-], ``source[i, j]`` with
    unit source strength [m].
    """
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    doublet = np.empty((n_t, n_p))
    source = np.empty((n_t, n_p))
    length, tx, ty = _panel_frames(q1, q2)
    chained = _chained(q1, q2)
    no_group = np.full(n_p, -1, dtype=np.int64)
    if n_t * n_p < _PARALLEL_PAIRS:
        for i in range(n_t):
            _potential_row(targets[i, 0], targets[i, 1], q1, q2, length, tx, ty, chained,
                           no_group, -1, doublet[i], source[i])
    else:
        for i in prange(n_t):
            _potential_row(targets[i, 0], targets[i, 1], q1, q2, length, tx, ty, chained,
                           no_group, -1, doublet[i], source[i])
    return doublet, source


@njit(cache=True, parallel=True, error_model="numpy")
def update_panel_potentials(targets, q1, q2, group, doublet, source):
    """Refresh, in place, the entries of :func:`panel_potential_matrices`
    between targets and panels of *different* rigid groups; ``group[i] < 0``
    marks a panel (and its collocation point) whose entries are always
    refreshed.  Entries within one group are invariant under that group's
    rigid motion and are left as they are."""
    length, tx, ty = _panel_frames(q1, q2)
    chained = _chained(q1, q2)
    for i in prange(targets.shape[0]):
        _potential_row(targets[i, 0], targets[i, 1], q1, q2, length, tx, ty, chained,
                       group, group[i], doublet[i], source[i])


@njit(cache=True, error_model="numpy")
def _doublet_row(px, py, q1, q2, out):
    for j in range(q1.shape[0]):
        out[j] = _subtended_angle(px, py, q1[j, 0], q1[j, 1], q2[j, 0], q2[j, 1]) / TWO_PI


@njit(cache=True, error_model="numpy")
def doublet_potential_matrix(targets, q1, q2):
    """(P, K) potential at each target of each unit-strength doublet panel.

    Serial: the solver calls it for the Kutta panel alone (P x 1), where
    threads cost more than they save (and a parallel kernel costs extra
    seconds of JIT on a fresh install)."""
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    out = np.empty((n_t, n_p))
    for i in range(n_t):
        _doublet_row(targets[i, 0], targets[i, 1], q1, q2, out[i])
    return out
