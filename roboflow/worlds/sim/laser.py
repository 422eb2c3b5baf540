"""The PR2's base laser: a planar scanner at the front of the base.

A Hokuyo UTM-30LX sits 0.275 m ahead of the base's centre and 0.30 m above the
floor, and sweeps 270 degrees. Its rays are cast with PyBullet's ``rayTestBatch``
against everything but the robot, so it sees what is really there at its
height: walls, table legs, a crate the map never knew. Navigation compares what
it sees with the map (``navigation.py``) and stops before the base runs into
something new, rather than after it stalled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bullet import p
from .simulation import FLOOR_GROUP, ROBOT_GROUP, Simulation

MOUNT = (0.275, 0.0, 0.303)  # m in the base frame (base_laser_link, base_footprint)
FIELD = math.radians(270.0)
RAYS = 271  # one a degree
RANGE = 8.0  # m the scan is read to (the UTM-30LX reaches 30 m)
SEES = 0xFFFF & ~(ROBOT_GROUP | FLOOR_GROUP)  # the collision groups its rays stop at


@dataclass
class Scan:
    """One sweep: where the rays hit (world x, y), those that hit anything."""

    hits: np.ndarray  # (n, 2)
    ranges: np.ndarray  # (n,) m from the laser


def scan(sim: Simulation) -> Scan:
    """Sweep the laser once, as the robot stands now."""
    x, y, yaw = sim.robot.base_pose()
    c, s = math.cos(yaw), math.sin(yaw)
    origin = np.array([x + c * MOUNT[0] - s * MOUNT[1], y + s * MOUNT[0] + c * MOUNT[1],
                       MOUNT[2]])
    angles = yaw + np.linspace(-FIELD / 2, FIELD / 2, RAYS)
    ends = origin + RANGE * np.column_stack([np.cos(angles), np.sin(angles),
                                             np.zeros(RAYS)])
    starts = np.repeat(origin[None, :], RAYS, axis=0)
    # the rays start inside the base's shell: they pass through the robot's own
    # bodies (and the floor), not stopping at the first one
    results = p.rayTestBatch(starts.tolist(), ends.tolist(),
                             collisionFilterMask=SEES, physicsClientId=sim.client)
    robot = sim.robot.id
    hit = [(r[3][0], r[3][1], r[2] * RANGE) for r in results if r[0] >= 0 and r[0] != robot]
    if not hit:
        return Scan(np.zeros((0, 2)), np.zeros(0))
    arr = np.array(hit)
    return Scan(arr[:, :2], arr[:, 2])
