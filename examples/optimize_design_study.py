"""The "Design" study of docs/studies/design.md: Pareto fronts of
(Ct, eta_actuator) at the paper's kinematics by the linear model for
(a) one hinge, (b) two hinges, (c) graded [beam] profiles (uniform, linear,
power, a free six-point table); each front against the paper's one- and
two-hinge designs evaluated by the same model; a few front designs run by
the time-domain solver.

    python examples/optimize_design_study.py OUT [--workers 2] [--skip-nonlinear]

Writes OUT/<family>/ (each an optimize folder), OUT/design_study.json and
OUT/design_fronts.png. Reruns resume from the folders' journals.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
LEVELS = (0.25, 0.5, 1.0, 1.5, 2.0)   # linear-model Ct levels of the table
A_STAR_MAX = 2.0                       # the fronts' amplitude constraint


def _load(name: str) -> dict:
    data = tomllib.loads((HERE / name).read_text())
    data["base"] = str(HERE / data["base"])
    return data


def families() -> dict[str, dict]:
    power = _load("optimize_graded_power.toml")
    uniform = copy.deepcopy(power)
    uniform["name"] = "front_uniform"
    uniform["set"]["beam"] = uniform["set"]["beam"] | {"profile": "uniform"}
    del uniform["set"]["beam"]["exponent"]
    uniform["variable"] = [v for v in uniform["variable"] if v["key"] != "beam.exponent"]
    uniform["optimizer"]["budget"] = 500
    linear = copy.deepcopy(uniform)
    linear["name"] = "front_linear"
    linear["set"]["beam"] = linear["set"]["beam"] | {"profile": "linear", "tip_ratio": 1.0}
    linear["variable"].append({"name": "tip_ratio", "key": "beam.tip_ratio", "min": 0.02,
                               "max": 5.0, "log": True})
    linear["optimizer"]["budget"] = 700
    table = _load("optimize_graded_table.toml")
    table["name"] = "front_table"
    table["objective"] = {"pareto": ["Ct", "eta_actuator"],
                          "constraints": ["Ct >= 0.1", "A_star <= 2"]}
    table["optimizer"] = table["optimizer"] | {"budget": 1000, "pareto_points": 6}
    return {"one_hinge": _load("optimize_one_hinge_front.toml"),
            "two_hinges": _load("optimize_two_hinges_front.toml"),
            "uniform": uniform, "linear": linear, "power": power, "table": table}


def best_at(points: np.ndarray, level: float) -> float:
    """The best eta_actuator among (Ct, eta_actuator) points with Ct >= level."""
    ok = points[:, 0] >= level
    return float(points[ok, 1].max()) if ok.any() else float("nan")


def main(argv=None) -> int:
    import flexfin
    from flexfin.optimize import optimize
    from flexfin.optimize.figures import paper_designs

    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--skip-nonlinear", action="store_true")
    parser.add_argument("--only", nargs="*")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = flexfin.load_case(HERE / "one_hinge.toml")
    paper = paper_designs(base, "linear")
    # the paper's designs as the fronts' constraint A* <= 2 admits them
    paper_one = np.array([[m["Ct"], m["eta_actuator"]] for m in paper["one_hinge"]
                          if m["A_star"] <= A_STAR_MAX])
    paper_two = np.array([[m["Ct"], m["eta_actuator"]] for m in paper["two_hinges"]
                          if m["A_star"] <= A_STAR_MAX])
    paper_all = np.vstack([paper_one, paper_two])
    report = {"levels": LEVELS, "paper_one_hinge": {str(l): best_at(paper_one, l) for l in LEVELS},
              "paper_two_hinges": {str(l): best_at(paper_two, l) for l in LEVELS},
              "families": {}}
    fronts = {}
    for name, spec in families().items():
        if args.only and name not in args.only:
            continue
        ds = optimize(spec, out / name, figures=True)
        info = json.loads(ds.attrs["summary_json"])
        front = info["front"]
        pts = np.array([[f["metrics"]["Ct"], f["metrics"]["eta_actuator"]] for f in front])
        fronts[name] = pts
        entry = {"evaluations": info["evaluations"], "front_size": len(front),
                 "best_eta_actuator_at": {str(l): best_at(pts, l) for l in LEVELS},
                 "gain_over_paper_at": {str(l): best_at(pts, l) - best_at(paper_all, l)
                                        for l in LEVELS},
                 "front": [{"variables": f["variables"],
                            "Ct": f["metrics"]["Ct"], "eta_actuator": f["metrics"]["eta_actuator"],
                            "A_star": f["metrics"]["A_star"]} for f in front]}
        if not args.skip_nonlinear and len(front) >= 3:
            entry["nonlinear"] = confirm(spec, front, out / name, args.workers)
        report["families"][name] = entry
        print(name, len(front), {l: round(v, 3) for l, v in entry["best_eta_actuator_at"].items()},
              flush=True)
    (out / "design_study.json").write_text(json.dumps(report, indent=1))
    plot(out / "design_fronts.png", fronts, paper_one, paper_two)
    return 0


def confirm(spec: dict, front: list[dict], folder: Path, workers: int) -> list[dict]:
    """Three front designs (highest Ct, knee-ish middle, highest efficiency)
    by the time-domain solver, through the optimize folder's cache."""
    from flexfin.optimize.driver import load_problem
    from flexfin.optimize.evaluate import EvaluationStore, Evaluator

    problem, _ = load_problem(spec)
    picks = [front[-1], front[len(front) // 2], front[0]]
    evaluator = Evaluator(problem, EvaluationStore(folder), workers=workers)
    evs = evaluator.evaluate([p["variables"] for p in picks], "nonlinear")
    rows = []
    for p, ev in zip(picks, evs):
        rows.append({"variables": p["variables"], "linear": {k: p["metrics"][k] for k in
                                                             ("Ct", "eta_actuator", "A_star")},
                     "status": ev.status, "error": ev.error,
                     "nonlinear": {k: ev.metrics.get(k) for k in ("Ct", "eta_actuator", "A_star",
                                                                  "eta")}})
    return rows


def plot(path: Path, fronts: dict, paper_one: np.ndarray, paper_two: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.8))
    for name, pts in fronts.items():
        if len(pts):
            order = np.argsort(pts[:, 0])
            ax.plot(pts[order, 0], pts[order, 1], "-", lw=1.5, label=f"front: {name}")
    ax.scatter(paper_one[:, 0], paper_one[:, 1], s=14, marker="^", facecolors="none",
               edgecolors="k", label="paper: one hinge (lambda 0-0.8 x 12 Pi_k), A* <= 2")
    ax.scatter(paper_two[:, 0], paper_two[:, 1], s=16, marker="D", facecolors="none",
               edgecolors="C3", label="paper: two hinges 0.2 / 0.7, A* <= 2")
    ax.set_xscale("log")
    ax.set_xlabel("Ct (linear model, theta_0 = 5 deg)")
    ax.set_ylabel("eta_actuator (linear model)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
