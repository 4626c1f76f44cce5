"""The paper's whole study at its resolution as Markdown, and the writer
that puts it into the docs pages.

This module owns the report's wording: the tables and sentences of
docs/studies/paper.md's section "At the paper's resolution"
(:func:`render_results`) and of docs/performance.md's section "The paper's
whole study at its resolution" (:func:`render_cost`, from the lines of
:func:`cost_text`); the cases' coverage line (:func:`coverage_text`); and
the marker blocks in those pages (:func:`replace_region`,
:func:`write_docs`, which can also git-stage exactly those regions on top
of HEAD).  It reads the dict of :func:`flexfin.studies.report.build_report`
and imports no other flexfin module, so the numbers' module can hand it
its lines.

The docs pages are a checkout's: ``ROOT`` is the repository root above
``src/``.
"""

from __future__ import annotations

import math
import re
import subprocess
import textwrap
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
RESULTS_MD = ROOT / "docs" / "studies" / "paper.md"
PERFORMANCE_MD = ROOT / "docs" / "performance.md"

RESULTS_START = "<!-- paper_resolution_study:start -->"
RESULTS_END = "<!-- paper_resolution_study:end -->"
RESULTS_HEADING = "## At the paper's resolution (700 panels, 800 steps per cycle)"
CLAIMS_HEADING = "## The paper's claims"
CLAIMS_POINTER = ("(The same claims at the paper's resolution, 700 panels and 800 steps "
                  "per cycle: section \"At the paper's resolution\" above.)")
COST_START = "<!-- paper_study_cost:start -->"
COST_END = "<!-- paper_study_cost:end -->"
COST_HEADING = "### The paper's whole study at its resolution"


# -- Numbers as text -------------------------------------------------------

def _f(value, digits: int = 3) -> str:
    """A number to ``digits`` significant digits, '-' for none."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}"


def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:+.1f} %"


def _size(value) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def _pair(a, b, fmt: Callable[[Any], str] = _f) -> str:
    """``default / paper`` of one quantity."""
    return f"{fmt(a)} / {fmt(b)}"


def _peak(p: Mapping[str, Any] | None) -> str:
    """``Pi_k (value)`` of a peak."""
    return "-" if not p or p["grid"] is None else f"{p['grid']:.2f} ({p['value']:.3g})"


def _rel(a, b) -> float | None:
    return None if a is None or b is None or a == 0 else (b - a) / abs(a)


def _trend(values: Sequence[float | None], sign: int) -> str | None:
    """Whether a sequence (over lambda) rises (``sign`` +1) or falls (-1)
    throughout; None: a value missing."""
    if len(values) < 2 or any(v is None for v in values):
        return None
    return "yes" if np.all(sign * np.diff(values) > 0) else "no"


def coverage_text(cov: Mapping[str, Any] | None, name: str) -> str:
    """``name: 5 of 10 cases in (1 failed); not yet in: ...`` of
    :func:`flexfin.studies.report.coverage` (None: not started)."""
    if cov is None:
        return f"{name}: not started"
    return (f"{name}: {cov['done']} of {cov['of']} cases in"
            + (f" ({cov['failed']} failed)" if cov["failed"] else "")
            + (f"; not yet in: {'; '.join(cov['missing'])}" if cov["missing"] else ""))


def source_text(paths: Sequence[str]) -> str:
    """``read from `a` and `b```: where the default resolution's studies came from."""
    return "read from " + " and ".join(sorted({_short(p) for p in paths}))


def _short(path: str) -> str:
    """A path relative to the repository root where it is in it."""
    try:
        return "`" + str(Path(path).resolve().relative_to(ROOT)) + "`"
    except ValueError:
        return f"`{path}`"


def render_results(report: Mapping[str, Any]) -> str:
    """The body of docs/studies/paper.md's section (markdown)."""
    d1, p1 = report["default_one"], report["paper_one"]
    d2, p2 = report.get("default_two"), report.get("paper_two")
    lines = [RESULTS_HEADING, "",
             f"`python benchmarks/study_report.py` ({report['created']}, flexfin "
             f"{report['commit']}): the sweeps of `examples/paper_one_hinge_fine.toml` and "
             f"`paper_two_hinges_fine.toml` ({report['paper_resolution']}, the same refined "
             f"Pi_k grids) against the default "
             f"resolution of the sections above ({report['default_resolution']}; "
             f"{report['default_source']}). Each cell: **default / paper resolution**.",
             "", f"Cases: {report['coverage_one']}; {report['coverage_two']}.", ""]
    if report.get("partial"):
        lines += ["**Partial: the study was still running.** A lambda (or the two-hinge "
                  "curve) with a case not in shows no peak (the missing case may hold it), "
                  "a claim that needs every lambda reads \"-\", and the per-case changes "
                  "rest on the cases in at both resolutions; rerun the script when the study "
                  "completes.", ""]
    if p1 is not None:
        lines += _one_hinge_tables(d1, p1, report.get("changes_one_per_lambda") or {}) + [""]
    if p2 is not None and d2 is not None:
        lines += _two_hinge_table(d2, p2) + [""]
    lines += _claims_lines(report) + [""]
    lines += _changes_table(report) + [""]
    lines += _settling_table(report) + [""]
    lines += ["**How much the resolution changes each claim.**", "",
              *_prose(report)]
    return _wrap(lines)


def _wrap(lines: Sequence[str], width: int = 78) -> str:
    """Markdown lines with the prose wrapped (tables and headings as they are)."""
    out = []
    for line in lines:
        if not line or line.startswith(("|", "#", "<!--")):
            out.append(line)
        else:
            indent = "  " if line.startswith("* ") else ""
            # a number keeps its unit: no break before " %" or " s"
            kept = re.sub(r"(\d) (%|s\b|min\b|h\b)", "\\1\u00a0\\2", line)
            out.append(textwrap.fill(kept, width, subsequent_indent=indent,
                                     break_long_words=False,
                                     break_on_hyphens=False).replace("\u00a0", " "))
    return "\n".join(out)


def _one_hinge_tables(d: Mapping[str, Any], p: Mapping[str, Any],
                      changes: Mapping[str, Any]) -> list[str]:
    lines = ["One hinge, per lambda: A* peak on the grid (its value), the parabola's vertex, "
             "and the peak's height; unsettled = cases that reached `max_cycles` with "
             "`periodic` false (the default's count in brackets: among the cases in at the "
             "paper's resolution).", "",
             "| lambda | cases in | A* peak: Pi_k (A*) | parabola | height change | "
             "peak Ct: Pi_k (Ct) | Ct change | unsettled |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for lam, pr in p["per_lambda"].items():
        dr = d["per_lambda"].get(lam, {})
        da, pa = dr.get("A_star_peak", {}), pr["A_star_peak"]
        dc, pc = dr.get("Ct_peak", {}), pr["Ct_peak"]
        lines.append(
            f"| {lam} | {pr['cases']} / {pr['of']} | {_peak(da)} / {_peak(pa)} | "
            f"{_pair(da.get('parabolic'), pa['parabolic'])} | "
            f"{_pct(_rel(da.get('value'), pa['value']))} | {_peak(dc)} / {_peak(pc)} | "
            f"{_pct(_rel(dc.get('value'), pc['value']))} | "
            f"{_int(dr.get('unsettled'))}{_bracket(dr.get('unsettled_among'))}"
            f" / {_int(pr['unsettled'])} |")
    lines += ["", "Thrust and efficiency over the grid: Ct averaged over the twelve equally "
              "spaced Pi_k (0.05-1), eta at Pi_k = 0.05 and 1, whether eta rises with Pi_k "
              "throughout (on the cases in), A* at Pi_k = 1 and Ct at 0.05; the last two "
              "columns: the per-case change (paper - default) / |default| of this lambda's "
              "cases in, median size (largest).", "",
              "| lambda | Ct mean (12 Pi_k) | eta at 0.05 | eta at 1 | eta rises throughout | "
              "A* at 1 | Ct at 0.05 | Ct per case | eta per case |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for lam, pr in p["per_lambda"].items():
        dr = d["per_lambda"].get(lam, {})
        ch = changes.get(lam, {})
        lines.append(
            f"| {lam} | {_pair(dr.get('Ct_mean_equal_12'), pr['Ct_mean_equal_12'])} | "
            f"{_pair(dr.get('eta_first'), pr['eta_first'])} | "
            f"{_pair(dr.get('eta_last'), pr['eta_last'])} | "
            f"{_pair(dr.get('eta_monotonic'), pr['eta_monotonic'], _yes)} | "
            f"{_pair(dr.get('A_star_last'), pr['A_star_last'])} | "
            f"{_pair(dr.get('Ct_first'), pr['Ct_first'])} | {_change(ch.get('Ct'))} | "
            f"{_change(ch.get('eta'))} |")
    return lines


def _change(c: Mapping[str, Any] | None) -> str:
    """``median size (largest)`` of a relative_changes entry."""
    if not c or not c["cases"]:
        return "-"
    return f"{_size(c['median_abs'])} ({_pct(c['max_signed'])})"


def _median_max(stats: Mapping[str, float] | None, fmt: str) -> str:
    """``median, max`` of a statistic of :func:`flexfin.studies.report.run_facts`."""
    return "-" if not stats else f"{fmt.format(stats['median'])}, {fmt.format(stats['max'])}"


def _code(code: Mapping[str, int] | None) -> str:
    return "-" if not code else ", ".join(f"{k}: {n}" for k, n in code.items())


def _bracket(value) -> str:
    return "" if value is None else f" ({value})"


def _int(value) -> str:
    return "-" if value is None else str(int(value))


def _yes(value) -> str:
    return "-" if value is None else ("yes" if value else "no")


def _two_hinge_table(d: Mapping[str, Any], p: Mapping[str, Any]) -> list[str]:
    rows = [("cases in", f"{d['cases']} of {d['of']}", f"{p['cases']} of {p['of']}")]
    for name, key in (("A* peak", "A_star_peaks"), ("A* dip", "A_star_dips"),
                      ("Ct peak", "Ct_peaks")):
        for k in range(max(len(d[key]), len(p[key]))):
            dk = d[key][k] if k < len(d[key]) else None
            pk = p[key][k] if k < len(p[key]) else None
            rows.append((f"{name} {k + 1}: Pi_k (value); parabola",
                         _peak_text(dk), _peak_text(pk)))
    rows += [("eta at Pi_k 0.05 / 1", _pair(d["eta_first"], d["eta_last"]),
              _pair(p["eta_first"], p["eta_last"])),
             ("beats every one-hinge foil in Ct at Pi_k (of those > 0.3)",
              _beats(d), _beats(p)),
             ("unsettled", _int(d["unsettled"]), _int(p["unsettled"]))]
    lines = ["Two hinges (0.2, 0.7, equal Pi_k): the peaks of A* and Ct on either side of "
             "the A* dip.", "", "| quantity | default | paper resolution |",
             "| --- | --- | --- |"]
    return lines + [f"| {a} | {b} | {c} |" for a, b, c in rows]


def _beats(summary: Mapping[str, Any] | None) -> str:
    """Where two hinges beat every one-hinge foil ('-' until both are in)."""
    if not summary or summary["beats_every_one_hinge_at"] is None:
        return "-"
    return (", ".join(f"{float(k):.2f}" for k in summary["beats_every_one_hinge_at"])
            or "none") \
        + f" (of {len(summary['compared_with_one_hinge_at'])})"


def _peak_text(p: Mapping[str, Any] | None) -> str:
    if not p or p["grid"] is None:
        return "-"
    return f"{_peak(p)}; {_f(p['parabolic'])}"


def _per_lambda(summary: Mapping[str, Any] | None, key: str, sub: str | None = None) -> list:
    if summary is None:
        return []
    rows = summary["per_lambda"].values()
    return [(r[key] or {}).get(sub) if sub else r[key] for r in rows]


def _claims_table(report: Mapping[str, Any]) -> list[str]:
    """The paper's claims that the grid decides, at both resolutions."""
    d1, p1, d2, p2 = (report["default_one"], report["paper_one"], report.get("default_two"),
                      report.get("paper_two"))
    rows = []

    def row(claim, fn):
        rows.append((claim, fn(d1, d2), fn(p1, p2) if p1 is not None else None))

    row("A* peak Pi_k per lambda (parabola)", lambda o, t: _all_or_none(
        _per_lambda(o, "A_star_peak", "parabolic")))
    row("spread of the grid peaks over lambda",
        lambda o, t: None if o["resonance_spread"] is None else _f(o["resonance_spread"]))
    row("resonance falls with lambda (parabola)",
        lambda o, t: _trend(_per_lambda(o, "A_star_peak", "parabolic"), -1))
    row("A* peak height falls with lambda (damping grows)",
        lambda o, t: _trend(_per_lambda(o, "A_star_peak", "value"), -1))
    row("A* at Pi_k = 1 rises with lambda",
        lambda o, t: _trend(_per_lambda(o, "A_star_last"), +1))
    row("peak Ct falls with lambda", lambda o, t: _trend(_per_lambda(o, "Ct_peak", "value"), -1))
    row("Ct mean (12 Pi_k) falls with lambda",
        lambda o, t: _trend(_per_lambda(o, "Ct_mean_equal_12"), -1))
    row("Ct at Pi_k = 0.05 rises with lambda (the rigid-end exception)",
        lambda o, t: _trend(_per_lambda(o, "Ct_first"), +1))
    row("eta rises throughout for lambda = 0.6, 0.8",
        lambda o, t: _all_or_none([o["per_lambda"].get(k, {}).get("eta_monotonic")
                                   for k in ("0.6", "0.8")], _yes))
    row("best eta (paper's): value at lambda, Pi_k", lambda o, t: (
        None if not o.get("eta_max") else
        f"{_f(o['eta_max']['eta'])} at {o['eta_max']['lambda']:g}, {o['eta_max']['pi_k']:.2f}"
        + (f" ({_f(o['eta_max_over_rigid'])} x rigid)" if o.get("eta_max_over_rigid") else "")))
    row("two hinges: A* peaks at Pi_k (parabola)", lambda o, t: (
        None if t is None or not t["A_star_peaks"] else
        ", ".join(_f(pk["parabolic"] or pk["grid"]) for pk in t["A_star_peaks"])))
    row("two hinges beat every one-hinge foil in Ct at Pi_k > 0.3",
        lambda o, t: None if t is None or t["beats_every_one_hinge_at"] is None else _beats(t))
    return rows


def _all_or_none(values: Sequence[Any], fmt: Callable[[Any], str] = _f) -> str | None:
    """The values joined ('-' for one missing: a row not complete), None
    when all are missing."""
    if all(v is None for v in values):
        return None
    return ", ".join("-" if v is None else fmt(v) for v in values)


def _decided(cell: str | None) -> bool:
    """A claims cell with every value in."""
    return cell is not None and "-" not in cell.split(", ")


def _claims_lines(report: Mapping[str, Any]) -> list[str]:
    return ["The claims of \"The paper's claims\" below that the grid decides (\"-\": "
            "not all its cases in):", "", "| claim | default | paper resolution |",
            "| --- | --- | --- |",
            *[f"| {c} | {d or '-'} | {p or '-'} |" for c, d, p in _claims_table(report)]]


def _changes_table(report: Mapping[str, Any]) -> list[str]:
    lines = ["Per case, (paper - default) / |default| over the cases in at both resolutions "
             "(\"settled\": both runs periodic):", "",
             "| study | metric | cases | median size | median size, settled (cases) | "
             "median (signed) | largest | where |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for study, key in (("one hinge", "changes_one"), ("two hinges", "changes_two")):
        for metric, c in (report.get(key) or {}).items():
            if not c["cases"]:
                continue
            lines.append(f"| {study} | {metric} | {c['cases']} | {_size(c['median_abs'])} | "
                         f"{_size(c['median_abs_settled'])} ({c['settled_cases']}) | "
                         f"{_pct(c['median_signed'])} | {_pct(c['max_signed'])} | "
                         f"{c['where']} |")
    return lines


def _settling_table(report: Mapping[str, Any]) -> list[str]:
    lines = ["The runs: cases done / failed / not yet in, how many ran to `max_cycles` and "
             "how many of those stopped there unsettled (`periodic` false), cases with "
             "coupling fallback steps (IQN handing a step to Aitken; steps in all), cycles "
             "per case (median, max).", "",
             "| study | resolution | done / failed / not in | at max_cycles | unsettled | "
             "fallback cases (steps) | cycles median, max | code (commit: cases) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for label, key in (("one hinge", "one"), ("two hinges", "two"),
                       ("two hinges, Dask", "two_dask")):
        for res, facts in (("default", report["facts"].get(f"default_{key}")),
                           ("paper", report["facts"].get(f"paper_{key}"))):
            if facts is None:
                continue
            cyc = facts["cycles"]
            lines.append(
                f"| {label} | {res} | {facts['done']} / {len(facts['failed'])} / "
                f"{facts['missing']} | {_int(facts['at_max_cycles'])} "
                f"({'-' if facts['max_cycles'] is None else facts['max_cycles']}) | "
                f"{_int(facts['unsettled'])} | "
                f"{_int(facts['fallback_cases'])} ({_int(facts['fallback_steps'])}) | "
                f"{_median_max(cyc, '{:g}')} | {_code(facts['code'])} |")
    failed = [f"{k}: {f['where']}: {f['error']}" for k, v in report["facts"].items()
              if v is not None for f in v["failed"]]
    if failed:
        lines += ["", "Failed: " + "; ".join(failed)]
    return lines


def _prose(report: Mapping[str, Any]) -> list[str]:
    """Sentences from the numbers: per claim, how far its quantity moved."""
    return [*_one_hinge_prose(report), *_two_hinge_prose(report), *_per_case_prose(report),
            _trend_prose(report), *_settling_prose(report)]


def _moves(report: Mapping[str, Any], get: Callable[[Mapping[str, Any]], Any],
           relative: bool) -> str | None:
    """``lambda L: default -> paper (change)`` for every lambda with both."""
    d1, p1 = report["default_one"], report["paper_one"]
    parts = []
    for lam, pr in (p1 or {}).get("per_lambda", {}).items():
        a, b = get(d1["per_lambda"].get(lam, {})), get(pr)
        if a is None or b is None:
            continue
        change = _pct(_rel(a, b)) if relative else f"{b - a:+.3f}"
        parts.append(f"lambda {lam}: {_f(a)} -> {_f(b)} ({change})")
    return "; ".join(parts) or None


def _one_hinge_prose(report: Mapping[str, Any]) -> list[str]:
    def peak(name, sub):
        return lambda r: (r.get(name) or {}).get(sub)

    items = (("Resonance (A* peak, parabola's Pi_k)", peak("A_star_peak", "parabolic"), False),
             ("A* peak height", peak("A_star_peak", "value"), True),
             ("Peak Ct", peak("Ct_peak", "value"), True),
             ("Peak Ct's Pi_k (grid)", peak("Ct_peak", "grid"), False),
             ("Ct over the twelve equally spaced Pi_k", lambda r: r.get("Ct_mean_equal_12"),
              True),
             ("eta at Pi_k = 1", lambda r: r.get("eta_last"), True))
    out = []
    for name, get, relative in items:
        moves = _moves(report, get, relative)
        if moves:
            out.append(f"* {name}: {moves}.")
    return out


def _two_hinge_prose(report: Mapping[str, Any]) -> list[str]:
    d, p = report.get("default_two"), report.get("paper_two")
    if not d or not p or not p["A_star_peaks"]:
        return []
    pairs = [f"{_peak_text(a)} -> {_peak_text(b)}" for a, b in
             zip(d["A_star_peaks"] + d["A_star_dips"], p["A_star_peaks"] + p["A_star_dips"])]
    counts = (f"{len(d['A_star_peaks'])} -> {len(p['A_star_peaks'])} A* peaks, "
              f"{len(d['A_star_dips'])} -> {len(p['A_star_dips'])} dips")
    return [f"* Two hinges: {counts}; peaks then dips, Pi_k (A*); parabola: "
            + "; ".join(pairs) + "."]


def _per_case_prose(report: Mapping[str, Any]) -> list[str]:
    out = []
    for study, key in (("one hinge", "changes_one"), ("two hinges", "changes_two")):
        ch = report.get(key) or {}
        parts = [f"{m} {_size(c['median_abs'])} (largest {_pct(c['max_signed'])}, "
                 f"{c['where']})" for m, c in ch.items() if c["cases"]]
        if parts:
            out.append(f"* Per case, {study}, median size of the change: " + "; ".join(parts)
                       + ".")
    return out


def _trend_prose(report: Mapping[str, Any]) -> str:
    rows = _claims_table(report)
    decided = [(c, d, p) for c, d, p in rows if _decided(d) and _decided(p)]
    trends = [(c, d, p) for c, d, p in decided if set(d.split(", ")) <= {"yes", "no"}]
    differ = [f"{c} ({d} -> {p})" for c, d, p in trends if d != p]
    return (f"* Claim rows decided at both resolutions: {len(decided)} of {len(rows)}; of "
            f"their {len(trends)} yes/no trends "
            + (f"these read differently: {'; '.join(differ)}." if differ
               else ("every one reads the same." if trends else "none decided yet.")))


def _settling_prose(report: Mapping[str, Any]) -> list[str]:
    out = []
    for study, key in (("one hinge", "one"), ("two hinges", "two")):
        d, p = report["facts"].get(f"default_{key}"), report["facts"].get(f"paper_{key}")
        if not d or not p or d["unsettled"] is None or p["unsettled"] is None:
            continue
        out.append(f"* Unsettled at max_cycles, {study}: {d['unsettled']} of {d['done']} at "
                   f"the default resolution, {p['unsettled']} of {p['done']} at the paper's.")
    return out


def render_cost(report: Mapping[str, Any]) -> str:
    """The body of docs/performance.md's section on the study's cost (markdown)."""
    cost, one = report["cost"], "`flexfin sweep examples/paper_one_hinge_fine.toml -w 2`"
    dask = ("a local Dask cluster (scheduler + 2 single-thread workers on 127.0.0.1, "
            "`--scheduler tcp://127.0.0.1:8786`), one after the other on this 2-core machine. "
            f"Cases: {report['coverage_one']}; {report['coverage_two']}")
    if report.get("two_on") == "dask":
        how = (f"the sweeps {one} (90 cases, the local process pool), then "
               f"`paper_two_hinges_fine.toml` (18 cases) on {dask}.")
    else:
        how = (f"the sweeps {one} (90 cases) and `paper_two_hinges_fine.toml -w 2` (18 cases), "
               f"then the two-hinge file again on {dask}; {report['coverage_dask']}.")
    lines = [f"`python benchmarks/study_report.py` ({report['created']}, flexfin "
             f"{report['commit']}); {how}", "",
             "| sweep | cases in | cycles per case: median, max | wall per case: median, "
             "max | sum of case walls (one worker) | sweep wall (log) | speed-up (sum / "
             "wall) | load at start, end |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    lines += [*cost["rows"], "", *[f"* {s}" for s in cost["notes"]]]
    return _wrap(lines)


def cost_text(cost: Mapping[str, Any]) -> dict[str, list[str]]:
    """The cost table's rows and the notes under it, from
    :func:`flexfin.studies.report.cost_numbers`."""
    rows, notes = [], []
    for row in cost["rows"]:
        rows.append(_cost_row(row))
        if row["time_left_s"] is not None:
            low, high = row["time_left_s"]
            notes.append(f"{row['label']}: running; {row['facts']['missing']} cases not in; on "
                         f"2 workers about {low / 60:.0f}-{high / 60:.0f} min more (the cases "
                         f"in: wall per cycle times the default's cycles of each case left, to "
                         f"the median case time each). The cases in flight are not in the sum "
                         f"of case walls, so the speed-up so far reads low.")
    its = [f"{name}: {s['median']:.2f} ({s['min']:.2f}-{s['max']:.2f})"
           for name, s in cost["iterations_per_step"]]
    if its:
        notes.append("Coupling iterations per step, median over the cases (range): "
                     + "; ".join(its) + ".")
    notes += (["Dask against the pool on the same cases: not measured (the two-hinge grid ran "
               "on the Dask cluster only, the one-hinge grid on the pool; compare their "
               "speed-ups, sum of case walls / sweep wall, in the table)."]
              if cost["two_on_dask"] else [_dask_note(cost["dask"])])
    notes += [f"{r['study']}, paper resolution against the default on the same "
              f"{r['cases']} cases: wall per cycle {r['wall_per_cycle_ratio']:.0f}x "
              f"(median; the default sweep ran at load ~11 on 2 cores, so this "
              f"ratio is a lower bound), cycles run {r['cycles_difference']:+g} (median "
              f"difference; paper - default)." for r in cost["resolution"]]
    return {"rows": rows, "notes": notes}


def _cost_row(row: Mapping[str, Any]) -> str:
    """One sweep's row of the cost table."""
    f, entry, label = row["facts"], row["log"], row["label"]
    w, c = (f or {}).get("wall_s"), (f or {}).get("cycles")
    wall_text = "-" if entry is None else (
        f"{entry['wall_s']:.0f} s" + (" (running)" if entry.get("running") else "")
        + (f", rc {entry['rc']}" if entry.get("rc") else ""))
    loads = "-" if entry is None else f"{entry.get('load_start') or '-'}; " \
                                      f"{entry.get('load_end') or '-'}"
    return (f"| {label} | {'-' if f is None else str(f['done']) + ' of ' + str(f['of'])} | "
            f"{_median_max(c, '{:g}')} | {_median_max(w, '{:.0f} s')} | "
            f"{'-' if not w else '{:.0f} s ({:.2f} h)'.format(w['sum'], w['sum'] / 3600)} | "
            f"{wall_text} | {_f(row['speed_up'])}"
            f"{' (so far)' if entry and entry.get('running') else ''} | {loads} |")


def _dask_note(dask: Mapping[str, Any] | None) -> str:
    """Dask against the pool on the two-hinge cases run on both."""
    if dask is None:
        return "Dask against the pool: not measured yet (the Dask sweep has not run)."
    if not dask["cases"]:
        return "Dask against the pool: no case in both yet."
    r = dask["wall_ratio"]
    text = (f"Dask against the pool, the same {dask['cases']} two-hinge cases: case wall time "
            f"Dask / pool median {r['median']:.3f} (range {r['min']:.3f}-{r['max']:.3f}); "
            f"largest relative difference of Ct, Cp, eta, A* {dask['largest_difference']:.1e}")
    if dask["sweep_wall_ratio"] is not None:
        text += f"; sweep wall Dask / pool {dask['sweep_wall_ratio']:.3f}"
    return text + "."


# -- The docs pages' marked regions ----------------------------------------

def replace_region(text: str, start: str, end: str, body: str, anchor: str,
                   before: bool) -> str:
    """``text`` with the lines between ``start`` and ``end`` replaced by
    ``body``; without the markers, the marked block goes in at ``anchor``
    (before it, or in place of what follows it up to the next heading)."""
    block = f"{start}\n{body.strip()}\n{end}"
    if start in text:
        head, _, rest = text.partition(start)
        if end not in rest:
            raise SystemExit(f"error: {start} without {end}")
        return head + block + rest.partition(end)[2]
    if text.count(anchor) != 1:
        raise SystemExit(f"error: cannot place the section: {anchor!r} found "
                         f"{text.count(anchor)} times")
    head, _, rest = text.partition(anchor)
    if before:
        return f"{head}{block}\n\n{anchor}{rest}"
    nxt = re.search(r"^#{1,3} ", rest, flags=re.M)
    tail = rest[nxt.start():] if nxt else ""
    return f"{head}{anchor}\n\n{block}\n\n{tail}"


def with_claims_pointer(text: str) -> str:
    """The claims table's one-line pointer to the new section (once)."""
    if CLAIMS_POINTER in text or CLAIMS_HEADING + "\n\n" not in text:
        return text
    return text.replace(CLAIMS_HEADING + "\n\n", f"{CLAIMS_HEADING}\n\n{CLAIMS_POINTER}\n\n", 1)


def doc_edits(report: Mapping[str, Any]) -> dict[Path, Callable[[str], str]]:
    """Per docs file, the function that puts this report's regions in."""
    results = render_results(report)
    cost = render_cost(report)
    return {
        RESULTS_MD: lambda t: with_claims_pointer(replace_region(
            t, RESULTS_START, RESULTS_END, results, CLAIMS_HEADING, before=True)),
        PERFORMANCE_MD: lambda t: replace_region(t, COST_START, COST_END, cost, COST_HEADING,
                                                 before=False),
    }


def write_docs(report: Mapping[str, Any], stage: bool) -> None:
    """Apply the regions to the working tree (and, with ``stage``, to HEAD's
    version of each file, staged: only this report's regions)."""
    for path, edit in doc_edits(report).items():
        path.write_text(edit(path.read_text(encoding="utf-8")), encoding="utf-8")
        print(f"wrote {path.relative_to(ROOT)}")
        if stage:
            rel = str(path.relative_to(ROOT))
            head = _git("show", f"HEAD:{rel}")
            sha = _git("hash-object", "-w", "--stdin", input=edit(head)).strip()
            _git("update-index", "--add", "--cacheinfo", f"100644,{sha},{rel}")
            print(f"staged {rel} (HEAD + this report's regions)")


def _git(*args: str, input: str | None = None) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, input=input, capture_output=True,
                          text=True, check=True).stdout


def head_commit() -> str:
    """The checkout's short commit hash ('?' outside git)."""
    try:
        return _git("rev-parse", "--short", "HEAD").strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"

