"""The panel method's leading-edge suction parameter (fluid/leading_edge.py,
equation L1) against the A_0 of Theodorsen's unsteady thin-aerofoil theory.

For a flat plate in small harmonic motion, upwash w(x) = i omega Y + U Y'
= sum_n w_n cos(n phi) on x = b (1 + cos phi) (docs/theory.md, Sec. 9, P3;
Y = H + Theta x, b = c / 2), the leading-edge singularity of the loading
is a_s = -2 [C (w_0 + w_1/2) - w_1/2] (P4), and A_0 = a_s / (2 U) (the
suction force pi rho c U^2 A_0^2 = Garrick's pi rho b a_s^2 / 2).  So

    A_0 = -[C(k_T) (w_0 + w_1/2) - w_1/2] / U,

heave: w_0 = i omega H, w_1 = 0; pitch about the LE: w_0 = U Theta +
i omega b Theta, w_1 = i omega b Theta.  The run's first harmonic of
LESP(t) over its last cycle is compared with it, amplitude and phase
together: |LESP_1 - A_0| / |A_0| < 3 %.  A thin teardrop (t/c = 0.02) at
small amplitude; measured: heave k = 0.5 0.39 % (phase 0.14 deg), pitch
k = 0.2 0.96 % (-0.49 deg).
"""

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.fluid.leading_edge import lesp, steady_slip_factor
from flexfin.foil.body import body_state
from flexfin.simulation.loop import Simulation
from flexfin.theory.theodorsen import theodorsen

# The leading-edge shedding kernels compile in one xdist worker, not in both
# at once (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("numba-lesp")


CHORD, SPEED = 0.1, 0.1


def first_harmonic_and_a0(kind: str, k: float, amplitude: float, steps: int = 100,
                          panels: int = 200, thickness: float = 0.02):
    """(LESP_1, A_0): the complex amplitude of the run's LESP over its last
    cycle (LESP = Re(LESP_1 e^{i omega t})) and Theodorsen's A_0."""
    f = k * SPEED / CHORD
    motion = ({"frequency": f, "pitch_amplitude_deg": 0.0, "heave_amplitude": amplitude * CHORD,
               "heave_phase_deg": 0.0} if kind == "heave"
              else {"frequency": f, "pitch_amplitude_deg": amplitude})
    case = case_from_dict({"foil": {"panels": panels, "thickness": thickness}, "motion": motion,
                           "solver": {"steps_per_cycle": steps, "max_cycles": 4,
                                      "min_cycles": 4}})
    sim = Simulation(case)
    n_el = sim.body.geometry.n_elements
    rest = body_state(sim.body.layout, np.zeros(2), np.zeros(2), np.zeros(n_el), np.zeros(n_el))
    kappa = steady_slip_factor(rest)
    history = []
    sim.run(progress=False,
            observer=lambda s: history.append((s.t, lesp(s.body, s.solution, kappa, SPEED))))
    t, value = np.array(history[-steps:]).T
    omega = 2.0 * math.pi * f
    lesp_1 = 2.0 * np.mean(value * np.exp(-1j * omega * t))
    b = CHORD / 2.0
    c_k = theodorsen(omega * b / SPEED)
    if kind == "heave":  # h = h0 sin(omega t) = Re(-i h0 e^{i omega t})
        w0, w1 = 1j * omega * (-1j * amplitude * CHORD), 0.0
    else:  # theta = theta0 sin(omega t), positive raising the trailing edge
        theta = -1j * math.radians(amplitude)
        w0, w1 = SPEED * theta + 1j * omega * b * theta, 1j * omega * b * theta
    a0 = -(c_k * (w0 + w1 / 2.0) - w1 / 2.0) / SPEED
    return lesp_1, a0


@pytest.mark.parametrize("kind,k,amplitude", [("heave", 0.5, 0.01), ("pitch", 0.2, 1.0)])
def test_panel_lesp_is_theodorsen_a0_for_a_thin_plate(kind, k, amplitude):
    lesp_1, a0 = first_harmonic_and_a0(kind, k, amplitude)
    assert abs(lesp_1 - a0) / abs(a0) < 0.03


def test_steady_slip_factor_is_near_the_parabolic_nose_value():
    """kappa (L2) of a NACA 0012 against the thin parabolic nose's
    sqrt(2 c / r), r = 1.1019 t^2 c: the same order, above it by the
    section's thickness effect (measured 13.37 against 11.23 at 200
    panels; NACA 0006: 24.2 against 22.5)."""
    from flexfin.foil.body import make_layout
    from flexfin.foil.geometry import build_foil

    geometry = build_foil(1.0, "naca0012", 0.12, 200)
    rest = body_state(make_layout(geometry, 0.01), np.zeros(2), np.zeros(2), np.zeros(1),
                      np.zeros(1))
    parabola = math.sqrt(2.0 / (1.1019 * 0.12**2))
    assert 1.0 < steady_slip_factor(rest) / parabola < 1.3
