"""The result layout (flexfin.results.result): NetCDF round trip, the summary a
sweep reads from a file's attributes, and the last-cycle window."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from flexfin.results.result import (
    INFO_KEYS,
    METRIC_KEYS,
    Result,
    last_cycles,
    open_result,
    period,
    read_summary,
    read_text_attribute,
)


def _result(n_time=50, spc=20) -> Result:
    time = np.arange(n_time) / (2.0 * spc)
    ds = xr.Dataset({"thrust": ("time", np.sin(time))}, coords={"time": time},
                    attrs={"steps_per_cycle": spc, "frequency": 2.0})
    metrics = {key: 0.1 * (i + 1) for i, key in enumerate(METRIC_KEYS)}
    info = {"cycles": 2.5, "steps": n_time, "fsi_iterations_mean": 1.0, "wall_time_s": 0.25,
            "fsi_fallback_steps": 0}
    return Result(metrics=metrics, info=info, dataset=ds)


def test_a_result_survives_its_netcdf_file(tmp_path):
    result = _result()
    path = result.to_netcdf(tmp_path / "sub" / "r.nc")
    back = open_result(path)
    assert back.metrics == pytest.approx(result.metrics)
    assert back.info == result.info
    np.testing.assert_array_equal(back.dataset["thrust"].values, result.dataset["thrust"].values)
    assert not list(tmp_path.glob("sub/*.tmp"))


def test_the_summary_from_attributes_is_what_the_file_holds(tmp_path):
    result = _result()
    path = result.to_netcdf(tmp_path / "r.nc")
    summary = read_summary(path)
    for key in METRIC_KEYS:
        assert summary[key] == pytest.approx(result.metrics[key])
    assert summary["steps"] == 50 and summary["fsi_fallback_steps"] == 0


def test_no_summary_from_a_missing_corrupt_or_metricless_file(tmp_path):
    assert read_summary(tmp_path / "none.nc") is None
    (tmp_path / "bad.nc").write_bytes(b"not a netcdf file")
    assert read_summary(tmp_path / "bad.nc") is None
    xr.Dataset({"x": ("t", [1.0])}).to_netcdf(tmp_path / "plain.nc", engine="netcdf4")
    assert read_summary(tmp_path / "plain.nc") is None


def test_a_text_attribute_is_read_from_the_file_alone(tmp_path):
    from flexfin.studies.runner import _coupling_used

    result = _result()
    result.dataset.attrs["coupling_used"] = "aitken"
    path = result.to_netcdf(tmp_path / "r.nc")
    assert read_text_attribute(path, "coupling_used") == "aitken"
    assert _coupling_used(path) == "aitken"
    assert read_text_attribute(path, "no_such_attribute") is None
    assert _coupling_used(tmp_path / "none.nc") is None
    (tmp_path / "bad.nc").write_bytes(b"not a netcdf file")
    assert _coupling_used(tmp_path / "bad.nc") is None


def test_the_printed_summary_is_every_metric_then_the_run_facts():
    result = _result()
    del result.info["wall_time_s"]
    summary = result.summary()
    assert list(summary) == list(METRIC_KEYS) + list(INFO_KEYS)
    assert math.isnan(summary["wall_time_s"])


@pytest.mark.parametrize("n_time, cycles, expected", [
    (50, 1, slice(20, 40)),   # two full cycles and a half: the second one
    (60, 1, slice(40, 60)),
    (60, 2, slice(20, 60)),
    (60, 9, slice(0, 60)),    # more cycles than there are: all full ones
    (10, 1, slice(0, 10)),    # less than a cycle: everything
])
def test_the_last_cycles_are_full_cycles(n_time, cycles, expected):
    assert last_cycles(_result(n_time).dataset, cycles) == expected


def test_the_period_comes_from_the_frequency():
    assert period(_result().dataset) == pytest.approx(0.5)
    assert period(xr.Dataset()) is None


def test_a_run_file_describes_itself(tmp_path):
    """CF-style: units and long names on every variable and coordinate, the
    metrics as 0-d variables metric_<key>, hinge positions as coordinates."""
    from flexfin.case import case_from_dict
    from flexfin.simulation.loop import simulate

    case = case_from_dict({"foil": {"panels": 40}, "hinge": [{"position": 0.5, "pi_k": 0.3}],
                           "solver": {"steps_per_cycle": 20, "max_cycles": 1, "min_cycles": 1}})
    result = simulate(case, progress=False)
    with xr.open_dataset(result.to_netcdf(tmp_path / "r.nc"), engine="netcdf4") as ds:
        assert ds.attrs["Conventions"] == "CF-1.10" and "flexfin" in ds.attrs["history"]
        for name in list(ds.data_vars) + list(ds.coords):
            assert ds[name].attrs.get("units") and ds[name].attrs.get("long_name"), name
        assert float(ds["metric_Ct"]) == pytest.approx(result.metrics["Ct"])
        assert ds["hinge"].values.tolist() == [0.5]
        # A bent foil's shape, curvature and spring energy go into the file.
        assert {"deflection", "curvature", "bending_energy"} <= set(ds.data_vars)
        assert ds["deflection"].dims == ("time", "chord_x") and 0.5 in ds["chord_x"].values
        assert ds["deflection"].attrs["units"] == "m"
        np.testing.assert_allclose(ds["deflection"].values,
                                   result.dataset["deflection"].values, rtol=0, atol=0)
        assert ds.attrs["structure_density"] == 1000.0


def test_a_run_that_hit_its_cycle_limit_says_it_is_not_periodic(tmp_path):
    from flexfin.case import case_from_dict
    from flexfin.results.result import read_summary
    from flexfin.simulation.loop import simulate

    short = case_from_dict({"foil": {"panels": 40}, "solver": {
        "steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 2, "periodic_tolerance": 1e-9}})
    result = simulate(short, progress=False)
    assert result.info["periodic"] is False
    # ... and so does its summary (a sweep's Dataset variable "periodic": 0 / 1)
    assert read_summary(result.to_netcdf(tmp_path / "short.nc"))["periodic"] == 0.0


def test_the_mean_lift_of_the_last_cycle_is_reported():
    """info["Cl_mean"]: the last cycle's mean lift over rho U^2 c / 2 (the
    deflected-wake indicator of docs/studies/deflected_wake.md), from the lift history;
    a pitching foil's mean lift is small against its lift amplitude."""
    from flexfin.case import case_from_dict
    from flexfin.simulation.loop import simulate

    case = case_from_dict({"foil": {"panels": 60}, "solver": {
        "steps_per_cycle": 40, "max_cycles": 3, "min_cycles": 3}})
    result = simulate(case, progress=False)
    q = 0.5 * case.fluid.density * case.fluid.speed**2 * case.foil.chord
    lift = result.dataset["lift"].values
    assert result.info["Cl_mean"] == pytest.approx(np.mean(lift[-40:]) / q, rel=1e-12)
    assert abs(result.info["Cl_mean"]) < 0.1 * np.max(np.abs(lift)) / q
