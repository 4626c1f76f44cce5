"""Self-describing outputs: Ct(t), Cl(t), Cp(t) in a run's Dataset,
Result.last_cycle(), NotPeriodicWarning, open_sweep's units, long names
and identifier axis names, and the case's hinge properties."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from flexfin.case import case_from_dict
from flexfin.cli import app
from flexfin.errors import FlexfinWarning, NotPeriodicWarning
from flexfin.results.result import METRIC_KEYS, open_result
from flexfin.simulation.loop import simulate
from flexfin.sweep import run_sweep
from flexfin.sweep.dataset import python_name

TINY = {"foil": {"panels": 40}, "motion": {"pitch_amplitude_deg": 2.0},
        "hinge": [{"position": 0.5, "pi_k": 0.3}],
        "solver": {"steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 2,
                   "periodic_tolerance": 1e-9}}


@pytest.fixture(scope="module")
def unsettled():
    """Two cycles of a flexible foil held to an unreachable periodic tolerance."""
    with pytest.warns(NotPeriodicWarning, match="max_cycles = 2") as caught:
        result = simulate(case_from_dict(TINY), progress=False)
    assert len(caught) == 1
    return result


def test_the_coefficients_over_time_are_the_forces_over_the_dynamic_pressure(unsettled):
    ds = unsettled.dataset
    q = 0.5 * ds.attrs["density"] * ds.attrs["speed"] ** 2 * ds.attrs["chord"]
    np.testing.assert_allclose(ds["Ct"].values * q, ds["thrust"].values, rtol=1e-14)
    np.testing.assert_allclose(ds["Cl"].values * q, ds["lift"].values, rtol=1e-14)
    np.testing.assert_allclose(ds["Cp"].values * q * ds.attrs["speed"], ds["power"].values,
                               rtol=1e-14)
    for name in ("Ct", "Cl", "Cp"):
        assert ds[name].dims == ("time",) and ds[name].attrs["units"] == "1"
        assert ds[name].attrs["long_name"]


def test_the_last_cycle_is_the_cycle_the_metrics_average(unsettled):
    cycle = unsettled.last_cycle()
    spc = unsettled.dataset.attrs["steps_per_cycle"]
    period = 1.0 / unsettled.dataset.attrs["frequency"]
    assert cycle.sizes["time"] == spc
    times = cycle["time"].values
    assert times[0] == pytest.approx(period)  # the steps_per_cycle rows from t = T
    assert times[-1] == pytest.approx(2.0 * period - period / spc)
    assert float(cycle["Ct"].mean()) == pytest.approx(unsettled.metrics["Ct"], rel=1e-12)
    assert float(cycle["Cp"].mean()) == pytest.approx(unsettled.metrics["Cp"], rel=1e-12)
    assert "body_x" in cycle  # what has no time dimension is kept whole


def test_the_file_keeps_the_series_and_the_metrics_apart(unsettled, tmp_path):
    back = open_result(unsettled.to_netcdf(tmp_path / "r.nc"))
    assert back.dataset["Ct"].dims == ("time",)
    for key in METRIC_KEYS:
        assert float(back.dataset[f"metric_{key}"]) == pytest.approx(unsettled.metrics[key])
    assert back.metrics == pytest.approx(unsettled.metrics)


def test_flexfin_run_reports_a_run_that_is_not_periodic_once(tmp_path):
    case = tmp_path / "c.toml"
    case.write_text(case_from_dict(TINY).to_toml())
    result = CliRunner().invoke(app, ["run", str(case)])
    assert result.exit_code == 0, result.output
    assert result.output.count("not periodic") == 1
    assert "NotPeriodicWarning" not in result.output


def test_warning_categories():
    assert issubclass(NotPeriodicWarning, FlexfinWarning)
    assert issubclass(FlexfinWarning, UserWarning)


def test_a_keyword_axis_name_gets_an_underscore():
    assert python_name("lambda") == "lambda_" and python_name("pi_k") == "pi_k"


def test_open_sweep_keeps_units_long_names_and_the_key_of_each_axis(tmp_path):
    spec = {"base": {k: v for k, v in TINY.items() if k != "solver"}
            | {"solver": {"steps_per_cycle": 20, "max_cycles": 1, "min_cycles": 1}},
            "axis": [{"name": "lambda", "key": "hinge[0].position", "values": [0.3, 0.6]}]}
    with warnings.catch_warnings():
        warnings.simplefilter("error", FlexfinWarning)  # a sweep's workers print none
        ds = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    assert ds["Ct"].dims == ("lambda_",)
    assert ds["lambda_"].attrs["key"] == "hinge[0].position"
    assert ds["lambda_"].attrs["axis_name"] == "lambda"
    assert float(ds.sel(lambda_=0.3)["A"]) > 0
    assert ds["Ct"].attrs == {"units": "1", "long_name": "thrust coefficient T / (rho U^2 c / 2)"}
    assert ds["A"].attrs["units"] == "m" and ds["wall_time_s"].attrs["units"] == "s"
    for name in list(METRIC_KEYS) + ["cycles", "steps", "periodic", "status", "file"]:
        assert ds[name].attrs.get("long_name"), name


def test_the_hinge_stiffnesses_and_pi_k_are_properties_like_hinges():
    case = case_from_dict(TINY)
    assert all(isinstance(getattr(type(case), name), property)
               for name in ("hinges", "period", "hinge_stiffnesses", "hinge_pi_k"))
    assert case.hinge_pi_k == pytest.approx([0.3]) and case.hinge_stiffnesses[0] > 0
