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

Modules: ``theodorsen`` (Theodorsen's loads, Garrick's thrust and power),
``moore`` (the plate on a torsional spring at its leading edge), ``plate``
(a flexible Euler-Bernoulli plate clamped at its driven leading edge, with
thin-aerofoil loads for any deformation: docs/theory.md Sec. 9).

References
----------
* T. Theodorsen, "General theory of aerodynamic instability and the mechanism
  of flutter", NACA Report 496 (1935).
* I. E. Garrick, "Propulsion of a flapping and oscillating airfoil", NACA
  Report 567 (1936).
* M. N. J. Moore, "Analytical results on the role of flexibility in flapping
  propulsion", J. Fluid Mech. 757, 599-612 (2014).
"""

from flexfin.theory.moore import (
                    SpringPlateResponse,
                    dimensional_stiffness_to_moore,
                    mass_to_moore_mass_ratio,
                    moore_mass_ratio_to_mass,
                    moore_spring,
                    moore_stiffness_to_dimensional,
                    natural_frequency_in_fluid,
)
from flexfin.theory.plate import FlexiblePlate, flexible_plate, plate_from_case, plate_metrics
from flexfin.theory.theodorsen import (
                    SmallAmplitudeLoads,
                    garrick,
                    pitch_thrust_crossover,
                    plate_loads,
                    reduced_frequency,
                    theodorsen,
                    theodorsen_reduced_frequency,
)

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
    "FlexiblePlate",
    "flexible_plate",
    "plate_from_case",
    "plate_metrics",
]
