r"""The coupled harmonic response and its second-order cycle means.

Coupling
--------
For every passive element p the linearized Eq. (4') (model.LinearStructure)
with q(t) = Re(q_hat e^{i omega t}) and the fluid transfer H(omega)
(generalized forces per unit g, :mod:`flexfin.linear.fluid`) gives

    Z(omega) g = 0,   Z = [-omega^2 B | K + i omega C - omega^2 M] - H(omega),

whose columns split into the prescribed (y_LE, theta_0) and the unknown
passive angles: Z_pp theta_p = -Z_pd g_d, an n x n solve per stiffness.

Second-order means (all per unit span, q = rho U^2 c / 2)
----------------------------------------------------------
mean(x y) = Re(x_hat conj(y_hat)) / 2 for two first-order signals; the
products of a zeroth-order and a second-order quantity that could add to a
mean vanish here because the second-order motion of every point is the time
derivative of a periodic position (zero mean) and the base state has no
steady wake.

* P_fluid = sum_panels mean((p l n)_1 . v_1)  (the time-domain Cp_fluid).
* P = -mean(M_LE theta_0') - mean(F_y y_LE')  (the paper's Cp).
* Thrust by the energy balance of linear theory, in the frame of the fluid
  at rest the body works on the fluid at the rate P_fluid - T U, and in a
  periodic state all of it is left in the wake:  T U = P_fluid - E with the
  kinetic-energy flux of the planar sheet (docs/linear.md)

      E = rho omega |Delta_mu|^2 / 8.

* P_actuator = P_fluid + P_damping, P_damping = omega^2 sum_h c_h |Delta theta_h|^2 / 2
  (inertia and springs store no mean energy); :func:`solve_linear` also
  evaluates the linearized ``structure.actuator_load`` directly and reports
  the difference in ``info`` (a test asserts it is at rounding level).
* A = 2 |y_TE|, A_rigid = 2 |y_LE + c theta_0| (the rigid foil's, to first
  order), A_star, Ct_prime, Cp_prime, St as in :mod:`flexfin.results.metrics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from flexfin._blas import one_blas_thread
from flexfin._version import __version__
from flexfin.linear.fluid import FluidTransfer, fluid_transfer
from flexfin.linear.model import LinearModel, build_model, drive_amplitudes
from flexfin.linear.school import is_school
from flexfin.linear.school_result import solve_school
from flexfin.linear.structure import structure_rows
from flexfin.linear.validity import range_warnings, warn_out_of_range
from flexfin.results.netcdf import write_netcdf
from flexfin.results.result import metric_variables
from flexfin.structure.chain import actuator_load

__all__ = ["HingeResponse", "LinearResult", "solve_linear", "coupled_coordinates",
           "response_metrics", "LINEAR_METRIC_KEYS"]

#: The keys of :attr:`LinearResult.metrics` (those of ``flexfin run`` plus
#: Cp_damping and the wake's energy flux coefficient Ce = E / (q U)).
LINEAR_METRIC_KEYS = ("Ct", "Cp", "eta", "Cp_fluid", "Cp_actuator", "eta_actuator", "A",
                      "A_star", "Ct_prime", "Cp_prime", "St", "Cp_damping", "Ce_wake")


def coupled_coordinates(model: LinearModel, transfer: FluidTransfer, drive, stiffness=None):
    """All generalized-coordinate amplitudes: the drive (y_LE, theta_0) and
    the passive angles solving Z_pp theta_p = -Z_pd g_d.

    ``stiffness``: None (the case's springs; returns (n_w, n_g)) or a grid
    (n_w, n_k, n_h) of hinge stiffnesses [N m/rad] (returns (n_w, n_k, n_g))."""
    n_w = transfer.omega.size
    drive = np.asarray(drive, dtype=complex)
    grid = stiffness is not None and np.ndim(stiffness) == 3
    k = np.asarray(model.structure.stiffness if stiffness is None else stiffness, dtype=float)
    k = k if grid else np.broadcast_to(k, (n_w, 1, k.shape[-1]))
    g = np.empty(k.shape[:2] + (model.n_coordinates,), dtype=complex)
    g[..., :2] = drive
    if model.n_passive:
        omega = np.broadcast_to(transfer.omega[:, None], k.shape[:2])
        z = structure_rows(model, omega, k) - transfer.q_transfer(model)[:, None]
        rhs = -(z[..., :2] @ drive)
        g[..., 2:] = np.linalg.solve(z[..., 2:], rhs[..., None])[..., 0]
    return g if grid else g[:, 0]


def _mean(x, y):
    """Cycle mean of Re(x e^{iwt}) Re(y e^{iwt})."""
    return 0.5 * np.real(x * np.conj(y))


def response_metrics(model: LinearModel, transfer: FluidTransfer, g: np.ndarray) -> dict:
    """Second-order means (arrays of g's leading shape (n_w, ...)) under the
    names of :mod:`flexfin.results.metrics`, plus ``Cp_damping`` and ``Ce_wake``."""
    n_w = transfer.omega.size
    extra = g.ndim - 2
    shape = (n_w,) + (1,) * extra

    def per_freq(a):
        return a.reshape(shape + a.shape[1:])

    omega = np.real(transfer.omega).reshape(shape)
    f = omega / (2.0 * math.pi)
    rho, speed, chord = model.density, model.speed, model.chord
    q = 0.5 * rho * speed**2 * chord
    iw = 1j * omega
    layout = model.load_layout
    p_fluid = 0.5 * np.real(np.einsum("...a,...ab,...b->...", np.conj(g),
                                      per_freq(transfer.power_matrix), g))
    dmu = np.einsum("...g,...g->...", per_freq(transfer.wake_strength), g)
    wake_flux = rho * omega * np.abs(dmu) ** 2 / 8.0
    thrust = (p_fluid - wake_flux) / speed
    m_le = np.einsum("...g,...g->...", per_freq(transfer.loads[:, layout.moment_le, :]), g)
    f_y = np.einsum("...g,...g->...", per_freq(transfer.loads[:, layout.force.start + 1, :]), g)
    power = -_mean(m_le, iw * g[..., 1]) - _mean(f_y, iw * g[..., 0])
    rel = np.diff(g[..., 1:], axis=-1)
    p_damp = 0.5 * omega**2 * np.sum(model.structure.hinge_damping * np.abs(rel) ** 2, axis=-1)
    amplitude = 2.0 * np.abs(g @ model.te_row())
    rigid = 2.0 * np.abs(g[..., 0] + chord * g[..., 1])
    qa = 0.5 * rho * amplitude**2 * f**2 * chord
    with np.errstate(divide="ignore", invalid="ignore"):
        ct, cp = thrust / q, power / (q * speed)
        cp_fluid = p_fluid / (q * speed)
        cp_act = (p_fluid + p_damp) / (q * speed)
        out = {
            "Ct": ct, "Cp": cp, "eta": ct / cp, "Cp_fluid": cp_fluid, "Cp_actuator": cp_act,
            "eta_actuator": ct / cp_act, "A": amplitude, "A_star": amplitude / rigid,
            "Ct_prime": thrust / qa, "Cp_prime": power / (qa * speed),
            "St": f * amplitude / speed, "Cp_damping": p_damp / (q * speed),
            "Ce_wake": wake_flux / (q * speed),
        }
    return {k: np.broadcast_to(v, g.shape[:-1]) for k, v in out.items()}


@dataclass(frozen=True)
class HingeResponse:
    """Complex response of one hinge, q(t) = Re(q_hat e^{i omega t}).

    ``deflection``: angle of the element behind the hinge relative to the
    one ahead [rad] (the time-domain ``hinge_deflection``); ``angle``: the
    absolute orientation of the element behind [rad]; ``phase_deg``: phase
    of the deflection against the drive (pitch theta_0 if it is driven,
    else the heave), positive when the deflection leads."""

    position: float
    stiffness: float
    pi_k: float
    deflection: complex
    angle: complex
    phase_deg: float

    @property
    def amplitude(self) -> float:
        """|deflection| [rad]."""
        return abs(self.deflection)

    @property
    def amplitude_deg(self) -> float:
        return math.degrees(abs(self.deflection))


@dataclass(frozen=True)
class LinearResult:
    """Small-amplitude harmonic solution of one case at its frequency."""

    case: object
    frequency: float  # Hz
    metrics: dict
    hinges: tuple
    coordinates: np.ndarray  # (n_g,) g_hat = (y_LE [m], theta_0..n [rad])
    trailing_edge: complex  # y_TE amplitude [m]
    wake_strength: complex  # Delta_mu [m^2/s]
    lift: complex  # total fluid force, y [N/m]
    moment_le: complex  # fluid moment about the LE [N m/m]
    info: dict = field(default_factory=dict)
    #: One-line reasons the result is outside the linear range
    #: (:func:`flexfin.linear.validity.range_warnings`); empty when in range.
    warnings: tuple = ()

    @property
    def reduced_frequency(self) -> float:
        """k = f c / U (the paper's; Theodorsen's is pi k)."""
        return self.frequency * self.case.foil.chord / self.case.fluid.speed

    def to_dataset(self) -> xr.Dataset:
        """xarray Dataset: metrics as scalars, complex amplitudes as real/imag
        and amplitude/phase variables (NetCDF has no complex type)."""
        data = dict(metric_variables(self.metrics))
        for name in data:  # second-order cycle means of the harmonic solution
            data[name][2]["cell_methods"] = "time: mean (harmonic, second order)"
        g = self.coordinates
        n_el = g.size - 1
        data["theta_real"] = ("element", g[1:].real,
                              {"units": "rad", "long_name": "element orientation amplitude, real part"})
        data["theta_imag"] = ("element", g[1:].imag,
                              {"units": "rad", "long_name": "element orientation amplitude, "
                               "imaginary part"})
        values = {"y_le": g[0], "te_y": self.trailing_edge, "wake_strength": self.wake_strength,
                  "lift": self.lift, "moment_le": self.moment_le}
        for name, unit, meaning in _COMPLEX_META:
            value = values[name]
            for part, x in (("real", value.real), ("imag", value.imag)):
                data[f"{name}_{part}"] = ((), x, {"units": unit,
                                                  "long_name": f"{meaning}, {part} part"})
        if self.hinges:
            d = np.array([h.deflection for h in self.hinges])
            data["hinge_position"] = ("hinge", [h.position for h in self.hinges],
                                      {"units": "1", "long_name": "x/c of the hinge"})
            data["hinge_stiffness"] = ("hinge", [h.stiffness for h in self.hinges],
                                       {"units": "N m/rad", "long_name": "torsional spring "
                                        "stiffness per unit span"})
            data["hinge_pi_k"] = ("hinge", [h.pi_k for h in self.hinges],
                                  {"units": "1", "long_name": "effective flexibility Pi_k"})
            data["deflection_real"] = ("hinge", d.real, {"units": "rad", "long_name":
                                       "hinge deflection amplitude, real part"})
            data["deflection_imag"] = ("hinge", d.imag, {"units": "rad", "long_name":
                                       "hinge deflection amplitude, imaginary part"})
            data["deflection_amplitude"] = ("hinge", np.abs(d), {"units": "rad", "long_name":
                                            "hinge deflection amplitude |deflection|"})
            data["deflection_phase_deg"] = ("hinge", [h.phase_deg for h in self.hinges],
                                            {"units": "deg",
                                             "long_name": "phase of the deflection against the drive"})
        attrs = {"flexfin_version": __version__, "model": "linear frequency-domain (flexfin.linear)",
                 "convention": "q(t) = Re(q_hat exp(i omega t))",
                 "wake": "planar doublet sheet convecting at U, closed form (exponential integral)",
                 "thrust": "energy balance T U = P_fluid - rho omega |Delta_mu|^2 / 8",
                 "frequency": self.frequency, "reduced_frequency": self.reduced_frequency,
                 "n_elements": n_el, "case_toml": self.case.to_toml(),
                 "warnings": "\n".join(self.warnings)}
        attrs.update({k: v for k, v in self.info.items() if isinstance(v, (int, float, str))})
        return xr.Dataset(data, attrs=attrs)

    def to_netcdf(self, path) -> None:
        write_netcdf(self.to_dataset(), path)


#: (variable, units, long name) of the complex scalar amplitudes of the Dataset.
_COMPLEX_META = (("y_le", "m", "leading-edge heave amplitude"),
                 ("te_y", "m", "trailing-edge heave amplitude"),
                 ("wake_strength", "m^2/s", "shed doublet strength (Kutta) amplitude"),
                 ("lift", "N/m", "fluid force across the stream, amplitude"),
                 ("moment_le", "N m/m", "fluid moment about the LE, amplitude"))


def _hinge_responses(model: LinearModel, g: np.ndarray) -> tuple:
    case = model.case
    theta, heave = g[1], g[0]
    reference = theta if abs(theta) > 0 else heave
    pis = case.hinge_pi_k
    out = []
    for h, hinge in enumerate(case.hinges):
        deflection = complex(g[h + 2] - g[h + 1])
        phase = math.degrees(np.angle(deflection / reference)) if deflection != 0 else 0.0
        out.append(HingeResponse(position=hinge.position,
                                 stiffness=float(model.structure.stiffness[h]),
                                 pi_k=float(pis[h]), deflection=deflection,
                                 angle=complex(g[h + 2]), phase_deg=phase))
    return tuple(out)


def actuator_power_direct(model: LinearModel, omega: float, g: np.ndarray,
                          loads: np.ndarray) -> float:
    """Mean actuator power [W/m] from the linearized ``structure.actuator_load``
    (central differences about the straight chain with its steady element
    loads), an independent check of P_fluid + P_damping."""
    layout = model.load_layout
    steady = model.load_matrix.reshape(layout.size, -1) @ model.base.panel_force.ravel()
    f0 = steady[layout.element_forces].reshape(-1, 2)
    m0 = steady[layout.element_moments]
    iw = 1j * omega
    th = g[1:]
    a0 = np.array([0.0, -(omega**2) * g[0]])
    f1 = loads[layout.element_forces].reshape(-1, 2)
    m1 = loads[layout.element_moments]
    h = 1e-6 / max(np.max(np.abs(g)), 1e-300)

    def act(part):
        def at(s):
            force, torque = actuator_load(model.chain, s * part(th), s * part(iw * th),
                                          s * part(-(omega**2) * th), s * part(a0),
                                          f0 + s * part(f1), m0 + s * part(m1))
            return np.array([force[1], torque])
        return (at(h) - at(-h)) / (2.0 * h)

    first = act(np.real) + 1j * act(np.imag)
    return float(_mean(first[0], iw * g[0]) + _mean(first[1], iw * g[1]))


def solve_linear(case, model: LinearModel | None = None, *, wake: str = "convected") -> LinearResult:
    """Small-amplitude harmonic solution of ``case`` about its undeflected
    mean position, at the case's frequency and amplitudes (second-order
    means scale with the amplitude squared; A_star, eta, Ct_prime, Cp_prime
    do not depend on it).  ``model``: a prebuilt :func:`build_model` of the
    same case, to reuse.  A school ([[body]] tables or a [wall]) is
    :func:`flexfin.linear.school_result.solve_school`'s: a
    :class:`SchoolLinearResult` (its totals as ``metrics``, each body in
    ``bodies``; ``model`` a prebuilt ``build_school``)."""
    if is_school(case):
        return solve_school(case, model, wake=wake, stacklevel=5)
    with one_blas_thread():  # small solves: threads only cost
        return _solve_linear(case, model, wake)


def _solve_linear(case, model, wake) -> LinearResult:
    model = build_model(case, wake=wake) if model is None else model
    omega = 2.0 * math.pi * case.motion.frequency
    transfer = fluid_transfer(model, np.array([omega]))
    drive = np.array(drive_amplitudes(case))
    g = coupled_coordinates(model, transfer, drive)[0]
    metrics = {k: float(v[0]) for k, v in response_metrics(model, transfer, g[None]).items()}
    loads = transfer.loads[0] @ g
    layout = model.load_layout
    q = 0.5 * model.density * model.speed**3 * model.chord
    direct = actuator_power_direct(model, omega, g, loads) / q
    info = {"panels": model.n_panels, "wake": type(model.wake).__name__, "Cp_actuator_direct": direct,
            "actuator_identity_error": abs(direct - metrics["Cp_actuator"])}
    hinges = _hinge_responses(model, g)
    out_of_range = range_warnings(metrics["St"], [h.amplitude_deg for h in hinges])
    warn_out_of_range(out_of_range, stacklevel=4)
    return LinearResult(case=case, frequency=case.motion.frequency, metrics=metrics,
                        hinges=hinges, coordinates=g,
                        trailing_edge=complex(g @ model.te_row()),
                        wake_strength=complex(transfer.wake_strength[0] @ g),
                        lift=complex(loads[layout.force.start + 1]),
                        moment_le=complex(loads[layout.moment_le]), info=info,
                        warnings=out_of_range)
