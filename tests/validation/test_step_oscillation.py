"""A run whose hinges oscillate from step to step, growing, is stopped
with the reason and the record so far, not reported as a foil's answer.

Measured on the two-hinge foil (0.2, 0.7) at Pi_k = 0.05 held at
U = 0.3357 m/s (k = 0.86), 100 panels: at 80 steps per cycle the hinge
deflections' second difference changes sign at every step and grows
1.2-1.5x per cycle (Ct -0.97, A* 1.7 after 8 cycles, 134 steps where the
coupling fell back to Aitken); at 160 steps the run is periodic in 4
cycles with Ct 0.097.
"""

from pathlib import Path

import numpy as np
import pytest

from flexfin.case import load_case
from flexfin.errors import SimulationError
from flexfin.results.metrics import step_oscillation
from flexfin.simulation.loop import simulate

TWO_HINGES = Path(__file__).resolve().parents[2] / "examples" / "two_hinges.toml"


def _stiff_fast(steps):
    return load_case(TWO_HINGES).with_updates({
        "foil.panels": 100, "solver.steps_per_cycle": steps, "solver.max_cycles": 4,
        "fluid.speed": 0.3357, "hinge[*].pi_k": 0.05})


def test_an_unresolved_stiff_chain_stops_with_the_reason_and_the_record():
    with pytest.raises(SimulationError) as err:
        simulate(_stiff_fast(80), progress=False)
    e = err.value
    assert e.quantity == "hinge deflection"
    assert "oscillates from step to step" in e.message and "steps_per_cycle" in e.message
    assert e.partial is not None and e.partial.info["steps"] == e.step + 1


def _cycle(n, amplitude, saw):
    t = np.arange(n) / n
    smooth = amplitude * np.sin(2 * np.pi * t)
    return (smooth + saw * (-1.0) ** np.arange(n))[:, None]


def test_the_detector_takes_growth_and_spares_resolved_or_decaying_motion():
    n = 80
    growing = step_oscillation(_cycle(n, 1.0, 0.1), _cycle(n, 1.0, 0.2))
    assert growing is not None and growing[0] == 0 and growing[1] > 0.2
    assert step_oscillation(_cycle(n, 1.0, 0.1), _cycle(n, 1.0, 0.095)) is None  # decaying
    assert step_oscillation(_cycle(n, 1.0, 0.0), _cycle(n, 2.0, 0.0)) is None    # smooth
    assert step_oscillation(_cycle(n, 1.0, 0.001), _cycle(n, 1.0, 0.002)) is None  # tiny
