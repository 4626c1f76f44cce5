"""The linear model says when it is out of its range (flexfin.linear.validity):
the bounds measured against the time domain (docs/linear.md, Range of
validity), in LinearResult.warnings, a LinearRangeWarning, the NetCDF
attributes and ``flexfin linear``'s table and --json."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest
import xarray as xr
from typer.testing import CliRunner

from flexfin.case import load_case
from flexfin.cli import app
from flexfin.errors import FlexfinWarning, LinearRangeWarning
from flexfin.linear import solve_linear
from flexfin.linear.validity import HINGE_LIMIT_DEG, ST_LIMIT, TOLERANCE, range_warnings
from flexfin.structure.chain import FOLD_LIMIT_DEG

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ONE_HINGE = EXAMPLES / "one_hinge.toml"


def test_the_bounds_are_the_measured_ones():
    assert (TOLERANCE, ST_LIMIT, HINGE_LIMIT_DEG) == (0.10, 0.06, 5.0)
    assert issubclass(LinearRangeWarning, FlexfinWarning)
    assert issubclass(LinearRangeWarning, UserWarning)


def test_no_warning_inside_and_one_per_bound_outside():
    assert range_warnings(ST_LIMIT, [HINGE_LIMIT_DEG]) == ()
    (st,) = range_warnings(2.0 * ST_LIMIT, [1.0])
    assert st.startswith("outside the linear range: St = 0.12 > 0.06") and "10%" in st
    (hinge,) = range_warnings(0.01, [1.0, 6.0])
    assert "hinge 1 amplitude 6 deg > 5 deg" in hinge
    (fold,) = range_warnings(0.01, [400.0])
    assert f"> {FOLD_LIMIT_DEG:g} deg" in fold and "no plate" in fold


def test_the_5_deg_example_carries_the_warning_everywhere(tmp_path):
    """examples/one_hinge.toml at 5 deg: linear Ct 12.77 where the time
    domain gives 1.82; St 2.15 and a 34 deg hinge amplitude."""
    case = load_case(ONE_HINGE)
    with pytest.warns(LinearRangeWarning) as caught:
        result = solve_linear(case)
    assert [str(w.message) for w in caught] == list(result.warnings)
    assert "St = 2.15 > 0.06" in result.warnings[0]
    assert len(result.warnings) == 2 and "hinge 0 amplitude 34.5 deg" in result.warnings[1]
    path = tmp_path / "lin.nc"
    result.to_netcdf(path)
    with xr.open_dataset(path, engine="netcdf4") as ds:
        assert ds.attrs["warnings"].split("\n") == list(result.warnings)


def test_a_small_amplitude_gives_no_warning():
    case = load_case(ONE_HINGE).with_updates({"motion.pitch_amplitude_deg": 0.1})
    with warnings.catch_warnings():
        warnings.simplefilter("error", LinearRangeWarning)
        result = solve_linear(case)
    assert result.metrics["St"] < ST_LIMIT and result.warnings == ()


def test_a_hinge_bent_beyond_the_fold_limit_is_named():
    """At 59.9 deg pitch the linear hinge amplitude is hundreds of degrees."""
    case = load_case(ONE_HINGE).with_updates({"motion.pitch_amplitude_deg": 59.9})
    with pytest.warns(LinearRangeWarning):
        result = solve_linear(case)
    assert result.hinges[0].amplitude_deg > FOLD_LIMIT_DEG
    assert any("no plate bends that far" in w for w in result.warnings)


def test_flexfin_linear_shows_the_warning_in_its_table_and_json_once():
    runner = CliRunner()
    table = runner.invoke(app, ["linear", str(ONE_HINGE)])
    assert table.exit_code == 0, table.output
    assert table.stdout.count("warning: outside the linear range: St = 2.15") == 1
    assert "LinearRangeWarning" not in table.output  # the Python warning is not printed too
    out = runner.invoke(app, ["linear", str(ONE_HINGE), "--json"])
    data = json.loads(out.stdout.strip().splitlines()[-1])
    assert [w.split(":")[0] for w in data["warnings"]] == ["outside the linear range"] * 2


def test_the_linear_dataset_describes_every_variable():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinearRangeWarning)
        ds = solve_linear(load_case(ONE_HINGE)).to_dataset()
    for name, var in ds.variables.items():
        assert var.attrs.get("units") and var.attrs.get("long_name"), name
    assert ds["hinge_position"].attrs["units"] == "1"
    assert ds["Ct"].attrs["units"] == "1" and ds["A"].attrs["units"] == "m"


@pytest.mark.slow
def test_the_time_domain_meets_the_linear_ct_at_the_st_bound():
    """The worst measured foil (one hinge at the LE, lambda = 0, at its
    resonance Pi_k = 0.32), at the amplitude where the linear St is
    ST_LIMIT: the time domain's Ct (steady drag added back, Ct_corrected)
    within TOLERANCE of the linear Ct (measured: -9.8 %; about 1 min)."""
    from flexfin.simulation.loop import simulate

    base = load_case(ONE_HINGE).with_updates({"hinge[0].position": 0.0, "hinge[0].pi_k": 0.32,
                                              "solver.min_cycles": 5})
    st_per_deg = solve_linear(base.with_updates({"motion.pitch_amplitude_deg": 1.0})).metrics["St"]
    case = base.with_updates({"motion.pitch_amplitude_deg": ST_LIMIT / st_per_deg})
    linear = solve_linear(case).metrics
    assert linear["St"] == pytest.approx(ST_LIMIT, rel=1e-9)
    td = simulate(case, progress=False).metrics
    assert td["Ct_corrected"] == pytest.approx(linear["Ct"], rel=TOLERANCE)
