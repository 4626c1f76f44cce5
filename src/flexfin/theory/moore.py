"""Moore's (2014) rigid plate heaving at its leading edge and pitching
passively on a torsional spring there, with Theodorsen's loads."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import brentq

from flexfin.theory.theodorsen import SmallAmplitudeLoads, _out, _theodorsen_core, plate_loads


def moore_stiffness_to_dimensional(S, *, chord, speed, density=1000.0):
    r"""Dimensional spring stiffness ``k_s = S rho U^2 c^2`` (N m/rad per m
    span) from Moore's dimensionless stiffness ``S = k_s / (rho U^2 c^2)``.

    The definition (full chord ``c``, not half chord) is taken from a
    published third-party reproduction of Moore (2014), quoted there as his
    eq. (2.11), and is consistent with Moore's large-stiffness resonance
    ``sigma_r^2 = 96 S / (128 R + 27 pi)`` (eq. 3.4 as reproduced there) in
    this module's independent derivation; it could not be checked against
    the paper's own text.  See ``docs/theory_small_amplitude.md``.
    """
    return _out(np.asarray(S, float) * density * speed**2 * chord**2)


def dimensional_stiffness_to_moore(stiffness, *, chord, speed, density=1000.0):
    """Inverse of :func:`moore_stiffness_to_dimensional`:
    ``S = k_s / (rho U^2 c^2)`` (same caveat on the definition)."""
    return _out(np.asarray(stiffness, float) / (density * speed**2 * chord**2))


def moore_mass_ratio_to_mass(R, *, chord, density=1000.0):
    r"""Plate mass per unit span ``m = R rho c^2`` (kg/m) from Moore's
    wing-to-fluid inertia ratio ``R = rho_s e / (rho c)`` (``rho_s`` solid
    density, ``e`` plate thickness, so ``m = rho_s e c``).  For a uniform
    plate use ``static_moment = m c / 2`` and ``inertia_le = m c^2 / 3``
    (the defaults of :func:`moore_spring`).  Same provenance caveat as
    :func:`moore_stiffness_to_dimensional`."""
    return _out(np.asarray(R, float) * density * chord**2)


def mass_to_moore_mass_ratio(mass, *, chord, density=1000.0):
    """Inverse of :func:`moore_mass_ratio_to_mass`: ``R = m / (rho c^2)``."""
    return _out(np.asarray(mass, float) / (density * chord**2))


def _plate_inertia(chord, mass, inertia_le, static_moment):
    """Default to a uniform plate of the given mass."""
    s = 0.5 * mass * chord if static_moment is None else static_moment
    i_le = mass * chord**2 / 3.0 if inertia_le is None else inertia_le
    return s, i_le


def _fluid_moment_coefficients(omega, U, chord, rho):
    """Counter-clockwise fluid moment about the LE, ``M = m_h H + m_th Theta``,
    for LE heave ``H`` and pitch ``Theta`` (linear, Theodorsen with a = -1)."""
    b = 0.5 * chord
    one = np.ones_like(np.asarray(omega, dtype=float), dtype=complex)
    m_h = _theodorsen_core(one, 0 * one, omega, U, b, -1.0, rho)[2]
    m_th = _theodorsen_core(0 * one, one, omega, U, b, -1.0, rho)[2]
    return m_h, m_th


@dataclass(frozen=True)
class SpringPlateResponse:
    r"""Response of Moore's LE-heaving, spring-restrained rigid plate.

    Heave of the LE ``h(t) = h0 sin(omega t)`` (complex amplitude
    ``H = -i h0``); the passive pitch is ``theta(t) = Re(pitch e^{i omega t})
    = |pitch| sin(omega t + pitch_phase)`` (rad, counter-clockwise about the
    LE: positive raises the trailing edge).

    Attributes
    ----------
    k, k_T : ``f c / U`` and ``omega b / U`` (Moore's ``sigma`` is ``k_T``).
    stiffness_moore : ``S = k_s / (rho U^2 c^2)`` (see caveat in
        :func:`moore_stiffness_to_dimensional`).
    mass_ratio : ``R = m / (rho c^2)``.
    pitch : complex pitch amplitude (rad).
    pitch_amplitude : ``|pitch|`` (rad).
    pitch_phase : phase of pitch relative to heave (rad); pitch leads heave
        by ``pitch_phase``.
    trailing_edge : complex amplitude of the TE heave ``H + c Theta`` (m).
    lift, moment : complex fluid lift (up, N/m) and counter-clockwise fluid
        moment about the LE (N m/m).
    Ct : mean thrust / (rho U^2 c / 2).
    Cp : mean power of the heave actuator / (rho U^3 c / 2); equals
        ``Cp_fluid + damping_loss`` (plate inertia and spring store no mean
        energy).
    Cp_fluid : mean power delivered to the fluid, ``-mean(L hdot) -
        mean(M thetadot)``, normalized as ``Cp``.
    Cp_lift : ``-mean(L hdot)`` alone (equals ``Cp`` when the static moment
        is zero).
    damping_loss : mean damper dissipation ``c_s mean(thetadot^2)`` over
        ``rho U^3 c / 2`` (the damping loss coefficient).
    eta : ``Ct / Cp`` (propulsive efficiency of the whole system).
    loads : the :class:`SmallAmplitudeLoads` of the resulting rigid
        kinematics (pivot at the LE); ``loads.Cp == Cp_fluid``.
    """

    chord: float
    speed: float
    frequency: object
    density: float
    k: object
    k_T: object
    stiffness_moore: object
    mass_ratio: float
    heave: object
    pitch: object
    pitch_amplitude: object
    pitch_phase: object
    trailing_edge: object
    lift: object
    moment: object
    Ct: object
    Ct_suction: object
    Cp: object
    Cp_fluid: object
    Cp_lift: object
    damping_loss: object
    eta: object
    loads: SmallAmplitudeLoads


def moore_spring(*, chord, speed, frequency, heave_amplitude, stiffness,
                 damping=0.0, mass=0.0, inertia_le: Optional[float] = None,
                 static_moment: Optional[float] = None,
                 density=1000.0) -> SpringPlateResponse:
    r"""Moore's (2014) rigid plate: prescribed LE heave, passive pitch about
    the LE on a torsional spring (and optional damper).

    Balance of moments about the (accelerating) LE, counter-clockwise::

        I_LE theta_ddot + s h_ddot + c_s theta_dot + k_s theta = M_fluid

    with ``s = m d`` the static moment (``d`` the distance from the LE to the
    centre of mass, aft positive): when the LE accelerates up, an aft centre
    of mass lags and the plate rotates clockwise.  With the linear Theodorsen
    moment about the LE, ``M_fluid = m_h(omega) H + m_th(omega) Theta``::

        Theta = (m_h + s omega^2) H / D(omega),
        D(omega) = k_s - I_LE omega^2 + i omega c_s - m_th(omega).

    Mean power of the heave actuator (the only active input): with the plate
    force ``m hddot + s thetaddot - L`` and the pitch equation, its mean is
    ``Pbar = Pbar_fluid + c_s mean(thetadot^2)``.

    Parameters
    ----------
    chord, speed, frequency : float (frequency may be an array)
        ``c`` (m), ``U`` (m/s), ``f`` (Hz).
    heave_amplitude : float
        ``h0`` (m) of the LE, ``h = h0 sin(omega t)``.
    stiffness : float
        ``k_s`` (N m/rad per m span); ``numpy.inf`` gives the rigid
        (pure-heave) plate.  Use :func:`moore_stiffness_to_dimensional` to
        convert Moore's ``S``.
    damping : float
        ``c_s`` (N m s/rad per m span).
    mass : float
        Plate mass per unit span ``m`` (kg/m); 0 = massless (Moore's main
        results).  :func:`moore_mass_ratio_to_mass` converts Moore's ``R``.
    inertia_le : float or None
        Moment of inertia about the LE per unit span (kg m); ``None`` ->
        uniform plate ``m c^2 / 3``.
    static_moment : float or None
        ``s = m d`` (kg); ``None`` -> uniform plate ``m c / 2``.
    density : float
        Fluid density (kg/m^3).
    """
    f = np.asarray(frequency, dtype=float)
    omega = 2.0 * np.pi * f
    s, i_le = _plate_inertia(chord, mass, inertia_le, static_moment)
    H = -1j * heave_amplitude * np.ones_like(f, dtype=complex)
    if np.isinf(stiffness):
        Theta = np.zeros_like(H)
    else:
        m_h, m_th = _fluid_moment_coefficients(omega, speed, chord, density)
        D = stiffness - i_le * omega**2 + 1j * omega * damping - m_th
        Theta = (m_h + s * omega**2) * H / D
    loads = plate_loads(chord=chord, speed=speed, frequency=f, pitch=Theta,
                        heave=H, pivot=0.0, density=density)
    qp = 0.5 * density * speed**3 * chord
    iw = 1j * omega
    loss = 0.5 * damping * np.abs(iw * Theta) ** 2 / qp
    cp_lift = -0.5 * np.real(np.asarray(loads.lift) * np.conj(iw * H)) / qp
    cp_fluid = np.asarray(loads.Cp)
    cp = cp_fluid + loss
    ct = np.asarray(loads.Ct)
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = np.where(cp != 0.0, ct / np.where(cp != 0.0, cp, 1.0), np.nan)
    # theta = |Theta| sin(omega t + psi) <=> Theta = -i |Theta| e^{i psi}
    psi = np.angle(1j * Theta)
    return SpringPlateResponse(
        chord=chord, speed=speed, frequency=_out(f), density=density,
        k=loads.k, k_T=loads.k_T,
        stiffness_moore=stiffness / (density * speed**2 * chord**2),
        mass_ratio=mass / (density * chord**2),
        heave=_out(H), pitch=_out(Theta), pitch_amplitude=_out(np.abs(Theta)),
        pitch_phase=_out(psi), trailing_edge=_out(H + chord * Theta),
        lift=loads.lift, moment=loads.moment, Ct=loads.Ct,
        Ct_suction=loads.Ct_suction, Cp=_out(cp), Cp_fluid=_out(cp_fluid),
        Cp_lift=_out(cp_lift), damping_loss=_out(loss), eta=_out(eta),
        loads=loads,
    )


def natural_frequency_in_fluid(*, chord, speed, stiffness, mass=0.0,
                               inertia_le: Optional[float] = None,
                               density=1000.0, k_T_max=200.0):
    r"""Lowest "wet" pitch natural frequency (Hz) of Moore's spring plate.

    Defined as the lowest ``f > 0`` where the real part of the response
    denominator ``D(omega) = k_s - I_LE omega^2 + i omega c_s - m_th(omega)``
    vanishes (``m_th`` the Theodorsen pitch-moment coefficient about the LE;
    the damper only enters the imaginary part).  The fluid contributes the
    added inertia ``(9/8) pi rho b^4`` and an aerodynamic (weathercock)
    stiffness ``pi rho U^2 b^2`` at low frequency, so for a stiff spring
    ``omega_n^2 ~ k_s / (I_LE + 9 pi rho b^4 / 8)``.  Searched up to
    ``k_T = k_T_max``; returns NaN if no root is found.
    """
    b = 0.5 * chord
    _, i_le = _plate_inertia(chord, mass, inertia_le, None)

    def re_d(kT):
        omega = np.asarray(kT) * speed / b
        m_th = _fluid_moment_coefficients(omega, speed, chord, density)[1]
        return np.real(stiffness - i_le * omega**2 - m_th)

    grid = np.geomspace(1e-4, k_T_max, 600)
    vals = re_d(grid)
    idx = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    if idx.size == 0:
        return float("nan")
    i = int(idx[0])
    kT = brentq(lambda x: float(re_d(x)), grid[i], grid[i + 1], xtol=1e-13)
    return float(kT * speed / b / (2.0 * np.pi))
