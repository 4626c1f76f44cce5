"""The separation-and-friction study's code (flexfin.studies.viscous): its
cases carry the settings they name, the resonance's parabola and the onset
bisection find known answers, and a tiny real study runs, tabulates and
draws."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.studies import viscous

# The leading-edge shedding kernels compile in one xdist worker, not in both
# at once (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("numba-lesp")


# A variable name where a typeset symbol belongs (as tests/unit/test_figure_conventions.py).
PLAIN = re.compile(r"Pi_k|Pi_eff|eta_actuator|A\*|\bC[tp]\b")
BASE = case_from_dict({"foil": {"panels": 40}, "solver": {"steps_per_cycle": 40}})
# Smaller than viscous.QUICK: one Pi_k, one critical value (a few seconds in all).
TINY = replace(viscous.QUICK, pi_k=(0.22,), onset_iterations=2)


def test_a_study_case_carries_the_resolution_water_friction_hinge_and_shedding_it_names():
    case = viscous.study_case(BASE, viscous.FULL, pi_k=0.31, critical=0.2, factor=2)
    assert (case.foil.panels, case.solver.steps_per_cycle) == (300, 300)
    assert case.fluid.viscosity == 1e-6 and case.solver.skin_friction == "boundary_layer"
    # Re = U c / nu = 0.1 m/s * 0.1 m / 1e-6 m^2/s: the paper's
    assert case.fluid.speed * case.foil.chord / case.fluid.viscosity == pytest.approx(1e4)
    assert [(h.position, h.pi_k) for h in case.hinge] == [(0.4, 0.31)]
    assert case.solver.coupling == "iqn"
    assert (case.solver.leading_edge, case.solver.lesp_critical) == ("lesp", 0.2)
    rigid = viscous.study_case(BASE, viscous.FULL, friction="none", theta0_deg=1.5)
    assert rigid.hinge == [] and rigid.solver.leading_edge == "attached"
    assert rigid.solver.skin_friction == "none" and rigid.motion.pitch_amplitude_deg == 1.5


def test_the_parabola_peak_is_the_vertex_of_a_sampled_parabola_and_the_grid_end_at_an_end():
    x = np.array([0.1, 0.14, 0.18, 0.22, 0.26, 0.31])
    y = 2.0 - 30.0 * (x - 0.2) ** 2  # vertex (0.2, 2.0)
    px, py = viscous.parabola_peak(x, y)
    assert px == pytest.approx(0.2, abs=1e-12) and py == pytest.approx(2.0, abs=1e-12)
    assert viscous.parabola_peak(x, x) == (0.31, 0.31)
    assert viscous.parabola_peak(x, np.full(6, np.nan)) is None


def test_the_onset_bisection_finds_where_a_linear_lesp_meets_the_critical_value():
    # a LESP peak of 0.04 per degree of theta_0 reaches 0.2 at 5 deg
    cfg = replace(viscous.FULL, onset_bracket=(0.05, 8.0), onset_iterations=12)
    out = viscous.onset_amplitude(BASE, cfg, 0.2, peak=lambda th: 0.04 * th)
    assert out["theta0_deg"] == pytest.approx(5.0, abs=8.0 / 2 ** 12)
    lo, hi = out["bracket"]
    assert 0.04 * lo < 0.2 <= 0.04 * hi and hi - lo == pytest.approx(7.95 / 2 ** 12)
    k = BASE.motion.frequency * BASE.foil.chord / BASE.fluid.speed
    assert out["St"] == pytest.approx(2 * k * math.sin(math.radians(out["theta0_deg"])))
    never = viscous.onset_amplitude(BASE, cfg, 0.5, peak=lambda th: 0.04 * th)
    assert never["theta0_deg"] is None and "does not cross" in never["note"]


def test_the_four_models_read_the_pressure_and_the_net_metrics_of_their_runs():
    point = {"Ct": 1.0, "Cp": 5.0, "eta": 0.2, "Ct_net": 0.9, "Cp_net": 5.1,
             "eta_net": 0.9 / 5.1, "A_star": 1.3}
    failed = {"error": "simulation error"}
    att = viscous.model_values([point, failed], "attached")
    net = viscous.model_values([point, failed], "both")
    assert att["Ct"][0] == 1.0 and net["Ct"][0] == 0.9 and net["Cp"][0] == 5.1
    assert np.isnan(att["Ct"][1]) and att["A_star"][0] == 1.3


@pytest.fixture(scope="module")
def tiny_study():
    """The study at 40 panels, 40 steps per cycle, two cycles: its numbers
    are not the study's, its code paths are."""
    return viscous.run_study(BASE, TINY, log=lambda _: None)


def test_a_tiny_study_runs_every_part_and_its_tables_and_figures_follow(tiny_study, tmp_path):
    data = tiny_study
    assert set(data["sweep"]["hinged"]) == {"attached", "lesp_0.1"}
    rigid, hinge = data["sweep"]["rigid"]["lesp_0.1"], data["sweep"]["hinged"]["lesp_0.1"][0]
    assert rigid["lev_count"] > 0 and hinge["lev_count"] > 0  # 0.1 is below the LESP peak
    # the net metrics: Ct - Cd_friction, Ct_net / Cp_net
    assert hinge["Ct_net"] == pytest.approx(hinge["Ct"] - hinge["Cd_friction"], rel=1e-12)
    assert hinge["eta_net"] == pytest.approx(hinge["Ct_net"] / hinge["Cp_net"], rel=1e-12)
    # the friction barely moves the flow (its moments about the hinge are small)
    for check in data["friction_check"].values():
        assert all(abs(v) < 1e-2 for v in check["relative_change"].values())
    assert data["onset"]["rigid"]["theta0_deg"] is not None
    text = viscous.tables(data)
    assert "| rigid |" in text and "Where shedding begins" in text
    json.dumps(viscous._plain(data))  # JSON-ready
    for plot in (viscous.plot_sweep, viscous.plot_onset):
        fig = plot(data, tmp_path / "f.png")
        assert (tmp_path / "f.png").stat().st_size > 0
        words = [re.sub(r"\$[^$]*\$", "", t.get_text()) for t in fig.findobj(
            lambda a: hasattr(a, "get_text"))]
        assert not [w for w in words if PLAIN.search(w)]


@pytest.mark.slow
def test_below_the_onset_the_lesp_peak_is_linear_in_the_amplitude():
    """The linear model's regime: at 0.25 and 0.5 deg the attached flow's
    periodic LESP peak scales with theta_0 within 2 % (the rigid baseline at
    the study's resolution); both are far below any critical value."""
    from flexfin.case import load_case
    from flexfin.studies.runner import examples_dir

    base = load_case(examples_dir() / "baseline.toml")
    small, double = (viscous._lesp_peak(base, viscous.FULL, th, None) for th in (0.25, 0.5))
    assert double / small == pytest.approx(2.0, rel=0.02)
    assert double < 0.05
