"""What an arm may not run into: the PR2's collision model and the planning scene.

Collision checking is Pinocchio's geometry model of the PR2 (the URDF's
collision meshes, each turned into its convex hull, checked by coal) placed
by forward kinematics of the whole robot, against a planning scene made of
what the robot knows and nothing else (the simulated robot knows only what its
sensors tell it):

- the static map: tables, walls and drawer cabinets' carcasses, from the
  scene's description, as the robot's map has them (:func:`known_map`);
- what perception saw (:func:`perceived`): each cluster as its oriented box, a
  round one as a cylinder, an open-topped one as a floor and four walls, and a
  cabinet's drawer where its seen handle says it is;
- what the hand holds, attached to the hand (:class:`Attached`).

Of the robot itself, the arm is checked against the base, the torso, the head
and the other arm. Pairs that touch in the robot's resting posture (the
shoulder against the torso it hangs on, say) are left out, as MoveIt's setup
assistant leaves out the pairs in collision in the default pose.

Only the hand may touch the things an action is demonstrated on (its
landmarks, ``touchable``): a grasp closes the fingers around one (and touches
only that one: :meth:`.arm_plan.Planner.checker`'s ``only``), a push sweeps
it. The rest of the arm touches nothing. The arm and what it holds keep a
margin of ``MARGIN`` from everything, so that a path keeps clear of what
perception measured within its noise; the hand, which works close to things,
``HAND_MARGIN``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

import coal
import numpy as np
import pinocchio as pin

from .assets import pr2_planar_urdf
from .bodies import Solid, cabinet_solid, table_solid, wall_solid
from .furniture import drawer_at, stands_in
from .kinematics import arm_joint_names, configuration, full_model
from .perception import Detection
from .robot import GRIPPER_CLOSED, GRIPPER_OPEN, TUCKED
from .scene import Scene

Angles = Sequence[float] | np.ndarray

MARGIN = 0.01  # m kept between the arm (and what it holds) and anything else
HAND_MARGIN = 0.005  # m for the hand: it works close to things (a handle by its cabinet)
CONTAINER_WALL = 0.015  # m: the walls of an open-topped cluster, as the planner takes them


@dataclass(frozen=True)
class Thing:
    """A named shape of the planning scene at a pose in the world."""

    name: str
    geometry: coal.CollisionGeometry
    pose: pin.SE3
    moves_with: str = ""  # what it goes along with: a drawer and what is in it, its handle

    def of(self, names: Iterable[str]) -> bool:
        """Whether this is (part of) one of ``names``, or goes along with one."""
        names = set(names)
        return self.name.split(":")[0] in names or self.moves_with in names


@dataclass(frozen=True)
class Attached:
    """A held thing: its shape and its pose in the frame of the arm's wrist roll
    joint (the hand), as grasped."""

    name: str
    geometry: coal.CollisionGeometry
    in_hand: pin.SE3


def _yawed(position: Sequence[float], yaw: float) -> pin.SE3:
    return pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, yaw), np.asarray(position, dtype=float))


def _solid_things(name: str, solid: Solid) -> list[Thing]:
    frame = _yawed(solid.position, solid.yaw)
    return [Thing(f"{name}:{k}", coal.Box(*(2 * np.asarray(half))),
                  frame * pin.SE3(np.eye(3), np.asarray(offset, dtype=float)))
            for k, (half, offset) in enumerate(solid.boxes)]


def known_map(scene: Scene) -> list[Thing]:
    """The static map: what the robot's map holds of the place. Containers and the
    objects are not in it (they move, and are seen); nor are a cabinet's drawer
    and handle, which slide."""
    out: list[Thing] = []
    for t in scene.tables:
        out += _solid_things(t.name, table_solid(t))
    for i, w in enumerate(scene.walls):
        out += _solid_things(f"wall{i + 1}", wall_solid(w))
    for d in scene.drawers:
        out += _solid_things(d.name, cabinet_solid(d))
    return out


def perceived(scene: Scene, detections: Sequence[Detection]) -> list[Thing]:
    """What perception tells of the place: each cabinet's drawer where its seen
    handle says it is, and the clusters (:func:`seen`).

    The map knows a drawer's shape and that it slides; how far it is out, the
    handle tells. A drawer whose handle is not in view is left out. The drawer,
    every handle seen on it and what stands in it go along together: their
    ``moves_with`` is the drawer's name (``cabinet_drawer``), the drawer's boxes
    are named after it, and a hand that holds one of its handles takes them all
    with it (:func:`together`)."""
    out: list[Thing] = []
    drawers: list[tuple[str, Solid]] = []
    handles = [d for d in detections if d.role == "handle"]
    for spec in scene.drawers:
        placed = next((s for h in handles if (s := drawer_at(spec, h.position)) is not None),
                      None)
        if placed is not None:
            group = f"{spec.name}_drawer"
            drawers.append((group, placed))
            out += [replace(t, moves_with=group) for t in _solid_things(group, placed)]
    for thing, d in _seen(detections):
        owner = next((group for group, solid in drawers
                      if stands_in(solid, d.position)
                      or d.role == "handle" and _fits(scene, group, d)), "")
        out.append(replace(thing, moves_with=owner))
    return out


def _fits(scene: Scene, group: str, handle: Detection) -> bool:
    """Whether ``handle`` is a handle of the drawer named ``group``."""
    return any(f"{spec.name}_drawer" == group and drawer_at(spec, handle.position) is not None
               for spec in scene.drawers)


def together(things: Sequence[Thing], names: Iterable[str]) -> set[str]:
    """``names`` and what goes along with the things of those names (a handle's
    drawer, and what stands in it)."""
    names = set(names)
    return names | {t.moves_with for t in things if t.moves_with and t.name.split(":")[0] in names}


def _seen(detections: Iterable[Detection]) -> list[tuple[Thing, Detection]]:
    """The perceived clusters as solids: an oriented box, a cylinder when round, an
    open box (floor and walls) when open-topped. A handle is one too: the hand
    taking it may touch it (it is the action's landmark), the arm on its way
    past may not."""
    out: list[tuple[Thing, Detection]] = []
    for d in detections:
        sx, sy, sz = d.size
        frame = _yawed(d.position, d.yaw)
        if d.role == "container":
            w = CONTAINER_WALL
            parts = [((sx, sy, w), (0.0, 0.0, -sz / 2 + w / 2)),
                     ((w, sy, sz), (-sx / 2 + w / 2, 0.0, 0.0)),
                     ((w, sy, sz), (sx / 2 - w / 2, 0.0, 0.0)),
                     ((sx, w, sz), (0.0, -sy / 2 + w / 2, 0.0)),
                     ((sx, w, sz), (0.0, sy / 2 - w / 2, 0.0))]
            out += [(Thing(f"{d.name}:{k}", coal.Box(*size),
                           frame * pin.SE3(np.eye(3), np.array(offset))), d)
                    for k, (size, offset) in enumerate(parts)]
        elif d.shape == "cylinder":
            out.append((Thing(d.name, coal.Cylinder(max(sx, sy) / 2, sz), frame), d))
        else:
            out.append((Thing(d.name, coal.Box(sx, sy, sz), frame), d))
    return out


def solid_of(d: Detection) -> coal.CollisionGeometry:
    """A detection's shape alone (held things, attached to the hand)."""
    sx, sy, sz = d.size
    return coal.Cylinder(max(sx, sy) / 2, sz) if d.shape == "cylinder" \
        else coal.Box(sx, sy, sz)


@lru_cache(maxsize=1)
def robot_geometry() -> pin.GeometryModel:
    """The PR2's collision geometry, each mesh as its convex hull (coal's GJK on
    hulls of a few dozen vertices is several times faster than on triangle
    soups, and the hull of a link is what a margin wraps anyway)."""
    model = full_model()
    geom = pin.buildGeomFromUrdf(model, str(pr2_planar_urdf()), pin.COLLISION)
    for obj in geom.geometryObjects:
        if isinstance(obj.geometry, coal.BVHModelBase):
            obj.geometry.buildConvexHull(True, "Qt")
            obj.geometry = obj.geometry.convex
    return geom


def _arm_links(side: str) -> set[str]:
    names = set(arm_joint_names(side)) | {f"{side}_gripper_l_finger_joint",
                                          f"{side}_gripper_r_finger_joint"}
    model, geom = full_model(), robot_geometry()
    return {o.name for o in geom.geometryObjects if model.names[o.parentJoint] in names}


def _hand_links(side: str) -> set[str]:
    return {n for n in _arm_links(side) if "gripper" in n}


SHOULDER = ("shoulder_pan", "shoulder_lift")  # the links the arm hangs on: never checked


@lru_cache(maxsize=8)
def _self_pairs(side: str, torso: float) -> tuple[tuple[str, str], ...]:
    """The arm-against-body pairs to check: every link of the arm past the
    shoulder against every link of the robot that is not of this arm, less the
    pairs already touching with both arms tucked (at torso height ``torso``), the
    grippers open or shut."""
    model, geom = full_model(), robot_geometry()
    arm = _arm_links(side)
    moving = sorted(n for n in arm if not any(s in n for s in SHOULDER))
    body = sorted(o.name for o in geom.geometryObjects if o.name not in arm)
    pairs = [(a, b) for a in moving for b in body]
    g = geom.copy()
    for a, b in pairs:
        g.addCollisionPair(pin.CollisionPair(g.getGeometryId(a), g.getGeometryId(b)))
    data, gdata = model.createData(), g.createData()
    touching: set[int] = set()
    for opening in (GRIPPER_OPEN, GRIPPER_CLOSED):
        resting = {"torso_lift_joint": torso}
        for s in "rl":
            resting.update(zip(arm_joint_names(s), TUCKED[s], strict=True))
            resting.update({f"{s}_gripper_{f}_finger_joint": opening for f in "lr"})
        pin.computeCollisions(model, data, g, gdata, configuration(resting), False)
        touching |= {k for k, r in enumerate(gdata.collisionResults) if r.isCollision()}
    return tuple(pair for k, pair in enumerate(pairs) if k not in touching)


class ArmCollision:
    """Collision checking of one arm, in one planning scene, with the rest of the
    robot standing as it is (``posture``: the whole robot's joint angles, this
    arm's included; only this arm's are replaced by what is checked). The held
    thing is checked against the scene (but for ``touchable`` things) and the
    robot's body. A broad phase (coal's dynamic AABB tree) picks the pairs worth
    a narrow check: a fifth of the time of checking every pair (measured)."""

    def __init__(self, side: str, posture: Mapping[str, float], things: Sequence[Thing],
                 touchable: Iterable[str] = (), held: Attached | None = None) -> None:
        model = full_model()
        self.side = side
        self.model, self.data = model, model.createData()
        geom = robot_geometry().copy()
        arm, hand = _arm_links(side), _hand_links(side)
        touch = set(touchable)
        scene_ids = []
        for t in things:
            scene_ids.append((t.name, geom.addGeometryObject(
                pin.GeometryObject(t.name, 0, t.pose, t.geometry))))
        pairs: list[tuple[int, int]] = []
        margins: list[float] = []
        for link in arm:
            li = geom.getGeometryId(link)
            for name, ti in scene_ids:
                if not (link in hand and name.split(":")[0] in touch):
                    pairs.append((li, ti))
                    margins.append(HAND_MARGIN if link in hand else MARGIN)
        selfs = [(geom.getGeometryId(a), geom.getGeometryId(b))
                 for a, b in _self_pairs(side, round(posture.get("torso_lift_joint", 0.0), 3))]
        if held is not None:
            wrist = model.getJointId(f"{side}_wrist_roll_joint")
            hi = geom.addGeometryObject(pin.GeometryObject(held.name, wrist, held.in_hand,
                                                           held.geometry))
            others = [geom.getGeometryId(o.name) for o in robot_geometry().geometryObjects
                      if o.name not in hand]
            held_pairs = [(hi, ti) for name, ti in scene_ids if name.split(":")[0] not in touch]
            pairs += held_pairs + [(hi, oi) for oi in others]
            margins += [MARGIN] * len(held_pairs) + [0.0] * len(others)
        for a, b in pairs + selfs:
            geom.addCollisionPair(pin.CollisionPair(a, b))
        self.geom, self.gdata = geom, geom.createData()
        # the robot's own links without a margin (the upper arm passes within a
        # few millimetres of the torso in half of all postures)
        margins += [0.0] * len(selfs)
        for request, margin in zip(self.gdata.collisionRequests, margins, strict=True):
            request.security_margin = margin
        self._q = configuration(posture)
        joints = [model.joints[model.getJointId(n)] for n in arm_joint_names(side)]
        self._slots = [(j.idx_q, j.nq == 2) for j in joints]
        self._wrist = model.getJointId(f"{side}_wrist_roll_joint")
        self._broadphase = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            model, self.geom, self.gdata)
        self.checks = 0

    def _set(self, theta: Angles) -> np.ndarray:
        q = self._q
        for (idx, continuous), v in zip(self._slots, theta, strict=True):
            if continuous:
                q[idx], q[idx + 1] = math.cos(v), math.sin(v)
            else:
                q[idx] = v
        return q

    def collides(self, theta: Angles) -> bool:
        """Whether the arm at joint angles ``theta`` touches anything it may not."""
        self.checks += 1
        return bool(pin.computeCollisions(self.model, self.data, self._broadphase,
                                          self._set(theta), True))

    def hand(self, theta: Angles) -> pin.SE3:
        """Where the hand is (the wrist roll joint's frame, what a held thing is
        attached to) in the world, at ``theta``."""
        pin.forwardKinematics(self.model, self.data, self._set(theta))
        return self.data.oMi[self._wrist].copy()

    def contact(self, theta: Angles) -> tuple[str, str] | None:
        """The first pair in contact at ``theta``, by name (arm link, other), or None:
        what a reason says was in the way. (Pair by pair, without the broad phase
        :meth:`collides` uses: it is for messages, not for search.)"""
        if not pin.computeCollisions(self.model, self.data, self.geom, self.gdata,
                                     self._set(theta), True):
            return None
        for pair, result in zip(self.geom.collisionPairs, self.gdata.collisionResults,
                                strict=True):
            if result.isCollision():
                objs = self.geom.geometryObjects
                return _name(objs[pair.first].name), _name(objs[pair.second].name)
        return None


def _name(geometry: str) -> str:
    """A link's or thing's name as a user reads it: ``r_forearm_link`` for the
    mesh ``r_forearm_link_0``, ``table1`` for the box ``table1:3``."""
    name = geometry.split(":")[0]
    return name[:-2] if name.endswith("_0") else name
