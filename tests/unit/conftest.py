"""Shared fixtures of the unit tests."""

from pathlib import Path

import pytest

TINY_CASE = """\
# A rigid foil, as small as the solver allows: seconds, not minutes.
[motion]
pitch_amplitude_deg = 5.0
[foil]
panels = 40
[solver]
steps_per_cycle = 20
max_cycles = 2
min_cycles = 1
"""


@pytest.fixture
def tiny_case(tmp_path) -> Path:
    """A case file of a rigid foil that runs in a fraction of a second."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_CASE)
    return path


@pytest.fixture
def fake_log(tmp_path, monkeypatch) -> Path:
    """The file where the sweep tests' stand-in solver
    (``sweep_stand_in.fake_runner``) logs each case's frequency, in every
    process."""
    path = tmp_path / "calls.log"
    monkeypatch.setenv("FLEXFIN_FAKE_LOG", str(path))
    return path
