"""Convergence under panel and time-step refinement (observed orders)."""

import math

import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate


def steady_drag(panels, thickness):
    """Ct of a foil held (almost) still: d'Alembert says zero; what remains
    is the discretization's pressure-integration error."""
    case = case_from_dict({"foil": {"panels": panels, "thickness": thickness},
                           "motion": {"frequency": 1.0, "pitch_amplitude_deg": 1e-6},
                           "solver": {"steps_per_cycle": 40, "max_cycles": 2, "min_cycles": 2}})
    return simulate(case, progress=False).metrics["Ct"]


def observed_order(values, ratio=2.0):
    """Order p from three solutions on grids refined by ``ratio``."""
    a, b, c = values
    return math.log(abs((a - b) / (b - c))) / math.log(ratio)


@pytest.mark.parametrize("thickness", [0.02, 0.1])
def test_steady_drag_vanishes_at_second_order(thickness):
    drags = [steady_drag(n, thickness) for n in (76, 152, 304)]
    assert abs(drags[-1]) < 3e-4
    order = math.log(abs(drags[0] / drags[1])) / math.log(2.0) + \
        math.log(abs(drags[1] / drags[2])) / math.log(2.0)
    assert order / 2 == pytest.approx(2.0, abs=0.3)


def baseline(panels, steps):
    case = case_from_dict({"foil": {"panels": panels},
                           "solver": {"steps_per_cycle": steps, "max_cycles": 6, "min_cycles": 6}})
    return simulate(case, progress=False).metrics


@pytest.mark.slow
def test_baseline_resolution_is_converged_to_one_percent():
    """Doubling panels or steps per cycle from the default (150, 150)
    changes eta by less than 1% (the criterion for the default)."""
    ref = baseline(150, 150)
    for panels, steps in ((300, 150), (150, 300)):
        m = baseline(panels, steps)
        assert m["eta"] == pytest.approx(ref["eta"], rel=0.01)


def flexible(panels, steps):
    case = case_from_dict({"foil": {"panels": panels},
                           "hinge": [{"position": 0.8, "pi_k": 0.3}],
                           "solver": {"steps_per_cycle": steps, "max_cycles": 10, "min_cycles": 4,
                                      "coupling": "iqn"}})
    return simulate(case, progress=False).metrics


@pytest.mark.slow
def test_paper_fig2_flexible_resolution():
    """The paper's Fig. 2 case (lambda = 0.8, Pi_k = 0.3, near resonance):
    eta converges under refinement of steps and of panels; the last refinement
    (400 -> 800 steps per cycle at 150 panels; 400 -> 700 panels at 150
    steps) changes eta by less than 1% (the paper: < 4% when its 700 panels
    and 800 steps are doubled). Measured: 0.01% and 0.7%; the default
    (150, 150) is 0.1% (steps) and 2.4% (panels) from the finest values here
    (3% and 5% before the damped load quadrature and the blended hinge)."""
    steps = [flexible(150, s)["eta"] for s in (400, 800)]
    panels = [flexible(p, 150)["eta"] for p in (400, 700)]
    assert steps[0] == pytest.approx(steps[1], rel=0.01)
    assert panels[0] == pytest.approx(panels[1], rel=0.01)
