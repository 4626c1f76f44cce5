"""Validation of the linear frequency-domain model (flexfin.linear):
thin-plate theory (Theodorsen/Garrick, Moore's LE-spring plate), the
time-domain solver at small amplitude, and the coupled modes against the
amplitude peak of a dense linear sweep.  Numbers and tables: docs/linear.md.

k is always the paper's f c / U (Theodorsen's k_T = pi k).
"""

import math

import numpy as np
import pytest

from flexfin import theory
from flexfin.case import case_from_dict, stiffness_from_pi_k
from flexfin.linear import solve_linear
from flexfin.linear.maps import linear_map
from flexfin.linear.modal import modes
from flexfin.linear.reference import leading_edge_spring_plate
from flexfin.simulation.loop import Simulation, simulate

CHORD, SPEED, RHO = 0.1, 0.1, 1000.0


# --------------------------------------------------------------------------
# Rigid thin foil against Garrick
# --------------------------------------------------------------------------

MOTIONS = {
    "heave": {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.001},
    "pitch_le": {"pitch_amplitude_deg": 1.0},
    "pitch_mid": {"pitch_amplitude_deg": 1.0, "pivot": 0.5},
}


def garrick_errors(motion, k, panels, thickness):
    case = case_from_dict({"foil": {"panels": panels, "thickness": thickness},
                           "motion": {"frequency": k * SPEED / CHORD, **MOTIONS[motion]}})
    m = case.motion
    ref = theory.garrick(chord=CHORD, speed=SPEED, frequency=m.frequency,
                         pitch_amplitude=math.radians(m.pitch_amplitude_deg),
                         heave_amplitude=m.heave_amplitude,
                         heave_phase=math.radians(m.heave_phase_deg), pivot=m.pivot, density=RHO)
    got = solve_linear(case).metrics
    return got, ref


def assert_thrust_and_power_within(got, ref, tol):
    assert got["Ct"] == pytest.approx(ref.Ct, rel=tol)
    assert got["Cp"] == pytest.approx(ref.Cp, rel=tol)


# Compiles FMM kernels that `flexfin warmup` leaves out: in the one xdist
# worker of all such tests (--dist loadgroup), so that each compiles once.
@pytest.mark.xdist_group("numba-fmm")
@pytest.mark.parametrize("motion,k", [("heave", 1.0), ("pitch_le", 3.0)])
def test_thin_foil_matches_garrick_within_2_percent(motion, k):
    got, ref = garrick_errors(motion, k, panels=1200, thickness=0.02)
    assert_thrust_and_power_within(got, ref, 0.02)


NEAR_CROSSOVER = pytest.mark.xfail(
    strict=True, reason="pitch about mid-chord at k = 0.5: Garrick's thrust is -0.12 Cp (near its "
    "sign change); the thickness effect on it is +8.2% at t/c 0.02, +4.6% at 0.01 (Cp: 0.2%)")


@pytest.mark.slow
@pytest.mark.parametrize("motion", list(MOTIONS))
@pytest.mark.parametrize("k", [pytest.param(0.5, id="0.5"), 1.0, 3.0, 10.0])
def test_thin_foil_matches_garrick_up_to_k_10(motion, k, request):
    if motion == "pitch_mid" and k == 0.5:
        request.applymarker(NEAR_CROSSOVER)
    got, ref = garrick_errors(motion, k, panels=2400, thickness=0.01)
    assert_thrust_and_power_within(got, ref, 0.02)


# --------------------------------------------------------------------------
# One hinge at the leading edge against the LE-spring plate (Moore-type)
# --------------------------------------------------------------------------

def spring_plate_case(panels=2400, thickness=0.01, **motion):
    return case_from_dict({"foil": {"panels": panels, "thickness": thickness},
                           "motion": {"pitch_amplitude_deg": 1.0, **motion},
                           "hinge": [{"position": 0.0, "pi_k": 0.3}]})


def spring_plate_reference(case, stiffness, chain):
    m = case.motion
    heave = -1j * m.heave_amplitude * np.exp(1j * math.radians(m.heave_phase_deg))
    return leading_edge_spring_plate(chord=CHORD, speed=SPEED, frequency=m.frequency,
                                     stiffness=stiffness,
                                     pitch=-1j * math.radians(m.pitch_amplitude_deg),
                                     heave=heave, mass=chain.mass[1],
                                     static_moment=chain.static[1], inertia=chain.inertia[1],
                                     density=RHO)


def compare_spring_plate(case, pi_k, tol):
    ds = linear_map(case, pi_k=pi_k)
    chain = Simulation(case).body.chain  # the same make_chain the linear model uses
    for i, p in enumerate(pi_k):
        k = stiffness_from_pi_k(p, 0.0, density=RHO, chord=CHORD, frequency=case.motion.frequency)
        ref = spring_plate_reference(case, k, chain)
        for key in ("A_star", "Ct", "Cp"):
            assert float(ds[key][i, 0]) == pytest.approx(float(getattr(ref, key)), rel=tol), (p, key)


def test_leading_edge_spring_plate_matches_theory_at_its_resonance():
    # Pi_k = 0.325 is the A* peak (4.55) of the pitch-driven plate at k = 2.87.
    compare_spring_plate(spring_plate_case(), [0.2, 0.325, 0.6], 0.03)


@pytest.mark.slow
def test_leading_edge_spring_plate_matches_theory_over_pi_k():
    compare_spring_plate(spring_plate_case(), list(np.linspace(0.05, 1.0, 20)) + [0.3, 0.325, 0.35],
                         0.03)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.5, 1.0, 2.0])
def test_heaving_spring_plate_matches_moore(k):
    case = spring_plate_case(pitch_amplitude_deg=0.0, heave_amplitude=0.001, heave_phase_deg=0.0,
                             frequency=k * SPEED / CHORD)
    compare_spring_plate(case, [0.1, 0.3, 1.0], 0.03)


@pytest.mark.slow
def test_spring_plate_resonance_falls_where_theory_puts_it():
    """A* peak over Pi_k of the pitch-driven plate at k = 2.87, linear BEM
    against the thin-plate theory with the section's mass (0.326 there;
    0.332 for a massless plate)."""
    case = spring_plate_case()
    pi_k = np.geomspace(0.25, 0.45, 201)
    bem = pi_k[np.argmax(linear_map(case, pi_k=pi_k).A_star.values[:, 0])]
    chain = Simulation(case).body.chain
    ks = stiffness_from_pi_k(pi_k, 0.0, density=RHO, chord=CHORD, frequency=case.motion.frequency)
    ref = spring_plate_reference(case, ks, chain)
    assert bem == pytest.approx(pi_k[np.argmax(ref.A_star)], rel=0.02)


# --------------------------------------------------------------------------
# Against the time-domain solver at small amplitude
# --------------------------------------------------------------------------
# Ct at 0.05 deg is polluted by the discretization's steady (d'Alembert)
# drag, amplitude^0 against the thrust's amplitude^2 (-7.1e-4 at 150 panels
# against a thrust of ~1e-3): it is measured on the same panels with the
# foil at rest (pitch 1e-6 deg; straight, so the hinges do not matter) and
# subtracted.  The time-domain run must also be periodic: a lightly damped
# mode (lambda = 0: zeta = 0.1) still carries 1.6% of its start-up after 6
# cycles, so the slow comparisons run 12.

AMPLITUDE_DEG = 0.05
PAPER_PI_K = np.linspace(0.05, 1.0, 12)  # examples/paper_one_hinge.toml


def time_domain_case(hinges, pitch, steps, cycles, panels=150):
    return case_from_dict({"foil": {"panels": panels}, "motion": {"pitch_amplitude_deg": pitch},
                           "hinge": hinges,
                           "solver": {"steps_per_cycle": steps, "max_cycles": cycles,
                                      "min_cycles": cycles, "coupling": "iqn"}})


_REST = {}


def steady_drag(steps, panels=150):
    if (steps, panels) not in _REST:
        rest = simulate(time_domain_case([], 1e-6, steps, 3, panels), progress=False)
        _REST[steps, panels] = rest.metrics["Ct"]
    return _REST[steps, panels]


def compare_time_domain(hinges, steps, cycles, tol):
    case = time_domain_case(hinges, AMPLITUDE_DEG, steps, cycles)
    td = simulate(case, progress=False).metrics
    lin = solve_linear(case).metrics
    assert td["A_star"] == pytest.approx(lin["A_star"], rel=tol)
    assert td["Ct"] - steady_drag(steps) == pytest.approx(lin["Ct"], rel=tol)
    assert td["Cp"] == pytest.approx(lin["Cp"], rel=tol)


def test_one_hinge_matches_the_time_domain_at_small_amplitude():
    compare_time_domain([{"position": 0.4, "pi_k": 0.3}], steps=100, cycles=5, tol=0.03)


FOILS = {
    "lambda_0": lambda p: [{"position": 0.0, "pi_k": p}],
    "lambda_0.4": lambda p: [{"position": 0.4, "pi_k": p}],
    "lambda_0.8": lambda p: [{"position": 0.8, "pi_k": p}],
    "two_hinges": lambda p: [{"position": 0.2, "pi_k": p}, {"position": 0.7, "pi_k": p}],
}


def richardson_half(coarse, fine):
    """dt -> 0 limit of a quantity converging like sqrt(dt) (the lumped
    shedding at a sharp trailing edge, docs/validation.md), from steps n
    and 2n: X + (X - X_coarse) / (sqrt(2) - 1)."""
    return fine + (fine - coarse) / (math.sqrt(2.0) - 1.0)


def time_domain_runs(hinges, steps_list, cycles=12):
    out = []
    for steps in steps_list:
        m = simulate(time_domain_case(hinges, AMPLITUDE_DEG, steps, cycles), progress=False).metrics
        out.append({"A_star": m["A_star"], "Ct": m["Ct"] - steady_drag(steps), "Cp": m["Cp"]})
    return out


# Steps per cycle n (and 2n) of the Richardson pair: the lightly damped
# spring plate (zeta = 0.1 at its resonance) enters the sqrt(dt) regime
# later (its Ct difference at Pi_k 0.309: -0.09, -0.68, -0.96, -1.24, -1.38%
# at 100, 150, 200, 300, 400 steps; limit -2.4% from 200/400, -2.6% from
# 150/300, but -3.1% from 100/200).
RICHARDSON_STEPS = {"lambda_0": 150, "lambda_0.4": 100, "lambda_0.8": 100, "two_hinges": 100}


@pytest.mark.slow
@pytest.mark.parametrize("foil", list(FOILS))
@pytest.mark.parametrize("pi_k", list(PAPER_PI_K[::3]))
def test_flexible_foils_match_the_time_domain_over_the_paper_grid(foil, pi_k):
    """12 cycles at n and 2n steps per cycle: the time domain's dt -> 0
    limit (Richardson, order 1/2) is within 3% of the linear model in A*,
    Ct and Cp.  (Its difference need not shrink with dt: where the limit
    itself differs, as for lambda 0 at Pi_k 0.309, it grows towards it.)"""
    hinges = FOILS[foil](float(pi_k))
    n = RICHARDSON_STEPS[foil]
    lin = solve_linear(time_domain_case(hinges, AMPLITUDE_DEG, n, 12)).metrics
    coarse, fine = time_domain_runs(hinges, (n, 2 * n))
    for key in ("A_star", "Ct", "Cp"):
        assert richardson_half(coarse[key], fine[key]) == pytest.approx(lin[key], rel=0.03), key


@pytest.mark.slow
@pytest.mark.parametrize("hinges", [[{"position": 0.4, "pi_k": 0.3955}],
                                    [{"position": 0.8, "pi_k": 0.3091}]])
def test_time_domain_converges_to_the_linear_model_like_sqrt_dt(hinges):
    """From 100 to 200 steps per cycle the time domain's difference from
    the linear model shrinks, and its dt -> 0 limit (Richardson, order 1/2)
    is within 1% in A*, Ct and Cp."""
    lin = solve_linear(time_domain_case(hinges, AMPLITUDE_DEG, 100, 12)).metrics
    coarse, fine = time_domain_runs(hinges, (100, 200))
    for key in ("A_star", "Ct", "Cp"):
        assert abs(fine[key] - lin[key]) < abs(coarse[key] - lin[key]), key
        assert richardson_half(coarse[key], fine[key]) == pytest.approx(lin[key], rel=0.01), key


# --------------------------------------------------------------------------
# Modes: resonance against the amplitude peak of a dense sweep
# --------------------------------------------------------------------------

def amplitude_peaks(case, pi_k):
    a = linear_map(case, pi_k=pi_k).A_star.values[:, 0]
    return [pi_k[j] for j in range(1, pi_k.size - 1) if a[j] > a[j - 1] and a[j] > a[j + 1]]


def test_modal_resonance_of_the_spring_plate_is_its_amplitude_peak():
    case = time_domain_case([{"position": 0.0, "pi_k": 0.3}], 1.0, 150, 3)
    found = modes(case)
    peaks = amplitude_peaks(case, np.geomspace(0.2, 0.5, 400))
    assert len(peaks) == 1 and len(found.modes) == 1
    assert found.resonant_pi_k[0] == pytest.approx(peaks[0], rel=0.02)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="A* peak of a damped (zeta 0.17) or two-degree-of-freedom "
                   "mode lies 2.2-2.5% stiffer than the modal crossing (docs/linear.md)")
@pytest.mark.parametrize("foil", ["lambda_0.4", "two_hinges"])
def test_modal_resonances_are_the_amplitude_peaks(foil):
    case = time_domain_case(FOILS[foil](0.3), 1.0, 150, 3)
    found = modes(case)
    peaks = amplitude_peaks(case, np.geomspace(0.1, 1.2, 1500))
    assert len(peaks) == len(found.modes)
    for p, q in zip(found.resonant_pi_k, peaks):
        assert p == pytest.approx(q, rel=0.02)
