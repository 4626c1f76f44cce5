"""Figures drawn from a Result (never from the solver's internals), and the
paper's study figures (Figs. 2-7) and validation plots drawn from plain
numbers (docs/plotting.md).

Every ``plot_*`` helper returns a matplotlib Figure (a whole figure) or
Axes (one panel, drawn into ``ax`` when given) and writes a file only when
given a ``path``; :func:`save_figure` saves any of them.

The study plots (``plot_convergence`` ... ``plot_energy_balance``) take dicts
of numbers and NumPy arrays, built by :mod:`flexfin.studies.paper` and
:mod:`flexfin.studies.validation`; they know
nothing about sweeps or the solver. NaN (a failed or missing case) leaves a
gap in a curve.

Modules: :mod:`flexfin.plots.common` (saving, marks, case labels),
:mod:`flexfin.plots.run` (one run, a sweep), :mod:`flexfin.plots.study`
(the paper's and the validation's figures); every public name is
importable from ``flexfin.plots`` itself.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas
directly, not through pyplot, so plotting works without a display, in worker
processes, and without changing the caller's global matplotlib backend.
"""

from flexfin.plots.common import (
    case_label,
    mark_figure,
    save_figure,
    wake_node_strength,
    write_study_figure,
)
from flexfin.plots.run import (
    chord_deflection,
    plot_bending,
    plot_histories,
    plot_result,
    plot_snapshot,
    plot_sweep,
    plot_wake,
)
from flexfin.plots.study import (
    plot_convergence,
    plot_deflections,
    plot_energy_balance,
    plot_garrick_validation,
    plot_moore,
    plot_one_hinge,
    plot_one_hinge_prime,
    plot_two_hinges,
)

__all__ = [
    "plot_result",
    "plot_wake",
    "plot_histories",
    "plot_bending",
    "plot_sweep",
    "save_figure",
    "mark_figure",
    "write_study_figure",
    "case_label",
    "chord_deflection",
    "plot_snapshot",
    "wake_node_strength",
    "plot_convergence",
    "plot_moore",
    "plot_one_hinge",
    "plot_one_hinge_prime",
    "plot_two_hinges",
    "plot_deflections",
    "plot_garrick_validation",
    "plot_energy_balance",
]
