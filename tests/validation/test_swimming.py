"""The free swimmer ([swim]) against independent results: the held foil's
thrust-drag balance, the energy balance in the fluid's frame, the mass
independence of the mean speed, Garrick's small-amplitude thrust, and the
scaling of the speed with the drag coefficient.

The swimmer's law is m dU/dt = F_x - D(U) (flexfin.structure.swimmer); in
a periodic state the cycle mean of F_x equals that of D, so the mean speed
of a heavy swimmer (small ripple) is where a foil held at that speed makes
a mean thrust equal to the drag law.
"""

import json
import math
import warnings

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.errors import CaseError, NotPeriodicWarning
from flexfin.fluid.discretization import steady_drag_coefficient
from flexfin.simulation.loop import simulate
from flexfin.structure.swimmer import Swimmer
from flexfin.theory import garrick

CHORD, RHO, F = 0.1, 1000.0, 2.87
ONE_HINGE = [{"position": 0.4, "pi_k": 0.3}]


def swim_case(mass=0.5, cd=0.5, sw=2.0, speed=0.1, hinges=None, panels=80, spc=40,
              cycles=(4, 12), pitch=5.0, thickness=0.1, drag="quadratic", heave=None,
              foil_density=1000.0, **swim):
    motion = {"frequency": F, "pitch_amplitude_deg": pitch}
    if heave is not None:
        motion.update(heave_amplitude=heave, heave_phase_deg=90.0)
    d = {"fluid": {"speed": speed},
         "foil": {"panels": panels, "thickness": thickness, "density": foil_density},
         "motion": motion,
         "solver": {"steps_per_cycle": spc, "min_cycles": cycles[0], "max_cycles": cycles[1],
                    "coupling": "iqn"},
         "swim": {"mass_ratio": mass, "drag": drag, **swim}}
    if drag != "none":
        d["swim"].update(wetted_area_ratio=sw)
    if drag == "quadratic":
        d["swim"]["drag_coefficient"] = cd
    if hinges:
        d["hinge"] = hinges
    return case_from_dict(d)


def held(case, speed):
    """The same foil held in a stream of ``speed`` (no [swim])."""
    d = case.to_dict()
    d.pop("swim")
    d["fluid"]["speed"] = speed
    d["solver"]["min_cycles"] = 6
    return case_from_dict(d)


def thrust_drag_root(case, near):
    """The speed where a held foil's mean thrust equals the drag law, from
    three held runs at 0.96, 1 and 1.04 ``near`` (quadratic fit) [m/s]."""
    law = Swimmer.of_case(case, 0.0)
    rows = []
    for factor in (0.96, 1.0, 1.04):
        u = near * factor
        ct = simulate(held(case, u), progress=False).metrics["Ct"]
        rows.append((u, ct * 0.5 * RHO * u * u * CHORD - law.drag(u)))
    u, excess = np.array(rows).T
    roots = np.roots(np.polyfit(u, excess, 2))
    return float(np.real(roots[np.argmin(np.abs(roots - near))]))


def test_a_rigid_swimmer_settles_where_the_held_foils_thrust_meets_the_drag():
    """m* = 0.5 (ripple 5 %): measured 0.12 % apart at 100 panels, 60 steps
    per cycle; within 1 %."""
    case = swim_case()
    free = simulate(case, progress=False)
    assert free.info["periodic"]
    us = free.metrics["swim_speed"]
    assert us == pytest.approx(thrust_drag_root(case, us), rel=0.01)


@pytest.mark.slow
def test_a_flexible_swimmer_settles_where_the_held_foils_thrust_meets_the_drag():
    """One hinge (lambda 0.4, Pi_k 0.3), m* = 1 (ripple 3.5 %): measured
    0.22 % apart (100 panels, 60 steps); within 1 %."""
    case = swim_case(mass=1.0, hinges=ONE_HINGE, panels=100, spc=60, cycles=(4, 16))
    free = simulate(case, progress=False)
    assert free.info["periodic"]
    us = free.metrics["swim_speed"]
    assert us == pytest.approx(thrust_drag_root(case, us), rel=0.01)


@pytest.mark.parametrize("kind", ["rigid pitch", "rigid heave and pitch", "light one hinge"])
def test_the_actuator_power_goes_into_the_wake_and_the_drag(kind):
    """In the fluid's frame the actuator's mean power is the power left in
    the wake (pressure work on the moving panels less U T) plus the drag's
    D U plus the dampers': Cp_actuator = Cp_wake + Cp_drag + Cp_damping,
    within 2 %, and the mean thrust the mean drag within 5 % (measured:
    0.05 % and 0.26 % rigid in pitch, 0.03 % and 0.16 % in heave and pitch
    at m* = 0.2, 0.2 % and 0.22 % for the one hinge at m* = 0.05, whose
    speed ripples by 33 %)."""
    case = {"rigid pitch": lambda: swim_case(),
            "rigid heave and pitch": lambda: swim_case(heave=0.002, pitch=2.0, mass=0.2),
            "light one hinge": lambda: swim_case(mass=0.05, hinges=ONE_HINGE)}[kind]()
    m = simulate(case, progress=False).metrics
    balance = m["Cp_wake"] + m["Cp_drag"] + m["Cp_damping"]
    assert m["Cp_actuator"] == pytest.approx(balance, rel=0.02)
    assert m["Ct"] == pytest.approx(m["Cd_body"], rel=0.05)


def test_the_time_step_follows_the_cycle_not_the_speed():
    """dt = 1 / (f N): the same steps for a swimmer that starts at rest
    and one that starts at speed; the one from rest accelerates and stays
    finite."""
    from_rest = swim_case(speed=0.0, cycles=(2, 2))
    moving = swim_case(speed=0.1, cycles=(2, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotPeriodicWarning)
        a = simulate(from_rest, progress=False).dataset
        b = simulate(moving, progress=False).dataset
    np.testing.assert_array_equal(a["time"].values, b["time"].values)
    assert a["time"].values[1] == pytest.approx(1.0 / (F * 40))
    u = a["U"].values
    assert u[0] == 0.0 and np.all(np.isfinite(u)) and u[-1] > 0.02
    assert a["U"].attrs["units"] == "m/s"


def test_a_swimmer_without_drag_never_settles_and_says_so():
    """drag = "none": nothing balances the thrust, U grows every cycle; the
    run stops at max_cycles with a NotPeriodicWarning, every number finite."""
    case = swim_case(drag="none", cycles=(3, 3))
    with pytest.warns(NotPeriodicWarning, match="nothing balances the thrust"):
        result = simulate(case, progress=False)
    u = result.dataset["U"].values
    cycle_means = u.reshape(3, -1).mean(axis=1)
    assert np.all(np.diff(cycle_means) > 0)
    assert all(math.isfinite(v) for v in result.metrics.values())
    assert result.info["periodic"] is False


@pytest.mark.slow
def test_the_mean_speed_does_not_depend_on_the_mass_and_the_ripple_falls_like_one_over_it():
    """m* 1 -> 4: the mean speed within 1 %; the ripple's ratio that of the
    inertias (m* + m_foil*), within 10 % (for a heavy swimmer the ripple is
    the thrust's fluctuation over the inertia).  The heavy swimmer starts at
    the light one's speed: its time constant m / (rho Cd S_w U) is many
    cycles."""
    light = simulate(swim_case(mass=1.0, cd=2.0, cycles=(4, 40)), progress=False)
    start = light.metrics["swim_speed"]
    heavy = simulate(swim_case(mass=4.0, cd=2.0, speed=start, cycles=(4, 40)), progress=False)
    assert light.info["periodic"] and heavy.info["periodic"]
    assert heavy.metrics["swim_speed"] == pytest.approx(start, rel=0.01)
    foil = float(light.dataset.attrs["foil_mass"]) / (RHO * CHORD**2)
    ratio = light.metrics["swim_speed_ripple"] / heavy.metrics["swim_speed_ripple"]
    assert ratio == pytest.approx((4.0 + foil) / (1.0 + foil), rel=0.10)


def _garrick_ct(k, theta0):
    """Garrick's thrust coefficient of a plate pitched about its LE at k = f c / U."""
    u = F * CHORD / k
    return float(garrick(chord=CHORD, speed=u, frequency=F, pitch_amplitude=theta0).Ct)


def _garrick_swim_k(theta0, target):
    """The k = f c / U at which Garrick's Ct equals ``target`` (bisection
    on k in [0.5, 6], where Ct(k) grows)."""
    lo, hi = 0.5, 6.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _garrick_ct(mid, theta0) < target else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.slow
def test_a_small_amplitude_plate_swims_where_garricks_thrust_meets_the_drag():
    """A thin plate (t/c 0.02) pitched by 0.2 deg about its LE, drag set so
    that Garrick's Ct less the panel section's steady drag Cd_disc (the
    panel method's thrust carries -Cd_disc;
    flexfin.results.metrics.corrected_thrust) equals Cd S_w / c at k = 2.
    At this thrust the swimmer's time constant M / (rho Cd S_w U) is ~30
    cycles even at the lightest mass, so its equilibrium speed is found from
    its own dynamics: two swimmers started 4 % above and below Garrick's
    speed; their mean acceleration over the last two of four cycles,
    interpolated to zero, within 3 % of Garrick's speed."""
    theta0, panels = math.radians(0.2), 300
    cd_disc = steady_drag_coefficient("teardrop", 0.02, panels)
    cd = _garrick_ct(2.0, theta0) - cd_disc  # S_w / c = 1
    expected = F * CHORD / _garrick_swim_k(theta0, cd + cd_disc)
    rows = []
    for start in (0.96 * expected, 1.04 * expected):
        case = swim_case(mass=0.01, cd=cd, sw=1.0, speed=start, panels=panels, spc=100,
                         cycles=(4, 4), pitch=0.2, thickness=0.02, foil_density=10.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotPeriodicWarning)
            u = simulate(case, progress=False).dataset["U"].values
        spc = 100
        mean_rate = (np.mean(u[-spc:]) - np.mean(u[-3 * spc:-2 * spc])) / (2.0 / F)
        rows.append((float(np.mean(u[-2 * spc:])), mean_rate))
    (u1, a1), (u2, a2) = rows
    assert a1 > 0.0 > a2  # below it accelerates, above it slows down
    equilibrium = u1 - a1 * (u2 - u1) / (a2 - a1)
    assert equilibrium == pytest.approx(expected, rel=0.03)


@pytest.mark.slow
def test_the_speed_scales_with_the_drag_coefficient_as_the_thrust_with_k():
    """Quadratic drag at fixed kinematics: the balance Ct(k) = Cd S_w / c
    depends on U only through k = f c / U, so U_swim ~ Cd^(-1/gamma), gamma
    the log-slope of Ct(k) (the added-mass thrust of a high-k pitching foil,
    Ct ~ k^2, gives -1/2: the inviscid scaling of self-propelled pitching).
    gamma is measured from held runs at the two speeds; the swimmers'
    exponent over a fourfold Cd agrees within 10 %."""
    runs = [simulate(swim_case(cd=cd, cycles=(4, 20)), progress=False) for cd in (0.25, 1.0)]
    u1, u2 = (r.metrics["swim_speed"] for r in runs)
    exponent = math.log(u2 / u1) / math.log(4.0)
    base = swim_case()
    ct1, ct2 = (simulate(held(base, u), progress=False).metrics["Ct"] for u in (u1, u2))
    gamma = math.log(ct2 / ct1) / math.log(u1 / u2)  # d ln Ct / d ln k, k ~ 1 / U
    assert exponent == pytest.approx(-1.0 / gamma, rel=0.10)


@pytest.mark.parametrize(("swim", "fluid", "path", "reason"), [
    ({"mass_ratio": 0.0, "drag": "none"}, {}, "swim.mass_ratio", "must be > 0"),
    ({"mass_ratio": -1.0, "drag": "none"}, {}, "swim.mass_ratio", "must be > 0"),
    ({"mass_ratio": 1.0, "drag_coefficient": -0.1, "wetted_area_ratio": 2.0}, {},
     "swim.drag_coefficient", "must be >= 0"),
    ({"mass_ratio": 1.0, "drag": "laminar", "wetted_area_ratio": 2.0, "body_length": 0.3}, {},
     "fluid.viscosity", 'required key with swim.drag = "laminar"'),
    ({"mass_ratio": 1.0, "drag": "laminar", "wetted_area_ratio": 2.0}, {"viscosity": 1e-6},
     "swim.body_length", 'required key with drag = "laminar"'),
    ({"mass_ratio": 1.0, "drag_coefficient": 0.1}, {}, "swim.wetted_area_ratio",
     'required key with drag = "quadratic"'),
    ({"mass_ratio": 1.0, "drag": "sticky"}, {}, "swim.drag", '"quadratic" or "laminar" or "none"'),
])
def test_impossible_swimmers_are_refused_with_the_key_named(swim, fluid, path, reason):
    with pytest.raises(CaseError) as err:
        case_from_dict({"swim": swim, "fluid": fluid})
    assert err.value.path == path
    assert reason in err.value.reason


def test_the_laminar_law_is_blasius_on_the_wetted_length():
    """D = rho U^2 S_w 1.328 / sqrt(U L / nu) / 2 and its slope (1.5 D / U)."""
    case = case_from_dict({"fluid": {"viscosity": 1e-6},
                           "swim": {"mass_ratio": 1.0, "drag": "laminar",
                                    "wetted_area_ratio": 3.0, "body_length": 0.4}})
    law = Swimmer.of_case(case, 0.0)
    u = 0.2
    expected = 0.5 * RHO * u * u * 3.0 * CHORD * 1.328 / math.sqrt(u * 0.4 / 1e-6)
    assert law.drag(u) == pytest.approx(expected, rel=1e-12)
    assert law.drag_slope(u) == pytest.approx(1.5 * expected / u, rel=1e-12)


@pytest.mark.parametrize("chain", ["two hinges", "graded plate"])
def test_a_light_swimmer_at_the_softest_springs_stays_smooth(chain):
    """m* = 0.05 with the paper's softest flexibility (two hinges at
    Pi_k = 1) and a soft graded plate ([beam], S = 20, the added-mass
    partition): finite, and U(t) without a step-to-step sawtooth: over the
    last cycle its second difference changes sign at most 8 times (a smooth
    ripple at 2 f: 4; a sawtooth: every step).  Measured at 100 panels, 60
    steps, 10 cycles: stable, energy balanced to 0.07 % and 1.9 %."""
    extra = ({"hinge": [{"position": 0.33, "pi_k": 1.0}, {"position": 0.67, "pi_k": 1.0}]}
             if chain == "two hinges" else
             {"beam": {"start": 0.0, "hinges": 8, "spacing": "cosine", "S": 20.0,
                       "profile": "power", "exponent": 2.0, "mass_ratio": 1.0}})
    d = swim_case(mass=0.05, speed=0.1, cycles=(3, 3)).to_dict()
    d.update(extra)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotPeriodicWarning)
        result = simulate(case_from_dict(d), progress=False)
    u = result.dataset["U"].values[-40:]
    assert np.all(np.isfinite(result.dataset["U"].values))
    curvature = np.diff(u, 2)
    assert np.count_nonzero(np.diff(np.sign(curvature))) <= 8


def test_the_sections_surge_added_mass_is_of_an_ellipses_order_and_panel_converged():
    """m_a / (rho c^2) of the teardrop from two flow solves: between 1 and 2
    ellipses' rho pi (t/2)^2 (measured 1.38 at t/c 0.1, 1.75 at 0.02: the
    round nose), the same at 150 and 300 panels within 0.1 %."""
    from flexfin.fluid.discretization import surge_added_mass

    for thickness in (0.1, 0.02):
        coarse, fine = (surge_added_mass("teardrop", thickness, n) for n in (150, 300))
        assert coarse == pytest.approx(fine, rel=1e-3)
        assert 1.0 < fine / (math.pi * (thickness / 2) ** 2) < 2.0


def test_optimize_maximizes_the_swimming_speed_of_a_free_swimmer(tmp_path):
    """`maximize = "swim_speed"` over the hinge's Pi_k of the free-swimming
    example (coarse runs, one population): the best design's swim_speed is
    the largest of those evaluated; a base without [swim] is refused in one
    line naming the metric."""
    from pathlib import Path

    from flexfin.optimize import OptimizeError, optimize

    base = str(Path(__file__).resolve().parents[2] / "examples" / "swim_one_hinge.toml")
    spec = {"name": "s", "base": base,
            "set": {"foil": {"panels": 40},
                    "solver": {"steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 2}},
            "variable": [{"name": "pi_k", "key": "hinge[0].pi_k", "min": 0.05, "max": 1.0}],
            "objective": {"maximize": "swim_speed"},
            "optimizer": {"model": "nonlinear", "budget": 10, "seed": 1}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = optimize(spec, tmp_path / "o", workers=0, figures=False)
    speeds = ds["swim_speed"].values
    assert np.all(np.isfinite(speeds)) and speeds.size >= 4
    best = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert best["best"]["metrics"]["swim_speed"] == pytest.approx(float(np.nanmax(speeds)))
    held = dict(spec, base=str(Path(base).parent / "one_hinge.toml"))
    with pytest.raises(OptimizeError, match="swim_speed is a free swimmer's metric"):
        optimize(held, tmp_path / "p", workers=0, figures=False)
