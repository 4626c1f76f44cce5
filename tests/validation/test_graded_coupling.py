"""Many-hinge chains in the fluid (issue 11, item 4): a [beam] cut into
N = 8 short, stiff, light elements runs (the whole-chain Newton sub-steps of
flexfin.chain_solve; the paper's Gauss-Seidel sweeps do not converge there)
and its coupling converges in a bounded number of iterations per step."""

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.simulation import simulate


def beam_case(hinges=8, mass_ratio=1.0, heave=False, coupling="iqn"):
    beam = {"S": 60.0, "hinges": hinges, "spacing": "cosine"}
    if mass_ratio is not None:
        beam["mass_ratio"] = mass_ratio
    data = {"beam": beam, "foil": {"panels": 80},
            "solver": {"steps_per_cycle": 60, "max_cycles": 2, "min_cycles": 2,
                       "coupling": coupling}}
    if heave:
        data["motion"] = {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.01}
    return case_from_dict(data)


def test_eight_hinge_plate_runs_two_cycles_with_bounded_coupling_iterations():
    result = simulate(beam_case(), progress=False)
    assert result.info["steps"] == 120
    assert np.isfinite(result.metrics["Ct"]) and np.isfinite(result.metrics["A_star"])
    assert result.info["fsi_iterations_mean"] < 10
    assert result.info["fsi_fallback_steps"] == 0
    theta = result.dataset["theta"].values
    assert np.all(np.isfinite(theta)) and np.max(np.abs(theta)) < 1.0


@pytest.mark.xfail(reason="issue 11 item 4 open: with the section's own (teardrop) mass the "
                          "tail elements are ~1e3 times lighter than their added mass; at 60 "
                          "steps per cycle IQN's second iterate bends the body so far that "
                          "the next evaluation is not finite (NaN at step 3), and the Aitken "
                          "retry does not recover", strict=False)
def test_eight_hinge_plate_with_the_sections_own_mass_runs():
    result = simulate(beam_case(mass_ratio=None), progress=False)
    assert result.info["steps"] == 120
