"""The Kutta conditions of [solver]: the pressure (iterative)
condition balances the two trailing-edge pressures, the explicit one does
not; the Kutta panel can follow the trailing edge's path."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.errors import CaseError
from flexfin.fluid.kutta import (
    PRESSURE_TOLERANCE,
    KuttaError,
    solve_pressure_kutta,
    te_path_direction,
    te_pressure_jump,
)
from flexfin.simulation.loop import simulate

# The default fluid: rho = 1000 kg/m^3, U = 0.1 m/s.
Q = 0.5 * 1000.0 * 0.1 ** 2
SMALL = {"foil": {"panels": 60}, "solver": {"steps_per_cycle": 40, "max_cycles": 2,
                                            "min_cycles": 2}}


def te_jumps(solver=None, hinges=()):
    """|p_upper - p_lower| / q at the trailing edge, every step of a run."""
    jumps = []
    case = case_from_dict(SMALL | {"solver": SMALL["solver"] | (solver or {}),
                                   "hinge": list(hinges)})
    result = simulate(case, progress=False, observer=lambda step: jumps.append(
        abs(te_pressure_jump(step.solution.pressure)) / Q))
    return np.array(jumps), result


def test_the_pressure_condition_balances_the_trailing_edge_pressures():
    """Every step of a rigid pitching foil: |Delta p| <= 1e-9 of the
    explicit condition's jump with the pressure condition, where the
    explicit one leaves several q (the test can fail: a Kutta strength left
    at its explicit value would show)."""
    explicit, _ = te_jumps()
    pressure, _ = te_jumps({"kutta": "pressure"})
    assert np.sqrt(np.mean(explicit[1:] ** 2)) > 1.0
    assert np.all(pressure <= PRESSURE_TOLERANCE * np.maximum(1.0, explicit))


def test_the_pressure_condition_holds_on_a_bent_foil():
    """The coupled (hinged) foil, each coupling iteration re-solved: the
    converged step still has equal TE pressures, and the bent foil's loads
    move by a few per cent, not by their size."""
    jumps, result = te_jumps({"kutta": "pressure", "coupling": "iqn"},
                             [{"position": 0.8, "pi_k": 0.3}])
    explicit_jumps, explicit = te_jumps({"coupling": "iqn"}, [{"position": 0.8, "pi_k": 0.3}])
    # The explicit run's jump stands in for the converged iterate's own
    # (the runs differ by a few per cent): 1e-7 q against ~1-100 q.
    assert np.max(jumps) <= 1e-7
    assert np.sqrt(np.mean(explicit_jumps[1:] ** 2)) > 1.0
    assert result.metrics["Ct"] == pytest.approx(explicit.metrics["Ct"], rel=0.1)
    assert result.metrics["Ct"] != explicit.metrics["Ct"]


def test_the_fit_finds_the_root_of_a_quadratic_nearest_the_explicit_strength():
    delta, residual, evaluations = solve_pressure_kutta(
        lambda d: (d - 0.02) * (d + 5.0), scale=1.0, dynamic_pressure=1.0)
    assert delta == pytest.approx(0.02, abs=1e-10)
    assert abs(residual) <= PRESSURE_TOLERANCE
    assert evaluations < 10


def test_without_a_root_the_least_jump_is_taken():
    """Delta p = (d - 1)^2 + 1 has no root: the vertex d = 1 is returned."""
    delta, residual, _ = solve_pressure_kutta(lambda d: (d - 1.0) ** 2 + 1.0, scale=1.0,
                                              dynamic_pressure=1.0)
    assert delta == pytest.approx(1.0, abs=1e-9)
    assert residual == pytest.approx(1.0, abs=1e-12)


def test_a_jump_the_newton_steps_cannot_balance_is_refused():
    """A jump that is not the quadratic the fit assumes (linear near 0,
    flat beyond, so no zero where the fit puts it) ends in one KuttaError."""
    with pytest.raises(KuttaError, match="pressure Kutta condition"):
        solve_pressure_kutta(lambda d: d - 0.5 if abs(d) < 0.1 else 1.0,
                             scale=1.0, dynamic_pressure=1.0)


def test_te_path_direction_is_the_relative_stream():
    """A TE moving up at U leaves its path at -45 deg; at rest, along +x."""
    u = np.array([0.1, 0.0])
    np.testing.assert_allclose(te_path_direction(np.array([0.0, 0.1]), u),
                               [2 ** -0.5, -(2 ** -0.5)], rtol=1e-14)
    np.testing.assert_allclose(te_path_direction(np.zeros(2), u), [1.0, 0.0])


def test_the_path_kutta_panel_lies_along_the_te_path():
    """The Kutta panel from the TE points along unit(U - v_TE) of the same
    step, not along the bisector (for this pitching foil they differ by up
    to ~55 deg)."""
    angles = []

    def watch(step):
        if step.n == 0:
            return  # the starting panel is placed by the impulsive start
        w = step.wake
        m = w.n_nodes
        panel = w.nodes[m - 2] - w.nodes[m - 1]
        path = te_path_direction(step.body.node_vel[0], np.array([0.1, 0.0]))
        np.testing.assert_allclose(panel / np.hypot(*panel), path, atol=1e-12)
        angles.append(np.degrees(np.arccos(np.clip(path @ step.body.te_bisector, -1, 1))))

    case = case_from_dict(SMALL | {"solver": SMALL["solver"] | {"kutta_direction": "path"}})
    simulate(case, progress=False, observer=watch)
    assert max(angles) > 30.0


@pytest.mark.parametrize("key,value", [("kutta", "implicit"), ("kutta_direction", "wake")])
def test_bad_kutta_choices_are_refused_by_name(key, value):
    with pytest.raises(CaseError, match=f"solver.{key}"):
        case_from_dict({"solver": {key: value}})
