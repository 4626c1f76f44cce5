"""Field helpers of the case tables: allowed ranges and units kept with each
field, our own refusals, and the translation of a pydantic error into one
:class:`~flexfin.errors.CaseError` naming the dotted key path."""

from __future__ import annotations

import re
import typing
from collections.abc import Mapping
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, Field, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from flexfin.case.tomlmodel import (
    BOUNDS,
    TYPE_NAMES,
    StrictModel,
    field_at,
    first_error,
    join_path,
    pydantic_message,
    unknown_key,
)
from flexfin.errors import CaseError

PiKForm = Literal["corrected", "printed"]

# pydantic error type of the refusals raised by our own validators; its ctx
# carries the key (relative to the model that raised it), value and reason.
_REFUSAL = "flexfin_refusal"
_NACA = re.compile(r"naca(\d)(\d)(\d\d)")


def section_name(text: str) -> str:
    """A section name as the case reads it: trimmed, lower case, no spaces
    (" NACA 0012" -> "naca0012")."""
    return text.strip().lower().replace(" ", "")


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
           gt=None, ge=None, lt=None, le=None, limits: tuple[float, float] | None = None,
           why: str = "") -> Any:
    """A pydantic Field that also remembers its allowed range and unit.

    The range text and unit are kept in ``json_schema_extra`` so that error
    messages can say what is allowed, in the user's terms. ``limits``
    (low, high), both inclusive, narrow the range to where the model means
    something (docs/cases.md, "Limits"); ``why`` says why, in a few words.
    They are checked after the type and the plain range, by
    :meth:`_Config._within_limits`.
    """
    extra = {"allowed": _range_text(gt, ge, lt, le), "unit": unit}
    if limits is not None:
        extra.update(limits=list(limits), why=why)
    return Field(default, gt=gt, ge=ge, lt=lt, le=le,
                 description=description, json_schema_extra=extra)


def limit_text(low: float, high: float, unit: str = "", why: str = "") -> str:
    """'must be in [0.0001, 100] (m): why'."""
    unit = f" ({unit})" if unit else ""
    why = f": {why}" if why else ""
    return f"must be in [{_fmt_bound(low)}, {_fmt_bound(high)}]{unit}{why}"


def _refuse(field: str, value: Any, reason: str) -> PydanticCustomError:
    """An error for a check pydantic's constraints cannot express.

    ``field`` is a key path relative to the model that raises it ("" for
    a field validator, whose location pydantic already knows).
    """
    return PydanticCustomError(_REFUSAL, "{reason}",
                               {"field": field, "value": value, "reason": reason})


class _Config(StrictModel):
    """A table of a case: :class:`~flexfin.case.tomlmodel.StrictModel` (unknown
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

    @model_validator(mode="after")
    def _within_limits(self) -> Any:
        """Refuse the first key outside its field's ``limits`` (see :func:`_field`)."""
        for name, info in type(self).model_fields.items():
            extra = info.json_schema_extra or {}
            value = getattr(self, name)
            if "limits" not in extra or value is None:
                continue
            low, high = extra["limits"]
            if not low <= value <= high:
                raise _refuse(name, value, limit_text(low, high, extra["unit"], extra["why"]))
        return self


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
