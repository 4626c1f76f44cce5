"""The paper's study figures (Figs. 2-7) and the validation plots, drawn
from plain numbers and NumPy arrays built by :mod:`flexfin.studies.paper`
and :mod:`flexfin.studies.validation` (they know nothing about sweeps or the
solver). NaN (a failed or missing case) leaves a gap in a curve."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from flexfin.plots.common import _LABELS, _PI_K, _lambda_colors, _new_figure, _save


def _suptitle(fig: Figure, title: str, data: Mapping[str, Any]) -> None:
    """The figure's title, with the study's base case (``data["case"]``,
    a :func:`case_label`) as a second line when known."""
    case = data.get("case")
    fig.suptitle(f"{title}\n{case}" if case else title, fontsize=11)


def _panel_tag(ax, tag: str) -> None:
    ax.set_title(f"({tag})", loc="left", fontsize=10, fontweight="bold")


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


def plot_convergence(data: dict, path=None) -> Figure:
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
    _suptitle(fig, rf"Discretization: one hinge, $\lambda$ = {data['lambda']:g}, "
                   rf"$\Pi_k$ = {data['pi_k']:g}", data)
    return _save(fig, path)


def plot_moore(data: dict, path=None) -> Figure:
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
    _suptitle(fig, f"Heaving plate with a torsional spring at the LE (Moore 2014), "
                   f"$h_0/c$ = {data['heave']:g}", data)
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


def plot_one_hinge(data: dict, path=None) -> Figure:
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
        axes[1][1].set_ylabel(r"$\eta$ (solid), $\eta_{\mathrm{actuator}}$ (dashed)")
    axes[0][0].legend(fontsize=8)
    _suptitle(fig, "One flexible hinge at $x/c = \\lambda$", data)
    return _save(fig, path)


def _contour_map(ax, fig, pi_k, lambdas, values, eta, title, label=None):
    """Filled contours of ``values`` in the (Pi_k, lambda) plane, dotted
    eta contours on top, ``label`` on the colour bar; needs at least 2 x 2
    points."""
    pi_k = np.asarray(pi_k, dtype=float)
    lambdas = np.asarray(lambdas, dtype=float)
    z = np.ma.masked_invalid(np.asarray(values, dtype=float))
    if pi_k.size < 2 or lambdas.size < 2 or z.count() < 4:
        ax.text(0.5, 0.5, "too few points for a contour map", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_title(title)
        return
    filled = ax.contourf(pi_k, lambdas, z, levels=12, cmap="viridis")
    fig.colorbar(filled, ax=ax, shrink=0.9, label=label)
    e = np.ma.masked_invalid(np.asarray(eta, dtype=float))
    if e.count() >= 4 and np.ptp(e.compressed()) > 0:
        lines = ax.contour(pi_k, lambdas, e, levels=6, colors="white", linestyles="dotted",
                           linewidths=1.3)
        # Labels placed where matplotlib chooses end up on the map's edge,
        # cut in half: put each on its contour's point nearest the middle.
        ax.clabel(lines, fmt="%.2f", fontsize=7, inline=True,
                  manual=_interior_label_points(lines, pi_k, lambdas))
    ax.plot(*np.meshgrid(pi_k, lambdas), "k.", markersize=2)
    ax.set_xlabel(_PI_K)
    ax.set_ylabel(r"$\lambda$")
    ax.set_title(title)


def _interior_label_points(lines, x, y, inset: float = 0.07) -> list:
    """For each contour level, its vertex nearest the middle of the map
    among those at least ``inset`` of the map's width and height from its
    edges (a level with none such gets no label)."""
    x0, x1, y0, y1 = float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y))
    dx, dy = x1 - x0, y1 - y0
    middle = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    points = []
    for path in lines.get_paths():
        v = path.vertices
        if v.size == 0:
            continue
        inside = ((v[:, 0] > x0 + inset * dx) & (v[:, 0] < x1 - inset * dx)
                  & (v[:, 1] > y0 + inset * dy) & (v[:, 1] < y1 - inset * dy))
        if np.any(inside):
            cand = v[inside]
            scaled = (cand - middle) / np.array([dx or 1.0, dy or 1.0])
            points.append(tuple(cand[int(np.argmin(np.hypot(*scaled.T)))]))
    return points


def plot_one_hinge_prime(data: dict, path=None) -> Figure:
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
                     f"{_LABELS[key]} (dotted: $\\eta$)", _LABELS[key])
        _panel_tag(ax, tag)
    _suptitle(fig, "One flexible hinge: thrust and power scaled by the TE amplitude", data)
    return _save(fig, path)


def plot_two_hinges(data: dict, path=None) -> Figure:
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
                        label=r"two hinges, $\eta_{\mathrm{actuator}}$")
        axes[1][1].set_ylabel(r"$\eta$ (solid), $\eta_{\mathrm{actuator}}$ (dashed)")
        axes[1][1].legend(fontsize=7)
    axes[0][0].legend(fontsize=7)
    _suptitle(fig, f"Two flexible hinges at $x/c$ = {where}, equal $\\Pi_k$", data)
    return _save(fig, path)


def plot_deflections(data: dict, path=None) -> Figure:
    """Fig. 7: theta_0 (the prescribed pitch) and the relative deflections
    theta_1, theta_2 over one cycle, one panel per Pi_k, all panels on one
    angle scale, the legend beside them (it hides no curve).

    ``data``: ``cases``, a list of dicts with ``pi_k``, ``t`` (t/T from 0
    to 1) and ``theta`` (n_t, n_elements) in degrees (column 0 absolute,
    the others relative to the element ahead); ``case`` (optional title line).
    """
    cases = data["cases"]
    n = max(len(cases), 1)
    fig = Figure(figsize=(4.0 * n + 1.4, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n, squeeze=False, sharey=True)
    styles = [("black", "-"), ("tab:blue", "--"), ("tab:red", "-."), ("tab:green", ":")]
    for ax, case, tag in zip(axes[0], cases, "abcdefgh"):
        theta = np.asarray(case["theta"], dtype=float)
        for j in range(theta.shape[1]):
            color, style = styles[j % len(styles)]
            ax.plot(case["t"], theta[:, j], style, color=color, label=rf"$\theta_{j}$")
        ax.set_title(rf"$\Pi_k$ = {case['pi_k']:.3g}")
        ax.set_xlabel("$t/T$")
        ax.set_xlim(0.0, 1.0)
        ax.grid(True, alpha=0.3)
        _panel_tag(ax, tag)
    axes[0][0].set_ylabel("angle (deg)")
    if cases:
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside right center", fontsize=9)
    _suptitle(fig, r"Two hinges: $\theta_0$ prescribed, $\theta_1$, $\theta_2$ relative "
              "to the element ahead, over the last cycle", data)
    return _save(fig, path)


def plot_garrick_validation(data: dict, path=None) -> Figure:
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


def plot_energy_balance(data: dict, path=None) -> Figure:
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
    ax.set_title(data.get("title", "energy balance") + "\nonly the cycle means balance: at each "
                 "instant actuator - fluid - damper = d/dt (the chain's kinetic + spring energy)",
                 fontsize=9)
    return _save(fig, path)
