"""How fast does a flexible fin swim, and at what cost?  The free-swimming
study of docs/studies/swimming.md.

The paper's foils (one hinge over (lambda, Pi_k), two hinges at 0.2 and
0.7 over a shared Pi_k, graded plates over their root stiffness) propel a
body with the quadratic drag D = rho Cd S_w U^2 / 2 (docs/swimming.md);
each settles at the speed U_s where its mean thrust meets that drag.  This
module

* plans the sweeps: :func:`start_speed` estimates each swimmer's U_s from
  the linear model (the held foil's Ct(U) = Cd S_w / c), and
  :func:`sweep_text` writes a sweep file whose one zipped axis gives every
  case its own ``fluid.speed`` (the speed it starts at; a swimmer's time
  constant M / (rho Cd S_w U) is many cycles, so a start far from U_s
  costs cycles, and a product grid could not start each case apart);
* reads them back: :func:`open_swim_sweep` unstacks that axis into a grid
  (lambda x Pi_k, or profile x EI) with each case's ``periodic`` flag;
  :func:`extremum` finds the fastest and the cheapest case;
* draws: :func:`plot_speed_histories` (U(t) from rest and from near U_s),
  :func:`plot_swim_maps` (U_s, cost of transport and its dimensionless
  form over lambda x Pi_k), :func:`plot_swim_lines` (the two-hinge foil
  and the graded plates); :func:`draw_study` all three and their numbers.

The cost of transport COT = P / (M U_s) [J/(kg m)], P the mean actuator
power per unit span and M the whole swimmer's mass (body and foil); its
dimensionless form COT* = COT c / U_s^2 = (Cd S_w / c) (rho c^2 / M) /
(2 eta_p) with eta_p = Cp_drag / Cp_actuator = D U_s / P the swimmer's
propulsive efficiency: COT* ranks designs by efficiency at their own
speed, COT by energy per metre (which favours the slow).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DRAG", "MASS_RATIO", "REFERENCE_SPEED", "SWIM_FILES", "drag_area", "start_speed",
           "sweep_text", "open_swim_sweep", "swim_grid", "profile_name", "extremum", "vertex",
           "per_row", "run_counts", "body_label", "plot_speed_histories", "plot_swim_maps",
           "plot_swim_lines", "draw_study"]

# The body of every swimmer of the study: the same group's public 2D code
# (BEM-2D-Python, input_parameters.py) sets a form drag Cd = 0.01 on a
# wetted area S_w = 10 c per unit span, so Cd S_w / c = 0.1.
DRAG = {"drag": "quadratic", "drag_coefficient": 0.01, "wetted_area_ratio": 10.0}
MASS_RATIO = 0.2  # m / (rho c^2), the body without the foil
REFERENCE_SPEED = 0.1  # m/s: the paper's U, at which a graded plate's S is stated
SWIM_FILES = ("swim_speed_history.png", "swim_maps.png", "swim_lines.png")


def drag_area(case) -> float:
    """Cd S_w / c of a case's quadratic ``[swim]`` drag (dimensionless)."""
    swim = case.swim
    if swim is None or swim.drag != "quadratic":
        raise ValueError("start_speed needs a case with [swim] drag = \"quadratic\"")
    return swim.drag_coefficient * swim.wetted_area_ratio


def start_speed(case, bracket: tuple[float, float] = (0.02, 3.0)) -> float:
    """The speed U [m/s] at which the linear model's held foil makes the
    thrust the swimmer's drag asks for, Ct_lin(k = f c / U) = Cd S_w / c
    (:func:`flexfin.linear.linear_swim`).

    An estimate to start a free swimmer at (``fluid.speed``): the linear
    model is a small-amplitude one (measured at the paper's 5 deg on the
    one-hinge grid: within 2-8 % of the time domain's U_s near U_s of the
    rigid foil, 23 % below it where the soft lambda = 0 foil barely
    swims).  The hinges' Pi_k does not depend on U; a ``[beam]`` must give
    ``beam.EI`` (its S would change with U).  ValueError where the drag is
    not quadratic or the balance has no root inside ``bracket`` [m/s]."""
    from flexfin.errors import CaseError
    from flexfin.linear import linear_swim

    target = drag_area(case)
    if case.beam is not None and case.beam.EI is None:
        raise ValueError("start_speed needs beam.EI (N m^2): beam.S = EI / (rho U^2 c^3) "
                         "would change the plate with U")
    try:
        speed = linear_swim(case).speed
    except CaseError as err:
        raise ValueError(str(err)) from None
    if not bracket[0] <= speed <= bracket[1]:
        raise ValueError(f"the linear model's held thrust Ct does not cross Cd S_w / c = "
                         f"{target:g} between U = {bracket[0]:g} and {bracket[1]:g} m/s")
    return speed


def _toml_value(value: Any) -> str:
    """One TOML scalar (number, string, boolean)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(float(value)) if isinstance(value, float) else str(value)


def _toml_list(values: Sequence[Any], per_line: int = 6) -> str:
    rows = [", ".join(_toml_value(v) for v in values[i:i + per_line])
            for i in range(0, len(values), per_line)]
    return "[\n    " + ",\n    ".join(rows) + ",\n]"


def sweep_text(*, name: str, base: str, points: Sequence[Mapping[str, Any]],
               names: Mapping[str, str], labels: Sequence[str], description: str = "",
               fixed: Mapping[str, Any] | None = None, header: str = "") -> str:
    """A sweep file (docs/sweeps.md) of one zipped axis ``case``: point i
    sets the case keys of ``points[i]`` (e.g. ``hinge[0].position``,
    ``hinge[0].pi_k`` and ``fluid.speed``), each key's coordinate named by
    ``names[key]``, the point labelled ``labels[i]``; ``fixed``: the
    ``[set]`` table (dotted keys); ``header``: comment lines on top."""
    keys = list(points[0])
    if any(list(p) != keys for p in points) or set(names) != set(keys):
        raise ValueError("every point must set the same keys, each named once in names")
    out = [f"# {line}".rstrip() for line in header.strip("\n").splitlines()]
    out += ["", f"name = {_toml_value(name)}"]
    if description:
        out.append(f"description = {_toml_value(description)}")
    out.append(f"base = {_toml_value(base)}")
    if fixed:
        out += ["", "[set]"] + [f"{_toml_value(k)} = {_toml_value(v)}" for k, v in fixed.items()]
    out += ["", "[[axis]]", 'name = "case"', f"labels = {_toml_list(labels, 4)}"]
    for key in keys:
        values = _toml_list([p[key] for p in points])
        out += ["", "[[axis.zip]]", f"key = {_toml_value(key)}",
                f"name = {_toml_value(names[key])}", f"values = {values}"]
    return "\n".join(out) + "\n"


def profile_name(profile: str, exponent: float, tip_ratio: float) -> str:
    """A graded plate's profile as docs/studies/graded.md names it:
    uniform, linear_<tip ratio>, power_<exponent>."""
    if profile == "linear":
        return f"linear_{tip_ratio:g}"
    if profile == "power":
        return f"power_{exponent:g}"
    return profile


def _case_facts(folder: Path, files: np.ndarray) -> dict[str, np.ndarray]:
    """Per case file: ``periodic`` (1.0, 0.0; NaN where the case is not
    done) and ``max_cycles``, read from the file's run facts and case."""
    import tomllib

    from flexfin.results.netcdf import read_attributes

    periodic = np.full(files.shape, np.nan)
    limit = np.full(files.shape, np.nan)
    for index, name in np.ndenumerate(files):
        path = folder / str(name)
        if not name or not path.exists():
            continue
        attrs = read_attributes(path)
        info = json.loads(attrs["info_json"])
        case = tomllib.loads(attrs["case_toml"])
        periodic[index] = float(bool(info.get("periodic")))
        limit[index] = float(case["solver"]["max_cycles"])
    return {"periodic": periodic, "max_cycles": limit}


def open_swim_sweep(folder) -> Any:
    """The Dataset of a sweep written from :func:`sweep_text`, its ``case``
    axis unstacked into a grid by :func:`swim_grid` (any other sweep's
    grid as it is), with each case's ``periodic`` flag (1: the run met the
    periodicity test; 0: it stopped at ``max_cycles``; NaN: not done) and
    ``max_cycles``; the attribute ``base_case`` holds the base case (TOML)."""
    import tomllib

    from flexfin.sweep import open_sweep

    folder = Path(folder)
    ds = open_sweep(folder)
    for key, values in _case_facts(folder, ds["file"].values).items():
        ds[key] = (ds["file"].dims, values)
    ds["periodic"].attrs = {"long_name": "the run met the periodicity test (1) or stopped at "
                                         "max_cycles (0)"}
    text = json.loads((folder / "cases.json").read_text())["base_case_toml"]
    base = tomllib.loads(text)
    grid = swim_grid(ds, base["fluid"]["density"], base["foil"]["chord"])
    grid.attrs["base_case"] = text
    return grid


def swim_grid(ds, density: float, chord: float) -> Any:
    """A sweep's Dataset along its one zipped axis ``case`` (of
    :func:`sweep_text`) as a grid: (lambda_, pi_k) where the points set a
    hinge's position and Pi_k; (pi_k) where they set a shared Pi_k;
    (profile_label, EI) for graded plates (the profile named by
    :func:`profile_name`; EI [N m^2], with the coordinate
    S_ref = EI / (rho U_ref^2 c^3) at :data:`REFERENCE_SPEED`, ``density``
    rho [kg/m^3], ``chord`` c [m]).  A product grid (no ``case`` axis) is
    returned as it is."""
    if "case" not in ds.dims:
        return ds
    if "EI" in ds.coords:
        names = [profile_name(p, e, t) for p, e, t in zip(
            ds["profile"].values, ds["exponent"].values, ds["tip_ratio"].values)]
        ds = ds.assign_coords(profile_label=("case", names))
        grid = ds.set_index(case=["profile_label", "EI"]).unstack("case")
        return grid.assign_coords(S_ref=("EI", grid["EI"].values
                                         / (density * REFERENCE_SPEED**2 * chord**3)))
    index = [c for c in ("lambda_", "pi_k") if c in ds.coords]
    if len(index) == 1:
        return ds.swap_dims({"case": index[0]}).drop_vars("case")
    return ds.set_index(case=index).unstack("case")


def extremum(ds, metric: str, kind: str = "max", settled: bool = False) -> dict[str, Any]:
    """The grid point of the largest (``kind`` "max") or smallest ("min")
    ``metric`` over the done cases (``settled``: over the periodic ones
    only): its coordinates, the value, and whether it is periodic."""
    values = ds[metric].where(ds["periodic"] == 1) if settled else ds[metric]
    if not np.isfinite(values.values).any():
        return {}
    flat = values.values.ravel()
    i = int(np.nanargmax(flat) if kind == "max" else np.nanargmin(flat))
    index = np.unravel_index(i, values.shape)
    out: dict[str, Any] = {dim: _plain(ds[dim].values[j]) for dim, j in zip(values.dims, index)}
    out[metric] = float(flat[i])
    out["periodic"] = bool(ds["periodic"].transpose(*values.dims).values[index] == 1)
    return out


def vertex(x: np.ndarray, y: np.ndarray, kind: str = "max") -> tuple[float, float] | None:
    """(x, y) of the parabola through the grid's extremum of y and its two
    neighbours (x need not be evenly spaced); None where the extremum is at
    an end of the grid or a neighbour is missing."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if not np.isfinite(y).any():
        return None
    i = int(np.nanargmax(y) if kind == "max" else np.nanargmin(y))
    if i == 0 or i == y.size - 1 or not np.isfinite(y[i - 1:i + 2]).all():
        return None
    a, b, c = np.polyfit(x[i - 1:i + 2], y[i - 1:i + 2], 2)
    return float(-b / (2 * a)), float(c - b * b / (4 * a))


def per_row(ds, metric: str, row: str, across: str, kind: str = "max") -> dict[str, Any]:
    """Per value of ``row`` (e.g. lambda_): the grid point of the extremum
    of ``metric`` across ``across`` (e.g. pi_k), its value, whether that
    case is periodic, and the parabola's vertex (:func:`vertex`)."""
    out = {}
    for value in ds[row].values:
        line = ds.sel({row: value})
        y, x = line[metric].values, line[across].values
        if not np.isfinite(y).any():
            continue
        i = int(np.nanargmax(y) if kind == "max" else np.nanargmin(y))
        top = vertex(x, y, kind)
        out[str(_plain(value))] = {across: float(x[i]), metric: float(y[i]),
                                   "periodic": bool(line["periodic"].values[i] == 1),
                                   "vertex": None if top is None else list(top)}
    return out


def _plain(value: Any) -> Any:
    return value.item() if hasattr(value, "item") else value


def run_counts(ds) -> dict[str, Any]:
    """Cases done, failed, periodic, stopped at max_cycles unsettled, and
    the cases' summed wall time [s]."""
    status = ds["status"].values if "status" in ds else np.full(ds["periodic"].shape, "done")
    wall = ds["wall_time_s"].values if "wall_time_s" in ds else np.zeros(status.shape)
    return {"cases": int(status.size), "done": int((status == "done").sum()),
            "failed": int((status == "failed").sum()),
            "periodic": int((ds["periodic"].values == 1).sum()),
            "unsettled": int((ds["periodic"].values == 0).sum()),
            "wall_time_s": float(np.nansum(wall))}


def body_label(ds) -> str:
    """The swimmer's body as a figure names it, from the sweep's base case
    (the ``base_case`` attribute of :func:`open_swim_sweep`): Cd S_w / c
    and m*; the motion and the chord.  "" without one."""
    import tomllib

    case = tomllib.loads(ds.attrs.get("base_case", "")) if ds is not None else {}
    swim, motion = case.get("swim"), case.get("motion", {})
    if not swim:
        return ""
    text = rf"$m^*$ = {swim['mass_ratio']:g}"
    if swim.get("drag") == "quadratic":
        text = rf"$C_d S_w / c$ = {swim['drag_coefficient'] * swim['wetted_area_ratio']:g}, " + text
    return (text + f"; pitch {motion.get('pitch_amplitude_deg', 5.0):g}° about x/c = "
            f"{motion.get('pivot', 0.0):g}, f = {motion.get('frequency', 2.87):g} Hz, "
            f"c = {case.get('foil', {}).get('chord', 0.1):g} m")


# Axis and colour-bar labels, typeset, with units.
_LABELS = {
    "swim_speed": r"swimming speed $U_s$ [m/s]",
    "cost_of_transport": r"cost of transport $P / (M U_s)$ [J/(kg m)]",
    "cost_of_transport_star": r"$\mathrm{COT}^* = P c / (M U_s^3)$",
    "eta_p": r"$\eta_p = D U_s / P$",
}


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around the points x (midpoints, the ends mirrored)."""
    x = np.asarray(x, dtype=float)
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _titled(title: str, body: str) -> str:
    return f"{title} ({body})" if body else title


def plot_speed_histories(histories: Sequence[tuple[str, Any]], path, mark: str | None = None):
    """U(t) against t f (cycles) for each (label, Dataset of a swimmer's
    run, as ``Result.dataset`` or a run's NetCDF), with its U_s (the mean
    of its last cycle) dotted; below, |cycle mean / U_s - 1| of every cycle
    before the last (log scale), against the periodicity test's 0.5 %.
    Saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, low) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for n, (label, ds) in enumerate(histories):
        color = colors[n % len(colors)]
        t = ds["time"].values * float(ds.attrs["frequency"])
        u = ds["U"].values
        u_s = float(ds.attrs["speed"])
        top.plot(t, u, color=color, lw=1.0, label=f"{label}: $U_s$ = {u_s:.4g} m/s")
        top.axhline(u_s, color=color, lw=0.7, ls=":")
        per = int(ds.attrs["steps_per_cycle"])
        # One sample per step from t = 0; the last full cycle is U_s itself.
        cycles = u.size // per - 1
        means = np.array([u[j * per:(j + 1) * per].mean() for j in range(cycles)])
        low.semilogy(np.arange(cycles) + 1.0, np.abs(means / u_s - 1.0) + 1e-16, "o-",
                     color=color, ms=3, label=label)
    top.set_ylabel(r"swimming speed $U(t)$ [m/s]")
    top.legend(fontsize=8)
    low.axhline(5e-3, color="k", lw=0.6, ls="--")
    low.text(0.2, 5.5e-3, "0.5 %", fontsize=8)
    low.set_ylabel(r"$|\bar U_{\mathrm{cycle}} / U_s - 1|$")
    low.set_xlabel(r"$t f$ (cycles)")
    low.set_ylim(bottom=1e-5)
    fig.suptitle("Free swimmers: the speed U(t) settling, and each cycle's mean against "
                 "the last cycle's", fontsize=10)
    fig.tight_layout()
    from flexfin.plots import write_study_figure

    return write_study_figure(fig, path, mark)


def _eta_p(ds) -> Any:
    """The swimmer's propulsive efficiency D U_s / P = Cp_drag / Cp_actuator."""
    return ds["Cp_drag"] / ds["Cp_actuator"]


def plot_swim_maps(ds, path, mark: str | None = None, title: str = "",
                   marks: Sequence[tuple[str, float, float, str]] = ()):
    """Three maps over (Pi_k across, lambda up) of a one-hinge swimmer grid
    (:func:`open_swim_sweep`): U_s [m/s], the cost of transport [J/(kg m)]
    and COT*; a white cross marks a case that stopped at ``max_cycles``
    unsettled, a red star the fastest (U_s map) and the cheapest (cost
    maps) case; ``marks``: further points (label, Pi_k, lambda, marker),
    e.g. the held foils' optima, drawn hollow on every map with a legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ("swim_speed", "cost_of_transport", "cost_of_transport_star")
    pi_k, lam = ds["pi_k"].values, ds["lambda_"].values
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    unsettled = (ds["periodic"] == 0).transpose("lambda_", "pi_k").values
    for ax, key in zip(axes, keys):
        z = ds[key].transpose("lambda_", "pi_k").values
        mesh = ax.pcolormesh(_edges(pi_k), _edges(lam), z, shading="flat",
                             cmap="viridis" if key == "swim_speed" else "magma_r")
        bar = fig.colorbar(mesh, ax=ax)
        bar.set_label(_LABELS[key])
        jj, ii = np.nonzero(unsettled)
        ax.plot(pi_k[ii], lam[jj], "x", color="w", ms=6, mew=1.5)
        for label, x, y, marker in marks:
            ax.plot(x, y, marker, mfc="none", mec="tab:cyan", mew=2.0, ms=14, label=label)
        best = extremum(ds, key, "max" if key == "swim_speed" else "min")
        if best:
            ax.plot(best["pi_k"], best["lambda_"], "*", color="tab:red", ms=13, mec="w",
                    zorder=5)
        ax.set_xlabel(r"effective flexibility $\Pi_k$")
        ax.set_ylabel(r"flexion ratio $\lambda$ (hinge at $x/c$)")
        ax.set_yticks(lam)
    if marks:
        fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center",
                   ncol=len(marks), fontsize=8, frameon=False)
    fig.suptitle((title + "\n" if title else "") + "star: the fastest / the cheapest case; "
                 "white cross: stopped at max_cycles before the periodicity test was met",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.07 if marks else 0, 1, 1))
    from flexfin.plots import write_study_figure

    return write_study_figure(fig, path, mark)


def _failed(ds) -> str:
    """"; failed at Pi_k = ..." for a grid's failed cases along pi_k, or ""."""
    if "status" not in ds or "pi_k" not in ds.dims:
        return ""
    bad = ds["pi_k"].values[ds["status"].values == "failed"]
    return f"; failed at $\\Pi_k$ = {', '.join(f'{v:g}' for v in bad)}" if bad.size else ""


def plot_swim_lines(two=None, graded=None, rigid: Mapping[str, float] | None = None, path=None,
                    mark: str | None = None, title: str = ""):
    """U_s [m/s], the cost of transport [J/(kg m)] and the propulsive
    efficiency eta_p = D U_s / P of the two-hinge swimmer against its
    shared Pi_k (left column) and of the graded plates against S_ref =
    EI(0) / (rho U_ref^2 c^3), one line per profile (right column); hollow
    markers: cases stopped at ``max_cycles`` unsettled; the rigid foil's
    values (``rigid``: swim_speed, cost_of_transport, eta_p) dashed (not
    the cost per kilogram beside the plates, whose own mass differs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    keys = ("swim_speed", "cost_of_transport", "eta_p")
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex="col")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    def draw(ax, x, y, settled, color, label):
        ax.plot(x, y, "-", color=color, lw=1.0, label=label)
        ok = settled == 1
        ax.plot(x[ok], y[ok], "o", color=color, ms=4)
        ax.plot(x[settled == 0], y[settled == 0], "o", color=color, mfc="none", ms=5)

    for i, key in enumerate(keys):
        if two is not None:
            y = (_eta_p(two) if key == "eta_p" else two[key]).values
            draw(axes[i, 0], two["pi_k"].values, y, two["periodic"].values, colors[0],
                 "two hinges (0.2, 0.7)" + _failed(two))
        if graded is not None:
            for n, name in enumerate(graded["profile_label"].values):
                row = graded.sel(profile_label=name)
                y = (_eta_p(row) if key == "eta_p" else row[key]).values
                draw(axes[i, 1], graded["S_ref"].values, y, row["periodic"].values,
                     colors[n % len(colors)], str(name))
            axes[i, 1].set_xscale("log")
            # Plain numbers at round S (the log axis' labels overlap).
            axes[i, 1].set_xticks([20, 50, 100, 200, 400], ["20", "50", "100", "200", "400"])
            axes[i, 1].xaxis.set_minor_formatter(NullFormatter())
        for j, ax in enumerate(axes[i]):
            # The plates' own mass (beam.mass_ratio) is not the teardrop's:
            # their cost per kilogram is not set against the rigid foil's.
            if rigid is not None and key in rigid and not (j == 1 and key == "cost_of_transport"):
                ax.axhline(rigid[key], color="k", lw=0.8, ls="--", label="rigid")
            ax.set_ylabel(_LABELS[key])
    if graded is not None:
        axes[1, 1].set_title(r"$M$: body and plate (the plate's mass, $\rho c^2$, is not the "
                             "teardrop's)", fontsize=8)
    axes[-1, 0].set_xlabel(r"effective flexibility $\Pi_k$ (both hinges)")
    axes[-1, 1].set_xlabel(r"root stiffness $S_{\mathrm{ref}} = EI(0) / "
                           r"(\rho U_{\mathrm{ref}}^2 c^3)$"
                           rf", $U_{{\mathrm{{ref}}}}$ = {REFERENCE_SPEED:g} m/s")
    for ax in axes[0]:
        if ax.lines:
            ax.legend(fontsize=8)
    fig.suptitle((title + "\n" if title else "") + "hollow: stopped at max_cycles before the "
                 "periodicity test was met", fontsize=10)
    fig.tight_layout()
    from flexfin.plots import write_study_figure

    return write_study_figure(fig, path, mark)


# What the study reports of its fastest and cheapest cases.
_REPORTED = ("swim_speed", "start_speed", "k_swim", "St_swim", "cost_of_transport",
             "cost_of_transport_star", "A_star", "swim_speed_ripple", "Cp_actuator", "cycles")


def _summary(ds, coords: Sequence[str]) -> dict[str, Any]:
    """Counts, the fastest and the cheapest (in COT and in COT*) case."""
    out: dict[str, Any] = {"counts": run_counts(ds)}
    for name, (key, kind) in {"fastest": ("swim_speed", "max"),
                              "cheapest": ("cost_of_transport", "min"),
                              "cheapest_star": ("cost_of_transport_star", "min")}.items():
        best = extremum(ds, key, kind) if key in ds else {}
        if best:
            point = ds.sel({c: best[c] for c in coords})
            best |= {k: float(point[k]) for k in _REPORTED if k in point}
            best["eta_p"] = float(_eta_p(point))
        out[name] = best
    return out


def draw_study(out: Path, *, one=None, two=None, graded=None,
               histories: Sequence[tuple[str, Any]] = (), rigid: Mapping[str, float] | None = None,
               marks: Sequence[tuple[str, float, float, str]] = (),
               mark: str | None = None) -> dict[str, Any]:
    """Draw the study's figures into ``out`` (:data:`SWIM_FILES`, each where
    its data are given) from the grids of :func:`open_swim_sweep` (``one``:
    one hinge over lambda x Pi_k; ``two``: two hinges over Pi_k;
    ``graded``: profile x EI) and the runs of ``histories`` (label,
    Dataset); ``marks``: points drawn on the maps (:func:`plot_swim_maps`).
    Returns their numbers: counts, the fastest and the cheapest cases, and
    for one hinge the fastest, the resonant (A*) and the cheapest (COT*)
    Pi_k per lambda (:func:`per_row`)."""
    out = Path(out)
    data: dict[str, Any] = {}
    if histories:
        plot_speed_histories(histories, out / SWIM_FILES[0], mark)
    if one is not None:
        plot_swim_maps(one, out / SWIM_FILES[1], mark, marks=marks,
                       title=_titled("One hinge, free swimming", body_label(one)))
        data["one_hinge"] = _summary(one, ("lambda_", "pi_k"))
        data["one_hinge"]["per_lambda"] = {
            key: per_row(one, key, "lambda_", "pi_k", kind)
            for key, kind in (("swim_speed", "max"), ("A_star", "max"),
                              ("cost_of_transport_star", "min"))}
    if two is not None or graded is not None:
        plot_swim_lines(two, graded, rigid, out / SWIM_FILES[2], mark,
                        title=_titled("Two hinges and graded plates, free swimming",
                                      body_label(two if two is not None else graded)))
    if two is not None:
        data["two_hinges"] = _summary(two, ("pi_k",))
    if graded is not None:
        data["graded"] = {str(p): _summary(graded.sel(profile_label=p), ("EI",))
                          for p in graded["profile_label"].values}
    return data
