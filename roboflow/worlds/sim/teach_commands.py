"""The teaching commands as a client sends them: one pydantic model each, with
bounds that keep a command short and small (no drive of a million seconds, no
12000x12000 image, no name that is not a name).

The server takes these bodies at its edge (one route each) and the simulator's
process performs them (:func:`roboflow.worlds.sim.teach.perform`). This module
imports no simulator, so the server can know the commands without loading one.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from roboflow.names import Name
from roboflow.procedures.criteria import Criteria, Description, Rank, Where

Speed = Annotated[float, Field(ge=-1.0, le=1.0, description="a fraction of the jog speed")]
Step = Annotated[float, Field(ge=-0.2, le=0.2, description="metres (at most 20 cm a jog)")]
Turn = Annotated[float, Field(ge=-0.8, le=0.8, description="radians (at most 0.8 a jog)")]
Coordinate = Annotated[float, Field(ge=-50.0, le=50.0, description="metres in the world")]


class TeachCommand(BaseModel):
    """The body of one teaching command; its bounds keep a command short and small
    (no drive of a million seconds, no 12000x12000 image)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    command: ClassVar[str]


class _AtPixel(TeachCommand):
    """A command about pixel (u, v) of a head camera image of width x height."""

    u: float = Field(ge=0, lt=1280)
    v: float = Field(ge=0, lt=960)
    width: int = Field(320, ge=16, le=1280)
    height: int = Field(240, ge=16, le=960)

    @model_validator(mode="after")
    def _inside(self) -> _AtPixel:
        if self.u >= self.width or self.v >= self.height:
            raise ValueError(f"pixel ({self.u}, {self.v}) is outside the "
                             f"{self.width}x{self.height} image")
        return self


class LookAtPixel(_AtPixel):
    """Turn the head to centre what is at pixel (u, v) of the head camera image."""

    command = "look_at_pixel"


class LookAtPose(TeachCommand):
    """Point the head as a saved head pose says (a LookAt)."""

    command = "look_at_pose"
    name: Name


class SaveHeadPose(TeachCommand):
    """Save the head's pan and tilt now as a head pose."""

    command = "save_head_pose"
    name: Name


class Drive(TeachCommand):
    """Jog the base for a moment, under physics."""

    command = "drive"
    forward: Speed = 0.0
    left: Speed = 0.0
    turn: Speed = 0.0
    seconds: float = Field(0.5, gt=0.0, le=5.0)


class GoTo(TeachCommand):
    """Send the base to a spot, as Navigate does."""

    command = "go_to"
    x: Coordinate
    y: Coordinate
    yaw: float = Field(0.0, ge=-2 * math.pi, le=2 * math.pi)


class SaveLocation(TeachCommand):
    """Save the base's pose now as a location."""

    command = "save_location"
    name: Name


class StartAction(TeachCommand):
    """Begin demonstrating an action with one arm."""

    command = "start_action"
    side: Literal["r", "l"] = "r"


class JogArm(TeachCommand):
    """Move the gripper by a small step in the base frame."""

    command = "jog_arm"
    dx: Step = 0.0
    dy: Step = 0.0
    dz: Step = 0.0
    droll: Turn = 0.0
    dpitch: Turn = 0.0
    dyaw: Turn = 0.0


class MoveGripperTo(TeachCommand):
    """Move the gripper to a pose in the world."""

    command = "move_gripper_to"
    position: tuple[Coordinate, Coordinate, Coordinate]
    orientation: tuple[float, float, float, float] = Field(
        description="a quaternion x, y, z, w (normalized here)")

    @model_validator(mode="after")
    def _unit(self) -> MoveGripperTo:
        norm = math.sqrt(sum(q * q for q in self.orientation))
        if not 0.5 <= norm <= 2.0:
            raise ValueError("orientation must be a unit quaternion x, y, z, w")
        return self


class Gripper(TeachCommand):
    """Open or close the gripper (closing on an object grasps it)."""

    command = "gripper"
    open: bool


class SavePose(TeachCommand):
    """Save the gripper's pose now as the next pose of the action."""

    command = "save_pose"


class SaveAction(TeachCommand):
    """Save the demonstrated action and fold the arm."""

    command = "save_action"
    name: Name
    description: str = Field("", max_length=1000)
    keep_holding: bool = False
    criteria: dict[str, Criteria] = Field(default_factory=dict, description=(
        "by landmark: the relations (of those proposed) and properties the teacher "
        "kept, saved with the action"))


class ProposeRelations(TeachCommand):
    """The relations that hold now of the landmarks of the action being demonstrated
    to what else is seen ("the block is on the tray"), to keep or drop at save."""

    command = "propose_relations"


class DescribeAtPixel(_AtPixel):
    """Look, and describe the object seen at pixel (u, v) of the head camera image:
    its shape, size and colour as perception measures them, and its relations to
    the other objects seen (what a Detect of it would look for)."""

    command = "describe_at_pixel"


class Detect(TeachCommand):
    """Look, as a Detect would, for an object that fits a description and its
    criteria: the outcome, and what fits (outlined in the robot view)."""

    command = "detect"
    object: Description
    where: Where = ()
    rank: Rank | None = None


class Which(TeachCommand):
    """Which objects of the last look fit a landmark of an action under criteria, and
    the objects its relations hold to (nothing moves, nothing is looked at again):
    what hovering a criterion outlines."""

    command = "which"
    action: Name | None = Field(None, description="the action, with landmark: a Manipulate's")
    landmark: str | None = Field(None, min_length=1, max_length=200)
    object: Description | None = Field(None, description="or what a Detect looks for")
    criteria: Criteria = Criteria()
    similarity: float = Field(0.8, ge=0.0, le=1.0)

    @model_validator(mode="after")
    def _one(self) -> Which:
        if (self.object is None) == (self.action is None or self.landmark is None):
            raise ValueError("give an action and its landmark (a Manipulate's), or an "
                             "object (a Detect's)")
        return self


class Replay(TeachCommand):
    """Perform a saved action at once, as Manipulate would."""

    command = "replay"
    name: Name
    similarity: float = Field(0.8, ge=0.0, le=1.0)


class SetRecording(TeachCommand):
    """Turn the recording of a demonstrated run on or off (``clear`` empties it)."""

    command = "set_recording"
    on: bool = True
    clear: bool = False


class TeachState(TeachCommand):
    """Only the teaching state."""

    command = "state"


COMMANDS: dict[str, type[TeachCommand]] = {c.command: c for c in (
    LookAtPixel, LookAtPose, SaveHeadPose, Drive, GoTo, SaveLocation, StartAction, JogArm,
    MoveGripperTo, Gripper, SavePose, ProposeRelations, SaveAction, Replay, SetRecording,
    DescribeAtPixel, Detect, Which, TeachState)}
"""Every teaching command by the name a client calls it by."""
