r"""Small-amplitude reference solutions for validating the flexfin BEM.

Everything here is *linear* thin-aerofoil theory: a flat plate of zero
thickness, small-amplitude harmonic motion, a flat wake shed from the
trailing edge and convected at the free-stream speed, inviscid flow.  The
loads are those of Theodorsen (1935), the mean thrust and power those of
Garrick (1936), and the passively pitching plate on a torsional spring is the
model of Moore (2014).  See ``docs/theory_small_amplitude.md`` for the
derivations, limits and the numbers used as BEM targets.

Conventions (the flexfin ones, used by every public function)
-------------------------------------------------------------
* Free stream ``U`` in +x, y up; per unit span; SI units throughout.
* Chord ``c``, leading edge (LE) at x = 0 in body coordinates, half chord
  ``b = c/2``; the pivot sits at ``x_p = pivot * c`` (0 = LE, 1 = TE).
* Pitch ``theta(t) = theta0 sin(omega t)``, counter-clockwise positive (with
  the pivot at the LE a positive ``theta`` raises the trailing edge),
  ``omega = 2 pi f``.
* Heave of the pivot ``h(t) = h0 sin(omega t + phi)``, positive up; ``phi``
  is the heave phase (heave leads pitch by ``phi``).
* Complex amplitudes: a harmonic signal is ``x(t) = Re(X exp(i omega t))``.
  Hence ``theta0 sin(omega t)`` has amplitude ``X = -i theta0`` and the time
  mean of a product of two harmonic signals is ``mean(x y) = Re(X conj(Y))/2``.
* Force ``lift`` is the fluid force on the plate normal to the mean chord,
  positive up (N/m); ``moment`` is the fluid moment on the plate about the
  pivot, counter-clockwise positive (N m/m).
* Thrust ``T`` is the fluid force on the plate in -x (against the stream);
  power ``P = -(F . v_pivot) - M theta_dot`` is the mean power delivered by
  the actuator(s) to the fluid, positive when the plate works on the fluid.
* ``Ct = Tbar / (rho U^2 c / 2)``, ``Cp = Pbar / (rho U^3 c / 2)``,
  ``eta = Ct / Cp``.
* Reduced frequencies: ``k = f c / U`` (the paper's "k", used by flexfin) and
  Theodorsen's ``k_T = omega b / U = pi f c / U = pi k``.  Function arguments
  say which one they take (``k_T`` for :func:`theodorsen`).

Theodorsen's convention (used only inside this module)
------------------------------------------------------
Theodorsen writes ``h_Th`` positive *down*, ``alpha`` positive *nose-up* and
places the pivot at ``x = a b`` from mid-chord (``a = -1`` is the LE), so

    h_Th = -h,   alpha = -theta,   a = 2 x_p/c - 1.

With ``C = C(k_T)`` and ``Q = hdot_Th + U alpha + b (1/2 - a) alphadot`` (the
downwash at the three-quarter chord point, positive down)

    L   = pi rho b^2 (hddot_Th + U alphadot - b a alphaddot) + 2 pi rho U b C Q
    M_a = pi rho b^2 (b a hddot_Th - U b (1/2 - a) alphadot
                      - b^2 (1/8 + a^2) alphaddot)
          + 2 pi rho U b^2 (a + 1/2) C Q
    F_s = pi rho b S^2,   S = (2 C Q - b alphadot) / sqrt(2)
    T   = F_s - L alpha,  P = L hdot_Th - M_a alphadot,

``L`` up, ``M_a`` nose-up about the pivot, ``F_s`` the leading-edge suction
(upstream).  In flexfin terms ``lift = L`` and ``moment = -M_a``.

References
----------
* T. Theodorsen, "General theory of aerodynamic instability and the mechanism
  of flutter", NACA Report 496 (1935).
* I. E. Garrick, "Propulsion of a flapping and oscillating airfoil", NACA
  Report 567 (1936).
* M. N. J. Moore, "Analytical results on the role of flexibility in flapping
  propulsion", J. Fluid Mech. 757, 599-612 (2014).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import brentq
from scipy.special import hankel2

__all__ = [
    "SmallAmplitudeLoads",
    "SpringPlateResponse",
    "theodorsen",
    "reduced_frequency",
    "theodorsen_reduced_frequency",
    "garrick",
    "plate_loads",
    "pitch_thrust_crossover",
    "moore_spring",
    "moore_stiffness_to_dimensional",
    "dimensional_stiffness_to_moore",
    "moore_mass_ratio_to_mass",
    "mass_to_moore_mass_ratio",
    "natural_frequency_in_fluid",
]

#: Below this |k_T| the Theodorsen function is returned as its limit C(0) = 1
#: (the error is ~ pi k_T / 2 < 1e-11; the Hankel functions overflow near 0).
_K_T_ZERO = 1e-12


def _out(x):
    """Return a Python scalar for 0-d input, an ndarray otherwise."""
    x = np.asarray(x)
    return x[()] if x.ndim == 0 else x


# --------------------------------------------------------------------------
# Reduced frequency and the Theodorsen function
# --------------------------------------------------------------------------


def reduced_frequency(frequency, chord, speed):
    """The flexfin (paper) reduced frequency ``k = f c / U`` (dimensionless).

    ``frequency`` in Hz, ``chord`` in m, ``speed`` in m/s.
    """
    return _out(np.asarray(frequency, float) * chord / speed)


def theodorsen_reduced_frequency(frequency, chord, speed):
    """Theodorsen's reduced frequency ``k_T = omega b / U = pi f c / U``.

    ``frequency`` in Hz, ``chord`` in m, ``speed`` in m/s; ``k_T = pi k``.
    """
    return _out(np.pi * np.asarray(frequency, float) * chord / speed)


def theodorsen(k_T):
    r"""Theodorsen's lift-deficiency function ``C(k_T) = F + i G``.

        C(k_T) = H1(k_T) / (H1(k_T) + i H0(k_T)),

    with ``Hn = H_n^{(2)}`` the Hankel functions of the second kind
    (:func:`scipy.special.hankel2`), appropriate to the ``exp(+i omega t)``
    time dependence used in this module.

    Parameters
    ----------
    k_T : float or array_like
        Theodorsen's reduced frequency ``omega b / U = pi f c / U`` (NOT the
        flexfin ``k = f c / U``).  Negative values give ``conj(C(|k_T|))``.

    Returns
    -------
    complex or ndarray of complex
        ``C(0) = 1`` (quasi-steady limit), ``C -> 1/2`` as ``k_T -> inf``;
        e.g. ``C(1) = 0.5394 - 0.1003 i``.
    """
    k = np.asarray(k_T, dtype=float)
    ak = np.abs(k)
    out = np.ones(k.shape, dtype=complex)
    nz = ak >= _K_T_ZERO
    if np.any(nz):
        x = ak[nz]
        h0 = hankel2(0, x)
        h1 = hankel2(1, x)
        out[nz] = h1 / (h1 + 1j * h0)
    out = np.where(k < 0.0, np.conj(out), out)
    return _out(out)


# --------------------------------------------------------------------------
# Theodorsen / Garrick loads for prescribed harmonic motion
# --------------------------------------------------------------------------


def _theodorsen_core(H, Theta, omega, U, b, a, rho):
    """Complex load amplitudes and mean thrust/power for pivot heave ``H``
    (up) and pitch ``Theta`` (counter-clockwise), both complex amplitudes.

    Returns ``(C, L, M, S, T_suction, T, P)``: lift up, moment
    counter-clockwise about the pivot, suction parameter ``S`` (m/s, with
    ``F_s = pi rho b S^2``), mean suction force, mean thrust, mean power.
    """
    C = np.asarray(theodorsen(omega * b / U))
    iw = 1j * omega
    h_th = -H                      # Theodorsen heave, positive down
    al = -Theta                    # Theodorsen pitch, positive nose-up
    Q = iw * h_th + U * al + b * (0.5 - a) * iw * al
    L = (np.pi * rho * b**2 * (iw**2 * h_th + U * iw * al - b * a * iw**2 * al)
         + 2.0 * np.pi * rho * U * b * C * Q)
    M_a = (np.pi * rho * b**2 * (b * a * iw**2 * h_th - U * b * (0.5 - a) * iw * al
                                 - b**2 * (0.125 + a**2) * iw**2 * al)
           + 2.0 * np.pi * rho * U * b**2 * (a + 0.5) * C * Q)
    S = (2.0 * C * Q - b * iw * al) / np.sqrt(2.0)
    T_s = np.pi * rho * b * 0.5 * np.abs(S) ** 2
    T = T_s - 0.5 * np.real(L * np.conj(al))
    P = 0.5 * np.real(L * np.conj(iw * h_th)) - 0.5 * np.real(M_a * np.conj(iw * al))
    return C, L, -M_a, S, T_s, T, P


@dataclass(frozen=True)
class SmallAmplitudeLoads:
    r"""Linear (Theodorsen/Garrick) loads on a rigid flat plate in harmonic
    heave and pitch.  All fields broadcast over the input arrays.

    Complex amplitudes refer to ``x(t) = Re(X exp(i omega t))``.

    Attributes
    ----------
    chord, speed, frequency, density, pivot : float or ndarray
        Inputs (m, m/s, Hz, kg/m^3, fraction of chord from the LE).
    k : reduced frequency ``f c / U`` (flexfin / paper).
    k_T : Theodorsen reduced frequency ``omega b / U = pi k``.
    C : complex, Theodorsen function ``C(k_T)``.
    heave : complex amplitude of the pivot heave ``h`` (m, up).
    pitch : complex amplitude of ``theta`` (rad, counter-clockwise).
    lift : complex amplitude of the fluid force normal to the mean chord
        line, up (N/m).
    moment : complex amplitude of the fluid moment about the pivot,
        counter-clockwise (N m/m).
    suction_parameter : complex amplitude of Garrick's ``S`` (m/s); the
        instantaneous leading-edge suction force is ``pi rho b S(t)^2``.
    thrust_mean, suction_mean, power_mean : mean thrust, mean leading-edge
        suction force (N/m) and mean power delivered to the fluid (W/m).
    Ct, Ct_suction, Cp : ``thrust_mean``, ``suction_mean`` over
        ``rho U^2 c / 2`` and ``power_mean`` over ``rho U^3 c / 2``.
        ``Ct - Ct_suction`` is the part from the tilted normal force,
        ``-mean(L alpha)``.
    eta : ``Ct / Cp`` (NaN where ``Cp = 0``).
    Cl, Cm : complex lift / moment coefficient amplitudes,
        ``lift / (rho U^2 c / 2)`` and ``moment / (rho U^2 c^2 / 2)``.
    """

    chord: float
    speed: float
    frequency: object
    density: float
    pivot: float
    k: object
    k_T: object
    C: object
    heave: object
    pitch: object
    lift: object
    moment: object
    suction_parameter: object
    thrust_mean: object
    suction_mean: object
    power_mean: object
    Ct: object
    Ct_suction: object
    Cp: object
    eta: object
    Cl: object
    Cm: object

    @property
    def omega(self):
        """Angular frequency ``2 pi f`` (rad/s)."""
        return 2.0 * np.pi * np.asarray(self.frequency)

    def _signal(self, X, t):
        return np.real(X * np.exp(1j * self.omega * np.asarray(t, float)))

    def thrust_history(self, t):
        """Instantaneous thrust ``pi rho b S^2 + L theta`` (N/m, in -x); its
        mean is :attr:`thrust_mean`; it has a mean and a 2 omega part."""
        b = 0.5 * self.chord
        S = self._signal(self.suction_parameter, t)
        return (np.pi * self.density * b * S**2
                + self._signal(self.lift, t) * self._signal(self.pitch, t))

    def power_history(self, t):
        """Instantaneous power to the fluid ``-L hdot - M thetadot`` (W/m)."""
        iw = 1j * self.omega
        return (-self._signal(self.lift, t) * self._signal(iw * self.heave, t)
                - self._signal(self.moment, t) * self._signal(iw * self.pitch, t))


def plate_loads(*, chord, speed, frequency, pitch=0.0, heave=0.0, pivot=0.0,
                density=1000.0) -> SmallAmplitudeLoads:
    r"""Theodorsen/Garrick loads for arbitrary *complex* motion amplitudes.

    Parameters
    ----------
    chord : float
        Chord ``c`` (m).
    speed : float
        Free-stream speed ``U`` (m/s), > 0.
    frequency : float or array_like
        Frequency ``f`` (Hz), ``omega = 2 pi f``.
    pitch : complex or array_like
        Complex amplitude ``Theta`` of the counter-clockwise pitch (rad):
        ``theta(t) = Re(Theta exp(i omega t))`` (``theta0 sin(omega t)`` is
        ``Theta = -1j * theta0``).
    heave : complex or array_like
        Complex amplitude ``H`` of the pivot heave (m, up).
    pivot : float
        Pivot position ``x_p / c`` (0 = LE, 1 = TE).
    density : float
        Fluid density ``rho`` (kg/m^3).
    """
    if speed <= 0.0 or chord <= 0.0:
        raise ValueError("chord and speed must be positive")
    f = np.asarray(frequency, dtype=float)
    H = np.asarray(heave, dtype=complex)
    Th = np.asarray(pitch, dtype=complex)
    f, H, Th = np.broadcast_arrays(f, H, Th)
    b = 0.5 * chord
    a = 2.0 * pivot - 1.0
    omega = 2.0 * np.pi * f
    C, L, M, S, T_s, T, P = _theodorsen_core(H, Th, omega, speed, b, a, density)
    qf = 0.5 * density * speed**2 * chord
    qp = qf * speed
    Ct = T / qf
    Cp = P / qp
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = np.where(Cp != 0.0, Ct / np.where(Cp != 0.0, Cp, 1.0), np.nan)
    return SmallAmplitudeLoads(
        chord=chord, speed=speed, frequency=_out(f), density=density, pivot=pivot,
        k=_out(f * chord / speed), k_T=_out(omega * b / speed), C=_out(C),
        heave=_out(H), pitch=_out(Th), lift=_out(L), moment=_out(M),
        suction_parameter=_out(S), thrust_mean=_out(T), suction_mean=_out(T_s),
        power_mean=_out(P), Ct=_out(Ct), Ct_suction=_out(T_s / qf), Cp=_out(Cp),
        eta=_out(eta), Cl=_out(L / qf), Cm=_out(M / (qf * chord)),
    )


def garrick(*, chord, speed, frequency, pitch_amplitude, heave_amplitude=0.0,
            heave_phase=0.0, pivot=0.0, density=1000.0) -> SmallAmplitudeLoads:
    r"""Garrick's (1936) mean thrust, power and efficiency of a rigid flat
    plate in harmonic pitch and heave (flexfin conventions).

    Kinematics::

        theta(t) = pitch_amplitude * sin(omega t)                 (rad, CCW)
        h(t)     = heave_amplitude * sin(omega t + heave_phase)   (m, up)

    so the complex amplitudes are ``Theta = -i theta0`` and
    ``H = -i h0 exp(i phi)``.  The loads follow Theodorsen (module docstring)
    with ``a = 2 pivot - 1``; the mean thrust is the leading-edge suction plus
    the stream-wise component of the tilted normal force,
    ``Tbar = pi rho b |S|^2 / 2 + Re(L conj(Theta)) / 2``, and the mean power
    ``Pbar = -Re(L conj(i omega H))/2 - Re(M conj(i omega Theta))/2``.

    Parameters
    ----------
    chord : float
        Chord ``c`` (m).
    speed : float
        Free-stream speed ``U`` (m/s).
    frequency : float or array_like
        Frequency ``f`` (Hz); the result is vectorized over it.
    pitch_amplitude : float or array_like
        ``theta0`` in RADIANS (counter-clockwise positive).
    heave_amplitude : float or array_like
        ``h0`` (m) of the pivot.
    heave_phase : float or array_like
        ``phi`` (rad); heave leads pitch by ``phi``.
    pivot : float
        ``x_p / c`` (0 = LE, 1 = TE).
    density : float
        Fluid density (kg/m^3).

    Returns
    -------
    SmallAmplitudeLoads
        With ``Ct``, ``Cp``, ``eta``, ``Ct_suction``, ``k = f c / U``,
        ``k_T = pi k`` and the complex ``lift`` (up) / ``moment``
        (counter-clockwise about the pivot) amplitudes.

    Examples
    --------
    Pure heave: ``Ct = pi k_T^2 (h0/b)^2 |C(k_T)|^2``; pitch about the LE at
    ``theta0 = 5 deg, f c / U = 2.87`` (the paper's rigid baseline) gives
    ``Ct = 1.0885, Cp = 2.1877, eta = 0.4976`` (``Ct_suction = 0.1325``).
    """
    theta0 = np.asarray(pitch_amplitude, dtype=float)
    h0 = np.asarray(heave_amplitude, dtype=float)
    phi = np.asarray(heave_phase, dtype=float)
    return plate_loads(chord=chord, speed=speed, frequency=frequency,
                       pitch=-1j * theta0, heave=-1j * h0 * np.exp(1j * phi),
                       pivot=pivot, density=density)


def pitch_thrust_crossover(pivot=0.0, k_T_bracket=(1e-3, 50.0)):
    r"""Theodorsen reduced frequency ``k_T = omega b / U`` at which the mean
    thrust of *pure pitch* about ``pivot`` changes sign (drag below, thrust
    above).  Pure-pitch ``Ct`` is proportional to ``theta0^2``, so the
    crossover does not depend on the amplitude.  Returns NaN if ``Ct`` does
    not change sign in ``k_T_bracket``.  The flexfin ``k`` is ``k_T / pi``.
    """
    def ct(kT):
        f = kT / np.pi  # chord = speed = 1 -> f = k = k_T / pi
        return garrick(chord=1.0, speed=1.0, frequency=f, pitch_amplitude=1.0,
                       pivot=pivot, density=1.0).Ct

    grid = np.geomspace(k_T_bracket[0], k_T_bracket[1], 400)
    vals = np.asarray(ct(grid))
    idx = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    if idx.size == 0:
        return float("nan")
    i = int(idx[0])
    return float(brentq(lambda x: float(ct(x)), grid[i], grid[i + 1], xtol=1e-14))


# --------------------------------------------------------------------------
# Moore (2014): rigid plate heaving at its LE, pitching on a torsional spring
# --------------------------------------------------------------------------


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
