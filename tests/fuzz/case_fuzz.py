"""Mutated case files and what ``flexfin run FILE --json -q`` must do with
them: exit 0, 2 or 3 only, never a traceback, a refusal
in one short line, no NaN printed and no |eta| > 1 without a warning.

Used by the hypothesis property (tests/unit/test_case_fuzz.py) and by the
long run (tests/fuzz/run_fuzz.py, >= 1000 inputs, counts per outcome).

A mutation changes one key of examples/baseline.toml, one_hinge.toml or
two_hinges.toml to an "interesting" value (zero, negative, 1e-300, 1e300,
2**63, huge ints, nan/inf, empty, huge or newline strings, wrong types,
nested arrays and tables), or replaces the whole file (empty, comments
only, deeply nested, oversized). Unless the mutated key is itself a
resolution key, the case is forced to a tiny resolution (60 panels, 20
steps per cycle, at most 2 cycles) so that an accepted run takes well
under a second.
"""

from __future__ import annotations

import json
import math
import random
import re
import signal
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"
EXAMPLES = ("baseline", "one_hinge", "two_hinges")

TINY = {"foil.panels": 60, "solver.steps_per_cycle": 20, "solver.max_cycles": 2,
        "solver.min_cycles": 1, "solver.structural_substeps": 10}
RESOLUTION_KEYS = frozenset(TINY)

# Every key of the schema (also those the examples leave out), a hinge's
# keys for each hinge of the example, whole tables, and keys that do not exist.
TABLE_KEYS = {
    "fluid": ("density", "speed"),
    "foil": ("chord", "section", "thickness", "panels", "density", "pi_k_form"),
    "motion": ("frequency", "pitch_amplitude_deg", "pivot", "heave_amplitude",
               "heave_phase_deg"),
    "solver": ("steps_per_cycle", "max_cycles", "min_cycles", "periodic_tolerance",
               "structural_substeps", "fsi_tolerance", "fsi_max_iterations", "coupling",
               "relaxation", "core_radius", "collocation_shift"),
}
HINGE_KEYS = ("position", "pi_k", "stiffness", "damping")
EXTRA_KEYS = ("fluid", "foil", "motion", "solver", "hinge", "hinge[0]", "foil.colour",
              "wings", "motion.frequency\nsecond line", "x" * 200)

HUGE_STRING = "y" * 1_000_000
NUMBERS: tuple[Any, ...] = (
    0, 0.0, -0.0, -1, -1.0, 1, 2, 7, 8, 100, 10**6, 10**9, 2**31, 2**63 - 1, 2**63, -2**63,
    10**30, 1e-300, -1e-300, 5e-324, 1e-12, 1e-6, 1e-3, 0.5, 0.999, 1.0, 10.0, 1e6, 1e12,
    1e300, -1e300, math.nan, math.inf, -math.inf, 0.3, 3.0, 59.9, 60.0, 360.0,
)
OTHERS: tuple[Any, ...] = (
    "", "0.1", "a\nb", HUGE_STRING, "teardrop", "naca0012", "naca2412", "iqn", True, False,
    [], [1.0], [[[[1]]]], {}, {"a": 1}, [{"position": 0.5}],
)
VALUES = NUMBERS + OTHERS
SCALES = (1e-300, 1e-12, 1e-6, 1e-3, 0.1, 10.0, 1e3, 1e6, 1e12, 1e300)

WHOLE_FILES = {
    "empty": "",
    "comments only": "# nothing here\n# at all\n",
    "blank lines": "\n\n   \n",
    "no motion": "[foil]\npanels = 40\n[solver]\nsteps_per_cycle = 20\nmax_cycles = 2\n"
                 "min_cycles = 1\n",
    "deep array": "a = " + "[" * 100_000 + "]" * 100_000 + "\n",
    "deep table": "a = " + "{b = " * 5_000 + "1" + "}" * 5_000 + "\n",
    "huge file": "# " + "z" * (2 * 1024 * 1024) + "\n[motion]\nfrequency = 2.87\n",
    "not toml": "\x00\x01\x02 binary",
    "top-level value": "frequency = 2.87\n",
}


@dataclass(frozen=True)
class Mutation:
    """One case input: ``key`` of ``example`` set to ``value`` (a scale
    factor when ``scale``), or a whole file's text (``whole``)."""

    example: str = "baseline"
    key: str = ""
    value: Any = None
    scale: bool = False
    whole: str = ""

    def label(self) -> str:
        if self.whole:
            return f"file: {self.whole}"
        what = f"x {self.value:g}" if self.scale else _short(self.value)
        return f"{self.example}: {_short(self.key)} = {what}"

    def text(self) -> str:
        """The case file's TOML text."""
        if self.whole:
            return WHOLE_FILES[self.whole]
        data = tomllib.loads((EXAMPLES_DIR / f"{self.example}.toml").read_text())
        if self.key not in RESOLUTION_KEYS:
            for key, value in TINY.items():
                _set(data, key, value)
        value = self.value
        if self.scale:
            current = _get(data, self.key)
            if not isinstance(current, (int, float)) or isinstance(current, bool):
                return tomli_w.dumps(data)
            value = current * self.value
        _set(data, self.key, value)
        return tomli_w.dumps(data)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


_PART = re.compile(r"([^.\[\]]+)(?:\[(\d+)\])?")


def _parts(key: str) -> list[Any]:
    """'hinge[0].pi_k' -> ['hinge', 0, 'pi_k']; a key with odd characters is one part."""
    if "\n" in key or len(key) > 100:
        return [key]
    out: list[Any] = []
    for piece in key.split("."):
        match = _PART.fullmatch(piece)
        if match is None:
            return [key]
        out.append(match.group(1))
        if match.group(2) is not None:
            out.append(int(match.group(2)))
    return out


def _get(data: dict, key: str) -> Any:
    node: Any = data
    for part in _parts(key):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def _set(data: dict, key: str, value: Any) -> None:
    parts = _parts(key)
    node: Any = data
    for part, after in zip(parts[:-1], parts[1:]):
        if isinstance(part, int):
            while len(node) <= part:
                node.append({})
            node = node[part]
            continue
        if not isinstance(node.get(part), (dict, list)):
            node[part] = [] if isinstance(after, int) else {}
        node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        while len(node) <= last:
            node.append({})
    node[last] = value


def keys_of(example: str) -> list[str]:
    """Every key path a mutation of ``example`` may change."""
    data = tomllib.loads((EXAMPLES_DIR / f"{example}.toml").read_text())
    keys = [f"{table}.{key}" for table, names in TABLE_KEYS.items() for key in names]
    for i in range(max(1, len(data.get("hinge", [])))):
        keys += [f"hinge[{i}].{key}" for key in HINGE_KEYS]
    return keys + list(EXTRA_KEYS)


def all_mutations() -> Iterator[Mutation]:
    """Every (example, key, value) mutation, every scaled numeric key and
    every whole file, in a fixed order."""
    for name in WHOLE_FILES:
        yield Mutation(whole=name)
    for example in EXAMPLES:
        for key in keys_of(example):
            for value in VALUES:
                yield Mutation(example, key, value)
            for factor in SCALES:
                yield Mutation(example, key, factor, scale=True)


def sample(n: int, seed: int = 13) -> list[Mutation]:
    """``n`` mutations drawn without replacement (every whole file first)."""
    everything = list(all_mutations())
    whole = [m for m in everything if m.whole]
    rest = [m for m in everything if not m.whole]
    random.Random(seed).shuffle(rest)
    return (whole + rest)[:n]


# --------------------------------------------------------------------------
# Running one input through the command line
# --------------------------------------------------------------------------

class RunTimeout(BaseException):
    """A run still going after the harness's limit (BaseException: click's
    runner must not swallow it)."""


@dataclass
class Outcome:
    """What ``flexfin run FILE --json -q`` did with one input."""

    exit_code: int | None
    stdout: str
    stderr: str
    traceback: str = ""
    timed_out: bool = False

    def json(self) -> dict[str, Any] | None:
        lines = self.stdout.strip().splitlines()
        if self.exit_code != 0 or not lines:
            return None
        return json.loads(lines[-1], parse_constant=lambda name: f"<{name}>")

    def problems(self) -> list[str]:
        """What this outcome does wrong (empty: nothing)."""
        out = []
        if self.timed_out:
            return ["timeout"]
        if self.traceback or "Traceback" in self.stdout + self.stderr:
            out.append("traceback")
        if self.exit_code not in (0, 2, 3):
            out.append(f"exit {self.exit_code}")
        lines = self.stderr.strip().splitlines()
        if self.exit_code == 2 and len(lines) != 1:
            out.append("multi-line refusal")
        if any(len(line) > 400 for line in lines):
            out.append("long message")
        if self.exit_code == 0:
            out += _json_problems(self.stdout)
        return out

    def kind(self) -> str:
        """'accepted', 'refused', 'stopped' or the first problem."""
        problems = self.problems()
        if problems:
            return problems[0]
        return {0: "accepted", 2: "refused", 3: "stopped"}[self.exit_code]


def _json_problems(stdout: str) -> list[str]:
    lines = stdout.strip().splitlines()
    if not lines:
        return ["no JSON"]
    last = lines[-1]
    if re.search(r"\b(NaN|Infinity)\b", last):
        return ["NaN printed"]
    try:
        data = json.loads(last)
    except ValueError:
        return ["invalid JSON"]
    warned = {str(w).split(":")[0] for w in data.get("warnings", [])}
    out = []
    for key in ("eta", "eta_actuator"):
        value = data.get(key)
        if isinstance(value, (int, float)) and abs(value) > 1 and key not in warned:
            out.append("|eta| > 1 unwarned")
    return out


def _alarm(signum, frame):
    raise RunTimeout()


def run_case_text(text: str, folder: Path, timeout_s: float = 0) -> Outcome:
    """Write ``text`` as a case file in ``folder`` and run it (in-process)."""
    path = folder / "case.toml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    return run_case_file(path, timeout_s)


def run_case_file(path: Path, timeout_s: float = 0) -> Outcome:
    """``flexfin run PATH --json -q`` in-process; a SIGALRM after
    ``timeout_s`` seconds (0: none) stops it as a timeout."""
    import traceback

    from typer.testing import CliRunner

    from flexfin.cli import app

    try:
        runner = CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps them apart anyway
        runner = CliRunner()
    previous = signal.signal(signal.SIGALRM, _alarm) if timeout_s else None
    if timeout_s:
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        result = runner.invoke(app, ["run", str(path), "--json", "-q"])
    except RunTimeout:
        return Outcome(None, "", "", timed_out=True)
    finally:
        if timeout_s:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    tb = ""
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        tb = "".join(traceback.format_exception(result.exception))
    return Outcome(result.exit_code, result.stdout, result.stderr, traceback=tb)
