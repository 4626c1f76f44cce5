"""``[beam]``: a bending-stiffness distribution EI(x) along the chord, the
alternative to hand-placed ``[[hinge]]`` tables (docs/cases.md, "[beam]";
the discretization is derived in docs/theory.md Sec. 8 and lives in
:mod:`flexfin.structure.beam`)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from flexfin.case.fields import _Config, _field, _refuse
from flexfin.case.tables import HingeConfig
from flexfin.errors import CaseError
from flexfin.structure import beam as discretization


class BeamConfig(_Config):
    """``[beam]``: the flexible part x/c in [start, 1] as a plate of bending
    stiffness EI(x), clamped to the driven part, cut into ``hinges`` rigid
    elements whose springs are k_i = EI(x_i) / l_i.

    Stiffness: ``S`` = EI(start) / (rho U^2 c^3) or ``EI`` [N m^2 per unit
    span], not both. ``profile`` shapes EI(x) / EI(start): ``"uniform"``,
    ``"linear"`` (to ``tip_ratio`` at the trailing edge), ``"power"``
    (((1 - x)/(1 - start))^``exponent``) or ``"table"`` (piecewise linear
    through ``table = [[x, ratio], ...]``, x increasing over [start, 1]).
    ``damping`` is the Kelvin-Voigt retardation time tau [s] (c_i = tau k_i);
    ``mass_ratio`` = m / (rho c), a uniform mass per unit length in place of
    the section's own.
    """

    toml_key: ClassVar[str] = "beam"
    start: float = _field(0.0, ge=0, lt=1, unit="x/c", description="where the flexible part begins")
    hinges: int = _field(8, ge=1, le=256, description="hinges N on [start, 1)")
    spacing: Literal["uniform", "cosine"] = Field("uniform", description="hinge spacing")
    S: float | None = _field(None, gt=0, description="EI(start) / (rho U^2 c^3)")
    EI: float | None = _field(None, gt=0, unit="N m^2 per unit span",
                              description="bending stiffness at start")
    profile: Literal["uniform", "linear", "power", "table"] = Field(
        "uniform", description="shape of EI(x) / EI(start)")
    tip_ratio: float = _field(1.0, gt=0, description="EI(TE) / EI(start) of the linear profile")
    exponent: float = _field(1.0, ge=0, le=20, description="exponent of the power profile")
    table: list[list[float]] | None = Field(None, description="[[x/c, EI ratio], ...]")
    damping: float = _field(0.0, ge=0, unit="s", description="Kelvin-Voigt retardation time tau")
    mass_ratio: float | None = _field(None, gt=0, description="uniform mass m / (rho c)")

    @model_validator(mode="after")
    def _one_stiffness(self) -> BeamConfig:
        if self.S is not None and self.EI is not None:
            raise _refuse("EI", self.EI, "give either S or EI, not both")
        if self.S is None and self.EI is None:
            raise _refuse("S", CaseError.MISSING,
                          "give S (> 0, EI / (rho U^2 c^3)) or EI (> 0, N m^2 per unit span)")
        return self

    @model_validator(mode="after")
    def _table_covers_the_flexible_part(self) -> BeamConfig:
        if self.profile != "table":
            if self.table is not None:
                raise _refuse("table", "[...]", 'only with profile = "table"')
            return self
        if self.table is None:
            raise _refuse("table", CaseError.MISSING,
                          'profile = "table" needs table = [[x/c, EI ratio], ...]')
        if any(len(row) != 2 for row in self.table) or len(self.table) < 2:
            raise _refuse("table", "[...]", "must be at least two [x/c, EI ratio] pairs")
        xs = [row[0] for row in self.table]
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise _refuse("table", "[...]", "x/c must increase from row to row")
        if xs[0] > self.start or xs[-1] < 1.0:
            raise _refuse("table", "[...]", f"must cover [start, 1] = [{self.start:g}, 1] "
                          f"(it covers [{xs[0]:g}, {xs[-1]:g}])")
        if any(not row[1] > 0 for row in self.table):
            raise _refuse("table", "[...]", "EI ratios must be > 0 (EI vanishing inside the chord)")
        return self

    # -- the chain ---------------------------------------------------------

    def stiffness_profile(self) -> discretization.StiffnessProfile:
        table = tuple(tuple(row) for row in self.table) if self.table is not None else ()
        return discretization.StiffnessProfile(kind=self.profile, start=self.start,
                                               tip_ratio=self.tip_ratio,
                                               exponent=self.exponent, table=table)

    def ei_start(self, density: float, speed: float, chord: float) -> float:
        """EI(start) [N m^2 per unit span]."""
        return self.EI if self.EI is not None else self.S * density * speed**2 * chord**3

    def positions(self) -> np.ndarray:
        """Hinge positions x_i / c."""
        return discretization.hinge_positions(self.start, self.hinges, self.spacing)

    def hinge_tables(self, density: float, speed: float, chord: float) -> list[HingeConfig]:
        """The chain's hinges: position, spring k_i = EI(x_i)/l_i, damper tau k_i."""
        x = self.positions()
        k = discretization.hinge_stiffnesses(x, chord, self.ei_start(density, speed, chord),
                                             self.stiffness_profile())
        if not np.all(np.isfinite(k)) or not np.all(k > 0):
            raise CaseError("beam", "...", "EI(x) must be finite and > 0 at every hinge")
        return [HingeConfig(position=float(p), stiffness=float(s), damping=self.damping * float(s))
                for p, s in zip(x, k)]

    def with_hinges(self, n: int) -> BeamConfig:
        """The same beam cut into ``n`` elements."""
        return self.model_copy(update={"hinges": n})
