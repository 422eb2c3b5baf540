"""What the editor's 3D view draws of a simulated place, and the frames that move it.

The view shows the place as the simulator has it, for the user: this is the
world's state, not the robot's knowledge (perception never reads it). The PR2 is
drawn in the browser from the simulator's own URDF and meshes (served by the
server, :func:`robot_urdf`), so a frame carries only its joint positions, in
:func:`joint_names` order, the planar base among them. Every other body is
described once by its visual shapes (:func:`scene_model`): boxes, cylinders and
spheres with their colours and frames, a cup by its size. A frame carries the
poses of the links that can move: those of bodies with mass or with joints.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .assets import pr2_planar_urdf, pr2_source_urdf
from .bullet import p
from .cups import BOTTOM_RATIO

if TYPE_CHECKING:
    from .simulation import Simulation

FRAME_RATE = 30.0
"""Frames a second streamed to viewers while the robot moves (wall time)."""
PREVIEW_EVERY = 4
"""Physics steps (at 120 Hz) between the frames of a preview: 30 a simulated second."""
_GEOMETRY = {p.GEOM_BOX: "box", p.GEOM_SPHERE: "sphere", p.GEOM_CYLINDER: "cylinder",
             p.GEOM_CAPSULE: "capsule", p.GEOM_MESH: "mesh"}


def meshes_root() -> Path:
    """The directory the robot's meshes are served from (example-robot-data's robots)."""
    return pr2_source_urdf().parents[2]


@lru_cache(maxsize=1)
def robot_urdf() -> str:
    """The URDF the simulator loads, its mesh paths made relative to
    :func:`meshes_root` under ``meshes/``, for a browser's URDF loader."""
    root = str(meshes_root())
    text = pr2_planar_urdf().read_text(encoding="utf-8")
    return re.sub(r'filename="' + re.escape(root) + r'/', 'filename="meshes/', text)


def joint_names(sim: Simulation) -> list[str]:
    """The robot's moving joints, in the order of a frame's ``joints``."""
    return list(sim.robot.joint)


def _round(values: Any, digits: int = 5) -> list[float]:
    return [round(float(v), digits) for v in values]


def _moving(sim: Simulation) -> list[tuple[int, int]]:
    """(body, link) of every link that can move: a body with mass, or a jointed link."""
    out: list[tuple[int, int]] = []
    c = sim.client
    for body in sim.bodies.values():
        if p.getDynamicsInfo(body.id, -1, physicsClientId=c)[0] > 0:
            out.append((body.id, -1))
        out += [(body.id, j) for j in range(p.getNumJoints(body.id, physicsClientId=c))]
    return out


def _pose(sim: Simulation, body: int, link: int) -> list[float]:
    c = sim.client
    pos, orn = (p.getBasePositionAndOrientation(body, physicsClientId=c) if link < 0
                else p.getLinkState(body, link, physicsClientId=c)[:2])
    return _round([*pos, *orn])


def scene_model(sim: Simulation) -> dict[str, Any]:
    """The place's bodies for the 3D view, the robot's joint names and the floor."""
    c = sim.client
    by_id = {b.id: b for b in sim.bodies.values()}
    visuals: list[dict[str, Any]] = []
    seen = {b.id for b in sim.bodies.values()} | {sim.floor.id, sim.robot.id}
    others = [p.getBodyUniqueId(i, physicsClientId=c) for i in range(p.getNumBodies(
        physicsClientId=c))]
    for body in [*by_id, *(b for b in others if b not in seen)]:
        named = by_id.get(body)
        for shape in p.getVisualShapeData(body, physicsClientId=c):
            _, link, geom, dims, mesh, lpos, lorn, rgba = shape[:8]
            kind = _GEOMETRY.get(geom, "mesh")
            v: dict[str, Any] = {
                "body": body, "link": link, "name": named.name if named else None,
                "role": named.role if named else "scenery", "geometry": kind,
                "size": _round(dims), "color": _round(rgba, 3), "local": _round([*lpos, *lorn]),
            }
            if kind == "mesh":
                if named is None or not named.nests:
                    continue  # a mesh of vertices (the floor): drawn by the view itself
                d, _, h = named.size
                v.update(geometry="cup", size=_round([d, BOTTOM_RATIO * d, h]))
            visuals.append(v)
    links = {f"{b}:{k}" for b, k in _moving(sim)}
    poses = {f"{v['body']}:{v['link']}": _pose(sim, v["body"], v["link"]) for v in visuals}
    return {
        "joints": joint_names(sim),
        "floor": _round(sim.scene.floor),
        "visuals": visuals,
        "poses": poses,
        "moving": sorted(links),
        "frame": frame(sim),
    }


def frame(sim: Simulation) -> dict[str, Any]:
    """The robot's joint positions and the poses of the links that can move, now."""
    joints = sim.robot.positions([sim.robot.joint[n] for n in sim.robot.joint])
    return {"t": round(sim.time, 4), "joints": _round(joints),
            "links": {f"{b}:{k}": _pose(sim, b, k) for b, k in _moving(sim)}}


class Throttle:
    """Calls ``send`` with a fresh frame at most :data:`FRAME_RATE` times a wall
    second, when the simulation steps (:attr:`Simulation.on_frame`)."""

    def __init__(self, sim: Simulation, send: Callable[[dict[str, Any]], None],
                 rate: float = FRAME_RATE) -> None:
        self.sim = sim
        self.send = send
        self.period = 1.0 / rate
        self.last = 0.0

    def __call__(self) -> None:
        now = time.monotonic()
        if now - self.last >= self.period:
            self.last = now
            self.send(frame(self.sim))


class Pace:
    """Holds a simulation to at most ``speed`` simulated seconds a wall second, for
    someone watching it (1: the real PR2's pace; unpaced, the physics here runs 5
    to 30 times faster than that, and a watcher sees an arm's motion in a few
    frames). Wall time in which the physics does not step (the robot plans or
    looks) is not made up for afterwards: after a gap of more than :attr:`GAP`
    the count starts again. Called after each step (``Simulation.pacer``)."""

    GAP = 0.1  # s of wall time without a step that start the count again

    def __init__(self, sim: Simulation, speed: float) -> None:
        if not speed > 0:
            raise ValueError(f"a speed is more than 0 simulated seconds a second, not {speed}")
        self.sim = sim
        self.speed = speed
        self.wall0 = self.sim0 = self.last = 0.0

    def __call__(self) -> None:
        now = time.monotonic()
        if now - self.last > self.GAP:
            self.wall0, self.sim0 = now, self.sim.time
        ahead = (self.sim.time - self.sim0) / self.speed - (now - self.wall0)
        if ahead > 0.002:  # sleep in slices of a few steps, not after each
            time.sleep(ahead)
            now = time.monotonic()
        self.last = now
