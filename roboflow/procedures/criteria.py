"""Object selection criteria: which seen object a landmark stands for (issue 18).

By default an action's landmark matches a seen object by one overall similarity
(size and colour, the shape halving it; paper Fig. 4 d-e). Following Friedrich,
Holle and Dillmann (ICRA 1998), a criterion says more:

- **properties**: which of the object's properties matter, each with its
  tolerance (height, width, depth, footprint, colour, open-topped). With any of
  them chosen, an object matches when every chosen one is within its tolerance,
  whatever the others are ("any object as high as this one, whatever its
  colour"); the overall similarity is the default when none is chosen.
- **where**: spatial relations to other seen objects, a list of conjunctions
  whose disjunction must hold (``[[on tray], [near box]]``: on the tray, or
  near the box). A relation names the other object by a landmark of the same
  action or by a description of it.
- **rank**: when several objects match, the one to take: the nearest, the
  tallest, the leftmost...

These are the parameter models only (the operations' JSON Schemas come from
them, and the validator checks programs against them, E010). What they mean
for what the robot sees is :mod:`roboflow.worlds.sim.selection`, computed from
its perception, never from the simulator's truth.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

Tolerance = Annotated[float, Field(gt=0.0, le=1.0)]
Unit = Annotated[float, Field(ge=0.0, le=1.0)]
Length = Annotated[float, Field(gt=0.0, le=5.0)]

Rank = Literal["nearest", "farthest", "leftmost", "rightmost", "tallest", "shortest",
               "largest", "smallest"]
RelationName = Literal["on", "in", "near", "left_of", "right_of", "aligned"]
PROPERTIES = ("height", "width", "depth", "footprint", "color", "open_top")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Properties(_Model):
    """The properties that matter, each with its tolerance: a size as a fraction of
    the landmark's (0.15: within 15 %), the colour as a fraction of the largest
    colour distance there is. ``open_top``: the object must be open-topped (a
    container) just as the landmark is, or not."""

    height: Tolerance | None = Field(None, description="Height, within this fraction.")
    width: Tolerance | None = Field(None, description="The shorter side seen from above, "
                                                      "within this fraction.")
    depth: Tolerance | None = Field(None, description="The longer side seen from above, "
                                                      "within this fraction.")
    footprint: Tolerance | None = Field(None, description="The area seen from above, within "
                                                          "this fraction.")
    color: Tolerance | None = Field(None, description="Colour distance, at most this fraction "
                                                      "of the largest.")
    open_top: bool = Field(False, description="Open-topped (a box, a bin) as the landmark is, "
                                              "or not.")

    def chosen(self) -> bool:
        """Whether any property is chosen (else the overall similarity decides)."""
        return self.open_top or any(getattr(self, p) is not None for p in PROPERTIES[:-1])


class Description(_Model):
    """Another seen object, described as perception measures one: the object a
    relation is about, or what a Detect looks for. Matched by the overall
    similarity, or by ``properties`` when given."""

    shape: str = Field(description="box, cylinder, open_box or open_cylinder",
                       pattern=r"^(box|cylinder|open_box|open_cylinder)$")
    size: tuple[Length, Length, Length] = Field(description="m: along, across, up")
    color: tuple[Unit, Unit, Unit] = (0.5, 0.5, 0.5)
    similarity: Unit = Field(0.8, description="How alike a seen object must be to this "
                                              "(as a Manipulate's landmark, 0.8).")
    properties: Properties | None = None


class Relation(_Model):
    """One spatial relation of the selected object x to another object y: ``on``
    (x stands on y, or on the floor of y if y is a tray or a box), ``in``
    (within y's walls, its foot below y's rim), ``near`` (their centres within
    ``within`` m of each other, seen from above), ``left_of`` and ``right_of``
    (as the robot sees them), ``aligned`` (turned alike, within 10 degrees, as
    their shapes allow); ``negated``: it must not hold. y is a landmark of the
    same action, by its name, or any seen object that fits a description."""

    relation: RelationName
    to: Annotated[str, Field(min_length=1, max_length=200)] | Description = Field(
        description="a landmark of the same action, or a description of a seen object")
    within: Length = Field(0.15, description="m, for near")
    negated: bool = False


def _alternatives(where: tuple[tuple[Relation, ...], ...]) -> tuple[tuple[Relation, ...], ...]:
    if any(not conj for conj in where):
        raise ValueError("each alternative lists at least one relation")
    return where


Where = Annotated[tuple[tuple[Relation, ...], ...], AfterValidator(_alternatives), Field(
    description="any one of these lists of relations holds in full (none: anywhere)")]
"""Where an object must be: a disjunction of conjunctions of relations."""


class Criteria(_Model):
    """How one landmark picks its object: which properties matter, where it must be
    (a disjunction of conjunctions of relations), and which to take of those
    that fit."""

    properties: Properties | None = None
    where: Where = ()
    rank: Rank | None = Field(None, description="which of the fitting objects to take "
                                                "(none: the most alike, then the nearest)")
