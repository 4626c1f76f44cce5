"""The [beam] table (flexfin.case.beam): a bending-stiffness distribution
discretized as the hinge chain; its refusals, its hinges, and that a beam of
one hinge is exactly the hinged foil it stands for."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.case import case_from_dict, load_case
from flexfin.errors import CaseError
from flexfin.foil.geometry import build_foil
from flexfin.simulation.loop import simulate
from flexfin.structure.chain import make_chain

TINY = {"foil": {"panels": 60},
        "solver": {"steps_per_cycle": 40, "max_cycles": 2, "min_cycles": 2, "coupling": "iqn"}}


def beam_case(**beam):
    return case_from_dict(TINY | {"beam": {"S": 60.0} | beam})


@pytest.mark.parametrize("beam, key, text", [
    ({"S": 1.0, "EI": 1e-3}, "beam.EI", "not both"),
    ({}, "beam.S", "give S"),
    ({"S": -1.0}, "beam.S", "> 0"),
    ({"S": 1.0, "hinges": 60}, "beam.hinges", "at most"),
    ({"S": 1.0, "tip_ratio": 0.0}, "beam.tip_ratio", "> 0"),
    ({"S": 1.0, "profile": "power", "exponent": -1.0}, "beam.exponent", "[0, 20]"),
    ({"S": 1.0, "profile": "table"}, "beam.table", "needs table"),
    ({"S": 1.0, "profile": "table", "table": [[0.0, 1.0], [0.5, 0.5]]}, "beam.table", "cover"),
    ({"S": 1.0, "profile": "table", "table": [[0.0, 1.0], [0.6, 0.5], [0.4, 1.0], [1.0, 1.0]]},
     "beam.table", "increase"),
    ({"S": 1.0, "profile": "table", "table": [[0.0, 1.0], [0.5, 0.0], [1.0, 1.0]]},
     "beam.table", "> 0"),
    ({"S": 1.0, "table": [[0.0, 1.0], [1.0, 1.0]]}, "beam.table", "only with"),
    ({"S": 1.0, "spacing": "log"}, "beam.spacing", "uniform"),
])
def test_a_bad_beam_is_refused_naming_its_key(beam, key, text):
    with pytest.raises(CaseError) as info:
        case_from_dict(TINY | {"beam": beam})
    message = str(info.value)
    assert key in message and text in message and "\n" not in message


def test_a_beam_and_hinges_together_are_refused():
    with pytest.raises(CaseError, match="not both"):
        case_from_dict(TINY | {"beam": {"S": 1.0}, "hinge": [{"position": 0.5, "pi_k": 0.3}]})


def test_the_pivot_must_lie_ahead_of_the_flexible_part():
    with pytest.raises(CaseError, match="beam.start"):
        case_from_dict(TINY | {"beam": {"S": 1.0, "start": 0.3}, "motion": {"pivot": 0.5}})


def test_the_hinges_carry_ei_over_their_share_of_the_chord():
    case = beam_case(hinges=4, start=0.2, profile="linear", tip_ratio=0.5, damping=0.01)
    ei = 60.0 * 1000.0 * 0.1**2 * 0.1**3
    x = np.array([h.position for h in case.hinges])
    np.testing.assert_allclose(x, [0.2, 0.4, 0.6, 0.8])
    share = np.array([0.1, 0.2, 0.2, 0.2]) * 0.1          # m
    ratio = 1.0 - 0.5 * (x - 0.2) / 0.8
    k = np.array([h.stiffness for h in case.hinges])
    np.testing.assert_allclose(k, ei * ratio / share)
    np.testing.assert_allclose([h.damping for h in case.hinges], 0.01 * k)


def test_a_beam_case_survives_its_toml(tmp_path):
    case = beam_case(hinges=3, profile="table", table=[[0.0, 1.0], [0.5, 0.4], [1.0, 0.2]])
    path = tmp_path / "beam.toml"
    path.write_text(case.to_toml())
    assert load_case(path) == case


def test_a_uniform_mass_ratio_replaces_the_section_mass():
    case = beam_case(hinges=4, mass_ratio=0.5)
    geometry = build_foil(0.1, "teardrop", 0.1, 60, tuple(h.position for h in case.hinges))
    chain = make_chain(case, geometry)
    m = 0.5 * 1000.0 * 0.1                                 # kg per m of chord, per m span
    np.testing.assert_allclose(chain.mass, m * chain.lengths)
    np.testing.assert_allclose(chain.static, m * chain.lengths**2 / 2)
    np.testing.assert_allclose(chain.inertia, m * chain.lengths**3 / 3)


def test_a_beam_of_one_hinge_is_the_hinged_foil_it_stands_for():
    """One hinge at start with half the flexible chord as its share:
    k = 2 EI / ((1 - start) c); the runs must be identical."""
    start, S = 0.4, 40.0
    ei = S * 1000.0 * 0.1**2 * 0.1**3
    beam = simulate(beam_case(hinges=1, start=start, S=S), progress=False)
    hinge = simulate(case_from_dict(TINY | {"hinge": [
        {"position": start, "stiffness": 2 * ei / ((1 - start) * 0.1)}]}), progress=False)
    for key in ("Ct", "Cp", "eta", "A_star"):
        assert beam.metrics[key] == hinge.metrics[key]



@pytest.mark.parametrize("beam, key", [({"S": 1e-9}, "beam.S"), ({"EI": 1e9}, "beam.EI"),
                                       ({"S": 60.0, "damping": 1e6}, "beam.damping")])
def test_a_beam_outside_the_model_limits_is_refused_by_its_own_key(beam, key):
    with pytest.raises(CaseError) as info:
        case_from_dict(TINY | {"beam": beam})
    assert str(info.value).startswith(f"case error: {key} = ") and "\n" not in str(info.value)
