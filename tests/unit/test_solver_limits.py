"""``solver.collocation_shift`` and ``solver.kutta_fraction`` refused at load
where a run cannot work (flexfin.case.tables: COLLOCATION_SHIFT_LIMITS,
KUTTA_FRACTION_LIMITS; the measurements behind them: docs/cases.md,
"Limits"), and a value just inside each range runs to finite numbers."""

import math

import pytest

import flexfin
from flexfin.case.model import case_from_dict
from flexfin.case.tables import COLLOCATION_SHIFT_LIMITS, KUTTA_FRACTION_LIMITS
from flexfin.errors import CaseError

# The shortest run of a rigid teardrop and of one hinge that still pitches
# through a whole cycle (a fraction of a second each).
TINY = {"motion": {"pitch_amplitude_deg": 5.0},
        "foil": {"panels": 60},
        "solver": {"steps_per_cycle": 30, "max_cycles": 2, "min_cycles": 2,
                   "structural_substeps": 20}}
ONE_HINGE = [{"position": 0.4, "pi_k": 0.3}]


def tiny(hinges=(), **solver):
    data = {key: dict(table) for key, table in TINY.items()}
    data["solver"].update(solver)
    return case_from_dict({**data, "hinge": list(hinges)})


@pytest.mark.parametrize(("key", "value", "allowed"), [
    ("collocation_shift", 0.0, "(0, 0.5)"),
    ("collocation_shift", COLLOCATION_SHIFT_LIMITS[0] / 2, "[1e-06, 0.45]"),
    ("collocation_shift", 0.47, "[1e-06, 0.45]"),
    ("kutta_fraction", 1e-300, "[1e-06, 1]"),
    ("kutta_fraction", KUTTA_FRACTION_LIMITS[0] / 2, "[1e-06, 1]"),
])
def test_a_value_that_cannot_work_is_refused_naming_the_key_and_range(key, value, allowed):
    with pytest.raises(CaseError) as info:
        tiny(**{key: value})
    err = info.value
    assert err.path == f"solver.{key}" and err.value == value
    assert f"must be in {allowed}" in err.reason
    assert str(err).startswith(f"case error: solver.{key} = ") and "\n" not in str(err)


def test_the_limits_are_those_measured():
    """docs/cases.md, Limits: wrong loads at a shift <= 1e-16 (0.4999: the
    linear model's two hinges -2.7 %), NaN at a Kutta fraction <= 1e-14."""
    assert COLLOCATION_SHIFT_LIMITS == (1e-6, 0.45)
    assert KUTTA_FRACTION_LIMITS == (1e-6, 1.0)


@pytest.mark.parametrize("hinges", [(), ONE_HINGE], ids=["rigid", "one hinge"])
@pytest.mark.parametrize("shift", COLLOCATION_SHIFT_LIMITS)
def test_a_collocation_shift_on_the_edge_runs_to_the_default_numbers(hinges, shift):
    """Measured at 150 panels and steps: Ct, Cp within 0.3 % of the default's
    over [1e-14, 0.4999]; here within 1 % at the tiny resolution."""
    edge, default = (flexfin.simulate(tiny(hinges, collocation_shift=s)).metrics
                     for s in (shift, 0.01))
    for key in ("Ct", "Cp", "eta"):
        assert math.isfinite(edge[key])
        assert edge[key] == pytest.approx(default[key], rel=1e-2), key


@pytest.mark.parametrize("hinges", [(), ONE_HINGE], ids=["rigid", "one hinge"])
@pytest.mark.parametrize("fraction", KUTTA_FRACTION_LIMITS)
def test_a_kutta_fraction_on_the_edge_runs_to_finite_numbers(hinges, fraction):
    """The fraction is part of the time discretization (its results differ
    at a given step and converge together as dt -> 0; docs/cases.md), so
    only finiteness and a thrust of the default's sign are asserted."""
    m = flexfin.simulate(tiny(hinges, kutta_fraction=fraction)).metrics
    assert all(math.isfinite(m[key]) for key in ("Ct", "Cp", "eta", "Cp_actuator"))
    assert m["Ct"] > 0 and m["Cp"] > 0
