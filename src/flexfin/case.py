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

from __future__ import annotations

import math
import re
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import tomli_w
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from flexfin.errors import CaseError
from flexfin.tomlmodel import (BOUNDS, TYPE_NAMES, StrictModel, field_at, file_errors,
                               first_error, join_path, model_in, pydantic_message, unknown_key)

__all__ = [
    "FluidConfig",
    "FoilConfig",
    "MotionConfig",
    "HingeConfig",
    "SolverConfig",
    "Case",
    "load_case",
    "case_from_dict",
    "stiffness_from_pi_k",
    "pi_k_from_stiffness",
    "flexion_factor",
]

PiKForm = Literal["corrected", "printed"]

# pydantic error type of the refusals raised by our own validators; its ctx
# carries the key (relative to the model that raised it), value and reason.
_REFUSAL = "flexfin_refusal"
_NACA = re.compile(r"naca(\d)(\d)(\d\d)")


# --------------------------------------------------------------------------
# Field helpers
# --------------------------------------------------------------------------

def _fmt_bound(x: float) -> str:
    return f"{x:g}"


def _range_text(gt=None, ge=None, lt=None, le=None) -> str:
    """Allowed range as text: '> 0', 'in (0, 0.5]', '>= 1'."""
    low = gt if gt is not None else ge
    high = lt if lt is not None else le
    if low is not None and high is not None:
        left = "(" if gt is not None else "["
        right = ")" if lt is not None else "]"
        return f"in {left}{_fmt_bound(low)}, {_fmt_bound(high)}{right}"
    if low is not None:
        return (">" if gt is not None else ">=") + f" {_fmt_bound(low)}"
    if high is not None:
        return ("<" if lt is not None else "<=") + f" {_fmt_bound(high)}"
    return ""


def _field(default: Any = ..., *, unit: str = "", description: str = "",
           gt=None, ge=None, lt=None, le=None) -> Any:
    """A pydantic Field that also remembers its allowed range and unit.

    The range text and unit are kept in ``json_schema_extra`` so that error
    messages can say what is allowed, in the user's terms.
    """
    extra = {"allowed": _range_text(gt, ge, lt, le), "unit": unit}
    return Field(default, gt=gt, ge=ge, lt=lt, le=le,
                 description=description, json_schema_extra=extra)


def _refuse(field: str, value: Any, reason: str) -> PydanticCustomError:
    """An error for a check pydantic's constraints cannot express.

    ``field`` is a key path relative to the model that raises it ("" for
    a field validator, whose location pydantic already knows).
    """
    return PydanticCustomError(_REFUSAL, "{reason}",
                               {"field": field, "value": value, "reason": reason})


class _Config(StrictModel):
    """A table of a case: :class:`~flexfin.tomlmodel.StrictModel` (unknown
    keys refused, no silent type coercion, frozen: change a case with
    :meth:`Case.with_updates`, which validates the result) whose refusals
    are CaseErrors with the table's key path.
    """

    toml_key: ClassVar[str] = ""

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise _case_error(exc, type(self), prefix=self.toml_key) from None

    # Without this marker pydantic would call the __init__ above for every
    # nested table too, and a hinge's error would lose its "hinge[i]" path.
    # pydantic's own RootModel marks its __init__ the same way.
    __init__.__pydantic_base_init__ = True  # type: ignore[attr-defined]


# --------------------------------------------------------------------------
# The tables of a case
# --------------------------------------------------------------------------

class FluidConfig(_Config):
    """``[fluid]``: the incompressible, inviscid stream."""

    toml_key: ClassVar[str] = "fluid"
    density: float = _field(1000.0, gt=0, unit="kg/m^3", description="fluid density rho")
    speed: float = _field(0.1, gt=0, unit="m/s", description="free-stream speed U")


class FoilConfig(_Config):
    """``[foil]``: section, chord, discretization and structure density.

    ``section`` is ``"teardrop"`` (semicircular nose, straight taper to a
    sharp TE) or a symmetric NACA 4-digit ``"naca00XX"``; for a NACA
    section the thickness defaults to XX/100 and, if given, must agree.
    """

    toml_key: ClassVar[str] = "foil"
    chord: float = _field(0.1, gt=0, unit="m", description="chord c")
    section: str = Field("teardrop", description='"teardrop" or "naca00XX"')
    thickness: float = _field(0.1, gt=0, le=0.5, unit="t/c",
                              description="maximum thickness over chord")
    panels: int = _field(150, ge=20, le=4000,
                         description="body panels, upper and lower sides together")
    density: float = _field(1000.0, gt=0, unit="kg/m^3", description="structure density rho_s")
    pi_k_form: PiKForm = Field("corrected", description="flexion factor of Pi_k (docs/theory.md Sec. 6)")

    @model_validator(mode="before")
    @classmethod
    def _thickness_from_section(cls, data: Any) -> Any:
        """Normalize the section name; a NACA name gives the default t/c."""
        if not isinstance(data, Mapping) or not isinstance(data.get("section"), str):
            return data
        data = dict(data)
        data["section"] = data["section"].strip().lower().replace(" ", "")
        match = _NACA.fullmatch(data["section"])
        if match and "thickness" not in data:
            data["thickness"] = int(match.group(3)) / 100.0
        return data

    @field_validator("section")
    @classmethod
    def _known_section(cls, section: str) -> str:
        if section == "teardrop":
            return section
        match = _NACA.fullmatch(section)
        if match is None:
            raise _refuse("", section, 'must be "teardrop" or "naca00XX" (e.g. "naca0012")')
        if match.group(1) != "0" or match.group(2) != "0":
            raise _refuse("", section, 'only symmetric NACA sections "naca00XX" are offered')
        return section

    @field_validator("panels")
    @classmethod
    def _even_panels(cls, panels: int) -> int:
        # The layout puts panels/2 on each side, TE to LE and back.
        if panels % 2:
            raise _refuse("", panels, "must be even (half on each side), in [20, 4000]")
        return panels

    @model_validator(mode="after")
    def _thickness_matches_section(self) -> FoilConfig:
        match = _NACA.fullmatch(self.section)
        if match:
            expected = int(match.group(3)) / 100.0
            if not math.isclose(self.thickness, expected, rel_tol=0, abs_tol=1e-9):
                raise _refuse("thickness", self.thickness,
                              f'must be {expected:g} for section "{self.section}" '
                              "(or leave thickness out)")
        return self


class MotionConfig(_Config):
    """``[motion]``: prescribed pitch and heave of the driven element.

    theta(t) = theta_0 sin(2 pi f t) about the pivot;
    h(t) = h_0 sin(2 pi f t + phi). At least one amplitude must be > 0.
    """

    toml_key: ClassVar[str] = "motion"
    frequency: float = _field(2.87, gt=0, unit="Hz", description="flapping frequency f")
    pitch_amplitude_deg: float = _field(5.0, ge=0, lt=60, unit="deg",
                                        description="pitch amplitude theta_0")
    pivot: float = _field(0.0, ge=0, le=1, unit="x/c", description="pitch axis")
    heave_amplitude: float = _field(0.0, ge=0, unit="m", description="heave amplitude h_0")
    heave_phase_deg: float = _field(90.0, ge=-360, le=360, unit="deg",
                                    description="phase phi by which heave leads pitch")

    @model_validator(mode="after")
    def _something_moves(self) -> MotionConfig:
        if self.pitch_amplitude_deg == 0 and self.heave_amplitude == 0:
            raise _refuse("pitch_amplitude_deg", self.pitch_amplitude_deg,
                          "pitch and heave amplitudes are both 0: nothing drives the foil; "
                          "make pitch_amplitude_deg or heave_amplitude > 0")
        return self


class HingeConfig(_Config):
    """One ``[[hinge]]``: a torsional spring and damper at x/c = position.

    Give the spring either as ``pi_k`` (effective flexibility, docs/theory.md Sec. 6)
    or as ``stiffness`` (N m/rad per unit span), not both.
    """

    toml_key: ClassVar[str] = "hinge"
    position: float = _field(..., ge=0, lt=1, unit="x/c", description="hinge position lambda")
    pi_k: float | None = _field(None, gt=0, description="effective flexibility Pi_k")
    stiffness: float | None = _field(None, gt=0, unit="N m/rad per unit span",
                                     description="spring stiffness k")
    damping: float = _field(0.0, ge=0, unit="N m s/rad per unit span",
                            description="damper coefficient")

    @model_validator(mode="after")
    def _one_spring(self) -> HingeConfig:
        if self.pi_k is not None and self.stiffness is not None:
            raise _refuse("stiffness", self.stiffness, "give either pi_k or stiffness, not both")
        if self.pi_k is None and self.stiffness is None:
            raise _refuse("pi_k", CaseError.MISSING,
                          "give pi_k (> 0) or stiffness (> 0, N m/rad per unit span)")
        return self


class SolverConfig(_Config):
    """``[solver]``: discretization, periodicity and coupling settings."""

    toml_key: ClassVar[str] = "solver"
    steps_per_cycle: int = _field(150, ge=8, description="fluid time steps per cycle")
    max_cycles: int = _field(10, ge=1, description="cycle limit")
    min_cycles: int = _field(3, ge=1, description="cycles run before periodicity is tested")
    periodic_tolerance: float = _field(0.005, gt=0, unit="relative change of Ct and Cp",
                                       description="periodicity test between cycles")
    structural_substeps: int = _field(100, ge=1, description="structure sub-steps N_s per fluid step")
    fsi_tolerance: float = _field(1e-8, gt=0, unit="rad", description="coupling residual tolerance")
    fsi_max_iterations: int = _field(200, ge=1, description="coupling iterations per step")
    coupling: Literal["aitken", "fixed_point", "iqn"] = Field("aitken", description="coupling scheme")
    relaxation: float = _field(1e-2, gt=0, le=1, description="initial relaxation omega_0")
    core_radius: float = _field(0.05, gt=0, lt=1, unit="/chord",
                                description="Rankine core radius of wake vortices")
    collocation_shift: float = _field(0.01, ge=0, lt=0.5, unit="of local thickness",
                                      description="inward shift of collocation points")

    @model_validator(mode="after")
    def _cycle_limits(self) -> SolverConfig:
        if self.min_cycles > self.max_cycles:
            raise _refuse("min_cycles", self.min_cycles,
                          f"must be <= max_cycles = {self.max_cycles}")
        return self


# --------------------------------------------------------------------------
# Pi_k <-> stiffness (docs/theory.md Sec. 6)
# --------------------------------------------------------------------------

def flexion_factor(position, form: str = "corrected"):
    """Factor of Pi_k for a hinge at x/c = position (dimensionless).

    ``"corrected"``: (1 - lambda)^2, what the text and the derivation of the
    paper give; ``"printed"``: (1 - lambda^2), the paper's printed Eq. (1).
    """
    lam = np.asarray(position, dtype=float)
    if np.any(lam < 0) or np.any(lam >= 1):
        raise ValueError(f"hinge position must be in [0, 1) (x/c), got {position!r}")
    if form == "corrected":
        factor = (1.0 - lam) ** 2
    elif form == "printed":
        factor = 1.0 - lam**2
    else:
        raise ValueError(f'form must be "corrected" or "printed", got {form!r}')
    return _scalar_or_array(factor)


def _moment_scale(density: float, chord: float, frequency: float, span: float) -> float:
    """rho b c^4 f^2 (N m): the fluid's inertial moment scale per radian."""
    for name, value in (("density", density), ("chord", chord),
                        ("frequency", frequency), ("span", span)):
        if not value > 0:
            raise ValueError(f"{name} must be > 0, got {value!r}")
    return density * span * chord**4 * frequency**2


def _scalar_or_array(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def stiffness_from_pi_k(pi_k, position, *, density: float, chord: float,
                        frequency: float, span: float = 1.0, form: str = "corrected"):
    """Spring stiffness k (N m/rad, for span b in m) giving Pi_k at lambda.

    Inverts Pi_k = F(lambda) sqrt(rho b c^4 f^2 / k), with F from
    :func:`flexion_factor`: k = (F / Pi_k)^2 rho b c^4 f^2. ``density`` is
    the fluid's (kg/m^3), ``chord`` in m, ``frequency`` in Hz. Accepts
    scalars or arrays for ``pi_k`` and ``position``.
    """
    pi_k = np.asarray(pi_k, dtype=float)
    if np.any(~(pi_k > 0)):
        raise ValueError(f"pi_k must be > 0, got {pi_k!r}")
    factor = flexion_factor(position, form)
    scale = _moment_scale(density, chord, frequency, span)
    return _scalar_or_array((factor / pi_k) ** 2 * scale)


def pi_k_from_stiffness(stiffness, position, *, density: float, chord: float,
                        frequency: float, span: float = 1.0, form: str = "corrected"):
    """Effective flexibility Pi_k of a spring of stiffness k (N m/rad) at lambda.

    Pi_k = F(lambda) sqrt(rho b c^4 f^2 / k) (Eq. 1 corrected, docs/theory.md Sec. 6),
    same units as :func:`stiffness_from_pi_k`.
    """
    stiffness = np.asarray(stiffness, dtype=float)
    if np.any(~(stiffness > 0)):
        raise ValueError(f"stiffness must be > 0, got {stiffness!r}")
    factor = flexion_factor(position, form)
    scale = _moment_scale(density, chord, frequency, span)
    return _scalar_or_array(factor * np.sqrt(scale / stiffness))


# --------------------------------------------------------------------------
# The case
# --------------------------------------------------------------------------

class Case(_Config):
    """A whole case. ``hinge`` keeps the file's order; ``hinges`` is sorted.

    Hinge positions must be distinct and at least two panel lengths
    (about 4/panels in x/c) apart, from each other, from the trailing edge
    and (unless the hinge is at the leading edge itself) from the leading
    edge, so that every element carries panels.
    """

    fluid: FluidConfig = Field(default_factory=FluidConfig)
    foil: FoilConfig = Field(default_factory=FoilConfig)
    motion: MotionConfig = Field(default_factory=MotionConfig)
    hinge: list[HingeConfig] = Field(default_factory=list)
    solver: SolverConfig = Field(default_factory=SolverConfig)

    @model_validator(mode="after")
    def _hinges_fit_the_panels(self) -> Case:
        gap = self.min_hinge_gap
        order = sorted(range(len(self.hinge)), key=lambda i: self.hinge[i].position)
        previous = None
        for i in order:
            pos = self.hinge[i].position
            key = f"hinge[{i}].position"
            if previous is None and 0 < pos < gap:
                raise _refuse(key, pos, f"must be 0 (a spring at the leading edge) or at least "
                              f"2 panel lengths ({gap:.4g} x/c with {self.foil.panels} panels) "
                              "behind the leading edge")
            if previous is not None and pos - self.hinge[previous].position < gap:
                other = self.hinge[previous].position
                what = "duplicates" if pos == other else \
                    f"must be at least 2 panel lengths ({gap:.4g} x/c with " \
                    f"{self.foil.panels} panels) from"
                raise _refuse(key, pos, f"{what} hinge[{previous}].position = {other:g}")
            previous = i
        if previous is not None and 1.0 - self.hinge[previous].position < gap:
            pos = self.hinge[previous].position
            raise _refuse(f"hinge[{previous}].position", pos,
                          f"must be at least 2 panel lengths ({gap:.4g} x/c with "
                          f"{self.foil.panels} panels) ahead of the trailing edge")
        if order and self.motion.pivot > self.hinge[order[0]].position:
            # The pivot must lie on the driven element: a pitch axis on a
            # passive element is not a prescribed motion of the chain.
            first = self.hinge[order[0]].position
            raise _refuse("motion.pivot", self.motion.pivot,
                          f"must lie on the driven element, in [0, {first:g}] "
                          f"(the first hinge, hinge[{order[0]}].position = {first:g})")
        return self

    # -- derived quantities ------------------------------------------------

    @property
    def hinges(self) -> list[HingeConfig]:
        """The hinges sorted by position, LE to TE (a new list)."""
        return sorted(self.hinge, key=lambda h: h.position)

    @property
    def min_hinge_gap(self) -> float:
        """Two panel lengths in x/c, about 2 / (panels / 2)."""
        return 4.0 / self.foil.panels

    @property
    def period(self) -> float:
        """Flapping period 1/f (s)."""
        return 1.0 / self.motion.frequency

    @property
    def dt(self) -> float:
        """Fluid time step 1 / (f steps_per_cycle) (s)."""
        return 1.0 / (self.motion.frequency * self.solver.steps_per_cycle)

    @property
    def reduced_frequency(self) -> float:
        """The paper's reduced frequency k = f c / U (not Theodorsen's pi f c / U)."""
        return self.motion.frequency * self.foil.chord / self.fluid.speed

    def _pi_k_args(self) -> dict[str, Any]:
        return {"density": self.fluid.density, "chord": self.foil.chord,
                "frequency": self.motion.frequency, "form": self.foil.pi_k_form}

    def hinge_stiffnesses(self) -> list[float]:
        """Spring stiffness of each hinge of :attr:`hinges` (N m/rad per unit span)."""
        return [h.stiffness if h.stiffness is not None
                else stiffness_from_pi_k(h.pi_k, h.position, **self._pi_k_args())
                for h in self.hinges]

    def hinge_pi_k(self) -> list[float]:
        """Effective flexibility Pi_k of each hinge of :attr:`hinges` (-)."""
        return [h.pi_k if h.pi_k is not None
                else pi_k_from_stiffness(h.stiffness, h.position, **self._pi_k_args())
                for h in self.hinges]

    # -- conversions -------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict, as in a case file (unset optional keys left out)."""
        data = self.model_dump(mode="python", exclude_none=True)
        if not data["hinge"]:
            del data["hinge"]
        return data

    def to_toml(self) -> str:
        """The case as TOML text; ``load_case`` of it gives an equal case.

        Hinges are written as ``[[hinge]]`` tables (tomli_w alone would
        inline short ones), in the order of the ``hinge`` list.
        """
        parts = ["# flexfin case file (SI units)\n"]
        for name, table in self.to_dict().items():
            tables = table if name == "hinge" else [table]
            header = f"[[{name}]]" if name == "hinge" else f"[{name}]"
            parts += [f"\n{header}\n{tomli_w.dumps(t)}" for t in tables]
        return "".join(parts)

    def with_updates(self, updates: Mapping[str, Any]) -> Case:
        """A new, validated case with some keys changed.

        Keys are dotted paths as in error messages: ``"motion.frequency"``,
        ``"hinge[0].pi_k"``; ``"hinge[*].pi_k"`` sets every hinge, ``"hinge"``
        replaces the whole list. Setting a hinge's ``pi_k`` drops its
        ``stiffness`` and vice versa; setting ``foil.section`` to a NACA
        name without ``foil.thickness`` takes the section's thickness. A
        value of None removes an optional key. Unknown paths raise CaseError.
        """
        data = self.to_dict()
        _apply_updates(data, dict(updates))
        return case_from_dict(data)


# --------------------------------------------------------------------------
# Updates by key path
# --------------------------------------------------------------------------

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\d+|\*)\])*)")
_PAIRED_KEYS = {"pi_k": "stiffness", "stiffness": "pi_k"}


def _parse_path(key: str, value: Any) -> list[str | int]:
    """'hinge[0].pi_k' -> ['hinge', 0, 'pi_k'] ('*' kept as a string)."""
    parts: list[str | int] = []
    for segment in key.split("."):
        match = _SEGMENT.fullmatch(segment)
        if match is None:
            raise CaseError(key, value, "not a key path (use e.g. motion.frequency or hinge[0].pi_k)")
        parts.append(match.group(1))
        for index in re.findall(r"\[(\d+|\*)\]", match.group(2)):
            parts.append("*" if index == "*" else int(index))
    return parts


def _check_path(key: str, parts: list[str | int], value: Any) -> None:
    """Refuse a path that names no key of the case schema."""
    model: type[BaseModel] | None = Case
    listed = False
    for part in parts:
        is_index = isinstance(part, int) or part == "*"
        if listed and not is_index:
            raise CaseError(key, value, "hinge needs an index: hinge[i] or hinge[*]")
        if is_index and not listed:
            raise CaseError(key, value, "an index [i] only follows hinge")
        if is_index:
            listed = False
            continue
        if model is None:
            raise CaseError(key, value, f"unknown key {part!r}: what precedes it is a value, "
                            "not a table")
        if part not in model.model_fields:
            allowed = ", ".join(model.model_fields)
            raise CaseError(key, value, f"unknown key {part!r} (allowed: {allowed})")
        model, listed = model_in(model.model_fields[part].annotation)


def _apply_update(data: dict[str, Any], key: str, value: Any) -> None:
    """Set one dotted path in the plain case dict, in place."""
    parts = _parse_path(key, value)
    _check_path(key, parts, value)
    for node, leaf in _targets(data, parts, key, value):
        if value is None:
            node.pop(leaf, None)
            continue
        node[leaf] = value
        if parts[0] == "hinge" and leaf in _PAIRED_KEYS:
            # A hinge takes pi_k or stiffness: the new one replaces the old.
            node.pop(_PAIRED_KEYS[leaf], None)
    if parts == ["foil", "section"] and isinstance(value, str) and _NACA.fullmatch(
            value.strip().lower().replace(" ", "")):
        # A new NACA section brings its own thickness unless one is set too;
        # _apply_updates puts an explicit foil.thickness back afterwards.
        data["foil"].pop("thickness", None)


def _targets(data: dict[str, Any], parts: list[str | int], key: str, value: Any):
    """The (container, leaf key) pairs a parsed, checked path points to."""
    if len(parts) == 1:
        return [(data, parts[0])]
    head, index = parts[0], parts[1]
    if isinstance(index, str) and index != "*":
        return [(data.setdefault(head, {}), index)]
    items = data.get(head, [])
    if index == "*":
        if not items:
            raise CaseError(key, value, "the case has no hinges")
        selected = range(len(items))
    elif index >= len(items):
        raise CaseError(key, value, f"no such hinge: the case has {len(items)}")
    else:
        selected = [index]
    if len(parts) == 2:
        if value is None:
            raise CaseError(key, value, "change the number of hinges with the key 'hinge'")
        return [(items, i) for i in selected]
    return [(items[i], parts[2]) for i in selected]


def _normalized_path(key: str) -> list[str | int]:
    """A key path as compared for overlaps: a hinge's ``pi_k`` and
    ``stiffness`` are one quantity (setting one drops the other)."""
    parts = _parse_path(key, None)
    if len(parts) == 3 and parts[0] == "hinge" and parts[2] in _PAIRED_KEYS:
        parts[2] = "pi_k|stiffness"
    return parts


def _sets_naca(values: Any) -> bool:
    values = values if isinstance(values, (list, tuple)) else [values]
    return any(isinstance(v, str) and _NACA.fullmatch(v.strip().lower().replace(" ", ""))
               for v in values)


def updates_overlap(key: str, other: str, values: Any = None, other_values: Any = None) -> bool:
    """Do two update keys reach a common value of the case, so that the one
    applied last would silently win?

    True for the same key; a table or list and a key inside it (``hinge``
    or ``hinge[0]`` and ``hinge[0].pi_k``); a wildcard and an index
    (``hinge[*].pi_k`` and ``hinge[1].pi_k``); a hinge's ``pi_k`` and its
    ``stiffness`` (setting one drops the other); ``foil.section`` set to a
    NACA name (``values``, which brings its own thickness) and
    ``foil.thickness``. Keys that are not paths raise CaseError.
    """
    a, b = _normalized_path(key), _normalized_path(other)
    if {tuple(a), tuple(b)} == {("foil", "section"), ("foil", "thickness")}:
        return _sets_naca(values if a == ["foil", "section"] else other_values)
    return all(_same_slot(x, y) for x, y in zip(a, b))


def _same_slot(x: str | int, y: str | int) -> bool:
    """One step of two key paths names the same slot ('*' meets any index)."""
    return x == y or (x == "*" and isinstance(y, int)) or (y == "*" and isinstance(x, int))


def _apply_updates(data: dict[str, Any], updates: Mapping[str, Any]) -> None:
    """Apply all updates; explicit thickness wins over a section's default."""
    for key, value in updates.items():
        _apply_update(data, key, _plain(value))
    if "foil.thickness" in updates and updates["foil.thickness"] is not None:
        data.setdefault("foil", {})["thickness"] = _plain(updates["foil.thickness"])


def _plain(value: Any) -> Any:
    """numpy scalars and arrays, tuples -> plain Python (strict models refuse numpy)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# --------------------------------------------------------------------------
# pydantic errors -> CaseError
# --------------------------------------------------------------------------

def _field_unit_range(info: Any) -> tuple[str, str]:
    extra = (info.json_schema_extra or {}) if info is not None else {}
    return extra.get("allowed", ""), extra.get("unit", "")


def _reason(err: Mapping[str, Any], root: type[BaseModel]) -> str:
    """Say, in case-file terms, what the key allows."""
    loc, kind = tuple(err["loc"]), err["type"]
    owner, info = field_at(root, loc)
    allowed, unit = _field_unit_range(info)
    unit = f" ({unit})" if unit else ""
    if kind == "extra_forbidden":
        return unknown_key(owner)
    if kind == "missing":
        return f"required key, must be {allowed}{unit}" if allowed else "required key"
    if kind in TYPE_NAMES:
        what = TYPE_NAMES[kind]
        return f"must be {what} {allowed}{unit}".rstrip() if allowed else f"must be {what}{unit}"
    if kind == "finite_number":
        return f"must be a finite number {allowed}{unit}".rstrip()
    if kind in BOUNDS:
        return f"must be {allowed}{unit}"
    if kind == "literal_error":
        choices = typing.get_args(info.annotation) if info is not None else ()
        if choices:
            return "must be " + " or ".join(f'"{c}"' for c in choices)
        return f"must be {err.get('ctx', {}).get('expected', '')}"
    if kind in ("model_type", "dict_type"):
        name = join_path(loc)
        table = f"[[{loc[0]}]]" if loc and isinstance(loc[-1], int) else f"[{name}]"
        return f"must be a table ({table} in TOML)"
    if kind == "list_type":
        return f"must be an array of tables ([[{join_path(loc)}]] in TOML)"
    return pydantic_message(err, "invalid value")


def _case_error(exc: ValidationError, root: type[BaseModel], *, prefix: str = "",
                file: str | None = None) -> CaseError:
    """The first pydantic error as a CaseError with a dotted key path."""
    err = first_error(exc)
    loc = tuple(err["loc"])
    if err["type"] == _REFUSAL:
        ctx = err["ctx"]
        base = join_path(loc, prefix)
        field = ctx["field"]
        path = f"{base}.{field}" if base and field else (base or field)
        return CaseError(path, ctx["value"], ctx["reason"], file=file)
    value = CaseError.MISSING if err["type"] == "missing" else err.get("input")
    return CaseError(join_path(loc, prefix), value, _reason(err, root), file=file)


# --------------------------------------------------------------------------
# Reading a case
# --------------------------------------------------------------------------

def case_from_dict(data: Mapping[str, Any], *, file: str | None = None) -> Case:
    """Validate a nested dict (as read from TOML) into a :class:`Case`.

    Raises CaseError for an unknown key, a wrong type or a value out of
    range, naming the key path, value and allowed range.
    """
    if not isinstance(data, Mapping):
        raise CaseError("", data, "a case must be a table of tables", file=file)
    try:
        return Case.model_validate(_plain(data))
    except ValidationError as exc:
        raise _case_error(exc, Case, file=file) from None


def load_case(path: str | Path) -> Case:
    """Read and validate a TOML case file.

    A missing or unreadable file, bad TOML syntax, an unknown key, a wrong
    type or an out-of-range value raises CaseError.
    """
    name = str(path)

    def fail(reason: str) -> CaseError:
        return CaseError("", name, reason, file=name)

    with file_errors("case", fail), open(path, "rb") as stream:
        data = tomllib.load(stream)
    return case_from_dict(data, file=name)
