"""Flexible foils against independent limits: the rigid limit of a very
stiff hinge, and the energy balance of the periodic state."""

import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate

BASE = {"foil": {"panels": 100},
        "solver": {"steps_per_cycle": 100, "max_cycles": 6, "min_cycles": 4, "coupling": "iqn"}}


def run(**extra):
    d = {k: dict(v) for k, v in BASE.items()}
    d.update(extra)
    return simulate(case_from_dict(d), progress=False)


def test_very_stiff_hinge_reproduces_the_rigid_foil():
    """Pi_k = 0.01 (a spring ~10^4 times the fluid's added-mass stiffness):
    Ct and Cp within 0.5% of the rigid solver's (SPEC Sec. 6 rigid limit)."""
    rigid = run()
    stiff = run(hinge=[{"position": 0.4, "pi_k": 0.01}])
    assert stiff.metrics["Ct"] == pytest.approx(rigid.metrics["Ct"], rel=5e-3)
    assert stiff.metrics["Cp"] == pytest.approx(rigid.metrics["Cp"], rel=5e-3)
    assert stiff.metrics["A_star"] == pytest.approx(1.0, abs=5e-3)


def test_energy_balance_with_damping():
    """Periodic state: actuator power = power into the fluid + damper losses,
    within 1%, with a damper that takes a sizeable share."""
    r = run(hinge=[{"position": 0.6, "pi_k": 0.4, "damping": 2e-3}],
            solver={**BASE["solver"], "max_cycles": 10, "min_cycles": 8})
    m = r.metrics
    assert m["Cp_damping"] > 0.05 * m["Cp_fluid"]
    assert m["Cp_actuator"] == pytest.approx(m["Cp_fluid"] + m["Cp_damping"], rel=1e-2)
