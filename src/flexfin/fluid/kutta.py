"""Kutta conditions at the trailing edge: which strength the shed (Kutta)
panel gets, and along which direction it is laid.

Two conditions (``[solver] kutta``):

* ``"explicit"`` (the paper's, the default): mu_K = mu_{N-1} - mu_0, the
  upper minus the lower trailing-edge panel's doublet strength (Morino's
  condition: no vorticity left at the trailing edge).
* ``"pressure"`` (iterative): mu_K = mu_{N-1} - mu_0 + delta with delta
  chosen so that the two trailing-edge panels carry the same pressure,

      Delta p(delta) = p_{N-1}(delta) - p_0(delta) = 0,              (PK)

  the condition that no load is carried across the trailing edge.  In
  unsteady flow the explicit condition leaves a pressure jump there (at
  St 0.5 about 19 q rms on our rigid foil, q = rho U^2 / 2; docs/studies/wake_model.md);
  the pressure condition is the usual remedy (e.g. Basu & Hancock 1978;
  Katz & Plotkin 2001, ch. 13).

With the body system's matrix A = D + K e^T of the explicit condition
(e = e_{N-1} - e_0, K the Kutta panel's influence), the surface potential
of a departure delta is linear in it,

    mu(delta) = y - delta z,      A y = rhs,   A z = K,

so one extra solve with the factors already in hand gives every mu(delta).
Delta p is then quadratic in delta (Bernoulli: |grad phi|^2 and d mu/dt,
both from mu): its root nearest the explicit strength (delta = 0), from
three evaluations, polished by Newton steps (a coupling iterate far from
the step's answer may have no real root: then the delta of least |Delta p|).

Kutta panel directions (``[solver] kutta_direction``): the bisector of the
trailing-edge wedge (ours), the free stream (+x, the group's public code),
or the trailing edge's own path through the fluid, unit(U - v_TE): the
direction in which a fluid particle that stays where the trailing edge
passed lies behind it when the fluid moves at U (the sheet the trailing
edge draws in the flow).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["KuttaError", "te_pressure_jump", "solve_pressure_kutta", "te_path_direction",
           "PRESSURE_TOLERANCE", "MAX_NEWTON_STEPS"]

# (PK) is met when |Delta p| is below this fraction of the larger of the
# dynamic pressure q = rho U^2 / 2 and the explicit condition's jump (the
# solver's floor is the rounding of the pressures, which scale with that
# jump: a coupling iterate far from the step's answer had 7.7e6 q and a
# floor of 4e-9 q).  The explicit condition leaves ~20 q rms at St 0.5.
PRESSURE_TOLERANCE = 1e-9
# Delta p is quadratic in delta: the fitted root is off by rounding only,
# one or two Newton steps reach the tolerance.
MAX_NEWTON_STEPS = 10


class KuttaError(FloatingPointError):
    """The pressure Kutta condition found no trailing-edge pressure balance."""


def te_pressure_jump(pressure: np.ndarray) -> float:
    """Delta p = p_{N-1} - p_0 [Pa]: upper minus lower trailing-edge panel."""
    return float(pressure[-1] - pressure[0])


def solve_pressure_kutta(jump: Callable[[float], float], scale: float, dynamic_pressure: float,
                         tolerance: float = PRESSURE_TOLERANCE,
                         max_steps: int = MAX_NEWTON_STEPS) -> tuple[float, float, int]:
    """delta with ``jump(delta)`` = 0 (equation PK).

    ``jump``: Delta p [Pa] of a departure delta [m^2/s] from the explicit
    Kutta strength; ``scale`` [m^2/s]: the size of the strengths.  Delta p
    is quadratic in delta, Delta p = a delta^2 + b delta + c: three
    evaluations (delta = 0, +-h, h = 1e-2 ``scale``) give a, b, c; the root
    nearest delta = 0 (the explicit strength) is taken and polished by
    Newton steps on the measured Delta p until |Delta p| <= ``tolerance`` x
    max(``dynamic_pressure``, |Delta p(0)|).  Where the quadratic has no
    real root (a coupling iterate far from the step's answer) the vertex,
    the strength of least |Delta p|, is returned unpolished.  Returns
    (delta, Delta p there, evaluations).  Raises :class:`KuttaError` when
    the Newton steps do not meet the tolerance in ``max_steps``."""
    c = jump(0.0)
    goal = tolerance * max(dynamic_pressure, abs(c))
    if abs(c) <= goal:
        return 0.0, c, 1
    h = 1e-2 * scale if scale > 0 else 1e-12
    f_plus, f_minus = jump(h), jump(-h)
    a = (f_plus + f_minus - 2.0 * c) / (2.0 * h * h)
    b = (f_plus - f_minus) / (2.0 * h)
    delta, real_root = _root_nearest_zero(a, b, c)
    f = jump(delta)
    evaluations = 4
    if not real_root:
        return delta, f, evaluations
    for _ in range(max_steps):
        if abs(f) <= goal:
            return delta, f, evaluations
        slope = 2.0 * a * delta + b
        if slope == 0.0:
            break
        delta -= f / slope
        f = jump(delta)
        evaluations += 1
    if abs(f) <= goal:
        return delta, f, evaluations
    raise KuttaError(f"pressure Kutta condition: trailing-edge pressure jump "
                     f"{abs(f) / dynamic_pressure:.3g} q after {max_steps} Newton steps "
                     f"(allowed {goal / dynamic_pressure:.3g} q)")


def _root_nearest_zero(a: float, b: float, c: float) -> tuple[float, bool]:
    """The root of a x^2 + b x + c nearest 0 and True, or the vertex -b/2a
    and False when there is no real root (the stable quadratic formula:
    q = -(b + sign(b) sqrt(b^2 - 4ac)) / 2, roots q/a and c/q)."""
    disc = b * b - 4.0 * a * c
    if abs(a) * abs(c) <= 1e-14 * b * b:  # (nearly) linear
        return (-c / b, True) if b != 0.0 else (0.0, False)
    if disc < 0.0:
        return -b / (2.0 * a), False
    q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    roots = (q / a, c / q)
    return min(roots, key=abs), True


def te_path_direction(te_velocity: np.ndarray, freestream: np.ndarray) -> np.ndarray:
    """Unit vector unit(U - v_TE) [-]: the trailing edge's path through a
    fluid moving at U, seen from the trailing edge (downstream while the
    trailing edge's streamwise speed is below U; for LE pitch at 5 deg,
    St 0.5, it swings up to ~57 deg off the stream)."""
    d = freestream - te_velocity
    norm = float(np.hypot(d[0], d[1]))
    if norm == 0.0:
        return np.array([1.0, 0.0])
    return d / norm


def kutta_panel_direction(kind: str, body, freestream: np.ndarray) -> np.ndarray:
    """Unit vector along which the Kutta panel leaves ``body``'s trailing
    edge (``solver.kutta_direction``): ``"bisector"`` its TE bisector,
    ``"path"`` its TE's path through the stream (:func:`te_path_direction`),
    ``"freestream"`` downstream (+x)."""
    if kind == "bisector":
        return body.te_bisector
    if kind == "path":
        return te_path_direction(body.node_vel[0], freestream)
    return np.array([1.0, 0.0])
