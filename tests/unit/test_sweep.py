"""Sweeps (flexfin.sweep, ``flexfin sweep``): the sweep file and the grid,
the refusals of bad sweeps, the command's checks before anything runs.
Running a sweep (files, resuming, failures, workers) is in
test_sweep_runs.py; the stand-in solver in sweep_stand_in.py."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from sweep_stand_in import EXAMPLES, TINY, freq_sweep, runner_cli  # (tests/unit is on the path)

import flexfin
from flexfin.cli import app
from flexfin.sweep import SweepError, case_id, load_sweep, open_sweep, plan_sweep, run_sweep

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
