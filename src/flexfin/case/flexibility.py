"""Effective flexibility Pi_k <-> spring stiffness (the paper's Eq. 1,
corrected: docs/theory.md Sec. 6)."""

from __future__ import annotations

import numpy as np


def flexion_factor(position, form: str = "corrected"):
    """Factor of Pi_k for a hinge at x/c = position (dimensionless).

    ``"corrected"``: (1 - lambda)^2, what the text and the derivation of the
    paper give; ``"printed"``: (1 - lambda^2), the paper's printed Eq. (1).
    """
    lam = np.asarray(position, dtype=float)
    if np.any(lam < 0) or np.any(lam >= 1):
        raise ValueError(f"hinge position must be in [0, 1) (x/c), got {position!r}")
    if form == "corrected":
        factor = (1.0 - lam) ** 2
    elif form == "printed":
        factor = 1.0 - lam**2
    else:
        raise ValueError(f'form must be "corrected" or "printed", got {form!r}')
    return _scalar_or_array(factor)


def _moment_scale(density: float, chord: float, frequency: float, span: float) -> float:
    """rho b c^4 f^2 (N m): the fluid's inertial moment scale per radian."""
    for name, value in (("density", density), ("chord", chord),
                        ("frequency", frequency), ("span", span)):
        if not value > 0:
            raise ValueError(f"{name} must be > 0, got {value!r}")
    return density * span * chord**4 * frequency**2


def _scalar_or_array(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def stiffness_from_pi_k(pi_k, position, *, density: float, chord: float,
                        frequency: float, span: float = 1.0, form: str = "corrected"):
    """Spring stiffness k (N m/rad, for span b in m) giving Pi_k at lambda.

    Inverts Pi_k = F(lambda) sqrt(rho b c^4 f^2 / k), with F from
    :func:`flexion_factor`: k = (F / Pi_k)^2 rho b c^4 f^2. ``density`` is
    the fluid's (kg/m^3), ``chord`` in m, ``frequency`` in Hz. Accepts
    scalars or arrays for ``pi_k`` and ``position``.
    """
    pi_k = np.asarray(pi_k, dtype=float)
    if np.any(~(pi_k > 0)):
        raise ValueError(f"pi_k must be > 0, got {pi_k!r}")
    factor = flexion_factor(position, form)
    scale = _moment_scale(density, chord, frequency, span)
    return _scalar_or_array((factor / pi_k) ** 2 * scale)


def pi_k_from_stiffness(stiffness, position, *, density: float, chord: float,
                        frequency: float, span: float = 1.0, form: str = "corrected"):
    """Effective flexibility Pi_k of a spring of stiffness k (N m/rad) at lambda.

    Pi_k = F(lambda) sqrt(rho b c^4 f^2 / k) (Eq. 1 corrected, docs/theory.md Sec. 6),
    same units as :func:`stiffness_from_pi_k`.
    """
    stiffness = np.asarray(stiffness, dtype=float)
    if np.any(~(stiffness > 0)):
        raise ValueError(f"stiffness must be > 0, got {stiffness!r}")
    factor = flexion_factor(position, form)
    scale = _moment_scale(density, chord, frequency, span)
    return _scalar_or_array(factor * np.sqrt(scale / stiffness))
