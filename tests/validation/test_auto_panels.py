"""``foil.panels = "auto"`` meets its accuracy target: Cp and Ct within 2 %
of the panel-converged values (docs/cases.md, "Panels")."""

import math

import pytest

import flexfin
from flexfin.case.model import case_from_dict


def run(thickness, pitch_deg, panels):
    """Rigid teardrop pitching about its LE at the paper's f c / U = 2.87,
    150 steps per cycle (4 cycles at 5 deg, 3 at 0.2 deg: as measured)."""
    data = flexfin.load_case("examples/baseline.toml").to_dict()
    data["foil"].update(thickness=thickness, panels=panels)
    data["motion"]["pitch_amplitude_deg"] = pitch_deg
    cycles = 4 if pitch_deg > 1.0 else 3
    data["solver"].update(max_cycles=cycles, min_cycles=cycles)
    return flexfin.simulate(case_from_dict(data))


def converged(values):
    """Richardson extrapolation from runs at N, 2N, 4N with their observed
    order (clamped to [0.5, 2]; measured 0.54-2.2)."""
    a, b, c = values
    order = math.log2((a - b) / (b - c)) if (a - b) * (b - c) > 0 else 0.75
    order = min(max(order, 0.5), 2.0)
    return c + (c - b) / (2.0 ** order - 1.0)


@pytest.mark.slow
@pytest.mark.parametrize(("thickness", "pitch_deg"), [(0.02, 5.0), (0.12, 5.0),
                                                      (0.02, 0.2), (0.12, 0.2)])
def test_auto_is_within_two_percent_of_the_converged_cp_and_ct(thickness, pitch_deg):
    """Thin and thick sections at the paper's kinematics and at small
    amplitude (measured at the auto counts 250, 500, 1300, 1900: Cp +1.1 to
    +1.5 %, Ct -0.6 to +1.4 %)."""
    auto = run(thickness, pitch_deg, "auto")
    refined = [run(thickness, pitch_deg, n).metrics for n in (600, 1200, 2400)]
    for name in ("Cp", "Ct"):
        reference = converged([m[name] for m in refined])
        assert auto.metrics[name] == pytest.approx(reference, rel=0.02), name
    # The run's own estimate is of the size of its error (within 1 %).
    cp_error = auto.metrics["Cp"] / converged([m["Cp"] for m in refined]) - 1.0
    assert abs(auto.info["Cp_panel_error_estimate"] - abs(cp_error)) < 0.01
