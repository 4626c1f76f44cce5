"""``[optimizer] budget`` is a hard limit on evaluations for every model
(counted in history.nc and in the journal, independently of the counter
that enforces it); the progress bar; the summary in words."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexfin.optimize import OptimizeError, load_problem, optimize
from flexfin.optimize.budget import Budget, BudgetSpent, plan_budget
from flexfin.optimize.report import summary_lines, variable_unit

# The linear model's per-evaluation LinearRangeWarning (outside its range of
# validity, docs/linear.md) is not what these tests look at.
pytestmark = pytest.mark.filterwarnings("ignore::flexfin.errors.LinearRangeWarning")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BASE = str(EXAMPLES / "one_hinge.toml")
# coarse time-domain runs (about a second each): what the limit needs, not accuracy
COARSE_TD = {"foil": {"panels": 40}, "solver": {"steps_per_cycle": 20, "max_cycles": 2,
                                               "min_cycles": 1}}


def spec(n_vars: int = 1, constraints=("Ct >= 0.3",), **optimizer) -> dict:
    variables = [{"name": "pi_k", "key": "hinge[0].pi_k", "min": 0.05, "max": 1.0},
                 {"name": "lam", "key": "hinge[0].position", "min": 0.1, "max": 0.8}]
    return {"name": "b", "base": BASE, "set": {"foil": {"panels": 40}},
            "variable": variables[:n_vars],
            "objective": {"maximize": "eta_actuator", "constraints": list(constraints)},
            "optimizer": {"model": "linear", "seed": 2} | optimizer}


def counted(ds, folder: Path) -> dict[str, int]:
    """Evaluations per model as history.nc lists them (every design asked)."""
    models = [str(m) for m in ds.model.values]
    journal = (folder / "evaluations.jsonl").read_text().splitlines()
    assert len(journal) <= len(models)  # the journal holds the ones run, each once
    return {m: models.count(m) for m in ("linear", "nonlinear")}


@pytest.mark.parametrize("budget", [10, 19, 37])
def test_linear_search_never_exceeds_its_budget(tmp_path, budget):
    ds = optimize(spec(budget=budget), tmp_path / "o", figures=False)
    n = counted(ds, tmp_path / "o")
    assert n["linear"] <= budget and n["nonlinear"] == 0
    # a generation is 10 designs: DE spends every whole generation the budget holds
    assert n["linear"] == budget // 10 * 10


def test_pareto_runs_share_the_budget(tmp_path):
    s = spec(budget=85, pareto_points=2)
    s["objective"] = {"pareto": ["Ct", "eta_actuator"], "constraints": ["Ct >= 0.1"]}
    ds = optimize(s, tmp_path / "o", figures=False)
    assert counted(ds, tmp_path / "o")["linear"] <= 85   # 4 runs of <= 21 each
    assert set(int(r) for r in ds.run.values) <= {0, 1, 2, 3}


def test_nonlinear_search_never_exceeds_its_budget(tmp_path):
    s = spec(budget=12, model="nonlinear")
    s["set"] = COARSE_TD
    ds = optimize(s, tmp_path / "o", workers=0, figures=False)
    n = counted(ds, tmp_path / "o")
    assert n == {"linear": 0, "nonlinear": 10}      # one population; 12 < 2 generations
    assert len(list((tmp_path / "o" / "cases").glob("case-*.nc"))) <= 12


def test_linear_then_nonlinear_splits_and_keeps_the_budget(tmp_path):
    s = spec(n_vars=1, budget=40, model="linear-then-nonlinear", confirm=2, refine=1)
    s["set"] = COARSE_TD
    problem, _ = load_problem(s)
    plan = plan_budget(problem)
    # confirm (refine + 1) + 2 n refine = 2 x 2 + 2 x 1 x 1 = 6 time-domain runs
    assert plan.limits == {"nonlinear": 6, "linear": 34}
    assert plan.run_share == (34 - 2) // 2
    ds = optimize(s, tmp_path / "o", workers=0, figures=False)
    n = counted(ds, tmp_path / "o")
    assert n["nonlinear"] <= 6 and n["linear"] <= 34 and sum(n.values()) <= 40
    assert n["nonlinear"] >= 2


def test_the_one_hinge_example_split():
    problem, _ = load_problem(EXAMPLES / "optimize_one_hinge.toml")
    plan = plan_budget(problem)
    total = problem.spec.optimizer.budget
    assert plan.limits["nonlinear"] == 3 * 3 + 2 * 2 * 2
    assert plan.limits["linear"] + plan.limits["nonlinear"] == total
    assert plan.rounds * plan.run_share + 2 * 2 * 2 <= plan.limits["linear"]


def test_a_budget_below_one_population_is_refused_in_one_line(tmp_path):
    s = spec(n_vars=2, budget=40, model="linear-then-nonlinear")   # 17 confirmations + 3 x 10
    with pytest.raises(OptimizeError) as err:
        optimize(s, tmp_path / "o", figures=False)
    text = str(err.value)
    assert "\n" not in text and "optimizer.budget = 40: must be >= 55" in text
    assert not (tmp_path / "o").exists()


def test_the_counter_refuses_a_batch_beyond_the_limit():
    problem, _ = load_problem(spec(budget=20))
    budget = Budget(plan_budget(problem))
    budget.charge("linear", 15)
    with pytest.raises(BudgetSpent):
        budget.charge("linear", 6)
    with pytest.raises(BudgetSpent):
        budget.charge("nonlinear", 1)      # a model the plan gives nothing
    assert budget.used == {"linear": 15}


def test_progress_bar_shows_designs_best_and_time_left(tmp_path, capsys):
    optimize(spec(budget=20), tmp_path / "o", figures=False, progress=True)
    err = capsys.readouterr().err
    last = err.replace("\r", "\n").strip().splitlines()[-1]
    assert "20/20 designs" in last and "best eta_actuator " in last and "left <=" in last


def test_no_bar_when_not_asked(tmp_path, capsys):
    optimize(spec(budget=10), tmp_path / "o", figures=False, progress=False)
    assert "designs" not in capsys.readouterr().err


def test_summary_in_words(tmp_path):
    ds = optimize(spec(n_vars=2, budget=20), tmp_path / "o", figures=False)
    info = json.loads(ds.attrs["summary_json"])
    text = "\n".join(summary_lines(info, tmp_path / "o", ds.attrs["budget_split"]))
    assert "{" not in text and "}" not in text and "': " not in text  # no dict reprs
    assert "maximize eta_actuator subject to Ct >= 0.3" in text
    assert "lam  = " in text and " x/c " in text and "(dimensionless)" in text
    assert "Ct >= 0.3: met (Ct = " in text
    assert "eta_actuator = " in text and "energy efficiency" in text
    assert "20 designs asked of the budget 20" in text
    on_disk = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert set(on_disk) == {"format", "flexfin_version", "name", "model", "goal", "sense",
                            "constraints", "budget", "seed", "variables", "feasible", "best",
                            "closest", "front", "confirmations", "linear_corrections",
                            "evaluations", "warnings"}


def test_variable_units_come_from_the_case_fields():
    assert variable_unit("hinge[0].position") == ("x/c", "hinge position lambda")
    assert variable_unit("motion.frequency")[0] == "Hz"
    assert variable_unit("hinge[*].pi_k")[0] == ""
    assert variable_unit("beam.table[2]")[0] == ""
