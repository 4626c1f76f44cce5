"""One run at the paper's resolution: 700 panels, 800 steps per cycle,
8 cycles forced (6400 steps), timed in wall and CPU time.

Usage::

    python benchmarks/bench_paper.py rigid|one|two [--coupling iqn|aitken]
        [--cycles N] [--panels N] [--steps N] [--parts] [--json PATH]
    python benchmarks/bench_paper.py rigid --compare-sums [--rounds N] [--json PATH]

Cases: ``rigid`` the baseline (examples/baseline.toml), ``one``
one hinge at lambda = 0.8 with Pi_k = 0.3 (examples/one_hinge.toml with
those values), ``two`` the two-hinge example (0.2, 0.7, Pi_k 0.35).  Prints
one JSON object: wall and CPU seconds (``time.process_time``: all threads
of the process; run with ``NUMBA_NUM_THREADS=1`` for the single-threaded
work, which a loaded machine distorts least), steps, coupling iterations
per step, the bent-solve counters (GMRES solves, iterations,
factorizations), Ct, Cp and eta as exact reprs, and the load average before
and after.  ``PYTHONPATH=<other checkout>/src`` times another version of
the package with the same script (the before/after pairs of
docs/performance.md).

``--parts`` adds the CPU milliseconds per step of each part of the time
loop (``parts_ms_per_step``: the wake's sums on the body once per step,
the near wake summed exactly at each evaluation, the influence update, the
dense solve, the rest of the fluid solve (Kutta column, source product,
loads), placing the body, generalized forces, the structure, the coupling
algebra, the roll-up, and what is left: recording, checks, Python glue),
and the evaluations per step, by wrapping those functions with CPU-time
counters (~1 us a call).

``--compare-sums`` runs the case ``--rounds`` times (default 1) with the
exact wake sums only (the FMM's switches in ``flexfin.kernels.dispatch``
moved out of reach) and with the shipped switches (the fast multipole
sums), alternating, in one process, and prints wall and CPU seconds of
each (medians), their ratio, and the largest relative change of Ct, Cp
and eta (the FMM's tolerance ``FMM_TOL`` is chosen so that it stays under
1e-6: docs/performance.md, "Switches that trade speed for accuracy").
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def paper_case(which: str, coupling: str | None, cycles: int, panels: int, steps: int):
    from flexfin.case import load_case

    if which == "rigid":
        case = load_case(ROOT / "examples" / "baseline.toml")
    elif which == "one":
        case = load_case(ROOT / "examples" / "one_hinge.toml").with_updates(
            {"hinge[0].position": 0.8, "hinge[0].pi_k": 0.3})
    elif which == "two":
        case = load_case(ROOT / "examples" / "two_hinges.toml")
    else:
        raise SystemExit(f"error: case must be rigid, one or two, not {which!r}")
    updates = {"foil.panels": panels, "solver.steps_per_cycle": steps,
               "solver.max_cycles": cycles, "solver.min_cycles": cycles}
    if coupling and which != "rigid":
        updates["solver.coupling"] = coupling
    return case.with_updates(updates)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case", choices=["rigid", "one", "two"])
    ap.add_argument("--coupling", choices=["iqn", "aitken"], default=None)
    ap.add_argument("--cycles", type=int, default=8)
    ap.add_argument("--panels", type=int, default=700)
    ap.add_argument("--steps", type=int, default=800, help="steps per cycle")
    ap.add_argument("--json", metavar="PATH", help="also write the object to PATH")
    ap.add_argument("--compare-sums", action="store_true",
                    help="exact wake sums against the fast multipole sums, in one process")
    ap.add_argument("--rounds", type=int, default=1, help="rounds of --compare-sums")
    ap.add_argument("--parts", action="store_true",
                    help="also the CPU ms per step of each part of the loop")
    args = ap.parse_args(argv)
    if args.compare_sums:
        return compare_sums(args)
    from flexfin.simulation.loop import Simulation

    case = paper_case(args.case, args.coupling, args.cycles, args.panels, args.steps)
    # compile / load the kernels outside the timing
    Simulation(case.with_updates({"solver.steps_per_cycle": 20, "solver.max_cycles": 1,
                                  "solver.min_cycles": 1})).run(progress=False)
    _warm_fmm()
    load_before = os.getloadavg()
    sim = Simulation(case)
    counters = _count_parts(sim) if args.parts else None
    cpu0, wall0 = time.process_time(), time.perf_counter()
    result = sim.run(progress=False)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    out = {"case": args.case, "coupling": args.coupling or case.solver.coupling,
           "panels": args.panels, "steps_per_cycle": args.steps, "cycles": args.cycles,
           "wall_s": wall, "cpu_s": cpu, "steps": result.info["steps"],
           "iterations_per_step": result.info["fsi_iterations_mean"],
           "solve_stats": getattr(sim.fluid, "solve_stats", None),
           "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "default"),
           "metrics": {k: repr(float(result.metrics[k])) for k in ("Ct", "Cp", "eta")},
           "load_before": load_before, "load_after": os.getloadavg(),
           "package": str(Path(sys.modules["flexfin"].__file__).parent)}
    if counters is not None:
        out.update(_parts_per_step(counters, cpu, result.info["steps"]))
    text = json.dumps(out)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


def _warm_fmm() -> None:
    """Compile / load the FMM kernels and start their threads before the
    timing: a short run's wake stays below the switches, and the first FMM
    call of a process otherwise lands in the timed run (~0.7 s from a warm
    cache, ~27 s of compiling from a cold one)."""
    import numpy as np

    from flexfin.kernels import fmm, fmm_expansions, fmm_self

    for n in (64, 2000):  # 2000^2 pairs: the two-thread walks too
        pts = np.random.default_rng(0).normal(size=(n, 2))
        fmm_self.vortex_self_fmm(pts, pts[:, 0].copy(), 0.01, fmm_expansions.FMM_TOL)
        fmm.vortex_velocity_fmm(pts, pts, pts[:, 0].copy(), 0.0, fmm_expansions.FMM_TOL)
        fmm.doublet_potential_fmm(pts, pts, pts[::-1].copy(), pts[:, 0].copy(),
                                  fmm_expansions.FMM_TOL)


def _count_parts(sim) -> dict:
    """Wrap the time loop's parts of ``sim`` with CPU-time counters
    {name: [seconds, calls]} (instance attributes, and the functions the
    simulation module calls by name; undone by nothing: one run per process)."""
    import flexfin.fluid.panel_method as fluid_module
    import flexfin.simulation.loop as sim_module

    counters: dict[str, list] = {}

    def timed(name, fn):
        cell = counters.setdefault(name, [0.0, 0])

        def wrapper(*a, **k):
            t = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                cell[0] += time.process_time() - t
                cell[1] += 1
        return wrapper

    fluid = sim.fluid
    fluid.frozen_wake = timed("wake_on_body", fluid.frozen_wake)
    fluid.body_influence = timed("influence", fluid.body_influence)
    fluid._solve_dirichlet = timed("dense_solve", fluid._solve_dirichlet)
    fluid.solve = timed("fluid_solve", fluid.solve)
    fluid_module.FrozenWake.potential_at = timed("near_wake", fluid_module.FrozenWake.potential_at)
    sim._place = timed("place_body", sim._place)
    sim._convect = timed("roll_up", sim._convect)
    for name, label in (("advance_chain", "structure"), ("generalized_forces", "gen_forces"),
                        ("added_mass", "added_mass")):
        setattr(sim_module, name, timed(label, getattr(sim_module, name)))
    coupler_solve = sim.coupler.solve

    def solve(evaluate, x0, **k):
        return coupler_solve(timed("evaluate", evaluate), x0, **k)
    sim.coupler.solve = timed("coupler", solve)
    return counters


def _parts_per_step(counters: dict, cpu: float, steps: int) -> dict:
    """Exclusive CPU ms per step of each part from the nested counters."""
    total = {k: v[0] for k, v in counters.items()}
    get = total.get
    parts = {
        "wake_on_body": get("wake_on_body", 0.0),
        "near_wake": get("near_wake", 0.0),
        "influence": get("influence", 0.0),
        "dense_solve": get("dense_solve", 0.0),
        "fluid_rest": get("fluid_solve", 0.0) - get("influence", 0.0) - get("dense_solve", 0.0),
        "place_body": get("place_body", 0.0),
        "gen_forces": get("gen_forces", 0.0),
        "structure": get("structure", 0.0),
        "added_mass": get("added_mass", 0.0),
        "coupling": get("coupler", 0.0) - get("evaluate", 0.0),
        "roll_up": get("roll_up", 0.0),
    }
    parts["other"] = cpu - sum(parts.values())
    evaluations = counters.get("evaluate", [0.0, 0])[1]
    return {"parts_ms_per_step": {k: 1e3 * v / steps for k, v in parts.items()},
            "evaluations_per_step": evaluations / steps}


def _timed_run(case):
    """(wall s, CPU s, {Ct, Cp, eta}) of one run after the warm-up."""
    from flexfin.simulation.loop import Simulation

    sim = Simulation(case)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    result = sim.run(progress=False)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    return wall, cpu, {k: float(result.metrics[k]) for k in ("Ct", "Cp", "eta")}


def compare_sums(args) -> int:
    """Exact wake sums against the FMM, alternating rounds in one process."""
    import statistics

    from flexfin.kernels import dispatch, fmm_expansions
    from flexfin.simulation.loop import Simulation

    case = paper_case(args.case, args.coupling, args.cycles, args.panels, args.steps)
    shipped = {name: getattr(dispatch, name) for name in
               ("SELF_FMM_NODES", "VORTEX_FMM_PAIRS", "DOUBLET_FMM_PAIRS", "SOURCE_FMM_PAIRS")}

    def use(fast: bool) -> None:
        for name, value in shipped.items():
            setattr(dispatch, name, value if fast else 10**18)

    short = case.with_updates({"solver.steps_per_cycle": 20, "solver.max_cycles": 1,
                               "solver.min_cycles": 1})
    for fast in (False, True):  # compile / load the kernels of both outside the timing
        use(fast)
        Simulation(short).run(progress=False)
        if fast:
            _warm_fmm()
    load_before = os.getloadavg()
    runs = {"exact": [], "fmm": []}
    for _ in range(args.rounds):
        for label, fast in (("exact", False), ("fmm", True)):
            use(fast)
            runs[label].append(_timed_run(case))
            print(label, runs[label][-1], file=sys.stderr, flush=True)
    use(True)
    exact, fast = runs["exact"][0][2], runs["fmm"][0][2]
    med = {label: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs))
           for label, rs in runs.items()}
    out = {"case": args.case, "panels": args.panels, "steps_per_cycle": args.steps,
           "cycles": args.cycles, "rounds": args.rounds, "fmm_tol": fmm_expansions.FMM_TOL,
           "switches": shipped,
           "wall_s": {k: v[0] for k, v in med.items()}, "cpu_s": {k: v[1] for k, v in med.items()},
           "wall_ratio_fmm_over_exact": med["fmm"][0] / med["exact"][0],
           "all_wall_s": {k: [r[0] for r in rs] for k, rs in runs.items()},
           "metrics": {k: {"exact": repr(exact[k]), "fmm": repr(fast[k])} for k in exact},
           "max_relative_change": max(abs(fast[k] - exact[k]) / abs(exact[k]) for k in exact),
           "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "default"),
           "load_before": load_before, "load_after": os.getloadavg()}
    text = json.dumps(out)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
