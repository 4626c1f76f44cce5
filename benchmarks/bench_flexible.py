"""Benchmark of coupled (hinged) runs against the rigid baseline.

Usage::

    python benchmarks/bench_flexible.py [--repeats N] [--cycles N] [--no-docs] [--json PATH|-]

Runs, at the default resolution (150 panels, 150 steps per cycle) and for a
fixed number of cycles (6 unless ``--cycles``):

* the rigid baseline (``examples/baseline.toml``),
* the one-hinge example (``examples/one_hinge.toml``) with IQN-ILS and with
  the paper's Aitken scheme,
* the two-hinge example (``examples/two_hinges.toml``) with both schemes,

``--repeats`` rounds (>= 5), the cases alternating within each round so that
a change of the machine's load hits them alike.  Reported: the median total
time, its ratio to the rigid baseline's median *from the same rounds*, the
coupling iterations per step, and a breakdown of one step's cost, from
timers wrapped around the solver's parts in one extra run of each case:

* ``influence``: body-on-body influence (the blocks between elements),
* ``solve``: the dense linear solve (LU reuse and refinement),
* ``loads``: surface velocity, pressure and generalized forces,
* ``structure``: the chain over the step (N_s trapezoidal sub-steps),
* ``body``: placing the panels,
* ``wake``: wake on body (once per step) and the roll-up,
* ``other``: the rest (coupling algebra, recording, Python overhead).

The timers add a few microseconds per call; the breakdown is a profile,
the totals come from the untimed runs.  With ``--docs`` unset the table
replaces the block between the markers in ``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "performance.md"
START, END = "<!-- bench_flexible:start -->", "<!-- bench_flexible:end -->"

CASES = [("rigid baseline", "baseline.toml", None),
         ("one hinge (0.4, Pi_k 0.3)", "one_hinge.toml", "iqn"),
         ("one hinge (0.4, Pi_k 0.3)", "one_hinge.toml", "aitken"),
         ("two hinges (0.2, 0.7, Pi_k 0.35)", "two_hinges.toml", "iqn"),
         ("two hinges (0.2, 0.7, Pi_k 0.35)", "two_hinges.toml", "aitken")]
PARTS = ("influence", "solve", "loads", "structure", "body", "wake", "other")


def make_case(file, coupling, cycles):
    from flexfin.case import load_case

    updates = {"solver.max_cycles": cycles, "solver.min_cycles": cycles,
               "foil.panels": 150, "solver.steps_per_cycle": 150}
    if coupling:
        updates["solver.coupling"] = coupling
    return load_case(ROOT / "examples" / file).with_updates(updates)


def timed(case):
    from flexfin.simulation.loop import Simulation

    t0 = time.perf_counter()
    result = Simulation(case).run(progress=False)
    return time.perf_counter() - t0, result


class Timers:
    """Wrap the solver's parts with accumulating timers (outermost call
    only, so nested parts are not counted twice)."""

    WRAPPED = {
        "influence": [("flexfin.fluid.panel_method", "PanelMethod", "body_influence")],
        "solve": [("flexfin.fluid.panel_method", "PanelMethod", "_solve_dirichlet")],
        "loads": [("flexfin.fluid.panel_method", "PanelMethod", "_loads"),
                  ("flexfin.simulation.coupled_step", None, "generalized_forces")],
        "structure": [("flexfin.simulation.coupled_step", None, "advance_chain")],
        "body": [("flexfin.simulation.loop", "Simulation", "body_at")],
        "wake": [("flexfin.fluid.panel_method", "PanelMethod", "wake_potential"),
                 ("flexfin.fluid.panel_method", "PanelMethod", "wake_gradient"),
                 ("flexfin.simulation.loop", "Simulation", "_convect")],
    }

    def __init__(self):
        self.total = defaultdict(float)
        self._saved = []
        self._depth = 0

    def __enter__(self):
        import importlib

        for part, targets in self.WRAPPED.items():
            for module_name, cls_name, attr in targets:
                owner = importlib.import_module(module_name)
                if cls_name:
                    owner = getattr(owner, cls_name)
                raw = owner.__dict__[attr]
                func = raw.__func__ if isinstance(raw, staticmethod) else raw
                wrapped = self._wrap(part, func)
                setattr(owner, attr, staticmethod(wrapped) if isinstance(raw, staticmethod) else wrapped)
                self._saved.append((owner, attr, raw))
        return self

    def __exit__(self, *exc):
        for owner, attr, raw in reversed(self._saved):
            setattr(owner, attr, raw)

    def _wrap(self, part, func):
        def timed_call(*args, **kwargs):
            if self._depth:
                return func(*args, **kwargs)
            self._depth += 1
            t0 = time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                self.total[part] += time.perf_counter() - t0
                self._depth -= 1
        return timed_call


def breakdown(case):
    with Timers() as timers:
        total, result = timed(case)
    steps = result.info["steps"]
    parts = {p: timers.total[p] / steps for p in PARTS if p != "other"}
    parts["other"] = total / steps - sum(parts.values())
    return parts


def fmt_ms(s):
    return f"{1e3 * s:.2f}"


def run(repeats, cycles):
    sys.path.insert(0, str(ROOT / "src"))
    cases = [(label, coupling, make_case(file, coupling, cycles)) for label, file, coupling in CASES]
    for _, _, case in cases:  # compile / load the kernels
        timed(case.with_updates({"solver.max_cycles": 1, "solver.min_cycles": 1}))
    times = defaultdict(list)
    info = {}
    for _ in range(repeats):
        for label, coupling, case in cases:
            t, result = timed(case)
            times[(label, coupling)].append(t)
            info[(label, coupling)] = result.info
    rigid = statistics.median(times[(CASES[0][0], None)])
    rows = []
    for label, coupling, case in cases:
        key = (label, coupling)
        med = statistics.median(times[key])
        steps = info[key]["steps"]
        rows.append({"case": label, "coupling": coupling or "-",
                     "iterations": info[key]["fsi_iterations_mean"], "total_s": med,
                     "min_s": min(times[key]), "max_s": max(times[key]),
                     "per_step_s": med / steps, "ratio": med / rigid,
                     "parts_s": breakdown(case)})
    return rows


def markdown(rows, repeats, cycles):
    head = ["case", "coupling", "iterations / step", "total (median)", "per step", "vs rigid",
            *(f"{p} [ms]" for p in PARTS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join([
            r["case"], r["coupling"], f"{r['iterations']:.2f}", f"{r['total_s']:.2f} s",
            f"{fmt_ms(r['per_step_s'])} ms", f"{r['ratio']:.2f}",
            *(fmt_ms(r["parts_s"][p]) for p in PARTS)]) + " |")
    import datetime
    import os
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    note = (f"Generated by `python benchmarks/bench_flexible.py` on "
            f"{datetime.datetime.now().astimezone().isoformat(timespec='seconds')}: "
            f"{cycles} cycles forced, 150 panels, 150 steps per cycle; medians of {repeats} "
            f"rounds, the cases alternating; 'vs rigid' is the ratio of medians of the same "
            f"rounds; the part columns are ms per step from one timed run each. "
            f"Load average after: {tuple(round(x, 2) for x in load) if load else 'n/a'}.")
    return note + "\n\n" + "\n".join(lines)


def write_docs(text, path=DOCS):
    doc = path.read_text()
    block = f"{START}\n{text}\n{END}"
    if START in doc and END in doc:
        doc = doc[:doc.index(START)] + block + doc[doc.index(END) + len(END):]
    else:
        marker = "## Flexible foils"
        at = doc.index(marker) + len(marker) if marker in doc else len(doc)
        doc = doc[:at] + "\n\n" + block + "\n" + doc[at:]
    path.write_text(doc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="rounds per median (>= 5)")
    ap.add_argument("--cycles", type=int, default=6, help="cycles per run")
    ap.add_argument("--no-docs", action="store_true", help="do not write docs/performance.md")
    ap.add_argument("--json", metavar="PATH", help="write the rows as JSON ('-': stdout)")
    args = ap.parse_args(argv)
    if args.repeats < 5:
        ap.error("--repeats must be >= 5 (medians of at least 5 runs)")
    rows = run(args.repeats, args.cycles)
    text = markdown(rows, args.repeats, args.cycles)
    print(text)
    if not args.no_docs:
        write_docs(text)
    if args.json:
        out = json.dumps(rows, indent=2)
        print(out) if args.json == "-" else Path(args.json).write_text(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
