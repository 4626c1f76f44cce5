"""How a flexible foil bends: the chord line's deflection, curvature and
bending energy, from the element angles of a run.

The chord line of the chain is a polyline: element e (e = 0 the driven one)
runs from its leading joint at arclength s_e = b_e c to s_{e+1}, at the
absolute angle theta_e (counterclockwise). Measured from the driven
element's line (its chord, extended to the trailing edge), a point at
arclength s in element j lies at the normal distance

    w(s) = sum_{i<j} L_i sin(theta_i - theta_0) + (s - s_j) sin(theta_j - theta_0)   [m]

(positive on the counterclockwise side, i.e. up for a foil pointing
downstream at theta_0 = 0). The driven element itself has w = 0; a rigid
foil has w = 0 everywhere. Between joints w is exactly linear in s, so w at
the joints is the whole shape.

Hinge i (between elements i - 1 and i) turns by phi_i = theta_i - theta_{i-1}.
Its discrete curvature is that turn over the hinge's share of the chord
(the same share a ``[beam]`` uses for its springs, :func:`flexfin.structure.beam.hinge_shares`),

    kappa_i = phi_i / (l_i c),   l_i = (x_{i+1} - x_{i-1}) / 2,  x_0 = x_1,  x_{N+1} = 1   [1/m],

and the springs store the bending energy

    E_b = sum_i k_i phi_i^2 / 2   [J/m per unit span].
"""

from __future__ import annotations

import numpy as np

__all__ = ["chord_grid", "deflection", "hinge_curvature", "bending_energy"]


def chord_grid(breakpoints, points: int = 21) -> np.ndarray:
    """x/c of ``points`` equally spaced stations on [0, 1] and every joint
    of the chain (``breakpoints`` = [0, x_1, ..., 1]), sorted, unique: a grid
    on which linear interpolation of w is exact."""
    grid = np.concatenate([np.linspace(0.0, 1.0, points), np.asarray(breakpoints, dtype=float)])
    return np.unique(np.round(grid, 12))


def deflection(theta, breakpoints, chord: float, x_over_c) -> np.ndarray:
    """w(s) [m] at the chord stations ``x_over_c`` (s = x c) for every row of
    ``theta`` (n_time, n_elements), absolute element angles [rad];
    ``breakpoints``: the elements' ends in x/c, [0, x_1, ..., 1].
    Returns (n_time, len(x_over_c))."""
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    b = np.asarray(breakpoints, dtype=float)
    x = np.clip(np.asarray(x_over_c, dtype=float), 0.0, 1.0)
    lengths = np.diff(b) * chord
    sines = np.sin(theta - theta[:, :1])                          # (n_t, n_el)
    # w at each element's leading joint: the sum over the elements ahead.
    at_joint = np.concatenate([np.zeros((theta.shape[0], 1)),
                               np.cumsum(sines * lengths, axis=1)[:, :-1]], axis=1)
    # The element holding each station (the last one holds the TE itself).
    element = np.clip(np.searchsorted(b, x, side="right") - 1, 0, b.size - 2)
    return at_joint[:, element] + (x - b[element]) * chord * sines[:, element]


def hinge_curvature(theta, breakpoints, chord: float) -> np.ndarray:
    """kappa_i [1/m] of every hinge for every row of ``theta``: the hinge's
    turn over its share of the chord (module docstring). (n_time, n_hinges)."""
    from flexfin.structure.beam import hinge_shares

    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    positions = np.asarray(breakpoints, dtype=float)[1:-1]
    if positions.size == 0:
        return np.zeros((theta.shape[0], 0))
    return np.diff(theta, axis=1) / (hinge_shares(positions) * chord)


def bending_energy(theta, stiffness) -> np.ndarray:
    """E_b = sum_i k_i phi_i^2 / 2 [J/m] for every row of ``theta``;
    ``stiffness``: k_i [N m/rad per unit span] of the hinges, LE to TE."""
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    k = np.asarray(stiffness, dtype=float)
    if k.size == 0:
        return np.zeros(theta.shape[0])
    return 0.5 * np.sum(k * np.diff(theta, axis=1) ** 2, axis=1)
