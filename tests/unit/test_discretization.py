"""The body discretization's steady drag and ``foil.panels = "auto"``
(flexfin.fluid.discretization; docs/cases.md, "Panels")."""

import math

import numpy as np
import pytest

import flexfin
from flexfin.case.model import case_from_dict
from flexfin.errors import CaseError
from flexfin.fluid.discretization import (
    AUTO_CEILING,
    AUTO_CP_TARGET,
    AUTO_FLOOR,
    AUTO_FRACTION,
    AUTO_STEP,
    CP_ERROR_TABLE,
    CP_TABLE_PANELS,
    CP_TABLE_STROUHAL,
    CP_TABLE_THICKNESS,
    _cp_panels,
    auto_panels,
    cp_panel_error,
    panel_count,
    steady_drag_coefficient,
    strouhal,
    thrust_scale,
)


def thin_pitch(**solver):
    """t/c = 0.02 teardrop pitching 1 deg about the LE at f c / U = 1: a
    Garrick thrust Ct = 5.1e-3, small enough for the drag to matter."""
    data = flexfin.load_case("examples/pitch_thin.toml").to_dict()
    data["foil"].update(thickness=0.02, panels="auto")
    data["motion"].update(frequency=1.0)
    data["solver"].update(solver)
    return data


@pytest.mark.parametrize(("section", "thickness"), [("teardrop", 0.1), ("teardrop", 0.02),
                                                    ("naca0012", 0.12)])
def test_the_steady_drag_is_positive_and_falls_as_panels_squared(section, thickness):
    drag = [steady_drag_coefficient(section, thickness, n) for n in (100, 200, 400)]
    assert all(d > 0 for d in drag)
    orders = np.log2(np.array(drag[:-1]) / np.array(drag[1:]))
    assert np.all((orders > 1.6) & (orders < 2.4)), orders


def paper(**changes):
    """examples/baseline.toml with panels = "auto" and ``changes`` to [foil],
    [motion] or [solver] keys."""
    data = flexfin.load_case("examples/baseline.toml").to_dict()
    data["foil"]["panels"] = "auto"
    for key, value in changes.items():
        table = next(t for t in ("foil", "motion", "solver") if key in data[t])
        data[table][key] = value
    return case_from_dict(data)


def test_the_cp_table_is_read_at_its_entries_and_scaled_with_its_order():
    for kutta, (table, order) in CP_ERROR_TABLE.items():
        for row, st in zip(table, CP_TABLE_STROUHAL):
            for value, t in zip(row, CP_TABLE_THICKNESS):
                assert cp_panel_error(t, st, CP_TABLE_PANELS, kutta) == pytest.approx(value)
                assert cp_panel_error(t, st, 2 * CP_TABLE_PANELS, kutta) == \
                    pytest.approx(value * 2.0 ** -order)
    # Clamped outside the table, between its entries in between.
    assert cp_panel_error(0.3, 2.0, 300) == pytest.approx(cp_panel_error(0.12, 0.5, 300))
    mid = cp_panel_error(0.035, 0.1, 300)
    assert cp_panel_error(0.02, 0.1, 300) < mid < cp_panel_error(0.05, 0.1, 300)


def test_the_pressure_kutta_condition_needs_fewer_panels_for_cp():
    """Measured: the pressure condition's Cp error at 300 panels is 2.4 (t/c 0.02,
    5 deg) to 14 times (t/c 0.12, 5 deg) smaller."""
    for t in CP_TABLE_THICKNESS:
        for st in CP_TABLE_STROUHAL:
            assert cp_panel_error(t, st, 300, "pressure") < 0.5 * cp_panel_error(t, st, 300)


def test_auto_meets_the_cp_target_with_the_fewest_panels():
    for changes in ({}, {"thickness": 0.02}, {"pitch_amplitude_deg": 0.2},
                    {"kutta": "pressure"}, {"thickness": 0.05, "pitch_amplitude_deg": 1.0}):
        case = paper(**changes)
        t, st, kutta = case.foil.thickness, strouhal(case), case.solver.kutta
        n = _cp_panels(case)
        assert AUTO_FLOOR <= n <= AUTO_CEILING and n % AUTO_STEP == 0
        assert cp_panel_error(t, st, n, kutta) <= AUTO_CP_TARGET
        assert n == AUTO_FLOOR or cp_panel_error(t, st, n - AUTO_STEP, kutta) > AUTO_CP_TARGET
    case = paper()  # Cp sets the count of the paper case: its drag is far below target
    assert auto_panels(case) == _cp_panels(case)
    assert steady_drag_coefficient("teardrop", 0.1, AUTO_FLOOR) < AUTO_FRACTION * thrust_scale(case)


def test_auto_for_the_paper_case_and_its_neighbours():
    """The counts the rule gives (docs/cases.md, "Panels"): the paper's
    baseline 450 (explicit Kutta) or 150 (pressure Kutta); small amplitude
    (0.2 deg) needs 1800 for Cp."""
    assert strouhal(paper()) == pytest.approx(0.5, rel=1e-3)
    assert panel_count(paper()) == 450
    assert panel_count(paper(kutta="pressure")) == AUTO_FLOOR
    assert panel_count(paper(thickness=0.02)) == 250
    assert _cp_panels(paper(pitch_amplitude_deg=0.2)) == 1800


def test_a_run_reports_its_panel_error_estimates():
    data = thin_pitch(max_cycles=1, min_cycles=1, steps_per_cycle=20)
    data["foil"]["panels"] = 60
    result = flexfin.simulate(case_from_dict(data))
    info, m = result.info, result.metrics
    case = case_from_dict(data)
    cp_error = cp_panel_error(0.02, strouhal(case), 60)
    assert info["Cp_panel_error_estimate"] == pytest.approx(cp_error)
    drag_share = info["Cd_discretization"] / max(abs(m["Ct"]), 0.05 * abs(m["Cp"]))
    assert info["Ct_panel_error_estimate"] == pytest.approx(drag_share + cp_error)


def test_auto_takes_the_fewest_panels_whose_drag_is_below_the_target():
    """With the pressure Kutta condition (a small Cp count) the thin foil's
    count is the drag's: the fewest panels whose Cd_disc is on target."""
    data = thin_pitch()
    data["solver"]["kutta"] = "pressure"
    case = case_from_dict(data)
    n = panel_count(case)
    target = AUTO_FRACTION * thrust_scale(case)
    assert math.isclose(thrust_scale(case), 5.09e-3, rel_tol=1e-2)  # Garrick's Ct here
    assert n > _cp_panels(case)
    assert steady_drag_coefficient("teardrop", 0.02, n) <= target
    assert steady_drag_coefficient("teardrop", 0.02, n - AUTO_STEP) > target
    assert n == auto_panels(case) and n > AUTO_FLOOR


def test_explicit_panels_are_kept_and_bad_ones_refused():
    data = thin_pitch()
    data["foil"]["panels"] = 120
    assert panel_count(case_from_dict(data)) == 120
    for bad in ("many", 121, True, 10):
        data["foil"]["panels"] = bad
        with pytest.raises(CaseError, match='foil.panels.*"auto" or an even integer'):
            case_from_dict(data)


def test_the_steady_drag_accounts_for_the_thrust_lost_to_coarse_panels():
    """Ct(150) and Ct(300) of an unsteady thin-foil run differ by the steady
    drag difference Cd(150) - Cd(300) within 25 % (measured: 0.91 of it), and
    the run reports Cd_discretization and its panel count."""
    results = {}
    for n in (150, 300):
        data = thin_pitch(max_cycles=3, min_cycles=3, steps_per_cycle=60)
        data["foil"]["panels"] = n
        results[n] = flexfin.simulate(case_from_dict(data))
    lost = results[300].metrics["Ct"] - results[150].metrics["Ct"]
    drag = [results[n].info["Cd_discretization"] for n in (150, 300)]
    assert results[150].info["panels"] == 150
    assert drag[0] == pytest.approx(steady_drag_coefficient("teardrop", 0.02, 150))
    assert 0.75 < lost / (drag[0] - drag[1]) < 1.1


def test_flexfin_run_warns_when_the_drag_biases_the_thrust():
    from types import SimpleNamespace

    from flexfin.cli.run import discretization_warning

    def result(drag, ct, cp=0.01):
        return SimpleNamespace(info={"Cd_discretization": drag, "panels": 150},
                               metrics={"Ct": ct, "Cp": cp})

    assert discretization_warning(result(6.1e-4, 5.1e-3)) is not None  # 12 %: warned
    assert "12 %" in discretization_warning(result(6.1e-4, 5.1e-3))
    assert discretization_warning(result(6.1e-4, 1.1)) is None  # the paper's case: 0.06 %
    assert discretization_warning(result(6.1e-4, float("nan"))) is None
