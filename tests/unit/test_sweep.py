"""Sweeps (flexfin.sweep, ``flexfin sweep``): the sweep file, the grid, the
output folder, resuming, failures and the command line.

Most tests run a stand-in solver (``fake_runner`` below) so that the sweep
machinery itself is checked in milliseconds; the stand-in is a module-level
function, so spawned worker processes can import it too. The tests that run
the real solver use rigid foils as small as the solver allows.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

import flexfin
from flexfin.cli import app
from flexfin.errors import SimulationError
from flexfin.results.result import Result, open_result
from flexfin.sweep import SweepError, case_id, load_sweep, open_sweep, plan_sweep, run_sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# A rigid foil as small as the solver allows: a fraction of a second a case.
TINY = {"foil": {"panels": 40},
        "solver": {"steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 1}}


# --------------------------------------------------------------------------
# A stand-in solver
# --------------------------------------------------------------------------

FAIL_SIMULATION = 1.3   # motion.frequency values that make fake_runner fail
FAIL_BUG = 1.7          # (valid cases: the case's bounds on reduced frequency and
KILL_WORKER = 0.66      # Strouhal number hold)


def fake_runner(case) -> Result:
    """Metrics from the case's frequency; some frequencies fail on purpose.

    Appends the frequency to the file $FLEXFIN_FAKE_LOG (if set) on every
    call, so that a test can count how often each case ran, also in other
    processes.
    """
    f = case.motion.frequency
    log = os.environ.get("FLEXFIN_FAKE_LOG")
    if log:
        with open(log, "a") as stream:
            stream.write(f"{f!r}\n")
    if f == FAIL_SIMULATION:
        raise SimulationError("hinge angle is not finite", step=3, time=0.25,
                              quantity="hinge angle")
    if f == FAIL_BUG:
        raise ValueError("a bug in the solver")
    if f == KILL_WORKER:
        os._exit(3)  # a worker that dies (only ever used in worker processes)
    pi_k = case.hinge[0].pi_k if case.hinge else 0.0
    metrics = {"Ct": f, "Cp": 2.0 * f, "eta": 0.5, "Cp_fluid": 2.0 * f, "Cp_actuator": 2.0 * f,
               "eta_actuator": 0.5, "A": pi_k, "A_star": 1.0 + pi_k, "Ct_prime": 1.0,
               "Cp_prime": 2.0, "St": 0.1 * f}
    info = {"cycles": 2.0, "steps": 40, "fsi_iterations_mean": 1.0, "wall_time_s": 0.001}
    time_axis = np.arange(4) / (4 * f)
    ds = xr.Dataset({"thrust": ("time", np.sin(time_axis))}, coords={"time": time_axis},
                    attrs={"case_toml": case.to_toml()})
    return Result(metrics=metrics, info=info, dataset=ds)


def logged(path: Path) -> list[float]:
    return [float(x) for x in path.read_text().split()] if path.exists() else []


@pytest.fixture
def fake_log(tmp_path, monkeypatch) -> Path:
    path = tmp_path / "calls.log"
    monkeypatch.setenv("FLEXFIN_FAKE_LOG", str(path))
    return path


def freq_sweep(values, **extra) -> dict:
    spec = {"base": dict(TINY), "axis": [{"key": "motion.frequency", "name": "f",
                                          "values": list(values)}]}
    spec.update(extra)
    return spec


def runner_cli():
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 always separates them
        return CliRunner()


# --------------------------------------------------------------------------
# The sweep file and the grid
# --------------------------------------------------------------------------

def test_the_paper_one_hinge_example():
    plan = plan_sweep(EXAMPLES / "paper_one_hinge.toml")
    assert plan.shape == (5, 18)
    assert [a.name for a in plan.axes] == ["lambda", "pi_k"]
    lam = plan.axes[0].values[0]
    pi_k = np.array(plan.axes[1].values[0])
    assert lam == (0.0, 0.2, 0.4, 0.6, 0.8)
    # The twelve equally spaced values, bit for bit (their cases keep their
    # ids), and a 0.02 grid around the resonance.
    assert set(np.linspace(0.05, 1.0, 12).tolist()) <= set(pi_k.tolist())
    assert np.all(np.diff(pi_k) > 0)
    near = pi_k[(pi_k >= 0.13) & (pi_k <= 0.31)]
    assert near.size == 9 and np.max(np.diff(near)) < 0.03  # against 0.086 apart
    # lambda = 0: a spring at the leading edge, the whole chord passive.
    first = plan.cases[0].case()
    assert first.hinge[0].position == 0.0 and first.hinge[0].pi_k == 0.05
    assert len({c.id for c in plan.cases}) == 90


def test_the_paper_two_hinges_example_shares_pi_k():
    plan = plan_sweep(EXAMPLES / "paper_two_hinges.toml")
    assert plan.shape == (18,)
    for sweep_case in plan.cases:
        case = sweep_case.case()
        assert [h.position for h in case.hinge] == [0.2, 0.7]
        assert case.hinge[0].pi_k == case.hinge[1].pi_k == sweep_case.values["pi_k"]


def test_the_quick_example_is_a_coarse_2x2():
    plan = plan_sweep(EXAMPLES / "quick_sweep.toml")
    assert plan.shape == (2, 2)
    case = plan.cases[0].case()
    assert case.foil.panels <= 60 and case.solver.steps_per_cycle <= 40


def test_ranges_linear_and_log():
    spec = freq_sweep([1.0])
    spec["axis"] = [{"key": "motion.frequency", "range": {"start": 1, "stop": 4, "num": 3,
                                                          "log": True}},
                    {"key": "motion.pitch_amplitude_deg",
                     "range": {"start": 2.0, "stop": 6.0, "num": 3}}]
    plan = plan_sweep(spec)
    assert plan.axes[0].values[0] == (1.0, 2.0, 4.0)
    assert plan.axes[1].values[0] == (2.0, 4.0, 6.0)
    assert [a.name for a in plan.axes] == ["motion_frequency", "motion_pitch_amplitude_deg"]
    # The last axis varies fastest.
    assert [c.index for c in plan.cases[:4]] == [(0, 0), (0, 1), (0, 2), (1, 0)]


def test_a_zipped_axis_moves_its_keys_together():
    spec = {"base": {**TINY, "hinge": [{"position": 0.2, "pi_k": 0.3},
                                       {"position": 0.7, "pi_k": 0.3}]},
            "axis": [{"name": "pi_k", "zip": [
                {"key": "hinge[0].pi_k", "values": [0.1, 0.2, 0.3]},
                {"key": "hinge[1].pi_k", "name": "rear", "range": {"start": 0.4, "stop": 0.6,
                                                                  "num": 3}}]}]}
    plan = plan_sweep(spec)
    assert plan.shape == (3,)
    pairs = [(c.case().hinge[0].pi_k, c.case().hinge[1].pi_k) for c in plan.cases]
    assert pairs == [(0.1, 0.4), (0.2, 0.5), (0.3, 0.6)]
    assert plan.cases[1].values == {"pi_k": 0.2, "hinge0_pi_k": 0.2, "rear": 0.5}


def test_an_axis_can_set_the_hinge_list_so_a_sweep_holds_a_rigid_case():
    spec = freq_sweep([1.0, 2.0])
    spec["axis"].append({"key": "hinge", "labels": ["rigid", "hinged"],
                         "values": [[], [{"position": 0.4, "pi_k": 0.3}]]})
    plan = plan_sweep(spec)
    assert plan.shape == (2, 2)
    assert plan.cases[0].case().hinge == []
    assert plan.cases[1].case().hinge[0].position == 0.4
    assert plan.cases[1].values == {"f": 1.0, "hinge": "hinged"}


def test_set_takes_dotted_keys_or_tables_and_base_a_file(tmp_path):
    base = tmp_path / "cases" / "base.toml"
    base.parent.mkdir()
    base.write_text("[[hinge]]\nposition = 0.4\npi_k = 0.3\n")
    dotted = tmp_path / "a.toml"
    dotted.write_text('base = "cases/base.toml"\n[set]\n"foil.panels" = 40\n'
                      '"hinge[0].damping" = 0.001\n'
                      '[[axis]]\nkey = "hinge[0].pi_k"\nvalues = [0.2, 0.4]\n')
    nested = tmp_path / "b.toml"
    nested.write_text('base = "cases/base.toml"\n[set]\nfoil = { panels = 40 }\n'
                      '"hinge[0].damping" = 0.001\n'
                      '[[axis]]\nkey = "hinge[0].pi_k"\nvalues = [0.2, 0.4]\n')
    a, b = plan_sweep(dotted), plan_sweep(nested)
    assert [c.case_toml for c in a.cases] == [c.case_toml for c in b.cases]
    case = a.cases[1].case()
    assert case.foil.panels == 40 and case.hinge[0].damping == 0.001
    assert case.hinge[0].pi_k == 0.4
    assert a.axes[0].name == "hinge0_pi_k"
    assert load_sweep(dotted).axis[0].key == "hinge[0].pi_k"


def test_the_case_id_is_the_hash_of_the_case():
    plan = plan_sweep(freq_sweep([1.0, 2.0]))
    assert plan.cases[0].id == case_id(plan.cases[0].case_toml)
    assert plan.cases[0].id != plan.cases[1].id
    # The same case in another sweep has the same file.
    other = plan_sweep(freq_sweep([2.0, 3.0]))
    assert other.cases[0].id == plan.cases[1].id


@pytest.mark.parametrize("change, expected", [
    ({"bogus": 1}, ["bogus", "unknown key"]),
    ({"axis": []}, ["at least one [[axis]]"]),
    ({"axis": [{"key": "motion.frequency", "values": []}]}, ["motion.frequency", "empty axis"]),
    ({"axis": [{"key": "motion.frequency", "range": {"start": 1, "stop": 2, "num": 0}}]},
     ["range.num", ">= 1"]),
    ({"axis": [{"key": "motion.frequency", "value": [1.0]}]}, ["value", "unknown key"]),
    ({"axis": [{"key": "motion.frequency", "values": [1.0], "range": {"start": 1, "stop": 2,
                                                                      "num": 2}}]},
     ["exactly one of values"]),
    ({"axis": [{"name": "p", "zip": [{"key": "motion.frequency", "values": [1.0, 2.0]},
                                     {"key": "motion.pivot", "values": [0.0]}]}]},
     ['"p"', "as many values"]),
    ({"axis": [{"key": "hinge", "values": [[]]}]}, ["labels"]),
    ({"axis": [{"key": "motion.frequency", "values": [1.0, 1.0]}]}, ["twice"]),
    ({"axis": [{"key": "motion.frequency", "values": [1.0]},
               {"key": "motion.frequency", "name": "g", "values": [2.0]}]}, ["two axes"]),
    ({"axis": [{"key": "motion.frequency", "name": "eta", "values": [1.0]}]}, ["eta", "taken"]),
    ({"base": "no/such/case.toml"}, ["base", "no such file"]),
    ({"axis": {"key": "motion.frequency", "values": [1.0]}}, ["[[axis]]"]),
    ({"axis": [{"key": "motion.frequency", "values": [1.0]}], "set": {"foil.chord": -1.0}},
     ["[set]", "foil.chord"]),
])
def test_bad_sweep_files_are_refused(change, expected):
    spec = freq_sweep([1.0]) | change
    with pytest.raises(SweepError) as info:
        plan_sweep(spec)
    message = str(info.value)
    assert message.startswith("sweep error: ") and "\n" not in message
    for text in expected:
        assert text in message


@pytest.mark.parametrize("axes, expected", [
    # A key the case does not have.
    ([{"key": "motion.frequncy", "values": [1.0]}],
     ['axis "motion_frequncy"', "case 1 of 1", "unknown key 'frequncy'"]),
    ([{"key": "hinge[0].pi_k", "values": [0.3]}], ['axis "hinge0_pi_k"', "no such hinge"]),
    # Values that make an invalid case: named by axis and case.
    ([{"key": "motion.frequency", "name": "f", "values": [1.0, 2.0]},
      {"key": "motion.pitch_amplitude_deg", "name": "theta", "values": [5.0, 75.0]}],
     ['axis "theta"', "case 2 of 4", "f = 1.0, theta = 75.0", "pitch_amplitude_deg"]),
])
def test_axes_that_give_an_invalid_case_are_refused_naming_axis_and_case(axes, expected):
    with pytest.raises(SweepError) as info:
        plan_sweep({"base": TINY, "axis": axes})
    message = str(info.value)
    assert "\n" not in message
    for text in expected:
        assert text in message


ONE_HINGE = TINY | {"hinge": [{"position": 0.5, "pi_k": 0.3}]}
TWO_HINGES = TINY | {"hinge": [{"position": 0.2, "pi_k": 0.3}, {"position": 0.7, "pi_k": 0.3}]}
HINGE_LISTS = {"key": "hinge", "labels": ["l04", "l08"],
               "values": [[{"position": 0.4, "pi_k": 0.3}], [{"position": 0.8, "pi_k": 0.3}]]}


@pytest.mark.parametrize("base, axes, keys", [
    # The reproducer: the later hinge-list axis overrode the pi_k axis.
    (ONE_HINGE, [{"key": "hinge[0].pi_k", "values": [0.1, 0.5]}, HINGE_LISTS],
     ["hinge[0].pi_k", "hinge"]),
    (ONE_HINGE, [HINGE_LISTS, {"key": "hinge[0].pi_k", "values": [0.1, 0.5]}],
     ["hinge", "hinge[0].pi_k"]),
    (TWO_HINGES, [{"key": "hinge[*].pi_k", "values": [0.1, 0.5]},
                  {"key": "hinge[0].pi_k", "values": [0.2, 0.4]}], ["hinge[*].pi_k", "hinge[0].pi_k"]),
    (ONE_HINGE, [{"key": "hinge[0].pi_k", "values": [0.1, 0.5]},
                 {"key": "hinge[0].stiffness", "values": [1e-4, 1e-3]}], ["pi_k", "stiffness"]),
    (ONE_HINGE, [{"key": "hinge[0]", "labels": ["a", "b"],
                  "values": [{"position": 0.4, "pi_k": 0.3}, {"position": 0.6, "pi_k": 0.3}]},
                 {"key": "hinge[0].position", "values": [0.2, 0.8]}], ["hinge[0]", "position"]),
    (TINY, [{"key": "foil", "labels": ["a", "b"], "values": [{"panels": 40}, {"panels": 60}]},
            {"key": "foil.thickness", "values": [0.05, 0.1]}], ["foil", "foil.thickness"]),
    (TINY, [{"key": "foil.section", "values": ["naca0012", "naca0020"]},
            {"key": "foil.thickness", "values": [0.05, 0.1]}], ["section", "thickness"]),
    # Two keys of one zipped axis.
    (TWO_HINGES, [{"name": "p", "zip": [{"key": "hinge[*].pi_k", "values": [0.1, 0.5]},
                                        {"key": "hinge[1].pi_k", "values": [0.2, 0.4]}]}],
     ["hinge[*].pi_k", "hinge[1].pi_k"]),
])
def test_axes_that_set_one_case_value_twice_are_refused(base, axes, keys):
    with pytest.raises(SweepError) as info:
        plan_sweep({"base": base, "axis": axes})
    message = str(info.value)
    assert "\n" not in message and "same case value" in message
    for key in keys:
        assert key in message


@pytest.mark.parametrize("set_table, expected", [
    # The second spelling of foil.panels used to drop the first (41, invalid).
    ({"foil.panels": 41, "foil": {"panels": 40}}, ['"foil.panels" is set twice']),
    ({"hinge[0]": {"position": 0.4, "pi_k": 0.3}, "hinge[0].pi_k": 0.2}, ["twice", "hinge[0]"]),
    ({"hinge[0].pi_k": 0.2, "hinge[0].stiffness": 1e-3}, ["twice", "stiffness"]),
])
def test_set_keys_that_set_one_case_value_twice_are_refused(set_table, expected):
    with pytest.raises(SweepError) as info:
        plan_sweep({"base": ONE_HINGE, "set": set_table,
                    "axis": [{"key": "motion.frequency", "values": [1.0]}]})
    message = str(info.value)
    assert "\n" not in message and "[set]" in message
    for text in expected:
        assert text in message


def _case_value(case, key: str):
    """The value a case holds at an axis key (``hinge[*].x``: every hinge's, which must agree)."""
    data = case.to_dict()
    node: Any = data
    for part in key.replace("[", ".").replace("]", "").split("."):
        if part == "*":
            values = {json.dumps(item) for item in node}
            assert len(values) == 1, f"{key}: hinges differ"
            node = node[0]
        else:
            node = node[int(part)] if part.isdigit() else node[part]
    return node


@pytest.mark.parametrize("base, set_table, axes", [
    # A [set] hinge list refined by axes on its members (allowed: applied first).
    (TINY, {"hinge": [{"position": 0.5, "pi_k": 0.3}]},
     [{"key": "hinge[0].position", "values": [0.2, 0.6]},
      {"key": "hinge[0].pi_k", "values": [0.1, 0.5, 0.9]}]),
    (TWO_HINGES, {"hinge[*].damping": 1e-4},
     [{"key": "hinge[0].pi_k", "values": [0.1, 0.5]},
      {"key": "hinge[1].stiffness", "values": [1e-4, 3e-4]},
      {"key": "motion.frequency", "values": [1.0, 2.0]}]),
    (TWO_HINGES, {},
     [{"name": "pk", "zip": [{"key": "hinge[0].pi_k", "values": [0.1, 0.2]},
                             {"key": "hinge[1].pi_k", "values": [0.3, 0.4]}]},
      {"key": "foil.section", "values": ["teardrop", "naca0012"]}]),
    (TINY, {"foil.section": "teardrop"},
     [{"key": "foil.thickness", "values": [0.05, 0.1]}, HINGE_LISTS]),
    # Axes override [set] keys they cover (the rule the labels follow).
    (ONE_HINGE, {"hinge[0].pi_k": 0.2, "solver.steps_per_cycle": 30},
     [{"key": "hinge", "values": HINGE_LISTS["values"], "labels": HINGE_LISTS["labels"]},
      {"key": "solver.steps_per_cycle", "values": [20, 40]}]),
    (ONE_HINGE, {"hinge[0].stiffness": 1e-3},
     [{"key": "hinge[*].pi_k", "values": [0.1, 0.5]}]),
])
def test_every_grid_point_holds_the_values_its_labels_say(base, set_table, axes):
    plan = plan_sweep({"base": base, "set": set_table, "axis": axes})
    assert len(plan.cases) == math.prod(a.size for a in plan.axes)
    assert len({c.id for c in plan.cases}) == len(plan.cases)  # distinct cases
    for point in plan.cases:
        case = point.case()
        for axis, i in zip(plan.axes, point.index):
            for key, values in zip(axis.keys, axis.values):
                expected = values[i]
                got = _case_value(case, key)
                if isinstance(expected, list):  # a hinge list: the tables it gave
                    got = [{k: h[k] for k in item} for h, item in zip(got, expected)]
                assert got == expected, (key, point.values)


def test_the_command_refuses_a_bad_sweep_with_exit_2_before_anything_runs(tmp_path):
    sweep = tmp_path / "bad.toml"
    sweep.write_text('[base.foil]\npanels = 40\n[[axis]]\nname = "pi_k"\n'
                     'key = "hinge[0].pi_k"\nvalues = [0.1, 0.2]\n')
    out = tmp_path / "out"
    result = runner_cli().invoke(app, ["sweep", str(sweep), "-o", str(out)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'axis "pi_k"' in lines[0] and "case 1 of 2" in lines[0]
    assert not out.exists()


def test_the_command_refuses_workers_with_a_scheduler(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[[axis]]\nkey = "motion.frequency"\nvalues = [1.0]\n')
    result = runner_cli().invoke(app, ["sweep", str(sweep), "--workers", "2",
                                       "--scheduler", "tcp://127.0.0.1:1"])
    assert result.exit_code == 2 and "--workers" in result.stderr


def test_lazy_exports():
    assert flexfin.run_sweep is run_sweep
    assert flexfin.open_sweep is open_sweep


# --------------------------------------------------------------------------
# Running: files, manifest, the combined Dataset, failures, resuming
# --------------------------------------------------------------------------

def test_a_sweep_writes_one_file_per_case_and_a_combined_dataset(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0, FAIL_SIMULATION], name="demo")
    ds = run_sweep(spec, out, workers=0, runner=fake_runner)

    assert ds.sizes == {"f": 3}
    assert ds["f"].values.tolist() == [1.0, 2.0, FAIL_SIMULATION]
    assert ds["status"].values.tolist() == ["done", "done", "failed"]
    assert ds["Ct"].values[:2].tolist() == [1.0, 2.0] and math.isnan(ds["Ct"].values[2])
    assert "SimulationError" in str(ds["error"].values[2])
    assert ds["error"].values[0] == ""
    assert ds.attrs["cases_run"] == 3

    manifest = json.loads((out / "cases.json").read_text())
    assert manifest["shape"] == [3] and len(manifest["cases"]) == 3
    assert (out / "sweep.toml").read_text().count("motion.frequency") >= 1
    assert "[solver]" in (out / "base.toml").read_text()

    # Each finished case: a NetCDF file with its provenance.
    plan = plan_sweep(spec)
    first = plan.cases[0]
    result = open_result(out / first.file)
    attrs = result.dataset.attrs
    assert attrs["case_toml"] == first.case_toml
    assert attrs["flexfin_version"] == flexfin.__version__
    assert isinstance(attrs["git_commit"], str) and attrs["git_commit"]
    assert json.loads(attrs["sweep_values_json"]) == {"f": 1.0}
    assert result.metrics["Ct"] == 1.0
    # The failed one: an error record, no result file.
    failed = plan.cases[2]
    record = json.loads((out / failed.error_file).read_text())
    assert record["kind"] == "simulation" and record["error_type"] == "SimulationError"
    assert "hinge angle" in record["message"] and record["values"] == {"f": FAIL_SIMULATION}
    assert not (out / failed.file).exists()
    # Reading the folder again gives the same (attributes aside).
    xr.testing.assert_equal(open_sweep(out), ds)


def test_a_rerun_skips_finished_cases_and_keeps_simulation_failures(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0, FAIL_SIMULATION, FAIL_BUG])
    run_sweep(spec, out, workers=0, runner=fake_runner)
    assert sorted(logged(fake_log)) == [1.0, 1.3, 1.7, 2.0]
    nc = sorted(out.glob("case-*.nc"))
    stamps = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in nc}

    again = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert again.attrs["cases_run"] == 0 and again.attrs["cases_kept_failed"] == 2
    assert len(logged(fake_log)) == 4  # nothing ran again
    assert {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in nc} == stamps

    # --retry-failed runs the failed ones (only those) again.
    retried = run_sweep(spec, out, workers=0, runner=fake_runner, retry_failed=True)
    assert retried.attrs["cases_run"] == 2
    assert sorted(logged(fake_log)[4:]) == [FAIL_SIMULATION, FAIL_BUG]
    assert retried["status"].values.tolist() == ["done", "done", "failed", "failed"]

    # A grown grid runs only its new cases.
    grown = run_sweep(freq_sweep([1.0, 2.0, 3.0]), out, workers=0, runner=fake_runner)
    assert grown.attrs["cases_run"] == 1 and logged(fake_log)[-1] == 3.0
    assert grown["status"].values.tolist() == ["done"] * 3


def test_a_crashed_case_is_retried_and_a_finished_one_wins(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    plan = plan_sweep(spec)
    out.mkdir()
    # A worker that died leaves a "crash" record: the next run retries it.
    (out / plan.cases[0].error_file).write_text(json.dumps(
        {"kind": "crash", "message": "the worker process running this case died"}))
    ds = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert ds["status"].values.tolist() == ["done", "done"]
    assert not (out / plan.cases[0].error_file).exists()
    # A stale error record beside a finished file: the file counts.
    (out / plan.cases[1].error_file).write_text(json.dumps({"kind": "simulation",
                                                            "message": "old"}))
    assert open_sweep(out)["status"].values.tolist() == ["done", "done"]


def test_temporary_files_are_never_read_and_removed_by_the_next_run(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    plan = plan_sweep(spec)
    out.mkdir()
    # What a run killed while writing leaves behind.
    (out / (plan.cases[0].file + ".tmp")).write_bytes(b"half a file")
    (out / plan.cases[1].file).write_bytes(b"not a netcdf file")
    ds = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert ds["status"].values.tolist() == ["done", "done"]
    assert sorted(logged(fake_log)) == [1.0, 2.0]  # the corrupt one ran again
    assert not list(out.glob("*.tmp"))


def test_only_one_sweep_writes_into_a_folder(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "a") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(SweepError, match="another flexfin sweep"):
            run_sweep(freq_sweep([1.0]), out, workers=0, runner=fake_runner)


def test_open_sweep_shows_missing_cases_and_refuses_other_folders(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    run_sweep(spec, out, workers=0, runner=fake_runner)
    (out / plan_sweep(spec).cases[1].file).unlink()
    ds = open_sweep(out)
    assert ds["status"].values.tolist() == ["done", "missing"]
    assert math.isnan(ds["eta"].values[1]) and ds["eta"].values[0] == 0.5
    with pytest.raises(SweepError, match="not a sweep folder"):
        open_sweep(tmp_path)


def test_a_two_axis_grid_has_both_coordinates(tmp_path):
    spec = {"base": {**TINY, "hinge": [{"position": 0.4, "pi_k": 0.3}]},
            "axis": [{"key": "motion.frequency", "name": "f", "values": [1.0, 2.0, 3.0]},
                     {"key": "hinge[0].pi_k", "name": "pi_k", "values": [0.1, 0.5]}]}
    ds = run_sweep(spec, tmp_path / "out", workers=0, runner=fake_runner)
    assert ds["Ct"].dims == ("f", "pi_k")
    assert ds["Ct"].sel(f=2.0, pi_k=0.5).item() == 2.0
    assert ds["A"].sel(f=3.0, pi_k=0.1).item() == 0.1
    assert ds["pi_k"].attrs["keys"] == "hinge[0].pi_k"


def test_zipped_and_labelled_axes_give_coordinates(tmp_path):
    spec = {"base": {**TINY, "hinge": [{"position": 0.2, "pi_k": 0.3},
                                       {"position": 0.7, "pi_k": 0.3}]},
            "axis": [{"name": "pi_k", "zip": [
                {"key": "hinge[0].pi_k", "values": [0.1, 0.2]},
                {"key": "hinge[1].pi_k", "name": "rear", "values": [0.4, 0.5]}]},
                {"key": "motion.frequency", "name": "f", "values": [1.0, 2.0],
                 "labels": ["slow", "fast"]}]}
    ds = run_sweep(spec, tmp_path / "out", workers=0, runner=fake_runner)
    assert ds["Ct"].dims == ("pi_k", "f")
    assert ds["pi_k"].values.tolist() == [0.1, 0.2]
    assert ds["hinge0_pi_k"].values.tolist() == [0.1, 0.2]
    assert ds["rear"].dims == ("pi_k",) and ds["rear"].values.tolist() == [0.4, 0.5]
    assert ds["f"].values.tolist() == ["slow", "fast"]
    assert ds["f_value"].values.tolist() == [1.0, 2.0]
    assert ds["Ct"].sel(f="fast", pi_k=0.2).item() == 2.0
    assert ds["A"].sel(f="slow", pi_k=0.2).item() == 0.2


def test_the_progress_bar_is_quiet_off_a_terminal(tmp_path, capfd):
    run_sweep(freq_sweep([1.0, 2.0]), tmp_path / "a", workers=0, runner=fake_runner,
              progress=None)
    assert capfd.readouterr().err == ""  # pytest's stderr is not a terminal
    run_sweep(freq_sweep([1.0, 2.0]), tmp_path / "b", workers=0, runner=fake_runner,
              progress=True)
    err = capfd.readouterr().err
    assert "2/2" in err and "running=" in err and "failed=0" in err and "eta=" in err


def test_worker_processes_survive_a_case_that_kills_its_worker(tmp_path, fake_log):
    """A dying worker breaks the process pool; the sweep replaces the pool,
    finds the culprit by rerunning the suspects one at a time, records it
    as failed and finishes the rest, each finished case run once."""
    out = tmp_path / "out"
    values = [1.0, 2.0, KILL_WORKER, 3.0, 4.0]
    ds = run_sweep(freq_sweep(values), out, workers=2, runner=fake_runner)
    status = dict(zip(ds["f"].values.tolist(), ds["status"].values.tolist()))
    assert status == {1.0: "done", 2.0: "done", KILL_WORKER: "failed", 3.0: "done", 4.0: "done"}
    assert "died" in str(ds["error"].sel(f=KILL_WORKER).item())
    calls = logged(fake_log)
    finished_calls = [c for c in calls if c != KILL_WORKER]
    # A case that finished before its pool broke is not run again.
    assert sorted(set(finished_calls)) == [1.0, 2.0, 3.0, 4.0]
    nc = list(out.glob("case-*.nc"))
    assert len(nc) == 4 and all(open_result(p).metrics["eta"] == 0.5 for p in nc)


# --------------------------------------------------------------------------
# The real solver
# --------------------------------------------------------------------------

def test_a_sweep_gives_what_simulate_gives(tmp_path):
    from flexfin.case import case_from_dict
    from flexfin.simulation.loop import simulate

    spec = freq_sweep([2.0, 2.87])
    ds = run_sweep(spec, tmp_path / "out", workers=0)
    assert ds["status"].values.tolist() == ["done", "done"]
    direct = simulate(case_from_dict(TINY).with_updates({"motion.frequency": 2.87}),
                      progress=False)
    for key, value in direct.metrics.items():
        assert ds[key].sel(f=2.87).item() == pytest.approx(value, rel=1e-12, abs=1e-15)


def unused_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_an_unreachable_scheduler_fails_fast_with_exit_4(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[[axis]]\nkey = "motion.frequency"\nvalues = [1.0]\n')
    out = tmp_path / "out"
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "flexfin", "sweep", str(sweep), "-o", str(out),
                           "--scheduler", f"tcp://127.0.0.1:{unused_port()}"],
                          capture_output=True, text=True, timeout=60)
    elapsed = time.monotonic() - start
    assert proc.returncode == 4, proc.stderr
    # Gives up after the connect timeout instead of hanging until the 60 s
    # kill; the bound leaves a loaded machine room for start-up (11.6 s seen).
    assert elapsed < 30.0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scheduler error: cannot reach")
    assert not out.exists()  # refused before anything was written


def _alive_in_group(pgid: int) -> list[int]:
    """Processes (not zombies) of a process group, from /proc."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_killed_sweep_resumes_without_losing_or_redoing_a_case(tmp_path):
    """SIGKILL the command when some cases are done; the rerun completes the
    grid, leaves every finished file as it was and writes only the others."""
    n = 16
    sweep = tmp_path / "kill.toml"
    sweep.write_text(
        "[base.foil]\npanels = 40\n"
        "[base.solver]\nsteps_per_cycle = 20\nmax_cycles = 3\nmin_cycles = 3\n"
        f'[[axis]]\nname = "f"\nkey = "motion.frequency"\n'
        f"range = {{ start = 2.0, stop = 4.0, num = {n} }}\n")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "flexfin", "sweep", str(sweep), "-o", str(out),
               "--workers", "1"]
    with open(tmp_path / "first.log", "w") as log:
        proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list(out.glob("case-*.nc"))) < 3:
            assert proc.poll() is None, "the sweep ended before it could be killed: " \
                + (tmp_path / "first.log").read_text()
            assert time.monotonic() < deadline, "no case finished in 120 s"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        # Its worker notices and exits by itself (nothing runs on, unseen).
        deadline = time.monotonic() + 15
        while _alive_in_group(proc.pid):
            assert time.monotonic() < deadline, "worker processes outlived the sweep"
            time.sleep(0.05)
    finally:
        for pid in _alive_in_group(proc.pid):
            os.kill(pid, signal.SIGKILL)

    finished = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns, p.stat().st_size)
                for p in out.glob("case-*.nc")}
    assert 3 <= len(finished) < n
    for name in finished:  # no corrupt file: every .nc opens
        assert np.isfinite(open_result(out / name).metrics["Ct"])
    assert open_sweep(out)["status"].values.tolist().count("done") == len(finished)

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"({n - len(finished)} run now)" in rerun.stderr

    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns, p.stat().st_size)
             for p in out.glob("case-*.nc")}
    assert len(after) == n
    assert {k: after[k] for k in finished} == finished  # none lost, none rewritten
    assert not list(out.glob("*.tmp"))
    ds = open_sweep(out)
    assert ds["status"].values.tolist() == ["done"] * n
    assert np.isfinite(ds["Ct"].values).all()
    for name in after:
        with xr.open_dataset(out / name, engine="h5netcdf") as one:
            assert "case_toml" in one.attrs
