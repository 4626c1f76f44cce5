"""Benchmark of the wake sums: the exact sums against the fast multipole
method (``flexfin.kernels.fmm``) on a real rolled-up wake.

Usage::

    python benchmarks/bench_wake.py --wake FILE.npz [--repeats N] [--no-docs] [--tol T]
    python benchmarks/bench_wake.py --make-wake FILE.npz [--cycles 8]
    NUMBA_NUM_THREADS=2 python benchmarks/bench_wake.py --wake FILE.npz --threads [--repeats N]

``--wake FILE.npz``: a saved wake (arrays ``x``, ``y``, ``mu`` as the run
Dataset's ``wake_x``, ``wake_y``, ``wake_mu``); ``--make-wake`` writes one,
the rigid baseline at 150 panels and the paper's 800 steps per cycle
(``--cycles 13`` for 10^4 nodes: a few minutes of CPU).  For the newest M
= 500 ... 10^4 nodes of it (as many as it has) the script times, per call,
the four sums of a step at the paper's 700 panels (the teardrop of
examples/baseline.toml at rest; its sources and doublet vortices unit-size
patterns):

* roll-up: the wake's vortices (Rankine core 0.005 m) on themselves, the
  pairs-once direct sum (``vortex_self_velocity``) against ``vortex_self_fmm``;
* wake potential on the 700 collocation points: the cluster tree
  (``doublet_potential_tree``, to rounding) against ``doublet_potential_fmm``;
* body sources on the wake nodes: ``source_velocity_tree`` against
  ``source_velocity_fmm``;
* body doublets (700 vortices, no core) on the wake nodes:
  ``vortex_velocity_direct`` against ``vortex_velocity_fmm``;

each the median of ``--repeats`` calls, the two methods alternating, with
the FMM's largest difference from the exact sum relative to the largest
value; the growth exponents (least-squares slope of log time against log M
over the M >= 2000); and writes the table between the markers in
docs/kernel_timings.md (unless ``--no-docs``).  Times are CPU times
(``time.process_time``); run with ``NUMBA_NUM_THREADS=1`` for
single-threaded figures.

``--threads`` (run with ``NUMBA_NUM_THREADS=2``) prints instead, for the
newest 6400 nodes (or all), the wall time of the sums of a step with 1 and
2 numba threads (``numba.set_num_threads``, alternating, medians): the
roll-up's self FMM and the body's terms apart and in one parallel region
(``fmm_self.rollup_velocity_fmm_in_order``), the self FMM alone, and the
wake's potential and gradient on the 700 collocation points in one pass.
Wall times, so only on an idle machine.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import statistics
import time
from pathlib import Path

import numpy as np

from flexfin import kernels
from flexfin.kernels import dispatch

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "kernel_timings.md"
START, END = "<!-- bench_wake_fmm:start -->", "<!-- bench_wake_fmm:end -->"
SIZES = (500, 1000, 2000, 4000, 6400, 10000)
CORE = 0.005
PANELS = 700


def real_wake(path, m: int):
    """The newest m nodes of a saved wake and their vortex strengths."""
    data = np.load(path)
    nodes = np.column_stack([data["x"], data["y"]])
    mu = np.append(data["mu"], 0.0)
    gamma = np.zeros(nodes.shape[0])
    gamma[:-1] += mu[:-1]
    gamma[1:] -= mu[:-1]
    return np.ascontiguousarray(nodes[-m:]), np.ascontiguousarray(gamma[-m:])


def make_wake(path, cycles: int) -> None:
    from flexfin.case import load_case
    from flexfin.simulation.loop import simulate

    case = load_case(ROOT / "examples" / "baseline.toml").with_updates(
        {"foil.panels": 150, "solver.steps_per_cycle": 800, "solver.max_cycles": cycles,
         "solver.min_cycles": cycles})
    ds = simulate(case, progress=False).dataset
    np.savez(path, x=ds["wake_x"].values, y=ds["wake_y"].values, mu=ds["wake_mu"].values)


def paper_body():
    """Nodes and collocation points of the baseline's teardrop at 700 panels."""
    from flexfin.foil.geometry import build_foil

    nodes = build_foil(0.1, "teardrop", 0.1, PANELS).nodes
    return nodes, 0.5 * (nodes[1:] + nodes[:-1])


def calls(positions, gamma, tol):
    """(name, exact call, fast call) of the four sums for one wake."""
    body, colloc = paper_body()
    q1, q2 = positions[1:], positions[:-1]  # the wake's panels, as wake.py lays them
    mu = -np.cumsum(gamma)[:-1]
    k = np.arange(PANELS)
    sigma = np.sin(0.05 * k)
    g_body = np.cos(0.05 * k) * 1e-3
    b1, b2 = body[:-1], body[1:]
    return [
        ("roll-up, wake on wake (M^2)",
         lambda: kernels.vortex_self_velocity(positions, gamma, CORE),
         lambda: kernels.vortex_self_fmm(positions, gamma, CORE, tol)),
        ("wake potential on the body (N M)",
         lambda: kernels.doublet_potential_tree(colloc, q1, q2, mu),
         lambda: kernels.doublet_potential_fmm(colloc, q1, q2, mu, tol)),
        ("body sources on the wake (N M)",
         lambda: kernels.source_velocity_tree(positions, b1, b2, sigma),
         lambda: kernels.source_velocity_fmm(positions, b1, b2, sigma, tol)),
        ("body doublets on the wake (N M)",
         lambda: kernels.vortex_velocity_direct(positions, b1, g_body, 0.0),
         lambda: kernels.vortex_velocity_fmm(positions, b1, g_body, 0.0, tol)),
    ]


def alternating_medians(exact, fast, repeats: int):
    """Median CPU seconds of each of two calls, alternating, after a warm-up."""
    exact()
    fast()
    te, tf = [], []
    for _ in range(repeats):
        t0 = time.process_time()
        exact()
        te.append(time.process_time() - t0)
        t0 = time.process_time()
        fast()
        tf.append(time.process_time() - t0)
    return statistics.median(te), statistics.median(tf)


def measure(wake, repeats: int, tol: float):
    """{sum name: [(M, exact s, fast s, relative difference), ...]}."""
    n_nodes = np.load(wake)["x"].size
    rows = {}
    for m in [s for s in SIZES if s <= n_nodes]:
        positions, gamma = real_wake(wake, m)
        for name, exact, fast in calls(positions, gamma, tol):
            ref = exact()
            error = float(np.max(np.abs(fast() - ref)) / np.max(np.abs(ref)))
            t_exact, t_fast = alternating_medians(exact, fast, repeats)
            rows.setdefault(name, []).append((m, t_exact, t_fast, error))
    return rows


def exponent(sizes, times) -> float:
    big = [i for i, m in enumerate(sizes) if m >= 2000]
    return float(np.polyfit(np.log(np.take(sizes, big)), np.log(np.take(times, big)), 1)[0])


def crossover(rows):
    """Smallest M from which the FMM is the faster at every larger M measured."""
    m_win = None
    for m, t_exact, t_fast, _ in reversed(rows):
        if t_fast >= t_exact:
            break
        m_win = m
    return m_win


def render(rows, repeats: int, tol: float) -> str:
    lines = [f"Generated by `python benchmarks/bench_wake.py --wake ...` on "
             f"{dt.datetime.now(dt.timezone.utc).isoformat(timespec='seconds')}: median CPU "
             f"time of {repeats} calls (exact and FMM alternating), the newest M nodes of a real "
             f"wake (rigid baseline, 800 steps per cycle), {PANELS} body panels, core {CORE} m, "
             f"FMM tol {tol:g}; NUMBA_NUM_THREADS="
             f"{os.environ.get('NUMBA_NUM_THREADS', 'default')}; load average after: "
             f"{tuple(round(x, 2) for x in os.getloadavg())}.", "",
             "| sum | M | exact [ms] | FMM [ms] | FMM / exact | max difference / max value |",
             "|---|---|---|---|---|---|"]
    notes = []
    for name, rs in rows.items():
        for m, t_exact, t_fast, error in rs:
            lines.append(f"| {name} | {m} | {1e3 * t_exact:.2f} | {1e3 * t_fast:.2f} | "
                         f"{t_fast / t_exact:.2f} | {error:.1e} |")
        sizes = [r[0] for r in rs]
        if sum(m >= 2000 for m in sizes) >= 2:
            win = crossover(rs)
            notes.append(f"{name}: exponent exact {exponent(sizes, [r[1] for r in rs]):.2f}, "
                         f"FMM {exponent(sizes, [r[2] for r in rs]):.2f}; "
                         + (f"FMM faster from M = {win}" if win else
                            f"FMM not faster at the largest M = {sizes[-1]}"))
    lines += ["", "Growth exponents (M >= 2000): " + "; ".join(notes) + ".",
              "", f"Switches in `kernels/dispatch.py`: roll-up from "
              f"{dispatch.SELF_FMM_NODES:,} nodes; wake potential from "
              f"{dispatch.DOUBLET_FMM_PAIRS:,} pairs; other vortex sums from "
              f"{dispatch.VORTEX_FMM_PAIRS:,} pairs; body sources "
              + (f"from {dispatch.SOURCE_FMM_PAIRS:,} pairs."
                 if dispatch.SOURCE_FMM_PAIRS < 10**15 else "never (the tree stays).")]
    return "\n".join(lines)


def write_docs(block: str) -> None:
    """Replace the block between the markers (appended to the wake-sum
    section if missing)."""
    text = DOCS.read_text()
    if START not in text:
        raise SystemExit(f"error: {DOCS} has no {START} marker")
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    DOCS.write_text(f"{head}{START}\n{block}\n{END}{tail}")


def thread_timings(wake, repeats: int) -> None:
    """Wall ms of each sum of a step with 1 and 2 threads (module docstring)."""
    import numba

    from flexfin.kernels import fmm, fmm_self

    n_nodes = np.load(wake)["x"].size
    positions, gamma = real_wake(wake, min(6400, n_nodes))
    body, colloc = paper_body()
    q1, q2 = positions[1:], positions[:-1]
    mu = -np.cumsum(gamma)[:-1]
    k = np.arange(PANELS)
    sigma, g_body = np.sin(0.05 * k), np.cos(0.05 * k) * 1e-3
    b1, b2 = body[:-1], body[1:]
    nodes_order = kernels.kd_order(positions)
    panels_order = kernels.kd_order(0.5 * (q1 + q2))
    tol = kernels.FMM_TOL
    sums = {
        "roll-up: self FMM + body terms, apart": lambda: (
            kernels.body_velocity_sum(positions, b1, b2, sigma, g_body),
            fmm_self.vortex_self_fmm_in_order(positions, gamma, CORE, tol, nodes_order)),
        "roll-up: one parallel region": lambda: fmm_self.rollup_velocity_fmm_in_order(
            positions, gamma, CORE, tol, nodes_order, b1, b2, sigma, g_body),
        "self FMM alone": lambda: fmm_self.vortex_self_fmm_in_order(positions, gamma, CORE, tol,
                                                               nodes_order),
        "wake potential + gradient on the body":
            lambda: fmm.doublet_potential_gradient_fmm_in_order(colloc, q1, q2, mu, tol,
                                                                panels_order),
    }
    times = {(name, n): [] for name in sums for n in (1, 2)}
    for name, call in sums.items():
        for n in (1, 2):
            numba.set_num_threads(n)
            call()
    for _ in range(repeats):
        for name, call in sums.items():
            for n in (1, 2):
                numba.set_num_threads(n)
                t0 = time.perf_counter()
                call()
                times[(name, n)].append(time.perf_counter() - t0)
    print(f"| sum (M = {positions.shape[0]}) | 1 thread [ms] | 2 threads [ms] | 2 / 1 |")
    print("|---|---|---|---|")
    for name in sums:
        t1, t2 = (1e3 * statistics.median(times[(name, n)]) for n in (1, 2))
        print(f"| {name} | {t1:.2f} | {t2:.2f} | {t2 / t1:.2f} |")
    print(f"load average after: {tuple(round(x, 2) for x in os.getloadavg())}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-docs", action="store_true")
    parser.add_argument("--tol", type=float, default=kernels.FMM_TOL)
    parser.add_argument("--wake", help="a saved wake (.npz)")
    parser.add_argument("--make-wake", metavar="PATH", help="write a real wake to PATH and stop")
    parser.add_argument("--cycles", type=int, default=8, help="cycles of --make-wake")
    parser.add_argument("--threads", action="store_true",
                        help="1 against 2 numba threads for the sums of a step (wall times)")
    args = parser.parse_args()
    if args.make_wake:
        make_wake(args.make_wake, args.cycles)
        return
    if not args.wake:
        raise SystemExit("error: --wake FILE.npz is required (make one with --make-wake)")
    if args.threads:
        thread_timings(args.wake, args.repeats)
        return
    block = render(measure(args.wake, args.repeats, args.tol), args.repeats, args.tol)
    print(block)
    if not args.no_docs:
        write_docs(block)


if __name__ == "__main__":
    main()
