"""Leading-edge shedding and skin friction together: the shear acts on the
loads of a shedding step as on an attached one."""

from __future__ import annotations

import pytest

from flexfin.case import load_case
from flexfin.simulation.loop import simulate
from flexfin.studies.runner import examples_dir

# (the shedding kernels compile in one xdist worker: --dist loadgroup)
pytestmark = [pytest.mark.filterwarnings("ignore::flexfin.errors.NotPeriodicWarning"),
              pytest.mark.xdist_group("numba-lesp")]


def _run(**updates):
    case = load_case(examples_dir() / "one_hinge.toml").with_updates(
        {"foil.panels": 60, "solver.steps_per_cycle": 40, "solver.min_cycles": 2,
         "solver.max_cycles": 2, "fluid.viscosity": 1.0e-6,
         "solver.skin_friction": "boundary_layer", **updates})
    return simulate(case, progress=False)


def test_a_shedding_run_carries_the_friction_and_a_huge_critical_value_is_the_attached_run():
    attached = _run()
    never = _run(**{"solver.leading_edge": "lesp", "solver.lesp_critical": 10.0})
    for key in ("Ct", "Cp", "Cd_friction", "Cp_friction", "eta_net"):
        assert never.metrics[key] == pytest.approx(attached.metrics[key], rel=1e-12), key
    shedding = _run(**{"solver.leading_edge": "lesp", "solver.lesp_critical": 0.05})
    assert shedding.info["lev_count"] > 0
    # The shear is there, and of the attached run's size (measured: 8.3 % lower with 49 vortices shed).
    assert shedding.metrics["Cd_friction"] == pytest.approx(attached.metrics["Cd_friction"],
                                                            rel=0.25)
    assert shedding.metrics["Ct_net"] == pytest.approx(
        shedding.metrics["Ct"] - shedding.metrics["Cd_friction"], rel=1e-12)
