"""The body discretization's own error, and the panel count it asks for.

Two errors of the panel count matter, and they converge differently.

*The steady discretization drag.* A closed body in steady, uniform,
inviscid flow feels no drag (d'Alembert). The panel method's answer is not
exactly zero: the flat panels and the constant-strength doublets miss the
pressure peak round the nose, and the section at rest in a uniform stream
shows a small *discretization drag*

    Cd_disc = D / (0.5 rho U^2 c)            (D per unit span, from the
                                              panel pressures, Eq. 2's sum)

which falls as panels^-2 (docs/cases.md, "Panels") and biases every step's
thrust: a thin section at 150 panels pitching by 1 deg at f c / U = 1 makes
a Garrick thrust Ct = 5.1e-3 and carries Cd_disc = 6.1e-4 (12 % of it).

*The trailing-edge (Kutta) error of the power.* With the explicit Kutta
condition (mu_K = mu_upper - mu_lower of the two trailing-edge panels) the
two trailing-edge pressures are not equal, and the mismatch shrinks only
as the panels near the trailing edge shrink: Cp falls towards its
converged value as about panels^-0.75 (observed orders 0.66-0.85), for
thick and thin sections alike (the absolute change of Cp from 300 to 600
panels is the same within 25 % at t/c 0.02, 0.05 and 0.12). Refining the
leading edge does not help (an LE-only clustering raised the error at 300
panels from +4.4 to +8.9 %), splitting the last panel does not help,
clustering the whole trailing-edge region does; the pressure Kutta
condition (``solver.kutta = "pressure"``) removes most of it (Cp within
1.2 % of converged at 300 panels for every measured case, order ~1.5-2).
Thin sections only *look* worse against Garrick: a thick section's
converged Cp lies below Garrick's, which hides its own panel error.

``foil.panels = "auto"`` (the default) takes the fewest panels, at least
:data:`AUTO_FLOOR` and in steps of :data:`AUTO_STEP`, up to
:data:`AUTO_CEILING`, that meet both

* Cd_disc below :data:`AUTO_FRACTION` of a thrust scale of the case: the
  larger of |Ct| and 0.05 Cp of Garrick's rigid flat plate at the case's
  kinematics (for Ct: the drag is Ct's leading error); and
* the Cp error of :func:`cp_panel_error` (a measured table, no solve) below
  :data:`AUTO_CP_TARGET`.

Every run reports ``info["Cp_panel_error_estimate"]`` and
``info["Ct_panel_error_estimate"]`` (:func:`panel_error_estimates`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

AUTO_FLOOR = 150
"""Fewest panels ``"auto"`` picks (the resolution of the paper's study)."""
AUTO_CEILING = 2000
"""Most panels ``"auto"`` picks; a case asking for more gets this many (its
reported error estimates then say how far it is from the target)."""
AUTO_STEP = 50
AUTO_FRACTION = 0.01
"""Discretization drag allowed, as a fraction of the thrust scale."""
AUTO_CP_TARGET = 0.015
"""Estimated relative Cp error allowed: the 2 % accuracy target less a
0.5 % margin for the table's own fit error (its prediction of the measured
explicit-Kutta errors is within 0.6 % of them at 150-2400 panels, within
0.3 % where they are below 2.5 %)."""

CP_TABLE_PANELS = 300
"""Panel count at which :data:`CP_ERROR_TABLE` gives the error."""
CP_TABLE_THICKNESS = (0.02, 0.05, 0.12)
"""t/c of the table's columns (rigid teardrop, clamped outside)."""
CP_TABLE_STROUHAL = (0.02, 0.5)
"""St = f A / U of the table's rows (A the rigid TE peak-to-peak
amplitude): 0.2 and 5 deg of pitch about the LE at f c / U = 2.87."""
CP_ERROR_TABLE = {
    # kutta: (relative Cp error at 300 panels [row St][column t/c], order p)
    "explicit": (((0.0444, 0.0506, 0.0599),
                  (0.0113, 0.0135, 0.0213)), 0.75),
    "pressure": (((0.0038, 0.0063, 0.0120),
                  (0.0048, 0.0038, 0.0015)), 1.5),
}
"""Measured relative Cp error (Cp(300) - Cp_inf) / Cp_inf of a rigid
teardrop pitching about its LE at f c / U = 2.87, 150 steps per cycle
(3 cycles at 0.2 deg, 4 at 5 deg), Cp_inf extrapolated from the 600, 1200
and (where run) 2400 panel runs with their observed order (docs/cases.md,
"Panels", gives the runs). The error at N panels is taken as
table (300 / N)^p, p the lower end of the observed orders (0.66-0.85
explicit, 1.0-2.3 pressure; the magnitude is taken), so that extrapolating beyond the measured
counts over- rather than under-estimates it. The t/c 0.05 entries of the
pressure condition are interpolated, not measured."""


@lru_cache(maxsize=256)
def steady_drag_coefficient(section: str, thickness: float, panels: int,
                            collocation_shift: float = 0.01) -> float:
    """Cd_disc of the rigid section at zero incidence (dimensionless, > 0
    is drag): zero in exact inviscid flow, the discretization error here.

    Dimensionless in c and U, so computed at c = U = rho = 1. The section is
    symmetric at zero incidence, so the Kutta condition sheds nothing and
    the steady wake (one panel, 10^4 chords long) carries no strength.
    """
    from flexfin.fluid.panel_method import PanelMethod
    from flexfin.fluid.surface_flow import PotentialHistory
    from flexfin.fluid.wake import Wake
    from flexfin.foil.body import body_state, make_layout
    from flexfin.foil.geometry import build_foil

    geometry = build_foil(1.0, section, thickness, panels, ())
    layout = make_layout(geometry, collocation_shift)
    body = body_state(layout, np.zeros(2), np.zeros(2), np.zeros(1), np.zeros(1))
    wake = Wake.start(3, body.te + np.array([1e4, 0.0]), body.te)
    solution = PanelMethod(geometry, density=1.0, speed=1.0).solve(
        body, wake, np.zeros(panels), PotentialHistory(1.0))
    return float(solution.force[0] / 0.5)


@lru_cache(maxsize=256)
def surge_added_mass(section: str, thickness: float, panels: int,
                     collocation_shift: float = 0.01) -> float:
    """The fluid's added mass in surge of the rigid section at zero
    incidence, m_a / (rho c^2) (dimensionless): the x-force per unit
    acceleration of the stream past the section at rest, from two flow
    solves (steady, and one step into a stream accelerated at a = 1 with
    the same history), F_x(a) - F_x(0) = m_a a.

    Measured (150 and 300 panels alike to 3e-4): teardrop t/c 0.1: 0.0108,
    0.05: 0.0030, 0.02: 0.00055, i.e. 1.38, 1.52, 1.75 times an ellipse's
    rho pi (t/2)^2 (the teardrop's round nose carries more).  A free
    swimmer's Newton update uses it (flexfin.structure.swimmer); the
    pressure itself carries the true added mass."""
    from flexfin.fluid.panel_method import PanelMethod
    from flexfin.fluid.surface_flow import PotentialHistory
    from flexfin.fluid.wake import Wake
    from flexfin.foil.body import body_state, make_layout
    from flexfin.foil.geometry import build_foil

    geometry = build_foil(1.0, section, thickness, panels, ())
    body = body_state(make_layout(geometry, collocation_shift), np.zeros(2), np.zeros(2),
                      np.zeros(1), np.zeros(1))
    wake = Wake.start(3, body.te + np.array([1e4, 0.0]), body.te)
    dt, acceleration = 1e-3, 1.0

    def force_x(speeds):
        method, history = PanelMethod(geometry, density=1.0, speed=speeds[0]), PotentialHistory(dt)
        for speed in speeds:
            method.freestream = np.array([speed, 0.0])
            solution = method.solve(body, wake, np.zeros(panels), history)
            history.push(solution.mu)
        return float(solution.force[0])

    before = 1.0 - acceleration * dt
    return (force_x([before, before, 1.0]) - force_x([1.0, 1.0, 1.0])) / acceleration


def thrust_scale(case) -> float:
    """max(|Ct|, 0.05 Cp) of Garrick's rigid plate at the case's kinematics
    (dimensionless): the size of thrust the discretization must resolve."""
    from flexfin.theory.theodorsen import garrick

    m = case.motion
    loads = garrick(chord=case.foil.chord, speed=case.fluid.speed, frequency=m.frequency,
                    pitch_amplitude=math.radians(m.pitch_amplitude_deg),
                    heave_amplitude=m.heave_amplitude,
                    heave_phase=math.radians(m.heave_phase_deg), pivot=m.pivot,
                    density=case.fluid.density)
    return max(abs(float(loads.Ct)), 0.05 * abs(float(loads.Cp)))


def strouhal(case, speed: float | None = None) -> float:
    """St = f A / U of the case's prescribed motion, A the peak-to-peak
    trailing-edge excursion of the same foil made rigid (dimensionless);
    U = ``speed`` [m/s] if given (a free swimmer's), else ``fluid.speed``."""
    from flexfin.foil.kinematics import motion_of, rigid_te_amplitude

    amplitude = rigid_te_amplitude(motion_of(case), case.foil.chord)
    return case.motion.frequency * amplitude / (case.fluid.speed if speed is None else speed)


def cp_panel_error(thickness: float, st: float, panels: int, kutta: str = "explicit") -> float:
    """Estimated relative error (Cp(panels) - Cp_converged) / Cp_converged
    (dimensionless, > 0: coarse panels give too much power) from
    :data:`CP_ERROR_TABLE`: linear in t/c, linear in log St between the
    table's entries (clamped at its edges), times (300 / panels)^p."""
    table, order = CP_ERROR_TABLE[kutta]
    t = min(max(thickness, CP_TABLE_THICKNESS[0]), CP_TABLE_THICKNESS[-1])
    by_st = [float(np.interp(t, CP_TABLE_THICKNESS, row)) for row in table]
    lo, hi = (math.log(x) for x in CP_TABLE_STROUHAL)
    w = (math.log(max(st, 1e-12)) - lo) / (hi - lo)
    w = min(max(w, 0.0), 1.0)
    at_300 = (1.0 - w) * by_st[0] + w * by_st[1]
    return at_300 * (CP_TABLE_PANELS / panels) ** order


def panel_error_estimates(case, panels: int, ct: float, cp: float,
                          drag: float, speed: float | None = None) -> dict[str, float]:
    """The run's estimated relative discretization errors (dimensionless
    magnitudes, fractions of the value):

    * ``Cp_panel_error_estimate``: :func:`cp_panel_error` at the case's
      t/c, St, Kutta condition and panel count;
    * ``Ct_panel_error_estimate``: Cd_disc / max(|Ct|, 0.05 |Cp|) (the
      steady drag's share, Ct's leading error at small amplitude) plus the
      Cp estimate (the trailing-edge error moves Ct too: measured 0.5-0.8
      times the Cp error at 5 deg).

    Measured, not bounds: the flexible foil's trailing edge moves otherwise
    than the rigid one of the table.  ``speed``: the U of St [m/s] (a free
    swimmer's mean speed), else ``fluid.speed``."""
    if speed is not None and not speed > 0.0:
        return {"Cp_panel_error_estimate": math.nan, "Ct_panel_error_estimate": math.nan}
    cp_error = cp_panel_error(case.foil.thickness, strouhal(case, speed), panels,
                              case.solver.kutta)
    scale = max(abs(ct), 0.05 * abs(cp))
    ct_error = (abs(drag) / scale if scale > 0 else math.inf) + cp_error
    return {"Cp_panel_error_estimate": cp_error, "Ct_panel_error_estimate": ct_error}


def panel_count(case) -> int:
    """The body panels of ``case``: ``foil.panels``, or for ``"auto"`` the
    count :func:`auto_panels` picks, the case's chain checked against it
    (:meth:`flexfin.case.Case.check_panels`: a CaseError where its hinges
    do not fit)."""
    if case.foil.panels != "auto":
        return case.foil.panels
    if case.fluid.speed == 0.0:
        # A swimmer starting from rest: judged at k = f c / U = 1 (the speed
        # it swims at is not known before the run).
        case = case.with_updates({"fluid.speed": case.motion.frequency * case.foil.chord})
    panels = auto_panels(case)
    case.check_panels(panels)
    return panels


def auto_panels(case) -> int:
    """The panel count of ``foil.panels = "auto"`` (see the module docstring).

    The Cp count comes from the table alone (no solve). Cd_disc ~ panels^-2,
    so one solve at the floor predicts the drag's count; the larger of the
    two is checked by one more solve (the one the run reports, cached) and
    raised by AUTO_STEP until the drag's condition holds."""
    foil, shift = case.foil, case.solver.collocation_shift
    target = AUTO_FRACTION * thrust_scale(case)

    def drag(panels):
        return steady_drag_coefficient(foil.section, foil.thickness, panels, shift)

    floor_drag = drag(AUTO_FLOOR)
    guess = AUTO_FLOOR * math.sqrt(max(floor_drag, 0.0) / target)
    panels = max(_cp_panels(case), AUTO_STEP * math.ceil(guess / AUTO_STEP), AUTO_FLOOR)
    panels = min(AUTO_CEILING, panels)
    while panels < AUTO_CEILING and drag(panels) > target:
        panels += AUTO_STEP
    return panels


def _cp_panels(case) -> int:
    """Fewest panels (AUTO_FLOOR.., steps of AUTO_STEP, at most AUTO_CEILING)
    whose :func:`cp_panel_error` is at most AUTO_CP_TARGET."""
    t, st, kutta = case.foil.thickness, strouhal(case), case.solver.kutta
    panels = AUTO_FLOOR
    while panels < AUTO_CEILING and cp_panel_error(t, st, panels, kutta) > AUTO_CP_TARGET:
        panels += AUTO_STEP
    return panels
