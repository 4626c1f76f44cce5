"""Output paths checked before any work: a command that would compute for
minutes and then fail to write its file refuses at once instead.

Each check exits with :data:`~flexfin.cli.common.EXIT_OUTPUT` and one
line naming the option and why (a wrong suffix, a folder given for a file,
a folder that cannot be created or written). They probe the file system the
way the write will use it (a temporary file or folder made and removed in
the nearest existing folder), so a read-only mount, ``/proc`` or a missing
permission is found whoever runs the command; they leave nothing behind.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Optional

from flexfin.cli.common import EXIT_OUTPUT, fail

NETCDF_SUFFIXES = (".nc",)
ANIMATION_SUFFIXES = (".mp4", ".gif")


def image_suffixes() -> tuple[str, ...]:
    """The file suffixes matplotlib can write (".png", ".pdf", ".svg", ...),
    asked of matplotlib itself so the list is the installed version's."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(f".{ext}" for ext in FigureCanvasBase.get_supported_filetypes()))


def _nearest_existing(path: Path) -> Path:
    """``path`` or its closest ancestor that exists (lexically normalized,
    so ``a/../b`` walks up from ``b``)."""
    here = Path(os.path.abspath(path))
    while not here.exists() and here != here.parent:
        here = here.parent
    return here


def _probe(folder: Path, *, make_folder: bool) -> Optional[str]:
    """Why a file (or, with ``make_folder``, a subfolder) cannot be made in
    the existing ``folder``; None when it can. The probe is removed."""
    from flexfin.sweep.errors import write_error_text

    try:
        if make_folder:
            os.rmdir(tempfile.mkdtemp(prefix=".flexfin-probe-", dir=folder))
        else:
            handle, name = tempfile.mkstemp(prefix=".flexfin-probe-", dir=folder)
            os.close(handle)
            os.unlink(name)
    except OSError as err:
        return write_error_text(err)
    return None


def _folder_problem(folder: Path) -> Optional[str]:
    """Why files cannot be written into ``folder`` (made if missing); None if they can."""
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        return f"{existing} is a file, not a folder"
    missing = existing != Path(os.path.abspath(folder))
    why = _probe(existing, make_folder=missing)
    if why is None:
        return None
    return f"cannot create a folder in {existing}: {why}" if missing else \
        f"cannot write into {existing}: {why}"


def check_output_file(path: Optional[Path], option: str, suffixes: Iterable[str],
                      what: str) -> None:
    """Exit 1 unless ``path`` (given to ``option``; None: not asked for) ends
    in one of ``suffixes`` and can be written: not a folder, an existing file
    writable, its folder writable or creatable. ``what`` says what the file
    is, for the message ("the result is NetCDF", "the figure is an image")."""
    if path is None:
        return
    allowed = tuple(suffixes)
    if path.suffix.lower() not in allowed:
        given = f'suffix "{path.suffix}"' if path.suffix else "no suffix"
        fail(f"error: {option} {path}: {given}; {what}: give a file name ending in "
             f"{', '.join(allowed)}", EXIT_OUTPUT)
    if path.is_dir():
        fail(f"error: {option} {path}: is a folder; give a file name", EXIT_OUTPUT)
    if path.exists() and not os.access(path, os.W_OK):
        fail(f"error: cannot write {path} ({option}): the file exists and is not writable",
             EXIT_OUTPUT)
    why = _folder_problem(path.parent)
    if why is not None:  # worded as the write's own failure would be
        fail(f"error: cannot write {path} ({option}): {why}", EXIT_OUTPUT)


def check_output_folder(folder: Optional[Path], option: str) -> None:
    """Exit 1 unless ``folder`` (given to ``option``, or a command's default;
    None: nothing to check) is a folder that can be written or created."""
    if folder is None:
        return
    why = _folder_problem(folder)
    if why is not None:
        fail(f"error: cannot write into {folder} ({option}): {why}", EXIT_OUTPUT)
