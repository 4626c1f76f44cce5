"""Figures drawn from a Result (never from the solver's internals), and the
paper's study figures (Figs. 2-7) and validation plots drawn from plain
numbers.

The study plots (``plot_convergence`` ... ``plot_energy_balance``) take dicts
of numbers and NumPy arrays, built by :mod:`flexfin.paper_figures` and
:mod:`flexfin.validation`; they know
nothing about sweeps or the solver. NaN (a failed or missing case) leaves a
gap in a curve.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas
directly, not through pyplot, so plotting works without a display, in worker
processes, and without changing the caller's global matplotlib backend.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from flexfin.results import period as results_period

__all__ = [
    "plot_snapshot",
    "wake_node_strength",
    "plot_convergence",
    "plot_moore",
    "plot_one_hinge",
    "plot_one_hinge_prime",
    "plot_two_hinges",
    "plot_deflections",
    "plot_garrick_validation",
    "plot_energy_balance",
]


def wake_node_strength(mu: np.ndarray) -> np.ndarray:
    """Counterclockwise point-vortex strength at the wake nodes (m^2/s).

    A constant-strength doublet panel equals two point vortices of opposite
    sign at its end points (Katz & Plotkin, ch. 10). With the wake stored
    oldest node first (see :mod:`flexfin.wake`), node j carries
    Gamma_j = mu_j - mu_{j-1}, with mu = 0 beyond both ends. Returns one
    value per node (len(mu) + 1); the last node sits on the trailing edge.
    """
    mu = np.asarray(mu, dtype=float)
    padded = np.concatenate([[0.0], mu, [0.0]])
    return padded[1:] - padded[:-1]


def _metric_title(metrics: dict) -> str:
    parts = []
    for key, label in (("Ct", "$C_t$"), ("Cp", "$C_p$"), ("eta", r"$\eta$")):
        value = metrics.get(key, math.nan)
        parts.append(f"{label} = {value:.4g}" if value is not None else f"{label} = nan")
    return ",  ".join(parts)


def _draw_body_and_wake(ax, ds, chord: float) -> None:
    """Filled foil outline and the wake, nodes coloured by vortex strength."""
    if "body_x" in ds and "body_y" in ds:
        ax.fill(ds["body_x"].values / chord, ds["body_y"].values / chord,
                color="0.25", edgecolor="black", linewidth=0.6, zorder=3)
    if "wake_x" in ds and "wake_y" in ds and ds.sizes.get("wake_node", 0) > 0:
        x = ds["wake_x"].values / chord
        y = ds["wake_y"].values / chord
        ax.plot(x, y, color="0.6", linewidth=0.6, zorder=1)
        if "wake_mu" in ds and ds["wake_mu"].size == x.size - 1 and x.size > 1:
            # The trailing-edge node's vortex cancels the body's TE vorticity
            # (Kutta condition): it is no free vortex, so it is not coloured.
            gamma = wake_node_strength(ds["wake_mu"].values)[:-1]
            x, y = x[:-1], y[:-1]
            # A few strong vortices in a rolled-up wake would wash out the
            # colours of all others; saturate at the 98th percentile instead.
            limit = float(np.percentile(np.abs(gamma), 98)) if gamma.size else 0.0
            norm = Normalize(-limit, limit) if limit > 0 else Normalize(-1.0, 1.0)
            points = ax.scatter(x, y, c=gamma, cmap="RdBu_r", norm=norm, s=10,
                                linewidths=0, zorder=2)
            ax.figure.colorbar(points, ax=ax, shrink=0.8, pad=0.02, extend="both",
                               label=r"vortex strength $\Gamma$ (m$^2$/s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x/c$")
    ax.set_ylabel("$y/c$")


def _draw_histories(ax, ds, chord: float) -> None:
    """Thrust (left axis) and TE excursion (right axis) against t/T."""
    period = results_period(ds)
    time = ds["time"].values
    t = time / period if period else time
    ax.set_xlabel("$t/T$" if period else "$t$ (s)")
    if "thrust" in ds:
        ax.plot(t, ds["thrust"].values, color="tab:blue", linewidth=0.9)
        ax.set_ylabel("thrust (N/m)", color="tab:blue")
    if "te_y" in ds:
        right = ax.twinx() if "thrust" in ds else ax
        right.plot(t, ds["te_y"].values / chord, color="tab:red", linewidth=0.9)
        right.set_ylabel("trailing edge $y/c$", color="tab:red")
    ax.grid(True, alpha=0.3)


def plot_snapshot(result, path) -> Path:
    """Write a PNG of the final foil and wake, and the time histories.

    Uses ``result.dataset``: ``body_x``, ``body_y`` (m), ``wake_x``,
    ``wake_y`` (m), ``wake_mu`` (m^2/s), ``thrust`` (N/m) and ``te_y`` (m)
    against ``time`` (s), and ``attrs["chord"]`` (m); lengths are drawn in
    chords. The title gives Ct, Cp and eta from ``result.metrics``. Any
    variable that is absent is left out of the figure.
    """
    ds = result.dataset
    chord = float(ds.attrs.get("chord", 1.0))
    has_history = "time" in ds.coords and ("thrust" in ds or "te_y" in ds) \
        and ds.sizes.get("time", 0) > 0
    fig = Figure(figsize=(10, 7.5 if has_history else 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    if has_history:
        top, bottom = fig.subplots(2, 1, height_ratios=[1.3, 1])
    else:
        top, bottom = fig.subplots(1, 1), None
    _draw_body_and_wake(top, ds, chord)
    top.set_title(_metric_title(result.metrics))
    if bottom is not None:
        _draw_histories(bottom, ds, chord)
    path = Path(path)
    fig.savefig(path, dpi=150, format="png")
    return path


# --------------------------------------------------------------------------
# Study figures (paper Figs. 2-7) from plain numbers
# --------------------------------------------------------------------------

_LABELS = {
    "A_star": "$A^*$",
    "Ct": "$C_t$",
    "Cp": "$C_p$",
    "eta": r"$\eta$",
    "Ct_prime": "$C_t'$",
    "Cp_prime": "$C_p'$",
}
_PI_K = r"$\Pi_k$"


def _new_figure(nrows: int, ncols: int, size: tuple[float, float]):
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, format="png")
    return path


def _panel_tag(ax, tag: str) -> None:
    ax.set_title(f"({tag})", loc="left", fontsize=10, fontweight="bold")


def _lambda_colors(lambdas) -> list:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    n = len(lambdas)
    return [cmap(0.9 * i / max(n - 1, 1)) for i in range(n)]


def _with_rigid(pi_k, values, rigid_value):
    """Prepend the rigid foil (Pi_k = 0) to a curve when it is known."""
    pi_k = np.asarray(pi_k, dtype=float)
    values = np.asarray(values, dtype=float)
    if rigid_value is None or not np.isfinite(rigid_value):
        return pi_k, values
    return np.concatenate([[0.0], pi_k]), np.concatenate([[rigid_value], values])


def _rigid_marker(ax, value, label: bool) -> None:
    if value is not None and np.isfinite(value):
        ax.plot([0.0], [value], marker="*", color="black", markersize=11, linestyle="none",
                zorder=5, label="rigid ($\\Pi_k = 0$)" if label else None)


def plot_convergence(data: dict, path) -> Path:
    """Fig. 2: eta against time steps per cycle and against body panels.

    ``data``: ``steps`` (N_t values), ``eta_steps``, ``panels_at_steps`` (the
    panel count held fixed), ``panels`` (N_p values), ``eta_panels``,
    ``steps_at_panels``, and ``lambda``, ``pi_k`` for the title.
    """
    fig, axes = _new_figure(1, 2, (10, 4))
    a, b = axes[0]
    a.plot(data["steps"], data["eta_steps"], "o-", color="tab:blue")
    a.set_xlabel("time steps per cycle $N_t$")
    a.set_ylabel(r"$\eta$")
    a.set_title(f"$N_p$ = {data['panels_at_steps']}")
    b.plot(data["panels"], data["eta_panels"], "s-", color="tab:red")
    b.set_xlabel("body panels $N_p$")
    b.set_ylabel(r"$\eta$")
    b.set_title(f"$N_t$ = {data['steps_at_panels']}")
    for ax, tag in ((a, "a"), (b, "b")):
        ax.grid(True, alpha=0.3)
        _panel_tag(ax, tag)
    fig.suptitle(rf"Discretization: one hinge, $\lambda$ = {data['lambda']:g}, "
                 rf"$\Pi_k$ = {data['pi_k']:g}")
    return _save(fig, path)


def plot_moore(data: dict, path) -> Path:
    """Fig. 3: Ct and Cp against f c / U for Moore's LE-spring plate.

    ``data``: ``S`` (Moore stiffnesses), ``k`` (BEM reduced frequencies),
    ``Ct``, ``Cp`` (BEM, shape (len(S), len(k))), ``k_theory`` (fine grid),
    ``Ct_theory``, ``Cp_theory`` (shape (len(S), len(k_theory))), ``heave``
    (h0/c) for the title.
    """
    fig, axes = _new_figure(1, 2, (10, 4))
    colors = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange"]
    for j, key in enumerate(("Ct", "Cp")):
        ax = axes[0][j]
        for i, S in enumerate(data["S"]):
            color = colors[i % len(colors)]
            ax.plot(data["k_theory"], np.asarray(data[f"{key}_theory"])[i], "-", color=color,
                    label=f"Moore, $S$ = {S:g}")
            ax.plot(data["k"], np.asarray(data[key])[i], "o", color=color,
                    label=f"BEM, $S$ = {S:g}")
        ax.set_xlabel("reduced frequency $f c / U$")
        ax.set_ylabel(_LABELS[key])
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.grid(True, alpha=0.3)
        _panel_tag(ax, "ab"[j])
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"Heaving plate with a torsional spring at the LE (Moore 2014), "
                 f"$h_0/c$ = {data['heave']:g}")
    return _save(fig, path)


def _actuator_efficiency(data: dict, row: int | None = None):
    """Ct / Cp_actuator (the energy efficiency) of a curve, or of one row
    of a grid; None where either is missing."""
    if "Cp_actuator" not in data or "Ct" not in data:
        return None
    ct, cp = np.asarray(data["Ct"], dtype=float), np.asarray(data["Cp_actuator"], dtype=float)
    if row is not None:
        ct, cp = ct[row], cp[row]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(cp > 0, ct / cp, np.nan)


def _curves_panel(ax, pi_k, lambdas, grid, rigid_value, label_rigid=True, legend_title=None):
    colors = _lambda_colors(lambdas)
    for i, lam in enumerate(lambdas):
        x, y = _with_rigid(pi_k, np.asarray(grid)[i], rigid_value)
        ax.plot(x, y, "o-", color=colors[i], markersize=4, label=rf"$\lambda$ = {lam:g}")
    _rigid_marker(ax, rigid_value, label_rigid)
    ax.set_xlabel(_PI_K)
    ax.grid(True, alpha=0.3)


def plot_one_hinge(data: dict, path) -> Path:
    """Fig. 4: A*, Ct, Cp and eta against Pi_k, one curve per lambda.

    ``data``: ``lambda`` (n_l), ``pi_k`` (n_p), for each of ``A_star``,
    ``Ct``, ``Cp``, ``eta`` an (n_l, n_p) array, and ``rigid`` (a dict of
    the rigid foil's metrics, drawn at Pi_k = 0), may be empty.
    """
    fig, axes = _new_figure(2, 2, (10, 8))
    rigid = data.get("rigid") or {}
    for ax, key, tag in zip(axes.ravel(), ("A_star", "Ct", "Cp", "eta"), "abcd"):
        _curves_panel(ax, data["pi_k"], data["lambda"], data[key], rigid.get(key), key == "A_star")
        ax.set_ylabel(_LABELS[key])
        _panel_tag(ax, tag)
    if "Cp_actuator" in data:
        colors = _lambda_colors(data["lambda"])
        for i, _ in enumerate(data["lambda"]):
            x, y = _with_rigid(data["pi_k"], _actuator_efficiency(data, i),
                               _actuator_efficiency(rigid) if rigid else None)
            axes[1][1].plot(x, y, "--", color=colors[i], linewidth=1.0)
        axes[1][1].set_ylabel(r"$\eta$ (solid), $\eta_{actuator}$ (dashed)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("One flexible hinge at $x/c = \\lambda$")
    return _save(fig, path)


def _contour_map(ax, fig, pi_k, lambdas, values, eta, title):
    """Filled contours of ``values`` in the (Pi_k, lambda) plane, dotted
    eta contours on top; needs at least 2 x 2 points."""
    pi_k = np.asarray(pi_k, dtype=float)
    lambdas = np.asarray(lambdas, dtype=float)
    z = np.ma.masked_invalid(np.asarray(values, dtype=float))
    if pi_k.size < 2 or lambdas.size < 2 or z.count() < 4:
        ax.text(0.5, 0.5, "too few points for a contour map", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_title(title)
        return
    filled = ax.contourf(pi_k, lambdas, z, levels=12, cmap="viridis")
    fig.colorbar(filled, ax=ax, shrink=0.9)
    e = np.ma.masked_invalid(np.asarray(eta, dtype=float))
    if e.count() >= 4 and np.ptp(e.compressed()) > 0:
        lines = ax.contour(pi_k, lambdas, e, levels=6, colors="white", linestyles="dotted",
                           linewidths=1.3)
        ax.clabel(lines, fmt="%.2f", fontsize=7, inline=True)
    ax.plot(*np.meshgrid(pi_k, lambdas), "k.", markersize=2)
    ax.set_xlabel(_PI_K)
    ax.set_ylabel(r"$\lambda$")
    ax.set_title(title)


def plot_one_hinge_prime(data: dict, path) -> Path:
    """Fig. 5: Ct' and Cp' against Pi_k, and their contour maps in the
    (Pi_k, lambda) plane with dotted contours of eta.

    ``data`` as for :func:`plot_one_hinge`, with ``Ct_prime``, ``Cp_prime``
    and ``eta`` arrays.
    """
    fig, axes = _new_figure(2, 2, (11, 8.5))
    rigid = data.get("rigid") or {}
    for ax, key, tag in zip(axes[0], ("Ct_prime", "Cp_prime"), "ab"):
        _curves_panel(ax, data["pi_k"], data["lambda"], data[key], rigid.get(key), key == "Ct_prime")
        ax.set_ylabel(_LABELS[key])
        _panel_tag(ax, tag)
    axes[0][0].legend(fontsize=8)
    # The maps include the rigid column (Pi_k = 0) when it is known.
    pi_k = np.asarray(data["pi_k"], dtype=float)
    lambdas = np.asarray(data["lambda"], dtype=float)

    def with_rigid_column(key):
        grid = np.asarray(data[key], dtype=float)
        value = rigid.get(key)
        if value is None or not np.isfinite(value):
            return pi_k, grid
        column = np.full((grid.shape[0], 1), float(value))
        return np.concatenate([[0.0], pi_k]), np.concatenate([column, grid], axis=1)

    for ax, key, tag in zip(axes[1], ("Ct_prime", "Cp_prime"), "cd"):
        x, z = with_rigid_column(key)
        _, e = with_rigid_column("eta")
        _contour_map(ax, fig, x, lambdas, z, e,
                     f"{_LABELS[key]} (dotted: $\\eta$)")
        _panel_tag(ax, tag)
    fig.suptitle("One flexible hinge: thrust and power scaled by the TE amplitude")
    return _save(fig, path)


def plot_two_hinges(data: dict, path) -> Path:
    """Fig. 6: A*, Ct (and Ct'), Cp (and Cp'), eta against Pi_k of the
    two-hinge foil, beside the one-hinge curves.

    ``data``: ``pi_k`` and the metrics (1-D) of the two-hinge foil,
    ``positions`` (the hinges' x/c), ``rigid`` (dict, may be empty) and
    ``one_hinge`` (the dict of :func:`plot_one_hinge`, or None).
    """
    fig, axes = _new_figure(2, 2, (10, 8))
    rigid = data.get("rigid") or {}
    one = data.get("one_hinge")
    where = " and ".join(f"{p:g}" for p in data.get("positions", ()))
    for ax, key, tag in zip(axes.ravel(), ("A_star", "Ct", "Cp", "eta"), "abcd"):
        if one is not None:
            colors = _lambda_colors(one["lambda"])
            for i, lam in enumerate(one["lambda"]):
                x, y = _with_rigid(one["pi_k"], np.asarray(one[key])[i], rigid.get(key))
                ax.plot(x, y, "-", color=colors[i], linewidth=1.0, alpha=0.6,
                        label=rf"one hinge, $\lambda$ = {lam:g}")
        x, y = _with_rigid(data["pi_k"], data[key], rigid.get(key))
        ax.plot(x, y, "o-", color="black", linewidth=2.0, markersize=5,
                label=f"two hinges ({where})")
        _rigid_marker(ax, rigid.get(key), False)
        ax.set_xlabel(_PI_K)
        ax.set_ylabel(_LABELS[key])
        ax.grid(True, alpha=0.3)
        _panel_tag(ax, tag)
        prime = {"Ct": "Ct_prime", "Cp": "Cp_prime"}.get(key)
        if prime is not None and prime in data:
            right = ax.twinx()
            x, y = _with_rigid(data["pi_k"], data[prime], rigid.get(prime))
            right.plot(x, y, "s--", color="tab:red", markersize=4, linewidth=1.2)
            right.set_ylabel(f"{_LABELS[prime]} (two hinges, dashed)", color="tab:red")
    if "Cp_actuator" in data:
        x, y = _with_rigid(data["pi_k"], _actuator_efficiency(data),
                           _actuator_efficiency(rigid) if rigid else None)
        axes[1][1].plot(x, y, "--", color="black", linewidth=1.5,
                        label=r"two hinges, $\eta_{actuator}$")
        axes[1][1].set_ylabel(r"$\eta$ (solid), $\eta_{actuator}$ (dashed)")
        axes[1][1].legend(fontsize=7)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Two flexible hinges at $x/c$ = {where}, equal $\\Pi_k$")
    return _save(fig, path)


def plot_deflections(data: dict, path) -> Path:
    """Fig. 7: theta_0 (the prescribed pitch) and the relative deflections
    theta_1, theta_2 over one cycle, one panel per Pi_k.

    ``data``: ``cases``, a list of dicts with ``pi_k``, ``t`` (t/T from 0
    to 1) and ``theta`` (n_t, n_elements) in degrees (column 0 absolute,
    the others relative to the element ahead).
    """
    cases = data["cases"]
    n = max(len(cases), 1)
    fig, axes = _new_figure(1, n, (4.2 * n, 3.8))
    styles = [("black", "-"), ("tab:blue", "--"), ("tab:red", "-."), ("tab:green", ":")]
    for ax, case, tag in zip(axes[0], cases, "abcdefgh"):
        theta = np.asarray(case["theta"], dtype=float)
        for j in range(theta.shape[1]):
            color, style = styles[j % len(styles)]
            ax.plot(case["t"], theta[:, j], style, color=color, label=rf"$\theta_{j}$")
        ax.set_title(rf"$\Pi_k$ = {case['pi_k']:g}")
        ax.set_xlabel("$t/T$")
        ax.set_ylabel("angle (deg)")
        ax.set_xlim(0.0, 1.0)
        ax.grid(True, alpha=0.3)
        _panel_tag(ax, tag)
    if cases:
        axes[0][0].legend(fontsize=8, loc="lower left")
    fig.suptitle(r"Two hinges: $\theta_0$ prescribed, $\theta_1$, $\theta_2$ relative "
                 "to the element ahead, over the last cycle")
    return _save(fig, path)


# --------------------------------------------------------------------------
# Validation plots
# --------------------------------------------------------------------------

def plot_garrick_validation(data: dict, path) -> Path:
    """BEM against Garrick's small-amplitude theory, pure heave and pure
    pitch (about the LE): Ct and Cp against f c / U.

    ``data``: for ``heave`` and ``pitch`` (each may be absent) a dict with
    ``k``, ``Ct``, ``Cp`` (BEM points), ``k_theory``, ``Ct_theory``,
    ``Cp_theory`` (lines).
    """
    kinds = [kind for kind in ("heave", "pitch") if data.get(kind)]
    n = max(len(kinds), 1)
    fig, axes = _new_figure(n, 2, (10, 3.8 * n))
    for row, kind in enumerate(kinds):
        d = data[kind]
        for col, key in enumerate(("Ct", "Cp")):
            ax = axes[row][col]
            ax.plot(d["k_theory"], d[f"{key}_theory"], "-", color="tab:blue", label="Garrick")
            ax.plot(d["k"], d[key], "o", color="tab:red", label="BEM")
            ax.axhline(0.0, color="0.5", linewidth=0.6)
            ax.set_xlabel("reduced frequency $f c / U$")
            ax.set_ylabel(_LABELS[key])
            ax.set_title(f"pure {kind}")
            ax.grid(True, alpha=0.3)
        axes[row][0].legend(fontsize=8)
    fig.suptitle("Thin rigid foil at small amplitude ($St \\approx 0.02$) against Garrick (1936)")
    return _save(fig, path)


def plot_energy_balance(data: dict, path) -> Path:
    """Instantaneous powers over the last cycle: actuator against fluid plus
    damper; their cycle means in the legend.

    ``data``: ``t`` (t/T), ``power_actuator``, ``power_fluid``,
    ``power_damping`` (W/m), and ``title``.
    """
    fig, axes = _new_figure(1, 1, (8, 4))
    ax = axes[0][0]
    t = np.asarray(data["t"], dtype=float)
    act = np.asarray(data["power_actuator"], dtype=float)
    fl = np.asarray(data["power_fluid"], dtype=float)
    dmp = np.asarray(data["power_damping"], dtype=float)

    def mean(x):
        return float(np.mean(x)) if x.size else math.nan

    ax.plot(t, act, "-", color="black", label=f"actuator (mean {mean(act):.4g} W/m)")
    ax.plot(t, fl + dmp, "--", color="tab:red",
            label=f"fluid + damper (mean {mean(fl + dmp):.4g} W/m)")
    ax.plot(t, fl, ":", color="tab:blue", label=f"fluid (mean {mean(fl):.4g} W/m)")
    ax.plot(t, dmp, "-.", color="tab:green", label=f"damper (mean {mean(dmp):.4g} W/m)")
    ax.set_xlabel("$t/T$ (last cycle)")
    ax.set_ylabel("power (W/m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(data.get("title", "energy balance"))
    return _save(fig, path)
