"""One body of a run, what stays fixed while it moves: its panels
(:class:`flexfin.foil.geometry.FoilGeometry`) and their layout on the
elements, its driven leading-edge motion, and its hinge chain; and what
the time loop asks of one body: its placement at t, its predicted state at
the next step, its reference accelerations, the power its actuator puts in.

The loop (:class:`flexfin.simulation.loop.Simulation`) holds its bodies as
a tuple of :class:`BodyModel`; today a run holds one (docs/architecture.md:
where several bodies go).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexfin.fluid.discretization import panel_count
from flexfin.foil.body import BodyLayout, BodyState, body_state, make_layout
from flexfin.foil.geometry import FoilGeometry, build_foil
from flexfin.foil.kinematics import PitchHeave, Pose, motion_of
from flexfin.structure.chain import Chain, ChainState, actuator_load, damping_power, make_chain


@dataclass(frozen=True)
class BodyModel:
    """One body's fixed parts.

    geometry : its panels at rest, in the body frame [m].
    layout : which element carries each panel node (:func:`make_layout`).
    motion : the driven element's prescribed motion.
    chain : the hinge chain (zero hinges for a rigid foil).
    partitioned : the structure carries the fluid's added mass
        (a [beam] of two or more passive elements; docs/coupling.md).
    """

    geometry: FoilGeometry
    layout: BodyLayout
    motion: PitchHeave
    chain: Chain
    partitioned: bool

    @classmethod
    def of_case(cls, case) -> BodyModel:
        """The case's body: its section and hinges at the panel count that
        :func:`flexfin.fluid.discretization.panel_count` gives."""
        foil = case.foil
        hinges = tuple(h.position for h in case.hinges)
        geometry = build_foil(foil.chord, foil.section, foil.thickness, panel_count(case), hinges)
        chain = make_chain(case, geometry)
        # A [beam]'s chain of two or more elements carries the fluid's added
        # mass in the structure (docs/coupling.md); [[hinge]] cases, and
        # a beam of one hinge (the hinged foil it stands for, bit for bit),
        # keep the paper's scheme, where it converges in 2-3 evaluations and
        # its results are settled (measured with the partition: one- and
        # two-hinge examples within 0.2 %, but the Pi_k = 0.01 hinge's Ct
        # drifting by +0.4 % per two cycles where the plain scheme holds it
        # within 0.3 % of the rigid foil's).
        return cls(geometry=geometry,
                   layout=make_layout(geometry, case.solver.collocation_shift),
                   motion=motion_of(case), chain=chain,
                   partitioned=case.beam is not None and chain.n_passive >= 2)

    @property
    def n_passive(self) -> int:
        """Passive (hinged) elements: the coupled unknowns are 2 per element."""
        return self.chain.n_passive

    def at(self, t: float, passive=None, pose: Pose | None = None) -> tuple[BodyState, Pose]:
        """The body at time t [s]; ``passive`` = (angles [rad], rates
        [rad/s]) of elements 1.. or None for a chain moving rigidly with the
        driven element; ``pose``: the driven element's pose at t, if known."""
        pose = self.motion.pose(t) if pose is None else pose
        n_el = self.geometry.n_elements
        if passive is None:
            angles, rates = np.full(n_el, pose.angle), np.full(n_el, pose.rate)
        else:
            angles = np.concatenate([[pose.angle], passive[0]])
            rates = np.concatenate([[pose.rate], passive[1]])
        return body_state(self.layout, pose.le, pose.le_vel, angles, rates), pose

    def predict(self, prev: ChainState, dt: float) -> np.ndarray:
        """First guess of x = [Theta, dt Theta'] at the step's end: Taylor
        from the last converged state (error O(dt^3)).

        A guess corrected by the previous step's miss converges in fewer
        iterations (2.2 against 2.8 per step, one hinge), but then every
        step stops just under the tolerance with a residual of one sign,
        and a stiff hinge (Pi_k = 0.01) accumulates that bias: its thrust
        drifted by 1 % over ten cycles.  Not worth it."""
        return np.concatenate([prev.th[1:] + dt * prev.dth[1:] + 0.5 * dt * dt * prev.ddth[1:],
                               dt * (prev.dth[1:] + dt * prev.ddth[1:])])

    @staticmethod
    def reference_acceleration(n: int, rates: np.ndarray, prev: ChainState,
                               dt: float) -> np.ndarray:
        """A(x): the passive accelerations at step n as the fluid's pressure
        sees them, the same backward difference of the rates as d mu/dt
        (first order at step 1, then BDF2) [rad/s^2]."""
        if n == 1 or prev.previous_rates is None:
            return (rates - prev.dth[1:]) / dt
        return (3.0 * rates - 4.0 * prev.dth[1:] + prev.previous_rates) / (2.0 * dt)

    def actuator_power(self, state: ChainState, pose: Pose, el_forces: np.ndarray,
                       el_moments: np.ndarray) -> float:
        """P_actuator = F_act . V_LE + tau_act Omega [W per unit span]: the
        driven element's load (:func:`actuator_load`) against its motion."""
        f_act, tau_act = actuator_load(self.chain, state.th, state.dth, state.ddth,
                                       pose.le_acc, el_forces, el_moments)
        return float(f_act @ pose.le_vel + tau_act * pose.rate)

    def damping_power(self, state: ChainState) -> float:
        """Power the hinges' dampers take [W per unit span]."""
        return damping_power(self.chain, state.dth)
