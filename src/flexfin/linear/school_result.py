r"""The harmonic solution of a school and its cycle means
(docs/bodies_linear.md).

Per body b (coefficients over its own chord c_b, q_b = rho U^2 c_b / 2):

* Cp_fluid = Re(g^H P_b g) / 2 / (q_b U), P_b its panels' power matrix;
  Cp (the paper's) = -mean(M_LE theta_0') - mean(F_y y_LE') of its own
  drive; Cp_damping and Cp_actuator as for one body; A, A_star, St,
  Ct_prime, Cp_prime from its own trailing edge.
* Ct: its pressure thrust T_b,p = -mean F_x,b (:mod:`flexfin.linear.school_means`)
  times the ratio r_b = T / T_p of the same body alone (its one-body
  energy-balance thrust over its pressure thrust by the same path): the
  pressure integral converges more slowly with the panels than the energy
  balance (the lone 10 % teardrop at k = 2.87: +5.1, +2.4, +1.6 % at 150,
  300, 600 panels), and r_b takes that discretization error out; for one
  body Ct is the one-body model's.  (Where r_b is outside ``RATIO_RANGE``,
  a motion whose lone thrust is near its change of sign, the lone
  difference T - T_p is added instead.)  ``Ct_pressure`` is T_b,p / q_b.
* Cl_mean = Cl_steady + Cl_2: the base flow's steady lift (zeroth order:
  a body beside another or near a wall has one) and the second-order mean
  lift of its pressure integral; ``Ct_steady`` = -F_x,0 / q_b the base
  flow's steady force along the stream (the panels' discretization drag
  and the bodies' steady interaction; not in Ct, as for one body);
  ``lift`` the complex first-order lift amplitude [N/m].

The school's totals (over q c_ref, c_ref = foil.chord, as ``flexfin run``
of a school): Ct, Cp, Cp_fluid, Cp_actuator, Cp_damping, Ct_pressure,
Cl_mean summed, eta = Ct / Cp, eta_actuator; ``Ct_energy`` the school's
energy balance T U = sum_b P_fluid,b - E (:func:`flexfin.linear.school_flow.wake_energy_flux`),
an independent total (measured within 1 % of Ct where no sheet crosses a
body); Ce_wake = E / (q U).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from flexfin._blas import one_blas_thread
from flexfin._version import __version__
from flexfin.linear.school import SchoolModel, build_school
from flexfin.linear.school_flow import school_coordinates, school_transfer, wake_energy_flux
from flexfin.linear.school_means import school_means
from flexfin.linear.validity import range_warnings, warn_out_of_range
from flexfin.results.netcdf import write_netcdf
from flexfin.results.result import metric_variables

__all__ = ["SchoolLinearResult", "solve_school", "SCHOOL_TOTAL_KEYS", "BODY_KEYS"]

#: The school's totals (:attr:`SchoolLinearResult.metrics`).
SCHOOL_TOTAL_KEYS = ("Ct", "Cp", "eta", "Cp_fluid", "Cp_actuator", "eta_actuator",
                     "Cp_damping", "Ce_wake", "Ct_pressure", "Ct_energy", "Cl_mean")
#: Each body's metrics (:attr:`SchoolLinearResult.bodies`).
BODY_KEYS = ("Ct", "Cp", "eta", "Cp_fluid", "Cp_actuator", "eta_actuator", "A", "A_star",
             "Ct_prime", "Cp_prime", "St", "Cp_damping", "Ce_wake", "Ct_pressure", "Cl_mean",
             "Cl_steady", "Ct_steady", "Cl_amplitude")


def _mean(x, y) -> float:
    return 0.5 * float(np.real(x * np.conj(y)))


def _ratio(top: float, bottom: float) -> float:
    return top / bottom if bottom != 0.0 else math.nan


#: The lone ratio r_b is used where it lies in this range; outside it (a
#: motion whose thrust alone is near its change of sign, where the ratio is
#: ill-conditioned) the lone difference T - T_p is added instead.
RATIO_RANGE = (0.5, 2.0)


@dataclass(frozen=True)
class LoneCorrection:
    """The same body alone: its energy-balance thrust T and pressure thrust
    T_p [N/m] (module docstring)."""

    energy: float
    pressure: float

    @property
    def ratio(self) -> float:
        return self.energy / self.pressure if self.pressure != 0.0 else math.nan

    def apply(self, pressure):
        """The body's thrust from its pressure thrust in the school."""
        if RATIO_RANGE[0] <= self.ratio <= RATIO_RANGE[1]:
            return pressure * self.ratio
        return pressure + (self.energy - self.pressure)


def lone_correction(body_case, wake: str, cache: dict | None = None) -> LoneCorrection:
    """:class:`LoneCorrection` of ``body_case`` alone at the origin."""
    key = (body_case.to_toml(), wake)
    if cache is not None and key in cache:
        return cache[key]
    model = build_school(body_case, wake=wake)  # a plain case: the one foil at the origin
    omega = 2.0 * math.pi * body_case.motion.frequency
    transfer = school_transfer(model, np.array([omega]))
    g = school_coordinates(model, transfer)[0]
    p_fluid = 0.5 * float(np.real(np.conj(g) @ transfer.power[0][0] @ g))
    energy = (p_fluid - wake_energy_flux(model, omega, transfer.wake_strength[0] @ g)) / model.speed
    out = LoneCorrection(energy=energy,
                         pressure=-float(school_means(model, transfer, g).force[0, 0]))
    if cache is not None:
        cache[key] = out
    return out


def _body_metrics(model: SchoolModel, b, transfer, g, omega, thrust, pressure_thrust,
                  mean_force) -> dict:
    """One body's metrics (module docstring), its own chord."""
    i, rho, speed = b.index, model.density, model.speed
    chord = b.chord
    q = 0.5 * rho * speed**2 * chord
    gb = g[b.coords]
    loads = transfer.loads[i][0] @ g
    lay = b.load_layout
    iw = 1j * omega
    p_fluid = 0.5 * float(np.real(np.conj(g) @ transfer.power[i][0] @ g))
    power = -_mean(loads[lay.moment_le], iw * gb[1]) - _mean(loads[lay.force.start + 1], iw * gb[0])
    rel = np.diff(gb[1:])
    p_damp = 0.5 * omega**2 * float(np.sum(b.structure.hinge_damping * np.abs(rel) ** 2))
    te = complex(gb @ model.sens[i].te_y)
    amplitude, rigid = 2.0 * abs(te), 2.0 * abs(gb[0] + chord * gb[1])
    f = omega / (2.0 * math.pi)
    qa = 0.5 * rho * amplitude**2 * f**2 * chord
    strength = complex(transfer.wake_strength[0, i] @ g)
    steady = model.base.flows[i].panel_force.sum(axis=0)
    lift = complex(loads[lay.force.start + 1])
    cp, cp_act = power / (q * speed), (p_fluid + p_damp) / (q * speed)
    ct = thrust / q
    return {"Ct": ct, "Cp": cp, "eta": _ratio(ct, cp), "Cp_fluid": p_fluid / (q * speed),
            "Cp_actuator": cp_act, "eta_actuator": _ratio(ct, cp_act), "A": amplitude,
            "A_star": _ratio(amplitude, rigid), "Ct_prime": _ratio(thrust, qa),
            "Cp_prime": _ratio(power, qa * speed), "St": f * amplitude / speed,
            "Cp_damping": p_damp / (q * speed),
            "Ce_wake": rho * omega * abs(strength) ** 2 / 8.0 / (q * speed),
            "Ct_pressure": pressure_thrust / q,
            "Cl_mean": (steady[1] + mean_force[1]) / q, "Cl_steady": steady[1] / q,
            "Ct_steady": -steady[0] / q, "Cl_amplitude": abs(lift) / q,
            "x": b.rest[0], "y": b.rest[1], "phase_deg": math.degrees(b.phase), "chord": chord,
            "panels": b.n_panels, "lift": lift, "wake_strength": strength, "trailing_edge": te}


def _totals(model: SchoolModel, bodies: list[dict], energy: float, flux: float) -> dict:
    ref, speed = model.chord, model.speed
    q = 0.5 * model.density * speed**2 * ref

    def summed(key):
        return sum(m[key] * m["chord"] for m in bodies) / ref

    out = {key: summed(key) for key in ("Ct", "Cp", "Cp_fluid", "Cp_actuator", "Cp_damping",
                                          "Ct_pressure", "Cl_mean")}
    out["Ct_energy"] = energy / q
    out["Ce_wake"] = flux / (q * speed)
    out["eta"] = _ratio(out["Ct"], out["Cp"])
    out["eta_actuator"] = _ratio(out["Ct"], out["Cp_actuator"])
    return {k: out[k] for k in SCHOOL_TOTAL_KEYS}


@dataclass(frozen=True)
class SchoolLinearResult:
    """Small-amplitude harmonic solution of a school at its frequency."""

    case: object
    frequency: float  # Hz
    metrics: dict  # the school's totals (SCHOOL_TOTAL_KEYS)
    bodies: tuple  # per body: BODY_KEYS, place, phase, complex amplitudes
    coordinates: np.ndarray  # (G,) every body's g_hat
    info: dict = field(default_factory=dict)
    warnings: tuple = ()
    hinges: tuple = ()  # the one-body result's; a school's hinges are per body

    @property
    def reduced_frequency(self) -> float:
        return self.frequency * self.case.foil.chord / self.case.fluid.speed

    def body_metrics(self) -> list[dict]:
        """Each body's real-valued entries (what --json lists)."""
        return [{k: v for k, v in b.items() if not isinstance(v, complex)} for b in self.bodies]

    def to_dataset(self) -> xr.Dataset:
        """The totals as 0-d variables, each body's metrics and complex
        amplitudes (real/imag) on a ``body`` dimension."""
        data = dict(metric_variables(self.metrics))
        for name in data:
            data[name][2]["cell_methods"] = "time: mean (harmonic, second order)"
        for key in BODY_KEYS + ("x", "y", "phase_deg", "chord"):
            data[f"body_{key}"] = ("body", [b[key] for b in self.bodies],
                                   {"units": _BODY_UNITS.get(key, "1"),
                                    "long_name": f"each body's {key}"})
        for key, unit in (("lift", "N/m"), ("wake_strength", "m^2/s"), ("trailing_edge", "m")):
            values = np.array([b[key] for b in self.bodies])
            for part, x in (("real", values.real), ("imag", values.imag)):
                meaning = f"each body's {key} amplitude, {part} part"
                data[f"body_{key}_{part}"] = ("body", x, {"units": unit, "long_name": meaning})
        attrs = {"flexfin_version": __version__,
                 "model": "linear frequency-domain, several bodies (flexfin.linear)",
                 "convention": "q(t) = Re(q_hat exp(i omega t))",
                 "thrust": "school: energy balance; each body: pressure integral, shared "
                           "(docs/bodies_linear.md)",
                 "frequency": self.frequency, "reduced_frequency": self.reduced_frequency,
                 "n_bodies": len(self.bodies), "case_toml": self.case.to_toml(),
                 "warnings": "\n".join(self.warnings)}
        if self.case.wall is not None:
            attrs["wall_y"] = self.case.wall.y
        attrs.update({k: v for k, v in self.info.items() if isinstance(v, (int, float, str))})
        return xr.Dataset(data, attrs=attrs)

    def to_netcdf(self, path) -> None:
        write_netcdf(self.to_dataset(), path)


_BODY_UNITS = {"A": "m", "x": "m", "y": "m", "phase_deg": "deg", "chord": "m"}


def solve_school(case, model: SchoolModel | None = None, *, wake: str = "convected",
                 ratios: dict | None = None, stacklevel: int = 4) -> SchoolLinearResult:
    """Small-amplitude harmonic solution of a school ([[body]] tables, a
    [wall]) about its bodies' places at rest, at the case's frequency
    (``ratios``: a dict that keeps the lone bodies' :func:`lone_correction` from
    one call to the next; ``stacklevel``: the caller's frame for the range
    warnings)."""
    with one_blas_thread():
        return _solve_school(case, model, wake, {} if ratios is None else ratios, stacklevel)


def _solve_school(case, model, wake, ratios, stacklevel) -> SchoolLinearResult:
    model = build_school(case, wake=wake) if model is None else model
    omega = 2.0 * math.pi * case.motion.frequency
    transfer = school_transfer(model, np.array([omega]))
    g = school_coordinates(model, transfer)[0]
    p_fluid = sum(0.5 * float(np.real(np.conj(g) @ p[0] @ g)) for p in transfer.power)
    flux = wake_energy_flux(model, omega, transfer.wake_strength[0] @ g)
    total = (p_fluid - flux) / model.speed
    means = school_means(model, transfer, g)
    pressure = -means.force[:, 0]
    thrust = np.array([lone_correction(b.case, wake, ratios).apply(pressure[b.index])
                       for b in model.bodies])
    bodies = [_body_metrics(model, b, transfer, g, omega, thrust[b.index], pressure[b.index],
                            means.force[b.index]) for b in model.bodies]
    warnings = []
    for i, m in enumerate(bodies):
        warnings += [f"body[{i}]: {w}" for w in range_warnings(m["St"], [])]
    warn_out_of_range(warnings, stacklevel=stacklevel)
    info = {"n_bodies": len(bodies), "panels": sum(b.n_panels for b in model.bodies),
            "wake": type(model.wakes[0].model).__name__,
            "thrust_pressure_sum_over_energy": _ratio(float(pressure.sum()), total)}
    return SchoolLinearResult(case=case, frequency=case.motion.frequency,
                              metrics=_totals(model, bodies, total, flux), bodies=tuple(bodies),
                              coordinates=g, info=info, warnings=tuple(warnings))
