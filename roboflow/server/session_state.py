"""The state of a session as the server tells it: one pydantic model, used by the
session routes and pushed on the WebSocket, so the OpenAPI document (and the
editor's types generated from it, ``web/src/api.gen.ts``) says exactly what a
client gets.

A debugging session's state is where the run is (graph, node, the call stack),
how far it went, its result, breakpoints and forced outcomes, and what the world
reports of itself. A teaching session has no run: its state is the world's
report and the teaching part (``teach``) alone. A session whose simulator broke
reports only its ``error``.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class _Out(BaseModel):
    """What the server sends: every field is there (a default is sent too), so the
    generated types mark none of them optional."""

    model_config = ConfigDict(json_schema_serialization_defaults_required=True)


class VariableOut(_Out):
    """A frame's variable (language version 2): its name, type and value now."""

    name: str
    type: str = Field(description='As the text syntax writes it: bool, int[0..10], '
                                  'enum("a", "b")')
    value: bool | int | str


class StackFrame(_Out):
    graph: str
    on_success: str | None
    on_failure: str | None
    variables: list[VariableOut] = Field(
        default_factory=list, description="The frame's parameters, then its locals")


class BreakpointOut(_Out):
    graph: str
    node: str
    condition: str | None = Field(None, description="Stops only where this bool expression "
                                                    "over the graph's variables holds")


class Forced(_Out):
    graph: str
    node: str
    outcome: str


class RunResultOut(_Out):
    """How a run ended (spec section 6), with the scene's goal if it has one; as the
    trace's final record has it, ``error`` and ``goal`` only if there."""

    model_config = ConfigDict(extra="allow")
    result: str
    steps: int
    error: str | None = Field(None, exclude_if=lambda v: v is None)
    goal: bool | None = Field(None, exclude_if=lambda v: v is None)


class Pose2D(_Out):
    x: float
    y: float
    yaw: float


class DetectionOut(_Out):
    """One thing the head camera's point cloud showed."""

    model_config = ConfigDict(extra="allow", json_schema_serialization_defaults_required=True)
    name: str
    shape: str
    role: str
    pixels: int
    bbox: list[float] | None = Field(None, description="u0, v0, u1, v1 in image pixels")
    size: list[float] | None = None
    color: list[float] | None = None
    position: list[float] | None = None
    yaw: float | None = None
    points: list[list[float]] | None = Field(None, description=(
        "some of its points in the world (x, y, z), for a viewer to draw its cluster"))


class WorldOut(_Out):
    """What the world reports of itself: the simulated PR2 its base, head, hands and
    last detections; the dry world its configuration."""

    model_config = ConfigDict(extra="allow", json_schema_serialization_defaults_required=True)
    base: Pose2D | None = None
    head: dict[str, float] | None = None
    holding: dict[str, str | None] | None = None
    detections: list[DetectionOut] | None = None
    matched: dict[str, str] | None = None
    similarity: dict[str, float] | None = Field(None, description=(
        "each matched landmark's similarity to the object it was matched to"))
    found: list[str] | None = Field(None, description=(
        "the objects of the last look that fit the last Detect (or the object clicked), "
        "the one found first"))
    sim_time: float | None = None
    speed: float | None = Field(None, description=(
        "simulated seconds a wall second the session is held to; none: as fast as it can"))
    config: Any = None


class RunStep(_Out):
    type: str
    params: dict[str, Any]


class Demonstrating(_Out):
    side: str
    poses: int


class TeachingOut(_Out):
    """The teaching part: a run being recorded, an action being demonstrated."""

    recording: bool = False
    run: list[RunStep] = Field(default_factory=list)
    demonstrating: Demonstrating | None = None


class SessionState(_Out):
    graph: str | None = None
    node: str | None = None
    kind: str | None = Field(None, description="The kind of the node the run is at")
    stack: list[StackFrame] = Field(default_factory=list)
    steps: int = 0
    running: bool = False
    result: RunResultOut | None = None
    breakpoints: list[BreakpointOut] = Field(default_factory=list)
    forced: list[Forced] = Field(default_factory=list)
    world: WorldOut = Field(default_factory=WorldOut)
    teach: TeachingOut | None = Field(None, description="In a sim session: what is being "
                                      "taught (a teaching session has only this and world)")
    error: str | None = Field(None, exclude_if=lambda v: v is None,
                              description="The session broke: why (only then there)")


class TeachReport(WorldOut, TeachingOut):
    """What a teaching command answers with: the world's report and the teaching part,
    side by side."""


_TEACH_KEYS = frozenset(TeachingOut.model_fields)


def session_state(raw: dict[str, Any]) -> SessionState:
    """The typed state of what a session reports (a teaching session's report, the
    world's and the teacher's keys side by side, is split into world and teach)."""
    if "graph" in raw or "error" in raw:
        return SessionState.model_validate(raw)
    world = {k: v for k, v in raw.items() if k not in _TEACH_KEYS}
    teach = {k: v for k, v in raw.items() if k in _TEACH_KEYS}
    return SessionState(world=WorldOut.model_validate(world),
                        teach=TeachingOut.model_validate(teach))


def state_json(raw: dict[str, Any]) -> dict[str, Any]:
    """A state for the wire: checked against the model, and plain JSON."""
    return session_state(raw).model_dump(mode="json")
