"""The wake-model switches of [solver]: a prescribed
wake convects at U without roll-up, and the Kutta panel's length and
direction can follow the group's public code instead of ours."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate

SMALL = {"foil": {"panels": 60}, "solver": {"steps_per_cycle": 40, "max_cycles": 2,
                                            "min_cycles": 2}}


def run(**solver):
    return simulate(case_from_dict(SMALL | {"solver": SMALL["solver"] | solver}), progress=False)


def test_a_prescribed_wake_drifts_with_the_stream():
    """From one step to the next every shed node moves by exactly (U dt, 0)."""
    def moves(wake_model):
        snapshots = []
        case = case_from_dict(SMALL | {"solver": SMALL["solver"] | {"wake": wake_model}})
        simulate(case, progress=False, observer=lambda step: snapshots.append(
            step.wake.nodes[: step.wake.n_nodes - 2].copy()))
        before, after = snapshots[-2], snapshots[-1]
        return after[: before.shape[0]] - before

    dt = 1.0 / (2.87 * 40)
    prescribed = moves("prescribed")
    np.testing.assert_allclose(prescribed[:, 0], 0.1 * dt, rtol=1e-12)
    np.testing.assert_allclose(prescribed[:, 1], 0.0, atol=1e-15)
    free = moves("free")  # the free wake is moved by the induced velocity too
    assert np.max(np.abs(free[:, 1])) > 0.05 * 0.1 * dt


def test_the_default_kutta_panel_is_the_documented_one():
    default, explicit = run(), run(kutta_length="slip", kutta_fraction=0.3,
                                   kutta_direction="bisector", wake="free")
    assert default.metrics == explicit.metrics


@pytest.mark.parametrize("change", [{"kutta_length": "freestream"}, {"kutta_fraction": 0.6},
                                    {"kutta_direction": "freestream"}])
def test_each_kutta_switch_changes_the_run_a_little(change):
    base, other = run().metrics, run(**change).metrics
    assert other["Ct"] != base["Ct"]
    assert other["Ct"] == pytest.approx(base["Ct"], rel=0.15)
