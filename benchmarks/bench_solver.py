"""Benchmark of the flexfin solver: JIT warm-up, kernels and whole fluid steps.

Usage::

    python benchmarks/bench_solver.py [--quick] [--json PATH|-] [--no-docs]
                                      [--docs PATH] [--repeats N] [--threads N]

Measures

(a) JIT warm-up: a fresh interpreter imports flexfin, calls every kernel once
    and runs a tiny rigid case, with an empty numba cache (``NUMBA_CACHE_DIR``
    a new temporary directory) and with a warm one;
(b) time per call of every kernel, and per whole fluid step, against the wake
    length (at 150 panels) and against the panel count (at a fixed wake);
(c) the total wall time of the rigid baseline case (150 panels, 150 steps per
    cycle, 6 cycles), after warm-up.

Every figure is the median of at least ``--repeats`` (>= 5) runs; growth
ratios are ratios of medians.  The tables are written to
``docs/kernel_timings.md`` between its ``bench_solver`` markers (unless
``--no-docs``), keeping the page's hand-written text around them.

Kernel inputs are a real body (``Simulation.body_at``) and a wake laid along
the path the trailing edge traced, one node per step at the stream speed
(a wake without roll-up; the kernels' cost depends only on the sizes and,
through their far-field grouping, on distances).  Whole steps are timed
inside real runs (``Simulation.run``), one step being the time between two
calls of its per-step observer; the wake then has n + 2 nodes at step n.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from perf_report import fmt_time, render_markdown, sweep_tables, warmup_table, write_block

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "kernel_timings.md"
BASELINE_CASE = {"foil": {"panels": 150},
                 "solver": {"steps_per_cycle": 150, "max_cycles": 6, "min_cycles": 6}}
TINY_CASE = {"foil": {"panels": 20},
             "solver": {"steps_per_cycle": 8, "max_cycles": 1, "min_cycles": 1}}


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------

def median(xs):
    return statistics.median(xs) if xs else math.nan


def time_call(fn, args, repeats, min_time=0.02):
    """Median over ``repeats`` samples of the time of one call; each sample
    averages as many calls as take ``min_time`` (one call at least)."""
    fn(*args)  # compile or load, and warm the caches
    t0 = time.perf_counter()
    fn(*args)
    once = time.perf_counter() - t0
    inner = max(1, int(min_time / max(once, 1e-9)))
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn(*args)
        samples.append((time.perf_counter() - t0) / inner)
    return median(samples)


def machine_info():
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        cpu = platform.processor() or "unknown"
    try:
        nproc = subprocess.run(["nproc"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        nproc = str(os.cpu_count())
    import numba
    import numpy

    import flexfin
    import flexfin.kernels  # noqa: F401  (sets OMP_WAIT_POLICY unless set)

    return {"flexfin": str(Path(flexfin.__file__).resolve().parent), "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "nproc": nproc, "cpu": cpu, "python": platform.python_version(),
            "numpy": numpy.__version__, "numba": numba.__version__,
            "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "unset"),
            "threading_layer": _threading_layer(), "platform": platform.platform()}


def _threading_layer():
    import numba
    import numpy as np

    from flexfin import kernels

    kernels.vortex_velocity_sum(np.zeros((400, 2)), np.ones((400, 2)), np.ones(400), 0.1)
    try:
        return numba.threading_layer()
    except ValueError:
        return "unknown"


def load_average():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


# --------------------------------------------------------------------------
# (a) JIT warm-up in a fresh interpreter
# --------------------------------------------------------------------------

WARMUP_SCRIPT = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
from flexfin import kernels
t_import = time.perf_counter() - t0
rng = np.random.default_rng(0)
p = rng.uniform(size=(50, 2)); a = rng.uniform(size=(30, 2)); b = a + 0.01
s = rng.uniform(size=30)
calls = {
    "panel_potential_matrices": lambda: kernels.panel_potential_matrices(p, a, b),
    "doublet_potential_matrix": lambda: kernels.doublet_potential_matrix(p, a, b),
    "doublet_potential_sum": lambda: kernels.doublet_potential_sum(p, a, b, s),
    "source_velocity_sum": lambda: kernels.source_velocity_sum(p, a, b, s),
    "vortex_velocity_sum": lambda: kernels.vortex_velocity_sum(p, a, s, 0.01),
}
first = {}
for name, call in calls.items():
    t = time.perf_counter(); call(); first[name] = time.perf_counter() - t
t = time.perf_counter()
from flexfin.case import case_from_dict
from flexfin.simulation.loop import Simulation
t_import_sim = time.perf_counter() - t
case = case_from_dict(json.loads(%(case)r))
t = time.perf_counter(); Simulation(case).run(progress=False); run1 = time.perf_counter() - t
t = time.perf_counter(); Simulation(case).run(progress=False); run2 = time.perf_counter() - t
print("RESULT " + json.dumps({"import_kernels_s": t_import, "first_call_s": first,
                              "import_simulation_s": t_import_sim,
                              "first_tiny_run_s": run1, "second_tiny_run_s": run2}))
"""


def warmup_once(cache_dir):
    import flexfin

    # The child imports the same flexfin as this process.
    src = str(Path(flexfin.__file__).resolve().parents[1])
    path = os.pathsep.join(p for p in [src, os.environ.get("PYTHONPATH", "")] if p)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=path)
    script = WARMUP_SCRIPT % {"case": json.dumps(TINY_CASE)}
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env,
                         cwd=str(ROOT))
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"warm-up subprocess failed:\n{out.stderr[-3000:]}")
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    res = json.loads(line[len("RESULT "):])
    res["process_wall_s"] = wall
    res["jit_s"] = sum(res["first_call_s"].values()) + res["first_tiny_run_s"] - res["second_tiny_run_s"]
    return res


def bench_warmup(repeats):
    cold, warm = [], []
    with tempfile.TemporaryDirectory(prefix="flexfin-numba-warm-") as warm_dir:
        warmup_once(warm_dir)  # fills the cache
        for _ in range(repeats):
            with tempfile.TemporaryDirectory(prefix="flexfin-numba-cold-") as cold_dir:
                cold.append(warmup_once(cold_dir))
            warm.append(warmup_once(warm_dir))

    def summary(runs):
        keys = ["process_wall_s", "import_kernels_s", "import_simulation_s", "jit_s",
                "first_tiny_run_s", "second_tiny_run_s"]
        out = {k: median([r[k] for r in runs]) for k in keys}
        out["first_call_s"] = {k: median([r["first_call_s"][k] for r in runs])
                               for k in runs[0]["first_call_s"]}
        out["samples"] = len(runs)
        return out

    return {"cold": summary(cold), "warm": summary(warm)}


# --------------------------------------------------------------------------
# (b) kernels and whole steps against wake length and panel count
# --------------------------------------------------------------------------

def make_inputs(n_panels, n_wake):
    """Body at t = 2 cycles and a straight-path wake of ``n_wake`` nodes."""
    import numpy as np

    from flexfin.case import case_from_dict
    from flexfin.simulation.loop import Simulation

    case = case_from_dict({"foil": {"panels": n_panels},
                           "solver": {"steps_per_cycle": 150, "max_cycles": 6, "min_cycles": 6}})
    sim = Simulation(case)
    t = 2.0 / sim.frequency
    body, _ = sim.body_at(t)
    u = sim.fluid.freestream
    k = np.arange(n_wake)[::-1]  # oldest node first, the trailing edge last
    te = np.array([sim.body_at(t - kk * sim.dt)[0].te for kk in k])
    wake = te + (k * sim.dt)[:, None] * u
    rng = np.random.default_rng(0)
    mu_wake = 1e-3 * rng.normal(size=n_wake - 1)
    gamma_wake = np.zeros(n_wake)
    gamma_wake[:-1] += mu_wake
    gamma_wake[1:] -= mu_wake
    sigma = np.einsum("ij,ij->i", body.normal, body.panel_vel - u)
    gamma_body = 1e-3 * rng.normal(size=n_panels)
    return {"sim": sim, "body": body, "wake": wake, "mu_wake": mu_wake,
            "gamma_wake": gamma_wake, "sigma": sigma, "gamma_body": gamma_body,
            "core": sim.core_radius}


def kernel_calls(inp):
    """The kernel calls of one rigid fluid step (and the O(N^2) influence),
    with the argument shapes fluid.py uses."""
    from flexfin import kernels

    body, wake = inp["body"], inp["wake"]
    q1, q2 = body.nodes[:-1], body.nodes[1:]
    free = wake[:-1]
    return {
        "panel_potential_matrices (N^2, once if rigid)":
            (kernels.panel_potential_matrices, (body.colloc, q1, q2)),
        "doublet_potential_matrix (Kutta column, N)":
            (kernels.doublet_potential_matrix, (body.colloc, wake[-1:], wake[-2:-1])),
        "doublet_potential_sum (wake on body, NM)":
            (kernels.doublet_potential_sum, (body.colloc, wake[1:-1], wake[:-2], inp["mu_wake"][:-1])),
        "source_velocity_sum (body sources on wake, NM)":
            (kernels.source_velocity_sum, (free, q1, q2, inp["sigma"])),
        "vortex_velocity_sum (body doublets on wake, NM)":
            (kernels.vortex_velocity_sum, (free, q1, inp["gamma_body"], 0.0)),
        "vortex_velocity_sum (wake on wake, M^2)":
            (kernels.vortex_velocity_sum, (free, free, inp["gamma_wake"][:-1], inp["core"])),
        "vortex_velocity_sum (wake on body, NM, flexible)":
            (kernels.vortex_velocity_sum, (body.colloc, wake[:-1], inp["gamma_wake"][:-1], 0.0)),
    }


def bench_kernels(sizes, repeats):
    rows = []
    for n_panels, n_wake in sizes:
        inp = make_inputs(n_panels, n_wake)
        for name, (fn, args) in kernel_calls(inp).items():
            rows.append({"kernel": name, "panels": n_panels, "wake": n_wake,
                         "time_s": time_call(fn, args, repeats)})
    return rows


def timed_run(case_dict):
    """Run a case; return (per-step times, steps done, total wall time, error).

    A step's time runs from the end of the last step's flow solve (the
    observer's call) to the end of its own: the last step's wake roll-up
    and this step's solve; the first also holds the set-up."""
    from flexfin.case import case_from_dict
    from flexfin.errors import SimulationError
    from flexfin.simulation.loop import Simulation

    stamps = [time.perf_counter()]
    error = None
    t0 = time.perf_counter()
    try:
        Simulation(case_from_dict(case_dict)).run(
            progress=False, observer=lambda step: stamps.append(time.perf_counter()))
    except SimulationError as err:
        error = str(err)
    total = time.perf_counter() - t0
    steps = [b - a for a, b in zip(stamps[:-1], stamps[1:])]
    return steps, len(steps), total, error


def bench_steps(panel_counts, wake_lengths, fixed_wake, repeats, window=5):
    """Median time of a whole fluid step at wake lengths (at each panel
    count), each from ``repeats`` runs long enough to reach them."""
    rows = []
    errors = []
    for n_panels in panel_counts:
        targets = wake_lengths if n_panels == 150 else [fixed_wake]
        n_steps = max(targets) - 2 + window + 1
        spc = 150
        cycles = math.ceil(n_steps / spc)
        case = {"foil": {"panels": n_panels},
                "solver": {"steps_per_cycle": spc, "max_cycles": cycles, "min_cycles": cycles}}
        per_target = {m: [] for m in targets}
        for _ in range(repeats):
            steps, done, _, err = timed_run(case)
            if err:
                errors.append(f"{n_panels} panels: {err}")
            for m in targets:
                n = m - 2  # step at which the wake has m nodes
                window_steps = steps[max(0, n - window): n + window + 1]
                if n < done and window_steps:
                    per_target[m].append(median(window_steps))
        for m in targets:
            rows.append({"panels": n_panels, "wake": m, "time_s": median(per_target[m]),
                         "samples": len(per_target[m])})
    return rows, errors


# --------------------------------------------------------------------------
# (c) baseline total
# --------------------------------------------------------------------------

def bench_baseline(repeats):
    timed_run(TINY_CASE)  # compile / load the kernels
    totals, errors, steps_done = [], [], []
    for _ in range(repeats):
        steps, done, total, err = timed_run(BASELINE_CASE)
        totals.append(total)
        steps_done.append(done)
        if err:
            errors.append(err)
    return {"median_s": median(totals), "min_s": min(totals), "max_s": max(totals),
            "samples": len(totals), "steps": median(steps_done), "errors": errors,
            "per_step_s": median(totals) / max(median(steps_done), 1)}


def main(argv=None):
    args = parse_args(argv)
    res = measure(args.quick, args.repeats)
    if not args.no_docs:
        path = Path(args.docs)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_block(path, render_markdown(res))
        print(f"wrote {path}", file=sys.stderr)
    if args.json:
        text = json.dumps(res, indent=2, default=str)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text)
    return 0


def parse_args(argv):
    """The command line; sets NUMBA_NUM_THREADS and finds flexfin (installed
    or in this checkout's src/)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (wake <= 900, N <= 300)")
    ap.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH ('-': stdout)")
    ap.add_argument("--docs", metavar="PATH", default=str(DOCS), help="report to write")
    ap.add_argument("--no-docs", action="store_true", help="do not write the report")
    ap.add_argument("--repeats", type=int, default=5, help="runs per median (>= 5)")
    ap.add_argument("--threads", type=int, help="NUMBA_NUM_THREADS for this benchmark")
    args = ap.parse_args(argv)
    if args.repeats < 5:
        ap.error("--repeats must be >= 5 (medians of at least 5 runs)")
    if args.threads:
        os.environ["NUMBA_NUM_THREADS"] = str(args.threads)
    try:
        import flexfin  # noqa: F401
    except ImportError:  # run from a checkout without installing
        sys.path.insert(0, str(ROOT / "src"))
    return args


def measure(quick, repeats):
    """Run (a), (b) and (c), printing the tables; return every result."""
    if quick:
        wake_lengths, panel_counts, fixed_wake = [100, 300, 900], [100, 150, 300], 300
    else:
        wake_lengths, panel_counts, fixed_wake = [100, 300, 900, 2700], [100, 150, 300, 600], 900
    load_before = load_average()
    res = {"quick": quick, "repeats": repeats, "load_before": load_before,
           "machine": machine_info(), "warnings": []}
    t_start = time.perf_counter()

    print("(a) JIT warm-up ...", file=sys.stderr)
    res["warmup"] = bench_warmup(repeats)
    print(warmup_table(res["warmup"]))

    print("(b) kernels ...", file=sys.stderr)
    sizes = [(150, m) for m in wake_lengths] + [(n, fixed_wake) for n in panel_counts if n != 150]
    res["kernels"] = bench_kernels(sizes, repeats)
    print("(b) whole steps ...", file=sys.stderr)
    res["steps"], step_errors = bench_steps(panel_counts, wake_lengths, fixed_wake, repeats)
    res["warnings"] += [f"a timed run stopped early: {e}" for e in step_errors]
    res["sweep_tables"] = sweep_tables(res["kernels"], res["steps"], wake_lengths, panel_counts,
                                       fixed_wake)
    for t in res["sweep_tables"]:
        print("\n" + t)

    print("(c) baseline ...", file=sys.stderr)
    res["baseline"] = bench_baseline(repeats)
    b = res["baseline"]
    print(f"\nBaseline total: median {fmt_time(b['median_s'])} of {b['samples']} runs "
          f"({fmt_time(b['min_s'])} .. {fmt_time(b['max_s'])}), {b['steps']} steps")

    res["load_after"] = load_average()
    res["bench_wall_s"] = time.perf_counter() - t_start
    _warn_if_busy(res, load_before)
    return res


def _warn_if_busy(res, load_before):
    ncpu = os.cpu_count() or 1
    if max((load_before or [0])[0], (res["load_after"] or [0])[0]) > 0.5 * ncpu + 0.5:
        res["warnings"].append(
            f"the machine was busy (load average {load_before} before, {res['load_after']} "
            f"after, {ncpu} CPUs): other processes competed for the cores, and parallel "
            "kernels wait for descheduled threads; compare only numbers taken together")
    for w in res["warnings"]:
        print("warning:", w, file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
