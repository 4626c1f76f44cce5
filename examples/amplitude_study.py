"""The amplitude study: where the resonance lies as the
pitch amplitude goes from the linear limit to the paper's 5 deg.

Run the three sweeps first (about 25 minutes on 2 cores)::

    flexfin sweep examples/amplitude_rigid.toml -o out/amplitude_rigid
    flexfin sweep examples/amplitude_one_hinge.toml -o out/amplitude_one_hinge
    flexfin sweep examples/amplitude_two_hinges.toml -o out/amplitude_two_hinges
    python examples/amplitude_study.py [--out out] [--figures docs/figures]

It prints the tables of docs/studies/amplitude.md and draws
``amplitude_resonance.png``: A* against Pi_k per amplitude, with the linear
model's curve (flexfin.linear.linear_map, same panels and structure).
The resonant Pi_k is the vertex of the parabola through the largest A* and
its two neighbours on the 0.02 grid.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import flexfin  # noqa: E402
from flexfin.linear import linear_map  # noqa: E402

HERE = Path(__file__).resolve().parent


def parabola_peak(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Vertex (x, y) of the parabola through the largest y and its neighbours
    (the grid point itself at an end of the grid)."""
    i = int(np.nanargmax(y))
    if i == 0 or i == len(y) - 1:
        return float(x[i]), float(y[i])
    a, b, c = np.polyfit(x[i - 1:i + 2], y[i - 1:i + 2], 2)
    return float(-b / (2 * a)), float(c - b * b / (4 * a))


def linear_curve(case, pi_k: np.ndarray) -> dict[str, np.ndarray]:
    ds = linear_map(case, pi_k=pi_k, frequency=np.array([case.motion.frequency]))
    return {k: ds[k].values.ravel() for k in ("A_star", "Ct", "Cp", "eta_actuator")}


def one_hinge_rows(ds, base) -> list[dict]:
    rows = []
    fine = np.linspace(0.12, 0.40, 281)
    for lam in ds["lambda_"].values:
        case = base.with_updates({"hinge[0].position": float(lam)})
        lin = linear_curve(case, fine)
        lin_peak = parabola_peak(fine, lin["A_star"])
        for theta in ds["theta0_deg"].values:
            sub = ds.sel(lambda_=lam, theta0_deg=theta)
            rows.append(_row(f"lambda {lam:g}", float(theta), sub, lin_peak))
    return rows


def two_hinge_rows(ds, base) -> list[dict]:
    rows = []
    lin = linear_curve(base, np.linspace(0.08, 0.34, 261))
    lin_peak = parabola_peak(np.linspace(0.08, 0.34, 261), lin["A_star"])
    for theta in ds["theta0_deg"].values:
        sub = ds.sel(theta0_deg=theta).where(ds["pi_k"] <= 0.34, drop=True)
        rows.append(_row("two hinges (mode 1)", float(theta), sub, lin_peak))
    return rows


def _row(foil: str, theta: float, sub, lin_peak) -> dict:
    pk = sub["pi_k"].values
    a = sub["A_star"].values
    x, peak = parabola_peak(pk, a)
    i = int(np.nanargmax(a))
    return {"foil": foil, "theta0_deg": theta, "resonant_pi_k": x, "peak_A_star": peak,
            "Ct_at_peak": float(sub["Ct"].values[i]), "eta_at_peak": float(sub["eta"].values[i]),
            "eta_actuator_at_peak": float(sub["eta_actuator"].values[i]),
            "St_at_peak": float(sub["St"].values[i]),
            "linear_resonant_pi_k": lin_peak[0], "linear_peak_A_star": lin_peak[1]}


def rigid_rows(ds, base) -> list[dict]:
    """The rigid foil per amplitude, its thrust less the steady drag (the run
    at 1e-6 deg), against the linear model at the same amplitude."""
    from flexfin.linear import solve_linear

    drag = float(ds["Ct"].sel(theta0_deg=ds["theta0_deg"].values.min()))
    rows = []
    for t in (float(t) for t in ds["theta0_deg"].values if t > 1e-3):
        lin = solve_linear(base.with_updates({"motion.pitch_amplitude_deg": t})).metrics
        ct = float(ds["Ct"].sel(theta0_deg=t)) - drag
        cp = float(ds["Cp"].sel(theta0_deg=t))
        rows.append({"theta0_deg": t, "St": float(ds["St"].sel(theta0_deg=t)),
                     "Ct_less_steady_drag": ct, "Cp": cp, "eta_less_drag": ct / cp,
                     "Ct_over_linear": ct / lin["Ct"], "Cp_over_linear": cp / lin["Cp"],
                     "eta_linear": lin["eta"]})
    return rows


def draw(ds, base, path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=False)
    fine = np.linspace(0.12, 0.40, 281)
    for ax, lam in zip(axes, ds["lambda_"].values):
        case = base.with_updates({"hinge[0].position": float(lam)})
        ax.plot(fine, linear_curve(case, fine)["A_star"], "k--", label="linear model")
        for theta in ds["theta0_deg"].values:
            sub = ds.sel(lambda_=lam, theta0_deg=theta)
            ax.plot(sub["pi_k"], sub["A_star"], "o-", ms=3, label=f"{theta:g} deg")
        ax.set_title(f"one hinge, lambda = {lam:g}")
        ax.set_xlabel(r"$\Pi_k$")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"$A^*$")
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def markdown(rows: list[dict], keys: list[str]) -> str:
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append("| " + " | ".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k])
                                       for k in keys) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"))
    parser.add_argument("--figures", type=Path, default=HERE.parent / "docs" / "figures")
    args = parser.parse_args()
    one = flexfin.open_sweep(args.out / "amplitude_one_hinge")
    two = flexfin.open_sweep(args.out / "amplitude_two_hinges")
    rigid = flexfin.open_sweep(args.out / "amplitude_rigid")
    rows = one_hinge_rows(one, flexfin.load_case(HERE / "one_hinge.toml"))
    rows += two_hinge_rows(two, flexfin.load_case(HERE / "two_hinges.toml"))
    keys = ["foil", "theta0_deg", "resonant_pi_k", "peak_A_star", "Ct_at_peak", "eta_at_peak",
            "eta_actuator_at_peak", "St_at_peak", "linear_resonant_pi_k", "linear_peak_A_star"]
    print(markdown(rows, keys), "\n")
    rig = rigid_rows(rigid, flexfin.load_case(HERE / "baseline.toml"))
    print(markdown(rig, ["theta0_deg", "St", "Ct_less_steady_drag", "Cp", "eta_less_drag",
                         "Ct_over_linear", "Cp_over_linear", "eta_linear"]))
    draw(one, flexfin.load_case(HERE / "one_hinge.toml"), args.figures / "amplitude_resonance.png")
    (args.figures / "amplitude_data.json").write_text(json.dumps({"resonance": rows,
                                                                  "rigid": rig}, indent=1))


if __name__ == "__main__":
    main()
