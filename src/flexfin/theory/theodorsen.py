"""Theodorsen's (1935) loads on a harmonically heaving and pitching flat
plate and Garrick's (1936) mean thrust and power (conventions and
Theodorsen's sign convention: the package docstring)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import hankel2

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
