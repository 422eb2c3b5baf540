"""Scenarios: the situations a program is evaluated in.

A scenario is a scene, a seed and what the run should come to, as in the
paper's Sec. IV-B: numbers of objects, other kinds of objects with the
similarity threshold changed, other configurations, objects that appear during
the run, blocked paths. A scenarios file is JSON::

    {"scenarios": [
      {"name": "five blocks", "scene": "blocks", "seed": 3,
       "vary": {"objects.0.count": 5}, "expect": {"result": "success", "goal": true}},
      {"name": "green blocks, loose threshold", "scene": "blocks", "seed": 1,
       "vary": {"objects.0.color": [0.1, 0.7, 0.2]}, "set": {"main.find.similarity": 0.5}}
    ]}

``vary`` changes the scene for that scenario (by dotted path, like
``objects.0.count``); ``set`` changes operation parameters (keyed by
``graph.node.param``, the way the paper's users turn the similarity knob);
``grasp_slip`` injects slipping grasps; ``max_steps`` bounds the run.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from roboflow.jsonfile import JsonFileError, first_error, read_json
from roboflow.lang import Op, Operation, Program, validate
from roboflow.procedures import REGISTRY


class ScenarioError(ValueError):
    """A scenarios file or a seed range that cannot be used; the message says why."""


class Expectation(BaseModel):
    model_config = ConfigDict(extra="forbid")

    result: Literal["success", "failure"] | None = None
    goal: bool | None = None


class Scenario(BaseModel):
    """One run to make: a scene, a seed, and what it should come to."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    scene: str = Field(min_length=1, description="a shipped scene's name or a .json path")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    expect: Expectation = Field(default_factory=Expectation)
    vary: dict[str, Any] = Field(default_factory=dict,
                                 description="scene values: dotted path -> value")
    set: dict[str, Any] = Field(default_factory=dict,
                                description="operation parameters: graph.node.param -> value")
    grasp_slip: float | None = Field(default=None, ge=0.0, le=1.0)
    perception_noise: str | None = Field(
        default=None, pattern=r"^(default|none|(10(\.0+)?|\d(\.\d+)?))$",
        description="the head camera's sensor model for this run: default, none, or a factor "
                    "of the default noise (0 to 10); the evaluation's when left out")
    max_steps: int = Field(default=1000, ge=1)


class ScenarioFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    description: str = ""
    scenarios: list[Scenario] = Field(min_length=1)


def load_scenarios(path: Path) -> list[Scenario]:
    """The scenarios of a file, with names made unique; ScenarioError says what to fix."""
    try:
        scenarios = ScenarioFile.model_validate(read_json(path)).scenarios
    except JsonFileError as exc:
        raise ScenarioError(str(exc)) from None
    except ValidationError as exc:
        raise ScenarioError(f"{path}: {first_error(exc)}") from None
    names = [s.name for s in scenarios]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ScenarioError(f"{path}: scenario names must differ; used twice: {', '.join(twice)}")
    return scenarios


_RANGE = re.compile(r"^\s*(-?\d+)\s*(?:\.\.\s*(-?\d+)\s*)?$")


def seed_scenarios(scene: str, seeds: str) -> list[Scenario]:
    """One scenario per seed of ``A..B`` (inclusive) or of a single ``N``."""
    return [Scenario(name=f"{scene} seed {s}", scene=scene, seed=s) for s in seed_range(seeds)]


def seed_range(seeds: str) -> range:
    """The seeds of ``A..B`` (inclusive) or of a single ``N``; a ScenarioError
    that says how to write it otherwise."""
    m = _RANGE.match(seeds)
    if m is None:
        raise ScenarioError(f"--seeds {seeds!r}: write a range A..B (like 1..20) or one seed")
    first = int(m.group(1))
    last = int(m.group(2)) if m.group(2) is not None else first
    if first < 0:
        raise ScenarioError(f"--seeds {seeds}: seeds are whole numbers from 0")
    if last < first:
        raise ScenarioError(f"--seeds {seeds}: the range ends before it starts")
    if last - first >= 100_000:
        raise ScenarioError(f"--seeds {seeds}: at most 100000 seeds at once")
    return range(first, last + 1)


def apply_settings(program: Program, settings: dict[str, Any]) -> Program:
    """``program`` with the operation parameters of ``settings`` changed.

    Each key is ``graph.node.param`` and must name an Op node of the program."""
    if not settings:
        return program
    changes: dict[tuple[str, str], dict[str, Any]] = {}
    for key, value in settings.items():
        parts = key.split(".")
        if len(parts) != 3:
            raise ScenarioError(f"set: {key!r}: write graph.node.param (like main.find.similarity)")
        changes.setdefault((parts[0], parts[1]), {})[parts[2]] = value
    graphs = []
    for g in program.graphs:
        nodes = []
        for nid, node in g.nodes:
            change = changes.pop((g.id, nid), None)
            if change is not None:
                if not isinstance(node, Op):
                    raise ScenarioError(f"set: {g.id}.{nid} is a {node.kind} node, not an Op")
                params = {**node.operation.params, **change}
                node = Op(Operation(node.operation.type, params), node.successors)
            nodes.append((nid, node))
        graphs.append(replace(g, nodes=tuple(nodes)))
    if changes:
        missing = ", ".join(f"{g}.{n}" for g, n in changes)
        raise ScenarioError(f"set: the program has no Op node {missing}")
    return Program(tuple(graphs))


def check_scenarios(program: Program, scenarios: list[Scenario]) -> None:
    """Every scenario's scene, ``vary`` and ``set`` checked before any run starts, so
    a typo is one clear error up front, not a failed run per scenario."""
    from roboflow.worlds.sim.scene import SceneError, load_scene, vary_scene

    scenes: dict[str, Any] = {}
    for s in scenarios:
        where = f"scenario '{s.name}'"
        try:
            if s.scene not in scenes:
                scenes[s.scene] = load_scene(s.scene)
            vary_scene(scenes[s.scene], s.vary)
        except SceneError as exc:
            raise ScenarioError(f"{where}: scene {exc}") from None
        try:
            changed = apply_settings(program, s.set)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        errors = [p for p in validate(changed, REGISTRY) if p.is_error]
        if errors:
            raise ScenarioError(f"{where}: set: {errors[0]}")
