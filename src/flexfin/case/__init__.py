"""The case file: validated models, TOML in and out, Pi_k <-> stiffness.

A case is a TOML file with the tables ``[fluid]``, ``[foil]``, ``[motion]``,
``[[hinge]]`` (zero or more) and ``[solver]`` (docs/cases.md), all in SI
units. Every table and key is optional; what is left out takes the default
of the paper's rigid baseline (docs/theory.md Sec. 1).

Anything flexfin refuses raises :class:`flexfin.errors.CaseError` naming the
dotted key path (``"foil.chord"``, ``"hinge[1].position"``), the value and
what is allowed, e.g. ``case error: foil.chord = -0.1: must be > 0 (m)``.
pydantic's own ``ValidationError`` never reaches the user.
"""

from flexfin.case.beam import BeamConfig
from flexfin.case.flexibility import flexion_factor, pi_k_from_stiffness, stiffness_from_pi_k
from flexfin.case.model import Case, case_from_dict, load_case
from flexfin.case.tables import FluidConfig, FoilConfig, HingeConfig, MotionConfig, SolverConfig
from flexfin.case.updates import updates_overlap

__all__ = [
    "FluidConfig",
    "FoilConfig",
    "MotionConfig",
    "HingeConfig",
    "BeamConfig",
    "SolverConfig",
    "Case",
    "load_case",
    "case_from_dict",
    "stiffness_from_pi_k",
    "pi_k_from_stiffness",
    "flexion_factor",
    "updates_overlap",
]
