"""Perception with the head camera: what the robot sees, from its sensor alone.

Each look renders the head camera's RGB-D image (PyBullet's TinyRenderer), puts
it through the sensor model (:mod:`.sensor`: a Kinect-class sensor's noise,
quantization, missing returns and pointing error) and segments the point
cloud (:mod:`.cloud`): supporting surfaces, the clusters that stand on them and
the handles on vertical faces. A detection is a cluster described as pr2_pbd
describes one: an oriented box on its surface (centre, dimensions, yaw), mean
colour, pixel count, and its kind: an ``object``, an open-topped ``container``
or a ``handle``. Its shape is what the footprint says: round (a cylinder) or
square (a box). Nothing here reads the simulator's bodies, their names, roles
or shapes, or the segmentation mask; the robot filters its own arms out of the
cloud with its kinematic model and joint angles, as a real robot does.
Objects standing on one another touch, so they are seen as one pile.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from . import cloud
from .bullet import p
from .furniture import drawer_at, in_wall
from .kinematics import quat_to_rot
from .scene import Drawer
from .sensor import SensorModel
from .simulation import Simulation

WIDTH, HEIGHT = 320, 240
FOV = 55.0  # vertical, degrees
NEAR, FAR = 0.05, 8.0
MIN_PIXELS = 25
BORDER = 2  # px: a cluster this near the image's border may be cut by it
GLANCE_REACH = 1.3  # m from the base: what is cut and nearer is looked at whole
GLANCES = 3  # at most this many more looks, one to each cut thing, nearest first


ROUND_FILL = 0.86  # an object whose footprint fills less of its box is round (a disc: pi/4)
SHAPE_DOUBT = 0.18  # over the root of its pixels: how near ROUND_FILL an object's fill
# leaves its shape in doubt (a pixel more or less of its outline moves its hull)
ROUND_CONTAINER_FILL = 0.7  # a container's: walls seen at a slant cut its corners off
SQUARE = 0.15  # a footprint whose sides differ by less than this fraction is square


def is_square(length: float, width: float) -> bool:
    """Whether a footprint ``length`` by ``width`` (the longer first) is square."""
    return length - width < SQUARE * length
LABELS = {("object", "box"): "block", ("object", "cylinder"): "cylinder",
          ("container", "box"): "box", ("container", "cylinder"): "bin",
          ("handle", "box"): "handle"}
"""What a detection is called, by its kind and shape (numbered in a view)."""


@dataclass(frozen=True)
class Detection:
    """One thing seen by the camera, in the world frame."""

    name: str  # its label and number in this view, nearest the robot first: block1
    shape: str  # "box" or "cylinder" (containers: "open_box" or "open_cylinder")
    size: tuple[float, float, float]  # along its yaw, across, and up
    color: tuple[float, float, float]
    position: tuple[float, float, float]  # the centre of its oriented box
    pixels: int
    role: str  # "object", "container" or "handle"
    bbox: tuple[int, int, int, int] = (0, 0, 0, 0)  # pixels u0, v0, u1, v1 in the image
    yaw: float = 0.0  # of its longer side in the world, in (-pi/2, pi/2]
    fill: float = 1.0  # of its footprint's box its footprint covers
    middle: tuple[float, float] | None = None  # x y of its top's middle, if not over position
    points: tuple[tuple[float, float, float], ...] = field(default=(), compare=False,
                                                           repr=False)
    """Some of its points in the world (cloud.SAMPLE), for the 3D view to draw."""

    @property
    def top(self) -> np.ndarray:
        """The middle of its top (world frame): where what is put on it goes, and
        what a pose relative to it is relative to. Over its centre, unless its top
        was seen elsewhere (a leaning pile's rim)."""
        x, y = self.middle if self.middle is not None else self.position[:2]
        return np.array([x, y, self.position[2] + self.size[2] / 2])

    @property
    def round(self) -> bool:
        if self.role == "handle":
            return False
        return self.fill < (ROUND_CONTAINER_FILL if self.role == "container" else ROUND_FILL)

    @property
    def doubtful(self) -> bool:
        """Whether its shape is in doubt: an object whose fill is too near the
        line between round and square to tell for how few pixels it has
        (SHAPE_DOUBT over their root: 0.015 at 140, 0.008 at 500). Seen small, a
        square block's fill falls towards a cup's: a block in a drawer, about 160
        pixels of it, filled 0.857 and 0.858 of its box in 2 looks of 60; one
        1 m away, 140 pixels, 0.879, and with one pixel of its outline less,
        0.847; no paper cup filled more than 0.854 in 256 looks over 8 scenes."""
        return self.role == "object" and \
            abs(self.fill - ROUND_FILL) < SHAPE_DOUBT / math.sqrt(max(self.pixels, 1))

    @property
    def symmetry(self) -> float | None:
        """The turn that maps it onto itself seen from above: pi/2 for a square
        footprint, pi for an oblong one, None for a round one (any turn)."""
        if self.round:
            return None
        length, width = self.size[0], self.size[1]
        return math.pi / 2 if is_square(length, width) else math.pi

    def to_json(self) -> dict[str, object]:
        return {"name": self.name, "shape": self.shape, "size": list(self.size),
                "color": list(self.color), "position": list(self.position),
                "yaw": self.yaw, "pixels": self.pixels, "role": self.role,
                "bbox": list(self.bbox), "image": [WIDTH, HEIGHT],
                "points": [list(q) for q in self.points]}


@dataclass
class Frame:
    rgb: np.ndarray  # HxWx3 uint8
    depth: np.ndarray  # HxW metres
    mask: np.ndarray  # HxW body ids (-1 for background)
    link: np.ndarray | None = None  # HxW link indices (-1 for a body's base), if rendered


def _matrices(sim: Simulation) -> tuple[list[float], list[float]]:
    cam = sim.camera_pose()
    eye = cam.translation
    forward = cam.rotation[:, 2]
    down = cam.rotation[:, 1]
    view = p.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), (-down).tolist())
    proj = p.computeProjectionMatrixFOV(FOV, WIDTH / HEIGHT, NEAR, FAR)
    return list(view), list(proj)


def overview_matrices(sim: Simulation, width: int, height: int) -> tuple[list[float], list[float]]:
    """A third-person view: from behind and above the robot's left shoulder."""
    base = sim.base_transform()
    eye = base.act(np.array([-0.9, 2.2, 2.3]))
    target = base.act(np.array([0.6, 0.0, 0.5]))
    view = p.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
    proj = p.computeProjectionMatrixFOV(50.0, width / height, 0.1, 20.0)
    return list(view), list(proj)


def render(sim: Simulation, width: int = WIDTH, height: int = HEIGHT, *,
           overview: bool = False, floor: bool = True, segmentation: bool = True) -> Frame:
    """The head camera's image, depth (metres) and segmentation mask (or, with
    ``overview``, the third-person view's); ``floor=False`` leaves the floor out,
    ``segmentation=False`` the mask (the robot's perception never gets one: its
    mask and link arrays are then all -1)."""
    view, proj = overview_matrices(sim, width, height) if overview else _matrices(sim)
    if not floor:
        sim.show_floor(False)
    if not overview:
        sim.show_head(False)  # the camera is inside it (Simulation.show_head)
    try:
        _, _, rgba, depth_buf, seg = p.getCameraImage(
            width, height, view, proj, renderer=p.ER_TINY_RENDERER,
            flags=(p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX if segmentation
                   else p.ER_NO_SEGMENTATION_MASK), physicsClientId=sim.client)
    finally:
        if not floor:
            sim.show_floor(True)
        if not overview:
            sim.show_head(True)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
    zb = np.asarray(depth_buf, dtype=np.float64).reshape(height, width)
    depth = FAR * NEAR / (FAR - (FAR - NEAR) * zb)
    if not segmentation:
        none = np.full((height, width), -1, dtype=np.int64)
        return Frame(rgb, depth, none, none)
    # each pixel: body id + (link index + 1) << 24, or -1 where nothing is
    seg = np.asarray(seg, dtype=np.int64).reshape(height, width)
    empty = seg < 0
    mask = np.where(empty, -1, seg & 0xFFFFFF)
    link = np.where(empty, -1, (seg >> 24) - 1)
    return Frame(rgb, depth, mask, link)


SELF_MARGIN = 0.015  # m around the robot's links: their points are the robot's own
BODY_LINKS = ("base_footprint", "torso_lift_link")  # with the arms' links, what it filters


def _link_extents(sim: Simulation) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Each arm and gripper link's extent, the base's and the torso's, in its own
    (centre of mass) frame, from the vertices of its collision mesh: the robot's
    model of its own body (the head, which carries the camera, is never in view)."""
    cached: list[tuple[int, np.ndarray, np.ndarray]] | None = getattr(sim, "_link_extents", None)
    if cached is not None:
        return cached
    out = []
    robot = sim.robot
    for name, link in sorted(robot.link.items(), key=lambda kv: kv[1]):
        if not name.startswith(("r_", "l_")) and name not in BODY_LINKS:
            continue
        count, vertices = p.getMeshData(robot.id, link, physicsClientId=sim.client)[:2]
        if count:
            v = np.asarray(vertices, dtype=float)
            out.append((link, v.min(axis=0) - SELF_MARGIN, v.max(axis=0) + SELF_MARGIN))
    sim._link_extents = out  # type: ignore[attr-defined]
    return out


def robot_boxes(sim: Simulation) -> list[cloud.Box]:
    """Oriented boxes (base frame) around the robot's arms and grippers where its
    joint angles put them: the points inside are the robot itself."""
    base_inv = sim.base_transform().inverse()
    robot = sim.robot
    out = []
    for link, lo, hi in _link_extents(sim):
        position, quat = p.getLinkState(robot.id, link, physicsClientId=sim.client)[:2]
        pose = base_inv * pin.SE3(quat_to_rot(np.array(quat)), np.array(position))
        out.append(cloud.Box(pose.rotation, pose.translation, lo, hi))
    return out


class Camera:
    """The head camera as the robot uses it: a seeded sensor model, so that the
    same seed sees the same noise."""

    def __init__(self, sim: Simulation, sensor: SensorModel | None = None, seed: int = 0) -> None:
        self.sim = sim
        self.sensor = sensor or SensorModel()
        self.rng = np.random.default_rng([seed, 0x5E45])
        self.last: cloud.Perceived | None = None  # the last look's surfaces and clusters

    def _image(self) -> tuple[np.ndarray, np.ndarray, pin.SE3]:
        """One image as the sensor gives it: colour, depth (with its noise) and the
        camera's pose in the base frame (with its pointing error)."""
        sim = self.sim
        frame = render(sim, segmentation=False)  # the sensor has no segmentation mask
        camera = sim.base_transform().inverse() * sim.camera_pose() \
            * self.sensor.pointing(self.rng)
        return frame.rgb, self.sensor.depth(frame.depth, self.rng), camera

    def look(self) -> list[Detection]:
        """What the camera sees now (see the module docstring), each thing within
        reach whole (:meth:`_whole`)."""
        seen = self._whole(self._perceive())
        self.last = seen
        return without_drawers(describe(seen.clusters, self.sim.base_transform()),
                               self.sim.scene.drawers)

    def _perceive(self) -> cloud.Perceived:
        rgb, depth, camera = self._image()
        return cloud.perceive(rgb, depth, camera, FOV, self.sensor.depth_sigma,
                              robot_boxes(self.sim))

    def _whole(self, seen: cloud.Perceived) -> cloud.Perceived:
        """The view with what its border cut looked at whole. A thing the image's
        border cuts is seen smaller than it is and its centre off its middle (a box
        half out of the picture matched its landmark at 0.50, and the block dropped
        into it was seen as two things beside it). As a person glances at what is at
        the edge of their view, the head turns to centre each cut thing within reach,
        nearest first, and what that look shows whole takes the place of what it
        overlaps; then the head turns back, so the view is the one asked for."""
        clusters = list(seen.clusters)
        pending = sorted((c for c in clusters if is_cut(c)
                          and math.hypot(c.centre[0], c.centre[1]) < GLANCE_REACH),
                         key=lambda c: math.hypot(c.centre[0], c.centre[1]))
        if not pending:
            return seen
        sim = self.sim
        back = sim.robot.head_angles()
        for c in pending[:GLANCES]:
            if not any(c is o for o in clusters):
                continue  # an earlier glance saw it whole
            sim.turn_head(*sim.head.aim(np.array(c.centre), sim.robot.torso_height))
            whole = [n for n in self._perceive().clusters if not is_cut(n) and overlaps(n, c)]
            clusters = [o for o in clusters if not any(overlaps(o, n) for n in whole)] + [
                in_view(n, [o for o in clusters if overlaps(o, n)]) for n in whole]
        sim.turn_head(*back)
        return cloud.Perceived(seen.surfaces, clusters)

    def points(self) -> np.ndarray:
        """The points of one look (N x 3, world frame) less the robot's own: what a
        hand about to let go checks where it is against (:mod:`.placing`)."""
        _, depth, camera = self._image()
        points = cloud.back_project(depth, camera, FOV)
        keep = np.isfinite(depth) & ~cloud.self_mask(points, robot_boxes(self.sim), camera,
                                                     FOV, depth)
        base = self.sim.base_transform()
        return np.asarray(np.asarray(points[keep], dtype=float) @ base.rotation.T
                          + base.translation)


def is_cut(c: cloud.Cluster, width: int = WIDTH, height: int = HEIGHT) -> bool:
    """Whether the image's border may cut cluster ``c`` (it comes within
    :data:`BORDER` pixels of it)."""
    u0, v0, u1, v1 = c.bbox
    return u0 <= BORDER or v0 <= BORDER or u1 >= width - BORDER or v1 >= height - BORDER


def in_view(whole: cloud.Cluster, cut: Sequence[cloud.Cluster]) -> cloud.Cluster:
    """A thing seen whole by a glance, placed in the view that was asked for: where
    the ``cut`` clusters it replaces are (its pixels and image box there, which the
    debugger draws on that image), not where the glance saw it."""
    return replace(whole, mask=np.logical_or.reduce([c.mask for c in cut]),
                   bbox=(min(c.bbox[0] for c in cut), min(c.bbox[1] for c in cut),
                         max(c.bbox[2] for c in cut), max(c.bbox[3] for c in cut)))


def overlaps(a: cloud.Cluster, b: cloud.Cluster, margin: float = 0.01) -> bool:
    """Whether two clusters (seen in two looks) are of one thing: the middle of
    either lies within the other's footprint, ``margin`` grown."""
    def covers(c: cloud.Cluster, x: float, y: float) -> bool:
        dx, dy = x - c.centre[0], y - c.centre[1]
        along = dx * math.cos(c.yaw) + dy * math.sin(c.yaw)
        across = -dx * math.sin(c.yaw) + dy * math.cos(c.yaw)
        return abs(along) <= c.size[0] / 2 + margin and abs(across) <= c.size[1] / 2 + margin

    return covers(a, *b.centre[:2]) or covers(b, *a.centre[:2])


def without_drawers(detections: list[Detection], drawers: Sequence[Drawer]) -> list[Detection]:
    """The detections less those that are a drawer's own walls: the map knows each
    drawer's shape, and its seen handle tells where it is (:mod:`.furniture`).
    A pulled-out drawer's walls stand free of the cabinet and would be seen as
    things of their own (slivers a centimetre thick)."""
    placed = [s for spec in drawers for h in detections if h.role == "handle"
              if (s := drawer_at(spec, h.position)) is not None]
    return [d for d in detections
            if d.role == "handle" or not any(in_wall(s, d.position) for s in placed)]


def describe(clusters: list[cloud.Cluster], base: pin.SE3) -> list[Detection]:
    """Clusters (in the base frame) as detections in the world, named by kind and
    shape and numbered nearest the robot first."""
    base_yaw = math.atan2(base.rotation[1, 0], base.rotation[0, 0])
    order = sorted(clusters, key=lambda c: (math.hypot(c.centre[0], c.centre[1]), c.centre))
    counts: dict[str, int] = {}
    out = []
    for c in order:
        limit = ROUND_CONTAINER_FILL if c.role == "container" else ROUND_FILL
        shape = "cylinder" if c.fill < limit and not c.handle else "box"
        label = LABELS[(c.role, shape)]
        counts[label] = counts.get(label, 0) + 1
        yaw = (c.yaw + base_yaw + math.pi / 2) % math.pi - math.pi / 2
        out.append(Detection(
            name=f"{label}{counts[label]}",
            shape=f"open_{shape}" if c.role == "container" else shape,
            size=c.size, color=c.color,
            position=tuple(float(v) for v in base.act(np.array(c.centre))),  # type: ignore[arg-type]
            pixels=c.pixels, role=c.role, bbox=c.bbox, yaw=yaw, fill=c.fill,
            middle=None if c.middle is None else tuple(  # type: ignore[arg-type]
                float(v) for v in base.act(np.array([*c.middle, c.top]))[:2]),
            points=tuple(tuple(round(float(v), 3) for v in q)  # type: ignore[misc]
                         for q in c.sample @ base.rotation.T + base.translation)))
    return out
