"""The wake-model evidence in ``flexfin figures``: which
modelling choices move the paper's numbers at its 5 deg, and by how much.

:func:`wake_evidence` runs (what is missing of) the example sweeps

    ``wake_sensitivity.toml``              Kutta panel length, fraction and
                                           direction, core radius, roll-up;
    ``wake_sensitivity_kutta.toml``        the pressure (iterative) Kutta
                                           condition, the TE-path direction;
    ``wake_sensitivity_convergence.toml``  150-300 panels and steps per
                                           cycle for each switch (full mode);
    ``wake_sensitivity_lambda.toml``       the most linear model at lambda
                                           = 0.4 and 0.8 (full mode);

each model on the rigid baseline, the Fig. 2 foil (lambda 0.8, Pi_k 0.3)
and the lambda = 0 foil across its resonance (Pi_k 0.14-0.34), and draws
``wake_sensitivity.png``: per model the rigid eta (against the paper's
implied < 0.10) and the resonant Pi_k of lambda = 0 (against the paper's
0.3).  The resonant Pi_k is the vertex of the parabola through the largest
A* and its two neighbours on the 0.04 grid.  Its data go into
``figures_data.json`` under ``wake_evidence``.

Outside full mode (a config with its own resolution: ``--quick``, tests)
only four models on the rigid and one flexible foil run, and no
convergence study: the figure then shows that the pipeline works, not the
evidence.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["wake_evidence", "evidence_data", "plot_wake_evidence", "EVIDENCE_FILES",
           "PAPER_RESONANCE_PI_K", "PAPER_RIGID_ETA_BELOW"]

EVIDENCE_FILES = ("wake_sensitivity.png",)
SWEEPS = ("wake_sensitivity.toml", "wake_sensitivity_kutta.toml")
CONVERGENCE_SWEEP = "wake_sensitivity_convergence.toml"
LAMBDA_SWEEP = "wake_sensitivity_lambda.toml"
# The paper's numbers the evidence is held against: the resonance at
# Pi_k ~ 0.3 for every lambda, and "more than five times" the rigid foil's
# efficiency with a best eta of ~0.5, i.e. a rigid eta below 0.10.
PAPER_RESONANCE_PI_K = 0.3
PAPER_RIGID_ETA_BELOW = 0.10
# What quick mode keeps of the sweeps (labels of their model and foil axes).
_QUICK_MODELS = ("default", "prescribed_wake", "pressure", "path")
_QUICK_FOILS = ("rigid", "l0_pk0.30")
_KEYS = ("Ct", "Cp", "eta", "eta_actuator", "A_star")


def wake_evidence(paper) -> dict[str, Any]:
    """Run the evidence sweeps with the figures' runner and common case keys
    (``paper``: :func:`flexfin.studies.paper.make_figures`' shared state:
    ``cfg``, ``runner``, ``out``, ``common``), draw ``wake_sensitivity.png``
    and return the data (:func:`evidence_data`).  Full mode is a config
    without a resolution of its own: the sweeps' resolution (150 panels,
    150 steps per cycle) then stands."""
    from flexfin.studies.runner import examples_dir, paper_sweep

    examples = examples_dir(paper.cfg.examples)
    full = not paper.cfg.resolution
    common = paper.common
    sensitivity = []
    for name in SWEEPS:
        grid = paper_sweep(examples / name)
        axes = grid.axes if full else [_quick_axis(a) for a in grid.axes]
        ds, _ = paper.runner.run(Path(name).stem, grid.base, {**grid.sets, **common}, axes,
                                 f"wake-model evidence: {name}")
        sensitivity.append(ds)
    convergence = None
    if full:
        grid = paper_sweep(examples / CONVERGENCE_SWEEP)
        varied = {k["key"] for a in grid.axes for k in a.get("zip", [])}
        sets = {k: v for k, v in {**grid.sets, **common}.items() if k not in varied}
        convergence, _ = paper.runner.run(Path(CONVERGENCE_SWEEP).stem, grid.base, sets,
                                          grid.axes, "panel and step convergence")
        grid = paper_sweep(examples / LAMBDA_SWEEP)
        by_lambda, _ = paper.runner.run(Path(LAMBDA_SWEEP).stem, grid.base,
                                        {**grid.sets, **common}, grid.axes,
                                        "the most linear wake at lambda 0.4, 0.8")
    data = evidence_data(sensitivity, convergence)
    if full:
        data["most_linear_by_lambda"] = lambda_resonances(by_lambda)
    mark = f"{paper.cfg.tag} (coarse)" if paper.cfg.tag else None
    plot_wake_evidence(data, Path(paper.out) / "wake_sensitivity.png", mark=mark)
    return data


def _quick_axis(axis: dict[str, Any]) -> dict[str, Any]:
    """An axis cut to the quick mode's models or foils (others unchanged)."""
    keep = {"model": _QUICK_MODELS, "foil": _QUICK_FOILS}.get(axis.get("name"))
    if keep is None:
        return axis
    index = [i for i, label in enumerate(axis["labels"]) if label in keep]
    cut = dict(axis, labels=[axis["labels"][i] for i in index])
    if "zip" in axis:
        cut["zip"] = [dict(z, values=[z["values"][i] for i in index]) for z in axis["zip"]]
    else:
        cut["values"] = [axis["values"][i] for i in index]
    return cut


# --------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------

def evidence_data(sensitivity, convergence=None) -> dict[str, Any]:
    """Per model: the rigid and Fig. 2 foils' coefficients and the lambda = 0
    resonance (``sensitivity``: open_sweep Datasets with axes model x foil);
    per model and foil the coefficients at each resolution and their last
    relative changes (``convergence``: model x foil x resolution); and the
    plain answer: which models, if any, give a resonance within 0.02 of the
    paper's 0.3 and a rigid eta below 0.10."""
    models: dict[str, Any] = {}
    for ds in sensitivity:
        for model in ds["model"].values:
            models[str(model)] = _model_row(ds.sel(model=model))
    data: dict[str, Any] = {"paper": {"resonance_pi_k": PAPER_RESONANCE_PI_K,
                                      "rigid_eta_below": PAPER_RIGID_ETA_BELOW},
                            "models": models}
    data["reproduce_resonance"] = [m for m, r in models.items()
                                   if _near(r.get("resonant_pi_k"), PAPER_RESONANCE_PI_K, 0.02)]
    data["reproduce_rigid_eta"] = [m for m, r in models.items()
                                   if _below(r.get("rigid", {}).get("eta"), PAPER_RIGID_ETA_BELOW)]
    if convergence is not None:
        data["convergence"] = _convergence_rows(convergence)
    return data


def lambda_resonances(ds) -> dict[str, Any]:
    """Resonant Pi_k and peak A* per lambda of a lambda x pi_k sweep."""
    out: dict[str, Any] = {}
    pi_k = np.asarray(ds["pi_k"].values, dtype=float)
    for lam in ds["lambda_"].values:  # open_sweep's name of axis "lambda"
        sub = ds.sel(lambda_=lam)
        a_star = np.where(sub["status"].values == "done", sub["A_star"].values, np.nan)
        peak = parabola_peak(pi_k, np.asarray(a_star, dtype=float))
        out[f"{float(lam):g}"] = {"resonant_pi_k": peak[0], "peak_A_star": peak[1]}
    return out


def _model_row(ds) -> dict[str, Any]:
    foils = [str(f) for f in ds["foil"].values]
    row: dict[str, Any] = {}
    for label, name in (("rigid", "rigid"), ("fig2_l0.8_pk0.3", "fig2")):
        if label in foils:
            row[name] = _coefficients(ds.sel(foil=label))
    scan = [f for f in foils if f.startswith("l0_pk")]
    if len(scan) >= 3:
        pi_k = np.array([float(f.removeprefix("l0_pk")) for f in scan])
        a_star = np.array([_value(ds.sel(foil=f), "A_star") for f in scan], dtype=float)
        row["lambda0_pi_k"], row["lambda0_A_star"] = pi_k.tolist(), a_star.tolist()
        peak = parabola_peak(pi_k, a_star)
        row["resonant_pi_k"], row["peak_A_star"] = peak
        row["lambda0_failed"] = int(np.sum(~np.isfinite(a_star)))
    return row


def _convergence_rows(ds) -> dict[str, Any]:
    rows: dict[str, Any] = {}
    labels = [str(r) for r in ds["resolution"].values]
    for model in ds["model"].values:
        for foil in ds["foil"].values:
            sub = ds.sel(model=model, foil=foil)
            per = {r: _coefficients(sub.sel(resolution=r)) for r in labels}
            rows[f"{model}/{foil}"] = {"values": per, "change": _last_changes(per)}
    return rows


def _last_changes(per: Mapping[str, Mapping[str, float | None]]) -> dict[str, Any]:
    """Relative change of Ct, Cp, eta over the last panel refinement
    (226 -> 300) and the last step refinement (225 -> 300)."""
    out: dict[str, Any] = {}
    for kind, (a, b) in {"panels": ("p226_s150", "p300_s150"),
                         "steps": ("p150_s225", "p150_s300")}.items():
        if a in per and b in per:
            out[kind] = {k: _rel(per[a].get(k), per[b].get(k)) for k in ("Ct", "Cp", "eta")}
    return out


def _coefficients(point) -> dict[str, float | None]:
    return {k: _value(point, k) for k in _KEYS if k in point}


def _value(point, key: str) -> float | None:
    if str(point["status"].values) != "done" or key not in point:
        return None
    v = float(point[key].values)
    return v if np.isfinite(v) else None


def parabola_peak(x: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None]:
    """Vertex (x, y) of the parabola through the largest finite y and its two
    neighbours; (None, None) when that largest y lies at an end of the grid
    or next to a failed case (the peak is then not bracketed)."""
    if not np.any(np.isfinite(y)):
        return None, None
    i = int(np.nanargmax(y))
    if i == 0 or i == len(y) - 1 or not np.all(np.isfinite(y[i - 1:i + 2])):
        return None, None
    a, b, c = np.polyfit(x[i - 1:i + 2], y[i - 1:i + 2], 2)
    return float(-b / (2 * a)), float(c - b * b / (4 * a))


def _rel(a, b):
    return None if a is None or b is None or a == 0 else (b - a) / abs(a)


def _near(v, target, tol):
    return v is not None and abs(v - target) <= tol


def _below(v, limit):
    return v is not None and v < limit


# --------------------------------------------------------------------------
# Figure
# --------------------------------------------------------------------------

def plot_wake_evidence(data: Mapping[str, Any], path: Path, mark: str | None = None) -> None:
    """Two panels, one bar per model: (a) the rigid foil's eta with the
    paper's implied bound (< 0.10); (b) the lambda = 0 resonant Pi_k with the
    paper's 0.3.  A model whose value is unknown (its case failed, or the
    A* peak is not bracketed: quick mode runs one Pi_k) has no bar and a
    note in its place; ``mark``: a coarse mode's stamp
    (:func:`flexfin.plots.mark_figure`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(data["models"])
    rows = [data["models"][m] for m in models]
    eta = [_nan(r.get("rigid", {}).get("eta")) for r in rows]
    res = [_nan(r.get("resonant_pi_k")) for r in rows]
    y = np.arange(len(models))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 0.45 * len(models) + 2.2), sharey=True)
    ax1.barh(y, eta, color="tab:blue")
    ax1.axvline(PAPER_RIGID_ETA_BELOW, color="k", ls="--", label=r"paper (implied): $< 0.10$")
    ax1.set_xlabel(r"rigid foil $\eta$")
    ax1.set_yticks(y, models)
    ax1.invert_yaxis()
    ax1.legend(loc="lower right", fontsize=8)
    _missing_notes(ax1, eta, "no value (case not done)")
    ax1.set_title("(a)", loc="left", fontsize=10, fontweight="bold")
    ax2.barh(y, res, color="tab:orange")
    ax2.axvline(PAPER_RESONANCE_PI_K, color="k", ls="--", label="paper: 0.3")
    finite = [v for v in res if np.isfinite(v)]
    if finite:
        ax2.set_xlim(min(0.2, min(finite) - 0.02), max(0.32, max(finite) + 0.02))
    else:
        ax2.set_xlim(0.2, 0.4)
    ax2.set_xlabel(r"resonant $\Pi_k$ at $\lambda = 0$ (peak of $A^*$)")
    ax2.legend(loc="lower right", fontsize=8)
    ax2.set_title("(b)", loc="left", fontsize=10, fontweight="bold")
    if finite:
        _missing_notes(ax2, res, r"no bracketed $A^*$ peak")
    else:
        # Quick mode runs the lambda = 0 foil at one Pi_k only: no peak to find.
        ax2.text(0.5, 0.5, r"no model's $A^*$ peak is bracketed: a peak needs"
                 "\n" r"3 or more $\Pi_k$ at $\lambda = 0$ (quick mode runs one)",
                 transform=ax2.transAxes, ha="center", va="center", fontsize=8,
                 color="0.25", bbox={"facecolor": "white", "edgecolor": "0.7"})
    fig.suptitle(r"Wake-model choices at the paper's 5 deg (teardrop $t/c$ = 0.1, $f c/U$ = 2.87)",
                 fontsize=10)
    fig.tight_layout()
    from flexfin.plots import write_study_figure

    write_study_figure(fig, path, mark)


def _missing_notes(ax, values, note: str) -> None:
    """A grey note at each bar whose value is unknown (NaN): an empty row
    says why it is empty."""
    for i, v in enumerate(values):
        if not np.isfinite(v):
            ax.text(0.01, i, note, transform=ax.get_yaxis_transform(), va="center",
                    ha="left", fontsize=7, color="0.4", style="italic")


def _nan(v):
    return np.nan if v is None else v
