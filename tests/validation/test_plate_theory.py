"""A [beam] plate against linear theory: the package's
linear frequency-domain model (flexfin.linear, which builds its chain from
the same [beam]) converges in N, and the time-domain solver meets it at
small amplitude.  Uniform EI, S = 300, mass_ratio 1, cosine hinges, the
paper's kinematics (k = 2.87, pitch about the LE); 150 panels."""

import functools

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.fluid.discretization import panel_count
from flexfin.linear.maps import linear_metrics
from flexfin.simulation.loop import simulate


def plate(hinges, pitch_deg=5.0, cycles=3):
    return case_from_dict({
        "beam": {"S": 300.0, "hinges": hinges, "spacing": "cosine", "mass_ratio": 1.0},
        "foil": {"panels": 150},
        "motion": {"pitch_amplitude_deg": pitch_deg},
        "solver": {"steps_per_cycle": 150, "max_cycles": cycles, "min_cycles": cycles,
                   "coupling": "iqn"}})


def test_linear_model_of_the_plate_converges_in_the_number_of_hinges():
    """Measured A* 1.2359, 1.2057, 1.1915, 1.1878 for N = 2, 4, 8, 16
    (differences 0.030, 0.014, 0.0037: order 1.1 then 1.9); Richardson
    (order 2) from N = 8, 16: 1.1866; N = 8 within 0.5 %, N = 4 within 2 %."""
    a = {n: linear_metrics(plate(n))["A_star"] for n in (2, 4, 8, 16)}
    d = [a[2] - a[4], a[4] - a[8], a[8] - a[16]]
    assert all(x > 0 for x in d) and d[1] < 0.6 * d[0] and d[2] < 0.4 * d[1]
    limit = a[16] - (a[8] - a[16]) / 3.0
    assert abs(a[8] / limit - 1) < 5e-3
    assert abs(a[16] / limit - 1) < 2e-3


# The 0.1 deg plate's first coupled mode is lightly damped (N = 4 / 8: 7.33 /
# 7.61 Hz = 2.55 / 2.65 f, damping ratio 0.020 / 0.020, decaying by 0.72 per
# cycle; flexfin.linear.modal.first_coupled_mode) and
# the impulsive start excites it: the cycle means of Cp swing by +35, -30,
# +18, -14, +5, -5 % about the linear model's in cycles 1-6 and are still
# +-1 % at cycle 12 (N = 4, 150 steps per cycle).  After 6 cycles Cp was
# -4.86, -2.33, -1.30, -2.89 % off at 150, 300, 600, 1200 steps (not a
# convergence order: the transient's phase).  From cycle ~18 on it is below
# 0.1 %; the mean of the last two cycles also cancels its alternation.
PERIODIC_CYCLES = 20


def rigid_foil(steps_per_cycle):
    """The plate's foil and kinematics without hinges (its transient is the
    wake's, gone by cycle 3)."""
    return case_from_dict({
        "foil": {"panels": 150}, "motion": {"pitch_amplitude_deg": 0.1},
        "solver": {"steps_per_cycle": steps_per_cycle, "max_cycles": 4, "min_cycles": 4}})


@functools.lru_cache(maxsize=None)
def periodic_errors(hinges, steps_per_cycle):
    """Relative errors (Cp, A*) of the 0.1 deg plate (``hinges`` = 0: the
    rigid foil) against the linear model, Cp the mean of the last two
    cycles.  Cached: the order test reuses the runs of the others."""
    if hinges:
        case = plate(hinges, pitch_deg=0.1, cycles=PERIODIC_CYCLES).with_updates(
            {"solver.steps_per_cycle": steps_per_cycle})
    else:
        case = rigid_foil(steps_per_cycle)
    lin = linear_metrics(case)
    run = simulate(case, progress=False)
    power = run.dataset["power"].values[-2 * steps_per_cycle:]
    cp = float(np.mean(power)) / (0.5 * case.fluid.density * case.fluid.speed**3 * case.foil.chord)
    return cp / lin["Cp"] - 1.0, run.metrics["A_star"] / lin["A_star"] - 1.0


@pytest.mark.slow
@pytest.mark.parametrize("hinges", [4, 8])
def test_small_amplitude_plate_meets_the_linear_model(hinges):
    """At 0.1 deg, in the periodic state (20 cycles), the time-domain run and
    the linear model agree on A* to 0.01 % and on Cp to -1.8 %, which is the
    fluid's own time-step error: the rigid foil's Cp is -1.92 % off at the
    same 150 steps per cycle (measured, N = 4 / 8: A* -0.009 / -0.007 %, Cp
    -1.80 / -1.83 %).  Ct is not compared: at 0.1 deg it is dominated by the
    panel discretization's drag (~7e-4 of the 1e-3 scale here), which the
    linear model has not."""
    cp, a_star = periodic_errors(hinges, 150)
    cp_rigid, _ = periodic_errors(0, 150)
    assert abs(a_star) < 2e-3
    assert abs(cp - cp_rigid) < 4e-3
    assert abs(cp) < 0.025


@pytest.mark.slow
def test_time_step_error_of_the_plate_is_the_rigid_foils():
    """The time-step error in the periodic state (docs/validation.md Sec. 9):
    the 4-hinge plate (BDF2 under the added-mass partition) adds none of its
    own to the fluid's.  The rigid foil's Cp against the linear model,
    -1.92, -1.27, -0.72, -0.30, -0.04 % at 150-2400 steps per cycle (changes
    per halving 0.65, 0.55, 0.41, 0.26 %: first order only slowly), is the
    panel method's (the Kutta panel of kutta_fraction x slip speed
    x dt: -6.3 / +3.1 % at 150 steps with fractions 0.15 / 0.6); the
    plate's Cp moves from 150 to 300 steps by the rigid foil's change
    (measured +0.61 against +0.65 %), staying within 0.12 % of it, and its
    A* by 0.01 %.  Not 600 steps here: there the default fsi_tolerance
    (1e-8 rad, against the tip hinge's 5e-6 rad swing at 0.1 deg) lets the
    nearly undamped second coupled mode ring; with 1e-9 (3 min more) Cp is
    -0.62 % against the rigid foil's -0.72 % (docs/coupling.md)."""
    rigid = {s: periodic_errors(0, s)[0] for s in (150, 300, 600)}
    assert rigid[150] < rigid[300] < rigid[600] < 0
    cp150, a150 = periodic_errors(4, 150)
    cp300, a300 = periodic_errors(4, 300)
    assert abs((cp300 - cp150) - (rigid[300] - rigid[150])) < 2e-3
    assert abs(cp150 - rigid[150]) < 3e-3 and abs(cp300 - rigid[300]) < 3e-3
    assert abs(a300 - a150) < 5e-4


def graded(profile, S):
    return case_from_dict({
        "beam": {"S": S, "hinges": 8, "spacing": "cosine", "mass_ratio": 1.0, **profile},
        "foil": {"panels": 150}, "solver": {"steps_per_cycle": 150}})


@pytest.mark.slow
@pytest.mark.parametrize("profile", [{"profile": "uniform"},
                                     {"profile": "power", "exponent": 3.0}])
def test_first_coupled_mode_places_the_resonance_of_any_profile(profile):
    """The proposed effective flexibility Pi_eff = f / f1 (docs/studies/graded.md,
    "Stiffness distributions"): f1, the first coupled natural frequency at
    S = 100 scaled as sqrt(S), predicts the S of the linear model's A* peak
    within 5 % (measured 0.98 uniform, 1.04 for (1 - x)^3), while the two
    profiles' resonant S differ threefold (42 and 126)."""
    import math

    from flexfin.linear.modal import _track, coupled_modes
    from flexfin.linear.model import build_model

    case = graded(profile, 100.0)
    model = build_model(case)
    drive = 2.0 * math.pi * case.motion.frequency
    f1 = coupled_modes(model, guesses=[_track(model, drive, 0, None)])[0].natural_frequency
    predicted = 100.0 * (case.motion.frequency / f1) ** 2
    s = predicted * np.exp(np.linspace(-0.35, 0.35, 9))
    a = np.array([linear_metrics(graded(profile, float(x)))["A_star"] for x in s])
    i = int(np.argmax(a))
    assert 0 < i < s.size - 1  # a peak inside the window
    c = np.polyfit(np.log(s[i - 1:i + 2]), a[i - 1:i + 2], 2)
    peak = math.exp(-c[1] / (2 * c[0]))
    assert peak == pytest.approx(predicted, rel=0.05)
    assert 35 < peak < 50 if profile["profile"] == "uniform" else 100 < peak < 150


# --------------------------------------------------------------------------
# Against the independent flexible-plate theory (flexfin.theory.plate:
# Euler-Bernoulli plate, thin-aerofoil loading; docs/theory.md Sec. 9)
# --------------------------------------------------------------------------
# A thin section (teardrop t/c = 0.02) on 600 panels: the rigid thin foil's
# own panel error is then Ct -0.8 %, Cp +2.4 % (pitch) / -0.4 %, +3.0 %
# (heave) against Garrick (it falls to +0.8 / +1.4 % at 1200 panels), the
# largest part of what is left away from resonance.  The theory's first
# resonance at the paper's k = 2.87, mass_ratio 1: S = 41.43 (pitch), 41.30
# (heave); "away from resonance" here is S <= 25 or S >= 80.

from flexfin.theory.plate import plate_metrics  # noqa: E402

KEYS = ("Ct", "Cp", "A_star")
THEORY_MOTIONS = {"pitch": {"pitch_amplitude_deg": 1.0},
                  "heave": {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.001,
                            "heave_phase_deg": 0.0}}


def thin_plate(S, hinges, motion, profile=None, panels=600, **solver):
    return case_from_dict({
        "beam": {"S": S, "hinges": hinges, "spacing": "cosine", "mass_ratio": 1.0,
                 **(profile or {})},
        "foil": {"panels": panels, "thickness": 0.02},
        "motion": THEORY_MOTIONS[motion] if isinstance(motion, str) else motion,
        "solver": {"coupling": "iqn", **solver}})


def assert_meets_theory(metrics, theory, rel):
    for key in KEYS:
        assert metrics[key] == pytest.approx(theory[key], rel=rel), key


@pytest.mark.parametrize("motion, S", [("pitch", 300.0), ("heave", 10.0)])
def test_linear_model_meets_the_plate_theory(motion, S):
    """16 hinges: measured pitch S = 300: Ct -0.5 %, Cp +2.6 %, A* +0.2 %;
    heave S = 10: -1.6 %, +0.7 %, -0.2 %."""
    case = thin_plate(S, 16, motion)
    assert_meets_theory(linear_metrics(case), plate_metrics(case), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("motion", ["pitch", "heave"])
@pytest.mark.parametrize("S", [3.0, 5.0, 10.0, 15.0, 20.0, 25.0, 80.0, 150.0, 300.0, 1000.0])
def test_linear_model_meets_the_plate_theory_over_stiffness(motion, S):
    """32 hinges, away from resonance; measured extremes: pitch Ct -3.6 %
    (S = 25), Cp +3.3 % (S = 80), A* -1.3 % (S = 25); heave Ct -3.0 %
    (S = 25), Cp +3.9 % (S = 80), A* +0.9 % (S = 80).  Below resonance the
    chain's discretization dominates (Ct -2.0 % at S = 10 with 32 hinges,
    -3.4 % with 16), above it the section's panel error (Cp +2.4 % rigid)."""
    case = thin_plate(S, 32, motion)
    assert_meets_theory(linear_metrics(case), plate_metrics(case), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("profile, S", [({"profile": "linear", "tip_ratio": 0.25}, 5.0),
                                        ({"profile": "linear", "tip_ratio": 0.25}, 200.0),
                                        ({"profile": "power", "exponent": 2.0}, 20.0),
                                        ({"profile": "power", "exponent": 2.0}, 1000.0)])
def test_graded_plate_meets_the_plate_theory(profile, S):
    """Graded EI(x), pitch, 32 hinges: measured within 2.6 % (Cp, S = 200)
    and 2.4 % (Ct, linear S = 20).  (A (1 - x)^2 plate resonates near
    S = 5, where it is off by 7 %: not compared.)"""
    case = thin_plate(S, 32, "pitch", profile)
    assert_meets_theory(linear_metrics(case), plate_metrics(case), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("motion", ["pitch", "heave"])
def test_linear_model_places_the_plate_resonance(motion):
    """The A* peak over S (quadratic in log S through the grid's top three):
    theory S = 41.43 / 41.30 (pitch / heave, A* 11.48 / 17.23); the linear
    model with 32 hinges, 600 panels: 41.67 / 41.54 (+0.58 %), A* -1.8 % /
    -1.6 %.  It converges on the theory: 64 hinges +0.46 %, 1200 panels
    with 64 hinges +0.28 % (A* -0.5 %); the hinge chain's order-2 error
    (+0.24 % extrapolated to N -> oo at 1200 panels) is most of the shift.
    On the resonance's flanks this shift is all that is left: at S = 35 and
    50 (A* ~ 5.7) Ct, Cp, A* differ by up to 7 %."""
    from flexfin.linear.maps import linear_map

    S = np.geomspace(34.0, 50.0, 49)

    def peak(a):
        i = int(np.argmax(a))
        assert 0 < i < S.size - 1
        c = np.polyfit(np.log(S[i - 1:i + 2]), a[i - 1:i + 2], 2)
        return float(np.exp(-c[1] / (2 * c[0]))), float(a[i])

    theory = peak(np.array([plate_metrics(thin_plate(s, 8, motion))["A_star"] for s in S]))
    base = thin_plate(40.0, 32, motion)
    k = np.asarray(base.hinge_stiffnesses)
    model = peak(linear_map(base, stiffness=np.outer(S / 40.0, k)).A_star.values[:, 0])
    assert theory[0] == pytest.approx(41.43 if motion == "pitch" else 41.30, abs=0.02)
    assert model[0] == pytest.approx(theory[0], rel=0.01)
    assert model[1] == pytest.approx(theory[1], rel=0.03)


@pytest.mark.slow
@pytest.mark.parametrize("motion, S, hinges, damping, amplitude", [
    ("pitch", 100.0, 8, 0.0, 0.1), ("pitch", 300.0, 8, 0.0, 0.1),
    ("heave", 300.0, 8, 0.0, 0.002), ("pitch", 10.0, 16, 0.05, 0.3)])
def test_small_amplitude_plate_meets_the_plate_theory(motion, S, hinges, damping, amplitude):
    """The time-domain [beam] plate (t/c = 0.02, 600 panels, 200 steps per
    cycle, 8 cycles) at 0.1 deg pitch or h0/c = 0.002 heave, against the
    theory; Ct corrected for the panels' steady drag (the section at rest,
    4.2e-5 at 600 panels: amplitude^0 against the thrust's amplitude^2).
    Measured: pitch S = 100: Ct -0.0 %, Cp -1.1 %, A* +0.5 %; S = 300:
    +0.2, -1.0, +0.2 %; heave S = 300: +0.8, -0.3, +0.4 %.  Below resonance
    (S = 10, f1 ~ f / 2) a free first mode decays by only ~0.7 every two
    cycles (A* still +-13 % from cycle to cycle after 12): that plate gets
    Kelvin-Voigt damping tau = 0.05 s (the theory has it too), 10 cycles,
    16 hinges and 0.3 deg (Ct is 9e-5 at 0.1 deg, half of it the drag
    correction: -6.0 % there): Ct -3.4 %, Cp -0.5 %, A* -1.3 %, the
    16-hinge chain's own error (its linear model: -3.4, -0.4, -1.3 %)."""
    from flexfin.fluid.discretization import steady_drag_coefficient

    mo = ({"pitch_amplitude_deg": amplitude} if motion == "pitch" else
          {"pitch_amplitude_deg": 0.0, "heave_amplitude": amplitude * 0.1,
           "heave_phase_deg": 0.0})
    cycles = 10 if damping else 8
    case = thin_plate(S, hinges, mo, {"damping": damping}, steps_per_cycle=200,
                      max_cycles=cycles, min_cycles=cycles)
    run = simulate(case, progress=False).metrics
    drag = steady_drag_coefficient(case.foil.section, case.foil.thickness, panel_count(case))
    assert_meets_theory({**run, "Ct": run["Ct"] + drag}, plate_metrics(case), rel=0.05)
