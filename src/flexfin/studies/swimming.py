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
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DRAG", "MASS_RATIO", "REFERENCE_SPEED", "drag_area", "start_speed", "sweep_text",
           "open_swim_sweep", "profile_name", "extremum", "plot_speed_histories",
           "plot_swim_maps", "plot_swim_lines", "draw_study", "SWIM_FILES"]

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


def start_speed(case, bracket: tuple[float, float] = (0.02, 3.0), rtol: float = 1e-3) -> float:
    """The speed U [m/s] at which the linear model's held foil makes the
    thrust the swimmer's drag asks for: Ct_lin(k = f c / U) = Cd S_w / c
    (the balance T = D with T = rho U^2 c Ct / 2, D = rho Cd S_w U^2 / 2).

    An estimate to start a free swimmer at (``fluid.speed``): the linear
    model is a small-amplitude one (measured at the paper's 5 deg on the
    one-hinge grid: within 2-8 % of the time domain's U_s near U_s of the
    rigid foil, 23 % below it where the soft lambda = 0 foil barely
    swims).  The hinges' Pi_k does not depend on U; a ``[beam]`` must give
    ``beam.EI`` (its S would change with U).  Root of ln U by Brent's
    method on ``bracket`` [m/s] to ``rtol``; ValueError where the held
    thrust does not cross the drag inside it."""
    from scipy.optimize import brentq

    from flexfin.linear.maps import linear_metrics

    target = drag_area(case)
    if case.beam is not None and case.beam.EI is None:
        raise ValueError("start_speed needs beam.EI (N m^2): beam.S = EI / (rho U^2 c^3) "
                         "would change the plate with U")
    held = case.with_updates({"swim": None})

    def excess(log_u: float) -> float:
        with warnings.catch_warnings():
            # 5 deg is outside the linear model's 10 % range: an estimate is all we ask.
            warnings.simplefilter("ignore")
            ct = linear_metrics(held.with_updates({"fluid.speed": math.exp(log_u)}))["Ct"]
        return ct - target

    lo, hi = (math.log(u) for u in bracket)
    if not excess(lo) > 0.0 > excess(hi):
        raise ValueError(f"the linear model's held thrust Ct does not cross Cd S_w / c = "
                         f"{target:g} between U = {bracket[0]:g} and {bracket[1]:g} m/s")
    return math.exp(brentq(excess, lo, hi, xtol=rtol))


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
        out += ["", "[[axis.zip]]", f"key = {_toml_value(key)}", f"name = {_toml_value(names[key])}",
                f"values = {_toml_list([p[key] for p in points])}"]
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

    import xarray as xr

    periodic = np.full(files.shape, np.nan)
    limit = np.full(files.shape, np.nan)
    for index, name in np.ndenumerate(files):
        path = folder / str(name)
        if not name or not path.exists():
            continue
        with xr.open_dataset(path) as ds:
            info = json.loads(ds.attrs["info_json"])
            case = tomllib.loads(ds.attrs["case_toml"])
        periodic[index] = float(bool(info.get("periodic")))
        limit[index] = float(case["solver"]["max_cycles"])
    return {"periodic": periodic, "max_cycles": limit}


def open_swim_sweep(folder) -> Any:
    """The Dataset of a sweep written from :func:`sweep_text`, its ``case``
    axis unstacked into a grid: (lambda_, pi_k) for hinges at varying
    positions, (pi_k) for a shared Pi_k, (profile, EI) for graded plates
    (EI [N m^2], with the coordinate S_ref = EI / (rho U_ref^2 c^3) at
    :data:`REFERENCE_SPEED`).  Adds ``periodic`` (1: the run met the
    periodicity test; 0: it stopped at ``max_cycles``; NaN: not done),
    ``max_cycles`` and ``start_speed`` [m/s] (the speed it started at)."""
    import xarray as xr

    from flexfin.sweep import open_sweep

    folder = Path(folder)
    ds = open_sweep(folder)
    facts = _case_facts(folder, ds["file"].values)
    for key, values in facts.items():
        ds[key] = ("case", values)
    ds["periodic"].attrs = {"long_name": "the run met the periodicity test (1) or stopped at "
                                         "max_cycles (0)"}
    if "EI" in ds.coords:
        names = [profile_name(p, e, t) for p, e, t in zip(
            ds["profile"].values, ds["exponent"].values, ds["tip_ratio"].values)]
        ds = ds.assign_coords(profile_name=("case", names))
        grid = ds.set_index(case=["profile_name", "EI"]).unstack("case")
        grid = grid.rename({"profile_name": "profile_label"})
        manifest = json.loads((folder / "cases.json").read_text())
        base = manifest["base"]
        rho = base.get("fluid", {}).get("density", 1000.0)
        chord = base.get("foil", {}).get("chord", 0.1)
        grid = grid.assign_coords(S_ref=("EI", grid["EI"].values
                                         / (rho * REFERENCE_SPEED**2 * chord**3)))
        return grid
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
    out["periodic"] = bool(ds["periodic"].values[index] == 1)
    return out


def _plain(value: Any) -> Any:
    return value.item() if hasattr(value, "item") else value


# Axis and colour-bar labels, typeset, with units.
_LABELS = {
    "swim_speed": r"swimming speed $U_s$ [m/s]",
    "cost_of_transport": r"cost of transport $P / (M U_s)$ [J/(kg m)]",
    "cost_of_transport_star": r"$\mathrm{COT}^* = P c / (M U_s^3)$",
    "k_swim": r"$k = f c / U_s$",
    "eta_p": r"$\eta_p = D U_s / P$",
}


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around the points x (midpoints, the ends mirrored)."""
    x = np.asarray(x, dtype=float)
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def plot_speed_histories(histories: Sequence[tuple[str, Any]], path, mark: str | None = None):
    """U(t) against t f (cycles) for each (label, Dataset of a swimmer's
    run, as ``flexfin.open_result(...).dataset`` or a run's NetCDF), with
    each run's mean U_s of its last cycle as a dotted line; the lower panel
    U / U_s - 1 of each run's cycle means (log scale), to show the
    approach.  Saved to ``path``."""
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
        cycles = (u.size - 1) // per
        means = np.array([u[1 + j * per:1 + (j + 1) * per].mean() for j in range(cycles)])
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


def plot_swim_maps(ds, path, mark: str | None = None, title: str = ""):
    """Three maps over (Pi_k across, lambda up) of a one-hinge swimmer grid
    (:func:`open_swim_sweep`): U_s [m/s], the cost of transport [J/(kg m)]
    and COT*; a cross marks a case that stopped at ``max_cycles``
    unsettled, a star the fastest (U_s map) and the cheapest (cost maps)
    case."""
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
        best = extremum(ds, key, "max" if key == "swim_speed" else "min")
        if best:
            ax.plot(best["pi_k"], best["lambda_"], "*", color="tab:red", ms=14, mec="w")
        ax.set_xlabel(r"effective flexibility $\Pi_k$")
        ax.set_ylabel(r"flexion ratio $\lambda$ (hinge at $x/c$)")
        ax.set_yticks(lam)
    fig.suptitle((title + "\n" if title else "") + "star: the fastest / the cheapest case; "
                 "white cross: stopped at max_cycles before the periodicity test was met",
                 fontsize=10)
    fig.tight_layout()
    from flexfin.plots import write_study_figure

    return write_study_figure(fig, path, mark)


def plot_swim_lines(two=None, graded=None, rigid: Mapping[str, float] | None = None, path=None,
                    mark: str | None = None, title: str = ""):
    """U_s [m/s], the cost of transport [J/(kg m)] and the propulsive
    efficiency eta_p = D U_s / P of the two-hinge swimmer against its
    shared Pi_k (left column) and of the graded plates against S_ref =
    EI(0) / (rho U_ref^2 c^3), one line per profile (right column); hollow
    markers: cases stopped at ``max_cycles`` unsettled; the rigid foil's
    values (``rigid``: swim_speed, cost_of_transport, eta_p) as dashed
    lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
                 "two hinges (0.2, 0.7)")
        if graded is not None:
            for n, name in enumerate(graded["profile_label"].values):
                row = graded.sel(profile_label=name)
                y = (_eta_p(row) if key == "eta_p" else row[key]).values
                draw(axes[i, 1], graded["S_ref"].values, y, row["periodic"].values,
                     colors[n % len(colors)], str(name))
            axes[i, 1].set_xscale("log")
        for ax in axes[i]:
            if rigid is not None and key in rigid:
                ax.axhline(rigid[key], color="k", lw=0.8, ls="--", label="rigid")
            ax.set_ylabel(_LABELS[key])
    axes[-1, 0].set_xlabel(r"effective flexibility $\Pi_k$ (both hinges)")
    axes[-1, 1].set_xlabel(r"root stiffness $S_{\mathrm{ref}} = EI(0) / (\rho U_{\mathrm{ref}}^2 c^3)$"
                           rf", $U_{{\mathrm{{ref}}}}$ = {REFERENCE_SPEED:g} m/s")
    for ax in axes[0]:
        if ax.lines:
            ax.legend(fontsize=8)
    fig.suptitle((title + "\n" if title else "") + "hollow: stopped at max_cycles before the "
                 "periodicity test was met", fontsize=10)
    fig.tight_layout()
    from flexfin.plots import write_study_figure

    return write_study_figure(fig, path, mark)


def _counts(ds) -> dict[str, int]:
    """Cases done, failed, periodic, and stopped at max_cycles unsettled."""
    status = ds["status"].values
    return {"cases": int(status.size), "done": int((status == "done").sum()),
            "failed": int((status == "failed").sum()),
            "periodic": int((ds["periodic"].values == 1).sum()),
            "unsettled": int((ds["periodic"].values == 0).sum()),
            "wall_time_s": float(np.nansum(ds["wall_time_s"].values))}


def _summary(ds, coords: Sequence[str]) -> dict[str, Any]:
    """Counts, the fastest and the cheapest (in COT and in COT*) case."""
    out: dict[str, Any] = {"counts": _counts(ds)}
    for name, (key, kind) in {"fastest": ("swim_speed", "max"),
                              "cheapest": ("cost_of_transport", "min"),
                              "cheapest_star": ("cost_of_transport_star", "min")}.items():
        best = extremum(ds, key, kind)
        if best:
            at = {c: best[c] for c in coords}
            point = ds.sel(at)
            best |= {k: float(point[k]) for k in ("swim_speed", "k_swim", "St_swim",
                                                  "cost_of_transport", "cost_of_transport_star",
                                                  "A_star", "swim_speed_ripple")}
            best["eta_p"] = float(_eta_p(point))
        out[name] = best
    return out


def draw_study(out: Path, *, one=None, two=None, graded=None,
               histories: Sequence[tuple[str, Any]] = (), rigid: Mapping[str, float] | None = None,
               mark: str | None = None) -> dict[str, Any]:
    """Draw the study's figures into ``out`` (:data:`SWIM_FILES`, each where
    its data are given) from the grids of :func:`open_swim_sweep` (``one``:
    one hinge over lambda x Pi_k; ``two``: two hinges over Pi_k;
    ``graded``: profile x EI) and the runs of ``histories`` (label,
    Dataset); return their numbers (counts, fastest, cheapest)."""
    out = Path(out)
    data: dict[str, Any] = {}
    if histories:
        plot_speed_histories(histories, out / SWIM_FILES[0], mark)
    if one is not None:
        plot_swim_maps(one, out / SWIM_FILES[1], mark, title="One hinge, free swimming")
        data["one_hinge"] = _summary(one, ("lambda_", "pi_k"))
    if two is not None or graded is not None:
        plot_swim_lines(two, graded, rigid, out / SWIM_FILES[2], mark,
                        title="Two hinges and graded plates, free swimming")
    if two is not None:
        data["two_hinges"] = _summary(two, ("pi_k",))
    if graded is not None:
        data["graded"] = {str(p): _summary(graded.sel(profile_label=p), ("EI",))
                          for p in graded["profile_label"].values}
    return data
