"""Progress bars: `flexfin run`'s total is the expected step count, and a
sweep's cases draw no bar of their own over the sweep's."""

import io
import re
import sys

import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate
from flexfin.sweep import run_sweep

TINY = {"foil": {"panels": 40}, "motion": {"pitch_amplitude_deg": 5.0},
        "solver": {"steps_per_cycle": 20, "min_cycles": 2, "max_cycles": 10}}


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, as a user's is."""

    def isatty(self) -> bool:
        return True


def _totals(text: str) -> list[int]:
    """The totals that tqdm drew ("12/40"), in order, each once."""
    seen: list[int] = []
    for total in (int(m) for m in re.findall(r"\d+/(\d+)", text)):
        if not seen or seen[-1] != total:
            seen.append(total)
    return seen


def test_the_run_bar_counts_to_the_expected_steps_and_grows_by_cycles(capsys):
    result = simulate(case_from_dict(TINY), progress=True)
    totals = _totals(capsys.readouterr().err)
    steps = result.info["steps"]
    # First the steps to the first periodicity test (min_cycles = 2: 40),
    # never max_cycles x steps (200); then one cycle (20) more at a time, up
    # to the steps the run took (tqdm skips redraws within 0.1 s, and a bar
    # that is not kept is not drawn at its end: some totals go unseen).
    assert steps > 40 and totals[0] == 40
    assert all(b > a and (b - a) % 20 == 0 for a, b in zip(totals, totals[1:]))
    assert totals[-1] <= steps < 200


def test_sweep_cases_draw_no_bar_over_the_sweeps_own(tmp_path, monkeypatch):
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    spec = {"name": "bars", "base": TINY, "set": {"solver": {"min_cycles": 1, "max_cycles": 1}},
            "axis": [{"key": "motion.frequency", "name": "f", "values": [1.0, 2.0]}]}
    ds = run_sweep(spec, tmp_path / "bars", workers=0, progress=None)
    assert ds["status"].values.tolist() == ["done", "done"]
    err = terminal.getvalue()
    assert "bars: 2/2" in err            # the sweep's bar, in cases
    assert "step" not in err             # no case's bar (unit "step") over it


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
