"""What a sweep refuses: the errors of :mod:`flexfin.sweep`, and how a
failed write is said in one line."""

from __future__ import annotations

import errno

from flexfin.errors import FlexfinError

__all__ = ["SweepError", "SweepFolderError", "DiskFullError", "SchedulerError",
           "is_disk_full", "write_error_text"]


class SweepError(FlexfinError):
    """A sweep file or spec that flexfin refuses, or an unusable output folder.

    The message is one line: ``sweep error: <file>: <what is wrong>``.
    """


class SweepFolderError(SweepError):
    """The output folder cannot be created or written."""


class DiskFullError(SweepFolderError):
    """The output folder's file system is full (ENOSPC or EDQUOT): the sweep stops."""


class SchedulerError(FlexfinError):
    """The Dask scheduler cannot be reached, or the connection was lost."""


_FULL = (errno.ENOSPC, errno.EDQUOT)


def is_disk_full(err: BaseException) -> bool:
    """Is ``err`` a write that failed for want of space (ENOSPC, EDQUOT)?"""
    return isinstance(err, OSError) and (
        err.errno in _FULL or "No space left on device" in str(err))


def write_error_text(err: BaseException) -> str:
    """A failed write as one short line: ``[Errno 28] No space left on device
    (the disk is full)``, ``[Errno 13] Permission denied``, ..."""
    if isinstance(err, OSError) and err.strerror:
        text = f"[Errno {err.errno}] {err.strerror}" if err.errno else err.strerror
    else:
        text = str(err) or type(err).__name__
    text = " ".join(text.split())  # HDF5 messages span lines
    if len(text) > 200:
        text = text[:197] + "..."
    if is_disk_full(err):
        text += (" (the disk quota is exceeded: errno EDQUOT)" if err.errno == errno.EDQUOT
                 else " (the disk is full: errno ENOSPC)")
    return text
