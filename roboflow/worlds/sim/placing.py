"""Before letting go of a cup on a pile: one look at the held cup over it.

The plan puts the hand where the first look said the pile was, and assumes the
cup sits in the hand as the first look and the grasp said. Each of those is a
few millimetres off: the head's pointing error (3 mrad, about 3 mm at the
table, one error for the whole look), the cup turning 2 to 5 degrees in the
fingers as they close, and the cup being seen in part. Over five-cup runs the
held cup's bottom hovered 3.3 mm off the middle of the pile's rim (median; 6.7
mm at the 90th percentile) where it had 6 mm of room to go in: the cup met the
rim while the hand still held it, and wedged.

So the hand, holding the cup over the pile, looks once more. In one view both
the held cup's wall and the pile's rim are seen, and the pointing error moves
both alike: the offset between them is measured with it cancelled. The held
cup is fitted as a cone whose rim is as wide as the cup was seen, its axis free
to lean and its taper free; the rim's middle is found as every top's middle is
(:func:`.cloud.top_middle`). The release then moves by how far the rim is
from where it was seen, less how far the cup's bottom is from where the
demonstration's grasp puts it. On 49 such views of five-cup runs (seeds 10 to
29) the offset left was 2.2 mm (median; 4.2 mm at the 90th percentile, 5.7 at
worst); 6 more views were refused.

A view that shows too little of either, or fits badly, or asks for a shift
larger than the plan's errors ever were, changes nothing: the plan stands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .cloud import top_middle

RIM_NEAR = 0.06  # m across from where the first look put the pile's top: its rim's points
RIM_BELOW, RIM_ABOVE = 0.02, 0.006  # m below and above that top: the rim's band
HELD_NEAR = 0.07  # m across from the tool point: the held cup's points
HELD_ABOVE = 0.015  # m over the pile's top: where the held cup's points start
HELD_BELOW_TOOL = 0.005  # m under the tool point: where they end (the fingers)
MIN_RIM, MIN_HELD = 40, 60  # points: fewer, and the view says too little
FIT_RMS = 0.003  # m: a worse fit of the held cup's wall is not trusted
MAX_SHIFT = 0.02  # m: a larger shift is a wrong view, not a wrong plan
MAX_LEAN = 0.2  # of the held cup's axis: run per metre up (11 degrees)


HOVER = 0.02  # m across: a hand this near over where it lets go is over the pile


def hovers(tool: np.ndarray, release: np.ndarray) -> bool:
    """Whether the tool point (world) is over where the release puts it, above it:
    the held cup and the pile's rim are both in view, and apart."""
    return bool(np.hypot(*(tool[:2] - release[:2])) < HOVER and tool[2] > release[2])


@dataclass(frozen=True)
class Held:
    """What the robot knows of the cup in its hand: its rim's diameter and its
    height as seen, and where the plan believes its bottom is now (world)."""

    diameter: float
    height: float
    bottom: np.ndarray


def rim_middle(points: np.ndarray, top: np.ndarray) -> np.ndarray | None:
    """The middle of the rim seen near ``top`` (world, where the first look put
    the pile's top), x y; None if too little of it is seen."""
    near = np.hypot(points[:, 0] - top[0], points[:, 1] - top[1]) < RIM_NEAR
    band = points[near & (points[:, 2] > top[2] - RIM_BELOW) & (points[:, 2] < top[2] + RIM_ABOVE)]
    if len(band) < MIN_RIM:
        return None
    middle = top_middle(band, float(band[:, 2].max()))
    return None if middle is None else np.array(middle)


def held_bottom(points: np.ndarray, tool: np.ndarray, held: Held, above: float
                ) -> np.ndarray | None:
    """The middle of the held cup's bottom (world, x y) as its wall is seen, from
    ``above`` (z, metres) up to the fingers; None if too little of it is seen or
    the fit is poor.

    The wall is a cone: radius ``diameter / 2`` at the rim, narrowing down by a
    taper fitted with the axis's lean, both from the points. Only the near side
    is seen, so the radius there says where the axis is; the rim's diameter,
    seen whole in the first look, fixes it."""
    near = np.hypot(points[:, 0] - tool[0], points[:, 1] - tool[1]) < HELD_NEAR
    wall = points[near & (points[:, 2] > above) & (points[:, 2] < tool[2] - HELD_BELOW_TOOL)]
    if len(wall) < MIN_HELD:
        return None
    rim_radius, height, zb = held.diameter / 2, held.height, float(held.bottom[2])
    up = wall[:, 2] - zb

    def off(c: np.ndarray) -> np.ndarray:
        x, y, lean_x, lean_y, taper = c
        radius = np.hypot(wall[:, 0] - x - lean_x * up, wall[:, 1] - y - lean_y * up)
        return np.asarray(radius - (rim_radius - (height - up) * taper))

    start = np.array([*held.bottom[:2], 0.0, 0.0, 0.0])
    bound = rim_radius / height
    fit = least_squares(off, start, loss="soft_l1", f_scale=0.002,
                        bounds=([-np.inf, -np.inf, -MAX_LEAN, -MAX_LEAN, 0.0],
                                [np.inf, np.inf, MAX_LEAN, MAX_LEAN, bound]))
    residual = off(fit.x)
    inliers = np.abs(residual) < 3 * FIT_RMS
    if inliers.mean() < 0.8 or float(np.sqrt(np.mean(residual[inliers] ** 2))) > FIT_RMS:
        return None
    return np.asarray(fit.x[:2])


def release_shift(points: np.ndarray, tool: np.ndarray, held: Held, top: np.ndarray
                  ) -> np.ndarray | None:
    """How far (world, x y) to move the release so that the held cup goes where
    the plan meant it to relative to the pile: (rim seen now - top seen before)
    - (bottom seen now - bottom believed now). None: the view says nothing sure,
    the plan stands."""
    rim = rim_middle(points, top)
    if rim is None:
        return None
    bottom = held_bottom(points, tool, held, float(top[2]) + HELD_ABOVE)
    if bottom is None:
        return None
    shift = (rim - top[:2]) - (bottom - held.bottom[:2])
    return shift if float(np.linalg.norm(shift)) <= MAX_SHIFT else None
