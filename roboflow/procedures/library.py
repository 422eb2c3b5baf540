"""The procedure library: instantiated procedures shared by programs.

Three kinds of entries, one JSON file each under a library directory:

- ``actions/NAME.json``: a demonstrated manipulation: the landmarks (descriptors
  of the objects it was demonstrated on, as perception measured them) and a
  sparse sequence of end-effector poses, each relative to a landmark or to the
  robot base, with the gripper state and the joint values seen at
  demonstration time (the IK seed);
- ``locations/NAME.json``: a base pose (x, y, yaw) for Navigate;
- ``head_poses/NAME.json``: pan and tilt for LookAt.

``check_library`` reports the parameters of a program that name entries the
library does not have (``roboflow check --library DIR``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from roboflow.atomic import atomic_write_text
from roboflow.jsonfile import JsonFileError, first_error, read_json
from roboflow.lang import EnumType, Op, Problem, Program, VarRef
from roboflow.names import Name, check_name

from .criteria import Criteria

Vec3 = tuple[float, float, float]
Unit = Annotated[float, Field(ge=0.0, le=1.0)]


class _Entry(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Landmark(_Entry):
    """What an object looked like when the action was demonstrated on it."""

    name: str
    shape: str
    size: Vec3
    color: tuple[Unit, Unit, Unit]
    inside: bool = Field(False, description="it stood inside a container")
    yaw: float | None = Field(None, description=(
        "rad: the yaw of the landmark's frame relative to the robot when demonstrated "
        "(null: the robot's own orientation)"))


class ActionPose(_Entry):
    """One key pose of the end effector."""

    frame: str = Field(description="'base', or the name of one of the action's landmarks")
    position: Vec3
    orientation: tuple[float, float, float, float] = Field(description="quaternion x, y, z, w")
    gripper: Literal["open", "closed"]
    seed: tuple[float, ...] = Field(description="the arm's 7 joint values when demonstrated")


class Effect(_Entry):
    """What the action did to a landmark when it was demonstrated: after acting, the
    robot looks again and expects the same (a post-condition)."""

    landmark: str = Field(description="the landmark the hand took and let go")
    frame: str = Field(description="the landmark in whose frame the hand let it go")
    top: Vec3 = Field(description="m: the top centre of what stood there after, in that frame")
    inside: bool = Field(False, description="it ended inside a container")


class Action(_Entry):
    name: Name
    arm: Literal["r", "l"] = "r"
    description: str = ""
    landmarks: tuple[Landmark, ...] = ()
    poses: tuple[ActionPose, ...]
    effects: tuple[Effect, ...] = Field((), description=(
        "where the landmarks it moved ended when demonstrated (none: nothing checked)"))
    holding: bool | None = Field(None, description=(
        "whether the hand ended holding something (null: not checked)"))
    criteria: dict[str, Criteria] = Field(default_factory=dict, description=(
        "by landmark: how it picks its object unless a Manipulate says otherwise (the "
        "relations that held when demonstrated, kept by the teacher)"))

    @model_validator(mode="after")
    def _criteria_of_landmarks(self) -> Action:
        unknown = sorted(set(self.criteria) - {lm.name for lm in self.landmarks})
        if unknown:
            raise ValueError(f"criteria for {', '.join(unknown)}, which are not landmarks of "
                             f"the action (it has: "
                             f"{', '.join(lm.name for lm in self.landmarks) or 'none'})")
        for lm, crit in self.criteria.items():
            for conj in crit.where:
                for r in conj:
                    if isinstance(r.to, str) and r.to not in {m.name for m in self.landmarks}:
                        raise ValueError(f"criteria of {lm}: '{r.to}' is not a landmark of "
                                         f"the action")
        return self


class Location(_Entry):
    name: Name
    x: float
    y: float
    yaw: float = 0.0


class HeadPose(_Entry):
    name: Name
    pan: float
    tilt: float


Entry = Action | Location | HeadPose
"""Any library entry."""

KINDS: dict[str, type[Entry]] = {
    "actions": Action, "locations": Location, "head_poses": HeadPose,
}


class LibraryError(ValueError):
    """A library entry that cannot be read: says which file and what is wrong."""


@dataclass
class Library:
    """Actions, locations and head poses by name."""

    actions: dict[str, Action] = field(default_factory=dict)
    locations: dict[str, Location] = field(default_factory=dict)
    head_poses: dict[str, HeadPose] = field(default_factory=dict)

    @classmethod
    def load(cls, directory: Path) -> Library:
        """Read every entry of a library directory (missing folders are empty)."""
        lib = cls()
        for kind, model in KINDS.items():
            folder = directory / kind
            if not folder.is_dir():
                continue
            for path in sorted(folder.glob("*.json")):
                try:
                    entry = model.model_validate(read_json(path))
                except JsonFileError as exc:
                    raise LibraryError(str(exc)) from None
                except ValidationError as exc:
                    raise LibraryError(f"{path}: {first_error(exc)}") from None
                if getattr(entry, "name", None) != path.stem:
                    raise LibraryError(f"{path}: its name must be '{path.stem}', like the file")
                getattr(lib, kind)[path.stem] = entry
        return lib

    def save(self, directory: Path, entry: Action | Location | HeadPose) -> Path:
        """Write one entry atomically (keeping the previous file as NAME.json.bak)."""
        kind = {Action: "actions", Location: "locations", HeadPose: "head_poses"}[type(entry)]
        folder = directory / kind
        path = folder / f"{check_name(entry.name, 'library entry name')}.json"
        folder.mkdir(parents=True, exist_ok=True)
        if path.exists():
            atomic_write_text(path.with_suffix(".json.bak"), path.read_text(encoding="utf-8"))
        # an action with no criteria is written as before there were any
        plain = {"criteria"} if isinstance(entry, Action) and not entry.criteria else None
        atomic_write_text(path, json.dumps(entry.model_dump(mode="json", exclude=plain),
                                           indent=2) + "\n")
        getattr(self, kind)[entry.name] = entry
        return path


def check_library(program: Program, library: Library, where: str) -> list[Problem]:
    """E010 problems for actions, locations and head poses the library lacks."""
    wanted = (("Manipulate", "action", library.actions, "action"),
              ("Navigate", "location", library.locations, "location"),
              ("LookAt", "pose", library.head_poses, "head pose"))
    out = []
    for g in program.graphs:
        types = {v.name: v.type for v in g.variables()}
        for nid, node in g.nodes:
            if not isinstance(node, Op):
                continue
            for otype, param, entries, what in wanted:
                value = node.operation.params.get(param)
                if node.operation.type != otype:
                    continue
                # $x: each symbol of its enum must be in the library
                t = types.get(value.name) if isinstance(value, VarRef) else None
                values = list(t.symbols) if isinstance(t, EnumType) else [value]
                for v in values:
                    if isinstance(v, str) and v not in entries:
                        known = ", ".join(sorted(entries)) or "none"
                        via = f" (a value of ${value.name})" if isinstance(value, VarRef) else ""
                        out.append(Problem(
                            "E010",
                            f"node '{nid}' uses {what} '{v}'{via}, which the library {where} "
                            f"does not have (it has: {known}): demonstrate it or pick another",
                            graph=g.id, node=nid,
                        ))
            action = library.actions.get(str(node.operation.params.get("action"))) \
                if node.operation.type == "Manipulate" else None
            if action is not None:
                out += _criteria_problems(g.id, nid, node.operation.params.get("criteria"), action)
    return out


def _criteria_problems(gid: str, nid: str, criteria: object, action: Action) -> list[Problem]:
    """E010 for selection criteria of landmarks the action does not have, or that
    relate to one it does not have."""
    if not isinstance(criteria, Mapping):
        return []
    names = [lm.name for lm in action.landmarks]
    named = list(criteria)
    for c in criteria.values():
        if isinstance(c, Mapping):
            named += [r["to"] for conj in c.get("where") or () for r in conj
                      if isinstance(r, Mapping) and isinstance(r.get("to"), str)]
    has = ", ".join(names) or "none"
    return [Problem("E010", f"node '{nid}' gives criteria for landmark '{n}', which action "
                            f"'{action.name}' does not have (it has: {has})",
                    graph=gid, node=nid)
            for n in dict.fromkeys(named) if n not in names]
