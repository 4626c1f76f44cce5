"""Exceptions raised by flexfin.

Every error the user can cause or meet derives from :class:`FlexfinError`, so
a caller can catch one class. The command line maps them to exit codes:
:class:`CaseError` -> 2, :class:`SimulationError` -> 3.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "FlexfinError",
    "CaseError",
    "SimulationError",
    "ConvergenceError",
    "FlexfinWarning",
    "LinearRangeWarning",
    "NotPeriodicWarning",
    "format_value",
    "not_periodic_message",
]


class FlexfinError(Exception):
    """Base class of all flexfin errors."""


VALUE_WIDTH = 80
"""The longest value a message echoes (longer ones end in "...")."""


_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def clip(text: str, width: int = VALUE_WIDTH) -> str:
    """``text`` on one line (control characters escaped) and at most
    ``width`` characters: a message stays one short line whatever the input."""
    head = text[:2 * width]
    shown = "".join(_ESCAPES.get(c, f"\\x{ord(c):02x}") if ord(c) < 32 or c == "\x7f" else c
                    for c in head)
    if len(shown) <= width and len(head) == len(text):
        return shown
    return shown[:width - 3] + "..."


def format_value(value: Any) -> str:
    """Show a case value the way the user wrote it in TOML (one line, at
    most about 80 characters)."""
    if value is _MISSING:
        return "<missing>"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        head = value[:2 * VALUE_WIDTH]
        text = '"' + head.replace("\\", "\\\\").replace('"', '\\"') + '"'
        return clip(text if len(head) == len(value) else text + "...")
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int) and value.bit_length() > 256:
        return f"an integer of {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except (RecursionError, ValueError):  # nested too deeply, or an int too long to print
        text = f"<a {type(value).__name__} too large to show>"
    # A whole table as the value can be long; the message must stay one line.
    return clip(text)


class _Missing:
    """Marker for a required key the case file does not give."""

    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


class CaseError(FlexfinError):
    """A case (file, dict or update) that flexfin refuses.

    Attributes
    ----------
    path : str
        Dotted key path of the offending entry, e.g. ``"foil.chord"`` or
        ``"hinge[1].position"``; empty when the whole file is at fault
        (missing, unreadable, bad TOML syntax).
    value : Any
        The value given (``CaseError.MISSING`` when a required key is absent).
    reason : str
        What is allowed, with units, e.g. ``"must be > 0 (m)"``.
    file : str or None
        The case file, when the case came from one.
    """

    MISSING = _MISSING

    def __init__(self, path: str, value: Any, reason: str, *, file: str | None = None):
        self.path = path
        self.value = value
        self.reason = reason
        self.file = file
        super().__init__(str(self))

    def __str__(self) -> str:
        reason = clip(str(self.reason), 4 * VALUE_WIDTH)
        if self.path:
            return (f"case error: {clip(self.path)} = {format_value(self.value)}: "
                    f"{reason}")
        # A file's path is shown whole up to a long bound: it is the user's
        # own, and where it is clipped the message names no file at all.
        where = (clip(self.file, 4 * VALUE_WIDTH) if self.file is not None
                 else format_value(self.value))
        return f"case error: {where}: {reason}"

    def __reduce__(self):
        # Keep the keyword-only `file` when the error crosses a process pool.
        return (_rebuild_case_error, (self.path, self.value, self.reason, self.file))


def _rebuild_case_error(path, value, reason, file):
    return CaseError(path, value, reason, file=file)


class SimulationError(FlexfinError):
    """A run that cannot go on (non-finite state, failed solve, ...).

    Attributes
    ----------
    step : int
        Index of the fluid time step at which the run stopped.
    time : float
        Simulated time of that step (s).
    quantity : str
        What went wrong, by name (e.g. ``"hinge angle"``, ``"wake"``).
    message : str
        A one-line explanation.
    partial : Result or None
        What was computed before the failure; set by the solver so the caller
        can save it.
    """

    def __init__(self, message: str, *, step: int = -1, time: float = float("nan"),
                 quantity: str = "", partial: Any = None):
        self.message = message
        self.step = step
        self.time = time
        self.quantity = quantity
        self.partial = partial
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"step {self.step}, t = {self.time:.6g} s"
        what = f"{self.quantity}: " if self.quantity else ""
        return f"simulation error at {where}: {what}{self.message}"

    def __reduce__(self):
        # The partial Result may not pickle cheaply; a worker sends the rest.
        return (_rebuild_simulation_error,
                (type(self), self.message, self.step, self.time, self.quantity))


def _rebuild_simulation_error(cls, message, step, time, quantity):
    return cls(message, step=step, time=time, quantity=quantity)


class ConvergenceError(SimulationError):
    """The fluid-structure coupling of one time step did not converge.

    ``iterations`` and ``residual`` (rad) say how far it got.
    """

    def __init__(self, message: str, *, iterations: int = -1,
                 residual: float = float("nan"), **kwargs: Any):
        self.iterations = iterations
        self.residual = residual
        super().__init__(message, **kwargs)

    def __reduce__(self):
        return (_rebuild_convergence_error,
                (self.message, self.step, self.time, self.quantity,
                 self.iterations, self.residual))


def _rebuild_convergence_error(message, step, time, quantity, iterations, residual):
    return ConvergenceError(message, step=step, time=time, quantity=quantity,
                            iterations=iterations, residual=residual)


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: a KeyboardInterrupt (it stops whatever runs the
    case, a sweep included) that carries what was computed.

    Attributes: ``step`` (steps completed), ``time`` [s], ``partial`` (a
    Result of the steps so far, or None).
    """

    def __init__(self, step: int, time: float, partial=None):
        self.step, self.time, self.partial = step, time, partial
        super().__init__(f"run interrupted after {step} steps (t = {time:.6g} s)")


class FlexfinWarning(UserWarning):
    """Base class of the warnings flexfin issues (``warnings.warn``): a
    result that was computed but should be read with care."""


class LinearRangeWarning(FlexfinWarning):
    """A linear (small-amplitude) result outside the range where it meets
    the time-domain solver within the tolerance of docs/linear.md
    ("Range of validity"), or with a hinge amplitude no plate could reach."""


class NotPeriodicWarning(FlexfinWarning):
    """A run that reached ``solver.max_cycles`` before it became periodic:
    its metrics are of the last cycle, not of the periodic state."""


def not_periodic_message(max_cycles: int, tolerance: float, swimmer: str | None = None) -> str:
    """The one line that a :class:`NotPeriodicWarning` and ``flexfin run``
    give for a run that reached ``max_cycles`` unsettled; ``swimmer``: a
    free swimmer's drag law (its speed must settle too)."""
    what = "Ct and Cp" if swimmer is None else "Ct, Cp and the swimming speed"
    tail = ""
    if swimmer == "none":
        tail = ' (swim.drag = "none": nothing balances the thrust, the speed grows every cycle)'
    elif swimmer is not None:
        tail = (" (a swimmer settles with the time constant M / (dD/dU), many cycles for a "
                "heavy one: start it near its speed with fluid.speed, or raise max_cycles)")
    return (f"not periodic: the run reached max_cycles = {max_cycles} before {what} "
            f"changed by less than periodic_tolerance = {tolerance:g} from one cycle to the "
            f"next; the metrics are of its last cycle{tail}")
