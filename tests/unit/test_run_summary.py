"""The table `flexfin run` prints: every value with its unit and meaning,
and which Cp is "the" Cp (SPEC Sec. 5, docs/studies/efficiency.md)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from flexfin.cli import app
from flexfin.results.result import INFO_KEYS, METRIC_KEYS

ONE_HINGE = """\
[foil]
panels = 40
[motion]
pitch_amplitude_deg = 5.0
[[hinge]]
position = 0.4
pi_k = 0.3
[solver]
steps_per_cycle = 20
max_cycles = 2
min_cycles = 1
"""


def _run(*args) -> tuple[str, str]:
    try:
        runner = CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 always separates them
        runner = CliRunner()
    result = runner.invoke(app, ["run", *map(str, args)])
    assert result.exit_code == 0, result.output
    return result.stdout, result.stderr


def _rows(stdout: str) -> dict[str, list[str]]:
    """key -> the rest of its line, split, for the table's lines."""
    return {line.split()[0]: line.split()[1:] for line in stdout.splitlines()
            if line and not line.startswith((" ", "note:"))}


@pytest.fixture
def one_hinge(tmp_path):
    path = tmp_path / "one.toml"
    path.write_text(ONE_HINGE)
    return path


def test_the_table_gives_units_and_the_same_numbers_as_the_json(one_hinge):
    table, _ = _run(one_hinge)
    as_json = json.loads(_run(one_hinge, "--json")[0].splitlines()[-1])
    rows = _rows(table)
    assert list(rows)[:3] == ["Ct", "Cp", "eta"]
    for key in (*METRIC_KEYS, *INFO_KEYS):
        value, unit = rows[key][0], rows[key][1]
        # %.6g of the same deterministic run (fsi iterations and wall time vary little
        # but are not bit-reproducible: only their presence is checked).
        if key not in ("wall_time_s", "fsi_iterations_mean"):
            assert float(value) == pytest.approx(as_json[key], rel=1e-5), key
        assert unit == {"A": "m", "wall_time_s": "s"}.get(key, "-" if key in METRIC_KEYS
                                                         else unit), key
    assert rows["A"][1] == "m" and rows["wall_time_s"][1] == "s"
    assert "thrust coefficient" in " ".join(rows["Ct"])


def test_the_table_says_which_cp_is_the_cp_and_why_three_differ(one_hinge, tiny_case):
    flexible, _ = _run(one_hinge)
    notes = " ".join(line.strip().removeprefix("note:") for line in flexible.splitlines()
                     if line.startswith(("note:", " ")))
    assert 'Cp is "the" Cp' in notes and "eta = Ct / Cp" in notes
    assert "inertia" in notes and "eta_actuator" in notes and "Cp_fluid" in notes
    assert "dimensionless" in notes
    rigid, _ = _run(tiny_case)
    assert 'Cp is "the" Cp' in rigid and "inertia" not in rigid
