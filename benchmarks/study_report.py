"""The paper's whole study at its resolution against the default resolution:
what the resolution changes in each claim, and what the study cost.

Usage::

    python benchmarks/study_report.py --one DIR --two DIR [--two-dask DIR | --two-on dask]
        [--log FILE] [--default-one DIR] [--default-two DIR] [--rigid FILE] [--json FILE]
        [--write-docs [--stage]]

``--one`` / ``--two``: the sweep folders of ``examples/paper_one_hinge_fine.toml``
and ``paper_two_hinges_fine.toml`` (700 panels, 800 steps per cycle);
``--two-dask``: the same two-hinge sweep run on a Dask cluster; ``--two-on
dask``: ``--two`` itself ran on the Dask cluster, with no pool run (its
wall is the log's ``two-hinge dask`` entry).  The default
resolution (150 x 150) is read from ``--default-one`` / ``--default-two``
(default: ``docs/figures/sweeps/one_hinge`` and ``two_hinges``, the folders
``flexfin figures`` left there) or, where a folder is missing, from
``docs/figures/figures_data.json`` (metrics only: no settling, cycles or
times).  ``--log``: the study's log (lines ``start <sweep> <UTC time> load
a b c commit X`` and ``end <sweep> rc=N wall=S s <UTC time> load a b c``,
as the study's driver script wrote them; docs/performance.md) for the sweeps' wall times.
``--rigid``: a rigid result file at the paper's resolution (for eta over the
rigid eta).

Works on a study still running: every number says how many cases it rests
on, and the cases not yet in are listed.  The peaks are those of
``flexfin figures`` (:func:`flexfin.studies.paper.resonance_peak`: the grid's
maximum and the vertex of the parabola through it and its neighbours; the
claims by :func:`flexfin.studies.paper.paper_claims`).  The numbers are
:mod:`flexfin.studies.report`'s (the folders read by
:mod:`flexfin.studies.report_data`), the Markdown and the docs writer
:mod:`flexfin.studies.report_format`'s; this script is their command
line.  ``--write-docs``
replaces the marked section of docs/studies/paper.md ("At the paper's
resolution") and the marked body of docs/performance.md's section "The
paper's whole study at its resolution";
``--stage`` also stages exactly those regions on top of HEAD's version of
each file (another engineer's uncommitted edits to it stay unstaged).
Reads result files' attributes only: light on the CPU.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flexfin.results.result import read_summary
from flexfin.studies.report import build_report
from flexfin.studies.report_data import load_sweeps, read_log
from flexfin.studies.report_format import head_commit, render_cost, render_results, write_docs
from flexfin.studies.runner import write_json

ROOT = Path(__file__).resolve().parents[1]
FIGURES_DATA = ROOT / "docs" / "figures" / "figures_data.json"
DEFAULT_ONE = ROOT / "docs" / "figures" / "sweeps" / "one_hinge"
DEFAULT_TWO = ROOT / "docs" / "figures" / "sweeps" / "two_hinges"


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """The command line: read the studies, print both sections, and write
    the JSON file and the docs pages where asked; returns the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one", required=True, help="one-hinge sweep folder (paper resolution)")
    parser.add_argument("--two", required=True, help="two-hinge sweep folder (paper resolution)")
    parser.add_argument("--two-dask", help="the two-hinge sweep run on Dask")
    parser.add_argument("--two-on", choices=("pool", "dask"), default="pool",
                        help="where the --two sweep ran: the local pool (default) or, without "
                             "a pool run, the Dask cluster (its wall from the log's "
                             "'two-hinge dask' entry)")
    parser.add_argument("--log", help="the study's log (sweep wall times)")
    parser.add_argument("--default-one", default=str(DEFAULT_ONE))
    parser.add_argument("--default-two", default=str(DEFAULT_TWO))
    parser.add_argument("--figures-data", default=str(FIGURES_DATA))
    parser.add_argument("--rigid", help="a rigid result file at the paper's resolution")
    parser.add_argument("--json", help="write every number of the report to this file")
    parser.add_argument("--write-docs", action="store_true")
    parser.add_argument("--stage", action="store_true", help="with --write-docs: git-stage "
                        "only the regions written, on top of HEAD")
    args = parser.parse_args(argv)
    rigid_eta = None
    if args.rigid:
        summary = read_summary(args.rigid)
        if summary is None:
            raise SystemExit(f"error: --rigid {args.rigid}: not a finished result file")
        rigid_eta = summary["eta"]
    now = dt.datetime.now(dt.timezone.utc)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    sweeps = load_sweeps(args.one, args.two, args.default_one, args.default_two,
                         args.figures_data, args.two_dask)
    report = build_report(sweeps, read_log(args.log, now), rigid_eta, head_commit(),
                          f"{now:%Y-%m-%d %H:%M} UTC, load {load}", args.two_on)
    print(render_results(report))
    print()
    print(render_cost(report))
    if args.json:
        write_json(Path(args.json), report)
    if args.write_docs:
        write_docs(report, args.stage)
    return report


if __name__ == "__main__":
    main()
