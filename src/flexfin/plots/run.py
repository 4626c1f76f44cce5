"""Figures of one run drawn from a Result (never from the solver's
internals): foil and wake, histories, the bent chord line; and a sweep's
metric against its axes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from flexfin.plots.common import (
    _LABELS,
    GAMMA_LABEL,
    GAMMA_LABEL_DIMENSIONAL,
    _dataset_case_label,
    _lambda_colors,
    _metric_title,
    _new_axes,
    _save,
    gamma_scale,
    wake_node_strength,
)
from flexfin.results.result import period as results_period


def _sheet_with_gaps(x: np.ndarray, y: np.ndarray, factor: float = 3.0):
    """The wake's node line with NaN breaks where two neighbouring nodes are
    more than ``factor`` times the median node spacing apart: the sheet
    shows where it is a sheet, and the rolled-up far wake, whose node order
    no longer follows a line, draws no tangle."""
    if x.size < 2:
        return x, y
    gap = np.hypot(np.diff(x), np.diff(y))
    limit = factor * float(np.median(gap))
    cut = np.nonzero(gap > limit)[0] + 1
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)


def plot_wake(result, ax=None, *, colorbar: bool = True):
    """The final foil (filled outline) and its wake: the free vortices as
    dots coloured by their counterclockwise strength Gamma / (U c)
    (dimensionless, like the lengths in chords; Gamma in m^2/s when the
    dataset lacks the speed U) and sized by |Gamma|, the node line drawn
    only where it is a sheet. Returns the Axes (a new figure's when ``ax`` is None).

    Uses ``result.dataset`` (or a Dataset): ``body_x``, ``body_y``,
    ``wake_x``, ``wake_y`` (m), ``wake_mu`` (m^2/s), ``attrs["chord"]``.
    """
    ds = getattr(result, "dataset", result)
    ax = _new_axes(ax, (10, 4.5))
    chord = float(ds.attrs.get("chord", 1.0))
    if "body_x" in ds and "body_y" in ds:
        ax.fill(ds["body_x"].values / chord, ds["body_y"].values / chord,
                color="0.25", edgecolor="black", linewidth=0.6, zorder=3)
    if "wake_x" in ds and "wake_y" in ds and ds.sizes.get("wake_node", 0) > 1:
        x, y = ds["wake_x"].values / chord, ds["wake_y"].values / chord
        ax.plot(*_sheet_with_gaps(x, y), color="0.6", linewidth=0.5, zorder=1)
        if "wake_mu" in ds and ds["wake_mu"].size == x.size - 1:
            # The trailing-edge node's vortex cancels the body's TE vorticity
            # (Kutta condition): it is no free vortex, so it is not drawn.
            gamma = wake_node_strength(ds["wake_mu"].values)[:-1]
            scale = gamma_scale(ds.attrs.get("speed"), chord)
            label = GAMMA_LABEL if scale else GAMMA_LABEL_DIMENSIONAL
            _vortex_dots(ax, x[:-1], y[:-1], gamma / (scale or 1.0), colorbar, label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x/c$")
    ax.set_ylabel("$y/c$")
    return ax


def _vortex_dots(ax, x, y, gamma, colorbar: bool, label: str) -> None:
    # A few strong vortices in a rolled-up wake would wash out the colours
    # of all others: saturate colour and size at the 98th percentile.
    limit = float(np.percentile(np.abs(gamma), 98)) if gamma.size else 0.0
    limit = limit if limit > 0 else 1.0
    size = 2.0 + 16.0 * np.clip(np.abs(gamma) / limit, 0.0, 1.0)
    points = ax.scatter(x, y, c=gamma, cmap="RdBu_r", norm=Normalize(-limit, limit), s=size,
                        linewidths=0, zorder=2)
    if colorbar:
        ax.figure.colorbar(points, ax=ax, shrink=0.8, pad=0.02, extend="both",
                           label=label)


def plot_histories(result, ax=None):
    """The thrust coefficient C_t(t) = thrust / (rho U^2 c / 2) (left axis;
    thrust in N/m when the dataset lacks density, speed or chord) and the
    trailing edge's y/c (right axis) against t/T. Returns the left Axes."""
    ds = getattr(result, "dataset", result)
    ax = _new_axes(ax, (10, 3.5))
    chord = float(ds.attrs.get("chord", 1.0))
    period = results_period(ds)
    time = ds["time"].values
    t = time / period if period else time
    ax.set_xlabel("$t/T$" if period else "$t$ (s)")
    if "thrust" in ds:
        q = 0.5 * float(ds.attrs.get("density", math.nan)) * float(ds.attrs.get("speed", math.nan)) ** 2
        scale = q * chord
        if math.isfinite(scale) and scale > 0 and "chord" in ds.attrs:
            ax.plot(t, ds["thrust"].values / scale, color="tab:blue", linewidth=0.9)
            ax.set_ylabel(r"$C_t(t)$ = thrust / ($\rho U^2 c/2$)", color="tab:blue")
        else:
            ax.plot(t, ds["thrust"].values, color="tab:blue", linewidth=0.9)
            ax.set_ylabel("thrust (N/m)", color="tab:blue")
    if "te_y" in ds:
        right = ax.twinx() if "thrust" in ds else ax
        right.plot(t, ds["te_y"].values / chord, color="tab:red", linewidth=0.9)
        right.set_ylabel("trailing edge $y/c$", color="tab:red")
    ax.grid(True, alpha=0.3)
    return ax


def chord_deflection(ds):
    """(x/c, w/c over time) of a run's bent chord line (:mod:`flexfin.structure.bending`):
    the stored ``deflection`` on ``chord_x``, or, for a file written before
    it was stored, the same computed from ``theta`` and the ``element``
    coordinate; None for a rigid foil."""
    chord = float(ds.attrs.get("chord", 1.0))
    if "deflection" in ds and "chord_x" in ds.coords:
        return ds["chord_x"].values, ds["deflection"].values / chord
    if "theta" not in ds or ds.sizes.get("element", 1) < 2 or "element" not in ds.coords:
        return None
    from flexfin.structure.bending import chord_grid, deflection

    breakpoints = np.r_[ds["element"].values, 1.0]
    x = chord_grid(breakpoints)
    return x, deflection(ds["theta"].values, breakpoints, chord, x) / chord


def plot_bending(result, ax=None, *, shapes: int = 8):
    """The bent chord line over the run's last cycle: w/c, the deflection
    normal to the driven element's line (:mod:`flexfin.structure.bending`), against
    x/c along the chord, at ``shapes`` equally spaced phases (colour: t/T,
    with a colour bar) and its envelope (grey band); hinges dotted. Returns the Axes; a rigid
    foil gets a note instead of curves."""
    from matplotlib import colormaps

    from flexfin.results.result import last_cycles

    ds = getattr(result, "dataset", result)
    ax = _new_axes(ax, (6, 4))
    shape = chord_deflection(ds)
    ax.set_xlabel("$x/c$ along the chord")
    ax.set_ylabel("deflection $w/c$")
    if shape is None or ds.sizes.get("time", 0) == 0:
        ax.text(0.5, 0.5, "rigid foil: no deflection", ha="center", va="center",
                transform=ax.transAxes)
        return ax
    x, w = shape
    window = last_cycles(ds)
    w = w[window]
    ax.fill_between(x, w.min(axis=0), w.max(axis=0), color="0.85", zorder=1)
    cmap = colormaps["viridis"]
    period = results_period(ds)
    time = ds["time"].values[window]
    for i in np.linspace(0, w.shape[0], shapes, endpoint=False).astype(int):
        phase = ((time[i] - time[0]) / period) if period else i / w.shape[0]
        ax.plot(x, w[i], color=cmap(phase % 1.0), linewidth=1.2, zorder=2)
    for xh in ds["hinge"].values if "hinge" in ds.coords else ():
        ax.axvline(float(xh), color="0.4", linestyle=":", linewidth=0.8)
    ax.axhline(0.0, color="0.5", linewidth=0.6)
    ax.set_xlim(0.0, 1.0)
    ax.grid(True, alpha=0.3)
    phases = ScalarMappable(norm=Normalize(0.0, 1.0), cmap=cmap)
    ax.figure.colorbar(phases, ax=ax, pad=0.02, label="$t/T$ in the last cycle")
    ax.set_title("bent chord line over the last cycle\n(grey: envelope; dotted: hinges)",
                 fontsize=9)
    return ax


def plot_result(result, path=None, *, title: str | None = None) -> Figure:
    """One run on one figure: the final foil and wake (:func:`plot_wake`),
    the histories (:func:`plot_histories`) and, for a flexible foil, the
    bent chord line over the last cycle (:func:`plot_bending`). The figure's
    title names the case (from ``case_toml``; ``title`` replaces it), the
    wake panel's gives the cycle means Ct, Cp, eta. Saved to ``path`` (PNG,
    PDF, ...) only when given; returns the Figure.
    """
    ds = result.dataset
    has_history = "time" in ds.coords and ds.sizes.get("time", 0) > 0 \
        and ("thrust" in ds or "te_y" in ds)
    flexible = has_history and chord_deflection(ds) is not None
    fig = Figure(figsize=(11, 8.0 if has_history else 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    if has_history:
        grid = fig.add_gridspec(2, 2 if flexible else 1, height_ratios=[1.25, 1],
                                width_ratios=[1.5, 1] if flexible else None)
        top = fig.add_subplot(grid[0, :])
        plot_histories(result, fig.add_subplot(grid[1, 0]))
        if flexible:
            plot_bending(result, fig.add_subplot(grid[1, 1]))
    else:
        top = fig.subplots()
    plot_wake(result, top)
    top.set_title(_metric_title(result.metrics), fontsize=10)
    label = title if title is not None else _dataset_case_label(ds)
    if label:
        fig.suptitle(label, fontsize=10)
    return _save(fig, path)


def plot_snapshot(result, path) -> Path:
    """Write :func:`plot_result` of ``result`` to ``path`` (what
    ``flexfin run --figure`` draws); return the path."""
    plot_result(result, path)
    return Path(path)


def plot_sweep(ds, metric: str, x: str | None = None, ax=None):
    """A metric of a sweep (:func:`flexfin.open_sweep`'s Dataset) against
    one of its axes ``x`` (default: the last), one line per value of the
    other axis (at most two axes); failed cases leave gaps. Returns the
    Axes."""
    da = ds[metric]
    dims = list(da.dims)
    x = x or dims[-1]
    if x not in dims:
        raise ValueError(f"x: {x!r} is not an axis of the sweep; its axes are {dims}")
    others = [d for d in dims if d != x]
    if len(others) > 1:
        raise ValueError(f"metric {metric!r} has {len(dims)} axes {dims}: select all but two "
                         f"(e.g. ds.sel({others[0]}=...)) first")
    ax = _new_axes(ax, (7, 4.5))
    if others:
        other = others[0]
        colors = _lambda_colors(ds[other].values)
        name = _LABELS.get(other, other)
        for i, value in enumerate(ds[other].values):
            ax.plot(ds[x].values, da.sel({other: value}).values, "o-", markersize=3,
                    color=colors[i], label=f"{name} = {value:.4g}" if isinstance(
                        value, (float, np.floating)) else f"{name} = {value}")
        ax.legend(fontsize=8)
    else:
        ax.plot(ds[x].values, da.values, "o-", markersize=3)
    units = da.attrs.get("units", "")
    label = _LABELS.get(metric, metric)
    ax.set_ylabel(f"{label} ({units})" if units not in ("", "1") else label)
    ax.set_xlabel(_LABELS.get(x, x))
    ax.grid(True, alpha=0.3)
    return ax
