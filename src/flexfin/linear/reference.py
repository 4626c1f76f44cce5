r"""Thin-plate reference for the linear model: a rigid flat plate on a
torsional spring at its leading edge (Moore 2014), driven by pitch of the
spring's base and/or heave of the leading edge, with Theodorsen's loads
(:func:`flexfin.theory.plate_loads`).

Moment balance about the (accelerating) LE, counterclockwise, for the plate
angle theta_1 with the spring's base at the prescribed theta_0:

    J theta_1'' + s y_LE'' + c_s (theta_1' - theta_0') + k (theta_1 - theta_0) = M_fluid,
    M_fluid = m_h y_LE + m_th theta_1   (Theodorsen, pivot at the LE),

    theta_1 = [(k + i omega c_s) theta_0 + (m_h + s omega^2) y_LE]
              / (k + i omega c_s - J omega^2 - m_th).

:func:`flexfin.theory.moore_spring` is the heave-only special case.  The
paper's power uses the driven rate: P = -mean(M_LE theta_0') - mean(L y_LE').
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexfin import theory

__all__ = ["SpringPlate", "leading_edge_spring_plate"]


@dataclass(frozen=True)
class SpringPlate:
    """Response of the LE-spring plate (complex amplitudes, e^{i omega t})."""

    pitch: object  # theta_1 [rad]
    A_star: object
    Ct: object
    Cp: object  # the paper's (driven rate)
    Cp_fluid: object


def leading_edge_spring_plate(*, chord, speed, frequency, stiffness, pitch=0.0, heave=0.0,
                              mass=0.0, static_moment=0.0, inertia=0.0, damping=0.0,
                              density=1000.0) -> SpringPlate:
    """Theodorsen plate on an LE spring; ``pitch``/``heave``: complex
    amplitudes of theta_0 [rad] and y_LE [m]; arrays broadcast.
    ``stiffness`` [N m/rad], mass properties about the LE per unit span."""
    f = np.asarray(frequency, dtype=float)
    omega = 2.0 * np.pi * f
    one = np.ones_like(f, dtype=complex)
    m_th = theory.plate_loads(chord=chord, speed=speed, frequency=f, pitch=one,
                              density=density).moment
    m_h = theory.plate_loads(chord=chord, speed=speed, frequency=f, heave=one,
                             density=density).moment
    spring = np.asarray(stiffness) + 1j * omega * damping
    theta = (spring * pitch + (m_h + static_moment * omega**2) * heave) \
        / (spring - inertia * omega**2 - m_th)
    loads = theory.plate_loads(chord=chord, speed=speed, frequency=f, pitch=theta, heave=heave,
                               density=density)
    qp = 0.5 * density * speed**3 * chord
    iw = 1j * omega
    power = -0.5 * np.real(loads.moment * np.conj(iw * np.asarray(pitch))) \
        - 0.5 * np.real(loads.lift * np.conj(iw * np.asarray(heave)))
    rigid = np.abs(heave + chord * np.asarray(pitch, dtype=complex))
    return SpringPlate(pitch=theta, A_star=np.abs(heave + chord * theta) / rigid,
                       Ct=loads.Ct, Cp=power / qp, Cp_fluid=loads.Cp)
