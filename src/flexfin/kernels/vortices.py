"""Sums of point vortices with a Rankine core (formula: the package docstring)."""

from __future__ import annotations

from numba import njit, prange
import numpy as np

from .panels import _PARALLEL_VORTEX_PAIRS, TWO_PI

# Targets per block in vortex_velocity_sum (the vectorized inner loop).
_BLOCK = 64


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, parallel=True, error_model="numpy")
def vortex_velocity_sum(targets, positions, gamma, core_radius):
    """(P, 2) velocity [m/s] induced at each target by point vortices of
    circulation ``gamma`` [m^2/s] at ``positions``, each with a Rankine core of
    radius ``core_radius`` [m] (solid-body rotation inside the core)."""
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
