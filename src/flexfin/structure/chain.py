"""The hinge chain: a planar chain of rigid elements whose first element is
driven and whose others swing passively on torsional springs (the paper's
Eqs. 4-10, with the corrected K and C matrices of docs/theory.md Sec. 4).

Equations of motion (derived in docs/theory.md, "Structure")
------------------------------------------------------------
Element e has length L_e, mass m_e, static moment s_e = m_e d_e (d_e the
distance of its centre of mass from its leading joint P_e along its axis)
and moment of inertia J_e about P_e; its absolute orientation is theta_e
(counterclockwise), u_e = (cos, sin) theta_e, w_e = (-sin, cos) theta_e.
Element 0 is driven: P_0 (the leading edge) and theta_0 are prescribed.
Joint accelerations follow the chain,

    a_{P_{e+1}} = a_{P_e} + L_e (theta_e'' w_e - theta_e'^2 u_e),

and the moment balance of element e >= 1 about its joint, after the joint
forces of the elements behind it are eliminated (Newton-Euler), is

    J_e theta_e'' + s_e u_e x a_{P_e} + L_e u_e x R_{e+1}
      + k_e (theta_e - theta_{e-1}) + c_e (theta_e' - theta_{e-1}')
      - k_{e+1} (theta_{e+1} - theta_e) - c_{e+1} (theta_{e+1}' - theta_e')
      = Q_e,                                                       (4')

with R_j = sum_{i >= j} m_i a_{G_i} the inertial force of the tail from
element j on, a_{G_i} = a_{P_i} + d_i (theta_i'' w_i - theta_i'^2 u_i), and
Q_e the generalized fluid force on theta_e: the fluid moment about P_e of
element e's panels plus L_e w_e . (fluid force on all elements behind e)
(:func:`flexfin.foil.body.generalized_forces`, by virtual work of the surface).
Linearized about a straight chain this is the paper's Eq. 4 with I the
(full, symmetric) inertia matrix, K = [[k1 + k2, -k2], [-k2, k2]] and C alike
on the absolute angles; the inertial coupling terms are the paper's N_i, N_h.

Time integration
----------------
Trapezoidal rule (Newmark average acceleration, the paper's Eqs. 6-9) with
N_s sub-steps per fluid step; at each sub-step the implicit equations are
solved for the whole chain at once by Newton steps (:mod:`flexfin.structure.chain_solve`),
until no angle changes by more than ``CHAIN_TOL``.  The paper's Gauss-Seidel
sweeps (Eq. 10) are ``solver="gauss_seidel"``: identical for one passive
element, they stall or diverge for many short, stiff, light elements.
With the fluid's added mass in the structure (a ``[beam]`` of two or more
elements) each fluid step is instead one BDF2 step of the whole chain
(:func:`_advance_backward`): the same backward difference as the pressure's
d mu/dt, L-stable where the trapezoid keeps unresolved modes undamped.

Load across the fluid step
--------------------------
The fluid load Q is known only at the fluid steps t_n.  Interpolated
linearly across the step, its impulse is the trapezoid h (Q_{n-1} + Q_n)/2.
Coupled to a pressure that takes d mu/dt by second-order backward
differences, that quadrature has a spurious root that tends to z = -1 as
the added mass m_a of an element outgrows its own mass m_s: an undamped
step-to-step (period-2) oscillation of the loads (model m_s v' = Q,
Q = -m_a BDF2(v): roots of z^4 - z^3 + (r/2) b(z) (3z^2 - 4z + 1), r = m_a/m_s,
b(z) the quadrature weights).  We shift the linear load by the constant
(Q_n - 2 Q_{n-1} + Q_{n-2})/16, i.e. the impulse h (9 Q_n + 6 Q_{n-1} + Q_{n-2})/16:
still exact for linear Q (second order), and the spurious root stays below
1/3 in modulus for every mass ratio (0.999 at r = 1000 with the trapezoid).
The same model with a spring shows the shift destabilizing the step once
the chain's vacuum frequency omega is not resolved by the fluid step
(omega dt >= pi): the shift is tapered to zero there
(:func:`load_shift_weight`); a hinge that stiff moves quasi-statically, and
the plain interpolation is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from flexfin.foil.geometry import section_area_properties
from flexfin.kernels import compile_ahead
from flexfin.structure.beam import uniform_mass_properties
from flexfin.structure.chain_solve import (
    _joint_accelerations,
    _mass_matrix,
    _tail_inertial_forces,
    chain_residual,
    integrate,
    integrate_added,
    integrate_gauss_seidel,
    integrate_gauss_seidel_added,
    step_bdf_added,
)

__all__ = ["Chain", "ChainState", "actuator_load", "advance_chain", "chain_residual",
           "consistent_accelerations", "damping_power", "initial_chain_state",
           "integrate", "integrate_gauss_seidel", "load_across_step", "load_shift_weight",
           "prev_load", "FOLD_LIMIT_DEG", "FOLD_NOTE_DEG", "largest_hinge_deflection",
           "folding_note"]


@dataclass(frozen=True)
class Chain:
    """Mass properties and springs of the chain (per unit span).

    lengths, mass, static, inertia : (n_el,) L_e [m], m_e [kg/m],
        s_e [kg], J_e [kg m] (about the element's leading joint).
    stiffness, damping : (n_el,) k_e [N m/rad], c_e [N m s/rad] of the hinge
        at the leading joint of element e; entry 0 is unused (zero).
    """

    lengths: np.ndarray
    mass: np.ndarray
    static: np.ndarray
    inertia: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    def __post_init__(self) -> None:
        # Contiguous float arrays, whatever they were cut from (a column of
        # a table): numba compiles one version of each chain kernel per
        # array layout, and a hinged foil and a beam then share one.
        for name in ("lengths", "mass", "static", "inertia", "stiffness", "damping"):
            object.__setattr__(self, name,
                               np.ascontiguousarray(getattr(self, name), dtype=float))

    @property
    def n_passive(self) -> int:
        return self.lengths.size - 1

    def mass_matrix(self, angles: np.ndarray) -> np.ndarray:
        """Inertia matrix of the passive angles at orientation ``angles``."""
        return _mass_matrix(angles, self.lengths, self.mass, self.static, self.inertia)

    def stiffness_matrix(self) -> np.ndarray:
        """K on the passive absolute angles (corrected Eq. 5, docs/theory.md Sec. 4)."""
        return _tridiagonal(self.stiffness)

    def damping_matrix(self) -> np.ndarray:
        """C on the passive absolute angles, the same form as K (used by the
        linear model, flexfin.linear)."""
        return _tridiagonal(self.damping)

    def vacuum_frequencies(self) -> np.ndarray:
        """Natural frequencies [Hz] in vacuum of the chain about a straight,
        fixed driven element: sqrt(eig(I^-1 K)) / 2 pi."""
        m = self.mass_matrix(np.zeros(self.lengths.size))
        lam = np.linalg.eigvals(np.linalg.solve(m, self.stiffness_matrix()))
        return np.sort(np.sqrt(np.real(lam))) / (2.0 * math.pi)

    @cached_property
    def highest_vacuum_omega(self) -> float:
        """Largest vacuum angular frequency [rad/s] (0 without hinges)."""
        if self.n_passive == 0:
            return 0.0
        return 2.0 * math.pi * float(np.max(self.vacuum_frequencies()))

    def energy(self, angles, rates, le_vel) -> float:
        """Kinetic energy of every element plus the springs' energy [J/m]."""
        return float(_kinetic_energy(angles, rates, le_vel, self.lengths, self.mass,
                                     self.static, self.inertia)
                     + 0.5 * np.sum(self.stiffness[1:] * np.diff(angles) ** 2))


def _tridiagonal(k: np.ndarray) -> np.ndarray:
    n = k.size - 1
    out = np.zeros((n, n))
    for p in range(n):
        e = p + 1
        out[p, p] = k[e] + (k[e + 1] if e + 1 < k.size else 0.0)
        if p + 1 < n:
            out[p, p + 1] = out[p + 1, p] = -k[e + 1]
    return out


def consistent_accelerations(th, dth, a0, ddth0, q, lengths, mass, static, inertia, stiff, damp):
    """Passive angular accelerations that satisfy Eq. (4') at one instant
    (the driven element's acceleration ``ddth0`` given).  Called once per
    run, so plain NumPy: a compiled dense solve costs seconds of JIT."""
    n = th.size
    dd = np.zeros(n)
    dd[0] = ddth0
    base = chain_residual(th, dth, dd, a0, q, lengths, mass, static, inertia, stiff, damp)
    m = _mass_matrix(th, lengths, mass, static, inertia)
    return np.linalg.solve(m, -base)


@njit(cache=True)
def _kinetic_energy(th, dth, le_vel, lengths, mass, static, inertia):
    n = th.size
    vp = le_vel.copy()
    total = 0.0
    for e in range(n):
        c, s = math.cos(th[e]), math.sin(th[e])
        # T = m v_P^2 / 2 + s v_P . (theta' w) + J theta'^2 / 2
        total += 0.5 * mass[e] * (vp[0] ** 2 + vp[1] ** 2) \
            + static[e] * dth[e] * (-vp[0] * s + vp[1] * c) + 0.5 * inertia[e] * dth[e] ** 2
        vp[0] += lengths[e] * dth[e] * -s
        vp[1] += lengths[e] * dth[e] * c
    return total


def actuator_load(chain: Chain, th, dth, ddth, a0, fluid_forces, fluid_moments):
    """Force [N/m] and torque about the LE [N m/m] the actuator applies to the
    driven element: F_a = R_0 - (total fluid force), and
    tau_a = J_0 th0'' + s_0 u_0 x a_0 + L_0 u_0 x (R_1 - F_tail) - M_0
            - k_1 (th_1 - th_0) - c_1 (th_1' - th_0'),
    with R_j the inertial forces of the tail (see module docstring)."""
    ap = _joint_accelerations(th, dth, ddth, a0, chain.lengths)
    r = _tail_inertial_forces(th, dth, ddth, ap, chain.mass, chain.static)
    tail_fluid = fluid_forces[1:].sum(axis=0)
    force = r[0] - fluid_forces.sum(axis=0)
    u = np.array([math.cos(th[0]), math.sin(th[0])])
    joint = r[1] - tail_fluid  # force element 0 exerts on the tail at hinge 1
    torque = chain.inertia[0] * ddth[0] + chain.static[0] * (u[0] * a0[1] - u[1] * a0[0]) \
        + chain.lengths[0] * (u[0] * joint[1] - u[1] * joint[0]) - fluid_moments[0]
    if th.size > 1:
        torque -= chain.stiffness[1] * (th[1] - th[0]) + chain.damping[1] * (dth[1] - dth[0])
    return force, float(torque)


def damping_power(chain: Chain, dth) -> float:
    """Power [W/m] dissipated by the hinge dampers: sum c_e (rel. rate)^2."""
    return float(np.sum(chain.damping[1:] * np.diff(dth) ** 2))


@dataclass(frozen=True)
class ChainState:
    """Orientations, rates and accelerations of every element (0: driven),
    and the generalized fluid loads on the passive elements at this instant
    and one fluid step earlier (None before the first step); with the
    added-mass partition (:func:`advance_chain`) also the reference
    acceleration of the passive elements at this instant and the rates one
    fluid step earlier."""

    th: np.ndarray
    dth: np.ndarray
    ddth: np.ndarray
    load: np.ndarray | None = None
    previous_load: np.ndarray | None = None
    reference_acc: np.ndarray | None = None
    previous_rates: np.ndarray | None = None
    previous_angles: np.ndarray | None = None


def initial_chain_state(chain: Chain, pose, q: np.ndarray,
                        added: np.ndarray | None = None) -> ChainState:
    """Straight chain moving with the driven element, accelerations from the
    equations of motion with the fluid load ``q``.

    With the added mass ``added`` = M_a (n-1, n-1) [kg m] of the passive
    angles, (I + M_a) Theta'' = Q - (the rest of Eq. 4') + M_a Theta''_rigid:
    the load of the first flow solve carries no reaction to the passive
    elements' own acceleration (the surface potential has no history yet),
    and the fluid resists every departure from the rigid motion.  Without
    it (I Theta'' = ... alone) an element much lighter than its added mass
    starts with an acceleration ~M_a / I times too large (5e5 rad/s^2 for
    an 8-hinge plate of the section's own mass, docs/coupling.md)."""
    n = chain.lengths.size
    th = np.full(n, pose.angle)
    dth = np.full(n, pose.rate)
    ddth = np.full(n, pose.accel)
    if n > 1 and added is not None:
        rigid = np.full(n, pose.accel)
        base = chain_residual(th, dth, rigid, pose.le_acc, q, chain.lengths, chain.mass,
                              chain.static, chain.inertia, chain.stiffness, chain.damping)
        # base = I Theta''_rigid + rest - Q; the unknown is the departure.
        m = chain.mass_matrix(th) + added
        ddth[1:] = rigid[1:] - np.linalg.solve(m, base)
    elif n > 1:
        ddth[1:] = consistent_accelerations(th, dth, pose.le_acc, pose.accel, q, chain.lengths,
                                            chain.mass, chain.static, chain.inertia,
                                            chain.stiffness, chain.damping)
    return ChainState(th, dth, ddth, load=np.asarray(q, dtype=float).copy())


def rigid_chain_state(chain: Chain, pose) -> ChainState:
    """The chain moving rigidly with the driven element at ``pose``: every
    element's angle, rate and acceleration the driven one's.  A foil
    without hinges is in this state at every step; its actuator's load
    (:func:`actuator_load`) needs the pose of that step, not of t = 0."""
    n = chain.lengths.size
    return ChainState(np.full(n, pose.angle), np.full(n, pose.rate), np.full(n, pose.accel),
                      load=np.zeros(n - 1))


# A sub-step's solve stops when no angle changes by more than this [rad].
CHAIN_TOL = 1e-14
# Newton: a sub-step converges in 2-3 steps; more means rounding (stagnation).
NEWTON_MAX_ITERATIONS = 20
GAUSS_SEIDEL_MAX_SWEEPS = 100
CHAIN_SOLVERS = ("newton", "gauss_seidel")


_NO_ADDED_MASS = np.zeros((0, 0))


def advance_chain(chain: Chain, prev: "ChainState", driven, q_end: np.ndarray, dt: float,
                  q_start: np.ndarray | None = None, solver: str = "newton",
                  added: np.ndarray | None = None,
                  acc_end: np.ndarray | None = None) -> ChainState:
    """Integrate the chain over one fluid step from ``prev``; ``driven`` are
    the driven element's arrays at the sub-step times (see
    :meth:`flexfin.foil.kinematics.PitchHeave.driven_arrays`).

    The fluid load across the step is ``load_across_step``: the linear
    interpolation from ``q_start`` (default: ``prev.load``, or the load
    the previous state's accelerations imply) to ``q_end``, shifted so that
    its impulse is the damped second-order quadrature of the module
    docstring.  ``solver``: ``"newton"`` (the whole chain at once,
    :func:`flexfin.structure.chain_solve.integrate`) or ``"gauss_seidel"`` (the
    paper's Eq. 10, element by element; it fails for many elements).

    ``added`` (n-1, n-1) [kg m] and ``acc_end`` (n-1,) [rad/s^2]: the
    added-mass partition (M_a on both sides, ``acc_end`` the acceleration
    the pressure sees in the iterate's rates): with the Newton solver one
    backward-difference step of ``dt`` (:func:`_advance_backward`; the
    driven arrays' rows 0 and 1 are the step's ends), with Gauss-Seidel
    the trapezoidal sub-steps, the reference acceleration linear from
    ``prev.reference_acc`` to ``acc_end``; None: the plain scheme."""
    if q_start is None:
        q_start = prev.load if prev.load is not None else prev_load(chain, prev, driven)
    if added is not None and solver == "newton":
        return _advance_backward(chain, prev, driven, q_end, dt, q_start, added, acc_end)
    q0, q1 = load_across_step(q_start, q_end, prev.previous_load,
                              load_shift_weight(chain.highest_vacuum_omega * dt))
    if solver == "newton":
        kernel, limit = integrate_added, NEWTON_MAX_ITERATIONS
    elif solver == "gauss_seidel":
        kernel, limit = integrate_gauss_seidel_added, GAUSS_SEIDEL_MAX_SWEEPS
    else:
        raise ValueError(f"unknown chain solver {solver!r}; use one of {CHAIN_SOLVERS}")
    if added is None:
        added, acc_start, acc_end = _NO_ADDED_MASS, prev.ddth[1:], prev.ddth[1:]
    else:
        acc_start = prev.reference_acc if prev.reference_acc is not None else prev.ddth[1:]
    th, dth, ddth, _ = kernel(prev.th, prev.dth, prev.ddth, driven[0], driven[1], driven[2],
                              driven[3], q0, q1, chain.lengths, chain.mass, chain.static,
                              chain.inertia, chain.stiffness, chain.damping, dt, CHAIN_TOL, limit,
                              added, acc_start, np.asarray(acc_end, dtype=float))
    return ChainState(th, dth, ddth, load=np.array(q_end, dtype=float), previous_load=q_start,
                      reference_acc=None if added.shape[0] == 0 else np.array(acc_end, dtype=float),
                      previous_rates=prev.dth[1:].copy())


def _advance_backward(chain: Chain, prev: ChainState, driven, q_end, dt: float, q_start,
                      added: np.ndarray, acc_end: np.ndarray) -> ChainState:
    """One BDF2 step of the chain with the added mass in the structure
    (BDF1 where ``prev`` has no earlier step: the run's first step), by
    :func:`flexfin.structure.chain_solve.step_bdf_added`.

    Why not the trapezoid: at the coupled fixed point the added-mass force
    M_a (Theta'' - A) leaves the true fluid reaction -M_t A on the
    pressure's BDF2 acceleration A, while (I + M_a) acts on the trapezoid's
    acceleration.  The trapezoid keeps every mode the fluid step does not
    resolve at |z| = 1, and the mismatch M_t - M_a (the O(1) velocity
    terms, the pose's change in the step) then decides their fate: for one
    element, omega dt = 2, |z| = 1.0025 per step where M_a overestimates
    M_t by 1 % of I + M_a, 1.03 at 10 % (docs/coupling.md).  The
    light tail elements of a graded plate (omega dt ~ 2-20 wet) grew that
    way into a step-to-step flapping of the trailing edge until a shed
    vortex landed on its panels (surface speed > 1000 U).  With the same
    backward difference in the structure as in the pressure, the fixed
    point is the monolithic BDF2 step of mass I + M_t, L-stable whatever
    M_a's error."""
    n = prev.th.size
    second = prev.previous_rates is not None and prev.previous_angles is not None
    if second:
        th_before = np.concatenate([[0.0], prev.previous_angles])
        dth_before = np.concatenate([[0.0], prev.previous_rates])
    else:
        th_before = dth_before = np.zeros(n)
    th, dth, ddth, _ = step_bdf_added(prev.th, prev.dth, prev.ddth, th_before, dth_before,
                                      driven[0], driven[1], driven[2], driven[3],
                                      np.asarray(q_end, dtype=float), chain.lengths, chain.mass,
                                      chain.static, chain.inertia, chain.stiffness,
                                      chain.damping, dt, CHAIN_TOL, NEWTON_MAX_ITERATIONS,
                                      added, np.asarray(acc_end, dtype=float), second)
    return ChainState(th, dth, ddth, load=np.array(q_end, dtype=float), previous_load=q_start,
                      reference_acc=np.array(acc_end, dtype=float),
                      previous_rates=prev.dth[1:].copy(), previous_angles=prev.th[1:].copy())


def _compile_plain_step() -> None:
    """One plain-scheme step of a two-element chain at rest: compiles the
    version of :func:`integrate_added` a hinged run's steps call (a fill-in
    of ``kernels.compile_ahead``, made while a cold run waits for the
    second core)."""
    chain = Chain(lengths=np.full(2, 0.05), mass=np.ones(2), static=np.full(2, 0.01),
                  inertia=np.full(2, 1e-3), stiffness=np.array([0.0, 1.0]), damping=np.zeros(2))
    rest = ChainState(np.zeros(2), np.zeros(2), np.zeros(2), load=np.zeros(1))
    still = np.zeros(3)
    advance_chain(chain, rest, (still, still, still, np.zeros((3, 2))), np.zeros(1), 0.01)


compile_ahead.register_fill_in("chain_step", integrate_added, _compile_plain_step)


def load_across_step(q_start, q_end, q_before=None, weight: float = 1.0):
    """End values of the (linear) fluid load the structure sees across one
    fluid step from t_{n-1} to t_n, given Q_{n-1} = ``q_start``, Q_n =
    ``q_end`` and Q_{n-2} = ``q_before`` (None: plain linear interpolation).

    Both ends are shifted by beta (Q_n - 2 Q_{n-1} + Q_{n-2}), beta =
    ``weight`` / 16, so that the impulse over the step is
    h (9 Q_n + 6 Q_{n-1} + Q_{n-2}) / 16 at full weight: second order like
    the trapezoid h (Q_n + Q_{n-1}) / 2, but without its undamped
    step-to-step mode when the element is light against its added mass (see
    the module docstring, "Load across the fluid step").  The shift is
    O(h^2) and sums to zero over a periodic cycle."""
    if q_before is None or weight <= 0.0:
        return q_start, q_end
    shift = weight * (q_end - 2.0 * q_start + q_before) / 16.0
    return q_start + shift, q_end + shift


def load_shift_weight(omega_dt: float) -> float:
    """Weight of the load shift for a chain whose highest vacuum frequency
    times the fluid step is ``omega_dt``: 1 - (omega_dt / pi)^2, zero from
    omega_dt = pi on.  Inside a step the structure is integrated under a
    prescribed load; once its vacuum oscillation is no longer resolved by
    the fluid step (two steps per period or fewer) a shifted load drives it
    unstably (single-element model), while the plain interpolation stays
    neutral."""
    return max(0.0, 1.0 - (omega_dt / math.pi) ** 2)


def prev_load(chain: Chain, state: "ChainState", driven) -> np.ndarray:
    """The generalized fluid load that the state's accelerations imply
    (Eq. 4' solved for Q): the load at the start of the step."""
    zero = np.zeros(state.th.size - 1)
    return chain_residual(state.th, state.dth, state.ddth, driven[3][0], zero, chain.lengths,
                          chain.mass, chain.static, chain.inertia, chain.stiffness, chain.damping)


# A hinge bent further than this [deg] stops the run: the plate has folded
# over (no fin bends so; the attached-flow panel model means nothing there).
FOLD_LIMIT_DEG = 90.0
# A run that stops with a hinge bent beyond this [deg] says that the plate
# was folding (a soft tip's large-deflection divergence; docs/theory.md
# Sec. 5: power-3 plate, S = 20, the last hinges at 55 and 71 deg when the
# coupling stopped, the same with half the time step; with twice the panels
# it went on to 154 deg).
FOLD_NOTE_DEG = 45.0


def largest_hinge_deflection(th: np.ndarray) -> tuple[int, float]:
    """(hinge number from 1, |relative angle| in degrees) of the most bent
    hinge of the orientations ``th`` (all elements, 0 driven); (0, 0.0)
    without hinges."""
    if th.size < 2:
        return 0, 0.0
    rel = np.abs(np.diff(th))
    i = int(np.argmax(rel))
    return i + 1, math.degrees(float(rel[i]))


def folding_note(th: np.ndarray) -> str:
    """'' or, where a hinge is bent beyond FOLD_NOTE_DEG, the clause that
    names it for a run's error message: the plate folds over, a physical
    divergence of its softest part, not a numerical failure."""
    hinge, deg = largest_hinge_deflection(th)
    if deg <= FOLD_NOTE_DEG:
        return ""
    return (f"; hinge {hinge} was bent by {deg:.0f} deg: the plate is folding over "
            f"(a structural divergence of its softest part, not a numerical failure: "
            f"stiffen it or reduce the motion)")


def make_chain(case, geometry) -> Chain:
    """Mass properties of every element (section area between hinges times
    the structure density, or a [beam]'s uniform mass per unit length) and
    the hinge springs of the case."""
    n_el = geometry.n_elements
    stiffness = np.zeros(n_el)
    damping = np.zeros(n_el)
    stiffness[1:] = case.hinge_stiffnesses
    damping[1:] = [h.damping for h in case.hinges]
    lengths = np.diff(geometry.breakpoints) * geometry.chord
    if case.beam is not None and case.beam.mass_ratio is not None:
        per_length = case.beam.mass_ratio * case.fluid.density * case.foil.chord
        mass, static, inertia = uniform_mass_properties(lengths, per_length)
    else:
        props = np.array(section_area_properties(geometry)) * case.foil.density
        mass, static, inertia = props[:, 0], props[:, 1], props[:, 2]
    return Chain(lengths=lengths, mass=mass, static=static, inertia=inertia,
                 stiffness=stiffness, damping=damping)
