"""Tabletop perception from the head camera's RGB-D image alone, as pr2_pbd's
segmenter does it on the PR2's Kinect: the point cloud, its supporting
surfaces, and the clusters of points that stand on them.

1. **Cloud.** Every pixel with a depth return is back-projected into the
   robot's base frame (z up), through the camera pose the robot believes
   (its head's joint angles; the sensor model adds the error in that belief).
2. **Surfaces.** Supporting surfaces are horizontal planes: table tops,
   shelves, a drawer's or a box's bottom, the floor. Hypotheses come from
   voting on point heights (the base frame is gravity-aligned, so a supporting
   plane is a peak of heights); each is refined by a least-squares plane fit
   on its inliers and kept if it is level and large enough. Points of one
   height that are not connected in the image are different surfaces. A small
   one over another whose edge falls away is the top of a thing (blocks packed
   side by side), not a support.
3. **Clusters.** The points above a surface (and below the next one up) are
   split where they are not connected in the image or where depth jumps, as an
   organized point cloud's connected components are; the robot's own body is
   filtered out first, from its kinematic model and joint angles. A point is
   above a surface when it is over its footprint or, over none, in front of it
   (its line of sight meets the surface within the footprint).
4. **Handles.** A handle stands out a few centimetres from a vertical face
   (a drawer's front): the faces are found by a vote on the direction and
   offset of the pixels' horizontal normals, and what lies just in front of a
   face, within its extent, is a handle if it is handle-sized.
5. **Descriptors.** Each cluster gets an oriented bounding box on its
   supporting plane (the minimum-area rectangle around its points seen from
   above: centre, dimensions, yaw), its mean colour, its pixel count, whether
   it is open-topped (a container: its inside lies well below its rim), its
   footprint's fill (a round footprint fills pi/4 of its box: a cylinder), and
   the surface it stands on.

Objects standing on one another touch, so they come out as one cluster (a
pile); what stands in an open box stands on the box's bottom, a surface of its
own (seen in pieces where what stands on it hides it, and what stands on two
pieces is one thing). A box's walls are the pieces along its bottom's edge of
the box's colour; what stands on the bottom and rises well over the rim is not
one of them, near a wall or not. Nothing here reads the simulator's bodies or
its segmentation mask.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

HEIGHT_BIN = 0.01  # m: the resolution of the height vote
MIN_SURFACE_PIXELS = 150
MIN_SURFACE_SPAN = 0.08  # m: a supporting surface is at least this wide both ways
MIN_SOLIDITY = 0.45  # of its hull a surface's points cover (see _solidity)
CELL = 0.02  # m
HULL_POINTS = 3000
FIT_POINTS = 3000
NORMALS_WITHIN = 2.5  # m from the camera
WALL_BAND = 0.03  # m: what lies this far inside a box's bottom stands in the box
WALL_REACH = 0.12  # m: a box's wall may hide this much of its bottom from view
MAX_TILT = math.radians(6.0)
SURFACE_TOLERANCE = 0.008  # m, plus the sensor's noise at that distance
MIN_CLUSTER_PIXELS = 25
MAX_OBJECT_HEIGHT = 0.55  # m above its surface: taller things are furniture or walls
MAX_OBJECT_SPAN = 0.6  # m
MIN_OBJECT_WIDTH = 0.008  # m: what is thinner is no thing to take hold of
MAX_SLENDERNESS = 6.0  # height over width: taller and thinner is a leg or a post
MAX_THINNESS = 15.0  # height over the narrower side: a standing sliver, not a thing
CLEARANCE = 0.006  # m: points this close above a surface belong to it
IN_FRONT = 0.15  # m: how far beyond a footprint what stands in front of it may reach
NEIGHBOUR_JUMP = 0.025  # m: neighbouring pixels further apart than this are not connected
HUE_JUMP = 0.12  # chromaticity (r, g, b over their sum) between two things' colours
DARK = 60  # r + g + b (of 765) below which a pixel's hue is too noisy to tell
RIM_ROUND = 0.75  # width over length: a rim's two halves together are round
RIM_LEVEL = 0.01  # m: and both reach up to the rim
MIN_CONTAINER_SPAN = 0.12  # m: an open-topped thing narrower than this is one to pick
# up (a cup, a mug), not a container to put things in
EIGHT = np.ones((3, 3), dtype=bool)  # a pixel's 8-connected neighbours


@dataclass(frozen=True)
class Surface:
    """A horizontal supporting plane: z = a x + b y + c over its footprint."""

    plane: tuple[float, float, float]
    height: float  # at its footprint's centre
    hull: np.ndarray = field(repr=False)  # Kx2 footprint polygon (base frame xy)
    pixels: int = 0

    def z_at(self, xy: np.ndarray) -> np.ndarray:
        a, b, c = self.plane
        return np.asarray(a * xy[..., 0] + b * xy[..., 1] + c)

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points (Nx2) lie over the footprint (grown by ``margin``)."""
        lo, hi = self.hull.min(axis=0) - margin, self.hull.max(axis=0) + margin
        inside = np.all((xy >= lo) & (xy <= hi), axis=-1)
        idx = np.nonzero(inside)[0]
        if len(idx):
            # counter-clockwise: inside is at most ``margin`` out along every edge's normal
            normals, offsets = self._edges
            inside[idx] = np.all(xy[idx] @ normals.T - offsets <= margin, axis=1)
        return np.asarray(inside)

    @functools.cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        """The footprint's outward edge normals, and each edge's offset along its own."""
        hull = self.hull
        edges = np.roll(hull, -1, axis=0) - hull
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-12)[:, None]
        return normals, np.einsum("ij,ij->i", hull, normals)


@dataclass(frozen=True)
class Cluster:
    """One thing on a surface, as the camera's points describe it (base frame)."""

    centre: tuple[float, float, float]  # of its oriented box
    size: tuple[float, float, float]  # along its yaw axis, across it, and up
    yaw: float  # of its longer side, in (-pi/2, pi/2]
    color: tuple[float, float, float]
    pixels: int
    open_top: bool
    fill: float  # footprint area / box footprint: about pi/4 round, 1 square
    surface: int  # index of the surface it stands on
    bbox: tuple[int, int, int, int]  # u0, v0, u1, v1 in the image
    mask: np.ndarray = field(repr=False, compare=False)  # HxW bool: its pixels
    handle: bool = False  # a handle on a vertical face (surface is then -1)
    middle: tuple[float, float] | None = None  # x y of its top's middle (None: the centre's)
    sample: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False,
                               compare=False)
    """Up to SAMPLE of its points (base frame), evenly through its pixels: what a
    viewer draws of the cloud (the 3D view), not what perception decides by."""

    @property
    def role(self) -> str:
        """``object``, ``container`` (open-topped) or ``handle``."""
        return "handle" if self.handle else "container" if self.open_top else "object"

    @property
    def top(self) -> float:
        return self.centre[2] + self.size[2] / 2


@dataclass(frozen=True)
class Perceived:
    """What one view shows: the supporting surfaces and the clusters on them."""

    surfaces: list[Surface]
    clusters: list[Cluster]


def back_project(depth: np.ndarray, camera: pin.SE3, fov: float) -> np.ndarray:
    """HxWx3 points in the frame ``camera`` is given in (NaN where no return)."""
    h, w = depth.shape
    f = (h / 2) / math.tan(math.radians(fov) / 2)
    us = (np.arange(w) + 0.5 - w / 2) / f
    vs = (np.arange(h) + 0.5 - h / 2) / f
    # float32: a tenth of a micrometre at a few metres, and half the memory traffic;
    # a coordinate at a time (a matrix product over HxWx3 is several times slower)
    d = depth.astype(np.float32)
    x, y = us.astype(np.float32)[None, :] * d, vs.astype(np.float32)[:, None] * d
    out = np.empty((h, w, 3), dtype=np.float32)
    r, t = camera.rotation.astype(np.float32), camera.translation.astype(np.float32)
    for i in range(3):
        out[..., i] = r[i, 0] * x + r[i, 1] * y + r[i, 2] * d + t[i]
    return out


def _tolerance(distance: np.ndarray, sigma: float) -> np.ndarray:
    return np.asarray(SURFACE_TOLERANCE + 3.0 * sigma * distance * distance)


def find_surfaces(points: np.ndarray, valid: np.ndarray, distance: np.ndarray,
                  sigma: float, normal: np.ndarray | None = None
                  ) -> tuple[list[Surface], np.ndarray]:
    """The supporting surfaces, and an HxW map of which surface each pixel lies on
    (-1: none)."""
    h, w = valid.shape
    owner = np.full((h, w), -1, dtype=np.int32)
    z = np.ascontiguousarray(points[..., 2])
    # normals are only trusted near: far away the noise between neighbours is
    # larger than their distance (the height vote still finds a far floor)
    normal = normals(points) if normal is None else normal
    free = valid & (_facing_up(normal) | (distance > NORMALS_WITHIN))
    band = _tolerance(distance, sigma) + HEIGHT_BIN
    surfaces: list[Surface] = []
    for _ in range(8):
        heights = z[free]
        if heights.size < MIN_SURFACE_PIXELS:
            break
        lo = math.floor(float(heights.min()) / HEIGHT_BIN)
        votes = np.bincount(np.floor(heights / HEIGHT_BIN).astype(np.int64) - lo)
        votes = votes[:-1] + votes[1:] if len(votes) > 1 else votes  # 2-bin windows
        peak = int(np.argmax(votes))
        if votes[peak] < MIN_SURFACE_PIXELS:
            break
        level = (peak + lo + 1) * HEIGHT_BIN
        near = free & (np.abs(z - level) < band)
        free &= ~near  # tried: each peak is voted on once
        for inliers in _parts(near, MIN_SURFACE_PIXELS):
            surface = _fit(points, inliers, distance, sigma)
            if surface is None:
                continue
            plane, flat = surface
            xy = points.reshape(-1, 3)[flat, :2]
            hull = _hull(xy)
            if hull is None or min(np.ptp(hull, axis=0)) < MIN_SURFACE_SPAN \
                    or _solidity(xy, hull) < MIN_SOLIDITY:
                continue  # too small, or a rim: the top of a box's walls is no surface
            centre = hull.mean(axis=0)
            a, b, c = plane
            surfaces.append(Surface(plane, float(a * centre[0] + b * centre[1] + c), hull,
                                    len(flat)))
            flat = flat[owner.ravel()[flat] < 0]
            owner.ravel()[flat] = len(surfaces) - 1
    tops = _tops(z, valid, surfaces, owner)
    if tops:
        keep = [i for i in range(len(surfaces)) if i not in tops]
        index = np.full(len(surfaces) + 1, -1, dtype=np.int32)  # old index + 1 -> new
        index[np.array(keep, dtype=np.int64) + 1] = np.arange(len(keep), dtype=np.int32)
        owner = index[owner + 1]
        surfaces = [surfaces[i] for i in keep]
    return surfaces, owner


def _below(surface: Surface, surfaces: Sequence[Surface]) -> list[int]:
    """The surfaces lower than ``surface`` whose footprint holds its centre."""
    centre = surface.hull.mean(axis=0)[None, :]
    return [i for i, s in enumerate(surfaces) if s is not surface
            and s.height < surface.height and bool(s.contains(centre)[0])]


TOP_SPAN = 0.25  # m: a flat top narrower than this, that falls away round its edge...
DROP = 0.02  # m: ...that is, points round it this much lower outnumber higher ones 2:1


def _tops(z: np.ndarray, valid: np.ndarray, surfaces: Sequence[Surface], owner: np.ndarray
          ) -> set[int]:
    """The surfaces that are the flat tops of things standing on another surface
    (blocks packed side by side): small, over a lower surface, and falling away
    round most of their edge (the thing's sides), where a box's or a drawer's
    bottom has its walls. What stands on them stands on the thing, and the thing
    is a cluster, not a support."""
    out = set()
    for k, s in enumerate(surfaces):
        if max(np.ptp(s.hull, axis=0)) >= TOP_SPAN:
            continue
        if not any(surfaces[i].height < s.height - DROP for i in _below(s, surfaces)):
            continue
        mask = owner == k
        ring = z[_grown(mask, 5) & ~mask & valid]  # its edge's own points are its height
        if not len(ring):
            continue
        lower, higher = np.mean(ring < s.height - DROP), np.mean(ring > s.height + DROP)
        if lower >= 0.1 and lower > 2 * higher:
            out.add(k)
    return out


def normals(points: np.ndarray) -> np.ndarray:
    """HxWx3 unit surface normals of an organized cloud, from each pixel's
    neighbours two pixels away (NaN where a neighbour has no return, and on the
    image's border), pointing towards the camera or away from it (the sign is not
    fixed). Worked out a coordinate at a time: numpy is slow over a last axis of 3."""
    h, w = points.shape[:2]
    q = [np.ascontiguousarray(points[..., i], dtype=np.float32) for i in range(3)]
    du = [c[2:-2, 4:] - c[2:-2, :-4] for c in q]
    dv = [c[4:, 2:-2] - c[:-4, 2:-2] for c in q]
    cross = [du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2],
             du[0] * dv[1] - du[1] * dv[0]]
    length = np.sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2])
    normal = np.full((h, w, 3), np.nan, dtype=np.float32)
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(3):
            normal[2:-2, 2:-2, i] = cross[i] / length
    return normal


def _facing_up(normal: np.ndarray) -> np.ndarray:
    """Pixels whose surface faces up (normal within ~25 degrees of z): the side of
    a box is no supporting surface, whatever heights its points share."""
    with np.errstate(invalid="ignore"):
        return np.asarray(np.abs(normal[..., 2]) > 0.9)


def _solidity(xy: np.ndarray, hull: np.ndarray) -> float:
    """How much of its hull a set of points covers (in 2 cm cells): about 1 for a
    table top, little for the ring of a box's rim."""
    cx = np.floor(xy[:, 0] * (1.0 / CELL)).astype(np.int32)
    cy = np.floor(xy[:, 1] * (1.0 / CELL)).astype(np.int32)
    cx -= cx.min()
    cy -= cy.min()
    covered = np.count_nonzero(np.bincount(cx * (int(cy.max()) + 1) + cy))
    area = _area(hull)
    return covered * CELL * CELL / area if area > 0 else 0.0


def _fit(points: np.ndarray, inliers: np.ndarray, distance: np.ndarray, sigma: float
         ) -> tuple[tuple[float, float, float], np.ndarray] | None:
    """Least squares z = a x + b y + c on the inliers (twice, dropping outliers):
    the plane and its members (their flat pixel indices), or None if
    the plane is not level. The plane is fitted to a few thousand of them,
    evenly spread (they fix it as well as all do); then every inlier close to it
    is a member."""
    flat = np.flatnonzero(inliers)
    cloud = points.reshape(-1, 3)
    step = len(flat) // FIT_POINTS + 1
    sample = cloud[flat[::step]]
    tolerance = _tolerance(distance.ravel()[flat[::step]], sigma)
    keep = np.ones(len(sample), dtype=bool)
    plane = None
    for _ in range(2):
        plane = _plane(sample[keep])
        if plane is None:
            return None
        a, b, c = plane
        keep = np.abs(sample[:, 2] - (a * sample[:, 0] + b * sample[:, 1] + c)) < tolerance
        if keep.sum() * step < MIN_SURFACE_PIXELS:
            return None
    assert plane is not None
    if math.atan(math.hypot(plane[0], plane[1])) > MAX_TILT:
        return None
    a, b, c = plane
    p = cloud[flat]
    close = np.abs(p[:, 2] - (a * p[:, 0] + b * p[:, 1] + c)) \
        < _tolerance(distance.ravel()[flat], sigma)
    if close.sum() < MIN_SURFACE_PIXELS:
        return None
    return plane, flat[close]


def _plane(q: np.ndarray) -> tuple[float, float, float] | None:
    """The least-squares plane z = a x + b y + c through points (the normal
    equations of the centred points: a 2x2 solve); None if they lie on a line."""
    if len(q) < 3:
        return None
    q = q.astype(np.float64)
    mean = q.mean(axis=0)
    d = q - mean
    sxx, syy, sxy = d[:, 0] @ d[:, 0], d[:, 1] @ d[:, 1], d[:, 0] @ d[:, 1]
    sxz, syz = d[:, 0] @ d[:, 2], d[:, 1] @ d[:, 2]
    det = sxx * syy - sxy * sxy
    if det <= 1e-12 * max(sxx * syy, 1e-30):
        return None
    a = (sxz * syy - syz * sxy) / det
    b = (syz * sxx - sxz * sxy) / det
    return float(a), float(b), float(mean[2] - a * mean[0] - b * mean[1])


def _hull(xy: np.ndarray) -> np.ndarray | None:
    """The convex hull of points in the plane, counter-clockwise (None if flat); of
    at most HULL_POINTS of them (the rest add nothing a centimetre can see), with
    vertices on a straight edge dropped."""
    if len(xy) > HULL_POINTS:
        xy = xy[:: len(xy) // HULL_POINTS + 1]
    if len(xy) < 3:
        return None
    try:
        hull = np.asarray(xy[ConvexHull(xy).vertices])
    except QhullError:
        return None
    if len(hull) > 8:  # drop vertices where the boundary barely turns
        before, after = np.roll(hull, 1, axis=0), np.roll(hull, -1, axis=0)
        a, b = hull - before, after - hull
        turn = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        keep = turn > 1e-3 * np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        if keep.sum() >= 3:
            hull = hull[keep]
    return hull


@dataclass(frozen=True)
class Box:
    """An oriented box in the cloud's frame: points p with lo <= R^T (p - t) <= hi
    (the robot's links, from its kinematic model and joint angles)."""

    rotation: np.ndarray
    translation: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


def self_mask(points: np.ndarray, boxes: Sequence[Box], camera: pin.SE3, fov: float,
              depth: np.ndarray | None = None) -> np.ndarray:
    """Pixels whose points lie in one of the robot's own boxes. Only the pixels of
    the image rectangle a box projects into are tested (most of the robot is out of
    view: a tucked arm is below the camera). ``depth`` is the image the points were
    back-projected from (their depth along the camera's axis), if at hand."""
    h, w = points.shape[:2]
    mine = np.zeros((h, w), dtype=bool)
    if not boxes:
        return mine
    f = (h / 2) / math.tan(math.radians(fov) / 2)
    to_camera = camera.inverse()
    if depth is None:
        with np.errstate(invalid="ignore"):
            depth = (points - camera.translation) @ camera.rotation[:, 2]
    for box in boxes:
        corners = np.array([[x, y, z] for x in (box.lo[0], box.hi[0])
                            for y in (box.lo[1], box.hi[1]) for z in (box.lo[2], box.hi[2])])
        local = (corners @ box.rotation.T + box.translation) @ to_camera.rotation.T \
            + to_camera.translation
        if np.all(local[:, 2] <= 0.01):
            continue  # behind the camera
        if np.any(local[:, 2] <= 0.01):  # across the image plane: it may cover any pixel
            u0, v0, u1, v1 = 0, 0, w, h
        else:
            u, v = f * local[:, 0] / local[:, 2] + w / 2, f * local[:, 1] / local[:, 2] + h / 2
            u0, u1 = max(0, int(u.min())), min(w, int(math.ceil(u.max())) + 1)
            v0, v1 = max(0, int(v.min())), min(h, int(math.ceil(v.max())) + 1)
            if u0 >= u1 or v0 >= v1:
                continue  # out of view
        with np.errstate(invalid="ignore"):
            vs, us = np.nonzero(depth[v0:v1, u0:u1] <= float(local[:, 2].max()))
        if not len(vs):
            continue  # everything in its window is further away than the box
        vs, us = vs + v0, us + u0
        inside = (points[vs, us] - box.translation) @ box.rotation
        hit = np.all((inside >= box.lo) & (inside <= box.hi), axis=-1)
        mine[vs[hit], us[hit]] = True
    return mine


def edges(points: np.ndarray, rgb: np.ndarray | None = None) -> np.ndarray:
    """Pixels next to a neighbour further than NEIGHBOUR_JUMP away in 3D (or with no
    return), or, given the colour image, of another hue (chromaticity further than
    HUE_JUMP: shading changes brightness, not hue): where one thing ends and
    another begins. A red block against the blue wall of the box it stands in
    touches it, but is not part of it."""
    edge = np.zeros(points.shape[:2], dtype=bool)
    coords = [np.ascontiguousarray(points[..., i]) for i in range(3)]
    chroma: list[np.ndarray] = []
    lit = None
    if rgb is not None:
        channels = [rgb[..., i].astype(np.float32) for i in range(3)]
        total = channels[0] + channels[1] + channels[2]
        lit = total > DARK
        inverse = 1.0 / np.maximum(total, 1.0)
        chroma = [c * inverse for c in channels]
    for axis in (0, 1):
        step = [np.diff(c, axis=axis) for c in coords]
        with np.errstate(invalid="ignore"):
            far = ~(step[0] * step[0] + step[1] * step[1] + step[2] * step[2]
                    < NEIGHBOUR_JUMP ** 2)
        if lit is not None:
            hue = [np.diff(c, axis=axis) for c in chroma]
            both = lit[1:] & lit[:-1] if axis == 0 else lit[:, 1:] & lit[:, :-1]
            far |= both & (hue[0] * hue[0] + hue[1] * hue[1] + hue[2] * hue[2]
                           > HUE_JUMP ** 2)
        if axis == 0:
            edge[1:] |= far
            edge[:-1] |= far
        else:
            edge[:, 1:] |= far
            edge[:, :-1] |= far
    return edge


def _components(labels: np.ndarray, n: int, least: int) -> list[np.ndarray]:
    """The masks of the labelled components with at least ``least`` pixels (the
    small ones, often many specks of noise, are skipped without a mask each)."""
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    return [labels == k for k in np.nonzero(sizes[1:] >= least)[0] + 1]


def _connected(edge: np.ndarray, candidates: np.ndarray, points: np.ndarray
               ) -> tuple[np.ndarray, int]:
    """Connected components of the candidate pixels, cut where neighbouring points
    are far apart in 3D (a depth edge between two things) or differ in hue
    (:func:`edges`). The edge pixels cut go back to a component next to them
    that has a point within NEIGHBOUR_JUMP of theirs, or to none: a pixel of a
    box's rim beside the block standing in it, 4 cm above the block's top, had
    gone to the block and stretched it to 12 cm (the box, its middle taken, was
    then seen closed, and the block dropped into it as not in it)."""
    cut = candidates & ~edge
    labels, n = ndimage.label(cut, structure=EIGHT)
    if not n:
        return labels, n
    vs, us = np.nonzero(candidates & (labels == 0))
    h, w = labels.shape
    back = np.zeros(len(vs), dtype=labels.dtype)
    for dv, du in ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)):
        v, u = vs + dv, us + du
        inside = (v >= 0) & (v < h) & (u >= 0) & (u < w) & (back == 0)
        v, u = v[inside], u[inside]
        label = labels[v, u]
        with np.errstate(invalid="ignore"):
            near = (label > 0) & (np.sum((points[vs[inside], us[inside]] - points[v, u]) ** 2,
                                         axis=-1) < NEIGHBOUR_JUMP ** 2)
        back[np.flatnonzero(inside)[near]] = label[near]
    labels[vs, us] = back
    return labels, n


def _window(mask: np.ndarray) -> tuple[slice, slice] | None:
    """The smallest image rectangle that holds every pixel of ``mask``."""
    rows = np.flatnonzero(mask.any(axis=1))
    if not len(rows):
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1)


def _parts(candidates: np.ndarray, least: int, edge: np.ndarray | None = None,
           points: np.ndarray | None = None) -> list[np.ndarray]:
    """The 8-connected components of the candidate pixels with at least ``least``
    pixels, as full-image masks; given ``edge`` and the HxWx3 ``points``, cut at
    the edge (:func:`_connected`).
    The labelling is done only in the rectangle the candidates span: most sets of
    candidates are a small part of the image."""
    window = _window(candidates)
    if window is None:
        return []
    inside = candidates[window]
    if edge is None:
        labels, n = ndimage.label(inside, structure=EIGHT)
    else:
        assert points is not None, "an edge is cut by how far apart its points are"
        labels, n = _connected(edge[window], inside, points[window])
    out = []
    for part in _components(labels, n, least):
        full = np.zeros_like(candidates)
        full[window] = part
        out.append(full)
    return out


def _rims_joined(parts: list[np.ndarray], points: np.ndarray, rgb: np.ndarray
                 ) -> list[np.ndarray]:
    """The parts of one surface, with those that are one open thing seen over its
    rim joined: the depth jumps at a cup's rim from its near outer wall to its far
    inner wall, which the edges cut apart. Two parts of one colour are one thing
    when they touch in the image, reach up to one height (the rim) and together
    make a round footprint narrower than a container (a cup's near and far
    halves). Two things side by side, or one behind the other, make an oblong
    one; one standing on the other reaches higher."""
    if len(parts) < 2:
        return parts
    flat = points.reshape(-1, 3)
    hues = [_hue(rgb, pixels) for pixels in parts]
    tops = [float(np.percentile(flat[np.flatnonzero(pixels), 2], 98)) for pixels in parts]
    near = [_grown(pixels, 2) for pixels in parts]
    joined = list(parts)
    alive = [True] * len(parts)
    for a in range(len(parts)):
        for b in range(a + 1, len(parts)):
            if not (alive[a] and alive[b]) or abs(tops[a] - tops[b]) > RIM_LEVEL \
                    or not (near[a] & joined[b]).any() \
                    or float(np.linalg.norm(hues[a] - hues[b])) > HUE_JUMP:
                continue
            union = joined[a] | joined[b]
            box = _min_area_box(flat[np.flatnonzero(union), :2])
            if box is None:
                continue
            _, (length, width), _, _ = box
            if length < MIN_CONTAINER_SPAN and width >= RIM_ROUND * length:
                joined[a], alive[b] = union, False
                near[a] = near[a] | near[b]
    return [pixels for pixels, keep in zip(joined, alive, strict=True) if keep]


def find_clusters(points: np.ndarray, rgb: np.ndarray, valid: np.ndarray,
                  surfaces: Sequence[Surface], owner: np.ndarray,
                  mine: np.ndarray | None = None, edge: np.ndarray | None = None,
                  eye: np.ndarray | None = None) -> list[Cluster]:
    """The clusters standing on the surfaces (see the module docstring); ``mine``
    is the robot's own pixels (:func:`self_mask`), ``eye`` the camera's position.

    A point stands on a surface if it lies above it, over its footprint or (given
    ``eye``) in front of it: where the line of sight through it meets the
    surface's plane within its footprint. The near side of a thing at the
    image's bottom edge lies nearer the robot than any of the table seen beside
    it, but it hides the table all the same."""
    h, w = valid.shape
    xy = points[..., :2]
    support = np.full((h, w), -1, dtype=np.int32)
    candidates = valid & (owner < 0)
    if mine is not None:
        candidates &= ~mine
    flat_xy = xy[candidates]
    flat_z = points[..., 2][candidates]
    best = np.full(len(flat_z), -1, dtype=np.int32)
    best_gap = np.full(len(flat_z), np.inf)
    fx, fy = np.ascontiguousarray(flat_xy[:, 0]), np.ascontiguousarray(flat_xy[:, 1])

    def above(s: Surface, reach: float, free: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """The candidates (of ``free`` ones) within ``reach`` of a footprint's box and
        at a thing's height above its plane, and those heights."""
        lo, hi = s.hull.min(axis=0) - reach, s.hull.max(axis=0) + reach
        box = (fx >= lo[0]) & (fx <= hi[0]) & (fy >= lo[1]) & (fy <= hi[1])
        idx = np.flatnonzero(box if free is None else box & free)
        gap = flat_z[idx] - s.z_at(flat_xy[idx])
        near = (gap > CLEARANCE) & (gap < MAX_OBJECT_HEIGHT)
        return idx[near], gap[near]

    for i, s in enumerate(surfaces):
        idx, gap = above(s, 0.02)
        lower = gap < best_gap[idx]
        idx, gap = idx[lower], gap[lower]
        over = s.contains(flat_xy[idx], 0.02)
        best[idx[over]] = i
        best_gap[idx[over]] = gap[over]
    if eye is not None:  # what is over no footprint, but in front of one
        for i, s in enumerate(surfaces):
            idx, _ = above(s, IN_FRONT, best < 0)
            sight = np.column_stack([flat_xy[idx], flat_z[idx]]) - eye
            a, b, c = s.plane
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (a * eye[0] + b * eye[1] + c - eye[2]) \
                    / (sight[:, 2] - a * sight[:, 0] - b * sight[:, 1])
            hidden = (t > 1.0) & s.contains(eye[:2] + t[:, None] * sight[:, :2], 0.02)
            best[idx[hidden]] = i
    support[candidates] = best
    parts: list[tuple[int, np.ndarray]] = []  # (surface, pixels)
    edge = edges(points, rgb) if edge is None else edge
    # a thing on a bottom seen in pieces may stand on two of them: one thing, on
    # the piece most of it stands on
    pieces = [group for _, group in _bottoms(surfaces)]
    pieced = {i for group in pieces for i in group}
    for group in pieces + [[i] for i in range(len(surfaces)) if i not in pieced]:
        found = _parts(np.isin(support, group), MIN_CLUSTER_PIXELS, edge, points)
        for pixels in _rims_joined(found, points, rgb):
            on = group[0] if len(group) == 1 else \
                group[int(np.argmax([(support[pixels] == i).sum() for i in group]))]
            parts.append((on, pixels))
    out: list[Cluster] = []
    walls = _containers(points, rgb, surfaces, owner, parts)
    used = {id(px) for _, members, _ in walls for px in members}
    for outer, members, bottom in walls:
        pixels = np.logical_or.reduce([*members, np.isin(owner, bottom)])
        cluster = _describe(points, rgb, pixels, surfaces[outer], outer, open_top=True)
        if cluster is not None:
            out.append(cluster)
    for i, pixels in parts:
        if id(pixels) in used:
            continue
        cluster = _describe(points, rgb, pixels, surfaces[i], i)
        if cluster is None or _holds_up(cluster, surfaces, points):
            continue
        if cluster.open_top:  # a container whose bottom is no surface in this view
            out.extend(_split_container(points, rgb, edge, cluster, surfaces[i], i))
        else:
            out.append(cluster)
    boxes = [c for c in out if c.open_top]
    kept = [c for c in out if not any(
        _corner_of(c, box) if c.open_top else _wall_of(c, box) or _bottom_of(c, box)
        for box in boxes if box is not c)]
    return [_filled(c, kept, points) if c.open_top else c for c in kept]


def _filled(box: Cluster, clusters: Sequence[Cluster], points: np.ndarray) -> Cluster:
    """A container whose fill counts the footprints of what stands in it. What is
    in a box hides its bottom and the walls behind it, and the footprint of what
    is left of the box can fill too little of its rectangle to be square: a box
    holding four blocks, two of them piled against its wall, was seen round and
    matched its landmark at 0.49."""
    inside = [c for c in clusters if c is not box and not c.open_top
              and _in_footprint(c, box, 0.0)]
    if not inside:
        return box
    flat = points.reshape(-1, 3)
    mask = np.logical_or.reduce([box.mask, *(c.mask for c in inside)])
    found = _min_area_box(flat[np.flatnonzero(mask), :2])
    return box if found is None or found[3] <= box.fill else replace(box, fill=float(found[3]))


def _in_footprint(c: Cluster, box: Cluster, margin: float) -> bool:
    dx, dy = c.centre[0] - box.centre[0], c.centre[1] - box.centre[1]
    cos, sin = math.cos(box.yaw), math.sin(box.yaw)
    along, across = dx * cos + dy * sin, -dx * sin + dy * cos
    return abs(along) < box.size[0] / 2 + margin and abs(across) < box.size[1] / 2 + margin


def _bottom_of(piece: Cluster, box: Cluster) -> bool:
    """Whether a flat piece is part of an open box's bottom (seen between the walls
    and what stands in it, too small to be a surface of its own)."""
    base = box.centre[2] - box.size[2] / 2
    return piece.top < base + BOTTOM_THICKNESS and _in_footprint(piece, box, 0.0)


BOTTOM_THICKNESS = 0.025  # m: what reaches no higher above a box's base is its bottom
CONTENT_CLEARANCE = 0.012  # m above a box's bottom: what stands in it


def _split_container(points: np.ndarray, rgb: np.ndarray, edge: np.ndarray, box: Cluster,
                     surface: Surface, index: int) -> list[Cluster]:
    """An open box seen as one cluster (its bottom split by what stands in it into
    pieces too small to be surfaces): the things standing on its bottom, inside its
    walls, apart from it; then the box, without them."""
    pixels = box.mask
    where = np.nonzero(pixels)
    p = points[where]
    cx, cy = box.centre[0], box.centre[1]
    rot = np.array([[math.cos(box.yaw), math.sin(box.yaw)],
                    [-math.sin(box.yaw), math.cos(box.yaw)]])
    local = (p[:, :2] - (cx, cy)) @ rot.T
    interior = (np.abs(local[:, 0]) < box.size[0] / 2 - WALL_BAND) \
        & (np.abs(local[:, 1]) < box.size[1] / 2 - WALL_BAND)
    if interior.sum() < MIN_CLUSTER_PIXELS:
        return [box]
    floor = float(np.percentile(p[interior, 2], 5))
    content = np.zeros_like(pixels)
    raised = interior & (p[:, 2] > floor + CONTENT_CLEARANCE) \
        & (p[:, 2] < box.top - CONTENT_CLEARANCE / 2)
    content[where[0][raised], where[1][raised]] = True
    half = np.array([box.size[0] / 2 - WALL_BAND, box.size[1] / 2 - WALL_BAND])
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    bottom = Surface((0.0, 0.0, floor), floor, corners @ rot + (cx, cy), int(interior.sum()))
    out, taken = [], np.zeros_like(pixels)
    for part in _parts(content, MIN_CLUSTER_PIXELS, edge, points):
        thing = _describe(points, rgb, part, bottom, index, open_top=False)
        if thing is not None:
            out.append(thing)
            taken |= part
    if not out:
        return [box]
    rest = _describe(points, rgb, pixels & ~taken, surface, index, open_top=True)
    return [rest or box, *out]


WALL_THICKNESS = 0.025  # m: a piece thinner than this at a box's rim is one of its walls


def _wall_of(piece: Cluster, box: Cluster) -> bool:
    """Whether a thin piece is a wall of an open box that came apart from it (its
    far wall seen over the bottom, cut off by missing returns): as tall as the box,
    along its rim."""
    return piece.size[1] <= WALL_THICKNESS and abs(piece.top - box.top) <= 0.02 \
        and _in_footprint(piece, box, 0.03)


def _corner_of(piece: Cluster, box: Cluster) -> bool:
    """Whether an open-topped piece is a corner of a larger open box that came apart
    from it (two of its walls, cut off from the rest where what stands in the box
    hides its bottom): inside its footprint, as tall, and of its colour. A cup
    standing in the box is of its own colour, or lower than the rim."""
    return piece.pixels < box.pixels and abs(piece.top - box.top) <= 0.02 \
        and _in_footprint(piece, box, 0.0) \
        and float(np.linalg.norm(_chromaticity(piece.color) - _chromaticity(box.color))) \
        <= HUE_JUMP


def _chromaticity(color: Sequence[float]) -> np.ndarray:
    c = np.asarray(color, dtype=np.float64)
    return np.asarray(c / max(float(c.sum()), 1e-9))


def _holds_up(cluster: Cluster, surfaces: Sequence[Surface], points: np.ndarray) -> bool:
    """Whether a cluster reaches up to the underside of a higher surface it stands
    partly under: a leg or the frame of a table, the walls of a drawer pulled out
    of its cabinet, not a thing on the floor."""
    base = cluster.centre[2] - cluster.size[2] / 2
    higher = [s for s in surfaces if s.height > base + 0.1 and cluster.top > s.height - 0.04]
    if not higher:
        return False
    xy = points.reshape(-1, 3)[np.flatnonzero(cluster.mask), :2]
    xy = xy[:: len(xy) // 500 + 1]
    centre = np.array([cluster.centre[:2]])
    return any(bool(s.contains(centre, 0.06)[0]) or s.contains(xy, 0.03).mean() >= 0.1
               for s in higher)


def _hue(rgb: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """The mean chromaticity of some pixels (their colour with the brightness out)."""
    c = rgb.reshape(-1, 3)[np.flatnonzero(pixels)].astype(np.float64)
    return np.asarray((c / np.maximum(c.sum(axis=1, keepdims=True), 1.0)).mean(axis=0))


def _bottoms(surfaces: Sequence[Surface]) -> list[tuple[int, list[int]]]:
    """The bottoms of open containers: each a surface lying over another (the outer
    one, under it: a box's bottom over the table) with the pieces of the same bottom,
    split in view by what stands on it (one height, footprints near)."""
    inner_of: dict[int, int] = {}  # inner surface -> outer surface
    for t, inner in enumerate(surfaces):
        below = [i for i in _below(inner, surfaces) if inner.height - surfaces[i].height < 0.3]
        if below:
            inner_of[t] = max(below, key=lambda i: surfaces[i].height)
    groups: list[list[int]] = []
    for t in inner_of:
        for group in groups:
            u = group[0]
            if inner_of[u] == inner_of[t] and abs(surfaces[u].height - surfaces[t].height) < 0.01 \
                    and _hulls_near(surfaces[u], surfaces[t], WALL_REACH):
                group.append(t)
                break
        else:
            groups.append([t])
    return [(inner_of[group[0]], group) for group in groups]


def _containers(points: np.ndarray, rgb: np.ndarray, surfaces: Sequence[Surface],
                owner: np.ndarray, parts: Sequence[tuple[int, np.ndarray]]
                ) -> list[tuple[int, list[np.ndarray], list[int]]]:
    """Open containers: a surface that lies over another one (a box's bottom over
    the table) together with the clusters along its edge (the box's walls, on the
    outer surface or the inner one). Each: (outer surface, wall pixel sets, the
    inner surfaces); what stands well inside the bottom stays a thing of its own.
    Pieces of one bottom (split in view by what stands on it) are one container.
    A box is of one colour: what differs in hue from its bottom stands in it, and
    so does what stands on its bottom and reaches well over its rim (a cup against
    a tray's near wall, whose hue is near the tray's: :func:`_over_the_rim`)."""
    found = []
    for outer, group in _bottoms(surfaces):
        bottom = np.isin(owner, group)
        beside = _grown(bottom, 4)
        hue = _hue(rgb, bottom)
        pieces = []
        for i, pixels in parts:
            if (i not in group and i != outer) or not (beside & pixels).any():
                continue
            if float(np.linalg.norm(_hue(rgb, pixels) - hue)) > HUE_JUMP:
                continue
            xy = points.reshape(-1, 3)[np.flatnonzero(pixels), :2]
            well_inside = np.logical_or.reduce(
                [surfaces[t].contains(xy, -WALL_BAND) for t in group]).mean()
            close = np.logical_or.reduce(
                [surfaces[t].contains(xy, WALL_REACH) for t in group]).mean()
            if well_inside < 0.4 and close >= 0.8:
                pieces.append((i, pixels))
        members = _over_the_rim(points, pieces, outer)
        if members:
            found.append((outer, members, group))
    return found


RIM_CLEAR = 0.02  # m over a box's rim: what reaches higher from its bottom stands in it


def _over_the_rim(points: np.ndarray, pieces: Sequence[tuple[int, np.ndarray]],
                  outer: int) -> list[np.ndarray]:
    """A box's wall pieces (each with its surface) without the things standing on its
    bottom among them: a piece on the bottom that reaches ``RIM_CLEAR`` over the rim
    and is no thin wall (``WALL_THICKNESS``). The rim is the height most of the
    pieces' pixels reach up to (their tops' median, weighted by pixels): walls are
    what there is most of, whichever parts of them are seen."""
    if not pieces:
        return []
    flat = points.reshape(-1, 3)
    seen = [flat[np.flatnonzero(px)] for _, px in pieces]
    tops = np.array([np.percentile(q[:, 2], 98) for q in seen])
    weights = np.array([len(q) for q in seen], dtype=np.float64)
    order = np.argsort(tops)
    half = np.searchsorted(np.cumsum(weights[order]), weights.sum() / 2)
    rim = float(tops[order][min(half, len(order) - 1)])

    def stands_in(k: int) -> bool:
        if pieces[k][0] == outer or tops[k] <= rim + RIM_CLEAR:
            return False
        box = _min_area_box(seen[k][:, :2])
        return box is not None and box[1][1] > WALL_THICKNESS

    return [px for k, (_, px) in enumerate(pieces) if not stands_in(k)]


def _grown(mask: np.ndarray, pixels: int) -> np.ndarray:
    """``mask`` grown by ``pixels`` (4-connected steps), worked out only around it."""
    out = np.zeros_like(mask)
    window = _window(mask)
    if window is None:
        return out
    (rows, cols), (h, w) = window, mask.shape
    rows = slice(max(0, rows.start - pixels), min(h, rows.stop + pixels))
    cols = slice(max(0, cols.start - pixels), min(w, cols.stop + pixels))
    out[rows, cols] = ndimage.binary_dilation(mask[rows, cols], iterations=pixels)
    return out


def _hulls_near(a: Surface, b: Surface, gap: float) -> bool:
    """Whether two footprints' boxes come within ``gap`` of each other."""
    alo, ahi = a.hull.min(axis=0), a.hull.max(axis=0)
    blo, bhi = b.hull.min(axis=0), b.hull.max(axis=0)
    return bool(np.all(alo - gap <= bhi) and np.all(blo - gap <= ahi))


def _describe(points: np.ndarray, rgb: np.ndarray, pixels: np.ndarray, surface: Surface,
              index: int, *, open_top: bool | None = None) -> Cluster | None:
    flat = np.flatnonzero(pixels)
    p = points.reshape(-1, 3)[flat]
    box = _min_area_box(p[:, :2])
    if box is None:
        return None
    (cx, cy), (length, width), yaw, fill = box
    base = float(surface.z_at(np.array([cx, cy])))
    heights = p[:, 2]
    top = float(np.percentile(heights, 98))
    tall = top - base
    if tall <= 0.0 or tall > MAX_OBJECT_HEIGHT - 0.02 or max(length, width) > MAX_OBJECT_SPAN \
            or tall > MAX_SLENDERNESS * max(length, width) or width < MIN_OBJECT_WIDTH \
            or tall > MAX_THINNESS * width:
        return None  # furniture or a wall (cut at the height limit), a leg of the
        # table, or a sliver of something seen edge-on (a box's wall cut off, a
        # leg at the image's corner whose few points spread along the line of sight)
    # open-topped: inside its rim, what is seen lies well below the rim
    rot = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    local = (p[:, :2] - (cx, cy)) @ rot.T
    inner = (np.abs(local[:, 0]) < 0.3 * length) & (np.abs(local[:, 1]) < 0.3 * width)
    if open_top is None:
        open_top = bool(inner.sum() >= 5 and tall > 0.04 and length >= MIN_CONTAINER_SPAN
                        and np.median(heights[inner]) < base + 0.6 * tall)
    vs, us = np.divmod(flat, pixels.shape[1])
    color = rgb.reshape(-1, 3)[flat].mean(axis=0) / 255.0
    return Cluster(
        middle=None if open_top else top_middle(p, top),
        centre=(float(cx), float(cy), base + tall / 2),
        size=(float(length), float(width), float(tall)), yaw=float(yaw),
        color=(float(color[0]), float(color[1]), float(color[2])), pixels=len(flat),
        open_top=open_top, fill=float(fill), surface=index,
        bbox=(int(us.min()), int(vs.min()), int(us.max()) + 1, int(vs.max()) + 1),
        mask=pixels)


TOP_BAND = 0.02  # m below its top: the points of a thing's top (a cup's rim)
TOP_POINTS = 20  # fewer: its top is too little seen to say where its middle is


def top_middle(p: np.ndarray, top: float) -> tuple[float, float] | None:
    """Where the middle of a thing's top is (x y), from its points within TOP_BAND
    of its top: what is put on it goes there. Of an upright thing it is the
    middle of its footprint; a pile of four cups leaning 9 degrees has its top
    rim 3.5 cm off that, and a cup let go over the footprint's middle landed on
    the rim and fell. (Not of a box, whose top is its walls' rim and what sticks
    out of it: a drop goes to the middle of the box.)"""
    band = p[p[:, 2] >= top - TOP_BAND, :2]
    if len(band) < TOP_POINTS:
        return None
    found = _min_area_box(band)
    return None if found is None else found[0]


def _min_area_box(xy: np.ndarray) -> tuple[tuple[float, float], tuple[float, float], float,
                                          float] | None:
    """The minimum-area rectangle around points in the plane (rotating calipers over
    their hull): centre, (length, width) with length the longer, the yaw of the
    longer side in (-pi/2, pi/2], and how much of the rectangle the hull fills."""
    hull = _hull(xy)
    if hull is None:
        return None
    # every edge's direction at once: the hull in each edge's frame, and its extent
    edge = np.roll(hull, -1, axis=0) - hull
    angles = np.arctan2(edge[:, 1], edge[:, 0])
    c, s = np.cos(angles), np.sin(angles)
    along = hull[:, 0][None, :] * c[:, None] + hull[:, 1][None, :] * s[:, None]
    across = hull[:, 1][None, :] * c[:, None] - hull[:, 0][None, :] * s[:, None]
    lo_a, hi_a, lo_b, hi_b = along.min(1), along.max(1), across.min(1), across.max(1)
    areas = (hi_a - lo_a) * (hi_b - lo_b)
    k = int(np.argmin(areas))
    area, angle = float(areas[k]), float(angles[k])
    mid_a, mid_b = (lo_a[k] + hi_a[k]) / 2, (lo_b[k] + hi_b[k]) / 2
    cx, cy = float(c[k] * mid_a - s[k] * mid_b), float(s[k] * mid_a + c[k] * mid_b)
    a, b = float(hi_a[k] - lo_a[k]), float(hi_b[k] - lo_b[k])
    if b > a:
        a, b, angle = b, a, angle + math.pi / 2
    yaw = (angle + math.pi / 2) % math.pi - math.pi / 2
    if yaw <= -math.pi / 2 + 1e-9:
        yaw += math.pi
    return (cx, cy), (a, b), yaw, _area(hull) / area if area > 0 else 1.0


def _area(polygon: np.ndarray) -> float:
    """The area of a simple polygon (the shoelace formula)."""
    x, y = polygon[:, 0], polygon[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)




FACE_MIN_PIXELS = 400  # a vertical face a handle is on
FACE_OFFSET_BIN = 0.01  # m
FACE_ANGLE_BIN = math.radians(5.0)
HANDLE_OUT = (0.012, 0.09)  # m in front of its face: what a hand can close around
HANDLE_SPAN = (0.04, 0.3)  # m: the length of a handle
HANDLE_HEIGHT = 0.15  # m at most


def find_handles(points: np.ndarray, rgb: np.ndarray, valid: np.ndarray,
                 distance: np.ndarray, normal: np.ndarray, eye: np.ndarray,
                 taken: np.ndarray, surfaces: Sequence[Surface] = (),
                 edge: np.ndarray | None = None) -> list[Cluster]:
    """Handles on the vertical faces in view (see the module docstring); ``eye`` is
    the camera's position, ``taken`` the pixels already explained (surfaces and
    the things on them). What rests on a surface is no handle, whatever face it
    stands in front of."""
    with np.errstate(invalid="ignore"):
        vertical = valid & ~taken & (distance < NORMALS_WITHIN) & (np.abs(normal[..., 2]) < 0.3)
    if vertical.sum() < FACE_MIN_PIXELS:
        return []
    n = normal[..., :2][vertical]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = points[vertical]
    towards = np.einsum("ij,ij->i", eye[:2] - p[:, :2], n) < 0
    n[towards] *= -1  # every normal faces the camera
    angle = np.arctan2(n[:, 1], n[:, 0])
    offset = np.einsum("ij,ij->i", p[:, :2], n)
    a_bin = np.floor(angle / FACE_ANGLE_BIN).astype(np.int64)
    o_bin = np.floor(offset / FACE_OFFSET_BIN).astype(np.int64)
    o_bin -= o_bin.min()  # from 0, so that a key decodes into its two bins
    keys, votes = np.unique(a_bin * 100_003 + o_bin, return_counts=True)
    out: list[Cluster] = []
    edge = edges(points, rgb) if edge is None else edge
    tried = np.zeros(len(p), dtype=bool)
    for key in keys[np.argsort(-votes)][:4]:
        a0, o0 = divmod(int(key), 100_003)
        near = ~tried & (np.abs(a_bin - a0) <= 1) & (np.abs(o_bin - o0) <= 1)
        if near.sum() < FACE_MIN_PIXELS:
            continue
        tried |= near
        # the face's plane: its mean normal, through its points
        direction = n[near].mean(axis=0)
        direction /= np.linalg.norm(direction)
        d0 = float(np.median(p[near][:, :2] @ direction))
        along = np.array([-direction[1], direction[0]])
        s = p[near][:, :2] @ along
        z = p[near][:, 2]
        s_lo, s_hi = np.percentile(s, [1, 99])
        z_lo, z_hi = np.percentile(z, [1, 99])
        out_of = points[..., :2] @ direction - d0
        ss = points[..., :2] @ along
        with np.errstate(invalid="ignore"):
            front = valid & ~taken & (out_of > HANDLE_OUT[0]) & (out_of < HANDLE_OUT[1]) \
                & (ss > s_lo) & (ss < s_hi) & (points[..., 2] > z_lo) \
                & (points[..., 2] < z_hi)
        for pixels in _parts(front, MIN_CLUSTER_PIXELS, edge, points):
            q = points[pixels]
            qs, qo, qz = q[:, :2] @ along, q[:, :2] @ direction - d0, q[:, 2]
            span, tall = float(np.ptp(qs)), float(np.ptp(qz))
            if not HANDLE_SPAN[0] <= span <= HANDLE_SPAN[1] or tall > HANDLE_HEIGHT \
                    or max(span, tall) < 2 * min(span, tall):
                continue  # a handle is a bar, lying or standing: twice as long as wide
            sm, zm = (qs.min() + qs.max()) / 2, (qz.min() + qz.max()) / 2
            depth = float(qo.max())  # from the face out to the handle's front
            centre = along * sm + direction * (d0 + depth / 2)
            if any(bool(s.contains(centre[None, :], 0.01)[0])
                   and -0.01 < float(qz.min() - s.z_at(centre)) < 0.03 for s in surfaces):
                continue
            yaw = (math.atan2(along[1], along[0]) + math.pi / 2) % math.pi - math.pi / 2
            vs, us = np.nonzero(pixels)
            color = rgb[pixels].mean(axis=0) / 255.0
            out.append(Cluster(
                centre=(float(centre[0]), float(centre[1]), float(zm)),
                size=(span, depth, float(np.ptp(qz))), yaw=float(yaw),
                color=(float(color[0]), float(color[1]), float(color[2])),
                pixels=int(pixels.sum()), open_top=False, fill=1.0, surface=-1,
                bbox=(int(us.min()), int(vs.min()), int(us.max()) + 1, int(vs.max()) + 1),
                mask=pixels, handle=True))
            taken = taken | pixels
    return out


SAMPLE = 60
"""Points of each cluster kept for viewers (Cluster.sample)."""


def perceive(rgb: np.ndarray, depth: np.ndarray, camera: pin.SE3, fov: float,
             sigma: float = 0.0,
             robot: Sequence[Box] = ()) -> Perceived:
    """Surfaces and clusters of one RGB-D view; ``camera`` is the camera's pose in
    the frame the answer is wanted in (the robot's base), ``sigma`` the sensor's
    depth noise at 1 m (how loosely a plane's points lie on it)."""
    points = back_project(depth, camera, fov)
    valid = np.isfinite(depth) & (depth < 7.5)
    distance = np.where(valid, depth, 0.0)
    normal = normals(points)
    surfaces, owner = find_surfaces(points, valid, distance, sigma, normal)
    mine = self_mask(points, robot, camera, fov, depth)
    edge = edges(points, rgb)
    clusters = find_clusters(points, rgb, valid, surfaces, owner, mine, edge,
                             camera.translation)
    taken = (owner >= 0) | mine
    for c in clusters:
        taken |= c.mask
    handles = find_handles(points, rgb, valid, distance, normal, camera.translation, taken,
                           surfaces, edge)
    return Perceived(surfaces, [sampled(c, points) for c in clusters + handles])


def sampled(c: Cluster, points: np.ndarray) -> Cluster:
    """The cluster with :attr:`Cluster.sample` of its points."""
    own = points[c.mask]
    return replace(c, sample=np.ascontiguousarray(own[:: max(1, len(own) // SAMPLE)][:SAMPLE]))
