"""The hinge chain in vacuum: natural frequencies, energy, damping, and the
mass properties it is built from."""

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.foil.geometry import build_foil, section_area_properties
from flexfin.structure.chain import ChainState, advance_chain, make_chain

# Compiles chain-solve and dense-solve kernels that `flexfin warmup` leaves
# out. All such tests run in one xdist worker (--dist loadgroup): each
# kernel then compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-chain")


def chain_for(hinges, stiffness, damping=0.0, panels=100):
    case = case_from_dict({"foil": {"panels": panels},
                           "hinge": [{"position": p, "stiffness": k, "damping": damping}
                                     for p, k in zip(hinges, stiffness)]})
    geometry = build_foil(0.1, "teardrop", 0.1, panels, tuple(hinges))
    return make_chain(case, geometry)


def free_motion(chain, theta_passive, periods=10.0, steps_per_period=200, substeps=10):
    """Integrate the chain with the driven element held still and no fluid."""
    f = chain.vacuum_frequencies()[0]
    dt = 1.0 / (f * steps_per_period)
    n_el = chain.lengths.size
    state = ChainState(np.concatenate([[0.0], theta_passive]), np.zeros(n_el), np.zeros(n_el))
    zero_q = np.zeros(n_el - 1)
    # The initial accelerations must satisfy the equations of motion.
    from flexfin.structure.chain import consistent_accelerations
    dd = consistent_accelerations(state.th, state.dth, np.zeros(2), 0.0, zero_q, chain.lengths,
                                  chain.mass, chain.static, chain.inertia, chain.stiffness, chain.damping)
    state = ChainState(state.th, state.dth, np.concatenate([[0.0], dd]))
    driven = (np.zeros(substeps + 1), np.zeros(substeps + 1), np.zeros(substeps + 1),
              np.zeros((substeps + 1, 2)))
    times, states = [0.0], [state]
    for n in range(int(periods * steps_per_period)):
        state = advance_chain(chain, state, driven, zero_q, dt, q_start=zero_q)
        times.append((n + 1) * dt)
        states.append(state)
    return np.array(times), states


def measured_frequency(t, y):
    """Frequency from upward zero crossings, linearly interpolated."""
    s = np.sign(y)
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return (tc.size - 1) / (tc[-1] - tc[0])


def test_mass_properties_of_teardrop_match_closed_form():
    geometry = build_foil(0.1, "teardrop", 0.1, 200)
    area, first, _ = section_area_properties(geometry)[0]
    r = 0.005
    expected = 0.5 * math.pi * r**2 + r * (0.1 - r)
    assert area == pytest.approx(expected, rel=1e-4)
    assert first / area == pytest.approx(  # centroid of half disc + triangle
        (0.5 * math.pi * r**2 * (r - 4 * r / (3 * math.pi)) + r * (0.1 - r) * (r + (0.1 - r) / 3))
        / expected, rel=1e-4)


def test_stiffness_matrix_is_the_corrected_symmetric_form():
    chain = chain_for([0.2, 0.7], [3.0, 2.0])
    assert np.allclose(chain.stiffness_matrix(), [[5.0, -2.0], [-2.0, 2.0]])
    m = chain.mass_matrix(np.zeros(3))
    assert np.allclose(m, m.T, rtol=1e-12)


@pytest.mark.parametrize("hinges,stiffness", [([0.4], [0.05]), ([0.0], [0.2])])
def test_one_hinge_vacuum_frequency(hinges, stiffness):
    chain = chain_for(hinges, stiffness)
    f_theory = chain.vacuum_frequencies()[0]
    # one passive element about its joint: f = sqrt(k / J) / 2 pi
    assert f_theory == pytest.approx(math.sqrt(stiffness[0] / chain.inertia[1]) / (2 * math.pi), rel=1e-12)
    t, states = free_motion(chain, np.array([0.01]))
    f_sim = measured_frequency(t, np.array([s.th[1] for s in states]))
    assert f_sim == pytest.approx(f_theory, rel=1e-3)


@pytest.mark.parametrize("mode", [0, 1])
def test_two_hinge_vacuum_frequencies(mode):
    chain = chain_for([0.2, 0.7], [0.2, 0.02])
    m = chain.mass_matrix(np.zeros(3))
    lam, vec = np.linalg.eig(np.linalg.solve(m, chain.stiffness_matrix()))
    order = np.argsort(lam.real)
    f_theory = math.sqrt(lam.real[order[mode]]) / (2 * math.pi)
    shape = vec[:, order[mode]].real
    shape = 0.01 * shape / np.max(np.abs(shape))
    t, states = free_motion(chain, shape, periods=10.0 * f_theory / chain.vacuum_frequencies()[0])
    f_sim = measured_frequency(t, np.array([s.th[2] for s in states]))
    assert f_sim == pytest.approx(f_theory, rel=1e-3)


def test_energy_is_conserved_without_damping():
    chain = chain_for([0.2, 0.7], [0.2, 0.02])
    t, states = free_motion(chain, np.array([0.01, -0.005]))
    energy = np.array([chain.energy(s.th, s.dth, np.zeros(2)) for s in states])
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-6


def test_damped_decay_rate_matches_theory():
    k, c = 0.05, 2e-4
    chain = chain_for([0.4], [k], damping=c)
    j = chain.inertia[1]
    t, states = free_motion(chain, np.array([0.01]), periods=6.0)
    y = np.array([s.th[1] for s in states])
    # the envelope decays as exp(-c t / (2 J)); compare successive maxima
    peaks = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    rate = -np.polyfit(t[peaks], np.log(y[peaks]), 1)[0]
    assert rate == pytest.approx(c / (2 * j), rel=5e-3)


def test_generalized_forces_do_the_panel_forces_virtual_work():
    """sum_e Q_e theta_e' + F . V_LE equals the power of the panel forces on
    the surface, for a bent two-hinge body (blended hinge zones included),
    and a force on the tail element's chord gives Q = its moment about the hinge."""
    from flexfin.foil.body import body_state, generalized_forces, make_layout
    from flexfin.foil.geometry import build_foil

    rng = np.random.default_rng(3)
    g = build_foil(0.1, "teardrop", 0.1, 120, (0.3, 0.7))
    layout = make_layout(g, 0.01)
    angles, rates = np.array([0.1, 0.5, -0.4]), rng.normal(size=3)
    le, le_vel = np.array([0.01, -0.02]), rng.normal(size=2)
    body = body_state(layout, le, le_vel, angles, rates)
    force = rng.normal(size=(g.n_panels, 2))
    q, forces, moments = generalized_forces(body, layout, force)
    power = np.sum(force * body.panel_vel)
    tail_force = forces[1:].sum(axis=0)
    q0 = moments[0] + layout.element_lengths[0] * (np.cos(angles[0]) * tail_force[1]
                                                    - np.sin(angles[0]) * tail_force[0])
    q_all = np.concatenate([[q0], q])
    assert q_all @ rates + forces.sum(axis=0) @ le_vel == pytest.approx(power, rel=1e-12)
    assert np.allclose(forces.sum(axis=0), force.sum(axis=0))

    straight = body_state(layout, np.zeros(2), np.zeros(2), np.zeros(3), np.zeros(3))
    tail = (g.panel_element == 2) & (np.abs(g.xi_nodes[:-1] - 0.7) > 0.05) \
        & (np.abs(g.xi_nodes[1:] - 0.7) > 0.05)
    load = np.zeros((g.n_panels, 2))
    load[tail, 1] = 1.0  # upward unit forces on the tail, away from the blend zone
    q, _, _ = generalized_forces(straight, layout, load)
    arm = straight.mid[tail, 0] - 0.07
    assert q[1] == pytest.approx(arm.sum(), rel=1e-12)


def beam_chain(hinges, mass_ratio=1.0, spacing="cosine"):
    """A uniform plate (S = 60) clamped at the LE, cut into ``hinges`` elements."""
    from flexfin.simulation.loop import Simulation

    beam = {"S": 60.0, "hinges": hinges, "spacing": spacing}
    if mass_ratio is not None:
        beam["mass_ratio"] = mass_ratio
    return Simulation(case_from_dict({"beam": beam})).body.chain


def one_step(chain, solver_kernel, limit, state, dt=1e-3, substeps=100, seed=0):
    from flexfin.structure.chain import CHAIN_TOL

    n = chain.lengths.size
    q = 1e-3 * np.random.default_rng(seed).normal(size=n - 1) * chain.lengths[1:]
    driven = (np.zeros(substeps + 1), np.zeros(substeps + 1), np.zeros(substeps + 1),
              np.zeros((substeps + 1, 2)))
    return solver_kernel(*state, *driven, q, q, chain.lengths, chain.mass, chain.static,
                         chain.inertia, chain.stiffness, chain.damping, dt, CHAIN_TOL, limit)


def smooth_state(chain):
    """A bent chain (a smooth curve, slope 0.05 at the tip) moving in its shape."""
    x = np.concatenate([[0.0], np.cumsum(chain.lengths[:-1])]) / chain.lengths.sum()
    th = 0.05 * x**2
    return th, 3.0 * th, np.zeros_like(th)


def test_newton_sub_step_is_gauss_seidel_for_one_element_and_agrees_for_two():
    from flexfin.structure.chain_solve import integrate, integrate_gauss_seidel

    one = chain_for([0.4], [0.05])
    state = (np.array([0.0, 0.02]), np.array([0.0, 0.3]), np.zeros(2))
    a, b = one_step(one, integrate, 20, state), one_step(one, integrate_gauss_seidel, 100, state)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[3] == b[3]
    two = chain_for([0.2, 0.7], [0.2, 0.02])
    state = (np.array([0.0, 0.02, -0.01]), np.array([0.0, 0.3, 0.1]), np.zeros(3))
    a, b = one_step(two, integrate, 20, state), one_step(two, integrate_gauss_seidel, 100, state)
    assert b[3] < 100 and a[3] <= 3
    # Gauss-Seidel stops at sweeps changing the angles by < 1e-14 rad: an
    # error of that order per sub-step (the accelerations (2/h)^2 times it).
    assert np.allclose(a[0], b[0], rtol=0, atol=1e-10)


@pytest.mark.parametrize("hinges,mass_ratio", [(8, 1.0), (32, 1.0), (16, None)])
def test_newton_sub_steps_of_many_stiff_light_elements(hinges, mass_ratio):
    """Where Gauss-Seidel sweeps stall or diverge (omega dt_s >> 1), the
    whole-chain Newton solve converges in a few steps and satisfies Eq. (4')."""
    from flexfin.structure.chain_solve import chain_residual, integrate, integrate_gauss_seidel

    chain = beam_chain(hinges, mass_ratio)
    dt = 1.0 / (2.87 * 150)
    assert chain.highest_vacuum_omega * dt / 100 > 0.2  # unresolved by the sub-steps
    state = smooth_state(chain)
    th, dth, ddth, count = one_step(chain, integrate, 20, state, dt=dt)
    assert count <= 8
    r = chain_residual(th, dth, ddth, np.zeros(2), np.zeros(hinges), chain.lengths, chain.mass,
                       chain.static, chain.inertia, chain.stiffness, chain.damping)
    q_scale = np.max(np.abs(chain.stiffness)) * 0.05
    assert np.all(np.isfinite(th)) and np.max(np.abs(r)) < 1e-3 * q_scale + 1e-3
    gs = one_step(chain, integrate_gauss_seidel, 100, state, dt=dt)
    assert gs[3] == 100  # the paper's sweeps do not converge here


def test_energy_of_a_32_element_chain_is_conserved_by_the_newton_sub_steps():
    chain = beam_chain(32)
    # small amplitude: the trapezoid conserves the linearized energy exactly
    t, states = free_motion(chain, smooth_state(chain)[0][1:] * 0.002, periods=3.0)
    energy = np.array([chain.energy(s.th, s.dth, np.zeros(2)) for s in states])
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-6


def backward_motion(chain, theta_passive, steps, dt, added=None):
    """Free motion of the chain (driven element still, no fluid) stepped by
    advance_chain's added-mass branch (BDF2, BDF1 first) with an added mass
    of zero, or the plain trapezoid (``added`` None: 1 sub-step)."""
    n_el = chain.lengths.size
    state = ChainState(np.concatenate([[0.0], theta_passive]), np.zeros(n_el), np.zeros(n_el))
    from flexfin.structure.chain import consistent_accelerations
    zero_q = np.zeros(n_el - 1)
    dd = consistent_accelerations(state.th, state.dth, np.zeros(2), 0.0, zero_q, chain.lengths,
                                  chain.mass, chain.static, chain.inertia, chain.stiffness,
                                  chain.damping)
    state = ChainState(state.th, state.dth, np.concatenate([[0.0], dd]))
    driven = (np.zeros(2), np.zeros(2), np.zeros(2), np.zeros((2, 2)))
    angles = [state.th[1:].copy()]
    for _ in range(steps):
        if added is None:
            state = advance_chain(chain, state, driven, zero_q, dt, q_start=zero_q)
        else:
            state = advance_chain(chain, state, driven, zero_q, dt, q_start=zero_q, added=added,
                                  acc_end=np.zeros(n_el - 1))
        angles.append(state.th[1:].copy())
    return np.array(angles)


def test_backward_step_is_second_order_and_damps_what_the_step_does_not_resolve():
    """The [beam] chain's step (BDF2 under the added mass, docs/theory.md
    Sec. 5): the one-hinge chain oscillates at its vacuum frequency with
    BDF2's phase error, f/f_0 - 1 = -(omega dt)^2 / 3 (-1.3e-3 at 100
    steps per period, a quarter of it at 200: second order), and keeps its
    amplitude to 1 % over 10 periods (damping ratio ~(omega dt)^3 / 4 =
    6e-5); at omega dt = 63 (a light tail's unresolved mode) it decays by
    more than 1e3 in 20 steps, where the trapezoid keeps it (a neutral
    step-to-step flip): the undamped mode that made graded plates flap their trailing
    edge."""
    chain = chain_for([0.4], [0.05])
    f = chain.vacuum_frequencies()[0]
    zero = np.zeros((1, 1))
    errors = []
    for per_period in (100, 200):
        dt = 1.0 / (per_period * f)
        y = backward_motion(chain, np.array([0.01]), 10 * per_period, dt, added=zero)[:, 0]
        t = dt * np.arange(y.size)
        errors.append(measured_frequency(t, y) / f - 1.0)
        assert errors[-1] == pytest.approx(-(2.0 * math.pi / per_period) ** 2 / 3.0, rel=0.1)
        assert np.max(np.abs(y[-per_period:])) == pytest.approx(0.01, rel=1e-2)
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.1)
    dt = 10.0 / f  # omega dt = 63
    bdf = backward_motion(chain, np.array([0.01]), 20, dt, added=zero)[:, 0]
    trap = backward_motion(chain, np.array([0.01]), 20, dt)[:, 0]
    assert np.max(np.abs(bdf[-4:])) < 1e-3 * 0.01
    # The trapezoid's mode: |z| = 1 at an angle 2 atan(2 / (omega dt)) short
    # of pi, so the step-to-step flip beats slowly (cos(0.0635 n)).
    assert np.max(np.abs(trap[-10:])) > 0.5 * 0.01
