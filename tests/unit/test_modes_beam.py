"""``flexfin modes`` on [beam] plates: every mode found once, each damping
ratio with its error bound (docs/linear.md, "Modes"), and a property test
over valid [beam] inputs (no traceback: finite modes or one line)."""

from __future__ import annotations

import copy
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

from beam_modes_fuzz import beam_cases, finite  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from flexfin.case import case_from_dict  # noqa: E402
from flexfin.cli import app  # noqa: E402
from flexfin.errors import CaseError  # noqa: E402
from flexfin.linear import modal  # noqa: E402
from flexfin.linear.modal import Mode, ModeSearchError, modes  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
GRADED = tomllib.loads((EXAMPLES / "graded_plate.toml").read_text())


def graded(mass_ratio="as is", **beam) -> dict:
    case = copy.deepcopy(GRADED)
    if mass_ratio is None:
        case["beam"].pop("mass_ratio")
    elif mass_ratio != "as is":
        case["beam"]["mass_ratio"] = mass_ratio
    case["beam"].update(beam)
    return case


def check_mode_set(found, n_hinges: int) -> None:
    """n distinct modes, finite, each zeta with a finite bound."""
    assert len(found.modes) == n_hinges
    omegas = np.array([m.omega for m in found.modes])
    for m in found.modes:
        assert finite(m.natural_frequency, m.damping_ratio, m.damping_error)
        assert m.damping_error >= 0
    gaps = np.abs(omegas[:, None] - omegas[None, :]) + np.eye(omegas.size) * 1e300
    assert np.all(gaps > modal.DEDUPLICATE * np.abs(omegas)[:, None])


@pytest.mark.parametrize("mass_ratio", ["as is", 0.5, None])
def test_graded_plate_modes_are_distinct_and_none_is_negative(mass_ratio):
    """graded_plate.toml (8 hinges): once 134.446 Hz twice, and a NaN
    traceback with mass_ratio 0.5 or the section's own mass. These plates
    are stable (their time-domain runs settle): no reported zeta < 0."""
    found = modes(case_from_dict(graded(mass_ratio)), resonance=False)
    check_mode_set(found, 8)
    assert all(m.reported_damping_ratio >= 0 for m in found.modes)
    # The first mode: the fluid-dominated plate's (docs/studies/graded.md; the
    # measured 4.061 Hz of the CLI test), a few % of damping, resolved.
    first = found.modes[0]
    assert first.damping_resolved and 0 < first.damping_ratio < 0.2


def test_the_modes_of_a_nearly_massless_fluid_are_the_vacuum_modes():
    """Fluid density x 1e-6 with EI and m kept (S and mass_ratio scaled back):
    the coupled modes must tend to the structure's own eigenproblem
    K phi = w^2 M phi. The added mass of the tail modes is up to ~50 times
    the plate's at rho (graded_plate, measured), so 1e-6 rho shifts them
    by < 3e-5; asserted 1e-3."""
    scale = 1e-6
    case = graded(0.5 / scale, S=150.0 / scale)
    case["fluid"]["density"] *= scale
    case["foil"]["density"] = 1.0  # unused (mass_ratio), within the allowed rho_s / rho
    loaded = case_from_dict(case)
    coupled = modes(loaded, resonance=False)
    vacuum = modes(loaded, vacuum=True)
    check_mode_set(coupled, 8)
    np.testing.assert_allclose([m.natural_frequency for m in coupled.modes],
                               [m.natural_frequency for m in vacuum.modes], rtol=1e-3)


def test_a_zeta_within_its_bound_is_reported_zero_a_resolved_negative_stays():
    rounding = Mode(omega=complex(100.0, -1e-5), shape=np.ones(1), error=1e-5)
    flutter = Mode(omega=complex(100.0, -1.0), shape=np.ones(1), error=1e-5)
    assert rounding.damping_ratio < 0 and not rounding.damping_resolved
    assert rounding.reported_damping_ratio == 0.0
    assert flutter.damping_resolved and flutter.reported_damping_ratio == pytest.approx(-0.01, 1e-4)
    assert flutter.damping_error == pytest.approx(2e-5 / abs(flutter.omega), rel=1e-12)


def test_a_mode_that_cannot_be_followed_is_one_line_and_exit_1(monkeypatch):
    def fail(*args, **kwargs):
        raise ModeSearchError("found 7 of the 8 coupled modes (...); the others could not be "
                              "followed: the root search did not converge (started at 2000 Hz)")
    monkeypatch.setattr(modal, "coupled_modes", fail)
    result = CliRunner().invoke(app, ["modes", str(EXAMPLES / "graded_plate.toml")])
    assert result.exit_code == 1
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert "could not be followed" in result.output


def test_the_modes_table_prints_each_zeta_with_its_bound():
    result = CliRunner().invoke(app, ["modes", str(EXAMPLES / "graded_plate.toml")])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 8 and all("+-" in row for row in rows)


def _modes_or_one_line(case: dict) -> None:
    try:
        loaded = case_from_dict(case)
    except CaseError:  # refused at load, as `run` refuses it
        return
    try:
        found = modes(loaded, resonance=False)
    except ModeSearchError as err:
        assert "\n" not in str(err) and ("could not" in str(err) or "no " in str(err))
        return
    check_mode_set(found, len(loaded.hinges))


@settings(max_examples=5, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(case=beam_cases(max_hinges=6, panels=(60, 80)))
def test_modes_of_any_beam_plate_are_finite_or_one_line(case):
    _modes_or_one_line(case)


@pytest.mark.slow
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(case=beam_cases(max_hinges=32, panels=(100, 200, 400)))
def test_modes_of_any_beam_plate_are_finite_or_one_line_large(case):
    _modes_or_one_line(case)
