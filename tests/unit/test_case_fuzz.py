"""Bad case input: a hypothesis property over mutated
case files, and the file-level refusals (special files, size, nesting,
an empty case). The generator is tests/fuzz/case_fuzz.py; its long run is
tests/fuzz/run_fuzz.py (docs/validation.md, "Robustness")."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

import case_fuzz  # noqa: E402
from case_fuzz import Mutation, run_case_file, run_case_text  # noqa: E402

from flexfin.case import case_from_dict, load_case  # noqa: E402
from flexfin.cli.common import printed_summary  # noqa: E402
from flexfin.errors import CaseError, format_value  # noqa: E402


def _mutations():
    example = st.sampled_from(case_fuzz.EXAMPLES)
    keyed = example.flatmap(lambda name: st.builds(
        Mutation, st.just(name), st.sampled_from(case_fuzz.keys_of(name)),
        st.sampled_from(case_fuzz.VALUES)))
    scaled = example.flatmap(lambda name: st.builds(
        Mutation, st.just(name), st.sampled_from(case_fuzz.keys_of(name)),
        st.sampled_from(case_fuzz.SCALES), st.just(True)))
    whole = st.builds(Mutation, whole=st.sampled_from(sorted(case_fuzz.WHOLE_FILES)))
    return st.one_of(keyed, scaled, whole)


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(mutation=_mutations())
def test_a_mutated_case_exits_0_2_or_3_cleanly(mutation, tmp_path):
    outcome = run_case_text(mutation.text(), tmp_path, timeout_s=60)
    assert outcome.problems() == [], (mutation.label(), outcome.stderr[:300], outcome.traceback)


# --------------------------------------------------------------------------
# Reading the file
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["empty", "comments only", "blank lines"])
def test_a_case_that_sets_nothing_is_refused(name, tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(case_fuzz.WHOLE_FILES[name])
    with pytest.raises(CaseError, match=r"a case needs a \[motion\] table"):
        load_case(path)


def test_dev_null_is_refused_by_run():
    outcome = run_case_file(Path("/dev/null"))
    assert outcome.exit_code == 2 and outcome.problems() == []
    assert outcome.stderr.strip() == "case error: /dev/null: is a device, not a case file"


def test_run_refuses_a_case_without_motion(tmp_path):
    outcome = run_case_text(case_fuzz.WHOLE_FILES["no motion"], tmp_path)
    assert outcome.exit_code == 2
    assert outcome.stderr.strip().endswith("this file has no [motion] table")


@pytest.mark.parametrize(("path", "reason"), [("/dev/zero", "is a device"),
                                              ("/dev/urandom", "is a device")])
def test_devices_are_refused_without_reading(path, reason):
    if not os.path.exists(path):
        pytest.skip(f"no {path}")
    with pytest.raises(CaseError, match=reason):
        load_case(path)


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "case.toml"
    os.mkfifo(fifo)
    with pytest.raises(CaseError, match=r"is a FIFO \(named pipe\), not a case file"):
        load_case(fifo)


def test_a_file_over_1_mib_is_refused(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(case_fuzz.WHOLE_FILES["huge file"])
    with pytest.raises(CaseError, match="over 1024 KiB"):
        load_case(path)


@pytest.mark.parametrize("name", ["deep array", "deep table"])
def test_deep_nesting_is_one_line(name, tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(case_fuzz.WHOLE_FILES[name])
    with pytest.raises(CaseError, match="nested too deeply") as info:
        load_case(path)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------------
# Messages and limits
# --------------------------------------------------------------------------

def test_long_values_and_newlines_stay_on_one_short_line():
    err = CaseError("foil.section\nx", "y" * 1_000_000, "must be a string")
    assert "\n" not in str(err) and len(str(err)) < 200
    assert format_value("a\nb") == '"a\\nb"'
    assert format_value(10**5000) == "an integer of 5001 digits"


@pytest.mark.parametrize(("data", "path", "text"), [
    ({"solver": {"max_cycles": 10**9}}, "solver.max_cycles", "over the limit of 25000"),
    ({"solver": {"steps_per_cycle": 2**63}}, "solver.steps_per_cycle", "PB"),
    ({"motion": {"frequency": 1e-4}}, "motion.frequency", "reduced frequency"),
    ({"fluid": {"density": 1e-2}, "foil": {"density": 1e3}}, "foil.density", "mass ratio"),
    ({"motion": {"heave_amplitude": 2.0}}, "motion.heave_amplitude", "h0 / c = 20"),
    ({"motion": {"pitch_amplitude_deg": 1e-300}}, "motion.pitch_amplitude_deg", "must be 0 or"),
    ({"motion": {"frequency": 10.0, "pitch_amplitude_deg": 30.0}}, "motion.pitch_amplitude_deg",
     "Strouhal"),
    ({"hinge": [{"position": 0.4, "pi_k": 1e-300}]}, "hinge[0].pi_k", "[0.0001, 1000]"),
    ({"hinge": [{"position": 0.4, "stiffness": 1e300}]}, "hinge[0].stiffness", "gives Pi_k"),
    ({"hinge": [{"position": 0.4, "pi_k": 0.3, "damping": 1e6}]}, "hinge[0].damping", "locks"),
    ({"solver": {"fsi_tolerance": 1e-300}}, "solver.fsi_tolerance", "[1e-14, 0.01] (rad)"),
    ({"foil": {"thickness": 1e-300}}, "foil.thickness", "[0.005, 0.5] (t/c)"),
    ({"foil": {"chord": 1e-12}}, "foil.chord", "[0.0001, 100] (m)"),
])
def test_absurd_cases_are_refused_with_key_value_and_range(data, path, text):
    with pytest.raises(CaseError) as info:
        case_from_dict(data)
    assert info.value.path == path
    assert text in str(info.value) and "\n" not in str(info.value)


def test_undefined_metrics_print_as_null_with_a_warning():
    summary = {"Ct": 0.5, "Cp": -0.1, "eta": -5.0, "Cp_actuator": 0.2, "eta_actuator": 2.5,
               "A": math.nan, "steps": 40}
    printed, undefined = printed_summary(summary)
    assert printed["eta"] is None and "power <= 0" in undefined["eta"]
    assert printed["eta_actuator"] is None and "> 1" in undefined["eta_actuator"]
    assert printed["A"] is None and printed["Ct"] == 0.5 and printed["steps"] == 40
    json.dumps(printed, allow_nan=False)
