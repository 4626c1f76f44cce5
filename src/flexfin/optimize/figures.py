"""The optimization's figures: the designs in the (Ct, efficiency) plane
with the front, the optimum and the paper's one- and two-hinge designs;
and the optimal design's chord line over a cycle."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexfin.plots.common import _LABELS

__all__ = ["paper_designs", "plot_front", "plot_deflection", "cycle_shapes"]

PAPER_LAMBDAS = (0.0, 0.2, 0.4, 0.6, 0.8)
PAPER_PI_K = tuple(float(x) for x in np.linspace(0.05, 1.0, 12))
PAPER_TWO_HINGES = (0.2, 0.7)
_STUDY_DATA = Path(__file__).resolve().parents[3] / "docs" / "figures" / "figures_data.json"


def paper_designs(base, model: str) -> dict[str, list[dict[str, float]]]:
    """The paper's designs (one hinge: lambda 0-0.8 x 12 Pi_k; two hinges at
    0.2 and 0.7 with equal Pi_k) at the base case's kinematics: computed by
    the linear model, or for the nonlinear model read from the landed paper
    study (docs/figures/figures_data.json, empty if absent)."""
    if model == "linear":
        from flexfin.linear import linear_metrics

        def at(hinges):
            case = base.with_updates({"beam": None, "hinge": hinges})
            return linear_metrics(case)

        one = [at([{"position": lam, "pi_k": p}]) for lam in PAPER_LAMBDAS for p in PAPER_PI_K]
        two = [at([{"position": x, "pi_k": p} for x in PAPER_TWO_HINGES]) for p in PAPER_PI_K]
        return {"one_hinge": one, "two_hinges": two}
    try:
        data = json.loads(_STUDY_DATA.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"one_hinge": [], "two_hinges": []}

    def rows(curve):
        return [{"Ct": ct, "eta": e, "eta_actuator": ct / cpa if cpa else math.nan}
                for ct, e, cpa in zip(curve["Ct"], curve["eta"], curve["Cp_actuator"])]

    one = [row for curve in data["one_hinge"]["curves"].values() for row in rows(curve)]
    return {"one_hinge": one, "two_hinges": rows(data["two_hinges"]["curve"])}


def plot_front(path: Path, history, front_ids: list[str], best_id: str | None,
               efficiency: str, paper: dict, title: str) -> None:
    """All feasible and infeasible designs, the front and the optimum in the
    (Ct, efficiency) plane; the paper's designs marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    if "Ct" in history and efficiency in history:
        for model, marker in (("linear", "."), ("nonlinear", "s")):
            sel = history.model.values == model
            if not sel.any():
                continue
            ok = sel & history.feasible.values
            ax.scatter(history.Ct.values[sel & ~ok], history[efficiency].values[sel & ~ok],
                       s=6, c="0.8", marker=marker, label=f"{model} model, infeasible")
            ax.scatter(history.Ct.values[ok], history[efficiency].values[ok], s=8, c="0.45",
                       marker=marker, label=f"{model} model, feasible")
        ids = list(history.case_id.values)
        if front_ids:
            idx = [ids.index(i) for i in front_ids if i in ids]
            order = np.argsort(history.Ct.values[idx])
            idx = [idx[i] for i in order]
            ax.plot(history.Ct.values[idx], history[efficiency].values[idx], "-o", c="C0",
                    ms=4, label="front")
        if best_id in ids:
            i = len(ids) - 1 - ids[::-1].index(best_id)
            ax.plot(history.Ct.values[i], history[efficiency].values[i], "*", c="C3", ms=14,
                    label="optimum")
    for key, marker, colour, label in (("one_hinge", "^", "C1", "paper: one hinge"),
                                       ("two_hinges", "D", "C2", "paper: two hinges")):
        rows = [r for r in paper.get(key, []) if efficiency in r]
        if rows:
            ax.scatter([r["Ct"] for r in rows], [r[efficiency] for r in rows], s=18,
                       marker=marker, facecolors="none", edgecolors=colour, label=label)
    ct = history.Ct.values[history.feasible.values] if "Ct" in history else np.array([])
    ct = ct[np.isfinite(ct) & (ct > 0)]
    if ct.size and ct.max() > 20 * ct.min():  # fronts spanning decades of thrust
        ax.set_xscale("log")
    ax.set_xlabel(_LABELS["Ct"])
    ax.set_ylabel(_LABELS.get(efficiency, efficiency))
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def cycle_shapes(case, phases: int = 12):
    """The chord line of ``case`` over one cycle by the linear model:
    (x/c on the element ends, y/c at each phase t/T = i / phases
    (phases, points), the deflection w/c from the driven element's line
    (phases, points)), in the time domain's frame and sign (at 0.5 deg
    pitch the TE's y/c and w/c follow the run's ``te_y`` and
    ``deflection``: tests/unit/test_figure_conventions.py)."""
    from flexfin.linear import solve_linear

    result = solve_linear(case)
    g = result.coordinates
    ends = np.array([0.0] + [h.position for h in case.hinges] + [1.0])
    t = np.linspace(0.0, 1.0, phases, endpoint=False)
    rot = np.exp(2j * np.pi * t)[:, None]
    theta = (g[1:][None, :] * rot).real                     # (phases, elements)
    c = case.foil.chord
    lengths = np.diff(ends)
    # First order of the time-domain pose (docs/linear.md, Coordinates): a
    # counterclockwise angle lifts the points behind, so
    # y = y_LE + sum of element angle x length, and the driven element's
    # line is y_LE + theta_0 x; w = y - that line, positive counterclockwise
    # as the run's stored deflection.
    y = (g[0] * rot).real / c + np.concatenate(
        [np.zeros((phases, 1)), np.cumsum(theta * lengths, axis=1)], axis=1)
    rigid = (g[0] * rot).real / c + theta[:, :1] * ends[None, :]
    return ends, y, y - rigid


def nonlinear_bending(run_file: Path, case, phases: int = 12):
    """(x/c, deflection/c at ``phases`` instants of the last cycle) of a
    time-domain run's file (its ``deflection`` on the chord grid), or None."""
    from flexfin.results.netcdf import open_netcdf

    try:
        ds = open_netcdf(run_file)
        if "deflection" not in ds:
            return None
        w = ds["deflection"].values
        x = ds["chord_x"].values
    except (OSError, ValueError, KeyError):
        return None
    n = case.solver.steps_per_cycle
    if w.shape[0] < n:
        return None
    picks = w.shape[0] - n + np.linspace(0, n, phases, endpoint=False).astype(int)
    return x, w[picks] / case.foil.chord          # chord_x is x/c already; w in m


def plot_deflection(path: Path, case, title: str, run_file: Path | None = None) -> None:
    """The optimum over a cycle, each panel titled with its model: (a) its
    chord line in the lab frame, y/c (pitch, heave and bending), by the
    linear model; (b) its bending, the deflection w/c from the driven
    element's line, by the linear model; (c) the same w/c from the
    time-domain run when there is one, on (b)'s scale. One colour per
    phase t/T of the cycle (the colour bar)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    ends, y, bend = cycle_shapes(case)
    measured = nonlinear_bending(run_file, case) if run_file is not None else None
    n = 2 if measured is None else 3
    fig, axes = plt.subplots(1, n, figsize=(4.0 * n + 1.2, 3.8), layout="constrained")
    cmap = plt.cm.twilight  # cyclic: the phase 1 meets the phase 0
    colours = cmap(np.linspace(0, 1, len(y), endpoint=False))
    a, b = axes[0], axes[1]
    for yi, bi, col in zip(y, bend, colours):
        a.plot(ends, yi, "-o", c=col, ms=2, lw=1)
        b.plot(ends, bi, "-o", c=col, ms=2, lw=1)
    a.set_title("(a) linear model: chord line, lab frame\n(pitch + heave + bending)", fontsize=8)
    b.set_title("(b) linear model: bending, deflection\nfrom the driven element's line",
                fontsize=8)
    a.set_ylabel("$y/c$")
    b.set_ylabel("$w/c$")
    if measured is not None:
        c = axes[2]
        for wi, col in zip(measured[1], colours):
            c.plot(measured[0], wi, "-", c=col, lw=1)
        c.set_title("(c) time-domain run, last cycle: bending,\ndeflection from the driven "
                    "element's line", fontsize=8)
        c.set_ylabel("$w/c$")
        # (b) and (c) are the same quantity: one scale, so that their sizes compare.
        low = min(b.get_ylim()[0], c.get_ylim()[0])
        high = max(b.get_ylim()[1], c.get_ylim()[1])
        b.set_ylim(low, high)
        c.set_ylim(low, high)
    for ax in axes:
        ax.set_xlabel("$x/c$")
        ax.grid(alpha=0.3)
    phases = ScalarMappable(norm=Normalize(0.0, 1.0), cmap=cmap)
    fig.colorbar(phases, ax=list(axes), pad=0.01, label="phase $t/T$ in the cycle")
    note = "; (b) and (c) on one $w/c$ scale" if measured is not None else ""
    fig.suptitle(f"{title}{note}", fontsize=9)
    save_png(fig, path)
    plt.close(fig)


def save_png(fig, path: Path) -> None:
    """The figure as PNG, drawn in memory and written whole (a full disk:
    one OSError, no half-written image left)."""
    import io

    from flexfin.sweep.store import write_atomic

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    write_atomic(Path(path), buffer.getvalue())
