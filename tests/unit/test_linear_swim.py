"""The linear model's free swimmer (flexfin.linear.swim): the model moved
to another speed, the no-root refusals, the start-speed helper and its
"given or not" logic through updates, dicts and TOML, and the command
line (`flexfin linear` on a [swim] case, `flexfin run` and a sweep task
starting a swimmer at the linear speed)."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from flexfin.case import case_from_dict, load_case
from flexfin.cli import app
from flexfin.errors import CaseError, LinearRangeWarning
from flexfin.linear import (
    NoSwimSpeedError,
    NotLinearizableError,
    build_model,
    linear_swim,
    solve_linear,
    swim_start,
)
from flexfin.linear.swim import FALLBACK_K, UNDEFINED, held_case
from flexfin.results.metrics import SWIM_KEYS
from flexfin.results.result import variable_meta

F, CHORD, RHO = 2.87, 0.1, 1000.0


def swimmer_dict(*, speed=None, pitch=0.5, heave=0.0, cd=0.02, drag="quadratic", panels=60,
                 hinge=True, **swim):
    d = {"fluid": {}, "foil": {"panels": panels},
         "motion": {"frequency": F, "pitch_amplitude_deg": pitch, "heave_amplitude": heave},
         "solver": {"steps_per_cycle": 20, "min_cycles": 2, "max_cycles": 2},
         "swim": {"mass_ratio": 1.0, "drag": drag, **swim}}
    if speed is not None:
        d["fluid"]["speed"] = speed
    if drag != "none":
        d["swim"].setdefault("wetted_area_ratio", 2.0)
    if drag == "quadratic":
        d["swim"]["drag_coefficient"] = cd
    if hinge:
        d["hinge"] = [{"position": 0.4, "pi_k": 0.3}]
    return d


def swimmer(**kw):
    return case_from_dict(swimmer_dict(**kw))


def quiet_swim(case, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinearRangeWarning)
        return linear_swim(case, **kw)


@pytest.mark.parametrize("cached", [False, True])
@pytest.mark.parametrize("wake", ["freestream", "convected"])
def test_the_model_at_another_speed_is_the_model_built_there(wake, cached):
    """Potential flow about a fixed body scales with U: the model moved to
    0.37 U_0 (at_speed) gives the metrics of the model built at 0.37 U_0
    with the same wake resolution in k, to the central differences'
    rounding (measured 2e-10), whether its fixed parts are rescaled
    (``cached``) or computed anew."""
    case = swimmer()
    u0 = F * CHORD
    ref = build_model(held_case(case, u0), wake=wake, max_frequency=10 * F)
    if cached:
        _ = ref.fixed_parts
    u = 0.37 * u0
    held = held_case(case, u)
    direct = build_model(held, wake=wake, max_frequency=10 * F * 0.37)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinearRangeWarning)
        a = solve_linear(held, model=direct).metrics
        b = solve_linear(held, model=ref.at_speed(u, case=held)).metrics
    for key in ("Ct", "Cp", "Cp_actuator", "A", "St"):
        assert b[key] == pytest.approx(a[key], rel=1e-8)


def test_the_swimmer_at_its_linear_speed_balances_thrust_and_drag():
    """Ct = Cd_body at U_s; the swimmer's metrics follow their definitions
    (docs/swimming.md); swim_speed_ripple is not a number, with its reason."""
    case = swimmer(cd=0.01)
    swim = quiet_swim(case)
    m = swim.metrics
    u = swim.speed
    assert m["Ct"] == pytest.approx(m["Cd_body"], rel=1e-8)
    assert m["swim_speed"] == u and m["k_swim"] == pytest.approx(F * CHORD / u)
    assert m["St_swim"] == pytest.approx(m["St"])
    assert m["Cp_wake"] == pytest.approx(m["Cp_fluid"] - m["Ct"], rel=1e-9)
    assert m["Cp_drag"] == pytest.approx(m["Cd_body"])
    q = 0.5 * RHO * u * u * CHORD
    mass = swim.info["swimmer_mass"] + swim.info["foil_mass"]
    assert swim.info["swimmer_mass"] == pytest.approx(RHO * CHORD**2)
    assert m["cost_of_transport"] == pytest.approx(m["Cp_actuator"] * q * u / (mass * u))
    assert m["cost_of_transport_star"] == pytest.approx(m["cost_of_transport"] * CHORD / u**2)
    assert math.isnan(m["swim_speed_ripple"]) and "swim_speed_ripple" in swim.undefined
    assert "Re_swim" not in m  # no viscosity given
    assert set(SWIM_KEYS) - {"Re_swim"} <= set(m)
    # the held foil at U_s is solve_linear's at U_s
    assert swim.result.case.swim is None and swim.result.case.fluid.speed == u


def test_a_slow_swimmer_is_found_with_the_second_bands_model():
    """A drag that the rigid plate's thrust meets only above k = 4 (the
    drag wins at k = 4): the scan goes up in k, the root is solved with the
    model whose wake resolves k <= 12, and the balance holds there."""
    swim = quiet_swim(swimmer(hinge=False, cd=0.02))  # measured k_s = 6.58
    assert 4.0 < swim.reduced_frequency < 12.0
    assert swim.info["bands_built"] == 2
    assert abs(swim.info["balance_error"]) < 1e-8


@pytest.mark.parametrize(("kw", "path", "reason"), [
    ({"drag": "none"}, "swim.drag", "no drag balances the thrust"),
    ({"cd": 10.0}, "swim.drag_coefficient",
     "the drag exceeds the linear model's mean thrust at every speed"),
    # Heave makes thrust at every k (pitch about the LE makes drag below k ~ 0.2,
    # where a drag-free swimmer settles).
    ({"cd": 0.0, "pitch": 0.0, "heave": 0.001}, "swim.drag_coefficient",
     "mean thrust exceeds the drag down to k"),
    ({"drag": "laminar", "wetted_area_ratio": 1000.0, "body_length": 0.01},
     "swim.wetted_area_ratio", "the drag exceeds"),
])
def test_no_speed_balances_is_refused_in_one_line(kw, path, reason):
    """No root: drag "none", a drag above the thrust at every k in
    [1e-3, 50], a thrust above the drag down to k = 1e-3 (a heaving plate
    without drag): a NoSwimSpeedError (a CaseError) naming the key, no NaN."""
    d = swimmer_dict(hinge=False, **kw)
    if kw.get("drag") == "laminar":
        d["fluid"]["viscosity"] = 1e-6
    with pytest.raises(NoSwimSpeedError) as err:
        quiet_swim(case_from_dict(d))
    assert isinstance(err.value, NotLinearizableError) and isinstance(err.value, CaseError)
    assert err.value.path == path and reason in err.value.reason
    assert "\n" not in str(err.value)


def test_a_held_foil_still_goes_to_solve_linear_and_solve_linear_refuses_a_swimmer():
    with pytest.raises(NotLinearizableError, match="linear_swim"):
        solve_linear(swimmer())
    with pytest.raises(NotLinearizableError, match=r"\[swim\] table"):
        linear_swim(held_case(swimmer(), 0.1))


def test_a_speed_not_given_stays_not_given_through_updates_dicts_and_toml(tmp_path):
    """speed_given reads pydantic's fields_set; to_dict and to_toml leave a
    swimmer's default speed out, with_updates keeps it a default."""
    free = swimmer()
    given = swimmer(speed=0.1)  # the default's value, but given
    assert not free.speed_given and given.speed_given
    assert free.fluid.speed == given.fluid.speed == 0.1
    assert "speed" not in free.to_dict()["fluid"] and given.to_dict()["fluid"]["speed"] == 0.1
    assert not free.with_updates({"motion.frequency": 3.0}).speed_given
    assert given.with_updates({"motion.frequency": 3.0}).speed_given
    assert free.with_updates({"fluid.speed": 0.2}).speed_given
    assert not case_from_dict(free.to_dict()).speed_given
    path = tmp_path / "free.toml"
    path.write_text(free.to_toml())
    assert not load_case(path).speed_given
    path.write_text(given.to_toml())
    assert load_case(path).speed_given
    # A held foil keeps writing its speed (its files unchanged); its default
    # stays a default when a [swim] is added.
    held = case_from_dict({"motion": {"pitch_amplitude_deg": 1.0}})
    assert not held.speed_given and held.to_dict()["fluid"]["speed"] == 0.1
    added = held.with_updates({"swim": {"mass_ratio": 1.0, "drag": "none"}})
    assert not added.speed_given


def test_swim_start_sets_the_linear_speed_only_where_none_was_given():
    free, given = swimmer(), swimmer(speed=0.05)
    lines = []
    started = swim_start(free, report=lines.append)
    assert started.fluid.speed == pytest.approx(quiet_swim(free).speed, rel=1e-12)
    assert started.speed_given and len(lines) == 1 and "linear model's swimming speed" in lines[0]
    assert swim_start(given, report=lines.append) is given
    held = held_case(free, 0.1)
    assert swim_start(held, report=lines.append) is held
    rest = swimmer(speed=0.0)
    assert swim_start(rest) is rest  # 0 is a given speed: a start from rest
    assert len(lines) == 1


@pytest.mark.parametrize("kw", [{"drag": "none"}, {"cd": 10.0}])
def test_swim_start_falls_back_to_f_c_with_a_note(kw):
    lines = []
    started = swim_start(swimmer(hinge=False, **kw), report=lines.append)
    assert started.fluid.speed == pytest.approx(F * CHORD / FALLBACK_K)
    assert len(lines) == 1 and "gives no swimming speed" in lines[0] and "\n" not in lines[0]


def test_swim_start_keeps_a_beam_given_by_s():
    """A [beam] by S = EI / (rho U^2 c^3) would stiffen with the start
    speed: the started case carries the EI of the case's own speed."""
    d = swimmer_dict(hinge=False)
    d["beam"] = {"S": 50.0, "hinges": 3, "start": 0.3}
    case = case_from_dict(d)
    started = swim_start(case)
    assert started.beam.S is None
    assert started.beam.EI == pytest.approx(50.0 * RHO * 0.1**2 * CHORD**3)
    assert started.hinge_stiffnesses == pytest.approx(case.hinge_stiffnesses)


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_flexfin_linear_reports_the_swimmer_and_writes_its_dataset(tmp_path):
    path = tmp_path / "swim.toml"
    d = swimmer_dict(pitch=0.1, cd=0.005)
    d["fluid"]["viscosity"] = 1e-6
    case = case_from_dict(d)
    path.write_text(case.to_toml())
    result = invoke("linear", path, "--json", "-o", tmp_path / "swim.nc")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout.strip().splitlines()[-1])
    expected = quiet_swim(case)
    assert data["swim_speed"] == pytest.approx(expected.speed, rel=1e-12)
    assert data["Re_swim"] == pytest.approx(expected.speed * CHORD / 1e-6)
    assert data["swim_speed_ripple"] is None
    assert f"swim_speed_ripple: {UNDEFINED['swim_speed_ripple']}" in data["warnings"]
    ds = xr.open_dataset(tmp_path / "swim.nc", engine="netcdf4")
    for name in ds.data_vars:
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert float(ds["swim_speed"]) == pytest.approx(expected.speed, rel=1e-12)
    assert ds["cost_of_transport"].attrs["units"] == variable_meta("cost_of_transport")[0]
    assert "second order" in ds["swim_speed_ripple"].attrs["comment"]
    assert ds.attrs["speed"] == pytest.approx(expected.speed)
    assert "[swim]" in ds.attrs["case_toml"] and "[swim]" not in ds.attrs["held_case_toml"]
    ds.close()
    table = invoke("linear", path)
    assert table.exit_code == 0 and "swim_speed_ripple" in table.output
    assert "n/a (second order" in table.output


def test_flexfin_linear_refuses_a_swimmer_without_a_speed_in_one_line(tmp_path):
    path = tmp_path / "swim.toml"
    path.write_text(swimmer(cd=10.0, hinge=False).to_toml())
    result = invoke("linear", path)
    assert result.exit_code == 2
    assert "swim.drag_coefficient" in result.output and len(result.output.splitlines()) == 1


def test_flexfin_run_starts_a_swimmer_without_a_speed_at_the_linear_speed(tmp_path):
    path = tmp_path / "swim.toml"
    free = swimmer(panels=40)
    path.write_text(free.to_toml())
    result = invoke("run", path, "--json", "-o", tmp_path / "run.nc")
    assert result.exit_code == 0, result.output
    assert "note: fluid.speed not given" in result.output
    ds = xr.open_dataset(tmp_path / "run.nc", engine="netcdf4")
    assert ds.attrs["start_speed"] == pytest.approx(quiet_swim(free).speed, rel=1e-12)
    ds.close()


def test_a_sweep_task_starts_a_swimmer_without_a_speed_at_the_linear_speed(tmp_path):
    from flexfin.sweep.task import Task, run_case_task

    free = swimmer(panels=40)
    task = Task(id="case-0", case_toml=free.to_toml(), folder=str(tmp_path), attrs={})
    outcome = run_case_task(task)
    assert outcome["status"] == "done", outcome
    ds = xr.open_dataset(task.nc_path, engine="netcdf4")
    assert ds.attrs["start_speed"] == pytest.approx(quiet_swim(free).speed, rel=1e-12)
    assert ds.attrs["case_toml"] == free.to_toml()  # the sweep's record of the case as given
    ds.close()
    assert np.isfinite(outcome["metrics"]["swim_speed"])
