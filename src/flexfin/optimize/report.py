"""The optimization's summary in words (what ``flexfin optimize`` prints):
the goal, the best design's variables with their units, its metrics one a
line, each constraint met or not, the confirmations, the evaluations
against the budget and where the files are. Read from summary.json's
content, so a finished folder can be reported again."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["summary_lines", "variable_unit"]

_MODEL = {"linear": "linear model", "nonlinear": "time-domain solver"}
_SHOWN = ("Ct", "eta_actuator", "Cp_actuator", "eta", "Cp", "A_star", "St")


def variable_unit(key: str) -> tuple[str, str]:
    """(unit, description) of a case key from the case's field table
    ("hinge[0].position" -> ("x/c", "hinge position lambda")); ("", "")
    where the key has none (a dimensionless number such as Pi_k)."""
    import re

    from flexfin.case.model import Case
    from flexfin.case.tomlmodel import field_at

    if re.fullmatch(r"beam\.table\[\d+\]", key):
        return "", "EI ratio of the table's control point"
    loc = [part for part in re.split(r"[.\[\]]+", key) if part and not part.isdigit()
           and part != "*"]
    _owner, info = field_at(Case, loc)
    if info is None:
        return "", ""
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    return str(extra.get("unit", "")), info.description or ""


def _metric_name(key: str) -> str:
    from flexfin.results.result import metric_variables

    name = metric_variables({key: 0.0})[key][2]["long_name"]
    return "" if name == key else name


def _goal_line(info: Mapping[str, Any]) -> str:
    goals = " and ".join(f"{'maximize' if s == 'max' else 'minimize'} {g}"
                         for g, s in zip(info["goal"], info["sense"]))
    if len(info["goal"]) == 2:
        goals = f"the Pareto front of {goals}"
    cons = info.get("constraints") or []
    subject = f" subject to {', '.join(cons)}" if cons else ""
    return f"optimization {info['name']}: {goals}{subject} ({info['model']} model)"


def _variable_lines(info: Mapping[str, Any], design: Mapping[str, Any]) -> list[str]:
    keys = {v["name"]: v for v in info.get("variables", [])}
    width = max((len(k) for k in design["variables"]), default=0)
    out = []
    for name, value in design["variables"].items():
        var = keys.get(name, {})
        unit, what = variable_unit(var.get("key", "")) if var else ("", "")
        unit_text = f" {unit}" if unit else " (dimensionless)"
        where = ", ".join(p for p in (var.get("key", ""), what) if p)
        if var:
            where = f"   ({where}; searched {var['min']:g} to {var['max']:g})"
        out.append(f"    {name:<{width}} = {value:.4g}{unit_text}{where}")
    return out


def _metric_lines(info: Mapping[str, Any], metrics: Mapping[str, Any]) -> list[str]:
    names = [k for k in dict.fromkeys(list(info["goal"]) + list(_SHOWN))
             if metrics.get(k) is not None]
    width = max((len(k) for k in names), default=0)
    return [f"    {k:<{width}} = {metrics[k]:.4g}   {_metric_name(k)}" for k in names]


def _constraint_lines(info: Mapping[str, Any], metrics: Mapping[str, Any]) -> list[str]:
    out = []
    for text in info.get("constraints") or []:
        metric, op, bound = text.split()
        value = metrics.get(metric)
        if value is None:
            out.append(f"    {text}: not evaluated ({metric} undefined)")
            continue
        met = value >= float(bound) if op == ">=" else value <= float(bound)
        out.append(f"    {text}: {'met' if met else 'NOT met'} ({metric} = {value:.4g})")
    return out


def _design_lines(info: Mapping[str, Any], design: Mapping[str, Any], title: str) -> list[str]:
    lines = [f"{title} ({_MODEL.get(design['model'], design['model'])}):", "  variables:"]
    lines += _variable_lines(info, design)
    lines += ["  metrics:"] + _metric_lines(info, design["metrics"])
    if info.get("constraints"):
        lines += ["  constraints:"] + _constraint_lines(info, design["metrics"])
    return lines


def _confirmation_lines(pairs: Sequence[Mapping[str, Any]]) -> list[str]:
    if not pairs:
        return []
    lines = [f"time-domain confirmations ({len(pairs)}): linear minus time-domain, "
             "relative to the time-domain value:"]
    for pair in pairs[:10]:
        where = ", ".join(f"{k} = {v:.3g}" for k, v in pair["variables"].items())
        diff = pair["relative_difference_linear_minus_nonlinear"]
        text = ", ".join(f"{k} {v:+.0%}" for k, v in diff.items() if v is not None)
        if pair.get("nonlinear_status") != "done":
            text = f"time-domain run {pair.get('nonlinear_status')}: " \
                   f"{pair.get('nonlinear_error', '')}"
        lines.append(f"    {where}: {text}")
    if len(pairs) > 10:
        lines.append(f"    ... {len(pairs) - 10} more in summary.json")
    return lines


def _count_lines(info: Mapping[str, Any], split: str | None) -> list[str]:
    counts = info["evaluations"]
    parts = []
    for model in ("linear", "nonlinear"):
        ran, reused = counts["run"].get(model, 0), counts["reused"].get(model, 0)
        if ran or reused:
            name = "time-domain" if model == "nonlinear" else "linear"
            parts.append(f"{name}: {ran} run, {reused} from the journal, "
                         f"{counts['seconds'].get(model, 0.0):.1f} s")
    lines = [f"evaluations: {counts['total']} designs asked of the budget {info['budget']} "
             f"(a design asked twice counts twice; {'; '.join(parts) or 'none run'}); "
             f"wall time {counts['wall_time_s']:.1f} s"]
    if split:
        lines.append(f"    split: {split}")
    return lines


def summary_lines(info: Mapping[str, Any], folder: str | Path,
                  split: str | None = None) -> list[str]:
    """The summary (summary.json's content ``info``) as lines of text;
    ``split``: the budget's split in words (BudgetPlan.describe)."""
    lines = [_goal_line(info)]
    best = info.get("best")
    if best:
        title = "the knee of the Pareto front" if info.get("front") else "best design"
        lines += _design_lines(info, best, title)
    elif info.get("closest"):
        lines += _design_lines(info, info["closest"], "no design met the constraints; closest")
    if info.get("front"):
        lines.append(f"Pareto front: {len(info['front'])} designs (front.json)")
    lines += _confirmation_lines(info.get("confirmations", []))
    lines += _count_lines(info, split)
    folder = Path(folder)
    lines.append(f"files: {folder}/ (best.toml: flexfin run {folder / 'best.toml'}; "
                 "summary.json, history.nc)")
    return lines
