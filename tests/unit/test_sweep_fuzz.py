"""Random sweep files (tests/fuzz/sweep_fuzz.py): planning refuses with one
line or gives a grid whose every point holds the values its labels say."""

from __future__ import annotations

import sys
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

from sweep_fuzz import judge, sweep_inputs  # noqa: E402


@settings(max_examples=150, deadline=None)
@given(st.integers(min_value=0, max_value=2**32))
def test_a_random_sweep_is_refused_in_one_line_or_planned_right(seed):
    sweep = next(sweep_inputs(seed, 1))
    assert judge(sweep) in ("refused", "planned"), sweep.spec
