"""The energy identity at every instant, for every motion path.

The actuator drives element 0; the chain exchanges work with the fluid
through every panel, stores it as kinetic and spring energy E and loses it
in the dampers, so at each instant

    P_actuator(t) = P_fluid(t) + P_damping(t) + dE/dt,

E the kinetic energy of every element plus the springs' energy
(:meth:`flexfin.structure.chain.Chain.energy`).  dE/dt is taken from the
recorded E by a fourth-order central difference, an independent check of
the recorded actuator power (which comes from the chain's equations and
the fluid loads of the same step).  Over a periodic cycle E returns to
itself, and the cycle means balance: Cp_actuator = Cp_fluid + Cp_damping.
"""

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.simulation.loop import Simulation

SPC = 60


def _case(motion: dict, hinges=None, beam=None, cycles=3):
    d = {"foil": {"panels": 80},
         "motion": {"frequency": 2.87, "pivot": 0.0, **motion},
         "solver": {"steps_per_cycle": SPC, "max_cycles": cycles, "min_cycles": cycles,
                    "coupling": "iqn"}}
    if hinges is not None:
        d["hinge"] = hinges
    if beam is not None:
        d["beam"] = beam
    return case_from_dict(d)


def run_with_energy(case):
    """(result, E [J/m] at every step, dt)."""
    sim = Simulation(case)
    energy = []

    def observer(step):
        # The driven element's angle and rate from the prescribed motion,
        # not from the recorded chain state: a stale state would be
        # consistent with a stale actuator load and hide it.
        th = np.concatenate([[step.pose.angle], step.chain.th[1:]])
        dth = np.concatenate([[step.pose.rate], step.chain.dth[1:]])
        energy.append(sim.body.chain.energy(th, dth, step.pose.le_vel))

    result = sim.run(progress=False, observer=observer)
    return result, np.array(energy), sim.dt


def identity_residual(case):
    """max |P_act - P_fluid - P_damp - dE/dt| over the last two cycles,
    divided by max |P_act| there, and the result."""
    result, energy, dt = run_with_energy(case)
    ds = result.dataset
    # E'(t_n) = (E_{n-2} - 8 E_{n-1} + 8 E_{n+1} - E_{n+2}) / (12 dt) + O(dt^4)
    rate = (energy[:-4] - 8 * energy[1:-3] + 8 * energy[3:-1] - energy[4:]) / (12 * dt)
    inner = slice(2, energy.size - 2)
    act = ds["power_actuator"].values[inner]
    rest = ds["power_fluid"].values[inner] + ds["power_damping"].values[inner] + rate
    window = slice(act.size - 2 * SPC, act.size)
    scale = np.max(np.abs(act[window]))
    return float(np.max(np.abs(act[window] - rest[window])) / scale), result


PITCH = {"pitch_amplitude_deg": 2.0, "heave_amplitude": 0.0}
HEAVE = {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.002}


def _both(phase):
    return {"pitch_amplitude_deg": 2.0, "heave_amplitude": 0.002, "heave_phase_deg": phase}


@pytest.mark.parametrize("motion", [PITCH, HEAVE, _both(90.0), _both(-90.0), _both(30.0)],
                         ids=["pitch", "heave", "both+90", "both-90", "both+30"])
def test_rigid_foil_actuator_power_is_fluid_power_plus_kinetic_energy_rate(motion):
    """A rigid foil: the actuator's power at each step equals the fluid's
    plus the rate of the foil's kinetic energy, within 1e-4 of the peak
    power (the difference's truncation: (2 omega dt)^4 / 30 ~ 1e-4 at 60
    steps per cycle), and the cycle means agree to 1e-6 (E is periodic).
    Combined heave and pitch is the case where an actuator load computed
    from a stale chain state shows: its mean is off by
    -s omega^3 h_0 theta_0 sin(phi) / 2 (s the static moment about the LE)."""
    residual, result = identity_residual(_case(motion))
    assert residual < 1e-4
    m = result.metrics
    assert m["Cp_actuator"] == pytest.approx(m["Cp_fluid"], rel=1e-6)


@pytest.mark.parametrize("motion", [PITCH, HEAVE, _both(90.0)], ids=["pitch", "heave", "both+90"])
def test_hinged_foil_energy_identity_at_every_step(motion):
    """One hinge at x/c = 0.6, Pi_k = 0.4, a damper: the identity holds to
    0.5 % of the peak actuator power at each step (the chain's time
    integration and the difference of E; measured 1.1e-3 to 1.2e-3), the
    cycle means to 0.5 %."""
    case = _case(motion, hinges=[{"position": 0.6, "pi_k": 0.4, "damping": 1e-3}], cycles=4)
    residual, result = identity_residual(case)
    assert residual < 5e-3
    m = result.metrics
    assert m["Cp_damping"] > 0.0
    assert m["Cp_actuator"] == pytest.approx(m["Cp_fluid"] + m["Cp_damping"], rel=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("motion", [PITCH, HEAVE, _both(-90.0)], ids=["pitch", "heave", "both-90"])
def test_graded_plate_energy_identity_at_every_step(motion):
    """A [beam] of four hinges (the partitioned, BDF2 path): the identity
    to 1 % of the peak actuator power at each step (measured 2.0e-3 to
    2.7e-3)."""
    case = _case(motion, beam={"start": 0.3, "hinges": 4, "S": 40.0, "mass_ratio": 1.0},
                 cycles=4)
    residual, _ = identity_residual(case)
    assert residual < 1e-2
