r"""Where the linear model meets the time-domain solver (docs/linear.md,
"Range of validity").

The linear model is the small-amplitude limit of the time-domain solver;
how far it holds was measured against the amplitude study
(docs/studies/amplitude.md: the one-hinge foil at lambda = 0, 0.4, 0.8,
the two-hinge foil and the rigid foil, pitch 0.05 ... 5 deg, each flexible
foil at its resonance, where the nonlinearity acts first):

* the linear Ct is within ``TOLERANCE`` (10 %) of the time domain's (with
  the steady discretization drag added back) for St = f A / U up to
  ``ST_LIMIT`` (A the linear trailing-edge amplitude): at St 0.015-0.024 all
  four flexible foils agree to 1.3 %, at St 0.075-0.12 they differ by 4 to
  27 %, and time-domain runs at St = 0.06 differ by at most 10 %;
  the rigid foil's Cp is within 4 % at St 0.05 and 18 % above at St 0.1;
* for the largest hinge amplitude up to ``HINGE_LIMIT_DEG``: the lambda 0.8
  foil, whose hinge bends most for its trailing-edge amplitude, is within
  4 % at 3.3 deg and 14 % off at 6.6 deg.

A hinge amplitude beyond ``structure.chain.FOLD_LIMIT_DEG`` is no motion
of a plate at all: the time-domain solver stops such a run as folded.
"""

from __future__ import annotations

import warnings

from flexfin.errors import LinearRangeWarning
from flexfin.structure.chain import FOLD_LIMIT_DEG

__all__ = ["TOLERANCE", "ST_LIMIT", "HINGE_LIMIT_DEG", "range_warnings", "warn_out_of_range"]

#: Relative difference of Ct from the time domain that the bounds below keep.
TOLERANCE = 0.10
#: Largest Strouhal number f A / U (A: the linear TE amplitude) within TOLERANCE.
ST_LIMIT = 0.06
#: Largest hinge deflection amplitude [deg] within TOLERANCE.
HINGE_LIMIT_DEG = 5.0


def range_warnings(strouhal: float, hinge_amplitudes_deg) -> tuple[str, ...]:
    """One-line warnings (empty when in range) for a linear result of
    Strouhal number ``strouhal`` (f A / U) and hinge deflection amplitudes
    ``hinge_amplitudes_deg`` [deg]."""
    out = []
    tol = f"{TOLERANCE:.0%}"
    if strouhal > ST_LIMIT:
        out.append(f"outside the linear range: St = {strouhal:.3g} > {ST_LIMIT:g}, where the "
                   f"linear Ct meets the time domain within {tol} (docs/linear.md, Range of "
                   "validity); run the time-domain solver (flexfin run) for these amplitudes")
    for i, amp in enumerate(hinge_amplitudes_deg):
        if amp > FOLD_LIMIT_DEG:
            out.append(f"hinge {i} amplitude {amp:.3g} deg > {FOLD_LIMIT_DEG:g} deg: no plate "
                       "bends that far (the time-domain solver stops such a run as folded); "
                       "the linear result is far outside its range")
        elif amp > HINGE_LIMIT_DEG:
            out.append(f"outside the linear range: hinge {i} amplitude {amp:.3g} deg > "
                       f"{HINGE_LIMIT_DEG:g} deg, where the linear Ct meets the time domain "
                       f"within {tol} (docs/linear.md, Range of validity)")
    return tuple(out)


def warn_out_of_range(messages, stacklevel: int = 3) -> None:
    """Issue each message as a :class:`flexfin.errors.LinearRangeWarning`."""
    for message in messages:
        warnings.warn(LinearRangeWarning(message), stacklevel=stacklevel)
