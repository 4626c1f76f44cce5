"""Random sweep files and what planning them must do: refuse with one ``sweep
error`` line, or give a grid whose every point holds the values its labels
say (no axis silently overridden, no point missing, no two points the same
case). Nothing runs.

A sweep draws 1-3 axes (some zipped) over keys that overlap on purpose
(``hinge``, ``hinge[0]``, ``hinge[0].pi_k``, ``hinge[*].pi_k``,
``hinge[0].stiffness``, ``foil``, ``foil.panels``, ``foil.section``,
``foil.thickness``, ...), values that are valid, invalid or of the wrong
kind, optional labels and names, a ``[set]`` table with duplicated
spellings, and sometimes junk (unknown keys, an empty axis, huge sizes).
Used by the hypothesis property (tests/unit/test_sweep_fuzz.py) and by
``python tests/fuzz/run_sweep_fuzz.py`` (>= 100 sweeps, counts per outcome).
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass
from typing import Any

BASES = {
    "rigid": {"foil": {"panels": 40}},
    "one_hinge": {"foil": {"panels": 40}, "hinge": [{"position": 0.5, "pi_k": 0.3}]},
    "two_hinges": {"foil": {"panels": 40}, "hinge": [{"position": 0.2, "pi_k": 0.3},
                                                      {"position": 0.7, "pi_k": 0.3}]},
}

HINGE_LISTS = [[], [{"position": 0.4, "pi_k": 0.3}], [{"position": 0.8, "pi_k": 0.2}],
               [{"position": 0.2, "pi_k": 0.3}, {"position": 0.7, "pi_k": 0.3}]]

KEYS: dict[str, list[Any]] = {
    "motion.frequency": [1.0, 2.0, 2.87, 4.0, -1.0, "fast"],
    "motion.pitch_amplitude_deg": [1.0, 2.5, 5.0, 75.0],
    "motion.pivot": [0.0, 0.1, 0.2],
    "hinge[0].pi_k": [0.1, 0.2, 0.3, 0.5, -0.1],
    "hinge[1].pi_k": [0.2, 0.4, 0.6],
    "hinge[*].pi_k": [0.15, 0.35, 0.55],
    "hinge[0].stiffness": [1e-4, 3e-4, 1e-3],
    "hinge[0].position": [0.3, 0.5, 0.6, 1.5],
    "hinge[0].damping": [0.0, 1e-5],
    "hinge[0]": [{"position": 0.4, "pi_k": 0.3}, {"position": 0.6, "pi_k": 0.2}],
    "hinge": HINGE_LISTS,
    "foil.panels": [40, 60, 41],
    "foil.thickness": [0.05, 0.1, 0.12],
    "foil.section": ["teardrop", "naca0012", "naca0015", "naca2412"],
    "foil": [{"panels": 40}, {"panels": 60, "thickness": 0.05}],
    "solver.steps_per_cycle": [20, 40],
    "solver.coupling": ["iqn", "aitken", "magic"],
    "motion.frequncy": [1.0, 2.0],          # not a key
}


@dataclass(frozen=True)
class SweepInput:
    label: str
    spec: dict[str, Any]


def _values(rng: random.Random, key: str, n: int) -> list[Any]:
    pool = KEYS[key]
    return rng.sample(pool, min(n, len(pool)))


def _axis(rng: random.Random, used: int) -> dict[str, Any]:
    if rng.random() < 0.2:  # a zipped axis of two keys
        keys = rng.sample(sorted(KEYS), 2)
        n = rng.randint(1, 3)
        members = [{"key": k, "values": (KEYS[k] * 3)[:n]} for k in keys]
        return {"name": f"z{used}", "zip": members, "labels": [f"p{i}" for i in range(n)]}
    key = rng.choice(sorted(KEYS))
    values = _values(rng, key, rng.randint(1, 4))
    axis: dict[str, Any] = {"key": key, "values": values}
    if isinstance(values[0], (dict, list)) or rng.random() < 0.3:
        axis["labels"] = [f"v{i}" for i in range(len(values))]
    if rng.random() < 0.5:
        axis["name"] = f"a{used}"
    return axis


def _set_table(rng: random.Random) -> dict[str, Any]:
    table: dict[str, Any] = {}
    if rng.random() < 0.3:
        table["foil.panels"] = rng.choice([40, 41, 60])
    if rng.random() < 0.3:
        table["foil"] = {"panels": rng.choice([40, 60])}
    if rng.random() < 0.2:
        table["solver.steps_per_cycle"] = 20
    if rng.random() < 0.2:
        table["hinge[0].pi_k"] = 0.25
    return table


def sweep_inputs(seed: int, count: int):
    """``count`` random sweep specs (reproducible from ``seed``)."""
    rng = random.Random(seed)
    for i in range(count):
        base = rng.choice(sorted(BASES))
        spec: dict[str, Any] = {"base": BASES[base],
                                "axis": [_axis(rng, k) for k in range(rng.randint(1, 3))]}
        table = _set_table(rng)
        if table:
            spec["set"] = table
        if rng.random() < 0.05:
            spec["bogus"] = 1
        if rng.random() < 0.05:
            spec["axis"].append({"key": "motion.frequency", "range":
                                 {"start": 1.0, "stop": 2.0, "num": 10 ** rng.randint(3, 7)}})
        yield SweepInput(f"{i}:{base}", spec)


def _case_values(node: Any, parts: list[str]) -> list[Any]:
    """The values at a key path (a wildcard gives every hinge's)."""
    if not parts:
        return [node]
    part, rest = parts[0], parts[1:]
    if part == "*":
        return [v for item in node for v in _case_values(item, rest)]
    if part.isdigit():
        return _case_values(node[int(part)], rest)
    return _case_values(node.get(part, []) if part == "hinge" else node[part], rest)


def _holds(case, key: str, value: Any) -> bool:
    """Does the case hold ``value`` at ``key`` (tables: the keys they give)?"""
    parts = key.replace("[", ".").replace("]", "").split(".")
    return all(_holds_one(got, key, value) for got in _case_values(case.to_dict(), parts))


def _holds_one(got: Any, key: str, value: Any) -> bool:
    if key.endswith("foil.section") and isinstance(value, str):
        return got == value.strip().lower()
    if isinstance(value, dict):
        return all(_equal(got.get(k), v) for k, v in value.items())
    if isinstance(value, list):
        return len(got) == len(value) and all(
            all(_equal(g.get(k), v) for k, v in item.items()) for g, item in zip(got, value))
    return _equal(got, value)


def _equal(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, (int, float)) and a == float(b))


def _plan(plan_sweep, spec, max_cases):
    try:
        return plan_sweep(spec, max_cases=max_cases)
    except TypeError:  # flexfin before the grid limit (to measure the old code)
        if "range" in json.dumps(spec) and max_cases < 10 ** 7:
            big = [a for a in spec["axis"] if a.get("range", {}).get("num", 0) > max_cases]
            if big:
                raise TimeoutError("an unbounded grid") from None
        return plan_sweep(spec)


def judge(sweep: SweepInput, max_cases: int = 2000) -> str:
    """'refused', 'planned', or what went wrong ('traceback: ...',
    'multi-line refusal', 'wrong grid: ...', 'duplicate cases')."""
    from flexfin.sweep import SweepError, plan_sweep

    try:
        plan = _plan(plan_sweep, sweep.spec, max_cases)
    except SweepError as err:
        text = str(err)
        return "multi-line refusal" if "\n" in text or not text.startswith("sweep error") \
            else "refused"
    except Exception as err:  # noqa: BLE001  (that is what we look for)
        return f"traceback: {type(err).__name__}: {err}"
    # Two grid points may be one case only if they set the same values (a
    # labelled axis may repeat a value); else one point's values were lost.
    seen: dict[str, str] = {}
    for c in plan.cases:
        updates = json.dumps(c.updates, sort_keys=True, default=str)
        if seen.setdefault(c.id, updates) != updates:
            return "duplicate cases"
    for point in plan.cases:
        case = point.case()
        for axis, i in zip(plan.axes, point.index):
            for key, values in zip(axis.keys, axis.values):
                try:
                    held = _holds(case, key, values[i])
                except (KeyError, IndexError, TypeError, AttributeError):
                    held = False  # the case has no such value: another axis replaced it
                if not held:
                    return f"wrong grid: {key} = {values[i]!r} at {point.values}"
    return "planned"
