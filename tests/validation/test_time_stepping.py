"""The coupled time step: no spurious step-to-step mode in the loads, and
the paper's Aitken coupling converging where the added mass is largest."""

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate
from flexfin.structure.chain import load_across_step, load_shift_weight

TWO_HINGES = {"hinge": [{"position": 0.2, "pi_k": 0.35}, {"position": 0.7, "pi_k": 0.35}],
              "foil": {"panels": 150}}


def two_hinges(coupling, cycles):
    case = case_from_dict({**TWO_HINGES, "solver": {
        "steps_per_cycle": 150, "max_cycles": cycles, "min_cycles": cycles, "coupling": coupling}})
    return simulate(case, progress=False)


def step_to_step_wiggle(y, steps):
    """Largest period-2 content of the last ``steps`` samples, relative to
    their range: the second difference less its 5-point running mean."""
    y = np.asarray(y)[-steps:]
    d2 = y[2:] - 2 * y[1:-1] + y[:-2]
    alternating = np.abs(d2 - np.convolve(d2, np.ones(5) / 5, mode="same"))[3:-3]
    return alternating.max() / (y.max() - y.min())


def test_two_hinges_have_no_step_to_step_load_oscillation():
    """The tail element (x/c 0.7..1) carries ~10x its mass in added mass.
    With the load interpolated linearly across a step its thrust alternated
    from step to step by 1.3x its range at 150 steps per cycle; the damped
    quadrature (flexfin.structure.chain.load_across_step) leaves 8e-5."""
    r = two_hinges("iqn", 3)
    assert step_to_step_wiggle(r.dataset.thrust.values, 150) < 1e-3
    assert step_to_step_wiggle(r.dataset.power.values, 150) < 1e-3


def test_aitken_converges_on_two_hinges_and_agrees_with_iqn():
    """The paper's scheme used to stall (residual stuck at 5e-7) within the
    first cycle of this case; it must now converge, to IQN's answer."""
    aitken = two_hinges("aitken", 1)
    iqn = two_hinges("iqn", 1)
    assert np.allclose(aitken.dataset.hinge_deflection, iqn.dataset.hinge_deflection, atol=1e-6)
    assert aitken.metrics["Ct"] == pytest.approx(iqn.metrics["Ct"], rel=1e-4)
    assert iqn.info["fsi_iterations_mean"] < aitken.info["fsi_iterations_mean"]


def test_load_quadrature_is_second_order_and_damped():
    h = 1e-3
    q = lambda t: 2.0 + 3.0 * t  # noqa: E731  linear load: reproduced exactly
    q0, q1 = load_across_step(np.array([q(-h)]), np.array([q(0.0)]), np.array([q(-2 * h)]))
    assert q0[0] == pytest.approx(q(-h), abs=1e-12) and q1[0] == pytest.approx(q(0.0), abs=1e-12)
    # The impulse of the shifted linear load is h (9 Q_n + 6 Q_{n-1} + Q_{n-2}) / 16.
    qn, qm, qmm = 1.0, -1.0, 1.0  # a step-to-step alternation
    a, b = load_across_step(np.array([qm]), np.array([qn]), np.array([qmm]))
    assert 0.5 * (a[0] + b[0]) == pytest.approx((9 * qn + 6 * qm + qmm) / 16)
    # Model m_s v' = Q, Q = -m_a BDF2(v), m_a = 1000 m_s: the spurious root of
    # the characteristic polynomial, |z| -> 1 with the trapezoid, stays <= 1/3.
    def spurious_root(weights):
        p = np.polyadd([1, -1, 0, 0, 0], 0.5 * 1000.0 * np.polymul(weights, [3, -4, 1]))
        return max(abs(z) for z in sorted(np.roots(p), key=lambda z: abs(z - 1))[1:])

    assert spurious_root((0.5, 0.5, 0.0)) > 0.99
    assert spurious_root((9 / 16, 6 / 16, 1 / 16)) <= 1 / 3 + 1e-6


def test_load_shift_is_tapered_off_beyond_the_step_nyquist_limit():
    assert load_shift_weight(0.0) == 1.0
    assert 0.0 < load_shift_weight(2.0) < 1.0
    assert load_shift_weight(np.pi) == 0.0 and load_shift_weight(10.0) == 0.0
    q0, q1 = load_across_step(np.array([1.0]), np.array([2.0]), np.array([5.0]), weight=0.0)
    assert (q0[0], q1[0]) == (1.0, 2.0)
