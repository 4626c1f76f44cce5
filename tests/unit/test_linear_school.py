"""The linear model of a school ([[body]] tables, a [wall]; docs/bodies_linear.md): one body through the school's path
against the one-body model, two bodies far apart against the lone foil, a
mirrored pair, a wall against its mirrored twin, the sheet's closed-form
velocity and energy flux, the second-order means, the command line; and
(slow) the time domain at small amplitude.

Fast checks run 60-100 panels (a solve ~0.1-0.3 s); each compares the
model with itself by another path or with a case whose answer it knows.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.linear import solve_linear
from flexfin.linear.school import build_school
from flexfin.linear.school_flow import school_coordinates, school_transfer, wake_energy_flux
from flexfin.linear.school_means import mean_second_order
from flexfin.linear.wake import (
    planar_wake_potential,
    planar_wake_potential_discretized,
    planar_wake_velocity,
)

CHORD = 0.1
BASE = {"motion": {"frequency": 2.87, "pitch_amplitude_deg": 0.25}, "foil": {"panels": 80}}


def school(**tables):
    return case_from_dict({**BASE, **tables})


def solve(case):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve_linear(case)


@pytest.fixture(scope="module")
def lone():
    return solve(case_from_dict(BASE))


@pytest.fixture(scope="module")
def mirrored():
    """Side by side at y = +-h, h = c/2, the lower body pitching opposite
    (phase 180 deg): the reflection y -> -y maps one onto the other."""
    return solve(school(body=[{"x": 0.0, "y": 0.5 * CHORD},
                              {"x": 0.0, "y": -0.5 * CHORD, "motion": {"phase_deg": 180.0}}]))


# ---- the sheet -------------------------------------------------------------

def test_sheet_velocity_is_the_gradient_of_its_potential():
    points = np.array([[0.05, 0.013], [0.2, -0.02], [0.12, 0.001], [-0.1, 0.04]])
    kappa, h = np.array([3.0, 60.0 + 2.0j]), 1e-7
    vel = planar_wake_velocity(points, 0.1, kappa, 0.004)
    for axis in (0, 1):
        step = np.zeros(2)
        step[axis] = h
        fd = (planar_wake_potential(points + step, 0.1, kappa, 0.004)
              - planar_wake_potential(points - step, 0.1, kappa, 0.004)) / (2 * h)
        assert np.allclose(vel[..., axis], fd, rtol=1e-6, atol=1e-9)


def test_sheet_off_the_axis_is_the_shifted_sheet():
    points = np.array([[0.05, 0.03], [0.3, -0.01]])
    shifted = planar_wake_potential(points - [0.0, 0.02], 0.1, np.array([5.0, 0.0]))
    assert np.array_equal(planar_wake_potential(points, 0.1, np.array([5.0, 0.0]), 0.02), shifted)


def test_closed_form_sheet_over_its_own_stretch_is_the_discretized_sheet():
    """Points downstream of the sheet's start (a body behind another's
    trailing edge): the residue of the closed form (module docstring of
    flexfin.linear.wake) against the panel-by-panel sheet; the jump across
    the sheet is its strength there."""
    points = np.array([[0.3, 1e-5], [0.3, -1e-5], [0.3, 0.02], [0.3, -0.03], [0.05, 0.02]])
    kappa = np.array([50.0])
    closed = planar_wake_potential(points, 0.1, kappa)
    panels = planar_wake_potential_discretized(points, 0.1, kappa, 2.0, 2e-4)
    assert np.allclose(closed, panels, rtol=0, atol=2e-6)
    jump = np.exp(-50j * 0.2) * np.exp(-50 * 1e-5)
    assert closed[0, 0] - closed[0, 1] == pytest.approx(jump, abs=1e-5)


def test_energy_flux_of_one_sheet_is_the_one_body_formula():
    model = build_school(school(body=[{"x": 0.0, "y": 0.0}]))
    omega, strength = 2 * math.pi * 2.87, 1e-3 * (1 + 2j)
    expected = model.density * omega * abs(strength) ** 2 / 8
    assert wake_energy_flux(model, omega, np.array([strength])) == pytest.approx(expected,
                                                                                  rel=1e-12)


def test_mean_of_second_order_part_of_a_quadratic_form():
    """f(x) = x^T H x / 2 + b . x: mean f_2 = Re(xhat^H H xhat) / 4."""
    rng = np.random.default_rng(3)
    h = rng.normal(size=(4, 4))
    h = h + h.T
    b = rng.normal(size=4)
    xhat = rng.normal(size=4) + 1j * rng.normal(size=4)
    got = mean_second_order(lambda x: np.array([0.5 * x @ h @ x + b @ x]), np.ones(4), xhat)
    assert got[0] == pytest.approx(0.25 * np.real(np.conj(xhat) @ h @ xhat), rel=1e-9)


# ---- against known answers ---------------------------------------------------

def test_one_body_table_is_the_one_body_model(lone):
    """The same equations by another path (the school's Woodbury solve, its
    influence differenced over a whole system): measured 1e-10 relative."""
    res = solve(school(body=[{"x": 0.0, "y": 0.0}]))
    for key in ("Ct", "Cp", "eta", "Cp_fluid", "Ce_wake"):
        assert res.metrics[key] == pytest.approx(lone.metrics[key], rel=1e-8), key
    body = res.bodies[0]
    assert body["Ct"] == pytest.approx(lone.metrics["Ct"], rel=1e-8)
    for key in ("A", "A_star", "St", "Ct_prime", "Cp_prime"):
        assert body[key] == pytest.approx(lone.metrics[key], rel=1e-8), key
    assert abs(body["lift"] - lone.lift) <= 1e-8 * abs(lone.lift)
    assert abs(body["wake_strength"] - lone.wake_strength) <= 1e-8 * abs(lone.wake_strength)


def test_two_bodies_fifty_chords_apart_are_each_the_lone_foil(lone):
    res = solve(school(body=[{"x": 0.0, "y": 0.0}, {"x": 0.0, "y": 50 * CHORD}]))
    for body in res.bodies:
        for key in ("Ct", "Cp", "eta"):
            assert body[key] == pytest.approx(lone.metrics[key], rel=5e-3), key
        assert abs(body["Cl_mean"]) < 1e-3
    assert res.metrics["Ct"] == pytest.approx(2 * lone.metrics["Ct"], rel=5e-3)


def test_two_hinged_bodies_fifty_chords_apart_are_each_the_lone_hinged_foil():
    """Each body's hinge in the school's coupled passive-angle solve: far
    apart, each is the lone hinged foil of the one-body model (measured:
    2e-5 relative at 80 panels)."""
    hinge = [{"position": 0.4, "pi_k": 0.3}]
    lone_hinged = solve(case_from_dict({**BASE, "hinge": hinge}))
    res = solve(school(body=[{"x": 0.0, "y": 0.0, "hinge": hinge},
                             {"x": 0.0, "y": 50 * CHORD, "hinge": hinge}]))
    for body in res.bodies:
        for key in ("Ct", "Cp", "A_star"):
            assert body[key] == pytest.approx(lone_hinged.metrics[key], rel=5e-3), key


#: Relative tolerance of a symmetry on second-order means: their second
#: differences round at ~1e-16 / MEAN_STEP^2 (measured up to 7e-8, the
#: wall's Cl_mean against its twin's).
SECOND_ORDER_ROUNDING = 1e-6


def test_mirrored_pair_has_equal_thrust_and_opposite_lift(mirrored, lone):
    upper, lower = mirrored.bodies
    for key in ("Cp", "Ct_steady"):
        assert lower[key] == pytest.approx(upper[key], rel=1e-9), key
    for key in ("Ct", "Ct_pressure", "eta"):
        assert lower[key] == pytest.approx(upper[key], rel=SECOND_ORDER_ROUNDING), key
    assert abs(lower["lift"] + upper["lift"]) <= 1e-9 * abs(upper["lift"])
    assert lower["Cl_steady"] == pytest.approx(-upper["Cl_steady"], rel=1e-9)
    assert lower["Cl_mean"] == pytest.approx(-upper["Cl_mean"], rel=SECOND_ORDER_ROUNDING)
    # the thick foils attract at rest (the flow between them is faster) and
    # the pair interacts: +15 % thrust at this spacing (150 panels: +15.1 %)
    assert upper["Cl_steady"] < -0.02
    assert upper["Ct"] > 1.1 * lone.metrics["Ct"]


def test_wall_is_the_mirrored_twin(mirrored):
    """A foil h = c/2 above a wall against the upper foil of the pair 2 h
    apart, the lower its mirror image: the images are that twin."""
    res = solve(school(wall={"y": -0.5 * CHORD}, body=[{"x": 0.0, "y": 0.0}]))
    body, twin = res.bodies[0], mirrored.bodies[0]
    # first order: the images move with the body in one difference of the
    # sensitivities, the twin in its own (rounding ~1e-16 / FD_STEP; measured 1.6e-9)
    for key in ("Cp", "Cl_steady", "Ct_steady"):
        assert body[key] == pytest.approx(twin[key], rel=1e-8), key
    for key in ("Ct", "Ct_pressure", "eta", "Cl_mean"):
        assert body[key] == pytest.approx(twin[key], rel=SECOND_ORDER_ROUNDING), key
    assert abs(body["lift"] - twin["lift"]) <= 1e-8 * abs(twin["lift"])
    assert res.metrics["Ct"] == pytest.approx(twin["Ct"], rel=SECOND_ORDER_ROUNDING)


def test_a_foil_with_a_wall_and_no_body_table_is_at_the_origin():
    with_table = solve(school(wall={"y": -0.5 * CHORD}, body=[{"x": 0.0, "y": 0.0}]))
    plain = solve(school(wall={"y": -0.5 * CHORD}))
    assert plain.bodies[0]["Ct"] == pytest.approx(with_table.bodies[0]["Ct"], rel=1e-12)


def test_pressure_thrust_of_the_school_meets_its_energy_balance(lone):
    """The bodies' pressure thrusts sum to the school's energy-balance thrust
    with the lone foil's discretization ratio (80 panels: 1.118 for the lone
    foil; side by side 1.120, staggered 1.123): the second-order mean flow
    of the school is consistent with the first-order one."""
    ratio_lone = solve(school(body=[{"x": 0.0, "y": 0.0}])).info["thrust_pressure_sum_over_energy"]
    for tables in ([{"x": 0.0, "y": 0.0}, {"x": 0.0, "y": CHORD}],
                   [{"x": 0.0, "y": 0.0}, {"x": 2 * CHORD, "y": 0.3 * CHORD}]):
        ratio = solve(school(body=tables)).info["thrust_pressure_sum_over_energy"]
        assert ratio == pytest.approx(ratio_lone, rel=1e-2)


def test_velocity_formulation_is_the_potential_one_where_both_hold(monkeypatch):
    """A sheet enters a body it crosses by its normal velocity there (the
    velocity formulation); forced on a pair it does not cross (the leader's
    sheet 0.25 c below the follower; its second-order displacement kept to
    the end, as for a sheet that crosses nothing) it must give the potential
    formulation's flow: measured at 80 / 160 panels, Cp 2.7e-6 / 2.8e-6,
    Ct 2.6e-4 / 1.8e-5, Cl_mean 8.7e-3 / 5.5e-3 relative (the panels'
    Green identity for the sheet's field is not exact)."""
    import flexfin.linear.school as school_model
    import flexfin.linear.school_means as means

    case = school(body=[{"x": 0.0, "y": 0.0}, {"x": 2 * CHORD, "y": 0.3 * CHORD}])
    plain = solve(case)
    monkeypatch.setattr(school_model, "find_crossings",
                        lambda bodies: (school_model.Crossing(sheet=0, body=1, at_te=False),)
                        if len(bodies) == 2 else ())
    monkeypatch.setattr(means, "crossing_window", lambda model, sheet: np.ones(sheet.x.size))
    forced = solve(case)
    for a, b in zip(plain.bodies, forced.bodies):
        assert b["Cp"] == pytest.approx(a["Cp"], rel=1e-5)
        assert b["Ct"] == pytest.approx(a["Ct"], rel=1e-3)
        assert b["Cl_mean"] == pytest.approx(a["Cl_mean"], rel=2e-2)


def test_in_line_tandem_takes_the_leaders_sheet_through_the_follower():
    """The leader's sheet line crosses the follower (velocity formulation);
    the in-line pair is symmetric (zero mean lift) and its first-order flow
    is continuous with a pair offset by 1e-3 c (the sheet then leaves the
    follower through its lower side, not between its trailing-edge points)."""
    inline = solve(school(body=[{"x": 0.0, "y": 0.0}, {"x": 2 * CHORD, "y": 0.0}]))
    offset = solve(school(body=[{"x": 0.0, "y": 0.0}, {"x": 2 * CHORD, "y": 1e-4}]))
    for a, b in zip(inline.bodies, offset.bodies):
        assert a["Cp"] == pytest.approx(b["Cp"], rel=2e-2)
        assert abs(a["Cl_mean"]) < 1e-9
    follower = inline.bodies[1]
    assert follower["Cp"] < inline.bodies[0]["Cp"]  # it takes energy from the leader's wake


def test_lone_correction_scales_and_falls_back_to_the_difference():
    from flexfin.linear.school_result import LoneCorrection

    assert LoneCorrection(energy=0.95, pressure=1.0).apply(2.0) == pytest.approx(1.9)
    # a lone thrust near its change of sign: the ratio is ill-conditioned
    near_zero = LoneCorrection(energy=1e-6, pressure=2e-5)
    assert near_zero.apply(3e-3) == pytest.approx(3e-3 - 1.9e-5)


def test_phase_only_moves_the_drive():
    """A body's phase multiplies its drive by e^{i phase}: the transfer is
    the same for any phase (one model, all phases)."""
    case = school(body=[{"x": 0.0, "y": 0.0}, {"x": 0.0, "y": CHORD, "motion": {"phase_deg": 90}}])
    model = build_school(case)
    transfer = school_transfer(model, np.array([2 * math.pi * 2.87]))
    g = school_coordinates(model, transfer)[0]
    plain = build_school(school(body=[{"x": 0.0, "y": 0.0}, {"x": 0.0, "y": CHORD}])).drive()
    assert np.allclose(g[2:], plain[2:] * 1j, rtol=1e-14)
    assert np.allclose(g[:2], plain[:2], rtol=1e-14)


def test_phase_map_equals_the_solves_at_each_phase():
    """school_map's four evaluations per place give each phase's solve
    (the means are quadratic forms of g): measured 1e-9 relative."""
    from flexfin.linear.school_map import school_map

    case = school(body=[{"x": 0.0, "y": 0.0}, {"x": 0.0, "y": CHORD}])
    ds = school_map(case, body=1, y=[CHORD], phase_deg=[0.0, 120.0])
    for phase in (0.0, 120.0):
        res = solve(school(body=[{"x": 0.0, "y": 0.0},
                                 {"x": 0.0, "y": CHORD, "motion": {"phase_deg": phase}}]))
        point = ds.sel(phase_deg=phase).isel(place=0)
        for i, body in enumerate(res.bodies):
            for key in ("Ct", "Cp", "Cl_mean"):
                assert float(point[f"{key}_{i}"]) == pytest.approx(body[key], rel=1e-6), key
        assert float(point["Ct"]) == pytest.approx(res.metrics["Ct"], rel=1e-6)
        assert float(point["Ct_energy"]) == pytest.approx(res.metrics["Ct_energy"], rel=1e-6)


def test_a_school_refuses_what_the_model_cannot_represent():
    from flexfin.errors import CaseError
    from flexfin.linear import build_model, linear_map

    with pytest.raises(CaseError, match=r"body\[1\]\.foil\.section"):
        solve(school(body=[{"x": 0.0, "y": 0.0},
                           {"x": 0.0, "y": CHORD, "foil": {"section": "naca2412"}}]))
    pair = school(body=[{"x": 0.0, "y": 0.0}, {"x": 0.0, "y": CHORD}])
    for call in (lambda: build_model(pair), lambda: linear_map(pair, frequency=[2.0, 3.0])):
        with pytest.raises(CaseError, match="school's linear model"):
            call()


# ---- the command line ------------------------------------------------------

def test_linear_command_prints_a_line_per_body(tmp_path):
    from typer.testing import CliRunner

    from flexfin.cli.app import app

    path = tmp_path / "pair.toml"
    path.write_text(
        "[motion]\nfrequency = 2.87\npitch_amplitude_deg = 0.25\n[foil]\npanels = 60\n"
        "[[body]]\nx = 0.0\ny = 0.05\n[[body]]\nx = 0.0\ny = -0.05\n[body.motion]\n"
        "phase_deg = 180.0\n")
    runner = CliRunner()
    table = runner.invoke(app, ["linear", str(path)])
    assert table.exit_code == 0, table.output
    assert "each body" in table.output and "Cl_steady" in table.output
    out = runner.invoke(app, ["linear", str(path), "--json", "-o", str(tmp_path / "pair.nc")])
    assert out.exit_code == 0, out.output
    data = json.loads(out.output.strip().splitlines()[-1])
    assert len(data["bodies"]) == 2 and data["bodies"][1]["y"] == -0.05
    assert data["bodies"][0]["Ct"] == pytest.approx(data["bodies"][1]["Ct"], rel=1e-9)
    assert data["Ct"] == pytest.approx(sum(b["Ct"] for b in data["bodies"]), rel=1e-9)
    assert data["Ct_energy"] == pytest.approx(data["Ct"], rel=1e-2)
    import xarray as xr

    with xr.open_dataset(tmp_path / "pair.nc", engine="netcdf4") as ds:
        assert ds["body_Ct"].shape == (2,) and ds.attrs["n_bodies"] == 2
