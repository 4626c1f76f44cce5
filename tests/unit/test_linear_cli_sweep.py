"""The linear model from the command line (``flexfin linear``, ``flexfin
modes``) and in sweeps (``solver = "linear"``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from flexfin.case import load_case
from flexfin.cli import app
from flexfin.linear import modes, solve_linear
from flexfin.results.result import METRIC_KEYS
from flexfin.sweep import SweepError, plan_sweep, run_sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ONE_HINGE = str(EXAMPLES / "one_hinge.toml")


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def last_json(result) -> dict:
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_linear_prints_the_run_metrics_and_the_hinge_response(tmp_path):
    result = invoke("linear", ONE_HINGE, "--json", "-o", tmp_path / "lin.nc")
    assert result.exit_code == 0, result.output
    data = last_json(result)
    expected = solve_linear(load_case(ONE_HINGE))
    for key in METRIC_KEYS:
        assert data[key] == pytest.approx(expected.metrics[key], rel=1e-12)
    assert data["hinge0_amplitude_deg"] == pytest.approx(expected.hinges[0].amplitude_deg)
    # 5 deg is far outside the linear range (docs/linear.md, Range of validity)
    assert data["warnings"] == list(expected.warnings) and expected.warnings
    assert (tmp_path / "lin.nc").is_file()


def test_modes_give_the_resonant_pi_k_of_each_mode():
    case = EXAMPLES / "two_hinges.toml"
    result = invoke("modes", case, "--json")
    assert result.exit_code == 0, result.output
    data = last_json(result)
    expected = modes(load_case(case)).as_dict()
    assert len(data["modes"]) == 2 and not data["vacuum"]
    for got, want in zip(data["modes"], expected["modes"]):
        assert got["resonant_pi_k"] == pytest.approx(want["resonant_pi_k"])
        assert 0 < got["damping_ratio"] < 1


def test_modes_of_a_beam_plate_list_its_modes_without_a_resonant_pi_k():
    """An 8-hinge [beam] (EI ~ (1 - x)^2, S = 150): the mode search once
    raised a traceback (a stiff-end trial frequency far beyond the linear
    wake's range). Its springs follow from EI(x), so no Pi_k is searched.
    The first mode: f1 = 3.318 Hz at S = 100 (docs/studies/graded.md, the profile
    table) scaled by sqrt(150 / 100) for the fluid-dominated plate."""
    result = invoke("modes", EXAMPLES / "graded_plate.toml", "--json")
    assert result.exit_code == 0, result.output
    data = last_json(result)
    assert len(data["modes"]) == 8
    assert all(m["resonant_pi_k"] is None for m in data["modes"])
    first = data["modes"][0]
    assert first["natural_frequency"] == pytest.approx(3.318 * (150 / 100) ** 0.5, rel=0.01)
    assert 0 < first["damping_ratio"] < 0.2


def test_vacuum_modes_are_the_structure_s_own():
    from flexfin.foil.geometry import build_foil
    from flexfin.structure.chain import make_chain

    case = load_case(EXAMPLES / "two_hinges.toml")
    data = last_json(invoke("modes", EXAMPLES / "two_hinges.toml", "--vacuum", "--json"))
    geometry = build_foil(case.foil.chord, case.foil.section, case.foil.thickness,
                          case.foil.panels, tuple(h.position for h in case.hinges))
    np.testing.assert_allclose([m["natural_frequency"] for m in data["modes"]],
                               make_chain(case, geometry).vacuum_frequencies(), rtol=1e-9)


def test_a_rigid_foil_has_no_modes():
    result = invoke("modes", EXAMPLES / "baseline.toml")
    assert result.exit_code == 2 and "no modes" in result.output


LINEAR_SWEEP = {"name": "lin", "base": ONE_HINGE, "solver": "linear",
                "axis": [{"key": "hinge[0].pi_k", "values": [0.2, 0.3]},
                         {"key": "hinge[0].position", "values": [0.0, 0.8]}]}


def test_a_linear_sweep_gives_what_the_linear_model_gives(tmp_path):
    ds = run_sweep(LINEAR_SWEEP, tmp_path / "lin", workers=0, progress=False)
    base = load_case(ONE_HINGE)
    for i, pi_k in enumerate([0.2, 0.3]):
        for j, lam in enumerate([0.0, 0.8]):
            case = base.with_updates({"hinge[0].pi_k": pi_k, "hinge[0].position": lam})
            want = solve_linear(case).metrics
            assert float(ds["A_star"][i, j]) == pytest.approx(want["A_star"], rel=1e-12)
            assert float(ds["Ct"][i, j]) == pytest.approx(want["Ct"], rel=1e-12)
    assert "deflection_amplitude_0" in ds and float(ds["steps"].max()) == 0


def test_linear_and_nonlinear_results_of_a_case_never_share_a_file(tmp_path):
    linear = plan_sweep(LINEAR_SWEEP)
    nonlinear = plan_sweep({k: v for k, v in LINEAR_SWEEP.items() if k != "solver"})
    assert {c.id for c in linear.cases}.isdisjoint({c.id for c in nonlinear.cases})
    run_sweep(LINEAR_SWEEP, tmp_path / "lin", workers=0, progress=False)
    with pytest.raises(SweepError, match="another sweep"):
        run_sweep({k: v for k, v in LINEAR_SWEEP.items() if k != "solver"}, tmp_path / "lin",
                  workers=0, progress=False)


def test_an_unknown_solver_is_refused():
    with pytest.raises(SweepError, match="solver"):
        plan_sweep(LINEAR_SWEEP | {"solver": "spectral"})
