"""flexfin optimize: the search finds what a dense grid finds
with fewer evaluations, is reproducible and resumable, writes a folder that
flexfin run takes, and refuses bad input in one line (exit 2)."""

from __future__ import annotations

import json
import math
import types
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import flexfin
from flexfin.cli import app
from flexfin.linear import build_model, linear_metrics, solve_linear
from flexfin.optimize import InfeasibleError, OptimizeError, OptimizeWarning, optimize

# The linear model's per-evaluation LinearRangeWarning (outside its range of
# validity, docs/linear.md) is not what these tests look at.
pytestmark = pytest.mark.filterwarnings("ignore::flexfin.errors.LinearRangeWarning")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BASE = str(EXAMPLES / "one_hinge.toml")
COARSE = {"foil": {"panels": 60}}


def one_hinge_spec(**optimizer):
    return {"name": "t", "base": BASE, "set": COARSE,
            "variable": [{"name": "lambda", "key": "hinge[0].position", "min": 0.0, "max": 0.8},
                         {"name": "pi_k", "key": "hinge[0].pi_k", "min": 0.05, "max": 1.0}],
            "objective": {"maximize": "eta_actuator", "constraints": ["Ct >= 1.0"]},
            "optimizer": {"model": "linear", "budget": 60, "seed": 3} | optimizer}


def summary_of(ds):
    return json.loads(ds.attrs["summary_json"])


# --------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------

def test_one_hinge_optimum_matches_the_dense_grid_with_fewer_evaluations(tmp_path):
    """max eta_actuator subject to Ct >= 1 over (lambda, Pi_k), linear model:
    a 13 x 16 grid (208 cases) over the paper study's range against a
    search of 150 evaluations; the search must reach the grid's best
    feasible value to 1 % (it may beat it: the grid is discrete)."""
    from flexfin._blas import one_blas_thread
    from flexfin.linear.model import restructured

    base = flexfin.load_case(BASE).with_updates({"foil.panels": 60})
    best_grid = -math.inf
    for lam in np.linspace(0.0, 0.8, 13):
        model = None  # one panel model per hinge place: Pi_k changes the spring alone
        for pi_k in np.linspace(0.05, 1.0, 16):
            case = base.with_updates({"hinge[0].position": float(lam),
                                      "hinge[0].pi_k": float(pi_k)})
            with one_blas_thread():  # as linear_metrics builds its model: the same numbers
                model = build_model(case) if model is None else restructured(model, case)
                m = linear_metrics(case, solve_linear(case, model))
            if m["Ct"] >= 1.0:
                best_grid = max(best_grid, m["eta_actuator"])
    ds = optimize(one_hinge_spec(budget=150), tmp_path / "o", figures=False)
    best = summary_of(ds)["best"]["metrics"]
    assert ds.sizes["evaluation"] <= 150 < 13 * 16
    assert best["Ct"] >= 1.0
    assert best["eta_actuator"] >= 0.99 * best_grid, (best["eta_actuator"], best_grid)


def test_a_seeded_search_is_reproducible_and_the_seed_matters(tmp_path):
    a = optimize(one_hinge_spec(), tmp_path / "a", figures=False)
    b = optimize(one_hinge_spec(), tmp_path / "b", figures=False)
    c = optimize(one_hinge_spec(seed=4), tmp_path / "c", figures=False)
    for name in ("lambda", "pi_k", "Ct", "eta_actuator"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    assert not np.array_equal(a["lambda"].values[:20], c["lambda"].values[:20])
    assert summary_of(a)["best"] == summary_of(b)["best"]


def test_a_killed_search_resumes_from_its_journal(tmp_path):
    """A rerun reuses every evaluation in the folder; a journal cut short
    (a kill mid-line) costs only the lost evaluations, and the history is
    the same."""
    folder = tmp_path / "o"
    first = optimize(one_hinge_spec(), folder, figures=False)
    again = optimize(one_hinge_spec(), folder, figures=False)
    assert summary_of(again)["evaluations"]["run"]["linear"] == 0
    journal = folder / "evaluations.jsonl"
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:25]) + "\n" + lines[25][:40])  # killed mid-write
    resumed = optimize(one_hinge_spec(), folder, figures=False)
    ran = summary_of(resumed)["evaluations"]["run"]["linear"]
    assert ran == len(lines) - 25
    np.testing.assert_array_equal(first["eta_actuator"].values, resumed["eta_actuator"].values)


def test_the_folder_holds_a_runnable_best_case_and_the_summary(tmp_path):
    folder = tmp_path / "o"
    ds = optimize(one_hinge_spec(), folder)
    info = json.loads((folder / "summary.json").read_text())
    case = flexfin.load_case(folder / "best.toml")
    assert case.hinges[0].position == pytest.approx(info["best"]["variables"]["lambda"], abs=0)
    assert case.hinge_pi_k[0] == pytest.approx(info["best"]["variables"]["pi_k"], rel=1e-12)
    # the best case really gives the reported metrics
    m = linear_metrics(case)
    assert m["eta_actuator"] == pytest.approx(info["best"]["metrics"]["eta_actuator"], rel=1e-9)
    i = int(np.nanargmax(np.where(ds.feasible.values, ds.eta_actuator.values, np.nan)))
    assert ds.eta_actuator.values[i] == pytest.approx(m["eta_actuator"], rel=1e-9)
    for name in ("history.nc", "front.png", "deflection.png", "optimize.toml", "base.toml"):
        assert (folder / name).is_file(), name
    assert flexfin.open_result  # the history re-opens as a Dataset
    import xarray as xr

    with xr.open_dataset(folder / "history.nc", engine="netcdf4") as h:
        assert h.sizes["evaluation"] == ds.sizes["evaluation"]


def test_pareto_front_is_nondominated_and_spans_both_optima(tmp_path):
    spec = one_hinge_spec(budget=160, pareto_points=3)
    spec["objective"] = {"pareto": ["Ct", "eta_actuator"], "constraints": ["Ct >= 0.2"]}
    ds = optimize(spec, tmp_path / "o", figures=False)
    front = summary_of(ds)["front"]
    pts = np.array([[f["metrics"]["Ct"], f["metrics"]["eta_actuator"]] for f in front])
    assert len(front) >= 4
    assert np.all(pts[:, 0] >= 0.2)
    for i, p in enumerate(pts):  # no front point beats another in both
        others = np.delete(pts, i, axis=0)
        assert not np.any(np.all(others >= p, axis=1) & np.any(others > p, axis=1))
    feasible = ds.feasible.values
    assert pts[:, 0].max() == pytest.approx(np.nanmax(ds.Ct.values[feasible]), rel=1e-12)
    assert pts[:, 1].max() == pytest.approx(np.nanmax(ds.eta_actuator.values[feasible]),
                                            rel=1e-12)


def test_graded_beam_table_points_and_an_integer_key(tmp_path):
    """beam.table[i] sets one control point's EI ratio; beam.hinges is an
    integer variable (rounded)."""
    base = flexfin.load_case(BASE).to_dict()
    del base["hinge"]
    base["foil"]["panels"] = 60
    base["beam"] = {"start": 0.2, "hinges": 3, "S": 0.5, "profile": "table",
                    "table": [[0.2, 1.0], [0.6, 1.0], [1.0, 1.0]]}
    spec = {"base": base,
            "variable": [{"key": "beam.table[1]", "min": 0.2, "max": 2.0},
                         {"key": "beam.table[2]", "min": 0.2, "max": 2.0},
                         {"key": "beam.hinges", "min": 2, "max": 4}],
            "objective": {"maximize": "Ct"}, "optimizer": {"budget": 30, "seed": 1}}
    ds = optimize(spec, tmp_path / "o", figures=False)
    assert set(np.unique(ds.beam_hinges.values)) <= {2.0, 3.0, 4.0}
    best = summary_of(ds)["best"]
    case = flexfin.load_case(tmp_path / "o" / "best.toml")
    assert case.beam.table[1][1] == best["variables"]["beam_table1"]
    assert case.beam.table[2][1] == best["variables"]["beam_table2"]
    assert case.beam.hinges == best["variables"]["beam_hinges"]


# --------------------------------------------------------------------------
# Linear then nonlinear (coarse time-domain runs: seconds)
# --------------------------------------------------------------------------

def test_linear_optima_are_confirmed_by_the_time_domain_solver(tmp_path):
    spec = one_hinge_spec(model="linear-then-nonlinear", confirm=2, refine=1, budget=40)
    spec["set"] = {"foil": {"panels": 40}, "solver": {"steps_per_cycle": 20, "max_cycles": 2,
                                                      "min_cycles": 1}}
    spec["objective"] = {"maximize": "eta_actuator", "constraints": ["Ct >= 0.3"]}
    folder = tmp_path / "o"
    ds = optimize(spec, folder, workers=0, figures=False)
    info = summary_of(ds)
    pairs = info["confirmations"]
    # round 1: 2 best + a stencil of 2 per variable around the best; round 2: 2 more
    assert 4 <= len(pairs) <= 2 + 4 + 2
    assert (ds.phase.values == "stencil").sum() >= 2
    for pair in pairs:
        lin, non = pair["linear"], pair["nonlinear"]
        diff = pair["relative_difference_linear_minus_nonlinear"]
        assert diff["Ct"] == pytest.approx((lin["Ct"] - non["Ct"]) / abs(non["Ct"]), rel=1e-12)
    assert info["best"]["model"] == "nonlinear"
    assert len(list((folder / "cases").glob("case-*.nc"))) == len(pairs)
    assert (ds.model.values == "nonlinear").sum() == len(pairs)
    again = optimize(spec, folder, workers=0, figures=False)
    assert summary_of(again)["evaluations"]["run"] == {"linear": 0, "nonlinear": 0}


# --------------------------------------------------------------------------
# Warnings and bad input
# --------------------------------------------------------------------------

def test_eta_on_massive_passive_parts_warns(tmp_path):
    spec = one_hinge_spec(budget=20)
    spec["objective"] = {"maximize": "eta"}
    with pytest.warns(OptimizeWarning, match="eta_actuator"):
        optimize(spec, None, figures=False)
    spec["set"] = COARSE | {"foil": {"panels": 60, "density": 1.0}}  # rho_s = rho / 1000
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", OptimizeWarning)
        optimize(spec, None, figures=False)


def test_infeasible_constraints_are_reported_with_the_closest_point(tmp_path):
    spec = one_hinge_spec(budget=20)
    spec["objective"]["constraints"] = ["Ct >= 1000"]
    with pytest.raises(InfeasibleError, match=r"no design met the constraints \(Ct >= 1000\)"
                       r" in 20 evaluations; the closest \(linear\): lambda = .*Ct = "):
        optimize(spec, tmp_path / "o", figures=False)
    info = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert info["feasible"] is False and info["closest"]["metrics"]["Ct"] > 0


def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "opt.toml"
    path.write_text(f'base = "{BASE}"\n' + text)
    return path


GOOD_VARIABLE = '[[variable]]\nkey = "hinge[0].pi_k"\nmin = 0.1\nmax = 0.5\n'
GOOD_OBJECTIVE = '[objective]\nmaximize = "eta_actuator"\n'


@pytest.mark.parametrize("text, message", [
    ('[[variable]]\nkey = "hinge[0].pii"\nmin = 0.1\nmax = 0.5\n' + GOOD_OBJECTIVE,
     "unknown key 'pii'"),
    ('[[variable]]\nkey = "foil.colour"\nmin = 0.1\nmax = 0.5\n' + GOOD_OBJECTIVE,
     "unknown key 'colour'"),
    ('[[variable]]\nkey = "hinge[0].position"\nmin = 0.1\nmax = 1.2\n' + GOOD_OBJECTIVE,
     "max = 1.2 is outside what the key allows"),
    ('[[variable]]\nkey = "hinge[0].pi_k"\nmin = -1\nmax = 0.5\n' + GOOD_OBJECTIVE,
     "min = -1 is outside what the key allows"),
    ('[[variable]]\nkey = "hinge[0].pi_k"\nmin = 0.5\nmax = 0.1\n' + GOOD_OBJECTIVE,
     "min = 0.5 must be < max = 0.1"),
    ('[[variable]]\nkey = "solver.core_radius"\nmin = 0.01\nmax = 0.1\n' + GOOD_OBJECTIVE,
     "the linear model does not represent solver.core_radius"),
    ('[[variable]]\nkey = "foil.section"\nmin = 0.01\nmax = 0.1\n' + GOOD_OBJECTIVE,
     "is not a number"),
    (GOOD_VARIABLE + '[objective]\nmaximize = "speed"\n', "unknown metric 'speed'"),
    (GOOD_VARIABLE + '[objective]\nmaximize = "Ct"\nconstraints = ["Ct > 1"]\n',
     "must read METRIC >= NUMBER"),
    (GOOD_VARIABLE + '[objective]\nmaximize = "Ct"\nminimize = "Cp"\n', "exactly one of"),
    (GOOD_VARIABLE + GOOD_OBJECTIVE + '[optimizer]\nmodel = "quantum"\n', "optimizer.model"),
    (GOOD_VARIABLE + GOOD_OBJECTIVE + '[optimizer]\nbudget = 2\n', "budget"),
    (GOOD_VARIABLE + GOOD_OBJECTIVE + 'colour = 1\n', "colour"),
    (GOOD_OBJECTIVE, "variable: required key"),
    (GOOD_VARIABLE + GOOD_VARIABLE + GOOD_OBJECTIVE, "given twice"),
    ('[[variable]]\nkey = "hinge[*].pi_k"\nmin = 0.1\nmax = 0.5\n' + GOOD_VARIABLE
     + GOOD_OBJECTIVE, "set the same case value"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, text, message):
    path = _write(tmp_path, text)
    result = CliRunner().invoke(app, ["optimize", str(path), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    assert message in lines[0], lines[0]
    with pytest.raises(OptimizeError):
        optimize(path, tmp_path / "api")


def test_cli_infeasible_exits_2_naming_the_closest_design(tmp_path):
    path = _write(tmp_path, GOOD_VARIABLE + '[objective]\nmaximize = "eta_actuator"\n'
                  'constraints = ["Ct >= 1000"]\n[optimizer]\nbudget = 10\n'
                  '[set]\nfoil = { panels = 60 }\n')
    result = CliRunner().invoke(app, ["optimize", str(path), "-o", str(tmp_path / "o"),
                                      "--no-figures"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "the closest (linear): hinge0_pi_k = " in lines[0]


def test_cli_runs_and_reports_the_optimum(tmp_path):
    path = _write(tmp_path, GOOD_VARIABLE + GOOD_OBJECTIVE + '[optimizer]\nbudget = 20\n'
                  '[set]\nfoil = { panels = 60 }\n')
    result = CliRunner().invoke(app, ["optimize", str(path), "-o", str(tmp_path / "o"),
                                      "--no-figures"])
    assert result.exit_code == 0, result.output
    assert "best design (linear model):" in result.output and "hinge0_pi_k = " in result.output
    assert (tmp_path / "o" / "best.toml").is_file()


def test_two_set_keys_that_reach_one_case_value_are_refused(tmp_path):
    """As in a sweep file: [set] "hinge[*].pi_k" and "hinge[0].pi_k" would
    leave one of them silently overridden."""
    from flexfin.optimize.problem import resolve_base
    from flexfin.optimize.spec import OptimizeError
    from flexfin.sweep.plan import base_case

    spec = types.SimpleNamespace(base={"hinge": [{"position": 0.4, "pi_k": 0.3}]},
                                 set={"hinge[*].pi_k": 0.2, "hinge[0].pi_k": 0.5})
    with pytest.raises(OptimizeError, match=r"\[set\]: sets the same case value twice"):
        resolve_base(spec, "opt.toml", tmp_path)
    spec.set = {"hinge[0].pi_k": 0.5}
    assert base_case(spec, tmp_path, ValueError).hinge[0].pi_k == 0.5
