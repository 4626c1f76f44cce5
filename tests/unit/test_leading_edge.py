"""Leading-edge vortex shedding by the LESP criterion
(solver.leading_edge = "lesp", fluid/leading_edge.py, docs/separation.md)."""

import math

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.errors import CaseError
from flexfin.fluid.leading_edge import lesp
from flexfin.simulation.loop import Simulation

# The leading-edge shedding kernels compile in one xdist worker, not in both
# at once (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("numba-lesp")


CHORD, SPEED = 0.1, 0.1


def ramp_case(end_time=2.4, steps=40, **solver):
    return case_from_dict({
        "fluid": {"speed": SPEED}, "foil": {"chord": CHORD, "thickness": 0.03, "panels": 120},
        "motion": {"type": "ramp_hold", "ramp_amplitude_deg": 45.0, "ramp_rate": math.pi / 8,
                   "ramp_smoothing": 11.0, "ramp_start": 1.0},
        "solver": {"steps_per_cycle": steps, "end_time": end_time, **solver}})


def run(case, observer=None):
    sim = Simulation(case)
    return sim, sim.run(progress=False, observer=observer)


def test_a_critical_value_never_reached_gives_the_attached_run():
    """lesp_critical = 10 (|LESP| peaks at 0.64 here): the same lift, thrust
    and wake as the attached model, bit for bit (no vortex shed, the
    same solves)."""
    _, attached = run(ramp_case())
    sim, never = run(ramp_case(leading_edge="lesp", lesp_critical=10.0))
    assert never.info["lev_count"] == 0 and never.info["lesp_first_shed_step"] == -1
    for name in ("Cl", "Ct", "wake_x", "wake_mu"):
        assert np.array_equal(attached.dataset[name].values, never.dataset[name].values)


def test_shedding_starts_at_the_first_step_over_the_critical_value():
    """The attached run's LESP crosses 0.11 at step n0; the lesp run sheds
    first at n0, holds |LESP| at 0.11 to rounding from there while it
    sheds, and its steps before n0 are the attached run's."""
    attached_lesp = []
    sim_a, attached = run(ramp_case(leading_edge="lesp", lesp_critical=10.0))
    kappa = sim_a._kappa
    run(ramp_case(), observer=lambda s: attached_lesp.append(
        lesp(s.body, s.solution, kappa, SPEED)))
    n0 = int(np.argmax(np.abs(attached_lesp) > 0.11))
    _, shed = run(ramp_case(leading_edge="lesp", lesp_critical=0.11))
    assert shed.info["lesp_first_shed_step"] == n0
    history = shed.dataset["lesp"].values
    assert np.array_equal(history[:n0], np.array(attached_lesp[:n0]))
    assert np.max(np.abs(np.abs(history[n0:]) - 0.11)) < 1e-12
    cl_a, cl_s = attached.dataset["Cl"].values, shed.dataset["Cl"].values
    assert np.array_equal(cl_a[:n0], cl_s[:n0]) and cl_a[n0] != cl_s[n0]


def test_kelvin_body_and_both_wakes_carry_no_circulation():
    """The circulation round the body, from the surface velocity (the panel
    sum of v . t l, independent of the doublet bookkeeping), plus the
    trailing-edge wake's and the leading-edge vortices' stays zero
    (measured: 4e-4 of the shed leading-edge circulation, 0.11 % of the
    bound)."""
    found = []

    def observer(step):
        b, sol = step.body, step.solution
        bound = -float(np.sum(np.einsum("ij,ij->i", sol.velocity, b.tangent) * b.length))
        le = sim.leading.circulation() if sim.leading.active else 0.0
        found.append((bound + step.wake.free_circulation() + le, le))

    sim = Simulation(ramp_case(leading_edge="lesp", lesp_critical=0.11))
    sim.run(progress=False, observer=observer)
    total, le = np.array(found).T
    assert abs(le[-1]) > 0.0
    assert np.max(np.abs(total)) < 3e-3 * np.max(np.abs(le))


@pytest.mark.parametrize("solver,key", [
    ({"leading_edge": "lesp", "lesp_critical": 0.0}, "solver.lesp_critical"),
    ({"leading_edge": "lesp", "lesp_critical": -0.1}, "solver.lesp_critical"),
    ({"leading_edge": "lesp"}, "solver.lesp_critical"),
    ({"leading_edge": "separated", "lesp_critical": 0.1}, "solver.leading_edge"),
    ({"leading_edge": "lesp", "lesp_critical": 0.1, "kutta": "pressure"},
     "solver.leading_edge"),
])
def test_bad_leading_edge_input_is_refused_in_one_line(solver, key):
    with pytest.raises(CaseError) as err:
        ramp_case(**solver)
    assert key in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("table", [{"wall": {"y": -0.05}},
                                   {"beam": {"start": 0.3, "hinges": 4, "S": 40.0}}])
def test_lesp_is_for_one_rigid_or_hinged_foil_in_a_stream(table):
    with pytest.raises(CaseError) as err:
        case_from_dict({**table, "solver": {"leading_edge": "lesp", "lesp_critical": 0.1}})
    assert "solver.leading_edge" in str(err.value) and "\n" not in str(err.value)


# ---- hinged foils ------------------------------------------------------------

def hinged_case(**solver):
    """One hinge at x/c = 0.4 (the paper's one-hinge foil, Pi_k = 0.3),
    pitched 5 deg about the leading edge at k = 2.87, coarse: |LESP| peaks
    at 0.19."""
    return case_from_dict({
        "foil": {"panels": 60, "thickness": 0.1},
        "motion": {"frequency": 2.87, "pivot": 0.0, "pitch_amplitude_deg": 5.0},
        "hinge": [{"position": 0.4, "pi_k": 0.3}],
        "solver": {"steps_per_cycle": 40, "max_cycles": 2, "min_cycles": 2, "coupling": "iqn",
                   **solver}})


def test_hinged_run_with_a_critical_value_never_reached_is_the_attached_run():
    """lesp_critical = 10 on the hinged foil: every coupling evaluation
    solves the same system as the attached run's (no vortex shed): the
    same histories bit for bit."""
    _, attached = run(hinged_case())
    _, never = run(hinged_case(leading_edge="lesp", lesp_critical=10.0))
    assert never.info["lev_count"] == 0 and never.info["lesp_first_shed_step"] == -1
    for name in ("Cl", "Ct", "theta", "power_actuator", "wake_x", "wake_mu"):
        assert np.array_equal(attached.dataset[name].values, never.dataset[name].values)
    assert never.info["lesp_max"] > 0.15


def test_hinged_shedding_starts_at_the_first_step_over_the_critical_value():
    """The attached hinged run's |LESP| (after the start's -0.1886 at step
    3) first exceeds 0.189 at step n0 = 28 (0.1903): the lesp run's steps
    before n0 are the attached run's (to the coupling tolerance), it sheds first at n0 and
    holds |LESP| at the critical value to rounding at every step that
    sheds (the strength solved within the coupling)."""
    critical = 0.189
    _, never = run(hinged_case(leading_edge="lesp", lesp_critical=10.0))
    attached_lesp = never.dataset["lesp"].values
    n0 = 1 + int(np.argmax(np.abs(attached_lesp[1:]) > critical))  # step 0 never sheds
    assert n0 > 20
    _, shed = run(hinged_case(leading_edge="lesp", lesp_critical=critical))
    assert shed.info["lesp_first_shed_step"] == n0
    history = shed.dataset["lesp"].values
    # The steps before n0 are the attached run's to the coupling tolerance
    # (1e-8 rad): an iterate of an earlier step that crossed solved its own
    # release and changed the iterations' path, not their fixed point
    # (measured: 2.0e-9 in LESP, 7.4e-9 rad in theta).
    np.testing.assert_allclose(history[:n0], attached_lesp[:n0], rtol=0, atol=1e-7)
    np.testing.assert_allclose(shed.dataset["theta"].values[:n0],
                               never.dataset["theta"].values[:n0], rtol=0, atol=5e-8)
    released = np.flatnonzero(np.diff(shed.dataset["lev_circulation"].values) != 0.0) + 1
    assert released[0] == n0
    assert np.max(np.abs(np.abs(history[released]) - critical)) < 1e-12
    assert np.max(np.abs(history[1:])) < critical + 1e-12


def kelvin_residual(panels):
    """(max |bound + trailing-edge wake + leading-edge vortices|, max |bound|,
    max |leading-edge|) [m^2/s] over a hinged shedding run, the bound
    circulation from the surface velocity (the panel sum of v . t l,
    independent of the doublet bookkeeping)."""
    found = []

    def observer(step):
        b, sol = step.body, step.solution
        bound = -float(np.sum(np.einsum("ij,ij->i", sol.velocity, b.tangent) * b.length))
        le = sim.leading.circulation() if sim.leading.active else 0.0
        found.append((bound + step.wake.free_circulation() + le, bound, le))

    case = hinged_case(leading_edge="lesp", lesp_critical=0.12)
    sim = Simulation(case.with_updates({"foil.panels": panels}))
    sim.run(progress=False, observer=observer)
    return np.max(np.abs(np.array(found)), axis=0)


def test_hinged_kelvin_body_and_both_wakes_carry_no_circulation():
    """The hinged foil's bound circulation plus the trailing-edge wake's and
    the leading-edge vortices' is zero to the surface sum's discretization:
    1.3e-3 of the bound circulation at 120 panels, 10x less than at 60
    (measured; the attached run's: 4.6e-4, 7x), where the shed leading-edge
    circulation is 5 % of the bound."""
    coarse, _, _ = kelvin_residual(60)
    total, bound, le = kelvin_residual(120)
    assert le > 0.02 * bound
    assert total < 2e-3 * bound
    assert total < coarse / 4.0


def test_lesp_histories_are_dataset_variables_with_units():
    _, shed = run(hinged_case(leading_edge="lesp", lesp_critical=0.15))
    ds = shed.dataset
    for name, units in (("lesp", "1"), ("lev_circulation", "m^2/s")):
        assert ds[name].dims == ("time",) and ds[name].attrs["units"] == units
        assert ds[name].attrs["long_name"] and np.isfinite(ds[name].values).all()
    assert ds["lev_circulation"].values[-1] == pytest.approx(shed.info["lev_circulation"])


def test_ramp_hold_metrics_are_the_peak_and_the_hold_not_cycle_means():
    """A ramp-hold run reports Cl_peak, its convective time and the hold's
    means (from half a convective time after the ramp's end), from its own
    histories; no cycle-mean metric (Ct, Cp, eta, A, ...) and no last-cycle
    Cl_mean."""
    _, result = run(ramp_case(end_time=4.0, leading_edge="lesp", lesp_critical=0.11))
    m, ds = result.metrics, result.dataset
    assert set(m) == {"Cl_peak", "tau_Cl_peak", "Cl_hold", "Ct_hold", "Cm_hold"}
    tau, cl = ds["time"].values * SPEED / CHORD, ds["Cl"].values
    assert m["Cl_peak"] == np.max(cl) and m["tau_Cl_peak"] == tau[np.argmax(cl)]
    tau_2 = 1.0 + math.radians(45.0) / (2 * math.pi / 8)  # the ramp's nominal end
    hold = tau >= tau_2 + 0.5
    assert m["Cl_hold"] == pytest.approx(np.mean(cl[hold]), rel=1e-12)
    assert m["Ct_hold"] == pytest.approx(np.mean(ds["Ct"].values[hold]), rel=1e-12)
    assert math.isnan(result.info["Cl_mean"])


# ---- the shed vortices' sums -------------------------------------------------

def test_the_polynomial_arctangent_is_within_a_few_ulp_of_atan2():
    """_atan2 (the vectorizing arctangent of the shed vortices' angles)
    against the library's atan2 on every octant, magnitudes over 16
    decades, the axes and the signed zeros of the cut."""
    from flexfin.fluid.leading_edge import _atan2

    rng = np.random.default_rng(11)
    y = rng.standard_normal(20000) * 10.0 ** rng.uniform(-8, 8, 20000)
    x = rng.standard_normal(20000) * 10.0 ** rng.uniform(-8, 8, 20000)
    y[:400] = np.tan(np.linspace(-1.6, 1.6, 400)) * x[:400]  # near the octants' edges
    got = np.array([_atan2(a, b) for a, b in zip(y, x)])
    want = np.arctan2(y, x)
    assert np.max(np.abs(got - want) / np.spacing(np.abs(want) + 1e-300)) <= 4.0
    for a, b in [(0.0, -1.0), (-0.0, -1.0), (0.0, 1.0), (1.0, 0.0), (-1.0, -0.0),
                 (1.0, 1.0), (-1.0, 1.0), (1e-300, -1.0)]:
        assert _atan2(a, b) == pytest.approx(math.atan2(a, b), rel=1e-15, abs=1e-300)
        assert math.copysign(1.0, _atan2(a, b)) == math.copysign(1.0, math.atan2(a, b))


def test_the_outward_cut_potential_is_the_sum_of_the_vortices_angles():
    """outward_cut_potential (far vortices by series, near ones angle by
    angle) against the plain sum of gamma_k theta_k / (2 pi), each angle
    from math.atan2 about the vortex's own cut, on a section's collocation
    points with vortices near the nose and far from it: to rounding of
    sum |gamma|."""
    from flexfin.fluid.leading_edge import _cut_directions, outward_cut_potential

    n = 200
    s = np.linspace(0.0, 2.0 * np.pi, n + 1)
    nodes = np.column_stack([0.5 * CHORD * (1 + np.cos(s)), -0.015 * CHORD * np.sin(s)])
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    colloc = mid + 1e-4 * CHORD * np.column_stack([np.zeros(n), np.sign(-np.sin(s[:-1]))])
    rng = np.random.default_rng(4)
    positions = np.concatenate([
        np.column_stack([rng.uniform(-0.1, 0.4, 80), rng.uniform(0.02, 0.5, 80)]) * CHORD,
        np.column_stack([rng.uniform(-3, 4, 40), rng.uniform(-3, 3, 40)]) * CHORD])
    outside = ((positions[:, 0] - 0.5 * CHORD) / (0.5 * CHORD)) ** 2 \
        + (positions[:, 1] / (0.015 * CHORD)) ** 2 > 1.5
    positions = positions[outside]
    gamma = rng.normal(size=positions.shape[0]) * 1e-3
    last = np.array([-1.0, 1.0]) / math.sqrt(2.0)
    d = _cut_directions(mid, positions, last)
    rx = colloc[:, None, 0] - positions[None, :, 0]
    ry = colloc[:, None, 1] - positions[None, :, 1]
    theta = np.arctan2(-(d[None, :, 0] * ry - d[None, :, 1] * rx),
                       -(d[None, :, 0] * rx + d[None, :, 1] * ry))
    want = theta @ gamma / (2.0 * np.pi)
    got = outward_cut_potential(colloc, mid, positions, gamma, last)
    assert np.max(np.abs(got - want)) < 1e-14 * np.sum(np.abs(gamma))


def test_inside_polygon_is_even_odd_ray_casting():
    """inside_polygon (crossings counted without branches) against the
    textbook even-odd test, on a section's loop and points inside, outside,
    on its vertices and on its edges' mid-points."""
    from flexfin.fluid.leading_edge import inside_polygon

    s = np.linspace(0.0, 2.0 * np.pi, 121)[:-1]
    loop = np.column_stack([0.5 * (1 + np.cos(s)), -0.06 * np.sin(s) * (1.2 + np.cos(s))])
    rng = np.random.default_rng(9)
    points = np.concatenate([rng.uniform([-0.1, -0.2], [1.1, 0.2], (3000, 2)), loop,
                             0.5 * (loop + np.roll(loop, -1, axis=0))])

    def textbook(px, py):
        inside = False
        for j in range(loop.shape[0]):
            (ax, ay), (bx, by) = loop[j], loop[(j + 1) % loop.shape[0]]
            if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
                inside = not inside
        return inside

    want = np.array([textbook(px, py) for px, py in points])
    assert np.array_equal(inside_polygon(points, loop), want)
    assert 0 < want.sum() < want.size
