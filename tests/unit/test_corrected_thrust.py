"""What the thrust includes: ``Ct`` is the panel method's thrust as computed,
steady discretization drag included; ``Ct_corrected`` = Ct + Cd_disc adds
that drag back (flexfin.results.metrics.corrected_thrust; docs/cases.md, "Panels").

The independent result is the steady solve of the section at rest
(flexfin.fluid.discretization.steady_drag_coefficient: one flow solve with a
steady wake 10^4 chords long), against a time-marching run whose motion
is the smallest one a case accepts (1e-6 deg of pitch: its thrust, ~
theta_0^2, is ~1e-13 and below the tolerances)."""

import json
import math

import pytest
import xarray as xr
from typer.testing import CliRunner

import flexfin
from flexfin.case.model import case_from_dict
from flexfin.case.tables import PITCH_MIN_DEG
from flexfin.cli import app
from flexfin.fluid.discretization import steady_drag_coefficient
from flexfin.results.metrics import corrected_thrust

AT_REST = """\
# A rigid teardrop held (nearly) still: 1e-6 deg of pitch.
[motion]
pitch_amplitude_deg = 1e-6
[foil]
panels = 60
[solver]
steps_per_cycle = 20
max_cycles = 1
min_cycles = 1
"""

# Measured: Ct + Cd_disc = 4e-14 at 60 and 150 panels, teardrop and NACA
# 0012 (Cd_disc 4.2e-3 and 2.7e-4 at 60): the thrust of the 1e-6 deg motion
# itself (~ theta_0^2); the bound is 1e-7 of the teardrop's Cd_disc.
AT_REST_TOLERANCE = 1e-10


def at_rest(**foil):
    data = {"motion": {"pitch_amplitude_deg": PITCH_MIN_DEG},
            "foil": {"panels": 60, **foil},
            "solver": {"steps_per_cycle": 20, "max_cycles": 1, "min_cycles": 1}}
    return case_from_dict(data)


@pytest.mark.parametrize(("section", "thickness"), [("teardrop", 0.1), ("naca0012", 0.12)])
def test_a_run_at_rest_gives_minus_the_steady_drag_and_zero_corrected(section, thickness):
    result = flexfin.simulate(at_rest(section=section, thickness=thickness))
    m, drag = result.metrics, result.info["Cd_discretization"]
    assert drag == steady_drag_coefficient(section, thickness, 60)
    assert drag > 1e-4  # the check below means something
    assert abs(m["Ct"] + drag) < AT_REST_TOLERANCE
    assert abs(m["Ct_corrected"]) < AT_REST_TOLERANCE
    assert m["Ct_corrected"] == m["Ct"] + drag
    assert m["eta_corrected"] == pytest.approx(m["Ct_corrected"] / m["Cp"], rel=1e-15)


def test_the_corrected_efficiency_divides_by_the_same_power():
    out = corrected_thrust(ct=0.5, cp=2.0, drag=0.1)
    assert out == {"Ct_corrected": pytest.approx(0.6), "eta_corrected": pytest.approx(0.3)}
    assert math.isnan(corrected_thrust(0.5, 0.0, 0.1)["eta_corrected"])


def test_the_corrected_thrust_is_in_run_json_and_in_the_netcdf_metrics(tmp_path):
    case, out = tmp_path / "rest.toml", tmp_path / "rest.nc"
    case.write_text(AT_REST)
    result = CliRunner().invoke(app, ["run", str(case), "--json", "-o", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout.strip().splitlines()[-1])
    drag = steady_drag_coefficient("teardrop", 0.1, 60)
    assert data["Ct_corrected"] == pytest.approx(data["Ct"] + drag, abs=1e-15)
    assert abs(data["Ct_corrected"]) < AT_REST_TOLERANCE
    assert "eta_corrected" in data  # a number or null (with its reason) at rest
    with xr.open_dataset(out, engine="netcdf4") as ds:
        assert float(ds["metric_Ct_corrected"]) == data["Ct_corrected"]
        assert ds.attrs["metric_Ct_corrected"] == data["Ct_corrected"]
        assert "Cd_discretization" in ds["metric_Ct_corrected"].attrs["long_name"]
        assert "metric_eta_corrected" in ds
