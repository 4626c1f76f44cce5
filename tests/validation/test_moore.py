"""The paper's validation (its Fig. 3): a thin plate heaving at its leading
edge and pitching passively on a torsional spring there, against Moore's
(2014) small-amplitude theory, `flexfin.theory.moore_spring`, with the
plate's own (small) mass included in the theory.

Moore's stiffness S = k / (rho U^2 c^2). Points within 30% of the coupled
resonance are left out: there the response is set by the (weak) damping of
the wake and small-amplitude theory is least reliable (SPEC: "within 10%
away from resonance").
"""

import pytest

from flexfin import theory
from flexfin.case import case_from_dict
from flexfin.simulation.loop import Simulation

CHORD, SPEED, RHO = 0.1, 0.1, 1000.0


def moore_case(S, k, panels=600, steps=300):
    f = k * SPEED / CHORD
    stiffness = theory.moore_stiffness_to_dimensional(S, chord=CHORD, speed=SPEED, density=RHO)
    heave = min(0.05, 0.01 / k) * CHORD
    case = case_from_dict({
        "foil": {"panels": panels, "thickness": 0.02},
        "motion": {"frequency": f, "pitch_amplitude_deg": 0.0, "heave_amplitude": heave},
        "hinge": [{"position": 0.0, "stiffness": stiffness}],
        "solver": {"steps_per_cycle": steps, "max_cycles": 10, "min_cycles": 4,
                   "coupling": "iqn"}})
    sim = Simulation(case)
    chain = sim.body.chain
    ref = theory.moore_spring(chord=CHORD, speed=SPEED, frequency=f, heave_amplitude=heave,
                              stiffness=stiffness, mass=chain.mass[1],
                              inertia_le=chain.inertia[1], static_moment=chain.static[1],
                              density=RHO)
    return sim, ref


def resonance_k(S):
    sim, _ = moore_case(S, 1.0, panels=40, steps=20)
    chain = sim.body.chain
    fn = theory.natural_frequency_in_fluid(chord=CHORD, speed=SPEED, stiffness=chain.stiffness[1],
                                           mass=chain.mass[1], inertia_le=chain.inertia[1],
                                           density=RHO)
    return fn * CHORD / SPEED


POINTS = [(S, k) for S in (2.0, 8.0) for k in (0.25, 0.5, 1.0, 2.0, 3.0)]


@pytest.mark.slow
@pytest.mark.parametrize("S,k", POINTS)
def test_moore_torsional_spring_plate(S, k):
    if abs(k / resonance_k(S) - 1.0) < 0.3:
        pytest.skip("near the coupled resonance")
    sim, ref = moore_case(S, k)
    m = sim.run(progress=False).metrics
    assert m["Ct"] == pytest.approx(ref.Ct, rel=0.10)
    assert m["Cp"] == pytest.approx(ref.Cp, rel=0.10)
