"""Plan >= 100 random sweep files and count the outcomes:
``python tests/fuzz/run_sweep_fuzz.py [--count N] [--seed S]``.
Wanted: only 'refused' and 'planned'; no traceback, no wrong grid."""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from sweep_fuzz import judge, sweep_inputs  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=300)
    parser.add_argument("--seed", type=int, default=13)
    args = parser.parse_args()
    counts: collections.Counter[str] = collections.Counter()
    start = time.perf_counter()
    for sweep in sweep_inputs(args.seed, args.count):
        outcome = judge(sweep)
        counts[outcome.split(":")[0]] += 1
        if outcome not in ("refused", "planned"):
            print(f"{sweep.label}: {outcome}")
    for outcome, n in sorted(counts.items()):
        print(f"{outcome}: {n}")
    print(f"{args.count} sweeps in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
