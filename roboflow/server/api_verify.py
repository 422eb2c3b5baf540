"""The route that checks a program over every outcome (issue 19): ``roboflow
verify`` for the editor's Check panel. The exploration is the language's
(:func:`roboflow.lang.verify`); this adapts it to HTTP, with a bound on the
states a request may explore."""

from __future__ import annotations

import asyncio
from typing import Any, Literal

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field

from roboflow.lang import DEFAULT_MAX_DEPTH, PropertyError, parse_property, verify
from roboflow.lang.properties import read_properties
from roboflow.names import NAME_PATTERN
from roboflow.procedures import REGISTRY

from .api_sessions import checked_program
from .deps import StoreDep
from .errors import ApiError, problem_responses

router = APIRouter(prefix="/api/verify", tags=["programs"])

MAX_STATES = 1_000_000  # a request explores at most this many states (a few seconds)


class VerifyIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    program: str | None = Field(None, pattern=NAME_PATTERN, description="A saved program's name")
    inline: dict[str, Any] | None = Field(None, description="Or a program file document")
    properties: list[str] | None = Field(
        None, max_length=100, description="The properties to check; left out: those the "
        "program file keeps in metadata.properties")
    checks: bool = Field(True, description="Also run the built-in checks (reachable, "
                                           "success, livelock, error)")
    max_depth: int = Field(DEFAULT_MAX_DEPTH, ge=1, le=1000)
    max_states: int = Field(200_000, ge=1, le=MAX_STATES)


class StepOut(BaseModel):
    graph: str
    node: str
    kind: str
    outcome: str | None


class ViolationOut(BaseModel):
    check: Literal["reachable", "success", "livelock", "error", "property", "limit"]
    property: str | None
    message: str
    outcomes: dict[str, list[str]] = Field(
        description='The counterexample as a dry-world outcomes file ("graph.node" -> '
                    "outcomes in turn)")
    path: list[StepOut] = Field(description="Its steps, from the start")
    result: str | None = Field(description="How that run ends: success, failure, error; "
                                           "none for a check no run shows")


class VerdictOut(BaseModel):
    check: str
    property: str | None = None
    holds: bool


class VerifyOut(BaseModel):
    program: str
    holds: bool
    complete: bool = Field(description="False when the states ran past max_states")
    states: int
    transitions: int
    seconds: float
    verdicts: list[VerdictOut]
    violations: list[ViolationOut]


@router.post("", response_model=VerifyOut, summary="Check a program over every outcome",
             responses=problem_responses(404, 413, 422))
async def verify_program(body: VerifyIn, store: StoreDep) -> VerifyOut:
    """Explore every run the dry world allows (each Op may take any of its outcomes)
    and check the built-in checks and the properties; each violation comes with
    its shortest counterexample, to replay in a dry or a simulated session."""
    checked, name = checked_program(store, body.program, body.inline)
    types = list(REGISTRY)
    if body.properties is None:
        props, unread = read_properties(checked.document.metadata, types)
        if unread:
            raise ApiError(422, f"{unread[0]}: fix that property, or remove it")
    else:
        props = []
        for i, text in enumerate(body.properties):
            try:
                props.append(parse_property(text, types))
            except PropertyError as exc:
                raise ApiError(422, f"properties[{i}]: {exc}") from None
    report = await asyncio.to_thread(verify, checked.program, REGISTRY, props,
                                     checks=body.checks, max_depth=body.max_depth,
                                     max_states=body.max_states)
    return VerifyOut(
        program=name, holds=report.holds, complete=report.complete, states=report.states,
        transitions=report.transitions, seconds=round(report.seconds, 4),
        verdicts=[VerdictOut(**v) for v in report.verdicts],
        violations=[ViolationOut(
            check=v.check, property=v.prop, message=v.message, outcomes=v.outcomes,
            path=[StepOut(graph=s.graph, node=s.node, kind=s.kind, outcome=s.outcome)
                  for s in v.path], result=v.result) for v in report.violations])
