"""The coupling schemes reach the same coupled solution; iterations differ."""

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.coupling.schemes import Coupler
from flexfin.errors import ConvergenceError
from flexfin.simulation.loop import simulate


def one_hinge(coupling, relaxation=1e-2, max_iterations=200):
    case = case_from_dict({
        "foil": {"panels": 80},
        "hinge": [{"position": 0.4, "pi_k": 0.3}],
        "solver": {"steps_per_cycle": 60, "max_cycles": 2, "min_cycles": 2,
                   "coupling": coupling, "relaxation": relaxation,
                   "fsi_max_iterations": max_iterations}})
    return simulate(case, progress=False)


def test_schemes_agree_and_quasi_newton_is_fastest():
    aitken = one_hinge("aitken")
    iqn = one_hinge("iqn")
    # The coupled map's Jacobian has the eigenvalues ~ -25 (added mass) and 0
    # (the structure's answer depends on x only through the one fluid load):
    # constant relaxation contracts them by |1 - 26 omega| and 1 - omega.
    # The gain reaches -32 in the first steps (median -25), so omega = 0.04,
    # and the slow 1 - omega needs a few hundred iterations per step.
    fixed = one_hinge("fixed_point", relaxation=0.04, max_iterations=1000)
    for other in (iqn, fixed):
        for key in ("Ct", "Cp", "A_star"):
            assert other.metrics[key] == pytest.approx(aitken.metrics[key], rel=1e-5)
        assert np.allclose(other.dataset.hinge_deflection, aitken.dataset.hinge_deflection,
                           atol=1e-6)
    it = {name: r.info["fsi_iterations_mean"] for name, r in
          (("aitken", aitken), ("iqn", iqn), ("fixed", fixed))}
    assert it["iqn"] < it["aitken"] < it["fixed"]


def test_linear_model_problem():
    """x = G(x) with a strongly 'added-mass' linear map (eigenvalues -10):
    plain iteration diverges, relaxed schemes converge to the fixed point."""
    a = np.array([[-10.0, 1.0], [0.5, -8.0]])
    b = np.array([1.0, 2.0])
    exact = np.linalg.solve(np.eye(2) - a, b)

    def evaluate(x):
        return a @ x + b - x, None

    for scheme, omega in (("aitken", 1e-2), ("iqn", 1e-2), ("fixed_point", 0.08)):
        out = Coupler(scheme=scheme, tolerance=1e-10, relaxation=omega).solve(
            evaluate, np.zeros(2), step=0, time=0.0)
        assert np.allclose(out.x, exact, atol=1e-9)
    with pytest.raises(ConvergenceError) as err:
        Coupler(scheme="fixed_point", relaxation=1.0, max_iterations=30).solve(
            evaluate, np.zeros(2), step=7, time=0.5)
    assert err.value.step == 7 and err.value.iterations == 30


def test_iqn_hands_a_stuck_step_to_aitken(monkeypatch):
    """An IQN step that has not converged within IQN_PATIENCE evaluations is
    redone by the paper's Aitken scheme from the same start, and counted."""
    from flexfin.coupling import schemes as coupling

    a = np.array([[-10.0, 1.0], [0.5, -8.0]])
    b = np.array([1.0, 2.0])
    exact = np.linalg.solve(np.eye(2) - a, b)
    monkeypatch.setattr(coupling, "IQN_PATIENCE", 2)
    coupler = Coupler(scheme="iqn", tolerance=1e-10, relaxation=1e-2)
    out = coupler.solve(lambda x: (a @ x + b - x, None), np.zeros(2), step=3, time=0.1)
    assert np.allclose(out.x, exact, atol=1e-9)
    assert coupler.fallback_steps == 1 and out.iterations > 2
