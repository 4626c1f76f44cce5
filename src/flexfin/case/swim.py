"""The ``[swim]`` table: a free swimmer instead of a foil held in a stream.

With ``[swim]`` the foil propels a body of mass m (per unit span) that
feels a drag D(U); the swimming speed U(t) follows Newton's law
m dU/dt = F_x - D(U), F_x the forward force the foil's actuator passes to
the body (docs/swimming.md); ``fluid.speed`` is then the speed the swimmer
starts at, zero allowed.
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field, model_validator

from flexfin.case.fields import _Config, _field, _refuse
from flexfin.errors import CaseError

DRAG_LAWS = ("quadratic", "laminar", "none")


class SwimConfig(_Config):
    """``[swim]``: the body the foil propels and its drag law.

    ``mass_ratio`` m* = m / (rho c^2): the body's mass per unit span, the
    foil's own structure NOT included (its inertia comes with the hinge
    chain, ``foil.density``); so m* may be small, down to 0.01.

    ``drag``: ``"quadratic"`` D = rho Cd S_w U^2 / 2; ``"laminar"`` (a
    flat plate's Blasius friction on the wetted length) D = rho U^2 S_w
    1.328 / sqrt(U L / nu) / 2, which needs ``fluid.viscosity`` and
    ``body_length``; ``"none"``: no drag (the swimmer never settles: a
    test of the thrust alone).  S_w = ``wetted_area_ratio`` x c.
    """

    toml_key: ClassVar[str] = "swim"
    mass_ratio: float = _field(..., gt=0, unit="-",
                               description="body mass per unit span over rho c^2, the foil excluded",
                               limits=(0.01, 1e5),
                               why="from a body lighter than its fin to a heavy hull")
    drag: Literal["quadratic", "laminar", "none"] = Field(
        "quadratic", description='drag law of the body: "quadratic", "laminar" or "none"')
    drag_coefficient: float | None = _field(
        None, ge=0, unit="-", description="Cd of the quadratic law, on the wetted area S_w",
        limits=(0.0, 10.0), why="from none to a bluff plate's")
    wetted_area_ratio: float | None = _field(
        None, gt=0, unit="S_w/c", description="the body's wetted length per unit span over the chord",
        limits=(1e-3, 1e3), why="from a sliver to a long hull")
    body_length: float | None = _field(
        None, gt=0, unit="m", description="the body's length L, for the laminar law's U L / nu",
        limits=(1e-4, 1e3), why="from 0.1 mm to 1 km")

    @model_validator(mode="after")
    def _drag_law_has_its_keys(self) -> SwimConfig:
        if self.drag == "none":
            return self
        if self.wetted_area_ratio is None:
            raise _refuse("wetted_area_ratio", CaseError.MISSING,
                          f'required key with drag = "{self.drag}", must be > 0 (S_w/c)')
        if self.drag == "quadratic" and self.drag_coefficient is None:
            raise _refuse("drag_coefficient", CaseError.MISSING,
                          'required key with drag = "quadratic", must be >= 0 (-)')
        if self.drag == "laminar":
            if self.body_length is None:
                raise _refuse("body_length", CaseError.MISSING,
                              'required key with drag = "laminar", must be > 0 (m)')
            if self.drag_coefficient is not None:
                raise _refuse("drag_coefficient", self.drag_coefficient,
                              'not used with drag = "laminar" (the Blasius law sets it); '
                              "leave it out")
        return self
