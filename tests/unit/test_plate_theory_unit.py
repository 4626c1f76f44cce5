"""The flexible-plate theory (flexfin.theory.plate) checked on its own:
rigid limit = Garrick/Theodorsen, vacuum = the clamped-free beam,
convergence in the Galerkin functions, and two identities of linear theory
that the pressure [P4] and the suction [P5] must satisfy for any
deformation (energy balance T U = P_fluid - E_wake; actuator power =
P_fluid + damping loss)."""

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.structure.beam import StiffnessProfile
from flexfin.theory import garrick
from flexfin.theory.plate import (
    clamped_free_beta,
    flexible_plate,
    plate_from_case,
    vacuum_frequencies,
)

C, U, RHO = 0.1, 0.1, 1000.0
MOTIONS = {
    "pitch": dict(pitch_amplitude=0.01),
    "heave": dict(heave_amplitude=0.001),
    "both": dict(pitch_amplitude=0.01, heave_amplitude=0.001, heave_phase=1.2),
}


def reference(f, motion):
    return garrick(chord=C, speed=U, frequency=f,
                   pitch_amplitude=motion.get("pitch_amplitude", 0.0),
                   heave_amplitude=motion.get("heave_amplitude", 0.0),
                   heave_phase=motion.get("heave_phase", 0.0), density=RHO)


@pytest.mark.parametrize("name", MOTIONS)
@pytest.mark.parametrize("f", [0.2, 1.0, 2.87, 8.0])
def test_rigid_limit_is_garrick(name, f):
    """modes = 0: Theodorsen's loads and Garrick's thrust and power to
    rounding (measured <= 4e-15 relative); S = 1e9 with 16 functions: the
    elastic part adds a deflection of order 1/S (measured <= 5e-8)."""
    g = reference(f, MOTIONS[name])
    rigid = flexible_plate(chord=C, speed=U, frequency=f, S=math.inf, mass_ratio=1.0,
                           density=RHO, **MOTIONS[name])
    for a, b in ((rigid.Ct, g.Ct), (rigid.Cp_fluid, g.Cp), (rigid.lift, g.lift),
                 (rigid.moment_le, g.moment), (rigid.Ct_suction, g.Ct_suction)):
        assert abs(a - b) <= 1e-12 * abs(b)
    stiff = flexible_plate(chord=C, speed=U, frequency=f, S=1e9, mass_ratio=1.0, density=RHO,
                           **MOTIONS[name])
    assert stiff.Ct == pytest.approx(g.Ct, rel=1e-6)
    assert stiff.Cp_fluid == pytest.approx(g.Cp, rel=1e-6)
    assert stiff.A_star == pytest.approx(1.0, abs=1e-6)


def test_vacuum_frequencies_are_the_clamped_free_beam():
    """beta_n c = 1.8751, 4.6941, 7.8548 (roots of cos cosh = -1); the
    Legendre-Galerkin plate converges spectrally: measured errors of mode 3
    1.3e-2, 1.5e-4, 5.5e-7 at 4, 6, 8 functions, < 1e-10 from 12."""
    beta = clamped_free_beta(3)
    assert beta == pytest.approx([1.8751041, 4.6940911, 7.8547574], abs=1e-7)
    err = []
    for n in (4, 6, 8, 12):
        w = vacuum_frequencies(chord=0.3, EI=2.0, mass=5.0, modes=n)
        err.append(np.abs(np.sqrt(w * np.sqrt(5.0 * 0.3**4 / 2.0)) / beta - 1.0))
    assert np.all(np.diff(np.max(err, axis=1)) < 0)
    assert np.max(err[-1]) < 1e-9
    assert np.max(err[1]) < 1e-3


def test_graded_vacuum_frequency_is_rayleighs_bound():
    """A linear EI(x) falling to 0.25 at the tip: the Galerkin frequencies
    converge from above (Rayleigh-Ritz) and lie between the uniform beams
    of the tip's and the root's stiffness.

    Monotone decrease is checked from 3 to 6 to 12 functions (decreases of
    6.8e-4 and 1.4e-6), where it is far above rounding; from 12 to 24 the
    exact decrease is below 1e-12 while the mass matrix's condition number
    at 24 functions (2e10) lets the computed eigenvalue move by up to
    eps cond(M) ~ 5e-6 relative (6e-11 above the 12-function value on one
    machine, below it on another), so there only agreement is asserted."""
    prof = StiffnessProfile("linear", tip_ratio=0.25).ratio
    w = [vacuum_frequencies(chord=1.0, EI=1.0, mass=1.0, modes=n, profile=prof, count=1)[0]
         for n in (3, 6, 12, 24)]
    assert w[0] > w[1] > w[2]
    assert w[-2] == pytest.approx(w[-1], rel=1e-8)
    b1 = clamped_free_beta(1)[0] ** 2
    assert 0.5 * b1 < w[-1] < b1


@pytest.mark.parametrize("S", [1.0, 10.0, 100.0])
def test_converges_in_the_number_of_functions(S):
    """Pitch at the paper's k = 2.87, mass_ratio 1: 16 functions (the
    default) within 1e-7 of 32 in Ct, Cp and A* (measured <= 3e-9; S = 1 is
    beyond the second resonance, where 4 functions are off by 34 %)."""
    def run(n):
        return flexible_plate(chord=C, speed=U, frequency=2.87, S=S, mass_ratio=1.0,
                              pitch_amplitude=0.01, density=RHO, modes=n)
    a, b = run(16), run(32)
    for key in ("Ct", "Cp", "A_star", "Cp_fluid"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), rel=1e-7)
    assert abs(run(8).A_star / b.A_star - 1) < 1e-3


@pytest.mark.parametrize("S", [0.7, 5.0, 40.0, 400.0])
@pytest.mark.parametrize("name", MOTIONS)
def test_energy_balance_and_actuator_power(S, name):
    """T U = P_fluid - rho omega |Gamma_b|^2 / 8 for any deformation (a check
    of the pressure's added-mass and camber parts and of the suction, which
    the rigid limit does not test), and the clamp's power = P_fluid + the
    Kelvin-Voigt loss, with damping and a graded EI(x): both at rounding
    level (measured <= 5e-14 and <= 1.1e-12 of the power scale; the clamp's
    power differences inertia terms ~100x larger at S = 0.7)."""
    r = flexible_plate(chord=C, speed=U, frequency=2.87, S=S, mass_ratio=0.7, density=RHO,
                       damping=0.002, profile=StiffnessProfile("power", exponent=2.0).ratio,
                       **MOTIONS[name])
    scale = max(abs(r.Cp_fluid), abs(r.Ct))
    assert r.energy_balance_error < 1e-12 * scale
    assert r.actuator_identity_error < 1e-10 * scale
    assert r.Cp_damping > 0
    assert r.Cp_actuator == pytest.approx(r.Cp_fluid + r.Cp_damping, rel=1e-12)


def test_deflection_meets_the_clamp_and_the_trailing_edge():
    r = flexible_plate(chord=C, speed=U, frequency=2.87, S=50.0, mass_ratio=1.0,
                       pitch_amplitude=0.01, heave_amplitude=0.001, density=RHO)
    assert r.deflection(0.0)[0] == pytest.approx(r.heave, abs=1e-15)
    d = 1e-8
    slope = (r.deflection(d)[0] - r.deflection(0.0)[0]) / (d * C)
    assert abs(slope - r.pitch) < 1e-5 * abs(r.pitch)
    assert r.deflection(1.0)[0] == pytest.approx(r.trailing_edge, rel=1e-14)
    assert r.A == pytest.approx(2 * abs(r.trailing_edge))


def test_from_a_beam_case():
    case = case_from_dict({"beam": {"S": 300.0, "mass_ratio": 1.0, "damping": 0.001},
                           "foil": {"panels": 150}, "motion": {"pitch_amplitude_deg": 2.0}})
    r = plate_from_case(case)
    direct = flexible_plate(chord=0.1, speed=0.1, frequency=2.87, S=300.0, mass_ratio=1.0,
                            pitch_amplitude=math.radians(2.0), damping=0.001)
    assert r.metrics == pytest.approx(direct.metrics, rel=1e-14)


@pytest.mark.parametrize("beam, match", [({"S": 1.0, "start": 0.2}, "start"),
                                         ({"S": 1.0}, "mass_ratio")])
def test_refuses_what_it_does_not_model(beam, match):
    case = case_from_dict({"beam": beam, "foil": {"panels": 150}})
    with pytest.raises(ValueError, match=match):
        plate_from_case(case)
    with pytest.raises(ValueError, match="S must be > 0"):
        flexible_plate(chord=C, speed=U, frequency=1.0, S=-1.0, mass_ratio=1.0)


def test_plate_figure_draws(tmp_path):
    """flexfin.studies.plate: the theory's curves and a plot from stand-in data (the
    linear model and the time domain are the validation tests' business)."""
    from flexfin.studies.plate import _theory, plot_plate_theory

    curve = _theory("pitch", [10.0, 100.0, 1000.0])
    assert curve["A_star"][1] == pytest.approx(1.8083, rel=1e-4)  # S = 100 (validation table)
    point = {"S": 10.0, "damping": 0.05, "Ct": 1e-4, "Cp": 1e-3, "A_star": 0.5,
             "theory": {"Ct": 1e-4, "Cp": 1e-3, "A_star": 0.5}}
    motion = {"theory": curve, "linear": curve, "time_domain": [point]}
    data = {"k": 2.87, "mass_ratio": 1.0, "thickness": 0.02, "panels": 600, "hinges": 32,
            "pitch": motion, "heave": motion}
    plot_plate_theory(data, tmp_path / "plate_theory.png")
    assert (tmp_path / "plate_theory.png").stat().st_size > 10_000
