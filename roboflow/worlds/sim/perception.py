"""Perception with the head camera: render, segment, and describe what is seen.

The camera image is rendered by PyBullet's TinyRenderer with a segmentation
mask. An object is detected only when enough of its pixels are visible in the
current view, so where the head looks matters. Its descriptor is measured from
the pixels, not read from the scene: colour is the mean colour of its pixels,
size and position come from its pixels' depths back-projected into the world
(the centre of their bounding box). The shape is the recognizer's category,
the one thing taken from the body itself. Objects standing on one another are
seen as one pile (:func:`piles`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from .bodies import HANDLE_LINK
from .quiet import quiet_stdout  # noqa: F401,I001  (must come before pybullet)
from .simulation import Simulation

WIDTH, HEIGHT = 320, 240
FOV = 55.0  # vertical, degrees
NEAR, FAR = 0.05, 8.0
MIN_PIXELS = 25


@dataclass(frozen=True)
class Detection:
    """One object seen by the camera."""

    body: int  # the simulator's id of what was seen (for tests and the debugger)
    name: str
    shape: str
    size: tuple[float, float, float]
    color: tuple[float, float, float]
    position: tuple[float, float, float]  # world frame
    pixels: int
    role: str  # "object", "container" or "handle" (of a drawer)
    bbox: tuple[int, int, int, int] = (0, 0, 0, 0)  # pixels u0, v0, u1, v1 in the image

    def to_json(self) -> dict[str, object]:
        return {"name": self.name, "shape": self.shape, "size": list(self.size),
                "color": list(self.color), "position": list(self.position),
                "pixels": self.pixels, "role": self.role, "bbox": list(self.bbox),
                "image": [WIDTH, HEIGHT]}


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
           overview: bool = False, floor: bool = True) -> Frame:
    """The head camera's image, depth (metres) and segmentation mask (or, with
    ``overview``, the third-person view's); ``floor=False`` leaves the floor out."""
    view, proj = overview_matrices(sim, width, height) if overview else _matrices(sim)
    if not floor:
        sim.show_floor(False)
    try:
        _, _, rgba, depth_buf, seg = p.getCameraImage(
            width, height, view, proj, renderer=p.ER_TINY_RENDERER,
            flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=sim.client)
    finally:
        if not floor:
            sim.show_floor(True)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
    zb = np.asarray(depth_buf, dtype=np.float64).reshape(height, width)
    depth = FAR * NEAR / (FAR - (FAR - NEAR) * zb)
    # each pixel: body id + (link index + 1) << 24, or -1 where nothing is
    seg = np.asarray(seg, dtype=np.int64).reshape(height, width)
    empty = seg < 0
    mask = np.where(empty, -1, seg & 0xFFFFFF)
    link = np.where(empty, -1, (seg >> 24) - 1)
    return Frame(rgb, depth, mask, link)


def detect(sim: Simulation, frame: Frame | None = None, noise: float = 0.0) -> list[Detection]:
    """What the camera sees now: objects and containers with enough visible pixels.

    The floor is left out of the render: it can hide nothing, and it covers much
    of the image (a pass takes about 12 ms instead of 20)."""
    frame = frame or render(sim, floor=False)
    h, w = frame.mask.shape
    f = (h / 2) / math.tan(math.radians(FOV) / 2)
    cam = sim.camera_pose()
    counts = np.bincount(frame.mask.ravel() + 1)  # pixels of each body id; -1 is none
    out = []
    for body in sorted(sim.bodies.values(), key=lambda b: b.id):
        if body.role not in ("object", "container", "drawer"):
            continue
        if body.id + 1 >= len(counts) or counts[body.id + 1] < MIN_PIXELS:
            continue
        seen = frame.mask == body.id
        name, shape, role = body.name, body.shape, body.role
        if body.role == "drawer":  # what is seen of a cabinet is its handle
            if frame.link is None:
                continue
            seen &= frame.link == HANDLE_LINK
            name, shape, role = f"{body.name}_handle", "box", "handle"
        vs, us = np.nonzero(seen)
        if len(vs) < MIN_PIXELS:
            continue
        z = frame.depth[vs, us]
        local = np.stack([(us + 0.5 - w / 2) / f * z, (vs + 0.5 - h / 2) / f * z, z])
        world = cam.rotation @ local + cam.translation[:, None]
        lo, hi = world.min(axis=1), world.max(axis=1)
        centre = (lo + hi) / 2
        if noise > 0:
            centre = centre + sim.rng.normal(0.0, noise, 3)
        color = frame.rgb[vs, us].mean(axis=0) / 255.0
        out.append(Detection(
            body=body.id, name=name, shape=shape,
            size=tuple(float(v) for v in hi - lo),  # type: ignore[arg-type]
            color=tuple(float(v) for v in color),  # type: ignore[arg-type]
            position=tuple(float(v) for v in centre),  # type: ignore[arg-type]
            pixels=len(vs), role=role,
            bbox=(int(us.min()), int(vs.min()), int(us.max()) + 1, int(vs.max()) + 1),
        ))
    return piles(out)


PILE_GAP = 0.03  # m: an object whose bottom is this close to another's top stands on it


def piles(detections: list[Detection]) -> list[Detection]:
    """Objects standing on one another seen as one pile, as a tabletop segmenter
    sees them: the pile takes the name, body and shape of its lowest object, and
    its size and colour from all of them. So a pile of cups is not a cup to pick
    up, and the loop that stacks cups ends with one pile."""
    out = list(detections)
    merged = True
    while merged:
        merged = False
        for a, b in itertools.permutations([d for d in out if d.role == "object"], 2):
            if _stands_on(a, b):
                out[out.index(b)] = _pile(b, a)
                out.remove(a)
                merged = True
                break
    return out


def _extent(d: Detection) -> tuple[np.ndarray, np.ndarray]:
    c, h = np.array(d.position), np.array(d.size) / 2
    return c - h, c + h


def _stands_on(upper: Detection, lower: Detection) -> bool:
    (ulo, uhi), (llo, lhi) = _extent(upper), _extent(lower)
    overlap = [max(0.0, min(uhi[i], lhi[i]) - max(ulo[i], llo[i])) for i in (0, 1)]
    smaller = min(upper.size[0] * upper.size[1], lower.size[0] * lower.size[1]) or 1e-9
    return bool(overlap[0] * overlap[1] >= 0.3 * smaller and abs(ulo[2] - lhi[2]) <= PILE_GAP)


def _pile(lower: Detection, upper: Detection) -> Detection:
    (ulo, uhi), (llo, lhi) = _extent(upper), _extent(lower)
    lo, hi = np.minimum(ulo, llo), np.maximum(uhi, lhi)
    n = lower.pixels + upper.pixels
    color = (np.array(lower.color) * lower.pixels + np.array(upper.color) * upper.pixels) / n
    return Detection(
        body=lower.body, name=lower.name, shape=lower.shape,
        size=tuple(float(v) for v in hi - lo),  # type: ignore[arg-type]
        color=tuple(float(v) for v in color),  # type: ignore[arg-type]
        position=tuple(float(v) for v in (lo + hi) / 2),  # type: ignore[arg-type]
        pixels=n, role=lower.role,
        bbox=(min(lower.bbox[0], upper.bbox[0]), min(lower.bbox[1], upper.bbox[1]),
              max(lower.bbox[2], upper.bbox[2]), max(lower.bbox[3], upper.bbox[3])))
