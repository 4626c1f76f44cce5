"""flexfin optimize against the time-domain solver (slow): on the
one-hinge family the staged search (linear model, then the time-domain
solver on its best designs, corrected linear rounds) reaches the best point
of the paper study's grid (5 lambdas x 12 Pi_k = 60 time-domain cases,
docs/studies/design.md, docs/figures/figures_data.json) within 1 % with fewer
time-domain runs than the grid has, and every linear optimum it confirms is
reported with its difference from the time-domain solver."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexfin.optimize import optimize

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "docs" / "figures" / "figures_data.json"
BASE = str(ROOT / "examples" / "one_hinge.toml")

pytestmark = pytest.mark.slow


def paper_grid():
    """(Ct, eta_actuator) of the landed one-hinge study, (5 x 12) each."""
    data = json.loads(STUDY.read_text())
    curves = data["one_hinge"]["curves"]
    ct = np.array([curves[k]["Ct"] for k in curves])
    eta_act = ct / np.array([curves[k]["Cp_actuator"] for k in curves])
    return ct, eta_act


def spec(objective, **optimizer):
    return {"name": "v", "base": BASE,
            "variable": [{"name": "lambda", "key": "hinge[0].position", "min": 0.0, "max": 0.8},
                         {"name": "pi_k", "key": "hinge[0].pi_k", "min": 0.05, "max": 1.0}],
            "objective": objective,
            # budget 840 = 4 rounds x 200 linear + 12 stencil + at most 28
            # time-domain runs (docs/optimize.md, "Budget"): 200 a round
            "optimizer": {"model": "linear-then-nonlinear", "budget": 840, "seed": 1,
                          "confirm": 4, "refine": 3} | optimizer}


def _check_reported_differences(info):
    for pair in info["confirmations"]:
        if pair["nonlinear_status"] != "done":
            continue
        lin, non = pair["linear"], pair["nonlinear"]
        diff = pair["relative_difference_linear_minus_nonlinear"]
        for key in ("Ct", "eta_actuator"):
            assert diff[key] == pytest.approx((lin[key] - non[key]) / abs(non[key]), rel=1e-9)


def test_max_thrust_reaches_the_paper_grids_best_with_fewer_runs(tmp_path):
    ct, _ = paper_grid()
    ds = optimize(spec({"maximize": "Ct"}), tmp_path / "o", workers=2, figures=False)
    info = json.loads(ds.attrs["summary_json"])
    runs = info["evaluations"]["run"]["nonlinear"]
    assert info["best"]["model"] == "nonlinear"
    assert runs < ct.size, runs
    assert info["best"]["metrics"]["Ct"] >= 0.99 * ct.max(), (info["best"], ct.max())
    _check_reported_differences(info)


def test_efficiency_at_required_thrust_beats_the_paper_grid(tmp_path):
    """max eta_actuator subject to Ct >= 1: the confirmed optimum meets the
    constraint in the time domain and is at least the grid's best feasible
    design (to 1 %)."""
    ct, eta_act = paper_grid()
    best_grid = eta_act[ct >= 1.0].max()
    objective = {"maximize": "eta_actuator", "constraints": ["Ct >= 1.0"]}
    ds = optimize(spec(objective), tmp_path / "o", workers=2, figures=False)
    info = json.loads(ds.attrs["summary_json"])
    best = info["best"]
    assert best["model"] == "nonlinear" and best["metrics"]["Ct"] >= 1.0
    assert info["evaluations"]["run"]["nonlinear"] < ct.size
    assert best["metrics"]["eta_actuator"] >= 0.99 * best_grid, (best, best_grid)
    _check_reported_differences(info)
    # the linear model overstates eta_actuator at 5 deg: reported, not hidden
    diffs = [p["relative_difference_linear_minus_nonlinear"]["eta_actuator"]
             for p in info["confirmations"] if p["nonlinear_status"] == "done"]
    assert diffs and min(diffs) > 0
