"""What the case file and the sweep file share: strict pydantic models read
from TOML, and their refusals as one line.

* :class:`StrictModel`: the base of every table model (unknown keys refused,
  no type coercion, frozen, finite numbers only);
* :func:`join_path`: a pydantic error location as a key path,
  ``('hinge', 1, 'position')`` -> ``hinge[1].position``;
* :func:`first_error`, :func:`field_at`, :func:`unknown_key`,
  :func:`pydantic_message`, :data:`TYPE_NAMES`, :data:`BOUNDS`: the pieces
  both files use to turn a ``ValidationError`` into one line in the user's
  terms (:mod:`flexfin.case` and :mod:`flexfin.sweep.spec` each add their
  own wording);
* :func:`file_errors`: the ways reading a TOML file fails (no such file, a
  directory, unreadable, not UTF-8, invalid TOML, nested too deeply), each
  as one reason; :func:`read_toml` reads one inside it, refusing what is
  not a regular file (a FIFO, a device such as /dev/zero) or is larger
  than :data:`MAX_TOML_BYTES`, without reading it whole.

Only pydantic and the standard library are imported here: a sweep's worker
process imports this module before it sets its thread counts.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tomllib
import typing
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

__all__ = ["StrictModel", "join_path", "first_error", "model_in", "field_at", "unknown_key",
           "pydantic_message", "TYPE_NAMES", "BOUNDS", "file_errors", "read_toml",
           "MAX_TOML_BYTES"]


class StrictModel(BaseModel):
    """Unknown keys refused, no silent type coercion, frozen, finite numbers.

    ``strict`` stops pydantic from turning the string "0.1" or the boolean
    true into a number, or 150.0 into an integer (ints are still fine as
    floats): TOML has types, and a file that writes them wrong is almost
    always a mistake. Models are frozen: a change makes a new, validated
    model.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


# --------------------------------------------------------------------------
# Key paths
# --------------------------------------------------------------------------

def join_path(loc: Sequence[Any], prefix: str = "") -> str:
    """('hinge', 1, 'position') -> 'hinge[1].position' (after ``prefix``)."""
    text = prefix
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        elif part:
            text += f".{part}" if text else str(part)
    return text


def model_in(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """The model class inside a field annotation, and whether it is a list
    of them (``list[M]``, ``M | None``, ``list[M] | None``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    if typing.get_origin(annotation) is list:
        inner, _ = model_in(typing.get_args(annotation)[0])
        return inner, True
    for arg in typing.get_args(annotation):
        found = model_in(arg)
        if found[0] is not None:
            return found
    return None, False


def field_at(root: type[BaseModel], loc: Sequence[Any]) -> tuple[type[BaseModel] | None, Any]:
    """Walk an error location: (the model owning its last key, that key's
    FieldInfo, or None where the key is not a field: an unknown key)."""
    model: type[BaseModel] | None = root
    owner, info = root, None
    for part in loc:
        if isinstance(part, int):
            continue
        if model is None or part not in model.model_fields:
            return model, None
        owner, info = model, model.model_fields[part]
        model, _ = model_in(info.annotation)
    return owner, info


# --------------------------------------------------------------------------
# pydantic errors -> one line
# --------------------------------------------------------------------------

TYPE_NAMES = {"int_type": "an integer", "float_type": "a number", "string_type": "a string",
              "bool_type": "true or false"}
"""pydantic's type errors, as what the key must be."""

BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
          "less_than_equal": "<="}
"""pydantic's bound errors, as the comparison the value fails."""


def first_error(exc: ValidationError) -> dict[str, Any]:
    """The one error a refusal reports: pydantic's first."""
    return exc.errors(include_url=False)[0]


def unknown_key(owner: type[BaseModel] | None) -> str:
    """The reason for a key the table does not have, listing those it has."""
    allowed = ", ".join(owner.model_fields) if owner is not None else ""
    return f"unknown key (allowed: {allowed})" if allowed else "unknown key"


def pydantic_message(err: Mapping[str, Any], default: str = "invalid") -> str:
    """pydantic's own message, without its 'Value error, ' and lower case first."""
    msg = str(err.get("msg", default))
    msg = re.sub(r"^(Value error|Assertion failed), ", "", msg)
    return msg[:1].lower() + msg[1:]


# --------------------------------------------------------------------------
# Reading a TOML file
# --------------------------------------------------------------------------

@contextlib.contextmanager
def file_errors(what: str, fail: Callable[[str], Exception]) -> Iterator[None]:
    """Raise ``fail(reason)`` for a TOML file that cannot be read (wrap both
    the reading and the parsing): ``no such file``, ``is a directory, not a
    <what> file``, ``cannot read: ...``, ``not UTF-8 text``, ``invalid TOML: ...``.
    """
    try:
        yield
    except FileNotFoundError:
        raise fail("no such file") from None
    except IsADirectoryError:
        raise fail(f"is a directory, not a {what} file") from None
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise fail("not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise fail(f"invalid TOML: {one_line(str(exc))}") from None
    except RecursionError:
        raise fail("invalid TOML: arrays or tables nested too deeply") from None


MAX_TOML_BYTES = 1024 * 1024
"""The largest case or sweep file read (1 MiB; the paper's files are ~1 kB)."""


# The first bytes of a NetCDF-4 (HDF5) file and of a classic NetCDF file
# (CDF, version 1, 2 or 5): what `flexfin run -o` and the sweeps write.
NETCDF_SIGNATURES = (b"\x89HDF\r\n\x1a\n", b"CDF\x01", b"CDF\x02", b"CDF\x05")


def _kind_of(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_toml(path: str | os.PathLike, what: str,
              fail: Callable[[str], Exception]) -> tuple[dict[str, Any], str]:
    """The table and the text of the TOML file ``path``, or ``fail(reason)``
    raised for every way reading it fails (:func:`file_errors`), for a path
    that is not a regular file (``is a FIFO (named pipe), not a <what>
    file``: checked before opening, which would block on a FIFO) and for
    one over :data:`MAX_TOML_BYTES` (at most that many bytes plus one are
    read: /dev/zero is refused, not read until memory runs out)."""
    with file_errors(what, fail):
        info = os.stat(path)
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(path)
        if not stat.S_ISREG(info.st_mode):
            raise fail(f"is {_kind_of(info.st_mode)}, not a {what} file")
        with open(path, "rb") as stream:
            raw = stream.read(MAX_TOML_BYTES + 1)
        if raw.startswith(NETCDF_SIGNATURES):
            raise fail(f"is a NetCDF file (a result, such as flexfin run -o writes), not a "
                       f"{what} file; flexfin.open_result reads it")
        if len(raw) > MAX_TOML_BYTES:
            raise fail(f"over {MAX_TOML_BYTES // 1024} KiB: too large for a {what} file "
                       f"(is it one?)")
        text = raw.decode("utf-8")
        return tomllib.loads(text), text


def one_line(text: str, limit: int = 200) -> str:
    """``text`` on one line (newlines escaped) and at most ``limit`` characters."""
    text = text.replace("\r", "\\r").replace("\n", "\\n")
    return text if len(text) <= limit else text[:limit - 3] + "..."
