"""Valid ``[beam]`` plates for the property test of ``flexfin modes``
(tests/unit/test_modes_beam.py): every EI profile (uniform, linear with
tip_ratio 1 among others, power, table), the section's own mass or a
uniform mass_ratio small to large, and hinge and panel counts in a range
the caller sets."""

from __future__ import annotations

import math

from hypothesis import strategies as st

BASE = {
    "fluid": {"density": 1000.0, "speed": 0.1},
    "foil": {"chord": 0.1, "section": "teardrop", "thickness": 0.1},
    "motion": {"frequency": 2.87, "pitch_amplitude_deg": 5.0, "pivot": 0.0},
    "solver": {"steps_per_cycle": 150},
}


def _profile(draw) -> dict:
    kind = draw(st.sampled_from(["uniform", "linear", "power", "table"]))
    if kind == "linear":
        return {"profile": kind, "tip_ratio": draw(st.sampled_from([1.0, 0.5, 0.1, 3.0]))}
    if kind == "power":
        return {"profile": kind, "exponent": draw(st.sampled_from([0.0, 1.0, 2.0, 3.5]))}
    if kind == "table":
        rows = draw(st.integers(2, 6))
        ratios = draw(st.lists(st.sampled_from([0.1, 0.3, 1.0, 2.0]), min_size=rows,
                               max_size=rows))
        xs = [i / (rows - 1) for i in range(rows)]
        return {"profile": kind, "table": [[x, r] for x, r in zip(xs, ratios)]}
    return {"profile": kind}


@st.composite
def beam_cases(draw, max_hinges: int = 8, panels=(60, 80)) -> dict:
    """A case dict with a valid [beam] (start 0: clamped at the driven LE)."""
    beam = {"start": 0.0, "hinges": draw(st.integers(1, max_hinges)),
            "spacing": draw(st.sampled_from(["uniform", "cosine"])),
            "S": draw(st.sampled_from([20.0, 150.0, 1000.0])), **_profile(draw)}
    mass = draw(st.sampled_from([None, 0.05, 0.5, 1.0, 10.0]))
    if mass is not None:
        beam["mass_ratio"] = mass
    if draw(st.booleans()):
        beam["damping"] = 1e-3
    case = {k: dict(v) for k, v in BASE.items()}
    case["foil"]["panels"] = draw(st.sampled_from(list(panels)))
    case["beam"] = beam
    return case


def finite(*values) -> bool:
    return all(isinstance(v, float) and math.isfinite(v) for v in values)
