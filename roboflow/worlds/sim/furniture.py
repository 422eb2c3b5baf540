"""Furniture that moves, as the robot's map knows it: a cabinet's drawer, placed
where its seen handle says it is.

The map knows each drawer's shape and that it slides on its runners; how far
it is out is what perception tells, by the handle it sees in front of it. Both
the arm planner (the drawer is an obstacle, and what stands in it goes along
with it) and perception (the drawer's own walls are no objects) use this.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .bodies import Solid, drawer_solid, handle_closed
from .scene import Drawer

HANDLE_DEPTH = 0.0175  # m from a handle's bar to the middle of the handle as seen
WALL_MARGIN = 0.015  # m around a drawer's wall within which what is seen is the wall


Point = Sequence[float] | np.ndarray
"""A point in the world: a tuple or an array."""


def _frame(position: Sequence[float], yaw: float) -> pin.SE3:
    return pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, yaw), np.asarray(position, dtype=float))


def opening_at(spec: Drawer, handle: Point, clip: bool = True) -> float | None:
    """How far the drawer of ``spec`` is out, if a handle seen at ``handle`` is its
    handle (in front of the cabinet's drawer, over its runners), else None.
    ``clip``: within its travel; else as far as the handle's place says."""
    local = _frame((*spec.at, 0.0), spec.yaw).actInv(np.asarray(handle, dtype=float))
    bottom = spec.size[2] - spec.TOP_GAP - spec.drawer_height
    if abs(local[1]) > spec.size[1] / 2 or not bottom < local[2] < bottom + spec.drawer_height:
        return None
    out = handle_closed(spec) + HANDLE_DEPTH - float(local[0])
    return min(max(out, 0.0), spec.travel) if clip else out


def short_of_closed(spec: Drawer, handle: Point, took: Point, point: Point) -> np.ndarray:
    """Where a hand that took the handle seen at ``handle`` with its tool at
    ``took`` (world frame) can go towards ``point``: the same, unless the drawer
    would be pushed past closed into the cabinet; then as far as closed, along the
    runners. (A push shown on a drawer open 19 cm pushes a drawer opened 17.5 cm
    1.5 cm into the cabinet's front, where the hand has no posture.)"""
    to = np.asarray(point, dtype=float)
    out = opening_at(spec, np.asarray(handle, dtype=float) + to - np.asarray(took, dtype=float),
                     clip=False)
    if out is None or out >= 0.0:
        return to
    runner = np.array([math.cos(spec.yaw), math.sin(spec.yaw), 0.0])  # the cabinet's x
    return np.asarray(to + out * runner)


def drawer_at(spec: Drawer, handle: Sequence[float]) -> Solid | None:
    """The drawer of ``spec`` in the world, if a handle seen at ``handle`` is its
    handle, else None."""
    opening = opening_at(spec, handle)
    if opening is None:
        return None
    drawer = drawer_solid(spec, opening)
    cabinet = _frame((*spec.at, 0.0), spec.yaw)
    return Solid(drawer.boxes, tuple(cabinet.act(np.array(drawer.position))), spec.yaw)


def stands_in(drawer: Solid, point: Point) -> bool:
    """Whether ``point`` is in the drawer: within its bottom's footprint, from its
    bottom to a little over its rim."""
    (hx, hy, _), _ = drawer.boxes[0]  # the bottom
    local = _frame(drawer.position, drawer.yaw).actInv(np.asarray(point, dtype=float))
    height = 2 * drawer.boxes[1][0][2]  # the front's
    return bool(abs(local[0]) < hx and abs(local[1]) < hy and -0.01 < local[2] < height + 0.05)


def in_wall(drawer: Solid, point: Sequence[float]) -> bool:
    """Whether ``point`` lies in one of the drawer's walls (front, back, sides),
    within ``WALL_MARGIN``: what is seen there is the drawer itself."""
    local = _frame(drawer.position, drawer.yaw).actInv(np.asarray(point, dtype=float))
    for half, offset in drawer.boxes[1:]:
        if np.all(np.abs(local - np.asarray(offset)) <= np.asarray(half) + WALL_MARGIN):
            return True
    return False
