"""The operation types of RoboFlow (paper Sec. III-B, spec section 2): the paper's
three, and Detect (language version 2, issue 18).

Each declares its outcomes in order (the first is success) and a pydantic
model of its parameters: the validator checks programs against it (E010), the
worlds read the same declarations, and the editor builds its palette and
parameter panel from the generated JSON Schemas.
"""

from __future__ import annotations

from typing import Annotated, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from roboflow.lang import OperationType

from .criteria import Criteria, Description, Rank, Where

Name = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")]

# The PR2 head's joint limits (pr2_description): pan ±3.007 rad, tilt -0.471..1.397 rad.
HEAD_PAN_LIMIT = 3.007
HEAD_TILT_MIN, HEAD_TILT_MAX = -0.471, 1.397


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LookAtParams(_Params):
    """Point the head: by pan and tilt angles, at a point, or to a saved head pose.

    Give exactly one of: ``pan`` and ``tilt``; ``target``; ``pose``.
    """

    pan: float | None = Field(
        None, ge=-HEAD_PAN_LIMIT, le=HEAD_PAN_LIMIT, description="Head pan in radians (left +)."
    )
    tilt: float | None = Field(
        None, ge=HEAD_TILT_MIN, le=HEAD_TILT_MAX, description="Head tilt in radians (down +)."
    )
    target: tuple[float, float, float] | None = Field(
        None, description="A point [x, y, z] in the world frame, in metres, to look at."
    )
    pose: Name | None = Field(None, description="A head pose saved in the library.")

    @model_validator(mode="after")
    def _one_form(self) -> Self:
        angles = self.pan is not None or self.tilt is not None
        forms = sum((angles, self.target is not None, self.pose is not None))
        if forms != 1:
            raise ValueError("give exactly one of: pan and tilt, target, or pose")
        if angles and (self.pan is None or self.tilt is None):
            raise ValueError("give both pan and tilt")
        return self


class NavigateParams(_Params):
    """Drive the base: to a saved location, or to a pose x, y, yaw in the world frame."""

    location: Name | None = Field(None, description="A location saved in the library.")
    x: float | None = Field(None, description="Target x in metres.")
    y: float | None = Field(None, description="Target y in metres.")
    yaw: float | None = Field(None, ge=-6.3, le=6.3, description="Target heading in radians.")

    @model_validator(mode="after")
    def _one_form(self) -> Self:
        pose = self.x is not None or self.y is not None or self.yaw is not None
        if (self.location is not None) == pose:
            raise ValueError("give either location, or x and y (and optionally yaw)")
        if pose and (self.x is None or self.y is None):
            raise ValueError("give both x and y")
        return self


class ManipulateParams(_Params):
    """Run a demonstrated action from the library on the objects the robot sees."""

    action: Name = Field(description="A demonstrated action saved in the library.")
    similarity: float = Field(
        0.8, ge=0.0, le=1.0,
        description="How alike a seen object must be to the demonstrated landmark "
                    "(1 = identical; lower lets more kinds of objects match).",
    )
    criteria: dict[Name, Criteria] = Field(
        default_factory=dict,
        description="Per landmark of the action (by its name): which properties matter, "
                    "where it must be, and which of the fitting objects to take.",
    )


class DetectParams(_Params):
    """Look for an object that fits a description and its criteria, without acting:
    ``found`` if one is in view now, else ``not_found``."""

    object: Description = Field(description="What to look for, as perception describes it "
                                            "(click it in the camera view to fill it in).")
    where: Where = ()
    rank: Rank | None = Field(None, description="Which of the fitting objects is the one "
                                                "found (the others are outlined too).")

    @model_validator(mode="after")
    def _described(self) -> Self:
        if any(isinstance(r.to, str) for conj in self.where for r in conj):
            raise ValueError("where: a Detect has no other landmarks; describe the other "
                             "object (shape, size, colour)")
        return self


MANIPULATE = OperationType(
    "Manipulate",
    ("success", "not_found", "unreachable", "failed"),
    ManipulateParams,
    "Find the action's landmarks, check every pose is reachable, move, check the effect.",
)
NAVIGATE = OperationType(
    "Navigate", ("success", "failed"), NavigateParams,
    "Plan a path for the base and drive it; fails when there is no way or it stays blocked.",
)
LOOK_AT = OperationType(
    "LookAt", ("success",), LookAtParams, "Point the head camera; always succeeds.",
)
DETECT = OperationType(
    "Detect", ("found", "not_found"), DetectParams,
    "Look for an object that fits a description and criteria, without acting.",
)

REGISTRY: dict[str, OperationType] = {t.name: t for t in (MANIPULATE, NAVIGATE, LOOK_AT,
                                                            DETECT)}
"""Every operation type, by name: the one declaration the whole system reads."""
