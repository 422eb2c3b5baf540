"""Building a scene's bodies in a PyBullet client: tables, shelves, walls, objects,
containers, drawer cabinets and obstacles, all from primitive shapes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .bullet import p
from .cups import CUP_ROLLING, CUP_SPINNING, cup_mesh
from .scene import Container, Drawer, Obstacle, Placed, Table, Wall

Box = tuple[tuple[float, float, float], tuple[float, float, float]]  # half extents, offset


@dataclass
class Body:
    """A body of the scene and what perception and goals need to know of it."""

    id: int
    name: str
    role: str  # "object", "container", "table", "drawer", "obstacle", "wall"
    shape: str = "box"
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: str = ""
    nests: bool = False  # a hollow cup: another of its kind nests in it


def _quat(yaw: float) -> Sequence[float]:
    quat: Sequence[float] = p.getQuaternionFromEuler((0.0, 0.0, yaw))
    return quat


def _tiles(box: Box, tile: float = 1.0) -> list[Box]:
    """A box cut into pieces at most ``tile`` wide in x and y.

    The TinyRenderer rasterizes a triangle that reaches behind the camera over a
    huge area; floors and walls drawn as metre tiles render several times faster.
    """
    (hx, hy, hz), (ox, oy, oz) = box
    nx, ny = max(1, math.ceil(2 * hx / tile)), max(1, math.ceil(2 * hy / tile))
    px, py = hx / nx, hy / ny
    return [((px, py, hz), (ox - hx + px * (2 * i + 1), oy - hy + py * (2 * j + 1), oz))
            for i in range(nx) for j in range(ny)]


_MAX_SHAPES = 16  # shapes per PyBullet shape array (more crash it with colours)


def _compound(client: int, boxes: Sequence[Box], rgba: Sequence[float], mass: float,
              position: Sequence[float], yaw: float) -> int:
    """One rigid body made of boxes (half extents, offset from the body origin).

    Large boxes are drawn as tiles; tiles beyond what one shape array holds go
    into visual-only static bodies at the same place."""
    col = p.createCollisionShapeArray(
        [p.GEOM_BOX] * len(boxes), halfExtents=[list(h) for h, _ in boxes],
        collisionFramePositions=[list(o) for _, o in boxes], physicsClientId=client)
    tiles = [t for b in boxes for t in _tiles(b)]
    chunks = [tiles[i:i + _MAX_SHAPES] for i in range(0, len(tiles), _MAX_SHAPES)]
    visuals = [p.createVisualShapeArray(
        [p.GEOM_BOX] * len(chunk), halfExtents=[list(h) for h, _ in chunk],
        visualFramePositions=[list(o) for _, o in chunk], rgbaColors=[list(rgba)] * len(chunk),
        physicsClientId=client) for chunk in chunks]
    body = p.createMultiBody(mass, col, visuals[0], list(position), _quat(yaw),
                             physicsClientId=client)
    if mass == 0:
        for vis in visuals[1:]:
            p.createMultiBody(0.0, -1, vis, list(position), _quat(yaw), physicsClientId=client)
    return int(body)


def floor(client: int, size: tuple[float, float], rgba: Sequence[float]) -> int:
    """The floor: a slab to collide with, drawn as the metre tiles of its top face
    only. The camera is always above the floor, and the TinyRenderer culls no
    faces: a slab's bottom and sides cost as much to rasterize as its top (the
    floor is a third of a camera image; its top alone takes 1 to 4 ms off a 12 to
    29 ms render, measured)."""
    fx, fy = size
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[fx / 2, fy / 2, 0.01],
                                 collisionFramePosition=[0, 0, -0.01], physicsClientId=client)
    vertices: list[list[float]] = []
    indices: list[int] = []
    for (hx, hy, _), (ox, oy, _) in _tiles(((fx / 2, fy / 2, 0.01), (0.0, 0.0, 0.0))):
        first = len(vertices)
        vertices += [[ox - hx, oy - hy, 0.0], [ox + hx, oy - hy, 0.0],
                     [ox + hx, oy + hy, 0.0], [ox - hx, oy + hy, 0.0]]
        indices += [first, first + 1, first + 2, first, first + 2, first + 3]
    vis = p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices,
                              normals=[[0.0, 0.0, 1.0]] * len(vertices), rgbaColor=list(rgba),
                              physicsClientId=client)
    body = int(p.createMultiBody(0.0, col, vis, [0, 0, 0], physicsClientId=client))
    p.changeDynamics(body, -1, rollingFriction=FLOOR_ROLLING, physicsClientId=client)
    return body


FLOOR_ROLLING = 0.005
"""m: the floor's rolling resistance (Bullet adds each body's rolling friction
times the other's sliding friction). A cup dropped from the hand, a solid cylinder
where a real cup is a cone that rolls in a circle about its apex, rolled on 4 m
in 8 s at PyBullet's default (0; once off the edge of the floor), and stops after
0.6 m with this. On the floor only: a cup's own rolling friction also acts where
the pads hold it, and raised on the cup it changed which grasps of trash_cleanup
held (one cup, seeds 10 to 29: 15 of 20 reached the goal, 20 before)."""


@dataclass(frozen=True)
class Solid:
    """A static thing as boxes in its own frame, and where that frame is: one
    description for the physics (this module) and for the arm's collision
    checking (``collision.known_map``)."""

    boxes: list[Box]
    position: tuple[float, float, float]
    yaw: float


def table_solid(spec: Table) -> Solid:
    """A table (or shelf) top, its legs and its lower levels."""
    hx, hy = spec.size[0] / 2, spec.size[1] / 2
    top = 0.03
    leg = 0.025
    boxes: list[Box] = [((hx, hy, top / 2), (0, 0, spec.height - top / 2))]
    for lx in (-hx + leg, hx - leg):
        for ly in (-hy + leg, hy - leg):
            boxes.append(((leg, leg, (spec.height - top) / 2), (lx, ly, (spec.height - top) / 2)))
    for level in spec.levels:
        boxes.append(((hx, hy, top / 2), (0, 0, level - top / 2)))
    return Solid(boxes, (*spec.center, 0.0), spec.yaw)


def wall_solid(spec: Wall) -> Solid:
    (x0, y0), (x1, y1) = spec.start, spec.end
    length = math.hypot(x1 - x0, y1 - y0)
    boxes: list[Box] = [((length / 2, spec.thickness / 2, spec.height / 2),
                         (0, 0, spec.height / 2))]
    return Solid(boxes, ((x0 + x1) / 2, (y0 + y1) / 2, 0.0), math.atan2(y1 - y0, x1 - x0))


def obstacle_solid(spec: Obstacle) -> Solid:
    boxes: list[Box] = [((spec.size[0] / 2, spec.size[1] / 2, spec.size[2] / 2),
                         (0, 0, spec.size[2] / 2))]
    return Solid(boxes, (*spec.at, 0.0), spec.yaw)


def table(client: int, spec: Table) -> Body:
    s = table_solid(spec)
    body = _compound(client, s.boxes, (*spec.color, 1), 0.0, s.position, s.yaw)
    return Body(body, spec.name, "table", size=(spec.size[0], spec.size[1], spec.height),
                color=spec.color)


def wall(client: int, spec: Wall, index: int) -> Body:
    s = wall_solid(spec)
    body = _compound(client, s.boxes, (*spec.color, 1), 0.0, s.position, s.yaw)
    length = 2 * s.boxes[0][0][0]
    return Body(body, f"wall{index + 1}", "wall", size=(length, spec.thickness, spec.height))


def obstacle(client: int, spec: Obstacle) -> Body:
    s = obstacle_solid(spec)
    body = _compound(client, s.boxes, (*spec.color, 1), 0.0, s.position, s.yaw)
    return Body(body, spec.name, "obstacle", size=spec.size, color=spec.color)


def container(client: int, spec: Container, base_z: float) -> Body:
    """An open box (or a round-ish trash can, drawn as an open box) with a floor."""
    sx, sy, sz = spec.size
    w = spec.wall
    boxes: list[Box] = [
        ((sx / 2, sy / 2, w / 2), (0, 0, w / 2)),
        ((w / 2, sy / 2, sz / 2), (-sx / 2 + w / 2, 0, sz / 2)),
        ((w / 2, sy / 2, sz / 2), (sx / 2 - w / 2, 0, sz / 2)),
        ((sx / 2, w / 2, sz / 2), (0, -sy / 2 + w / 2, sz / 2)),
        ((sx / 2, w / 2, sz / 2), (0, sy / 2 - w / 2, sz / 2)),
    ]
    body = _compound(client, boxes, (*spec.color, 1), 0.0, (*spec.at, base_z), 0.0)
    return Body(body, spec.name, "container", shape=spec.kind, size=spec.size,
                color=spec.color, kind=spec.kind)


def movable(client: int, obj: Placed) -> Body:
    """A free object: box, cylinder or sphere under physics."""
    sx, sy, sz = obj.size
    rgba = (*obj.color, 1.0)
    if obj.shape == "box":
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2],
                                     physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2],
                                  rgbaColor=rgba, physicsClientId=client)
    elif obj.shape == "cylinder" and obj.nests:  # a hollow cup (cups.py)
        mesh = str(cup_mesh(round(sx, 4), round(sz, 4)))
        col = p.createCollisionShape(p.GEOM_MESH, fileName=mesh, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_MESH, fileName=mesh, rgbaColor=rgba,
                                  physicsClientId=client)
    elif obj.shape == "cylinder":
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=sx / 2, height=sz,
                                     physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=sx / 2, length=sz, rgbaColor=rgba,
                                  physicsClientId=client)
    else:
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=sx / 2, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_SPHERE, radius=sx / 2, rgbaColor=rgba,
                                  physicsClientId=client)
    body = p.createMultiBody(obj.mass, col, vis, list(obj.position), _quat(obj.yaw),
                             physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=obj.friction, spinningFriction=0.001,
                     rollingFriction=0.0005, physicsClientId=client)
    if obj.shape == "cylinder" and obj.nests:
        # friction anchors: Bullet corrects the drift of a contact held by static
        # friction. Without them a pile of four cups, let go centred and upright,
        # crept over until it fell, in 16 s (seed 1) and leaning 24 degrees in 20 s
        # (seed 2); a cup nested in a five-cup run leant 9 degrees in 16 s, with
        # nothing touching the pile. With them both piles stand within 0.2 degrees.
        p.changeDynamics(body, -1, spinningFriction=CUP_SPINNING, rollingFriction=CUP_ROLLING,
                         frictionAnchor=1, physicsClientId=client)
    return Body(body, obj.name, "object", shape=obj.shape, size=obj.size, color=obj.color,
                kind=obj.kind, nests=obj.nests)


def _shape_arrays(client: int, boxes: Sequence[Box], rgb: Sequence[float]) -> tuple[int, int]:
    """The collision and visual shape arrays of one link made of boxes."""
    halves = [list(h) for h, _ in boxes]
    offsets = [list(o) for _, o in boxes]
    col = p.createCollisionShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=halves,
                                      collisionFramePositions=offsets, physicsClientId=client)
    vis = p.createVisualShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=halves,
                                   visualFramePositions=offsets,
                                   rgbaColors=[[*rgb, 1]] * len(boxes), physicsClientId=client)
    return col, vis


DRAWER_LINK = 0  # the links of a drawer cabinet: the drawer...
HANDLE_LINK = 1  # ...and its handle
HANDLE_OUT = 0.045  # m from the drawer's front to the handle bar's centre
HANDLE_FRICTION = 0.8  # a painted bar, taken by rubber pads


CABINET_WALL = 0.015  # m


def cabinet_solid(spec: Drawer) -> Solid:
    """A drawer cabinet's carcass: what does not move of it."""
    sx, sy, sz = spec.size
    w = CABINET_WALL
    bottom = sz - spec.TOP_GAP - spec.drawer_height - w  # the shelf under the drawer
    boxes: list[Box] = [
        ((sx / 2, sy / 2, w / 2), (0, 0, sz - w / 2)),                  # top
        ((sx / 2, w / 2, sz / 2), (0, -sy / 2 + w / 2, sz / 2)),         # sides
        ((sx / 2, w / 2, sz / 2), (0, sy / 2 - w / 2, sz / 2)),
        ((w / 2, sy / 2, sz / 2), (sx / 2 - w / 2, 0, sz / 2)),          # back
        ((sx / 2, sy / 2, w / 2), (0, 0, bottom)),                       # shelf under drawer
        ((w / 2, sy / 2 - w, bottom / 2), (-sx / 2 + w / 2, 0, bottom / 2)),  # front below
    ]
    return Solid(boxes, (*spec.at, 0.0), spec.yaw)


def drawer_solid(spec: Drawer, opening: float) -> Solid:
    """A cabinet's drawer, pulled out by ``opening``: its boxes in its own frame,
    and where that frame is in the cabinet's (its position only; the yaw is the
    cabinet's)."""
    sx, sy, sz = spec.size
    w = CABINET_WALL
    dh = spec.drawer_height
    ix, iy = sx - 2 * w - 0.01, sy - 2 * w - 0.01
    dw = spec.BOTTOM
    boxes: list[Box] = [
        ((ix / 2, iy / 2, dw / 2), (0, 0, dw / 2)),                        # bottom
        ((dw / 2, iy / 2, dh / 2), (-ix / 2 + dw / 2, 0, dh / 2)),         # front
        ((dw / 2, iy / 2, dh / 2), (ix / 2 - dw / 2, 0, dh / 2)),          # back
        ((ix / 2, dw / 2, dh / 2), (0, -iy / 2 + dw / 2, dh / 2)),         # sides
        ((ix / 2, dw / 2, dh / 2), (0, iy / 2 - dw / 2, dh / 2)),
    ]
    return Solid(boxes, (-opening, 0.0, sz - spec.TOP_GAP - dh), 0.0)


def handle_closed(spec: Drawer) -> float:
    """Where the front of a closed drawer's handle is along the cabinet's x."""
    ix = spec.size[0] - 2 * CABINET_WALL - 0.01
    return -ix / 2 - HANDLE_OUT


def drawer_cabinet(client: int, spec: Drawer) -> Body:
    """A static carcass and a drawer on a prismatic joint with a handle in front.

    The drawer slides along the cabinet's -x; joint position 0 is closed."""
    col, vis = _shape_arrays(client, cabinet_solid(spec).boxes, spec.color)
    drawer = drawer_solid(spec, 0.0)
    # The handle is a link of its own (fixed to the drawer), so the camera's
    # segmentation tells it apart and a grasp can hold it: a bar on two posts.
    bar_out = HANDLE_OUT
    handle: list[Box] = [
        ((0.01, 0.06, 0.01), (0.0, 0.0, 0.0)),                             # bar
        ((bar_out / 2, 0.008, 0.008), (bar_out / 2, -0.05, 0.0)),          # posts
        ((bar_out / 2, 0.008, 0.008), (bar_out / 2, 0.05, 0.0)),
    ]
    dcol, dvis = _shape_arrays(client, drawer.boxes, (0.8, 0.75, 0.6))
    hcol, hvis = _shape_arrays(client, handle, (0.25, 0.25, 0.28))
    body = p.createMultiBody(
        0.0, col, vis, [*spec.at, 0.0], _quat(spec.yaw),
        linkMasses=[1.0, 0.1], linkCollisionShapeIndices=[dcol, hcol],
        linkVisualShapeIndices=[dvis, hvis],
        linkPositions=[list(drawer.position),
                       [handle_closed(spec), 0.0, spec.drawer_height * 0.6]],
        linkOrientations=[[0, 0, 0, 1]] * 2,
        linkInertialFramePositions=[[0, 0, 0]] * 2,
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
        linkParentIndices=[0, 1], linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_FIXED],
        linkJointAxis=[[-1, 0, 0], [0, 0, 0]],
        physicsClientId=client,
    )
    # The limits in a call of their own: given with other values, PyBullet drops them.
    p.changeDynamics(body, DRAWER_LINK, jointLowerLimit=0.0, jointUpperLimit=spec.travel,
                     physicsClientId=client)
    p.changeDynamics(body, DRAWER_LINK, linearDamping=0.5, jointDamping=2.0,
                     lateralFriction=1.0, physicsClientId=client)  # what is in it rides along
    p.changeDynamics(body, HANDLE_LINK, lateralFriction=HANDLE_FRICTION, physicsClientId=client)
    p.resetJointState(body, DRAWER_LINK, spec.opening, physicsClientId=client)
    # a weak motor stands for the friction of the runners: the drawer stays where it is put
    p.setJointMotorControl2(body, DRAWER_LINK, p.VELOCITY_CONTROL, targetVelocity=0, force=3.0,
                            physicsClientId=client)
    return Body(body, spec.name, "drawer", size=spec.size, color=spec.color)
