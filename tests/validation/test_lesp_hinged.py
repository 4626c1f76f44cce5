"""Leading-edge shedding on a hinged foil: the energy identity of a run
that sheds (solver.leading_edge = "lesp" with [[hinge]], docs/separation.md,
"Hinged foils").

The LEV strength is solved inside every coupling evaluation, and the
chain integrates the loads of the step's converged evaluation, so the
identity of tests/validation/test_energy_identity.py,

    P_actuator(t) = P_fluid(t) + P_damping(t) + dE/dt,

holds with shedding as without, to the chain's time-integration error:
the same tolerance (0.5 % of the peak actuator power at each step over the
last two cycles, the cycle means to 0.5 %).
"""

import numpy as np
import pytest
from test_energy_identity import SPC, identity_residual

from flexfin.case import case_from_dict

# The leading-edge shedding kernels compile in one xdist worker, not in both
# at once (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("numba-lesp")



def hinged_case(frequency, amplitude_deg, critical=None):
    d = {"foil": {"panels": 120},
         "motion": {"frequency": frequency, "pivot": 0.0, "pitch_amplitude_deg": amplitude_deg,
                    "heave_amplitude": 0.0},
         "solver": {"steps_per_cycle": SPC, "max_cycles": 4, "min_cycles": 4, "coupling": "iqn"},
         "hinge": [{"position": 0.6, "pi_k": 0.4, "damping": 1e-3}]}
    if critical is not None:
        d["solver"].update(leading_edge="lesp", lesp_critical=critical)
    return case_from_dict(d)


@pytest.mark.parametrize("frequency,amplitude,critical", [(1.0, 8.0, 0.05), (2.87, 5.0, 0.1)],
                         ids=["k1", "k2.87"])
def test_hinged_shedding_run_energy_identity(frequency, amplitude, critical):
    """A hinged foil pitched about its leading edge that sheds in every
    cycle (75 and 33 of the last 120 steps release a vortex): the identity
    to 0.5 % of the peak actuator power at each step (measured 4.5e-4 at
    k = 1, 9.2e-4 at k = 2.87; without shedding 4.1e-4 and 8.2e-4), the
    cycle means to 0.5 % (measured 5.7e-4 and 1.5e-3; without shedding
    4.3e-4 and 1.7e-3)."""
    residual, result = identity_residual(hinged_case(frequency, amplitude, critical))
    assert result.info["lev_count"] > 0
    assert residual < 5e-3
    m = result.metrics
    assert m["Cp_damping"] > 0.0
    assert m["Cp_actuator"] == pytest.approx(m["Cp_fluid"] + m["Cp_damping"], rel=5e-3)
    released = np.diff(result.dataset["lev_circulation"].values[-2 * SPC:]) != 0.0
    assert np.count_nonzero(released) > 20
