"""The flexible-plate validation as a figure:
``plate_theory.png``, Ct, Cp and A* of a thin uniform ``[beam]`` plate
against its root stiffness S = EI / (rho U^2 c^3), pitched (top row) and
heaved (bottom row) at its leading edge at the paper's k = f c / U = 2.87,
mass_ratio 1 -- three models of the same plate:

* lines: the independent linear theory (:mod:`flexfin.theory.plate`:
  Euler-Bernoulli plate, thin-aerofoil loading);
* circles: the package's linear frequency-domain model
  (:mod:`flexfin.linear`) of the 32-hinge chain on a teardrop of
  t/c = 0.02 with 600 panels (one model, all S by
  :func:`flexfin.linear.maps.linear_map`; about a second);
* squares: the time-domain solver at small amplitude (0.1 deg pitch, heave
  h0/c = 0.002), the cases of the slow test (Ct corrected for the panels'
  steady drag, :func:`flexfin.fluid.discretization.steady_drag_coefficient`);
  one to two minutes each, so only in full mode.  The point below
  resonance is a damped plate (Kelvin-Voigt tau = 0.05 s, at three times
  the amplitude, its Ct and Cp scaled back): a cross marks the theory of
  that damped plate, which the undamped line is not.

:func:`plate_theory_study` computes the data and writes the figure; the
data (JSON-ready) go into ``figures_data.json`` under ``plate_theory``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PLATE_FILES", "plate_theory_data", "plot_plate_theory", "plate_theory_study",
           "plate_study", "plate_case", "TIME_DOMAIN_CASES"]

PLATE_FILES = ("plate_theory.png",)
KEYS = ("Ct", "Cp", "A_star")
MOTIONS = {"pitch": {"pitch_amplitude_deg": 0.1},
           "heave": {"pitch_amplitude_deg": 0.0, "heave_amplitude": 0.0002,
                     "heave_phase_deg": 0.0}}
#: (motion, S, hinges, [beam] damping tau [s], amplitude / the figure's) of
#: the time-domain points (those of tests/validation/test_plate_theory.py's
#: time-domain test: below resonance a free first mode needs the damping,
#: and the tiny thrust three times the amplitude).
TIME_DOMAIN_CASES = (("pitch", 100.0, 8, 0.0, 1.0), ("pitch", 300.0, 8, 0.0, 1.0),
                     ("heave", 300.0, 8, 0.0, 1.0), ("pitch", 10.0, 16, 0.05, 3.0))
#: Time-domain resolution: 600 panels (the thin nose), 200 steps per cycle,
#: 8 cycles (10 for the damped plate below resonance).
TIME_DOMAIN_SOLVER = {"steps_per_cycle": 200, "max_cycles": 8, "min_cycles": 8,
                      "coupling": "iqn"}
_LABELS = {"Ct": "$C_t$", "Cp": "$C_p$ (the paper's)", "A_star": "$A^*$"}


def plate_case(motion: str, S: float, hinges: int = 32, damping: float = 0.0,
               panels: int = 600, solver: dict | None = None, scale: float = 1.0):
    """The thin uniform [beam] plate (teardrop t/c = 0.02, mass_ratio 1,
    cosine hinges) at the paper's c, U, f; ``scale`` multiplies the
    amplitude."""
    from flexfin.case import case_from_dict

    motion_table = {k: v * scale if k in ("pitch_amplitude_deg", "heave_amplitude") else v
                    for k, v in MOTIONS[motion].items()}
    return case_from_dict({
        "beam": {"S": S, "hinges": hinges, "spacing": "cosine", "mass_ratio": 1.0,
                 "damping": damping},
        "foil": {"panels": panels, "thickness": 0.02}, "motion": motion_table,
        "solver": {"coupling": "iqn", **(solver or {})}})


def _theory(motion: str, s_values) -> dict[str, list[float]]:
    import math

    from flexfin.theory.plate import flexible_plate

    c = plate_case(motion, 1.0, hinges=1, panels=150)
    m = c.motion
    kinematics = dict(chord=c.foil.chord, speed=c.fluid.speed, frequency=m.frequency,
                      density=c.fluid.density, mass_ratio=c.beam.mass_ratio,
                      pitch_amplitude=math.radians(m.pitch_amplitude_deg),
                      heave_amplitude=m.heave_amplitude,
                      heave_phase=math.radians(m.heave_phase_deg))
    rows = [flexible_plate(S=float(s), **kinematics).metrics for s in s_values]
    return {"S": [float(s) for s in s_values], **{k: [float(r[k]) for r in rows] for k in KEYS}}


def _linear(motion: str, s_values) -> dict[str, list[float]]:
    from flexfin.linear.maps import linear_map

    base = plate_case(motion, 100.0)
    k = np.asarray(base.hinge_stiffnesses)
    ds = linear_map(base, stiffness=np.outer(np.asarray(s_values) / 100.0, k))
    return {"S": [float(s) for s in s_values],
            **{key: [float(v) for v in ds[key].values[:, 0]] for key in KEYS}}


def time_domain_point(motion: str, S: float, hinges: int, damping: float,
                      scale: float = 1.0) -> dict[str, float]:
    """One small-amplitude time-domain run of the plate at ``scale`` times
    the figure's amplitude, Ct corrected for the panels' steady drag (the
    section at rest; amplitude^0 against the thrust's amplitude^2), Ct and
    Cp brought back to the figure's amplitude (/ scale^2)."""
    from flexfin.fluid.discretization import panel_count, steady_drag_coefficient
    from flexfin.simulation.loop import simulate

    cycles = 10 if damping else 8
    solver = {**TIME_DOMAIN_SOLVER, "max_cycles": cycles, "min_cycles": cycles}
    case = plate_case(motion, S, hinges, damping, solver=solver, scale=scale)
    m = simulate(case, progress=False).metrics
    drag = steady_drag_coefficient(case.foil.section, case.foil.thickness, panel_count(case))
    from flexfin.theory.plate import plate_metrics

    theory = plate_metrics(case)  # the same plate, its damping included
    return {"S": S, "hinges": hinges, "damping": damping, "amplitude_scale": scale,
            "Ct": (m["Ct"] + drag) / scale**2, "Cp": m["Cp"] / scale**2, "A_star": m["A_star"],
            "theory": {"Ct": theory["Ct"] / scale**2, "Cp": theory["Cp"] / scale**2,
                       "A_star": theory["A_star"]}}


def plate_theory_data(time_domain: bool = False) -> dict[str, Any]:
    """Theory (200 S on 2-2000), linear model (60 S), and with
    ``time_domain`` the :data:`TIME_DOMAIN_CASES` runs."""
    dense, coarse = np.geomspace(2.0, 2000.0, 200), np.geomspace(2.0, 2000.0, 60)
    data: dict[str, Any] = {"k": 2.87, "mass_ratio": 1.0, "thickness": 0.02, "panels": 600,
                            "hinges": 32}
    for motion in MOTIONS:
        data[motion] = {"theory": _theory(motion, dense), "linear": _linear(motion, coarse),
                        "time_domain": [time_domain_point(motion, s, n, tau, scale)
                                        for m, s, n, tau, scale in TIME_DOMAIN_CASES
                                        if m == motion] if time_domain else []}
    return data


def plot_plate_theory(data: dict[str, Any], path: Path, mark: str | None = None) -> None:
    """2 x 3 panels (pitch, heave) x (Ct, Cp, A*) against S (log axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexfin.plots import write_study_figure

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    for i, motion in enumerate(MOTIONS):
        d = data[motion]
        for j, key in enumerate(KEYS):
            ax = axes[i, j]
            ax.plot(d["theory"]["S"], d["theory"][key], "k-", lw=1.2, label="plate theory")
            ax.plot(d["linear"]["S"], d["linear"][key], "o", ms=3.5, mfc="none",
                    label=f"linear model, {data['hinges']} hinges")
            if d["time_domain"]:
                ax.plot([p["S"] for p in d["time_domain"]], [p[key] for p in d["time_domain"]],
                        "s", ms=6, mfc="none", color="C3", label="time domain, small amplitude")
                damped = [p for p in d["time_domain"] if p["damping"]]
                ax.plot([p["S"] for p in damped], [p["theory"][key] for p in damped], "kx",
                        ms=7, label="theory with the point's damping")
            ax.set_xscale("log")
            y = np.asarray(d["theory"][key])
            if np.all(y > 0):
                ax.set_yscale("log")
            else:  # the paper's Cp changes sign below resonance: symmetric log
                ax.set_yscale("symlog", linthresh=0.5 * float(min(abs(y[0]), abs(y[-1]))))
            ax.set_xlabel(r"$S = EI / (\rho U^2 c^3)$")
            ax.set_ylabel(f"{_LABELS[key]} ({motion})")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Thin uniform plate (teardrop t/c = {data['thickness']}, {data['panels']} panels, "
                 f"mass ratio {data['mass_ratio']}) at $k$ = {data['k']}: pitch (top) and heave "
                 "(bottom) at the LE\n0.1 deg / $h_0/c$ = 0.002 ($C_t$, $C_p$ scale with the "
                 "amplitude squared)", fontsize=10)
    fig.tight_layout()
    write_study_figure(fig, path, mark)


def plate_theory_study(out_dir, quick: bool = False, mark: str | None = None) -> dict[str, Any]:
    """Compute :func:`plate_theory_data` (time domain unless ``quick``) and
    write ``plate_theory.png`` into ``out_dir``; returns the data."""
    data = plate_theory_data(time_domain=not quick)
    plot_plate_theory(data, Path(out_dir) / PLATE_FILES[0], mark)
    return data


def plate_study(paper) -> dict[str, Any]:
    """:func:`plate_theory_study` with :func:`flexfin.studies.paper.make_figures`'
    shared state ``paper`` (``cfg``, ``out``): full mode (a config without a
    resolution of its own) adds the time-domain points; otherwise the
    figure is stamped as coarse like the other studies'.  The time-domain
    runs are direct (not through the study runner's sweep folders)."""
    full = not paper.cfg.resolution
    mark = None if full or not paper.cfg.tag else f"{paper.cfg.tag} (coarse)"
    return plate_theory_study(paper.out, quick=not full, mark=mark)
