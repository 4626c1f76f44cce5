"""What a sweep refuses: the errors of :mod:`flexfin.sweep`."""

from __future__ import annotations

from flexfin.errors import FlexfinError

__all__ = ["SweepError", "SweepFolderError", "SchedulerError"]


class SweepError(FlexfinError):
    """A sweep file or spec that flexfin refuses, or an unusable output folder.

    The message is one line: ``sweep error: <file>: <what is wrong>``.
    """


class SweepFolderError(SweepError):
    """The output folder cannot be created."""


class SchedulerError(FlexfinError):
    """The Dask scheduler cannot be reached, or the connection was lost."""
