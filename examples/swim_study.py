"""How fast does a flexible fin swim, and at what cost?
(docs/studies/swimming.md)

    python examples/swim_study.py sweeps        # write the three sweep files (~1 min)
    flexfin sweep examples/swim_one_hinge_sweep.toml -o out/swim_one_hinge --workers 1
    flexfin sweep examples/swim_two_hinges_sweep.toml -o out/swim_two_hinges --workers 1
    flexfin sweep examples/swim_graded_sweep.toml -o out/swim_graded --workers 1
    flexfin sweep examples/swim_held_one_hinge_sweep.toml -o out/swim_held_one_hinge --workers 1
    python examples/swim_study.py histories out/swim_histories   # the U(t) runs (~10 s)
    python examples/swim_study.py figures --sweeps out --histories out/swim_histories \\
        -o docs/figures                         # the figures, and their numbers as JSON

``sweeps`` starts every case at the speed where the linear model's held
foil makes the drag's thrust (flexfin.studies.swimming.start_speed), and
writes it into the sweep file as that case's ``fluid.speed``.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from flexfin.case import load_case
from flexfin.studies import swimming

HERE = Path(__file__).parent
RHO, CHORD = 1000.0, 0.1
# Every swimmer's resolution and body (the drag and mass of swim_rigid.toml).
FIXED = {"foil.panels": 100, "solver.steps_per_cycle": 80, "solver.max_cycles": 30,
         "swim.mass_ratio": swimming.MASS_RATIO,
         **{f"swim.{k}": v for k, v in swimming.DRAG.items()}}
LAMBDAS = (0.0, 0.2, 0.4, 0.6, 0.8)
PI_K = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0)
PI_K_TWO = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0)
PROFILES = {"uniform": ("uniform", 1.0, 1.0), "linear_0.25": ("linear", 1.0, 0.25),
            "power_2": ("power", 2.0, 1.0)}
S_REF = tuple(float(s) for s in np.geomspace(20.0, 400.0, 8))
HEADER = """{what}
as free swimmers (docs/studies/swimming.md): the body of swim_rigid.toml
(Cd S_w / c = 0.1, m* = {mass:g}), 100 panels, 80 steps per cycle.
Written by `python examples/swim_study.py sweeps`: each case starts at
fluid.speed = the speed where the linear model's held foil makes the
drag's thrust (flexfin.studies.swimming.start_speed).

  flexfin sweep examples/{file} -o out/{folder} --workers 1
"""


def _speed(case) -> float:
    return round(swimming.start_speed(case), 4)


def one_hinge() -> str:
    base = load_case(HERE / "one_hinge.toml").with_updates(FIXED)
    points, labels = [], []
    for lam in LAMBDAS:
        for pk in PI_K:
            keys = {"hinge[0].position": lam, "hinge[0].pi_k": pk}
            points.append(keys | {"fluid.speed": _speed(base.with_updates(keys))})
            labels.append(f"lambda_{lam:g}_pi_k_{pk:g}")
    return swimming.sweep_text(
        name="swim_one_hinge", base="one_hinge.toml", fixed=FIXED, points=points, labels=labels,
        names={"hinge[0].position": "lambda", "hinge[0].pi_k": "pi_k",
               "fluid.speed": "start_speed"},
        description="one hinge, free swimming: lambda x Pi_k",
        header=HEADER.format(what=f"The one-hinge foil over lambda x Pi_k ({len(points)} cases)",
                             mass=swimming.MASS_RATIO, file="swim_one_hinge_sweep.toml",
                             folder="swim_one_hinge"))


def two_hinges() -> str:
    base = load_case(HERE / "two_hinges.toml").with_updates(FIXED)
    points = [{"hinge[*].pi_k": pk, "fluid.speed": _speed(base.with_updates({"hinge[*].pi_k": pk}))}
              for pk in PI_K_TWO]
    return swimming.sweep_text(
        name="swim_two_hinges", base="two_hinges.toml", fixed=FIXED, points=points,
        labels=[f"pi_k_{pk:g}" for pk in PI_K_TWO],
        names={"hinge[*].pi_k": "pi_k", "fluid.speed": "start_speed"},
        description="two hinges at 0.2 and 0.7, equal Pi_k, free swimming",
        header=HEADER.format(what="The two-hinge foil (0.2, 0.7, equal Pi_k) over Pi_k "
                             f"({len(points)} cases)", mass=swimming.MASS_RATIO,
                             file="swim_two_hinges_sweep.toml", folder="swim_two_hinges"))


def graded() -> str:
    base = load_case(HERE / "swim_graded_plate.toml")
    points, labels = [], []
    for name, (profile, exponent, tip) in PROFILES.items():
        for s in S_REF:
            ei = round(s * RHO * swimming.REFERENCE_SPEED**2 * CHORD**3, 6)
            keys = {"beam.profile": profile, "beam.exponent": exponent, "beam.tip_ratio": tip,
                    "beam.EI": ei}
            points.append(keys | {"fluid.speed": _speed(base.with_updates(keys))})
            labels.append(f"{name}_S_{s:.3g}")
    return swimming.sweep_text(
        name="swim_graded", base="swim_graded_plate.toml", points=points, labels=labels,
        names={"beam.profile": "profile", "beam.exponent": "exponent",
               "beam.tip_ratio": "tip_ratio", "beam.EI": "EI", "fluid.speed": "start_speed"},
        description="graded plates, free swimming: profile x EI(0)",
        header=HEADER.format(what=f"Graded plates ({', '.join(PROFILES)}) over EI(0) = S_ref rho "
                             "U_ref^2 c^3, S_ref = 20-400 at U_ref = 0.1 m/s "
                             f"({len(points)} cases)",
                             mass=swimming.MASS_RATIO, file="swim_graded_sweep.toml",
                             folder="swim_graded"))


def write_sweeps() -> None:
    for name, make in (("swim_one_hinge_sweep.toml", one_hinge),
                       ("swim_two_hinges_sweep.toml", two_hinges),
                       ("swim_graded_sweep.toml", graded)):
        (HERE / name).write_text(make())
        print("wrote", HERE / name, flush=True)


def histories(out: Path) -> None:
    """U(t) of the rigid swimmer from rest and from near its speed, and of
    the one-hinge foil at lambda = 0, Pi_k = 0.25 from its start speed."""
    from flexfin.simulation.loop import simulate

    rigid = load_case(HERE / "swim_rigid.toml")
    flexible = load_case(HERE / "one_hinge.toml").with_updates(
        FIXED | {"hinge[0].position": 0.0, "hinge[0].pi_k": 0.25})
    runs = {"rigid_from_rest": rigid.with_updates({"fluid.speed": 0.0}),
            "rigid_near": rigid,
            "one_hinge_near": flexible.with_updates({"fluid.speed": _speed(flexible)})}
    out.mkdir(parents=True, exist_ok=True)
    for name, case in runs.items():
        result = simulate(case, progress=False)
        result.to_netcdf(out / f"{name}.nc")
        print(json.dumps({"run": name, "start_speed": case.fluid.speed,
                          **{k: result.metrics[k] for k in ("swim_speed", "k_swim",
                                                            "cost_of_transport")},
                          **{k: result.info[k] for k in ("cycles", "periodic", "wall_time_s")}}),
              flush=True)


def figures(sweeps: Path, runs: Path, out: Path) -> None:
    import xarray as xr

    grids = {key: swimming.open_swim_sweep(sweeps / folder)
             for key, folder in (("one", "swim_one_hinge"), ("two", "swim_two_hinges"),
                                 ("graded", "swim_graded")) if (sweeps / folder).exists()}
    labels = {"rigid_from_rest": "rigid, from rest", "rigid_near": "rigid, from 0.32 m/s",
              "one_hinge_near": r"one hinge $\lambda$ = 0, $\Pi_k$ = 0.25, from its estimate"}
    found = [(label, xr.load_dataset(runs / f"{name}.nc")) for name, label in labels.items()
             if (runs / f"{name}.nc").exists()]
    rigid = None
    for label, ds in found:
        if label == "rigid, from rest":
            rigid = {"swim_speed": float(ds.attrs["speed"]),
                     "cost_of_transport": float(ds.attrs["metric_cost_of_transport"]),
                     "eta_p": float(ds.attrs["metric_Cp_drag"])
                     / float(ds.attrs["metric_Cp_actuator"])}
    # The prescribed-speed optima: the paper's study at k = 2.87 (the peak
    # Ct of docs/studies/paper.md, 150 panels, 150 steps) and the held
    # foils of swim_held_one_hinge_sweep.toml at the rigid swimmer's speed.
    marks = [("held at k = 2.87: peak $C_t$ (paper's study)", 0.26, 0.0, "D")]
    held = None
    if (sweeps / "swim_held_one_hinge").exists():
        held = swimming.open_swim_sweep(sweeps / "swim_held_one_hinge")
        best = swimming.extremum(held, "Ct")
        marks.append(("held at k = 0.914: peak $C_t$", best["pi_k"], best["lambda_"], "s"))
        best = swimming.extremum(held, "eta_actuator")
        marks.append((r"held at k = 0.914: peak $\eta_{\mathrm{actuator}}$", best["pi_k"],
                      best["lambda_"], "^"))
    data = swimming.draw_study(out, histories=found, rigid=rigid, marks=marks, **grids)
    data["rigid"] = rigid
    if held is not None:
        data["held_one_hinge"] = {
            "best_Ct": swimming.extremum(held, "Ct"),
            "best_eta_actuator": swimming.extremum(held, "eta_actuator"),
            "counts": swimming.run_counts(held),
            "per_lambda": {key: swimming.per_row(held, key, "lambda_", "pi_k")
                           for key in ("Ct", "eta_actuator", "A_star")}}
    (out / "swimming_data.json").write_text(json.dumps(data, indent=1) + "\n")
    print(json.dumps(data, indent=1))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("sweeps")
    p = sub.add_parser("histories")
    p.add_argument("out", type=Path)
    p = sub.add_parser("figures")
    p.add_argument("--sweeps", type=Path, default=Path("out"))
    p.add_argument("--histories", type=Path, default=Path("out/swim_histories"))
    p.add_argument("-o", "--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    if args.what == "sweeps":
        write_sweeps()
    elif args.what == "histories":
        histories(args.out)
    else:
        figures(args.sweeps, args.histories, args.out)


if __name__ == "__main__":
    main(sys.argv[1:])
