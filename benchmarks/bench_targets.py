"""The paper-resolution time targets, measured in one go and written into
docs/performance.md (between the ``perf_targets`` markers).

Usage::

    python benchmarks/bench_targets.py [--repeats N] [--skip-aitken] [--no-docs]
        [--json PATH] [--against SRC [--rounds N]]

Each paper-resolution case (700 panels, 800 steps per cycle, 8 cycles
forced: ``benchmarks/bench_paper.py rigid|one|two``, and ``one`` with the
paper's Aitken coupling) runs once in a fresh process with the default
numba threads (two on this machine), so its wall time is what a user
sees; ``flexfin run examples/baseline.toml`` (the whole process: imports,
numba's start-up and cache loading, the run, the table) runs ``--repeats``
times (default 7) after one warm-up, and its median is reported.  Every
row notes the load average before and after it; the table says the
machine, the commit and the time.  Timings on a shared machine mean
nothing: run this on an idle one (the load column shows whether it was).

``--against SRC`` (the ``src`` folder of another version, e.g. ``git
archive <commit> src | tar -x -C /tmp/old``) runs every paper case with
that version too, alternating the two (``--rounds`` pairs, default 1, this
checkout first in odd rounds and second in even ones), and adds the other
version's median wall and the ratio of the medians: on a machine whose
speed drifts by tens of percent within minutes, only runs made one after
the other compare.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "performance.md"
START, END = "<!-- perf_targets:start -->", "<!-- perf_targets:end -->"
PAPER_CASES = (  # (label, bench_paper arguments, target wall seconds)
    ("rigid", ["rigid"], 15.0),
    ("one hinge (0.8, Pi_k 0.3), IQN", ["one", "--coupling", "iqn"], 45.0),
    ("two hinges (0.2, 0.7, Pi_k 0.35), IQN", ["two", "--coupling", "iqn"], 60.0),
    ("one hinge (0.8, Pi_k 0.3), Aitken (the paper's)", ["one", "--coupling", "aitken"], 90.0),
)
BASELINE_TARGET = 2.0


def _load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def paper_run(args: list[str], src: str | None = None) -> dict:
    """One bench_paper.py run in a fresh process (with the package of the
    folder ``src`` where given, and that version's own bench_paper.py beside
    it when it has one: its modules may lie elsewhere); its JSON object."""
    env = dict(os.environ)
    script = ROOT / "benchmarks" / "bench_paper.py"
    if src is not None:
        env["PYTHONPATH"] = str(Path(src).resolve())
        theirs = Path(src).resolve().parent / "benchmarks" / "bench_paper.py"
        script = theirs if theirs.is_file() else script
    out = subprocess.run([sys.executable, str(script), *args],
                         capture_output=True, text=True, check=True, cwd=ROOT, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def paired_runs(args: list[str], against: str, rounds: int) -> dict:
    """This checkout's and ``against``'s runs of one case, alternated: the
    median run of this checkout (its JSON object) with ``walls_s``, and
    under ``against`` the other's walls, median and the ratio of medians."""
    mine, theirs = [], []
    for r in range(rounds):
        order = ((mine, None), (theirs, against)) if r % 2 == 0 else \
            ((theirs, against), (mine, None))
        for runs, src in order:
            runs.append(paper_run(args, src))
    mine.sort(key=lambda x: x["wall_s"])
    theirs.sort(key=lambda x: x["wall_s"])
    out = dict(mine[(len(mine) - 1) // 2])
    out["walls_s"] = [x["wall_s"] for x in mine]
    other = theirs[(len(theirs) - 1) // 2]
    out["against"] = {"src": against, "walls_s": [x["wall_s"] for x in theirs],
                      "wall_s": other["wall_s"], "ratio": out["wall_s"] / other["wall_s"],
                      "metrics": other["metrics"]}
    return out


def baseline_process(repeats: int) -> dict:
    """Wall seconds of ``flexfin run examples/baseline.toml`` as a whole
    process, after one warm-up: every repeat and the median."""
    exe = Path(sys.executable).with_name("flexfin")
    command = [str(exe), "run", str(ROOT / "examples" / "baseline.toml")]
    subprocess.run(command, capture_output=True, check=True, cwd=ROOT)
    walls = []
    load_before = _load()
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(command, capture_output=True, check=True, cwd=ROOT)
        walls.append(time.perf_counter() - t)
    return {"walls_s": walls, "median_s": statistics.median(walls), "load_before": load_before,
            "load_after": _load()}


def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                         cwd=ROOT)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, cwd=ROOT).stdout.strip()
    return out.stdout.strip() + (" + uncommitted changes" if dirty else "")


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def markdown(rows: list[tuple[str, dict, float]], base: dict | None, when: str) -> str:
    lines = [f"Measured {when} by `python benchmarks/bench_targets.py`, commit {_commit()}, "
             f"on {os.cpu_count()} cores ({_cpu_name()}), numba threads: default (one per "
             f"core); one run per case, each in a fresh process (load average 1/5/15 min "
             f"before and after each row).", "",
             "| case | wall | CPU | iterations / step | Ct / Cp / eta | target (wall) | "
             "wall / target | load before -> after |",
             "|---|---|---|---|---|---|---|---|"]
    paired = [(label, r) for label, r, _ in rows if "against" in r]
    for label, r, target in rows:
        m = r["metrics"]
        load = ("/".join(f"{x:.1f}" for x in r["load_before"]) + " -> "
                + "/".join(f"{x:.1f}" for x in r["load_after"]))
        lines.append(f"| {label} | {r['wall_s']:.1f} s | {r['cpu_s']:.1f} s | "
                     f"{r['iterations_per_step']:.2f} | {float(m['Ct']):.6g} / "
                     f"{float(m['Cp']):.6g} / {float(m['eta']):.6g} | {target:g} s | "
                     f"{r['wall_s'] / target:.2f} | {load} |")
    if base is not None:
        walls = ", ".join(f"{w:.2f}" for w in base["walls_s"])
        lines.append(f"| `flexfin run examples/baseline.toml`, whole process, median of "
                     f"{len(base['walls_s'])} ({walls}) | {base['median_s']:.2f} s | - | 1 | - | "
                     f"{BASELINE_TARGET:g} s | {base['median_s'] / BASELINE_TARGET:.2f} | "
                     f"{base['load_before']} -> {base['load_after']} |")
    if paired:
        lines += ["", f"Paired with `{paired[0][1]['against']['src']}` (`--against`), the two "
                  "versions alternating, medians of the walls (each run's wall in brackets):", "",
                  "| case | this checkout | against | ratio | largest relative change of Ct, Cp, eta |",
                  "|---|---|---|---|---|"]
        for label, r in paired:
            a = r["against"]
            change = max(abs(float(r["metrics"][k]) / float(a["metrics"][k]) - 1.0)
                         for k in ("Ct", "Cp", "eta"))
            lines.append(f"| {label} | {r['wall_s']:.1f} s ({_walls(r['walls_s'])}) | "
                         f"{a['wall_s']:.1f} s ({_walls(a['walls_s'])}) | {a['ratio']:.3f} | "
                         f"{change:.1e} |")
    return "\n".join(lines)


def _walls(walls: list[float]) -> str:
    return ", ".join(f"{w:.1f}" for w in walls)


def write_docs(text: str) -> None:
    doc = DOCS.read_text()
    if START not in doc or END not in doc:
        raise SystemExit(f"error: {DOCS} has no {START} ... {END} markers")
    head, rest = doc.split(START, 1)
    _, tail = rest.split(END, 1)
    DOCS.write_text(f"{head}{START}\n{text}\n{END}{tail}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7, help="baseline process runs (median)")
    ap.add_argument("--skip-aitken", action="store_true", help="leave out the Aitken run")
    ap.add_argument("--no-docs", action="store_true", help="do not write docs/performance.md")
    ap.add_argument("--json", metavar="PATH", help="also write the raw results to PATH")
    ap.add_argument("--against", metavar="SRC",
                    help="another version's src folder, its runs alternating with this one's")
    ap.add_argument("--rounds", type=int, default=1, help="pairs of runs per case (--against)")
    args = ap.parse_args(argv)
    when = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    rows = []
    for label, bench_args, target in PAPER_CASES:
        if args.skip_aitken and "aitken" in bench_args:
            continue
        result = (paired_runs(bench_args, args.against, args.rounds) if args.against
                  else paper_run(bench_args))
        rows.append((label, result, target))
        print(label, json.dumps(rows[-1][1]), file=sys.stderr, flush=True)
    base = baseline_process(args.repeats) if args.repeats > 0 else None
    text = markdown(rows, base, when)
    print(text)
    if args.json:
        Path(args.json).write_text(json.dumps({"cases": rows, "baseline": base}, indent=1))
    if not args.no_docs:
        write_docs(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
