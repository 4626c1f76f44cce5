"""Graded flexibility: a bending-stiffness distribution EI(x) along the chord,
discretized as the hinge chain (docs/theory.md, "Graded flexibility").

The flexible part of the foil, x in [x_s, c] (x_s = start * c; the foil
ahead of it is rigid and driven), is an Euler-Bernoulli plate of bending
stiffness EI(x) [N m^2 per unit span], clamped to the driven part at x_s and
free at the trailing edge.  It is cut into N rigid elements by hinges at
x_s = x_1 < x_2 < ... < x_N < c.  A hinge stands for the plate's bending
over its share of the chord,

    l_i = (x_{i+1} - x_{i-1}) / 2,     x_0 = x_1,  x_{N+1} = c,

so that its spring k_i = EI(x_i) / l_i turns the local bending moment M into
the jump of slope M l_i / EI(x_i), and the chain's tip deflection under a
load is the trapezoidal rule of the plate's integral of M / EI: second order
in the hinge spacing (the root hinge, at the clamp, has half a share).

Structural damping is of the Kelvin-Voigt kind: the plate's moment is
EI (kappa + tau kappa'), so each hinge gets the damper c_i = tau k_i, with
tau [s] the material's retardation time.

A uniform mass per unit length m (``mass_ratio`` = m / (rho c)) may replace
the section's own mass: element e of length L_e then has mass m L_e, static
moment m L_e^2 / 2 and moment of inertia m L_e^3 / 3 about its leading joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SPACINGS = ("uniform", "cosine")
PROFILES = ("uniform", "linear", "power", "table")


def hinge_positions(start: float, hinges: int, spacing: str = "uniform") -> np.ndarray:
    """Chord fractions x_i / c of N hinges on [start, 1), the first at ``start``.

    ``"uniform"``: equal elements; ``"cosine"``: x = start + (1 - start)
    (1 - cos(pi i / N)) / 2, elements shorter at both ends of the flexible
    part, like the cosine panel layout of the body (so that short elements
    meet short panels).
    """
    if hinges < 1:
        raise ValueError("a beam needs at least one hinge")
    u = np.arange(hinges) / hinges
    if spacing == "uniform":
        s = u
    elif spacing == "cosine":
        s = 0.5 * (1.0 - np.cos(np.pi * u))
    else:
        raise ValueError(f"spacing must be one of {SPACINGS}, got {spacing!r}")
    return start + (1.0 - start) * s


def hinge_shares(positions: np.ndarray) -> np.ndarray:
    """Each hinge's share l_i / c of the flexible chord (trapezoid weights)."""
    x = np.concatenate([[positions[0]], positions, [1.0]])
    return 0.5 * (x[2:] - x[:-2])


@dataclass(frozen=True)
class StiffnessProfile:
    """EI(x) / EI(x_s) along the flexible part, x = chord fraction.

    ``"uniform"``: 1; ``"linear"``: from 1 at ``start`` to ``tip_ratio`` at
    the trailing edge; ``"power"``: ((1 - x) / (1 - start))^``exponent``;
    ``"table"``: piecewise linear through ``table`` = ((x, ratio), ...),
    x increasing and covering [start, 1].
    """

    kind: str = "uniform"
    start: float = 0.0
    tip_ratio: float = 1.0
    exponent: float = 1.0
    table: tuple[tuple[float, float], ...] = ()

    def ratio(self, x) -> np.ndarray:
        """EI(x) / EI(start) at chord fractions ``x`` (array)."""
        x = np.asarray(x, dtype=float)
        if self.kind == "uniform":
            return np.ones_like(x)
        u = (x - self.start) / (1.0 - self.start)
        if self.kind == "linear":
            return 1.0 + (self.tip_ratio - 1.0) * u
        if self.kind == "power":
            return np.clip(1.0 - u, 0.0, None) ** self.exponent
        if self.kind == "table":
            xs, rs = np.array(self.table, dtype=float).T
            return np.interp(x, xs, rs)
        raise ValueError(f"profile must be one of {PROFILES}, got {self.kind!r}")


def hinge_stiffnesses(positions: np.ndarray, chord: float, ei_start: float,
                      profile: StiffnessProfile) -> np.ndarray:
    """Spring constants k_i = EI(x_i) / l_i [N m/rad per unit span]."""
    return ei_start * profile.ratio(positions) / (hinge_shares(positions) * chord)


def uniform_mass_properties(lengths: np.ndarray, mass_per_length: float):
    """(mass, static moment, inertia about the leading joint) of elements of
    ``lengths`` [m] cut from a plate of uniform mass ``mass_per_length`` [kg/m^2]."""
    m = mass_per_length
    return m * lengths, 0.5 * m * lengths**2, m * lengths**3 / 3.0


def dimensionless_stiffness(ei: float, density: float, speed: float, chord: float) -> float:
    """S = EI / (rho U^2 c^3), the flexible-plate literature's stiffness."""
    return ei / (density * speed**2 * chord**3)


def equivalent_pi_k(S: float, reduced_frequency: float, start: float = 0.0) -> float:
    """The paper's Pi_k (corrected Eq. 1) of the torsional spring that gives
    the flexible part's tip the rotation a uniform cantilever gets under an
    end moment, k = EI / ((1 - start) c):

        Pi_k = (1 - start)^(5/2) (f c / U) / sqrt(S).
    """
    return (1.0 - start) ** 2.5 * reduced_frequency / np.sqrt(S)
