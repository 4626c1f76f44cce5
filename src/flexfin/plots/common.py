"""What every flexfin figure shares: saving (only when asked), the coarse-mode
mark, the line naming a case, figures and axes on the Agg canvas (no
pyplot), labels and colours, and the wake's node strengths."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def wake_node_strength(mu: np.ndarray) -> np.ndarray:
    """Counterclockwise point-vortex strength at the wake nodes (m^2/s).

    A constant-strength doublet panel equals two point vortices of opposite
    sign at its end points (Katz & Plotkin, ch. 10). With the wake stored
    oldest node first (see :mod:`flexfin.fluid.wake`), node j carries
    Gamma_j = mu_j - mu_{j-1}, with mu = 0 beyond both ends. Returns one
    value per node (len(mu) + 1); the last node sits on the trailing edge.
    """
    mu = np.asarray(mu, dtype=float)
    padded = np.concatenate([[0.0], mu, [0.0]])
    return padded[1:] - padded[:-1]


def save_figure(fig: Figure, path, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix: .png, .pdf, .svg,
    ...; folders made); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def _save(fig: Figure, path) -> Figure:
    """Save when a path is given (the helpers save only when asked)."""
    if path is not None:
        save_figure(fig, path)
    return fig


def mark_figure(fig: Figure, text: str) -> Figure:
    """Stamp ``text`` (e.g. "quick (coarse)") in red in the figure's top
    left corner, so that a figure from a coarse run is never taken for a
    converged one; the figure's title is wrapped clear of it."""
    mark = fig.text(0.005, 0.995, text, ha="left", va="top", color="tab:red", fontsize=11,
                    fontweight="bold", bbox={"facecolor": "white", "edgecolor": "tab:red",
                                             "boxstyle": "round,pad=0.25"}, zorder=10)
    if fig._suptitle is not None and fig._suptitle.get_text():
        renderer = _renderer(fig)
        # The title is centred: it clears the mark when its half width
        # stays inside the half figure less the mark's width.
        margin = mark.get_window_extent(renderer).width + 0.02 * fig.bbox.width
        before = fig._suptitle.get_text()
        title = fit_suptitle(fig, before, fig.bbox.width - 2.0 * margin,
                             fontsize=fig._suptitle.get_fontsize())
        if title.get_text() != before and fig.get_layout_engine() is None:
            fig.tight_layout()  # laid out once before: again, for the taller title
    return fig


def _renderer(fig: Figure):
    canvas = fig.canvas if hasattr(fig.canvas, "get_renderer") else FigureCanvasAgg(fig)
    return canvas.get_renderer()


def fit_suptitle(fig: Figure, text: str, width: float | None = None, fontsize: float = 10):
    """``text`` as the figure's title, its lines wrapped at word breaks
    until the widest fits in ``width`` pixels (default 96 % of the figure's
    width): constrained layout never narrows a title, and a line wider than
    the figure is cut at both edges. Returns the title's Text."""
    import textwrap

    limit = 0.96 * fig.bbox.width if width is None else width
    title = fig.suptitle(text, fontsize=fontsize)
    renderer = _renderer(fig)
    chars = max(len(line) for line in text.splitlines()) if text else 0
    while title.get_window_extent(renderer).width > limit and chars > 20:
        chars = int(chars * 0.85)
        title.set_text("\n".join(textwrap.fill(line, chars) for line in text.splitlines()))
    return title


def write_study_figure(fig: Figure, path, mark: str | None = None, dpi: int = 120) -> Path:
    """A study's figure to ``path``: ``mark`` stamped on it (a coarse mode),
    saved, and closed (a study draws many; pyplot keeps every open one)."""
    import matplotlib.pyplot as plt

    if mark:
        mark_figure(fig, mark)
    path = save_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return path


def case_label(case: Mapping[str, Any], flexible: bool = True) -> str:
    """One line naming a case from its tables (a case file's TOML as a dict,
    e.g. ``tomllib.loads(dataset.attrs["case_toml"])``): section, motion,
    reduced frequency k = f c / U, the flexible part (left out with
    ``flexible=False``, for a study that varies it), the resolution."""
    foil, motion = case.get("foil", {}), case.get("motion", {})
    fluid, solver = case.get("fluid", {}), case.get("solver", {})
    parts = [f"{foil.get('section', 'teardrop')} t/c = {foil.get('thickness', 0.1):g}"]
    pitch, heave = motion.get("pitch_amplitude_deg", 0.0), motion.get("heave_amplitude", 0.0)
    chord = float(foil.get("chord", 1.0))
    if pitch:
        parts.append(f"pitch {pitch:g}° about x/c = {motion.get('pivot', 0.0):g}")
    if heave:
        parts.append(f"heave h/c = {heave / chord:.3g}")
    speed = float(fluid.get("speed", 0.0))
    if speed > 0 and "frequency" in motion:
        parts.append(f"k = fc/U = {float(motion['frequency']) * chord / speed:.3g}")
    if flexible:
        parts.append(_flexible_part_label(case))
    if "panels" in foil or "steps_per_cycle" in solver:
        parts.append(f"{foil.get('panels', '?')} panels, "
                     f"{solver.get('steps_per_cycle', '?')} steps/cycle")
    return ", ".join(parts)


def _flexible_part_label(case: Mapping[str, Any]) -> str:
    beam, hinges = case.get("beam"), case.get("hinge") or []
    if beam:
        stiff = f"S = {beam['S']:g}" if "S" in beam else f"EI = {beam.get('EI', '?')} N m²"
        return (f"beam of {beam.get('hinges', '?')} hinges from x/c = {beam.get('start', 0.0):g} "
                f"({beam.get('profile', 'uniform')} EI, {stiff})")
    if not hinges:
        return "rigid"

    def one(h):
        how = rf"$\Pi_k$ = {h['pi_k']:.3g}" if "pi_k" in h else f"k = {h.get('stiffness', '?')} N m/rad"
        return f"x/c = {h.get('position', 0.0):g} ({how})"

    word = "hinge" if len(hinges) == 1 else "hinges"
    return f"{len(hinges)} {word} at " + ", ".join(one(h) for h in hinges)


def _dataset_case_label(ds) -> str:
    """The case line of a run's Dataset (from its ``case_toml``), with its
    sweep values when it is a sweep's case; empty when unknown."""
    import json
    import tomllib

    label = ""
    if "case_toml" in ds.attrs:
        try:
            label = case_label(tomllib.loads(str(ds.attrs["case_toml"])))
        except (tomllib.TOMLDecodeError, TypeError, KeyError, ValueError):
            label = ""
    if "sweep_values_json" in ds.attrs:
        try:
            values = json.loads(str(ds.attrs["sweep_values_json"]))
        except ValueError:
            values = {}
        point = ", ".join(f"{_LABELS.get(k, k)} = {v:.4g}" if isinstance(v, float)
                          else f"{_LABELS.get(k, k)} = {v}" for k, v in values.items())
        name = ds.attrs.get("sweep_name", "sweep")
        label = f"{label}\n{name}: {point}" if label else f"{name}: {point}"
    return label


def _metric_title(metrics: Mapping[str, float]) -> str:
    parts = []
    for key, label in (("Ct", "$C_t$"), ("Cp", "$C_p$"), ("eta", r"$\eta$")):
        value = metrics.get(key, math.nan)
        value = math.nan if value is None else float(value)
        parts.append(f"{label} = {value:.4g}")
    return "cycle means: " + ",  ".join(parts)


def _new_axes(ax, size=(8, 4)):
    """``ax``, or the one Axes of a new figure (Agg canvas, no pyplot)."""
    if ax is not None:
        return ax
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig.subplots()


# Every figure names a quantity by the same typeset symbol (mathtext),
# never by its variable name: axis labels, legends and colour bars.
_LABELS = {
    "A_star": "$A^*$",
    "Ct": "$C_t$",
    "Cp": "$C_p$",
    "eta": r"$\eta$",
    "eta_actuator": r"$\eta_{\mathrm{actuator}}$",
    "Ct_prime": "$C_t'$",
    "Cp_prime": "$C_p'$",
    "Cp_actuator": r"$C_{p,\mathrm{actuator}}$",
    "pi_k": r"$\Pi_k$",
    "pi_eff": r"$\Pi_{\mathrm{eff}} = f / f_1$",
}


_PI_K = r"$\Pi_k$"

# The colour of a wake vortex: its strength made dimensionless by the
# free stream and the chord, Gamma / (U c), like the figures' x/c, y/c.
GAMMA_LABEL = r"vortex strength $\Gamma / (U c)$"
GAMMA_LABEL_DIMENSIONAL = r"vortex strength $\Gamma$ (m$^2$/s)"


def gamma_scale(speed, chord) -> float | None:
    """U c (m^2/s), the scale that makes a vortex strength Gamma
    dimensionless, or None when the speed or chord is unknown or not
    positive (then Gamma is drawn in m^2/s)."""
    try:
        scale = float(speed) * float(chord)
    except (TypeError, ValueError):
        return None
    return scale if math.isfinite(scale) and scale > 0 else None


def _new_figure(nrows: int, ncols: int, size: tuple[float, float]):
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _lambda_colors(lambdas) -> list:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    n = len(lambdas)
    return [cmap(0.9 * i / max(n - 1, 1)) for i in range(n)]
