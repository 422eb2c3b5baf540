"""A simulated world's whole state, kept and put back exactly: what a preview of an
operation needs (it plans and performs the operation, then leaves no trace).

PyBullet's ``saveState`` keeps every body's pose and velocity and the contact
caches, but not the motors' commands, the constraints or bodies added since
(a state with one body more cannot be restored at all; measured). So a
:class:`Checkpoint` keeps those itself: the robot's last motor command per
joint (:attr:`PR2.motors`), the grasps' constraints (by what they hold and
where), and the ids of the bodies there were. The Python side of each part
of the world (the world, its simulation, its robot and its camera) is copied
whole, but for the parts themselves and what never changes once built (the
library, the kinematic models): a field added later is kept without anyone
remembering to add it here, and :func:`state_hash` covers the same fields,
so a test can tell that nothing was left out.
"""

from __future__ import annotations

import copy
import hashlib
import io
import pickle
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import BaseModel

from .bullet import p
from .simulation import Grasp

if TYPE_CHECKING:
    from .world import SimWorld

_SKIP = {"on_progress", "on_frame", "pacer", "_wall_start", "_last_frame", "client"}
"""Fields that are the session's hooks, wall-clock times or the physics client's
number (which never changes), not the world's state."""


def _parts(world: SimWorld) -> list[Any]:
    """The objects whose fields are the world's Python state."""
    return [world, world.sim, world.sim.robot, world.camera]


def _shared(world: SimWorld) -> dict[int, Any]:
    """A deepcopy memo that keeps the parts and what never changes as they are."""
    sim = world.sim
    keep: list[Any] = [*_parts(world), world.library, sim.head, *sim.arms.values(),
                       sim.robot._gravity, world.camera.sensor]
    return {id(x): x for x in keep}


def _fields(world: SimWorld) -> list[dict[str, Any]]:
    return [{k: v for k, v in vars(part).items() if k not in _SKIP} for part in _parts(world)]


def _bodies(client: int) -> list[int]:
    return [p.getBodyUniqueId(i, physicsClientId=client)
            for i in range(p.getNumBodies(physicsClientId=client))]


def _grasp_key(side: str, g: Grasp) -> tuple[Any, ...]:
    return (side, g.constraint, g.body.id, g.link, g.offset, g.limit)


@dataclass
class Checkpoint:
    """What :func:`save` kept (see the module docstring)."""

    bullet: int
    bodies: list[int]
    fields: list[dict[str, Any]]
    grasps: set[tuple[Any, ...]]


def save(world: SimWorld) -> Checkpoint:
    """The world's state now."""
    sim = world.sim
    c = sim.client
    return Checkpoint(p.saveState(physicsClientId=c), _bodies(c),
                      copy.deepcopy(_fields(world), _shared(world)),
                      {_grasp_key(s, g) for s, g in sim.grasps.items()})


def restore(world: SimWorld, cp: Checkpoint) -> None:
    """Put the world back as :func:`save` found it; ``cp`` is used up."""
    sim = world.sim
    c = sim.client
    now = {_grasp_key(s, g) for s, g in sim.grasps.items()}
    for side, g in sim.grasps.items():  # constraints made since
        if _grasp_key(side, g) not in cp.grasps:
            p.removeConstraint(g.constraint, physicsClientId=c)
    kept = set(cp.bodies)
    for body in _bodies(c):  # objects that appeared since
        if body not in kept:
            p.removeBody(body, physicsClientId=c)
    p.restoreState(cp.bullet, physicsClientId=c)
    p.removeState(cp.bullet, physicsClientId=c)
    commanded = dict(sim.robot.motors)
    for part, saved in zip(_parts(world), cp.fields, strict=True):
        for name in [k for k in vars(part) if k not in saved and k not in _SKIP]:
            delattr(part, name)  # a field that came since (a cache filled on first use)
        vars(part).update(saved)
    for side, g in sim.grasps.items():  # constraints let go of since
        if _grasp_key(side, g) not in now:
            g.constraint = sim.constrain(sim.robot.id, sim.robot.palm[side], g.body.id, g.link,
                                         g.offset, g.limit)
    sim.robot.restore_motors([j for j, m in sim.robot.motors.items() if commanded.get(j) != m])


@contextmanager
def hypothetical(world: SimWorld) -> Iterator[None]:
    """Run what the block does, then put the world back as it was."""
    cp = save(world)
    try:
        yield
    finally:
        restore(world, cp)


def state_hash(world: SimWorld) -> str:
    """A digest of the world's whole state (:func:`state_parts`)."""
    h = hashlib.sha256()
    for name, part in state_parts(world).items():
        h.update(name.encode() + part)
    return h.hexdigest()


def state_parts(world: SimWorld) -> dict[str, bytes]:
    """The world's whole state, part by part, to compare: every body's pose and
    velocity, every joint's position and velocity, the constraints (what they
    join and where, not their ids), and each field a checkpoint keeps, of the
    world, the simulation, the robot (its motors' commands too) and the camera."""
    c = world.sim.client
    out: dict[str, bytes] = {}
    for body in _bodies(c):
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(body, physicsClientId=c)
        joints = [p.getJointState(body, j, physicsClientId=c)[:2]
                  for j in range(p.getNumJoints(body, physicsClientId=c))]
        out[f"body {body}"] = struct.pack(f"<{13 + 2 * len(joints)}d", *pos, *orn, *lin, *ang,
                                          *(x for q in joints for x in q))
    infos = [repr(p.getConstraintInfo(p.getConstraintUniqueId(i, physicsClientId=c),
                                      physicsClientId=c)[:11])
             for i in range(p.getNumConstraints(physicsClientId=c))]
    out["constraints"] = "\n".join(sorted(infos)).encode()
    shared = _shared(world)
    for part, fields in zip(_parts(world), _fields(world), strict=True):
        for name, value in fields.items():
            buf = io.BytesIO()
            _Fields(buf, shared).dump(value)
            out[f"{type(part).__name__}.{name}"] = buf.getvalue()
    return out


class _Fields(pickle.Pickler):
    """Pickles the parts' fields for :func:`state_hash`: a part, or what never
    changes, by its place in the memo; a grasp without its constraint's id (put
    back, a grasp's constraint is a new one that holds the same)."""

    def __init__(self, out: io.BytesIO, shared: dict[int, Any]) -> None:
        super().__init__(out, protocol=5)
        self.shared = {k: i for i, k in enumerate(shared)}

    def persistent_id(self, obj: Any) -> int | None:
        return self.shared.get(id(obj))

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, Grasp):
            return tuple, ((obj.body, obj.slips_at, obj.link, obj.offset, obj.limit),)
        if isinstance(obj, BaseModel):  # a model's field sets pickle in any order
            return str, (f"{type(obj).__name__}{obj.model_dump_json()}",)
        if isinstance(obj, (set, frozenset)):  # as their members come, sorted
            return tuple, (tuple(sorted(obj, key=repr)),)
        if isinstance(obj, np.ndarray):  # by value: a view and its copy pickle unalike
            return bytes, (f"{obj.dtype.str}{obj.shape}".encode()
                           + np.ascontiguousarray(obj).tobytes(),)
        return NotImplemented
