"""Case files: validation rules, error messages, TOML round trip, updates,
and the Pi_k <-> stiffness conversion (SPEC Sec. 4 and 7)."""

from __future__ import annotations

import math
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexfin.case import (
    Case,
    FoilConfig,
    HingeConfig,
    case_from_dict,
    flexion_factor,
    load_case,
    pi_k_from_stiffness,
    stiffness_from_pi_k,
)
from flexfin.errors import CaseError, ConvergenceError, FlexfinError, SimulationError
from flexfin.fluid.discretization import panel_count

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PAPER = {"density": 1000.0, "chord": 0.1, "frequency": 2.87}


def refuse(data: dict) -> CaseError:
    """The CaseError that ``data`` raises (fails the test if it is accepted)."""
    with pytest.raises(CaseError) as info:
        case_from_dict(data)
    return info.value


def hinge(position: float, **kw) -> dict:
    return {"position": position, **({"pi_k": 0.3} if not kw else kw)}


# --------------------------------------------------------------------------
# Defaults and derived quantities
# --------------------------------------------------------------------------

def test_defaults_are_the_paper_baseline():
    case = Case()
    assert (case.fluid.density, case.fluid.speed) == (1000.0, 0.1)
    assert (case.foil.chord, case.foil.section, case.foil.thickness) == (0.1, "teardrop", 0.1)
    assert (case.foil.panels, case.foil.density, case.foil.pi_k_form) == ("auto", 1000.0, "corrected")
    assert panel_count(case) == 450  # "auto": 1.5 % in Cp with the explicit Kutta condition
    assert (case.motion.frequency, case.motion.pitch_amplitude_deg) == (2.87, 5.0)
    assert (case.motion.pivot, case.motion.heave_amplitude, case.motion.heave_phase_deg) == \
        (0.0, 0.0, 90.0)
    assert case.hinge == [] and case.hinges == []
    s = case.solver
    assert (s.steps_per_cycle, s.max_cycles, s.min_cycles) == (150, 10, 3)
    assert (s.periodic_tolerance, s.structural_substeps, s.fsi_tolerance) == (0.005, 100, 1e-8)
    assert (s.fsi_max_iterations, s.coupling, s.relaxation) == (200, "aitken", 1e-2)
    assert (s.core_radius, s.collocation_shift) == (0.05, 0.01)


def test_an_empty_table_is_the_default_case():
    assert case_from_dict({}) == Case()


def test_derived_times_and_reduced_frequency():
    case = Case()
    assert case.period == pytest.approx(1 / 2.87)
    assert case.dt == pytest.approx(1 / (2.87 * 150))
    # The paper's k = f c / U, not Theodorsen's pi f c / U.
    assert case.reduced_frequency == pytest.approx(2.87)


# --------------------------------------------------------------------------
# Value rules: (table, key, bad value, text the reason must contain)
# --------------------------------------------------------------------------

OUT_OF_RANGE = [
    ("fluid", "density", 0.0, "must be > 0 (kg/m^3)"),
    ("fluid", "speed", -0.1, "must be >= 0 (m/s)"),
    ("fluid", "speed", 0.0, "0 only for a free swimmer, [swim], starting from rest"),
    ("foil", "chord", -0.1, "must be > 0 (m)"),
    ("foil", "thickness", 0.0, "must be in (0, 0.5] (t/c)"),
    ("foil", "thickness", 0.51, "must be in (0, 0.5] (t/c)"),
    ("foil", "panels", 18, "in [20, 4000]"),
    ("foil", "panels", 4002, "in [20, 4000]"),
    ("foil", "panels", 151, "an even integer"),
    ("foil", "density", 0.0, "must be > 0 (kg/m^3)"),
    ("foil", "pi_k_form", "other", 'must be "corrected" or "printed"'),
    ("motion", "frequency", 0.0, "must be > 0 (Hz)"),
    ("motion", "pitch_amplitude_deg", -1.0, "must be in [0, 60) (deg)"),
    ("motion", "pitch_amplitude_deg", 60.0, "must be in [0, 60) (deg)"),
    ("motion", "pivot", 1.5, "must be in [0, 1] (x/c)"),
    ("motion", "pivot", -0.1, "must be in [0, 1] (x/c)"),
    ("motion", "heave_amplitude", -0.01, "must be >= 0 (m)"),
    ("motion", "heave_phase_deg", 400.0, "must be in [-360, 360] (deg)"),
    ("solver", "steps_per_cycle", 7, "must be >= 8"),
    ("solver", "max_cycles", 0, "must be >= 1"),
    ("solver", "min_cycles", 0, "must be >= 1"),
    ("solver", "periodic_tolerance", 0.0, "must be > 0"),
    ("solver", "structural_substeps", 0, "must be >= 1"),
    ("solver", "fsi_tolerance", 0.0, "must be > 0 (rad)"),
    ("solver", "fsi_max_iterations", 0, "must be >= 1"),
    ("solver", "coupling", "newton", 'must be "aitken" or "fixed_point"'),
    ("solver", "relaxation", 0.0, "must be in (0, 1]"),
    ("solver", "relaxation", 1.5, "must be in (0, 1]"),
    ("solver", "core_radius", 0.0, "must be in (0, 1) (/chord)"),
    ("solver", "core_radius", 1.0, "must be in (0, 1) (/chord)"),
    ("solver", "collocation_shift", -0.01, "must be in (0, 0.5)"),
    ("solver", "collocation_shift", 0.0, "must be in (0, 0.5)"),
    ("solver", "collocation_shift", 0.5, "must be in (0, 0.5)"),
    ("solver", "collocation_shift", 1e-16, "must be in [1e-06, 0.45] (of local thickness)"),
    ("solver", "collocation_shift", 0.46, "must be in [1e-06, 0.45] (of local thickness)"),
    ("solver", "kutta_fraction", 0.0, "must be in (0, 1]"),
    ("solver", "kutta_fraction", 1e-14, "must be in [1e-06, 1]"),
]


@pytest.mark.parametrize(("table", "key", "value", "reason"), OUT_OF_RANGE)
def test_out_of_range_values_are_refused(table, key, value, reason):
    err = refuse({table: {key: value}})
    assert err.path == f"{table}.{key}"
    assert err.value == value
    assert reason in err.reason
    assert str(err).startswith(f"case error: {table}.{key} = ")


ON_THE_EDGE = [
    ("foil", "thickness", 0.5),
    ("foil", "panels", 20),
    ("foil", "panels", 4000),
    ("motion", "pivot", 1.0),
    ("motion", "pitch_amplitude_deg", 59.9),
    ("motion", "heave_phase_deg", -360.0),
    ("solver", "steps_per_cycle", 8),
    ("solver", "relaxation", 1.0),
    ("solver", "collocation_shift", 1e-6),
    ("solver", "collocation_shift", 0.45),
    ("solver", "kutta_fraction", 1e-6),
    ("solver", "coupling", "fixed_point"),
    ("foil", "pi_k_form", "printed"),
]


@pytest.mark.parametrize(("table", "key", "value"), ON_THE_EDGE)
def test_values_on_the_edge_of_the_range_are_accepted(table, key, value):
    case = case_from_dict({table: {key: value}})
    assert getattr(getattr(case, table), key) == value


def test_the_message_is_one_line_with_path_value_and_range():
    err = refuse({"foil": {"chord": -0.1}})
    assert str(err) == "case error: foil.chord = -0.1: must be > 0 (m)"
    assert "\n" not in str(err)
    assert isinstance(err, FlexfinError)


# --------------------------------------------------------------------------
# Types and keys
# --------------------------------------------------------------------------

@pytest.mark.parametrize(("data", "path", "reason"), [
    ({"foil": {"chord": "0.1"}}, "foil.chord", "must be a number > 0 (m)"),
    ({"foil": {"chord": True}}, "foil.chord", "must be a number"),
    ({"foil": {"panels": 150.0}}, "foil.panels", "an even integer (half on each side) in [20, 4000]"),
    ({"foil": {"panels": "150"}}, "foil.panels", "an even integer"),
    ({"foil": {"section": 12}}, "foil.section", "must be a string"),
    ({"solver": {"steps_per_cycle": 150.5}}, "solver.steps_per_cycle", "must be an integer >= 8"),
    ({"foil": 3}, "foil", "must be a table ([foil] in TOML)"),
    ({"hinge": {"position": 0.4, "pi_k": 0.3}}, "hinge", "array of tables ([[hinge]]"),
    ({"hinge": [3]}, "hinge[0]", "must be a table ([[hinge]] in TOML)"),
    ({"solver": {"fsi_tolerance": math.nan}}, "solver.fsi_tolerance", "finite"),
    ({"fluid": {"speed": math.inf}}, "fluid.speed", "finite"),
])
def test_wrong_types_are_refused(data, path, reason):
    err = refuse(data)
    assert err.path == path
    assert reason in err.reason


def test_unknown_keys_are_refused_with_the_allowed_ones():
    err = refuse({"foil": {"chrod": 0.1}})
    assert err.path == "foil.chrod"
    assert "unknown key" in err.reason and "chord" in err.reason
    err = refuse({"wing": {}})
    assert err.path == "wing"
    assert "fluid, foil, motion, hinge, beam, solver" in err.reason
    err = refuse({"hinge": [hinge(0.4) | {"pik": 0.3}]})
    assert err.path == "hinge[0].pik"


def test_numpy_values_are_accepted():
    case = case_from_dict({"foil": {"panels": np.int64(100), "chord": np.float32(0.25)}})
    assert case.foil.panels == 100 and isinstance(case.foil.panels, int)
    assert case.foil.chord == pytest.approx(0.25)


def test_integers_are_accepted_for_real_numbers():
    case = case_from_dict({"motion": {"frequency": 2}})
    assert case.motion.frequency == 2.0 and isinstance(case.motion.frequency, float)


# --------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------

def test_a_naca_name_sets_the_thickness():
    assert case_from_dict({"foil": {"section": "naca0012"}}).foil.thickness == 0.12
    assert case_from_dict({"foil": {"section": "NACA0015"}}).foil.section == "naca0015"
    case = case_from_dict({"foil": {"section": "naca0012", "thickness": 0.12}})
    assert case.foil.thickness == 0.12


def test_a_naca_name_and_another_thickness_are_refused():
    err = refuse({"foil": {"section": "naca0012", "thickness": 0.1}})
    assert err.path == "foil.thickness" and err.value == 0.1
    assert "0.12" in err.reason and "naca0012" in err.reason


@pytest.mark.parametrize(("section", "reason"), [
    ("naca2412", "symmetric"),
    ("wing", '"teardrop" or "naca00XX"'),
    ("naca12", '"teardrop" or "naca00XX"'),
])
def test_unknown_sections_are_refused(section, reason):
    err = refuse({"foil": {"section": section}})
    assert err.path == "foil.section"
    assert reason in err.reason


def test_a_naca_section_thicker_than_allowed_is_refused():
    err = refuse({"foil": {"section": "naca0060"}})
    assert err.path == "foil.thickness" and "(0, 0.5]" in err.reason


# --------------------------------------------------------------------------
# Motion
# --------------------------------------------------------------------------

def test_a_case_that_does_not_move_is_refused():
    err = refuse({"motion": {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.0}})
    assert err.path == "motion.pitch_amplitude_deg"
    assert "both 0" in err.reason and "heave_amplitude" in err.reason


def test_pure_heave_and_pure_pitch_are_accepted():
    heave = case_from_dict({"motion": {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.0025}})
    assert heave.motion.heave_amplitude == 0.0025
    assert case_from_dict({"motion": {"pitch_amplitude_deg": 1.0}}).motion.heave_amplitude == 0


# --------------------------------------------------------------------------
# Hinges
# --------------------------------------------------------------------------

def test_a_hinge_needs_a_position():
    err = refuse({"hinge": [{"pi_k": 0.3}]})
    assert err.path == "hinge[0].position"
    assert err.value is CaseError.MISSING
    assert "required" in err.reason and "[0, 1) (x/c)" in err.reason
    assert "= <missing>" in str(err)


@pytest.mark.parametrize(("spec", "path", "reason"), [
    ({}, "hinge[1].pi_k", "give pi_k"),
    ({"pi_k": 0.3, "stiffness": 1.0}, "hinge[1].stiffness", "not both"),
    ({"pi_k": 0.0}, "hinge[1].pi_k", "must be > 0"),
    ({"stiffness": -1.0}, "hinge[1].stiffness", "must be > 0 (N m/rad per unit span)"),
    ({"pi_k": 0.3, "damping": -1e-3}, "hinge[1].damping", "must be >= 0 (N m s/rad"),
])
def test_a_hinge_has_exactly_one_spring(spec, path, reason):
    err = refuse({"hinge": [hinge(0.2), {"position": 0.6, **spec}]})
    assert err.path == path
    assert reason in err.reason


@pytest.mark.parametrize("position", [-0.1, 1.0, 1.2])
def test_hinge_positions_outside_the_chord_are_refused(position):
    err = refuse({"hinge": [hinge(position)]})
    assert err.path == "hinge[0].position"
    assert "[0, 1) (x/c)" in err.reason


def test_hinges_must_be_distinct_and_two_panel_lengths_apart():
    # 150 panels: 75 per side, two panel lengths ~ 2 c / 75 = 0.0267 c.
    foil = {"panels": 150}
    err = refuse({"foil": foil, "hinge": [hinge(0.4), hinge(0.4)]})
    assert err.path == "hinge[1].position" and "duplicates hinge[0]" in err.reason
    err = refuse({"foil": foil, "hinge": [hinge(0.4), hinge(0.42)]})
    assert err.path == "hinge[1].position"
    assert "2 panel lengths" in err.reason and "0.02667" in err.reason
    assert case_from_dict({"foil": foil, "hinge": [hinge(0.4), hinge(0.43)]}).hinges[1].position == 0.43
    # With more panels the same pair fits.
    case = case_from_dict({"foil": {"panels": 400}, "hinge": [hinge(0.4), hinge(0.42)]})
    assert len(case.hinges) == 2


def test_hinges_keep_clear_of_the_edges():
    foil = {"panels": 150}
    err = refuse({"foil": foil, "hinge": [hinge(0.99)]})
    assert err.path == "hinge[0].position" and "trailing edge" in err.reason
    err = refuse({"foil": foil, "hinge": [hinge(0.01)]})
    assert err.path == "hinge[0].position" and "leading edge" in err.reason
    # A spring at the leading edge itself (Moore's problem) is allowed.
    assert case_from_dict({"hinge": [hinge(0.0)]}).hinges[0].position == 0.0


def test_hinges_may_be_given_in_any_order():
    case = case_from_dict({"hinge": [hinge(0.7), hinge(0.2)]})
    assert [h.position for h in case.hinge] == [0.7, 0.2]  # the file's order
    assert [h.position for h in case.hinges] == [0.2, 0.7]  # LE to TE
    err = refuse({"foil": {"panels": 150}, "hinge": [hinge(0.7), hinge(0.2), hinge(0.71)]})
    assert err.path == "hinge[2].position" and "hinge[0].position = 0.7" in err.reason


def test_models_built_directly_raise_case_errors_too():
    with pytest.raises(CaseError, match=r"foil\.chord = -1: must be > 0 \(m\)"):
        FoilConfig(chord=-1)
    with pytest.raises(CaseError, match="hinge.position"):
        HingeConfig(position=1.5, pi_k=0.3)
    with pytest.raises(CaseError, match=r"^case error: hinge\[0\]\.pi_k"):
        Case(hinge=[{"position": 0.5}])


# --------------------------------------------------------------------------
# Pi_k <-> stiffness
# --------------------------------------------------------------------------

def test_stiffness_of_the_papers_one_hinge_case():
    """lambda = 0.4, Pi_k = 0.3, rho = 1000 kg/m^3, c = 0.1 m, f = 2.87 Hz, b = 1 m.

    rho b c^4 f^2 = 1000 * 1e-4 * 2.87^2 = 0.82369 N m.
    corrected: (1 - 0.4)^2 = 0.36, 0.36 / 0.3 = 1.2, k = 1.2^2 * 0.82369 = 1.1861136 N m/rad.
    printed:   1 - 0.4^2 = 0.84,  0.84 / 0.3 = 2.8, k = 2.8^2 * 0.82369 = 6.4577296 N m/rad.
    """
    assert stiffness_from_pi_k(0.3, 0.4, **PAPER) == pytest.approx(1.1861136, rel=1e-12)
    assert stiffness_from_pi_k(0.3, 0.4, **PAPER, form="printed") == \
        pytest.approx(6.4577296, rel=1e-12)
    assert pi_k_from_stiffness(1.1861136, 0.4, **PAPER) == pytest.approx(0.3, rel=1e-12)


def test_stiffness_scales_with_span_and_as_one_minus_lambda_to_the_fourth():
    k = stiffness_from_pi_k(0.3, 0.0, **PAPER)
    assert stiffness_from_pi_k(0.3, 0.0, **PAPER, span=2.0) == pytest.approx(2 * k)
    # SPEC Sec. 4: at fixed Pi_k the stiffness scales as (1 - lambda)^4.
    assert stiffness_from_pi_k(0.3, 0.5, **PAPER) == pytest.approx(k / 16)
    assert flexion_factor(0.5) == 0.25 and flexion_factor(0.5, "printed") == 0.75


@given(pi_k=st.floats(1e-3, 10.0), position=st.floats(0.0, 0.95),
       form=st.sampled_from(["corrected", "printed"]))
def test_pi_k_and_stiffness_round_trip(pi_k, position, form):
    k = stiffness_from_pi_k(pi_k, position, **PAPER, form=form)
    assert k > 0
    assert pi_k_from_stiffness(k, position, **PAPER, form=form) == pytest.approx(pi_k, rel=1e-12)


def test_the_conversion_works_on_arrays():
    pi_k = np.array([0.1, 0.3, 1.0])
    k = stiffness_from_pi_k(pi_k, 0.4, **PAPER)
    assert k.shape == (3,)
    np.testing.assert_allclose(pi_k_from_stiffness(k, 0.4, **PAPER), pi_k)


@pytest.mark.parametrize("call", [
    lambda: stiffness_from_pi_k(0.0, 0.4, **PAPER),
    lambda: stiffness_from_pi_k(0.3, 1.0, **PAPER),
    lambda: pi_k_from_stiffness(-1.0, 0.4, **PAPER),
    lambda: stiffness_from_pi_k(0.3, 0.4, **PAPER, form="square"),
    lambda: stiffness_from_pi_k(0.3, 0.4, density=1000.0, chord=0.0, frequency=2.87),
])
def test_the_conversion_refuses_meaningless_input(call):
    with pytest.raises(ValueError):
        call()


def test_case_hinge_stiffnesses_and_pi_k_follow_the_sorted_hinges():
    case = case_from_dict({"hinge": [hinge(0.7, stiffness=0.5), hinge(0.4)]})
    k04 = stiffness_from_pi_k(0.3, 0.4, **PAPER)
    assert case.hinge_stiffnesses == pytest.approx([k04, 0.5])
    assert case.hinge_pi_k == pytest.approx([0.3, pi_k_from_stiffness(0.5, 0.7, **PAPER)])


def test_case_stiffness_uses_the_chosen_pi_k_form_and_the_fluid_density():
    printed = case_from_dict({"foil": {"pi_k_form": "printed"}, "hinge": [hinge(0.4)]})
    assert printed.hinge_stiffnesses == pytest.approx([6.4577296])
    light = case_from_dict({"fluid": {"density": 500.0}, "hinge": [hinge(0.4)]})
    assert light.hinge_stiffnesses == pytest.approx([1.1861136 / 2])


# --------------------------------------------------------------------------
# Files and TOML
# --------------------------------------------------------------------------

def test_to_toml_round_trips(tmp_path):
    case = case_from_dict({
        "foil": {"section": "naca0012", "panels": 200},
        "motion": {"heave_amplitude": 0.01, "heave_phase_deg": -45.0},
        "hinge": [hinge(0.7), hinge(0.2, stiffness=0.05, damping=1e-4)],
        "solver": {"coupling": "fixed_point", "fsi_tolerance": 1e-10},
    })
    text = case.to_toml()
    assert text.count("[[hinge]]") == 2
    assert case_from_dict(tomllib.loads(text)) == case
    path = tmp_path / "case.toml"
    path.write_text(text)
    assert load_case(path) == case
    assert load_case(str(path)) == case


def test_to_toml_of_a_rigid_foil_has_no_hinge():
    text = Case().to_toml()
    assert "hinge" not in text
    assert case_from_dict(tomllib.loads(text)) == Case()


def test_load_case_reports_key_errors(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[foil]\nchord = -0.1\n")
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert str(info.value) == "case error: foil.chord = -0.1: must be > 0 (m)"
    assert info.value.file == str(path)


def test_load_case_reports_a_missing_file(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert info.value.path == "" and "no such file" in str(info.value)
    assert str(path) in str(info.value)


def test_load_case_reports_bad_syntax_with_its_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[foil]\nchord = = 0.1\n")
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert "invalid TOML" in info.value.reason and "line 2" in info.value.reason


def test_load_case_refuses_a_directory(tmp_path):
    with pytest.raises(CaseError, match="directory"):
        load_case(tmp_path)


def test_the_array_of_tables_syntax_gives_hinges(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text("[[hinge]]\nposition = 0.2\npi_k = 0.35\n\n"
                    "[[hinge]]\nposition = 0.7\npi_k = 0.35\n")
    assert [h.position for h in load_case(path).hinges] == [0.2, 0.7]


@pytest.mark.parametrize("name", ["baseline", "one_hinge", "two_hinges", "heave_thin", "pitch_thin"])
def test_the_examples_load(name):
    case = load_case(EXAMPLES / f"{name}.toml")
    assert case.reduced_frequency == pytest.approx(2.87)


def test_the_examples_say_what_they_are():
    baseline = load_case(EXAMPLES / "baseline.toml")
    assert baseline.hinges == [] and baseline.solver.max_cycles == 8
    assert [h.position for h in load_case(EXAMPLES / "one_hinge.toml").hinges] == [0.4]
    assert load_case(EXAMPLES / "two_hinges.toml").hinge_pi_k == [0.35, 0.35]
    heave = load_case(EXAMPLES / "heave_thin.toml")
    assert heave.motion.pitch_amplitude_deg == 0 and heave.motion.heave_amplitude == 0.0025
    assert heave.foil.thickness == 0.01
    pitch = load_case(EXAMPLES / "pitch_thin.toml")
    assert pitch.motion.pitch_amplitude_deg == 1.0 and pitch.foil.thickness == 0.01


# --------------------------------------------------------------------------
# Updates
# --------------------------------------------------------------------------

def test_with_updates_returns_a_new_validated_case():
    case = case_from_dict({"hinge": [hinge(0.4)]})
    new = case.with_updates({"hinge[0].pi_k": 0.2, "motion.frequency": 2})
    assert new.hinges[0].pi_k == 0.2 and new.motion.frequency == 2.0
    assert case.hinges[0].pi_k == 0.3 and case.motion.frequency == 2.87
    assert case.with_updates({}) == case


def test_with_updates_validates_the_result():
    with pytest.raises(CaseError, match=r"motion\.frequency = -1: must be > 0 \(Hz\)"):
        Case().with_updates({"motion.frequency": -1})
    with pytest.raises(CaseError, match=r"solver\.min_cycles"):
        Case().with_updates({"solver.max_cycles": 2})


@pytest.mark.parametrize(("key", "reason"), [
    ("motion.freq", "unknown key 'freq'"),
    ("flow.speed", "unknown key 'flow'"),
    ("hinge[3].pi_k", "no such hinge"),
    ("hinge.pi_k", "needs an index"),
    ("foil[0].chord", "only follows hinge"),
    ("motion.frequency.value", "unknown key"),
    ("motion..frequency", "not a key path"),
])
def test_with_updates_refuses_unknown_paths(key, reason):
    case = case_from_dict({"hinge": [hinge(0.4)]})
    with pytest.raises(CaseError) as info:
        case.with_updates({key: 1.0})
    assert info.value.path == key and reason in info.value.reason


def test_with_updates_swaps_pi_k_and_stiffness():
    case = case_from_dict({"hinge": [hinge(0.4)]})
    stiff = case.with_updates({"hinge[0].stiffness": 2.0})
    assert (stiff.hinges[0].pi_k, stiff.hinges[0].stiffness) == (None, 2.0)
    back = stiff.with_updates({"hinge[0].pi_k": 0.3})
    assert back == case


def test_with_updates_sets_every_hinge_with_a_star():
    case = load_case(EXAMPLES / "two_hinges.toml")
    assert case.with_updates({"hinge[*].pi_k": 0.5}).hinge_pi_k == [0.5, 0.5]
    with pytest.raises(CaseError, match="no hinges"):
        Case().with_updates({"hinge[*].pi_k": 0.5})


def test_with_updates_replaces_whole_tables_and_lists():
    case = Case().with_updates({"hinge": [hinge(0.6)]})
    assert [h.position for h in case.hinges] == [0.6]
    assert case.with_updates({"hinge": []}).hinges == []
    assert case.with_updates({"foil": {"chord": 0.2}}).foil.chord == 0.2


def test_with_updates_none_restores_the_default():
    case = case_from_dict({"hinge": [hinge(0.4, pi_k=0.3, damping=0.1)]})
    assert case.with_updates({"hinge[0].damping": None}).hinges[0].damping == 0.0


def test_with_updates_of_the_section_follows_naca_thickness():
    case = Case()
    assert case.with_updates({"foil.section": "naca0015"}).foil.thickness == 0.15
    both = case.with_updates({"foil.section": "naca0012", "foil.thickness": 0.12})
    assert both.foil.thickness == 0.12
    with pytest.raises(CaseError, match="foil.thickness"):
        case.with_updates({"foil.thickness": 0.2, "foil.section": "naca0012"})


def test_with_updates_accepts_numpy_values():
    new = Case().with_updates({"foil.panels": np.int64(60), "motion.frequency": np.float64(1.5)})
    assert new.foil.panels == 60 and new.motion.frequency == 1.5


# --------------------------------------------------------------------------
# Errors cross process boundaries (sweeps use process pools)
# --------------------------------------------------------------------------

def test_errors_pickle():
    err = pickle.loads(pickle.dumps(CaseError("foil.chord", -0.1, "must be > 0 (m)", file="a.toml")))
    assert (err.path, err.value, err.reason, err.file) == ("foil.chord", -0.1, "must be > 0 (m)",
                                                          "a.toml")
    sim = pickle.loads(pickle.dumps(SimulationError("blew up", step=3, time=0.1,
                                                    quantity="wake", partial=object())))
    assert (sim.step, sim.time, sim.quantity, sim.message, sim.partial) == \
        (3, 0.1, "wake", "blew up", None)
    conv = pickle.loads(pickle.dumps(ConvergenceError("no", step=1, time=0.0, quantity="hinge angle",
                                                      iterations=200, residual=1e-3)))
    assert isinstance(conv, SimulationError) and (conv.iterations, conv.residual) == (200, 1e-3)


def test_simulation_error_message_names_step_time_and_quantity():
    err = SimulationError("is not finite", step=12, time=0.25, quantity="surface potential")
    assert str(err) == "simulation error at step 12, t = 0.25 s: surface potential: is not finite"


def test_pivot_behind_the_first_hinge_is_refused():
    from flexfin.case import case_from_dict
    from flexfin.errors import CaseError
    with pytest.raises(CaseError) as err:
        case_from_dict({"motion": {"pivot": 0.5}, "hinge": [{"position": 0.2, "pi_k": 0.3}]})
    assert err.value.path == "motion.pivot"
    assert "driven element" in str(err.value)


def test_a_sweep_file_given_as_a_case_says_so(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text('base = "case.toml"\n[[axis]]\nkey = "motion.frequency"\nvalues = [1.0]\n')
    with pytest.raises(CaseError, match="sweep file.*flexfin sweep"):
        load_case(path)
