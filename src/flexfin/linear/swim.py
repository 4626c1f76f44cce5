r"""The linear model's small-amplitude swimming speed of a free swimmer ([swim]).

A free swimmer settles where the cycle mean of the force its foil passes
to the body equals the body's drag (docs/swimming.md, (S1)): over a
periodic cycle the foil's own inertia averages out and mean F_x = T.  To
second order in the amplitude the speed's ripple is a second-order
fluctuation about a constant U_s, so the mean thrust is that of the foil
held in a stream of U_s, and the swimming speed solves

    T_lin(U) = D(U),     T_lin(U) = Ct_lin(k) rho U^2 c / 2,   k = f c / U,     (L1)

Ct_lin the linear model's mean thrust (energy balance, docs/linear.md) at
the case's kinematics, frequency, chain and panels, held at U; D the drag
law of ``[swim]`` (:class:`flexfin.structure.swimmer.Swimmer`).  The search
works in the dimensionless excess

    e(k) = Ct_lin(k) - D(U) / (rho U^2 c / 2),

positive where the thrust wins (the swimmer speeds up); with
``panel_drag`` the time domain's steady panel drag Cd_disc is taken off
Ct_lin too (:func:`linear_swim`).

Reuse.  The flow about the fixed body is linear in U, so one model built
at U_0 = f c (k = 1) serves every speed (:meth:`LinearModel.at_speed`: the
same LU factors and wake geometry, the steady quantities rescaled); an
evaluation of e(k) is one back-substitution at one frequency and an
n x n solve, about 1.4 ms at 150 panels.  The convected wake's
panels must resolve the highest k asked for, so the range
``REDUCED_FREQUENCY`` = [1e-3, 50] of the case limits is cut into bands
(``BANDS``: k <= 4, 4-12, 12-50), each with its own model, built when
first needed.

Root.  The scan points are k = 4 / 1.5^j below 4 and 4 x 1.5^j above it
(both ends of the range included).  From k = 4 (band 1):

* e(4) > 0: down in k (up in speed) to the first point with e <= 0: the
  speed a swimmer reaches accelerating from k = 4;
* e(4) <= 0: up in k (down in speed) to the first point with e > 0
  (the slow swimmer's side); where the drag wins up to k = 50, down from
  k = 4 for a speed range where the thrust wins and its fast end;

then ``scipy.optimize.brentq`` in ln k on that bracket (relative
tolerance 1e-10 in U), with the model of the bracket's upper band.  Every
bracket has e > 0 on its slow side and e <= 0 on its fast side: the root
is a stable speed (a swimmer a little slower speeds up).

No root.  ``drag = "none"`` has nothing to balance the thrust; a drag
above the linear thrust at every scanned speed, or a thrust above the drag
down to k = 1e-3 (U = 1000 f c), has no speed in the model's range:
:class:`NoSwimSpeedError` (a :class:`NotLinearizableError`, hence a
CaseError: one line naming ``swim.drag``, ``swim.drag_coefficient`` or, for
the laminar law, ``swim.wetted_area_ratio``), never a NaN.

Measured (docs/swimming.md, "The linear model's speed"; 2-core machine
under load ~4): the solve, model build included, takes 46 ms for the
one-hinge example at 150 panels, 56 ms for a plate at 300 panels, about
0.2 s where the root lies above k = 4 (a second model) or where none
exists (the whole scan).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from flexfin._blas import one_blas_thread
from flexfin._version import __version__
from flexfin.case.limits import REDUCED_FREQUENCY
from flexfin.errors import CaseError, LinearRangeWarning, clip
from flexfin.fluid.discretization import panel_count, steady_drag_coefficient
from flexfin.linear.fluid import fluid_transfer
from flexfin.linear.model import LinearModel, NotLinearizableError, build_model, drive_amplitudes
from flexfin.linear.response import (
    LinearResult,
    _solve_linear,
    coupled_coordinates,
    response_metrics,
)
from flexfin.results.metrics import SWIM_KEYS, swimming
from flexfin.results.netcdf import write_netcdf
from flexfin.results.result import metric_variables
from flexfin.structure.swimmer import Swimmer

__all__ = ["BANDS", "FALLBACK_K", "SCAN_RATIO", "UNDEFINED", "LinearSwim", "NoSwimSpeedError",
           "held_case", "linear_swim", "swim_start"]

#: Upper k = f c / U of each band of the search; each band's model resolves
#: its top (the convected wake's panels per wavelength), the last is the
#: case limits' largest k.
BANDS = (4.0, 12.0, REDUCED_FREQUENCY[1])
#: Ratio of neighbouring k of the scan.
SCAN_RATIO = 1.5
#: The start speed's k = f c / U where the linear model gives no speed.
FALLBACK_K = 1.0
#: Relative tolerance of brentq on k (hence on U_s).
K_TOLERANCE = 1e-10

#: The swimmer's metrics the linear model does not define, with the reason.
UNDEFINED = {
    "swim_speed_ripple": "n/a (second order in the amplitude: the linear model gives means)",
}


class NoSwimSpeedError(NotLinearizableError):
    """A [swim] case whose linear mean thrust meets its drag at no speed
    in the model's range (the message says which side wins)."""


def _fixed_structure(case) -> dict:
    """Updates that keep the chain of ``case`` when its speed changes: a
    [beam] given by S = EI / (rho U^2 c^3) is given by its EI at the case's
    speed instead (the chain the time domain builds for it)."""
    beam = case.beam
    if beam is None or beam.EI is not None:
        return {}
    return {"beam.S": None,
            "beam.EI": beam.ei_start(case.fluid.density, case.fluid.speed, case.foil.chord)}


def held_case(case, speed: float, panels: int | None = None):
    """The foil of the [swim] ``case`` held in a stream of ``speed`` [m/s]:
    no [swim], ``fluid.speed`` = speed, ``foil.panels`` fixed to ``panels``
    (default :func:`panel_count` of the case as given, which judges "auto"
    at its start speed, or at k = 1 from rest) and the same chain."""
    panels = panel_count(case) if panels is None else panels
    return case.with_updates({"swim": None, "fluid.speed": float(speed), "foil.panels": panels,
                              **_fixed_structure(case)})


@dataclass
class _Search:
    """The excess e(k) of (L1) over the bands, each band's model built once."""

    case: object
    wake: str
    panels: int
    panel_drag: float = 0.0  # Cd_disc taken off the thrust coefficient (0: none)
    reference: object = None  # the held case at U_0 = f c
    models: dict = field(default_factory=dict)
    swimmer: Swimmer | None = None
    evaluations: int = 0

    def __post_init__(self):
        self.u0 = self.case.motion.frequency * self.case.foil.chord  # U at k = 1 [m/s]
        self.omega = 2.0 * math.pi * self.case.motion.frequency
        self.reference = held_case(self.case, self.u0, self.panels)
        self.drive = np.array(drive_amplitudes(self.case))

    def band(self, k: float) -> int:
        return next(i for i, top in enumerate(BANDS) if k <= top * (1.0 + 1e-12))

    def model(self, band: int) -> LinearModel:
        if band not in self.models:
            top = BANDS[band] * self.case.motion.frequency  # the frequency at U_0 of k = top
            self.models[band] = build_model(self.reference, wake=self.wake, max_frequency=top)
            _ = self.models[band].fixed_parts  # once: at_speed rescales it for every speed
            if self.swimmer is None:
                foil_mass = float(np.sum(self.models[band].chain.mass))
                self.swimmer = Swimmer.of_case(self.case, foil_mass)
        return self.models[band]

    def at(self, k: float, band: int | None = None) -> LinearModel:
        """The model held at U = f c / k (band: that of k unless given)."""
        return self.model(self.band(k) if band is None else band).at_speed(self.u0 / k)

    def excess(self, k: float, band: int | None = None) -> float:
        """e(k) = Ct_lin(k) - Cd_disc - D(U) / (rho U^2 c / 2), U = f c / k
        (Cd_disc = ``panel_drag``, 0 unless asked for)."""
        self.evaluations += 1
        model = self.at(k, band)
        transfer = fluid_transfer(model, np.array([self.omega]))
        g = coupled_coordinates(model, transfer, self.drive)
        ct = float(response_metrics(model, transfer, g)["Ct"][0])
        u = model.speed
        value = ct - self.panel_drag - self.swimmer.drag(u) / (0.5 * model.density * u * u
                                                               * model.chord)
        if not math.isfinite(value):
            raise NoSwimSpeedError("swim", "[swim]", f"the linear model's thrust is not finite "
                                   f"at k = f c / U = {k:.4g}: no swimming speed")
        return value


def _scan_points() -> tuple[np.ndarray, np.ndarray]:
    """The k below BANDS[0] (descending, to the range's low end) and above
    it (ascending, to its top), BANDS[0] excluded."""
    low, high = REDUCED_FREQUENCY
    start = BANDS[0]
    down = start / SCAN_RATIO ** np.arange(1, math.ceil(math.log(start / low, SCAN_RATIO)) + 1)
    up = start * SCAN_RATIO ** np.arange(1, math.ceil(math.log(high / start, SCAN_RATIO)) + 1)
    return np.append(down[down > low], low), np.append(up[up < high], high)


def _bracket(search: _Search) -> tuple[float, float, int]:
    """(k_fast, k_slow, band): e(k_slow) > 0 >= e(k_fast), k_fast < k_slow,
    to solve with the model of ``band`` (see the module docstring)."""
    down, up = _scan_points()
    top = BANDS[0]
    seen = {top: search.excess(top)}
    if seen[top] > 0.0:
        previous = top
        for k in down:
            seen[k] = search.excess(k)
            if seen[k] <= 0.0:
                return k, previous, 0
            previous = k
        raise _no_root(search, seen, thrust_wins=True)
    previous = top
    for k in up:
        seen[k] = search.excess(k)
        if seen[k] > 0.0:
            band = search.band(k)
            # The bracket's fast end again with the slow end's model (the
            # models differ by their wake's resolution): step on if the sign changed.
            fast = previous
            while search.excess(fast, band) > 0.0:
                fast /= SCAN_RATIO
                if fast < REDUCED_FREQUENCY[0]:
                    raise _no_root(search, seen, thrust_wins=True)
            return fast, k, band
        previous = k
    # The drag wins from k = 4 up to the range's top: any thrust-wins region
    # at a higher speed, then its fast end.
    slow = None
    for k in down:
        seen[k] = search.excess(k)
        if seen[k] > 0.0:
            slow = k
        elif slow is not None:
            return k, slow, 0
    raise _no_root(search, seen, thrust_wins=slow is not None)


def _no_root(search: _Search, seen: dict, thrust_wins: bool) -> NoSwimSpeedError:
    """The one-line refusal: which side wins, and the key to change."""
    swim = search.case.swim
    key, value = (("swim.drag_coefficient", swim.drag_coefficient) if swim.drag == "quadratic"
                  else ("swim.wetted_area_ratio", swim.wetted_area_ratio))
    low, high = REDUCED_FREQUENCY
    if thrust_wins:
        u = search.u0 / low
        return NoSwimSpeedError(key, value, f"the linear model's mean thrust exceeds the drag "
                                f"down to k = f c / U = {low:g} (U = {u:.3g} m/s): no swimming "
                                "speed in the model's range; a larger drag swims slower")
    k_best = max(seen, key=seen.get)
    return NoSwimSpeedError(key, value, f"the drag exceeds the linear model's mean thrust at "
                            f"every speed with k = f c / U in [{low:g}, {high:g}] (thrust "
                            f"coefficient less drag coefficient at most {seen[k_best]:.3g}, at "
                            f"k = {k_best:.3g}): no swimming speed; a smaller drag or a larger "
                            "amplitude swims")


@dataclass(frozen=True)
class LinearSwim:
    """The linear model's free swimmer: its speed U_s (L1) and the foil held
    at U_s.

    ``result``: :func:`flexfin.linear.solve_linear` of the held case at U_s (every metric
    on U_s, the range warnings at U_s); ``metrics``: those and the
    swimmer's (:data:`flexfin.results.metrics.SWIM_KEYS`; ``swim_speed_ripple``
    NaN, see :data:`UNDEFINED`); ``info``: the search's facts."""

    case: object
    speed: float
    result: LinearResult
    metrics: dict
    info: dict
    undefined: dict = field(default_factory=lambda: dict(UNDEFINED))

    @property
    def reduced_frequency(self) -> float:
        """k_s = f c / U_s."""
        return self.case.motion.frequency * self.case.foil.chord / self.speed

    @property
    def warnings(self) -> tuple:
        """The linear range warnings at U_s (``result.warnings``)."""
        return self.result.warnings

    @property
    def hinges(self) -> tuple:
        return self.result.hinges

    def to_dataset(self):
        """The held result's Dataset (:meth:`LinearResult.to_dataset`) with
        the swimmer's metrics as 0-d variables and the attributes of a
        swimmer's run (``speed`` U_s, ``swimmer_mass``, ``foil_mass``);
        ``case_toml`` is the [swim] case, ``held_case_toml`` the foil held
        at U_s."""
        ds = self.result.to_dataset()
        swim = {k: self.metrics[k] for k in SWIM_KEYS if k in self.metrics}
        for name, (dims, value, attrs) in metric_variables(swim).items():
            attrs["cell_methods"] = "time: mean (harmonic, second order)"
            if name in self.undefined:
                attrs["comment"] = self.undefined[name]
            ds[name] = (dims, value, attrs)
        ds["swim_speed"].attrs["long_name"] = ("swimming speed U_s, where the linear model's mean "
                                               "thrust equals the drag law (the foil held at U_s)")
        ds.attrs.update({
            "model": "linear frequency-domain (flexfin.linear), free swimmer at its "
                     "small-amplitude speed (flexfin.linear.swim)",
            "flexfin_version": __version__, "speed": self.speed,
            "swimmer_mass": self.info["swimmer_mass"], "foil_mass": self.info["foil_mass"],
            "swim_balance": "Ct_lin(U_s) rho U_s^2 c / 2 = D(U_s)",
            "case_toml": self.case.to_toml(), "held_case_toml": self.result.case.to_toml(),
            "evaluations": self.info["evaluations"], "balance_error": self.info["balance_error"]})
        return ds

    def to_netcdf(self, path) -> None:
        write_netcdf(self.to_dataset(), path)


def linear_swim(case, *, wake: str = "convected", panel_drag: bool = False) -> LinearSwim:
    """The linear model's swimming speed of the [swim] ``case`` (the root of
    (L1), module docstring) and the foil held there.

    ``panel_drag``: take the steady drag of the discretized section at rest
    off the thrust, Ct_lin - Cd_disc (dimensionless,
    :func:`flexfin.fluid.discretization.steady_drag_coefficient` of the same
    panels), as the time domain's panel thrust carries it
    (:func:`flexfin.results.metrics.corrected_thrust`): the speed the
    time-domain swimmer reaches at these panels, rather than the linear
    model's own (the default, free of that discretization drag).

    Raises :class:`NoSwimSpeedError` (a CaseError, one line) where no speed
    balances (``drag = "none"``; the drag above the thrust at every k in
    [1e-3, 50]; the thrust above the drag down to k = 1e-3) and
    :class:`NotLinearizableError` for a case the linear model cannot
    represent (a non-symmetric section, ...).  The range warnings of the
    result at U_s are issued as :class:`LinearRangeWarning`, as by
    :func:`flexfin.linear.solve_linear`."""
    if getattr(case, "swim", None) is None:
        raise NotLinearizableError("swim", CaseError.MISSING, "the swimming speed needs a [swim] "
                                   "table (a held foil: flexfin.linear.solve_linear)")
    if case.swim.drag == "none":
        raise NoSwimSpeedError("swim.drag", "none", "no drag balances the thrust: the swimmer "
                               "has no steady speed (its U grows every cycle); give a drag law "
                               "for the linear model's swimming speed")
    with one_blas_thread():  # small solves: threads only cost
        return _linear_swim(case, wake, panel_drag)


def _linear_swim(case, wake, panel_drag) -> LinearSwim:
    start = time.perf_counter()
    panels = panel_count(case)
    disc = (steady_drag_coefficient(case.foil.section, case.foil.thickness, panels,
                                    case.solver.collocation_shift) if panel_drag else 0.0)
    search = _Search(case=case, wake=wake, panels=panels, panel_drag=disc)
    k_fast, k_slow, band = _bracket(search)
    log_k = brentq(lambda x: search.excess(math.exp(x), band), math.log(k_fast),
                   math.log(k_slow), xtol=K_TOLERANCE, rtol=K_TOLERANCE)
    k_s = math.exp(log_k)
    speed = search.u0 / k_s
    held = held_case(case, speed, search.panels)
    model = search.model(band).at_speed(speed, case=held)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinearRangeWarning)  # issued below, from here
        # solve_linear without its own thread limit (set above; each costs ~5 ms).
        result = _solve_linear(held, model, wake)
    for message in result.warnings:
        warnings.warn(LinearRangeWarning(message), stacklevel=3)
    sw = search.swimmer
    metrics = dict(result.metrics)
    metrics.update(_swimming_metrics(case, result, sw, speed, disc))
    # e(k_s) of the held foil's result: the coefficients' balance at U_s.
    balance = metrics["Ct"] - disc - metrics["Cd_body"]
    info = {"evaluations": search.evaluations, "bracket_k": (k_fast, k_slow),
            "panel_drag": disc,
            "bands_built": len(search.models), "panels": search.panels,
            "balance_error": balance, "swimmer_mass": sw.mass,
            "foil_mass": sw.foil_mass, "wall_time_s": time.perf_counter() - start}
    return LinearSwim(case=case, speed=speed, result=result, metrics=metrics, info=info)


def _swimming_metrics(case, result: LinearResult, sw: Swimmer, speed: float,
                      panel_drag: float) -> dict:
    """The swimmer's metrics at U_s by :func:`flexfin.results.metrics.swimming`
    of one 'cycle' of constant U_s, T (less the panel drag where asked),
    D, P_fluid (the second-order means), and ``swim_speed_ripple`` NaN
    (:data:`UNDEFINED`)."""
    m = result.metrics
    rho, chord = case.fluid.density, case.foil.chord
    q = 0.5 * rho * speed**2 * chord

    def one(value):
        return np.array([float(value)])

    out = swimming(speed=one(speed), drag=one(sw.drag(speed)), thrust=one((m["Ct"] - panel_drag) * q),
                   power_fluid=one(m["Cp_fluid"] * q * speed), steps_per_cycle=1, density=rho,
                   chord=chord, frequency=case.motion.frequency, amplitude=m["A"],
                   swimmer_mass=sw.mass + sw.foil_mass,
                   power_actuator_mean=m["Cp_actuator"] * q * speed,
                   viscosity=case.fluid.viscosity)
    out["swim_speed_ripple"] = math.nan
    return out


def swim_start(case, report=None):
    """The [swim] ``case`` with ``fluid.speed`` set to the linear model's
    swimming speed U_s (:func:`linear_swim`) where the case did not give
    ``fluid.speed`` (:attr:`Case.speed_given`); any other case unchanged.

    Where the linear model gives no speed (no root, a case it cannot
    represent, a held case outside the limits) the start speed is
    U = f c / FALLBACK_K (k = 1); it never fails.  ``report``: a callable
    given one line saying which start was taken (``flexfin run`` prints it
    as a note), called only when the speed is set.  A [beam] given by S
    keeps its chain (its EI at the case's speed).  The range warnings of
    the linear model do not matter here and are not issued."""
    if getattr(case, "swim", None) is None or case.speed_given:
        return case
    fallback = case.motion.frequency * case.foil.chord / FALLBACK_K
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearRangeWarning)
            solved = linear_swim(case)
        speed = solved.speed
        line = (f"fluid.speed not given: the swimmer starts at the linear model's swimming "
                f"speed U_s = {speed:.4g} m/s (k = f c / U_s = {solved.reduced_frequency:.3g})")
    except (CaseError, ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
        speed = fallback
        line = (f"fluid.speed not given and the linear model gives no swimming speed "
                f"({clip(str(err), 160)}): the swimmer starts at U = f c = {speed:.4g} m/s "
                f"(k = {FALLBACK_K:g})")
    started = _started(case, speed)
    if started is None and speed != fallback:
        started, line = _started(case, fallback), line + f"; refused there, at f c = {fallback:.4g} m/s"
    if started is None:
        started, line = case, line + "; refused there too: the case's default speed"
    if report is not None:
        report(line)
    return started


def _started(case, speed: float):
    """The case at start speed ``speed`` with its chain kept, or None where
    the case's limits refuse that speed."""
    try:
        return case.with_updates({"fluid.speed": float(speed), **_fixed_structure(case)})
    except CaseError:
        return None
