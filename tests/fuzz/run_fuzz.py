"""Run many mutated case files through ``flexfin run FILE --json -q`` and
print the count of each outcome (docs/validation.md,
"Robustness").

    .venv/bin/python tests/fuzz/run_fuzz.py            # 1200 inputs, 30 s limit each
    .venv/bin/python tests/fuzz/run_fuzz.py -n 200 --show 5

Outcomes: accepted (exit 0, clean JSON), refused (exit 2, one line),
stopped (exit 3, the solver's one-line error), and the problems:
traceback, multi-line refusal, long message, NaN printed, |eta| > 1
unwarned, timeout (still running after --timeout seconds). Special files
(/dev/null, /dev/zero, /dev/urandom, a FIFO, a directory) are run too.
The address space is limited (--memory-gib) so that an allocation that
would not fit fails here instead of swapping the machine.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from case_fuzz import Outcome, run_case_file, run_case_text, sample  # noqa: E402


def special_files(folder: Path) -> dict[str, Path]:
    """Case 'files' that are not regular files."""
    fifo = folder / "fifo.toml"
    if not fifo.exists():
        os.mkfifo(fifo)
    (folder / "a_directory.toml").mkdir(exist_ok=True)
    return {"/dev/null": Path("/dev/null"), "/dev/zero": Path("/dev/zero"),
            "/dev/urandom": Path("/dev/urandom"), "fifo": fifo,
            "directory": folder / "a_directory.toml"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=1200, help="mutated case files to run")
    parser.add_argument("--seed", type=int, default=13)
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds per input")
    parser.add_argument("--memory-gib", type=float, default=6.0)
    parser.add_argument("--show", type=int, default=3, help="examples shown per problem")
    args = parser.parse_args(argv)
    limit = int(args.memory_gib * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    counts: collections.Counter[str] = collections.Counter()
    examples: dict[str, list[str]] = collections.defaultdict(list)
    stopped: collections.Counter[str] = collections.Counter()
    slowest = (0.0, "")
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        inputs = [(f"file: {name}", path) for name, path in special_files(folder).items()]
        inputs += [(m.label(), m) for m in sample(args.n, args.seed)]
        for label, item in inputs:
            t0 = time.perf_counter()
            try:
                if isinstance(item, Path):
                    outcome = run_case_file(item, args.timeout)
                else:
                    outcome = run_case_text(item.text(), folder, args.timeout)
            except MemoryError:
                outcome = Outcome(None, "", "", traceback="MemoryError in the harness")
            took = time.perf_counter() - t0
            slowest = max(slowest, (took, label))
            kind = outcome.kind()
            counts[kind] += 1
            if kind == "stopped":
                # "simulation error at step n, t = ... s: QUANTITY: message"
                stopped[outcome.stderr.split(": ")[1] if ": " in outcome.stderr else "?"] += 1
            if kind not in ("accepted", "refused", "stopped"):
                detail = (outcome.traceback.strip().splitlines() or [outcome.stderr.strip()[:200]])
                examples[kind].append(f"{label}: {detail[-1][:200] if detail else ''}")
    total = sum(counts.values())
    print(f"{total} inputs in {time.perf_counter() - start:.0f} s; slowest {slowest[0]:.1f} s "
          f"({slowest[1]})")
    for kind, count in counts.most_common():
        print(f"  {kind:24s} {count}")
    for quantity, count in stopped.most_common():
        print(f"    stopped on {quantity:28s} {count}")
    for kind, cases in examples.items():
        print(f"{kind}:")
        for line in cases[:args.show]:
            print(f"    {line}")
    bad = total - counts["accepted"] - counts["refused"] - counts["stopped"]
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
