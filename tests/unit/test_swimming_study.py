"""The free-swimming study's code (flexfin.studies.swimming): its sweep
files plan as written, the start speed balances the linear model's thrust
against the drag, the grids unstack, and the figures draw from a tiny real
sweep and a tiny run."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
import xarray as xr

from flexfin.case import case_from_dict
from flexfin.linear.maps import linear_metrics
from flexfin.studies import swimming
from flexfin.sweep import plan_sweep, run_sweep

# A one-hinge swimmer as small as the solver allows (a fraction of a second a run).
SWIM = {"mass_ratio": 0.2, **swimming.DRAG}
TINY = {"foil": {"panels": 40}, "fluid": {"speed": 0.3}, "swim": SWIM,
        "solver": {"steps_per_cycle": 20, "max_cycles": 3, "min_cycles": 3},
        "hinge": [{"position": 0.4, "pi_k": 0.3}]}
# A variable name where a typeset symbol belongs (as tests/unit/test_figure_conventions.py).
PLAIN = re.compile(r"Pi_k|Pi_eff|eta_actuator|A\*|\bC[tp]\b")


def test_a_sweep_file_of_one_zipped_axis_plans_each_point_as_written(tmp_path):
    (tmp_path / "base.toml").write_text(case_from_dict(TINY).to_toml())
    points = [{"hinge[0].position": lam, "hinge[0].pi_k": pk, "fluid.speed": u}
              for lam, pk, u in ((0.2, 0.1, 0.31), (0.2, 0.5, 0.12), (0.6, 0.1, 0.33))]
    text = swimming.sweep_text(
        name="tiny", base="base.toml", points=points, labels=["a", "b", "c"],
        names={"hinge[0].position": "lambda", "hinge[0].pi_k": "pi_k",
               "fluid.speed": "start_speed"},
        fixed={"solver.max_cycles": 4}, header="a test\nof two lines")
    assert text.startswith("# a test\n# of two lines\n")
    path = tmp_path / "tiny.toml"
    path.write_text(text)
    plan = plan_sweep(path)
    assert [c.updates for c in plan.cases] == points
    for case, point in zip(plan.cases, points):
        assert f"speed = {point['fluid.speed']}" in case.case_toml
        assert "max_cycles = 4" in case.case_toml
    with pytest.raises(ValueError, match="same keys"):
        swimming.sweep_text(name="x", base="b.toml", points=[points[0], {"fluid.speed": 1.0}],
                            names={"fluid.speed": "u"}, labels=["a", "b"])


def test_the_start_speed_is_where_the_linear_thrust_meets_the_drag():
    # 60 panels: at 40 the linear Ct at the bracket's low end, k = 14, is negative.
    case = case_from_dict({**TINY, "hinge": [], "foil": {"panels": 60}})
    u = swimming.start_speed(case)
    held = case.with_updates({"swim": None})

    def ct(speed):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return linear_metrics(held.with_updates({"fluid.speed": speed}))["Ct"]

    # Cd S_w / c = 0.01 x 10; the root is in ln U to 1e-3: Ct brackets the target there.
    assert swimming.drag_area(case) == pytest.approx(0.1, rel=1e-12)
    assert ct(u * math.exp(-2e-3)) > 0.1 > ct(u * math.exp(2e-3))
    # The held rigid foil at the paper's 5 deg: U_s ~ 0.3 m/s (k ~ 0.9).
    assert 0.25 < u < 0.4
    with pytest.raises(ValueError, match="does not cross"):
        swimming.start_speed(case, bracket=(0.5, 3.0))
    beam = case_from_dict({**TINY, "hinge": [], "beam": {"hinges": 2, "S": 100.0}})
    with pytest.raises(ValueError, match="beam.EI"):
        swimming.start_speed(beam)
    with pytest.raises(ValueError, match="quadratic"):
        swimming.start_speed(case.with_updates({"swim.drag": "none"}))


def _one_axis(**coords) -> xr.Dataset:
    n = len(next(iter(coords.values())))
    ds = xr.Dataset({"swim_speed": ("case", np.arange(n, dtype=float))},
                    coords={"case": [f"p{i}" for i in range(n)]})
    return ds.assign_coords({k: ("case", v) for k, v in coords.items()})


def test_the_zipped_axis_unstacks_into_the_study_grids():
    one = swimming.swim_grid(_one_axis(lambda_=[0.0, 0.0, 0.4, 0.4], pi_k=[0.1, 0.2, 0.1, 0.2],
                                       start_speed=[0.3, 0.31, 0.32, 0.33]), 1000.0, 0.1)
    assert dict(one.sizes) == {"lambda_": 2, "pi_k": 2}
    assert one["swim_speed"].sel(lambda_=0.4, pi_k=0.1) == 2.0
    assert one["start_speed"].sel(lambda_=0.0, pi_k=0.2) == 0.31
    two = swimming.swim_grid(_one_axis(pi_k=[0.1, 0.5], start_speed=[0.3, 0.2]), 1000.0, 0.1)
    assert list(two.dims) == ["pi_k"] and two["swim_speed"].sel(pi_k=0.5) == 1.0
    graded = swimming.swim_grid(_one_axis(
        profile=["uniform", "uniform", "power", "power"], exponent=[1.0, 1.0, 2.0, 2.0],
        tip_ratio=[1.0] * 4, EI=[0.5, 1.0, 0.5, 1.0], start_speed=[0.3] * 4), 1000.0, 0.1)
    assert list(graded["profile_label"].values) == ["power_2", "uniform"]
    # S_ref = EI / (rho U_ref^2 c^3) = EI / (1000 x 0.01 x 0.001)
    np.testing.assert_allclose(graded["S_ref"].values, [50.0, 100.0], rtol=1e-12)
    assert graded["swim_speed"].sel(profile_label="power_2", EI=1.0) == 3.0
    assert swimming.profile_name("linear", 1.0, 0.25) == "linear_0.25"


def _texts(path_fig) -> list[str]:
    from matplotlib.text import Text

    return [re.sub(r"\$[^$]*\$", "", t.get_text()) for t in path_fig.findobj(Text)]


def test_the_figures_draw_from_a_tiny_real_sweep_and_run(tmp_path, monkeypatch):
    from flexfin.simulation.loop import simulate

    spec = {"name": "tiny_swim", "base": TINY,
            "axis": [{"name": "case", "labels": ["a", "b", "c", "d"], "zip": [
                {"key": "hinge[0].position", "name": "lambda", "values": [0.2, 0.2, 0.6, 0.6]},
                {"key": "hinge[0].pi_k", "name": "pi_k", "values": [0.2, 0.5, 0.2, 0.5]},
                {"key": "fluid.speed", "name": "start_speed",
                 "values": [0.33, 0.25, 0.32, 0.27]}]}]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 3 cycles: not periodic, and none is needed here
        run_sweep(spec, tmp_path / "sweep", workers=0, progress=False)
        run = simulate(case_from_dict({**TINY, "hinge": []}), progress=False)
    one = swimming.open_swim_sweep(tmp_path / "sweep")
    assert dict(one.sizes) == {"lambda_": 2, "pi_k": 2}
    assert set(np.unique(one["periodic"].values)) <= {0.0, 1.0}
    assert (one["max_cycles"] == 3).all()
    # The fastest case is the grid's largest U_s.
    fastest = swimming.extremum(one, "swim_speed")
    assert fastest["swim_speed"] == float(one["swim_speed"].max())
    assert one["swim_speed"].sel(lambda_=fastest["lambda_"], pi_k=fastest["pi_k"]) \
        == fastest["swim_speed"]

    drawn = []
    import flexfin.plots

    original = flexfin.plots.write_study_figure

    def keep(fig, path, mark=None):
        drawn.append(fig)
        return original(fig, path, mark)

    monkeypatch.setattr(flexfin.plots, "write_study_figure", keep)
    two = swimming.swim_grid(_one_axis(pi_k=[0.1, 0.5], start_speed=[0.3, 0.2]), 1000.0, 0.1)
    two = two.assign(periodic=("pi_k", [1.0, 0.0]), cost_of_transport=("pi_k", [0.5, 0.4]),
                     Cp_drag=("pi_k", [0.1, 0.1]), Cp_actuator=("pi_k", [0.3, 0.2]))
    data = swimming.draw_study(tmp_path / "figures", one=one, two=two,
                               histories=[("rigid", run.dataset)],
                               rigid={"swim_speed": 0.3, "cost_of_transport": 0.5, "eta_p": 0.3})
    for name in swimming.SWIM_FILES:
        assert (tmp_path / "figures" / name).stat().st_size > 10_000
    assert data["one_hinge"]["fastest"]["swim_speed"] == fastest["swim_speed"]
    assert data["one_hinge"]["counts"]["done"] == 4
    assert data["two_hinges"]["cheapest"]["pi_k"] == 0.5
    for fig in drawn:
        assert not [s for s in _texts(fig) if PLAIN.search(s)]
    labels = [ax.get_ylabel() for fig in drawn for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert r"swimming speed $U_s$ [m/s]" in labels
    assert r"cost of transport $P / (M U_s)$ [J/(kg m)]" in labels


@pytest.mark.parametrize(("name", "cases", "coords"), [
    ("swim_one_hinge_sweep.toml", 60, ("lambda", "pi_k", "start_speed")),
    ("swim_two_hinges_sweep.toml", 12, ("pi_k", "start_speed")),
    ("swim_graded_sweep.toml", 24, ("profile", "exponent", "tip_ratio", "EI", "start_speed"))])
def test_the_study_sweep_files_plan_swimmers_with_the_study_body(name, cases, coords):
    from pathlib import Path

    plan = plan_sweep(Path(__file__).resolve().parents[2] / "examples" / name)
    assert len(plan.cases) == cases
    for case in plan.cases:
        assert tuple(case.values)[1:] == coords
        assert f"speed = {case.values['start_speed']}" in case.case_toml
        text = case.case_toml[case.case_toml.index("[swim]"):]
        assert "mass_ratio = 0.2\n" in text and "drag_coefficient = 0.01\n" in text \
            and "wetted_area_ratio = 10.0\n" in text
        assert "panels = 100\n" in case.case_toml and "steps_per_cycle = 80\n" in case.case_toml
