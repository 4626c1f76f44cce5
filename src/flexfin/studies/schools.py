"""Studies of several bodies and a wall (docs/studies/schools.md): a
tandem pair over the gap and the phase, a side-by-side pair in and out of
phase over the lateral spacing, a foil near a wall over the height (rigid,
and with the paper's hinge: lambda = 0.4, Pi_k = 0.3), and the tandem
follower's wake encounter (the fence distance, the resolution, a
perturbed start).

Every case is the paper's rigid teardrop (t/c = 0.1, c = 0.1 m, U = 0.1 m/s)
pitched 5 deg about its leading edge at k = f c / U = 2.87, each body of a
school with its own wake.  The grids run through the sweep machinery
(:func:`flexfin.sweep.run_sweep`, one folder a sweep, resumed on a rerun);
the bodies' own metrics are read from each case's file
(``info["bodies"]``).  Run::

    python -m flexfin.studies.schools [--out out/schools] [--figures docs/figures]
                                      [--quick] [--part tandem side wall encounter]
                                      [--plot-only] [--tables]

``--quick`` runs a tiny version (one gap, two phases, coarse, few
cycles), for the tests.  Writes ``schools_tandem.png``,
``schools_side.png``, ``schools_wall.png`` and ``schools_data.json`` (the
numbers of the docs' tables, and the encounter runs' cycle means under
``encounter``) into ``--figures``.

Definitions.  Tandem: the gap G is the streamwise distance from the
leader's trailing edge to the follower's leading edge at rest (the leading
edges c + G apart); the phase phi is the follower's lead,
theta_f(t) = theta_0 sin(2 pi f t + phi).  Side by side: D is the lateral
distance between the two leading edges, the lower body at phase 0 (in
phase) or 180 deg (out of phase: the pair mirrored about the mid-plane).
Wall: h is the leading edge's height over the wall.  The ratios are to the
lone foil of the same resolution and the same number of cycles.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CHORD",
    "HINGE",
    "Resolution",
    "base_case",
    "body_metrics",
    "cycle_means",
    "encounter_runs",
    "main",
    "side_sweep",
    "spatial_phase",
    "tandem_sweep",
    "wall_sweep",
]

CHORD = 0.1  # m
HINGE = ({"position": 0.4, "pi_k": 0.3},)  # the paper's hinge (examples/one_hinge.toml)
# The wake travels about U / f = 0.348 c a cycle: a follower at gap G is
# passed by the leader's starting vortex after ~2.9 (G + 1) cycles.
CYCLE_TRAVEL = 0.1 / 2.87 / CHORD


class Resolution:
    """Panels a body and steps per cycle of a study."""

    def __init__(self, panels: int, steps: int):
        self.panels, self.steps = panels, steps

    def __repr__(self) -> str:
        return f"{self.panels} panels, {self.steps} steps per cycle"


COARSE = Resolution(60, 40)
WALL = Resolution(100, 80)  # the resolution of docs/bodies.md's wall tables


def base_case(res: Resolution, hinge: bool = False, cycles: tuple[int, int] = (4, 8)) -> dict:
    """The study's case as a dict: the rigid teardrop (or with the paper's
    hinge), ``res``, between ``cycles`` = (min, max) cycles."""
    case: dict[str, Any] = {
        "fluid": {"density": 1000.0, "speed": 0.1},
        "foil": {"chord": CHORD, "section": "teardrop", "thickness": 0.1,
                 "panels": res.panels, "density": 1000.0},
        "motion": {"frequency": 2.87, "pitch_amplitude_deg": 5.0, "pivot": 0.0},
        "solver": {"steps_per_cycle": res.steps, "min_cycles": cycles[0],
                   "max_cycles": cycles[1], "coupling": "iqn"},
    }
    if hinge:
        case["hinge"] = [dict(h) for h in HINGE]
    return case


def _bodies(places, hinge: bool) -> list[dict]:
    """[[body]] tables at (x, y, phase) [m, m, deg], hinged or rigid."""
    out = []
    for x, y, phase in places:
        body: dict[str, Any] = {"x": float(x), "y": float(y)}
        if phase:
            body["motion"] = {"phase_deg": float(phase)}
        if hinge:
            body["hinge"] = [dict(h) for h in HINGE]
        out.append(body)
    return out


def tandem_cycles(gap: float, extra: int = 3, more: int = 4) -> tuple[int, int]:
    """(min, max) cycles of a tandem at gap G [chords]: the starting
    vortex past the follower's trailing edge, then ``extra`` cycles, and at
    most ``more`` after those."""
    first = math.ceil((gap + 1.0) / CYCLE_TRAVEL) + extra
    return first, first + more


def tandem_sweep(res: Resolution, hinge: bool, gaps, phases, extra: int = 3,
                 more: int = 4) -> dict:
    """The tandem sweep (module docstring): the follower's x with the gap
    and its cycles (:func:`tandem_cycles`) zipped, and its phase."""
    body = _bodies([(0.0, 0.0, 0.0), ((1.0 + gaps[0]) * CHORD, 0.0, 0.0)], hinge)
    base = {k: v for k, v in base_case(res).items()}
    cycles = [tandem_cycles(g, extra, more) for g in gaps]
    return {"name": f"tandem_{'hinged' if hinge else 'rigid'}", "base": {**base, "body": body},
            "axis": [
                {"name": "gap", "zip": [
                    {"key": "body[1].x", "name": "follower_x",
                     "values": [(1.0 + g) * CHORD for g in gaps]},
                    {"key": "solver.min_cycles", "name": "min_cycles",
                     "values": [c[0] for c in cycles]},
                    {"key": "solver.max_cycles", "name": "max_cycles",
                     "values": [c[1] for c in cycles]}]},
                {"name": "phase", "key": "body[1].motion.phase_deg",
                 "values": [float(p) for p in phases]}]}


def side_sweep(res: Resolution, hinge: bool, spacings, cycles=(4, 8)) -> dict:
    """The side-by-side sweep: the bodies at y = +-D/2 (D in chords), the
    lower in phase (0) or out of phase (180 deg)."""
    half = [0.5 * d * CHORD for d in spacings]
    body = _bodies([(0.0, half[0], 0.0), (0.0, -half[0], 0.0)], hinge)
    return {"name": f"side_{'hinged' if hinge else 'rigid'}",
            "base": {**base_case(res, cycles=cycles), "body": body},
            "axis": [
                {"name": "spacing", "zip": [
                    {"key": "body[0].y", "name": "upper_y", "values": half},
                    {"key": "body[1].y", "name": "lower_y", "values": [-h for h in half]}]},
                {"name": "phase", "key": "body[1].motion.phase_deg", "values": [0.0, 180.0]}]}


def wall_sweep(res: Resolution, hinge: bool, heights, cycles=(4, 8)) -> dict:
    """One foil at the origin, the wall h chords below its leading edge."""
    return {"name": f"wall_{'hinged' if hinge else 'rigid'}",
            "base": {**base_case(res, hinge, cycles), "wall": {"y": -heights[0] * CHORD}},
            "axis": [{"name": "height", "key": "wall.y",
                      "values": [-h * CHORD for h in heights]}]}


# ---- reading the results -------------------------------------------------------

# Cycles over which the studies average each body's Ct and Cp (``*_last``).
LAST_CYCLES = 3


def body_metrics(sweep) -> list[dict]:
    """Each case of an opened sweep (its Dataset) as a dict: the axes'
    values (a zipped axis: its first key's), its status, the school's totals and ``bodies`` (each body's
    metrics, from the case file's ``info["bodies"]``)."""
    from flexfin.results.netcdf import open_netcdf

    folder = Path(sweep.attrs["sweep_dir"])
    dims = list(sweep["status"].dims)
    out = []
    for index in np.ndindex(*sweep["status"].shape):
        at = dict(zip(dims, index))
        row = {d: sweep[d].values[i].item() for d, i in at.items()}
        row["status"] = str(sweep["status"].isel(at).values)
        if row["status"] == "done":
            f = open_netcdf(folder / str(sweep["file"].isel(at).values))
            info = f.attrs["info_json"]
            steps = int(np.asarray(f.attrs["steps_per_cycle"]).ravel()[0])
            ct, cp = f["Ct"].values, f["Cp"].values
            info = json.loads(info.decode() if isinstance(info, bytes) else info)
            # the means over the last LAST_CYCLES cycles (a follower in a
            # wake varies 3-5 % from cycle to cycle)
            span = min(LAST_CYCLES * steps, ct.shape[0] // steps * steps)
            for b, body in enumerate(info.get("bodies", [])):
                body["Ct_last"] = float(np.mean(ct[-span:, b]))
                body["Cp_last"] = float(np.mean(cp[-span:, b]))
                body["eta_last"] = body["Ct_last"] / body["Cp_last"]
            row.update({"bodies": info.get("bodies", []), "periodic": info.get("periodic"),
                        "cycles": info.get("cycles"),
                        "fenced": info.get("wake_fenced_nodes", 0),
                        "Cl_mean": info.get("Cl_mean")})
            for key in ("Ct", "Cp", "eta"):
                row[key] = float(sweep[key].isel(at).values)
        out.append(row)
    return out


def cycle_means(dataset, steps: int, body: int | None = None) -> dict[str, list[float]]:
    """Per-cycle means of Ct and Cp (and Cl) of a run's Dataset (a school's:
    of ``body``)."""
    out = {}
    for key in ("Ct", "Cp", "Cl"):
        if key not in dataset:
            continue
        values = dataset[key].values if body is None else dataset[key].isel(body=body).values
        cycles = values.size // steps
        out[key] = [float(v) for v in values[:cycles * steps].reshape(cycles, steps).mean(axis=1)]
    return out


def _run(case_dict: dict, fence: float | None = 1.0):
    """A run of a case dict (the school's loop where it has [[body]] or a
    wall), its fence at ``fence`` core radii (None: the default)."""
    from flexfin.case import case_from_dict
    from flexfin.simulation.loop import simulate
    from flexfin.simulation.school import SchoolSimulation

    case = case_from_dict(case_dict)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fixed cycles: not periodic, on purpose
        if not case.body and case.wall is None:
            return simulate(case, progress=False)
        sim = SchoolSimulation(case)
        if fence is not None:
            sim.fence_distance = fence * sim.core_radius
        return sim.run(progress=False)


def lone(res: Resolution, hinge: bool, cycles: tuple[int, int]) -> dict:
    """The lone foil's metrics at ``res`` for exactly ``cycles[1]`` cycles
    (and its per-cycle means)."""
    case = base_case(res, hinge, (cycles[1], cycles[1]))
    result = _run(case)
    return {"metrics": dict(result.metrics), "Cl_mean": result.info.get("Cl_mean"),
            "cycles": cycle_means(result.dataset, res.steps)}


# ---- the wake encounter ----------------------------------------------------------

def encounter_runs(res: Resolution, cycles: int, gap: float = 1.0,
                   fences=(0.5, 1.0, 2.0), perturb: float | None = 1e-9) -> dict:
    """The tandem follower at gap G (chords, same motion) for ``cycles``
    cycles: its per-cycle means with the fence at each distance of
    ``fences`` (core radii), the leader's, the lone foil's, and (where
    ``perturb`` is given) the run at fence 1 with the follower moved
    ``perturb`` [m] downstream: how fast two nearby starts part."""
    base = base_case(res, cycles=(cycles, cycles))
    places = [(0.0, 0.0, 0.0), ((1.0 + gap) * CHORD, 0.0, 0.0)]
    out: dict[str, Any] = {"resolution": [res.panels, res.steps], "gap": gap,
                           "cycles": cycles, "fence": {}}
    for factor in fences:
        result = _run({**base, "body": _bodies(places, False)}, fence=factor)
        out["fence"][str(factor)] = {
            "follower": cycle_means(result.dataset, res.steps, body=1),
            "leader": cycle_means(result.dataset, res.steps, body=0),
            "fenced": result.info["wake_fenced_nodes"],
            "peak_Ct": float(np.max(np.abs(result.dataset["Ct"].isel(body=1).values)))}
    if perturb is not None:
        moved = [places[0], (places[1][0] + perturb, 0.0, 0.0)]
        result = _run({**base, "body": _bodies(moved, False)})
        out["perturbed"] = {"dx": perturb,
                            "follower": cycle_means(result.dataset, res.steps, body=1)}
    out["lone"] = lone(res, False, (cycles, cycles))["cycles"]
    return out


def encounter_table(found: dict) -> str:
    """Markdown rows of :func:`encounter_runs`' cycle means."""
    rows = ["| run | " + " | ".join(f"cycle {i + 1}" for i in range(found["cycles"])) + " |",
            "|---|" + "---|" * found["cycles"]]
    rows.append("| lone Ct | " + " | ".join(f"{v:.3f}" for v in found["lone"]["Ct"]) + " |")
    for factor, run in found["fence"].items():
        rows.append(f"| follower Ct, fence {factor} core | "
                    + " | ".join(f"{v:.3f}" for v in run["follower"]["Ct"]) + " |")
    for factor, run in found["fence"].items():
        rows.append(f"| follower Cp, fence {factor} core | "
                    + " | ".join(f"{v:.3f}" for v in run["follower"]["Cp"]) + " |")
    if "perturbed" in found:
        rows.append(f"| follower Ct, moved {found['perturbed']['dx']:g} m | "
                    + " | ".join(f"{v:.3f}" for v in found["perturbed"]["follower"]["Ct"])
                    + " |")
    return "\n".join(rows)


# ---- the grids -----------------------------------------------------------------

# The study's grids.  The tandem at 100 panels and 80 steps per cycle:
# measured (gap 1 c, the follower's mean Ct over cycles 6-10), 1.527 there
# against 1.505 at 150 panels and 150 steps, and 1.355 at 60 panels and 40.
FULL = {"tandem_gaps": (0.25, 0.5, 1.0, 2.0, 3.0), "hinged_gaps": (0.5, 1.0, 2.0),
        "tandem_phases": (0.0, 90.0, 180.0, 270.0),
        "side_spacings": (0.5, 1.0, 2.0, 3.0), "side_cycles": (4, 5),
        "wall_heights": (0.25, 0.375, 0.5, 0.75, 1.0, 1.5, 2.0), "wall_cycles": (4, 8),
        "tandem_res": WALL, "wall_res": WALL, "extra": 3, "more": 1}
QUICK = {"tandem_gaps": (0.5,), "hinged_gaps": (0.5,), "tandem_phases": (0.0, 180.0),
         "side_spacings": (1.0,), "side_cycles": (1, 1), "wall_cycles": (1, 1),
         "wall_heights": (0.5,), "tandem_res": Resolution(30, 20),
         "wall_res": Resolution(30, 20), "extra": -4, "more": 0}


def _sweep(spec: dict, out: Path, workers: int):
    from flexfin.sweep import run_sweep

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_sweep(spec, out / spec["name"], workers=workers, progress=False)


def _spread(row: dict, body: int) -> float:
    """The body's Ct of the run's last cycle over its mean of the last
    LAST_CYCLES, minus one (how far from periodic)."""
    b = row["bodies"][body]
    return b["Ct"] / b["Ct_last"] - 1.0


def _ratio(a, b):
    return a / b if b else math.nan


def tandem_study(out: Path, grid: dict, workers: int = 0) -> dict:
    """The tandem grids (rigid and hinged): per gap and phase the
    follower's and leader's Ct, Cp, eta and their ratios to the lone foil
    run for the same (largest) number of cycles."""
    res = grid["tandem_res"]
    data: dict[str, Any] = {"resolution": [res.panels, res.steps], "gaps": grid["tandem_gaps"],
                            "phases": grid["tandem_phases"]}
    longest = tandem_cycles(max(grid["tandem_gaps"]), grid["extra"], grid["more"])
    for hinge in (False, True):
        name = "hinged" if hinge else "rigid"
        gaps = grid["hinged_gaps"] if hinge else grid["tandem_gaps"]
        spec = tandem_sweep(res, hinge, gaps, grid["tandem_phases"], grid["extra"],
                            grid["more"])
        rows = body_metrics(_sweep(spec, out, workers))
        alone = lone(res, hinge, longest)["metrics"]
        table = []
        for row in rows:
            if row["status"] != "done":
                table.append({"gap": None, "phase": row.get("phase"), "status": row["status"]})
                continue
            lead, follow = row["bodies"]
            table.append({
                "gap": round(row["gap"] / CHORD - 1.0, 6), "phase": row["phase"],
                "Ct_follower": follow["Ct_last"], "Cp_follower": follow["Cp_last"],
                "eta_follower": follow["eta_last"], "Ct_leader": lead["Ct_last"],
                "eta_leader": lead["eta_last"],
                "Ct_ratio": _ratio(follow["Ct_last"], alone["Ct"]),
                "eta_ratio": _ratio(follow["eta_last"], alone["eta"]),
                "Ct_leader_ratio": _ratio(lead["Ct_last"], alone["Ct"]),
                "spread": _spread(row, 1),
                "Cl_follower": follow.get("Cl_mean"), "periodic": row["periodic"],
                "cycles": row["cycles"], "fenced": row["fenced"]})
        data[name] = {"lone": {k: alone[k] for k in ("Ct", "Cp", "eta")}, "rows": table}
    return data


def side_study(out: Path, grid: dict, workers: int = 0) -> dict:
    """The side-by-side grids: per spacing, in and out of phase, each
    body's Ct, Cp, eta, Cl_mean and their ratios to the lone foil."""
    res = grid["tandem_res"]
    cycles = grid["side_cycles"]
    data: dict[str, Any] = {"resolution": [res.panels, res.steps],
                            "spacings": grid["side_spacings"]}
    for hinge in (False, True):
        name = "hinged" if hinge else "rigid"
        rows = body_metrics(_sweep(side_sweep(res, hinge, grid["side_spacings"], cycles),
                                   out, workers))
        alone = lone(res, hinge, (cycles[1], cycles[1]))["metrics"]
        table = []
        for row in rows:
            if row["status"] != "done":
                continue
            upper, lower = row["bodies"]
            table.append({"spacing": round(2.0 * row["spacing"] / CHORD, 6),
                          "phase": row["phase"], "Ct": upper["Ct"], "Cp": upper["Cp"],
                          "eta": upper["eta"], "Cl_upper": upper["Cl_mean"],
                          "Cl_lower": lower["Cl_mean"], "Ct_lower": lower["Ct"],
                          "Ct_ratio": _ratio(0.5 * (upper["Ct"] + lower["Ct"]), alone["Ct"]),
                          "Cp_ratio": _ratio(0.5 * (upper["Cp"] + lower["Cp"]), alone["Cp"]),
                          "eta_ratio": _ratio(row["eta"], alone["eta"]),
                          "periodic": row["periodic"], "cycles": row["cycles"]})
        data[name] = {"lone": {k: alone[k] for k in ("Ct", "Cp", "eta")}, "rows": table}
    return data


def wall_study(out: Path, grid: dict, workers: int = 0) -> dict:
    """The wall grids: per height Ct, Cp, eta, Cl_mean (and against the
    lone foil: the ratios, Cl_mean minus the lone foil's)."""
    res = grid["wall_res"]
    cycles = grid["wall_cycles"]
    data: dict[str, Any] = {"resolution": [res.panels, res.steps],
                            "heights": grid["wall_heights"]}
    for hinge in (False, True):
        name = "hinged" if hinge else "rigid"
        rows = body_metrics(_sweep(wall_sweep(res, hinge, grid["wall_heights"], cycles),
                                   out, workers))
        base = lone(res, hinge, (cycles[1], cycles[1]))
        alone = base["metrics"]
        table = []
        for row in rows:
            if row["status"] != "done":
                table.append({"height": round(-row["height"] / CHORD, 6),
                              "status": row["status"]})
                continue
            body = row["bodies"][0]
            table.append({"height": round(-row["height"] / CHORD, 6), "Ct": body["Ct"],
                          "Cp": body["Cp"], "eta": body["eta"], "Cl_mean": body["Cl_mean"],
                          "Ct_ratio": _ratio(body["Ct"], alone["Ct"]),
                          "Cp_ratio": _ratio(body["Cp"], alone["Cp"]),
                          "dCl": body["Cl_mean"] - (base["Cl_mean"] or 0.0),
                          "periodic": row["periodic"], "cycles": row["cycles"],
                          "fenced": row["fenced"]})
        data[name] = {"lone": {**{k: alone[k] for k in ("Ct", "Cp", "eta")},
                               "Cl_mean": base["Cl_mean"]}, "rows": table}
    return data


# ---- the figures -----------------------------------------------------------------

def spatial_phase(phase: float, gap: float) -> float:
    """phi* = phi - 360 deg f G c / U (mod 360) [deg]: the follower's
    phase lead less the phase the leader's wake accrues on its way from
    the leader's trailing edge to the follower's leading edge at the
    stream's speed (G c / U = G k / f, k = f c / U = 2.87)."""
    return (phase - 360.0 * gap / CYCLE_TRAVEL) % 360.0


def plot_tandem(data: dict, path: Path) -> None:
    """Follower's Ct and eta over the lone foil's against the phase, one
    curve per gap (top rows), and Ct against the spatial phase
    (:func:`spatial_phase`, bottom row); rigid (left) and hinged (right)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(10, 10))
    for col, name in enumerate(("rigid", "hinged")):
        rows = [r for r in data[name]["rows"] if r.get("gap") is not None]
        for k, gap in enumerate(sorted({r["gap"] for r in rows})):
            pts = sorted((r["phase"], r["Ct_ratio"], r["eta_ratio"]) for r in rows
                         if abs(r["gap"] - gap) < 1e-9)
            phase, ct, eta = (np.array(v) for v in zip(*pts))
            closed = (np.append(phase, 360.0), np.append(ct, ct[0]), np.append(eta, eta[0]))
            axes[0, col].plot(closed[0], closed[1], "o-", color=f"C{k}", label=f"G = {gap:g} c")
            axes[1, col].plot(closed[0], closed[2], "o-", color=f"C{k}", label=f"G = {gap:g} c")
            star = [spatial_phase(p, gap) for p in phase]
            axes[2, col].plot(star, ct, "o", color=f"C{k}", label=f"G = {gap:g} c")
        axes[0, col].set_title(f"{name} pair in tandem: the follower")
        axes[0, col].set_ylabel("Ct / Ct lone")
        axes[1, col].set_ylabel("eta / eta lone")
        axes[1, col].set_xlabel("follower's phase lead phi [deg]")
        axes[2, col].set_ylabel("Ct / Ct lone")
        axes[2, col].set_xlabel("spatial phase phi - 360 G k [deg, mod 360]")
        for ax in axes[:, col]:
            ax.axhline(1.0, color="0.6", lw=0.8)
            ax.set_xticks([0, 90, 180, 270, 360])
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_side(data: dict, path: Path) -> None:
    """The side-by-side pair's mean Ct, Cp and eta over the lone foil's
    against the spacing, in and out of phase, rigid and hinged."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for name, style in (("rigid", "-"), ("hinged", "--")):
        for phase, color in ((0.0, "C0"), (180.0, "C3")):
            pts = sorted((r["spacing"], r["Ct_ratio"], r["Cp_ratio"], r["eta_ratio"])
                         for r in data[name]["rows"] if r["phase"] == phase)
            if not pts:
                continue
            d, ct, cp, eta = zip(*pts)
            label = f"{name}, {'in phase' if phase == 0 else 'out of phase'}"
            for ax, y in zip(axes, (ct, cp, eta)):
                ax.plot(d, y, "o" + style, color=color, label=label)
    for ax, label in zip(axes, ("Ct / Ct lone", "Cp / Cp lone", "eta / eta lone")):
        ax.axhline(1.0, color="0.6", lw=0.8)
        ax.set_xlabel("lateral spacing D / c")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_wall(data: dict, path: Path) -> None:
    """Ct, Cp over the lone foil's and Cl_mean minus the lone foil's
    against the height over the wall, rigid and hinged."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for name, color in (("rigid", "C0"), ("hinged", "C2")):
        rows = sorted((r for r in data[name]["rows"] if "Ct" in r), key=lambda r: r["height"])
        h = [r["height"] for r in rows]
        for ax, key in zip(axes, ("Ct_ratio", "Cp_ratio", "dCl")):
            ax.plot(h, [r[key] for r in rows], "o-", color=color, label=name)
    for ax, label, ref in zip(axes, ("Ct / Ct lone", "Cp / Cp lone",
                                     "Cl_mean - lone (+: away from wall)"),
                              (1.0, 1.0, 0.0)):
        ax.axhline(ref, color="0.6", lw=0.8)
        ax.set_xlabel("height over the wall h / c")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(data: dict) -> str:
    """The docs' tables (docs/studies/schools.md) from the study's data."""
    out = []
    if "tandem" in data:
        for name in ("rigid", "hinged"):
            part = data["tandem"][name]
            rows = [r for r in part["rows"] if r.get("gap") is not None]
            phases = sorted({r["phase"] for r in rows})
            out.append(f"Tandem, {name} (lone foil: Ct {part['lone']['Ct']:.3f}, "
                       f"eta {part['lone']['eta']:.3f}); follower Ct / lone, eta / lone; "
                       "leader Ct / lone:\n")
            out.append("| G / c | " + " | ".join(f"phi = {p:g}" for p in phases) + " |")
            out.append("|---|" + "---|" * len(phases))
            for gap in sorted({r["gap"] for r in rows}):
                cells = []
                for p in phases:
                    r = next((r for r in rows if r["gap"] == gap and r["phase"] == p), None)
                    cells.append("-" if r is None else
                                 f"{r['Ct_ratio']:.2f}, {r['eta_ratio']:.2f}; "
                                 f"{r['Ct_leader_ratio']:.2f}")
                out.append(f"| {gap:g} | " + " | ".join(cells) + " |")
            out.append("")
    if "side" in data:
        out.append("Side by side (both bodies' mean Ct, Cp over the lone foil's, the pair's "
                   "eta over the lone foil's; the upper body's Cl_mean):\n")
        out.append("| D / c | foils | in phase: Ct, Cp, eta, Cl | out of phase: Ct, Cp, eta, Cl |")
        out.append("|---|---|---|---|")
        for name in ("rigid", "hinged"):
            rows = data["side"][name]["rows"]
            for d in sorted({r["spacing"] for r in rows}):
                cells = []
                for p in (0.0, 180.0):
                    r = next((r for r in rows if r["spacing"] == d and r["phase"] == p), None)
                    cells.append("-" if r is None else
                                 f"{r['Ct_ratio']:.3f}, {r['Cp_ratio']:.3f}, "
                                 f"{r['eta_ratio']:.3f}, {r['Cl_upper']:+.2f}")
                out.append(f"| {d:g} | {name} | " + " | ".join(cells) + " |")
        out.append("")
    if "wall" in data:
        for name in ("rigid", "hinged"):
            part = data["wall"][name]
            lone_ = part["lone"]
            out.append(f"Near a wall, {name} (lone: Ct {lone_['Ct']:.4f}, Cp {lone_['Cp']:.3f}, "
                       f"eta {lone_['eta']:.4f}, Cl_mean {lone_['Cl_mean']:+.3f}):\n")
            out.append("| h / c | Ct | Cp | eta | Cl_mean | Ct / lone | Cp / lone | "
                       "Cl_mean - lone | periodic | nodes fenced |")
            out.append("|---|---|---|---|---|---|---|---|---|---|")
            for r in sorted(part["rows"], key=lambda r: -r["height"]):
                if "Ct" not in r:
                    out.append(f"| {r['height']:g} | {r['status']} |||||||||")
                    continue
                out.append(f"| {r['height']:g} | {r['Ct']:.4f} | {r['Cp']:.3f} | "
                           f"{r['eta']:.4f} | {r['Cl_mean']:+.3f} | {r['Ct_ratio']:.3f} | "
                           f"{r['Cp_ratio']:.3f} | {r['dCl']:+.3f} | "
                           f"{'yes' if r['periodic'] else 'no'} ({r['cycles']:g}) | "
                           f"{r['fenced']} |")
            out.append("")
    return "\n".join(out)


def encounter_study(out: Path, grid: dict, workers: int = 0) -> dict:
    """The tandem follower's wake encounter (docs/bodies.md, "Is the
    follower periodic?"): :func:`encounter_runs` at 100 panels, 80 steps
    (the fence at 0.5, 1, 2 core radii and a start moved 1e-9 m), at 60
    panels, 40 steps and at 150 panels, 150 steps (fence 1), 10 cycles
    (``--quick``: 30 panels, 20 steps, 3 cycles)."""
    if grid is QUICK:
        return {"30x20": encounter_runs(Resolution(30, 20), 3, fences=(1.0, 2.0))}
    return {"100x80": encounter_runs(WALL, 10),
            "60x40": encounter_runs(COARSE, 10, fences=(1.0,)),
            "150x150": encounter_runs(Resolution(150, 150), 10, fences=(1.0,), perturb=None)}


PARTS = ("tandem", "side", "wall", "encounter")


def main(argv=None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/schools", help="the sweeps' folders")
    parser.add_argument("--figures", default="docs/figures", help="figures and data")
    parser.add_argument("--quick", action="store_true", help="a tiny version (tests)")
    parser.add_argument("--part", nargs="*", default=list(PARTS), choices=PARTS)
    parser.add_argument("--workers", type=int, default=0,
                        help="sweep worker processes (0: in this process)")
    parser.add_argument("--plot-only", action="store_true",
                        help="redraw the figures from the data file")
    parser.add_argument("--tables", action="store_true",
                        help="print the docs' tables (markdown) at the end")
    args = parser.parse_args(argv)
    grid = QUICK if args.quick else FULL
    out, figures = Path(args.out), Path(args.figures)
    figures.mkdir(parents=True, exist_ok=True)
    data_path = figures / "schools_data.json"
    data = json.loads(data_path.read_text()) if data_path.is_file() else {}
    studies = {"tandem": (tandem_study, plot_tandem), "side": (side_study, plot_side),
               "wall": (wall_study, plot_wall), "encounter": (encounter_study, None)}
    for part in args.part:
        study, plot = studies[part]
        if not args.plot_only:
            data[part] = study(out, grid, args.workers)
            data_path.write_text(json.dumps(data, indent=1, default=float))
        if plot is not None:
            plot(data[part], figures / f"schools_{part}.png")
            print(f"{part}: {figures / f'schools_{part}.png'}", file=sys.stderr)
    if args.tables:
        print(markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
