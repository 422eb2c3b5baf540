"""Hollow paper cups that nest: a tapered shell, and its convex pieces.

A physics engine collides convex shapes, so a hollow thing is given to it as a
set of convex pieces (a convex decomposition). A cup's shell decomposes exactly:
each of ``SEGMENTS`` slices of its wall between two angles is a convex solid (the
hull of its 8 corners, inner and outer, at the bottom and at the rim), and its
bottom is a convex prism. The pieces go into one Wavefront OBJ, an object each:
PyBullet makes every object of a mesh file one convex hull of a compound shape,
as it does with the output of V-HACD. V-HACD on the same shell (PyBullet's
``vhacd``) took 0.8 s for 12 hulls at its default resolution and 14.7 s for 20
at 10^6 voxels, and its hulls only approximate the wall; these are exact, and
take no time.

The taper lets one cup sink into another until its outer wall meets the inner
wall of the one below: a cup stands ``pitch()`` above the bottom of the cup it
nests in, as paper cups do, held by nothing but their walls.
"""

from __future__ import annotations

import hashlib
import math
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from roboflow.atomic import atomic_write_text

from .assets import cache_dir

SEGMENTS = 32  # slices of the wall
BOTTOM_RATIO = 0.65  # the bottom's diameter over the rim's
WALL = 0.003  # m, the wall's thickness (horizontal)
FLOOR = 0.004  # m, the bottom's thickness
CUP_SPINNING = 0.013
"""m: the torque about a contact's normal friction holds, per newton pressing: a
friction coefficient of 1 over a 2 cm bottom (2/3 of its radius). Without it a
pile of nested cups turned and walked, 7 cm in 5 s, each contact between the
walls' pieces nudging it anew."""
CUP_ROLLING = 0.002  # m: a paper cup's rolling resistance (about 0.03) times its radius


def pitch(diameter: float, height: float) -> float:
    """How far above the bottom of the cup below a nested cup's bottom stands:
    where its outer wall meets the inner wall of the one below."""
    taper = (1.0 - BOTTOM_RATIO) * diameter / 2 / height  # radius gained per metre up
    return WALL / taper


def _ring(radius: float, z: float, a: float, b: float) -> list[tuple[float, float, float]]:
    return [(radius * math.cos(t), radius * math.sin(t), z) for t in (a, b)]


def _obj(diameter: float, height: float) -> str:
    """The cup's pieces as a Wavefront OBJ, centred on the cup's middle."""
    top, bottom = diameter / 2, BOTTOM_RATIO * diameter / 2
    lo, hi = -height / 2, height / 2
    pieces: list[list[tuple[float, float, float]]] = []
    # the walls stand on the bottom, which alone meets what the cup stands on:
    # walls reaching down to it as well made a pile of cups walk over the table
    # (7 cm in 5 s), as each step's contacts came from other pieces
    base = lo + FLOOR
    low = bottom + (top - bottom) * FLOOR / height
    for k in range(SEGMENTS):
        a, b = 2 * math.pi * k / SEGMENTS, 2 * math.pi * (k + 1) / SEGMENTS
        pieces.append(_ring(low, base, a, b) + _ring(low - WALL, base, a, b)
                      + _ring(top, hi, a, b) + _ring(top - WALL, hi, a, b))
    floor = [(bottom * math.cos(t), bottom * math.sin(t), z)
             for z in (lo, lo + FLOOR)
             for t in (2 * math.pi * k / SEGMENTS for k in range(SEGMENTS))]
    pieces.append(floor)
    lines = ["# a nesting cup: one object per convex piece (roboflow.worlds.sim.cups)"]
    first = 1
    for i, corners in enumerate(pieces):
        lines.append(f"o piece{i}")
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in corners]
        lines += _hull_faces(corners, first)
        first += len(corners)
    return "\n".join(lines) + "\n"


def _hull_faces(corners: list[tuple[float, float, float]], first: int) -> list[str]:
    """Faces of a piece (its convex hull, as scipy finds it), outward: PyBullet
    takes the hull of an object's vertices for collisions, and the renderer
    draws the faces."""
    pts = np.array(corners)
    hull = ConvexHull(pts)
    centre = pts.mean(axis=0)
    out = []
    for tri in hull.simplices:
        a, b, c = pts[tri]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:
            tri = tri[[0, 2, 1]]
        out.append("f " + " ".join(str(first + int(i)) for i in tri))
    return out


@lru_cache(maxsize=16)
def cup_mesh(diameter: float, height: float) -> Path:
    """The OBJ file of a cup of rim ``diameter`` and ``height`` (cached on disk)."""
    text = _obj(diameter, height)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = cache_dir() / f"cup_{digest}.obj"
    if not path.exists():
        atomic_write_text(path, text)
    return path
