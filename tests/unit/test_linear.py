"""Unit tests of the linear frequency-domain model (flexfin.linear): its
pieces against the time-domain functions they linearize, identities that
hold exactly, and the interfaces.  Coarse panels: each test is a fraction
of a second."""

import math

import numpy as np
import pytest
import xarray as xr

from flexfin.case import case_from_dict
from flexfin.errors import CaseError
from flexfin.fluid.surface_flow import surface_derivative
from flexfin.linear import NotLinearizableError, build_model, check_linearizable, solve_linear
from flexfin.linear.maps import linear_map, linear_metrics
from flexfin.linear.modal import coupled_modes, first_coupled_mode, modes
from flexfin.linear.wake import planar_wake_potential, planar_wake_potential_discretized
from flexfin.simulation.loop import Simulation

POINTS = np.array([[0.05, 0.003], [0.099, -0.0001], [0.02, -0.01], [0.0999, 0.00002]])


def small_case(hinges=(), panels=60, **motion):
    return case_from_dict({"foil": {"panels": panels},
                           "motion": {"pitch_amplitude_deg": 1.0, **motion},
                           "hinge": [dict(h) for h in hinges]})


ONE_HINGE = ({"position": 0.4, "pi_k": 0.3, "damping": 1e-4},)
TWO_HINGES = ({"position": 0.2, "pi_k": 0.3}, {"position": 0.7, "pi_k": 0.3})


@pytest.mark.parametrize("kappa", [30.0, 600.0, 200.0 - 20.0j])
def test_closed_form_wake_equals_a_discretized_sheet_closed_by_its_tail(kappa):
    exact = planar_wake_potential(POINTS, 0.1, kappa)[0]
    near = planar_wake_potential_discretized(POINTS, 0.1, kappa, 0.5, 2e-4)[0]
    longer = planar_wake_potential_discretized(POINTS, 0.1, kappa, 1.0, 2e-4)[0]
    scale = np.max(np.abs(exact))
    # Piecewise-linear strength: error ~ (kappa h)^2 / 12 relative.
    assert np.max(np.abs(near - exact)) < 0.1 * (abs(kappa) * 2e-4) ** 2 * scale + 1e-12
    assert np.max(np.abs(longer - near)) < 1e-6 * scale


def test_steady_wake_is_the_angle_the_sheet_subtends():
    far = planar_wake_potential(POINTS, 0.1, 1e-9)[0]
    steady = planar_wake_potential(POINTS, 0.1, 0.0)[0]
    assert np.max(np.abs(far - steady)) < 1e-6


def test_surface_operator_is_the_time_domain_surface_derivative():
    model = build_model(small_case())
    mu = np.sin(np.arange(model.n_panels) * 0.3)
    expected = surface_derivative(mu, model.body.length)
    assert np.allclose(model.surface_operator @ mu, expected, rtol=0, atol=1e-12 * np.max(abs(expected)))


@pytest.mark.parametrize("hinges", [ONE_HINGE, TWO_HINGES, ({"position": 0.0, "pi_k": 0.3},)])
def test_linear_structure_is_the_chain_at_rest(hinges):
    case = small_case(hinges)
    model = build_model(case)
    chain = Simulation(case).body.chain
    mass = chain.mass_matrix(np.zeros(chain.lengths.size))
    assert np.allclose(model.structure.mass[:, 1:], mass, rtol=1e-9, atol=0)
    assert np.allclose(model.structure.stiffness_matrix()[:, 1:], chain.stiffness_matrix(),
                       rtol=1e-9, atol=0)


@pytest.mark.parametrize("hinges", [ONE_HINGE, TWO_HINGES])
def test_vacuum_modes_are_the_chains_own_frequencies(hinges):
    case = small_case(hinges)
    found = modes(case, vacuum=True)
    expected = Simulation(case).body.chain.vacuum_frequencies()
    got = [m.natural_frequency for m in found.modes]
    assert got == pytest.approx(list(expected), rel=1e-9)


def test_steady_base_flow_has_no_circulation():
    model = build_model(small_case(ONE_HINGE))
    assert abs(model.kutta @ model.base.mu) < 1e-12 * np.max(np.abs(model.base.mu))


def test_actuator_power_equals_fluid_power_plus_damping():
    """Mean actuator power from the linearized structure.actuator_load
    equals P_fluid + P_damping (no mean energy in inertia or springs)."""
    res = solve_linear(small_case(ONE_HINGE))
    m = res.metrics
    assert m["Cp_damping"] > 1e-3 * m["Cp_fluid"]
    assert res.info["Cp_actuator_direct"] == pytest.approx(m["Cp_actuator"], rel=1e-8)


def test_rigid_foil_paper_power_equals_fluid_power():
    res = solve_linear(small_case(heave_amplitude=0.002))
    assert res.metrics["Cp"] == pytest.approx(res.metrics["Cp_fluid"], rel=1e-9)


def test_means_scale_with_amplitude_squared_and_ratios_do_not():
    small = solve_linear(small_case(ONE_HINGE, pitch_amplitude_deg=0.1)).metrics
    large = solve_linear(small_case(ONE_HINGE, pitch_amplitude_deg=1.0)).metrics
    assert large["Ct"] == pytest.approx(100.0 * small["Ct"], rel=1e-9)
    assert large["Cp"] == pytest.approx(100.0 * small["Cp"], rel=1e-9)
    for key in ("A_star", "eta", "Ct_prime", "Cp_prime"):
        assert large[key] == pytest.approx(small[key], rel=1e-9)


def test_doubling_the_discretized_wake_changes_nothing():
    case = small_case(ONE_HINGE)
    short = solve_linear(case, build_model(case, wake_length=4.0)).metrics
    long = solve_linear(case, build_model(case, wake_length=8.0)).metrics
    for key in ("Ct", "Cp", "A_star"):
        assert long[key] == pytest.approx(short[key], rel=1e-4)


def test_map_point_equals_the_single_solve():
    case = small_case(ONE_HINGE)
    ds = linear_map(case, pi_k=[0.2, 0.3], frequency=[2.0, case.motion.frequency])
    one = solve_linear(case).metrics
    for key in ("Ct", "Cp", "A_star", "eta"):
        assert float(ds[key].sel(pi_k=0.3, frequency=case.motion.frequency)) == \
            pytest.approx(one[key], rel=1e-6)
    assert ds["deflection_amplitude"].dims == ("pi_k", "frequency", "hinge")


def test_a_model_restructured_for_another_stiffness_gives_the_fresh_model_s_numbers():
    from flexfin._blas import one_blas_thread
    from flexfin.linear.model import restructured

    case = small_case(ONE_HINGE)
    with one_blas_thread():  # as solve_linear builds its own
        model = build_model(case)
        model.fixed_parts  # computed: carried over
    for updates in ({"hinge[0].pi_k": 0.6}, {"hinge[0].damping": 3e-4, "hinge[0].pi_k": 0.1}):
        other = case.with_updates(updates)
        again = solve_linear(other, restructured(model, other))
        fresh = solve_linear(other)
        assert again.metrics == fresh.metrics  # bit for bit
        np.testing.assert_array_equal(again.coordinates, fresh.coordinates)
    for moved in ({"hinge[0].position": 0.5}, {"motion.frequency": 2.0},
                  {"fluid.speed": 0.2}):
        with pytest.raises(ValueError, match="build_model"):
            restructured(model, case.with_updates(moved))


def test_result_writes_netcdf_with_real_and_imaginary_parts(tmp_path):
    res = solve_linear(small_case(TWO_HINGES))
    path = tmp_path / "linear.nc"
    res.to_netcdf(path)
    back = xr.open_dataset(path, engine="netcdf4")
    assert float(back["Ct"]) == pytest.approx(res.metrics["Ct"])
    d = back["deflection_real"].values + 1j * back["deflection_imag"].values
    assert np.allclose(d, [h.deflection for h in res.hinges])
    assert back.attrs["convention"] == "q(t) = Re(q_hat exp(i omega t))"
    back.close()


def test_hinge_phase_is_measured_against_the_drive():
    res = solve_linear(small_case(ONE_HINGE))
    h = res.hinges[0]
    drive = res.coordinates[1]
    assert h.phase_deg == pytest.approx(math.degrees(np.angle(h.deflection / drive)))
    assert linear_metrics(small_case(ONE_HINGE))["deflection_amplitude_0"] == \
        pytest.approx(h.amplitude)


def test_polynomial_continuation_finds_the_exact_complex_root():
    """With the freestream wake the transfer continues in closed form: the
    fitted continuation (used for the convected wake) gives the same root."""
    case = small_case(({"position": 0.0, "pi_k": 0.3},))
    model = build_model(case, wake="freestream")
    fitted = coupled_modes(model, method="fit")[0].omega
    exact = coupled_modes(model, method="exact")[0].omega
    assert abs(fitted - exact) < 1e-5 * abs(exact)


def test_first_coupled_mode_is_the_lowest_of_all_modes():
    """Two hinges: the mode followed from the drive frequency is the lowest
    of the all-mode search (the tracker graded studies use for f1)."""
    case = small_case(({"position": 0.2, "pi_k": 0.35}, {"position": 0.7, "pi_k": 0.35}))
    model = build_model(case)
    first = first_coupled_mode(model)
    lowest = coupled_modes(model)[0]
    assert abs(first.omega - lowest.omega) < 1e-8 * abs(lowest.omega)
    with pytest.raises(ValueError, match="rigid"):
        first_coupled_mode(build_model(small_case(())))


class _Stand:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def test_a_mean_offset_is_refused_with_a_one_line_reason():
    case = small_case()
    motion = _Stand(**case.motion.model_dump(), mean_pitch_deg=2.0)
    fake = _Stand(motion=motion, hinge=[], foil=case.foil)
    with pytest.raises(NotLinearizableError) as err:
        check_linearizable(fake)
    assert isinstance(err.value, CaseError)
    assert "\n" not in str(err.value) and "motion.mean_pitch_deg" in str(err.value)


def test_load_matrix_is_the_time_domain_virtual_work():
    """Loads per unit panel force as matrices equal body.generalized_forces
    (and the moment about the LE) applied to arbitrary panel forces."""
    from flexfin.linear.model import _load_vector, body_at
    case = small_case(TWO_HINGES)
    model = build_model(case)
    rng = np.random.default_rng(1)
    force = rng.normal(size=(model.n_panels, 2))
    g = np.array([0.01, 0.1, -0.2, 0.3])
    body = body_at(model.layout, g)
    from flexfin.linear.model import _load_matrix
    matrix = _load_matrix(body, model.layout, model.load_layout.size)
    expected = _load_vector(body, model.layout, force)
    assert np.allclose(np.einsum("lnc,nc->l", matrix, force), expected, rtol=0,
                       atol=1e-12 * np.max(np.abs(expected)))
