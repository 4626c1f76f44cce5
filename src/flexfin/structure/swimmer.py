"""The free swimmer's surge: the body the foil propels, its drag, and its
speed U(t) integrated with the foil's hinges in one coupled fixed point.

The frame of the run moves with the body: the foil's leading-edge motion
is prescribed relative to it and the fluid streams past at U(t) in +x, so
the body swims in -x.  Newton's law for the body (mass m per unit span,
the foil's structure not included) is

    m dU/dt = F_x - D(U),                                              (S1)

F_x the x-component of the force the actuator applies to the foil's
driven element (:func:`flexfin.structure.chain.actuator_load`; the body
feels -F_act), D the body's drag.  F_x carries everything the foil does to
the body: the fluid's thrust T (every panel's pressure, whose unsteady
part holds the fluid's added mass in surge), and the foil's own inertia,
because the chain is integrated with the inertial leading-edge
acceleration a_LE - (dU/dt, 0).  For a massless foil F_x = T; for the
whole swimmer (m + m_foil) dU/dt = T - D + m_foil x_c'', x_c the foil's
centre of mass in the moving frame.

dU/dt is the backward difference of U (first order at the first step,
then BDF2, as the fluid's d mu / dt), so (S1) at the step's end is one
equation in U_n, R(U_n) = m U'(U_n) - F_x(U_n) + D(U_n) = 0, solved with
the hinges by the coupler: the structure's answer to an iterate U_n is the
Newton update U_n - R / R', R' = (m + m_r) (dU'/dU_n) + D'(U_n), m_r the
foil's mass and the section's added mass in surge (F_x's reaction to
dU/dt), which misses only the thrust's own dT/dU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Blasius: the laminar flat plate's mean friction coefficient 1.328 / sqrt(Re_L).
BLASIUS = 1.328


@dataclass(frozen=True)
class Swimmer:
    """The body a free-swimming foil propels.

    mass : m [kg per m of span], the foil excluded.
    foil_mass : the foil's structural mass [kg/m] (the reaction m_r).
    density : fluid density rho [kg/m^3].
    drag_law : "quadratic", "laminar" or "none".
    drag_coefficient : Cd of the quadratic law (-).
    wetted_length : S_w [m] (the wetted area per unit span).
    body_length : L [m] (laminar law).
    viscosity : nu [m^2/s] (laminar law), or None.
    """

    mass: float
    foil_mass: float
    density: float
    drag_law: str
    drag_coefficient: float
    wetted_length: float
    body_length: float
    viscosity: float | None
    # The fluid's added mass in surge of the section [kg/m]
    # (flexfin.fluid.discretization.surge_added_mass): only the Newton
    # update's slope uses it (the pressure carries the true one).
    surge_added_mass: float = 0.0

    @property
    def reaction_mass(self) -> float:
        """m_r: how much F_x falls per unit dU/dt [kg/m], the foil's mass
        and the estimate of the added mass in surge."""
        return self.foil_mass + self.surge_added_mass

    @classmethod
    def of_case(cls, case, foil_mass: float, surge_added_mass: float = 0.0) -> Swimmer:
        """The case's [swim] body; ``foil_mass`` and ``surge_added_mass``
        [kg/m] as for the fields."""
        swim, fluid, chord = case.swim, case.fluid, case.foil.chord
        return cls(mass=swim.mass_ratio * fluid.density * chord**2, foil_mass=foil_mass,
                   density=fluid.density, drag_law=swim.drag,
                   drag_coefficient=swim.drag_coefficient or 0.0,
                   wetted_length=(swim.wetted_area_ratio or 0.0) * chord,
                   body_length=swim.body_length or 0.0, viscosity=fluid.viscosity,
                   surge_added_mass=surge_added_mass)

    def drag(self, speed: float) -> float:
        """D(U) [N/m], opposing the swimming direction (for U >= 0)."""
        u = abs(speed)
        if self.drag_law == "none" or u == 0.0:
            return 0.0
        if self.drag_law == "quadratic":
            return 0.5 * self.density * self.drag_coefficient * self.wetted_length * u * speed
        # Laminar: 1/2 rho U^2 S_w 1.328 / sqrt(U L / nu) = 0.664 rho S_w sqrt(nu / L) U^1.5
        scale = BLASIUS * math.sqrt(self.viscosity / self.body_length)
        return 0.5 * self.density * self.wetted_length * scale * u**1.5 * math.copysign(1.0, speed)

    def drag_slope(self, speed: float) -> float:
        """dD/dU [N s/m^2]."""
        u = abs(speed)
        if self.drag_law == "none":
            return 0.0
        if self.drag_law == "quadratic":
            return self.density * self.drag_coefficient * self.wetted_length * u
        scale = BLASIUS * math.sqrt(self.viscosity / self.body_length)
        return 0.75 * self.density * self.wetted_length * scale * math.sqrt(u)


@dataclass(frozen=True)
class SurgeState:
    """The swimming speed at one step and the one before [m/s], and its
    rate dU/dt at this step and the one before [m/s^2] (the backward
    differences the steps used)."""

    speed: float
    previous: float | None
    rate: float
    previous_rate: float = 0.0


def surge_rate(speed: float, state: SurgeState, dt: float) -> float:
    """dU/dt at a step that ends at ``speed``, from ``state`` (the step
    before): first order after the start, then BDF2 [m/s^2]."""
    if state.previous is None:
        return (speed - state.speed) / dt
    return (3.0 * speed - 4.0 * state.speed + state.previous) / (2.0 * dt)


def rate_gain(state: SurgeState, dt: float) -> float:
    """d(dU/dt)/dU_n of :func:`surge_rate` [1/s]."""
    return 1.0 / dt if state.previous is None else 1.5 / dt


def predicted_speed(state: SurgeState, dt: float) -> float:
    """The step's first guess of U_n: U + dt U' + dt^2 U'' / 2, U'' the
    difference of the last two rates (error O(dt^3); measured on a rigid
    swimmer, one evaluation per step fewer than U + dt U')."""
    return state.speed + dt * state.rate + 0.5 * dt * (state.rate - state.previous_rate)


def surge_answer(swimmer: Swimmer, speed: float, force_x: float, state: SurgeState,
                 dt: float) -> float:
    """The structure's answer to an iterate U_n: the Newton update of (S1),
    U_n - R / R' (module docstring) [m/s]."""
    residual = swimmer.mass * surge_rate(speed, state, dt) - force_x + swimmer.drag(speed)
    slope = (swimmer.mass + swimmer.reaction_mass) * rate_gain(state, dt) \
        + swimmer.drag_slope(speed)
    return speed - residual / slope
