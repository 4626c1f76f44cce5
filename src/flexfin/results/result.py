"""The result layout: what one simulation gives and how it is stored.

A :class:`Result` holds

* ``metrics``: the cycle-averaged coefficients, keys :data:`METRIC_KEYS`
  (docs/theory.md, Sec. 3; computed by :mod:`flexfin.results.metrics`);
* ``info``: run facts, at least :data:`INFO_KEYS`;
* ``dataset``: an xarray Dataset of time histories (dimension ``time``,
  one row per fluid step) and the final body and wake geometry, built by
  :func:`history_dataset`.

On disk a result is one NetCDF-4 file (:mod:`flexfin.results.netcdf`): the dataset, with
each metric as attribute ``metric_<key>`` and ``info`` as the JSON string
attribute ``info_json``. :func:`read_summary` reads only those attributes
(a sweep asks that of every finished case).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flexfin._version import __version__
from flexfin.results.netcdf import open_netcdf, read_attributes, write_netcdf

if TYPE_CHECKING:
    import xarray as xr

# numpy and xarray are imported where used: a sweep's worker process imports
# this module (for the key lists) before it sets its thread counts, which
# must happen before numpy loads.

METRIC_KEYS = ("Ct", "Cp", "eta", "Cp_fluid", "Cp_actuator", "eta_actuator",
               "A", "A_star", "Ct_prime", "Cp_prime", "St")
"""The cycle-averaged coefficients of a run, in the order they are printed."""

CORRECTED_KEYS = ("Ct_corrected", "eta_corrected")
"""The time-domain run's thrust and efficiency with the steady
discretization drag added back (:func:`flexfin.results.metrics.corrected_thrust`),
printed after :data:`METRIC_KEYS`. The linear model does not report them."""

INFO_KEYS = ("cycles", "steps", "fsi_iterations_mean", "wall_time_s")
"""Run facts that ``flexfin run --json`` prints after the metrics."""


@dataclass
class Result:
    """One simulation's outcome.

    metrics : coefficients (floats), keys :data:`METRIC_KEYS`.
    info : run facts: cycles, steps, fsi_iterations_mean, wall_time_s, ...
    dataset : time histories and final body/wake geometry.
    """

    metrics: dict[str, float]
    info: dict[str, float]
    dataset: xr.Dataset = field(repr=False)

    def summary(self) -> dict[str, float]:
        """Every metric, then the run facts of :data:`INFO_KEYS` (NaN when
        unknown), as one flat dict: what ``flexfin run --json`` prints."""
        out = {key: float(value) for key, value in self.metrics.items()}
        for key in INFO_KEYS:
            out[key] = self.info.get(key, math.nan)
        return out

    def last_cycle(self) -> xr.Dataset:
        """The Dataset over the last full cycle, the steps_per_cycle rows
        from t = k T (the cycle the metrics average over, :func:`last_cycles`); variables
        without a ``time`` dimension are kept whole. The whole record when
        the run is shorter than one cycle."""
        ds = self.dataset
        return ds.isel(time=last_cycles(ds)) if "time" in ds.dims else ds

    def to_netcdf(self, path: str | os.PathLike) -> Path:
        """Write the dataset (metrics and info in its attributes) to ``path``,
        under a temporary name first so a crash never leaves a corrupt file
        (:func:`flexfin.results.netcdf.write_netcdf`)."""
        ds = self.dataset.copy()
        # As metric_<key>: the names Ct and Cp are the coefficients' time series.
        ds = ds.assign(metric_variables(self.metrics, prefix="metric_"))
        ds.attrs.update({f"metric_{k}": float(v) for k, v in self.metrics.items()})
        ds.attrs["info_json"] = json.dumps(self.info)
        return write_netcdf(ds, path)


def open_result(path: str | os.PathLike) -> Result:
    """Read a Result written by :meth:`Result.to_netcdf`."""
    ds = open_netcdf(path)
    metrics = {k[len("metric_"):]: float(v) for k, v in ds.attrs.items() if k.startswith("metric_")}
    info = json.loads(ds.attrs.get("info_json", "{}"))
    return Result(metrics=metrics, info=info, dataset=ds)


def read_summary(path: str | os.PathLike, case_id: str | None = None) -> dict[str, float] | None:
    """Metrics and numeric run facts of a result file, from its attributes
    alone; None if the file does not exist, does not open or holds no
    metrics (a finished case is one whose file opens with its metrics).

    ``case_id``: the case the file must hold (a sweep's or an optimizer's
    case file, named by its id): a file whose stored ``sweep_case_id`` is
    another (a file copied over another, a plain run's result) is None too,
    so that its case runs again.
    """
    path = Path(path)
    if not path.is_file():
        return None
    import numpy as np

    try:
        attrs = read_attributes(path)  # attributes only: far cheaper than the Dataset
    except Exception:  # any unreadable file is simply not finished
        return None
    if "metric_Ct" not in attrs:
        return None
    if case_id is not None and _text(attrs.get("sweep_case_id")) != case_id:
        return None
    out = {key[len("metric_"):]: float(np.asarray(value, dtype=float).ravel()[0])
           for key, value in attrs.items() if key.startswith("metric_")}
    info = attrs.get("info_json", "{}")
    if isinstance(info, bytes):
        info = info.decode("utf-8")
    try:
        for key, value in json.loads(str(info)).items():
            # A flag (info["periodic"]) as 1.0 / 0.0: a sweep's Dataset then
            # shows which cases reached max_cycles without settling.
            if isinstance(value, (int, float)):
                out[key] = float(value)
    except ValueError:
        pass
    return out


def read_text_attribute(path: str | os.PathLike, name: str) -> str | None:
    """The string attribute ``name`` of a result file, read from its
    attributes alone (as :func:`read_summary`); None if the file does not
    open or has no such attribute."""
    try:
        value = read_attributes(path).get(name)
    except Exception:  # any unreadable file: no attribute
        return None
    if value is None:
        return None
    text = _text(value)
    return text if text is not None else str(value)


def _text(value: Any) -> str | None:
    """A string attribute as str (a file written by another library may
    hold bytes)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value if isinstance(value, str) else None


# --------------------------------------------------------------------------
# Reading the time histories
# --------------------------------------------------------------------------

def period(ds: xr.Dataset) -> float | None:
    """The flapping period T = 1/f (s) from the dataset's attributes, if known."""
    if "period" in ds.attrs:
        return float(ds.attrs["period"])
    if "frequency" in ds.attrs and float(ds.attrs["frequency"]) > 0:
        return 1.0 / float(ds.attrs["frequency"])
    return None


def last_cycles(ds: xr.Dataset, cycles: int = 1) -> slice:
    """Index window of the last ``cycles`` full cycles of the ``time``
    dimension, each from t = k T to (k + 1) T (a run stops at a cycle's
    end, so for ``cycles = 1`` this is the cycle its metrics average over);
    the whole record when it is shorter than one cycle."""
    n = ds.sizes["time"]
    spc = int(ds.attrs.get("steps_per_cycle", n)) or n
    full = n // spc
    if full == 0:
        return slice(0, n)
    take = min(cycles, full)
    return slice((full - take) * spc, full * spc)


# --------------------------------------------------------------------------
# Building the dataset of a run
# --------------------------------------------------------------------------

#: Units and long names of a free swimmer's metrics
#: (:func:`flexfin.results.metrics.swimming`; its Ct, Cp, eta are on the
#: mean swimming speed U_s).
SWIM_META = {
    "swim_speed": ("m/s", "swimming speed U_s, the mean of U(t) over the last cycle"),
    "swim_speed_ripple": ("1", "peak-to-peak U(t) over U_s in the last cycle"),
    "St_swim": ("1", "Strouhal number f A / U_s"),
    "k_swim": ("1", "reduced frequency f c / U_s"),
    "cost_of_transport": ("J/(kg m)", "mean actuator power / (M U_s), M the body's and "
                          "the foil's mass"),
    "cost_of_transport_star": ("1", "cost of transport over U_s^2 / c"),
    "Cd_body": ("1", "the body's mean drag D / (rho U_s^2 c / 2)"),
    "Cp_wake": ("1", "power left in the wake, mean(P_fluid - U T) / (rho U_s^3 c / 2)"),
    "Cp_drag": ("1", "power the body's drag takes, mean(D U) / (rho U_s^3 c / 2)"),
    "Re_swim": ("1", "Reynolds number U_s c / nu"),
}

#: Units and long names of the skin friction's metrics ([solver] skin_friction).
FRICTION_META = {
    "Cd_friction": ("1", "skin-friction drag D_f / (rho U^2 c / 2), > 0 is drag"),
    "Cp_friction": ("1", "power the body spends against the wall shear, / (rho U^3 c / 2)"),
    "Ct_net": ("1", "net thrust Ct - Cd_friction"),
    "Cp_net": ("1", "power with friction Cp + Cp_friction"),
    "eta_net": ("1", "net efficiency Ct_net / Cp_net"),
}

_METRIC_META = {
    "Ct": ("1", "thrust coefficient T / (rho U^2 c / 2)"),
    "Cp": ("1", "power coefficient, the paper's P (fluid moment about the LE x LE rate)"),
    "eta": ("1", "propulsive efficiency Ct / Cp (the paper's)"),
    "Cp_fluid": ("1", "coefficient of the power delivered to the fluid"),
    "Cp_actuator": ("1", "coefficient of the actuator's power (inertia and damping included)"),
    "eta_actuator": ("1", "energy efficiency Ct / Cp_actuator"),
    "A": ("m", "trailing-edge peak-to-peak amplitude"),
    "A_star": ("1", "A over the same foil's made rigid"),
    "Ct_prime": ("1", "thrust coefficient T / (rho A^2 f^2 c / 2)"),
    "Cp_prime": ("1", "power coefficient P / (rho U A^2 f^2 c / 2)"),
    "St": ("1", "Strouhal number f A / U"),
    "Cp_damping": ("1", "coefficient of the power dissipated by the hinge dampers"),
    "Ce_wake": ("1", "coefficient of the kinetic-energy flux left in the wake"),
    "Ct_corrected": ("1", "Ct + Cd_discretization: the thrust with the section's steady "
                          "panel drag at rest added back"),
    "eta_corrected": ("1", "Ct_corrected / Cp"),
    **FRICTION_META,
    "Cl_peak": ("1", "a ramp-hold's largest lift coefficient L / (rho U^2 c / 2)"),
    "tau_Cl_peak": ("1", "a ramp-hold's convective time t U / c of Cl_peak"),
    "Cl_hold": ("1", ("a ramp-hold's mean lift coefficient over the hold (from half a "
                      "convective time after the ramp's end)")),
    "Ct_hold": ("1", "a ramp-hold's mean thrust coefficient over the hold"),
    "Cm_hold": ("1", ("a ramp-hold's mean leading-edge moment coefficient "
                      "M / (rho U^2 c^2 / 2) over the hold")),
    **SWIM_META,
}


#: Units and long names of the run facts (``info``) that a sweep's Dataset
#: holds as variables.
_INFO_META = {
    "cycles": ("1", "motion cycles run (steps / steps_per_cycle)"),
    "steps": ("1", "fluid time steps run"),
    "fsi_iterations_mean": ("1", "coupling evaluations per step, mean"),
    "fsi_fallback_steps": ("1", "steps where the Aitken scheme took over from IQN-ILS"),
    "periodic": ("1", "1 if the run settled within periodic_tolerance before max_cycles, else 0"),
    "Cl_mean": ("1", "the last cycle's mean lift coefficient L / (rho U^2 c / 2)"),
    "panels": ("1", "body panels used"),
    "Cd_discretization": ("1", "steady drag coefficient of the discretized section at rest"),
    "wall_time_s": ("s", "wall-clock time of the run"),
}


def variable_meta(key: str) -> tuple[str, str] | None:
    """(units, long_name) of a metric or run fact by its key (the linear
    model's ``deflection_amplitude_<i>`` and ``deflection_phase_deg_<i>``
    included); None for a key this table does not know."""
    if key in _METRIC_META:
        return _METRIC_META[key]
    if key in _INFO_META:
        return _INFO_META[key]
    for prefix, units, name in (("deflection_amplitude_", "rad", "deflection amplitude of hinge"),
                                ("deflection_phase_deg_", "deg",
                                 "phase against the drive of the deflection of hinge")):
        if key.startswith(prefix) and key[len(prefix):].isdigit():
            return units, f"{name} {key[len(prefix):]}"
    return None


def metric_variables(metrics: Mapping[str, float], prefix: str = "") -> dict[str, tuple]:
    """The metrics as 0-d variables ``<prefix><key>`` with units and long
    names (what a result file holds besides the ``metric_<key>``
    attributes, with ``prefix`` "metric_")."""
    out = {}
    for key, value in metrics.items():
        units, name = _METRIC_META.get(key, ("1", key))
        out[prefix + key] = ((), float(value), {"units": units, "long_name": name,
                                                   "cell_methods": "time: mean (last cycle)"})
    return out


def _coefficient_variables(rec, attrs: Mapping[str, Any]) -> dict[str, tuple]:
    """Ct(t), Cl(t), Cp(t): thrust and lift over q c = rho U^2 c / 2, the
    power (the paper's) over q U c, from the run's ``density`` [kg/m^3],
    ``speed`` [m/s] and ``chord`` [m] attributes; none where one is missing."""
    try:
        rho, speed, chord = (float(attrs[k]) for k in ("density", "speed", "chord"))
    except (KeyError, TypeError, ValueError):
        return {}
    q = 0.5 * rho * speed**2 * chord  # [N/m]
    if not q > 0:
        return {}
    return {
        "Ct": ("time", -rec.force[:, 0] / q, {"units": "1", "long_name":
               "thrust coefficient T(t) / (rho U^2 c / 2)"}),
        "Cl": ("time", rec.force[:, 1] / q, {"units": "1", "long_name":
               "lift coefficient L(t) / (rho U^2 c / 2)"}),
        "Cp": ("time", rec.power / (q * speed), {"units": "1", "long_name":
               "power coefficient P(t) / (rho U^3 c / 2), the paper's input power"}),
    }


def _history_variables(rec) -> dict[str, tuple]:
    """The time-history variables of a run record (:class:`flexfin.simulation.record.Record`)."""
    import numpy as np

    theta = rec.theta

    def var(dims, values, units, name):
        return dims, values, {"units": units, "long_name": name}

    t = "time"
    return {
        "theta": var((t, "element"), theta, "rad", "element orientation (counterclockwise)"),
        "hinge_deflection": var((t, "hinge"), np.diff(theta, axis=1), "rad",
                                "angle of each element relative to the one ahead"),
        "thrust": var(t, -rec.force[:, 0], "N/m", "fluid force against the stream"),
        "lift": var(t, rec.force[:, 1], "N/m", "fluid force across the stream (up)"),
        "moment_le": var(t, rec.moment_le, "N m/m", "fluid moment about the LE (ccw)"),
        "power": var(t, rec.power, "W/m", "input power (the paper's definition)"),
        "power_fluid": var(t, rec.power_fluid, "W/m", "power delivered to the fluid"),
        "power_actuator": var(t, rec.power_actuator, "W/m",
                              "power of the actuator driving the leading element"),
        "power_damping": var(t, rec.power_damping, "W/m", "power dissipated by hinge dampers"),
        "te_x": var(t, rec.te[:, 0], "m", "trailing-edge x"),
        "te_y": var(t, rec.te[:, 1], "m", "trailing-edge y"),
        "bound_circulation": var(t, rec.bound_circulation, "m^2/s", "circulation about the foil"),
        "wake_circulation": var(t, rec.wake_circulation, "m^2/s", "circulation of the shed wake"),
        "fsi_iterations": var(t, rec.fsi_iterations, "1",
                              "fluid-structure coupling iterations of the step"),
        **({} if getattr(rec, "speed", None) is None else {
            "U": var(t, rec.speed, "m/s", "swimming speed U(t) (the stream past the foil)")}),
        **({} if getattr(rec, "friction_force", None) is None else {
            "friction_drag": var(t, rec.friction_force[:, 0], "N/m",
                                 "wall shear's force along the stream (drag)"),
            "friction_lift": var(t, rec.friction_force[:, 1], "N/m",
                                 "wall shear's force across the stream (up)"),
            "power_friction": var(t, rec.power_friction, "W/m",
                                  "power the body spends against the wall shear")}),
    }


def _bending_variables(theta, breakpoints, chord: float, stiffness) -> dict[str, tuple]:
    """How a flexible foil bends (:mod:`flexfin.structure.bending`): the chord line's
    deflection w on the ``chord_x`` grid (every 0.05 c and every joint),
    each hinge's discrete curvature and, with ``stiffness``, the springs'
    bending energy."""
    from flexfin.structure import bending

    grid = bending.chord_grid(breakpoints)
    out = {
        "deflection": (("time", "chord_x"), bending.deflection(theta, breakpoints, chord, grid),
                       {"units": "m", "long_name": "chord-line deflection normal to the "
                        "driven element's chord line (ccw positive)"}),
        "curvature": (("time", "hinge"), bending.hinge_curvature(theta, breakpoints, chord),
                      {"units": "1/m", "long_name": "discrete curvature: hinge angle over the "
                       "hinge's share of the chord"}),
    }
    if stiffness is not None:
        out["bending_energy"] = ("time", bending.bending_energy(theta, stiffness),
                                 {"units": "J/m", "long_name": "energy stored in the hinge "
                                  "springs, sum of k_i phi_i^2 / 2"})
    return out


def history_dataset(rec, body, wake, attrs: Mapping[str, Any],
                    breakpoints=None, stiffness=None) -> xr.Dataset:
    """The Dataset of a run: the record's histories, the final body outline
    (``body_node``) and wake (``wake_node``, ``wake_panel``), and ``attrs``
    (chord, frequency, speed, density (the fluid's), steps_per_cycle,
    n_elements, case_toml) with ``flexfin_version`` and CF-style
    ``Conventions``, ``title`` and ``history`` added. ``breakpoints``: the
    elements' ends in x/c, [0, lambda_1, ..., 1], for the ``element`` and
    ``hinge`` coordinates. A flexible foil (a hinge or more) also gets
    ``deflection`` (time, ``chord_x``), ``curvature`` (time, hinge) and,
    given the hinges' ``stiffness`` k_i (N m/rad), ``bending_energy``."""
    import datetime

    import xarray as xr

    data = _history_variables(rec)
    data.update(_coefficient_variables(rec, attrs))
    if body is not None:
        data["body_x"] = ("body_node", body.nodes[:, 0], {"units": "m", "long_name": "final body outline x"})
        data["body_y"] = ("body_node", body.nodes[:, 1], {"units": "m", "long_name": "final body outline y"})
    if wake is not None:
        m = wake.n_nodes
        data["wake_x"] = ("wake_node", wake.nodes[:m, 0], {"units": "m", "long_name": "final wake node x"})
        data["wake_y"] = ("wake_node", wake.nodes[:m, 1], {"units": "m", "long_name": "final wake node y"})
        data["wake_mu"] = ("wake_panel", wake.mu[: m - 1],
                           {"units": "m^2/s", "long_name": "wake panel doublet strength"})
    coords = {"time": ("time", rec.time, {"units": "s", "long_name": "time", "axis": "T"})}
    if breakpoints is not None:
        coords["element"] = ("element", breakpoints[:-1],
                             {"units": "1", "long_name": "x/c of the element's leading joint"})
        coords["hinge"] = ("hinge", breakpoints[1:-1], {"units": "1", "long_name": "x/c of the hinge"})
        if len(breakpoints) > 2:
            chord = float(attrs.get("chord", 1.0))
            from flexfin.structure.bending import chord_grid

            data.update(_bending_variables(rec.theta, breakpoints, chord, stiffness))
            coords["chord_x"] = ("chord_x", chord_grid(breakpoints),
                                 {"units": "1", "long_name": "x/c along the undeformed chord "
                                  "line (arclength over chord)"})
    stamp = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    meta = {"Conventions": "CF-1.10", "title": "flexfin run: a flapping foil in potential flow",
            "history": f"{stamp}: flexfin {__version__}", "flexfin_version": __version__}
    return xr.Dataset(data, coords=coords, attrs={**meta, **attrs})


def _padded(arrays, width: int):
    """(len(arrays), width) rows of the 1-D ``arrays``, NaN past each's end."""
    import numpy as np

    out = np.full((len(arrays), width), np.nan)
    for i, a in enumerate(arrays):
        out[i, : a.size] = a
    return out


def _school_hinges(records, hinges) -> dict[str, Any]:
    """``hinge_deflection`` (time, body, ``body_hinge``) [rad], theta_e -
    theta_{e-1} at each hinge of each body (ccw), and ``hinge_position``
    (body, ``body_hinge``) [x/c]; NaN past a body's last hinge (a rigid
    body has none)."""
    import numpy as np

    width = max(len(h) for h in hinges)
    deflection = np.full((records[0].time.size, len(records), width), np.nan)
    for b, rec in enumerate(records):
        deflection[:, b, : rec.theta.shape[1] - 1] = np.diff(rec.theta, axis=1)
    positions = _padded([np.asarray(h, dtype=float) for h in hinges], width)
    return {"hinge_deflection": (("time", "body", "body_hinge"), deflection,
                                 {"units": "rad", "long_name": "hinge deflection "
                                  "theta_e - theta_(e-1) (ccw), each body"}),
            "hinge_position": (("body", "body_hinge"), positions,
                               {"units": "1", "long_name": "x/c of the body's hinge"})}


def school_dataset(records, bodies, wakes, attrs: Mapping[str, Any], *, chords, rest,
                   phase_deg, hinges=None) -> xr.Dataset:
    """The Dataset of a school's run (several bodies, docs/bodies.md):
    each body's histories on (``time``, ``body``), the same names and units
    as one body's (:func:`history_dataset`: thrust, lift, moment_le (about
    the body's own leading edge), power, power_fluid, power_actuator, te_x,
    te_y, bound_circulation, wake_circulation) with Ct, Cl, Cp over each
    body's own chord; the school's ``thrust_total`` and ``power_total``
    (time); the final outlines and wakes on (``body``, ``body_node``) and
    (``body``, ``wake_node``), NaN past a shorter one's end; the bodies'
    ``chord``, ``x_rest``, ``y_rest``, ``phase_deg`` on ``body``.  Where a
    body has hinges (``hinges``: each body's hinge positions x/c, LE to TE),
    :func:`_school_hinges` adds their deflections."""
    import datetime

    import numpy as np
    import xarray as xr

    def stack(get):
        return np.stack([get(r) for r in records], axis=1)

    def var(dims, values, units, name):
        return dims, values, {"units": units, "long_name": name}

    tb = ("time", "body")
    rho, speed = float(attrs["density"]), float(attrs["speed"])
    q = 0.5 * rho * speed**2 * np.asarray(chords)[None, :]
    thrust, lift, power = stack(lambda r: -r.force[:, 0]), stack(lambda r: r.force[:, 1]), \
        stack(lambda r: r.power)
    data = {
        "thrust": var(tb, thrust, "N/m", "fluid force against the stream, each body"),
        "lift": var(tb, lift, "N/m", "fluid force across the stream (up), each body"),
        "moment_le": var(tb, stack(lambda r: r.moment_le), "N m/m",
                         "fluid moment about the body's LE (ccw)"),
        "power": var(tb, power, "W/m", "input power (the paper's definition), each body"),
        "power_fluid": var(tb, stack(lambda r: r.power_fluid), "W/m",
                           "power delivered to the fluid, each body"),
        "power_actuator": var(tb, stack(lambda r: r.power_actuator), "W/m",
                              "power of the actuator driving the body"),
        "theta": var(tb, stack(lambda r: r.theta[:, 0]), "rad", "body orientation (ccw)"),
        "te_x": var(tb, stack(lambda r: r.te[:, 0]), "m", "trailing-edge x"),
        "te_y": var(tb, stack(lambda r: r.te[:, 1]), "m", "trailing-edge y"),
        "bound_circulation": var(tb, stack(lambda r: r.bound_circulation), "m^2/s",
                                 "circulation about the body"),
        "wake_circulation": var(tb, stack(lambda r: r.wake_circulation), "m^2/s",
                                "circulation of the body's shed wake"),
        "Ct": var(tb, thrust / q, "1", "thrust coefficient T(t) / (rho U^2 c_b / 2)"),
        "Cl": var(tb, lift / q, "1", "lift coefficient L(t) / (rho U^2 c_b / 2)"),
        "Cp": var(tb, power / (q * speed), "1", "power coefficient P(t) / (rho U^3 c_b / 2)"),
        "thrust_total": var("time", thrust.sum(axis=1), "N/m", "the school's thrust"),
        "power_total": var("time", power.sum(axis=1), "W/m", "the school's input power"),
        "chord": var("body", np.asarray(chords, dtype=float), "m", "the body's chord"),
        "x_rest": var("body", rest[:, 0], "m", "the body's leading edge at rest, x"),
        "y_rest": var("body", rest[:, 1], "m", "the body's leading edge at rest, y"),
        "phase_deg": var("body", phase_deg, "deg", "the body's phase lead"),
    }
    if hinges is not None and any(len(h) for h in hinges):
        data.update(_school_hinges(records, hinges))
    if bodies is not None:
        width = max(b.nodes.shape[0] for b in bodies)
        for axis, name in ((0, "x"), (1, "y")):
            data[f"body_{name}"] = var(("body", "body_node"),
                                       _padded([b.nodes[:, axis] for b in bodies], width),
                                       "m", f"final body outline {name}")
    if wakes is not None:
        width = max(w.n_nodes for w in wakes)
        for axis, name in ((0, "x"), (1, "y")):
            data[f"wake_{name}"] = var(("body", "wake_node"),
                                       _padded([w.nodes[: w.n_nodes, axis] for w in wakes],
                                               width), "m", f"final wake node {name}")
        data["wake_mu"] = var(("body", "wake_panel"),
                              _padded([w.mu[: w.n_nodes - 1] for w in wakes], width - 1),
                              "m^2/s", "wake panel doublet strength")
    coords = {"time": ("time", records[0].time, {"units": "s", "long_name": "time", "axis": "T"}),
              "body": ("body", np.arange(len(records)), {"long_name": "body index ([[body]])"})}
    stamp = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    meta = {"Conventions": "CF-1.10", "title": "flexfin run: a school of flapping foils",
            "history": f"{stamp}: flexfin {__version__}", "flexfin_version": __version__}
    return xr.Dataset(data, coords=coords, attrs={**meta, **attrs})
