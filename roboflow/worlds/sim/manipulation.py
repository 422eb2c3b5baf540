"""Manipulate: a demonstrated action performed on the objects the robot sees now.

The paper's conditions, in order (Sec. III-B):

1. every landmark of the action is matched one-to-one to a detected object at
   least ``similarity`` alike, else ``not_found``;
2. every pose, placed relative to its matched object (or the base), has an IK
   solution, else ``unreachable``;
3. the arm moves through the poses under physics (joint-space motion at
   realistic speed), opening and closing the gripper as demonstrated, then back
   to where it started;
4. the motion finished unblocked and every grasp held, else ``failed``.

Landmark frames are the top centre of the object as it is seen, with the
orientation of the robot base, so a pose demonstrated relative to a block
follows the block, and one on top of a cup goes on top of a pile of cups.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from roboflow.procedures.library import Action, Landmark

from .kinematics import quat_to_rot
from .perception import Detection
from .robot import ARM_SPEED, GRIPPER_CLOSED, GRIPPER_OPEN, TUCKED, UNTUCK_VIA
from .simulation import TIME_STEP, Simulation

GRIP_TIME = 0.5  # s to open or close the gripper
JOINT_TOLERANCE = 0.03  # rad: a motion has arrived
SEGMENT = 0.1  # s between set points along an arm trajectory
ACCEL_TIME = 0.3  # s an arm takes to reach its full speed, and to stop
MIN_MOTION = 0.2  # s the shortest arm motion takes


def similarity(landmark: Landmark, seen: Detection) -> float:
    """How alike a detection is to a landmark, from 0 to 1.

    Size counts as much as colour; another shape halves the score, so a loose
    threshold lets other kinds of objects stand in (paper Fig. 4 d-e).
    """
    size = np.mean([abs(a - b) / max(a, b, 1e-6) for a, b in zip(landmark.size, seen.size,
                                                                   strict=True)])
    color = np.linalg.norm(np.subtract(landmark.color, seen.color)) / math.sqrt(3)
    score = 0.5 * max(0.0, 1 - float(size)) + 0.5 * max(0.0, 1 - float(color))
    return score * (1.0 if landmark.shape == seen.shape else 0.5)


def is_inside(seen: Detection, detections: Sequence[Detection]) -> bool:
    """Whether a detection stands inside a detected container."""
    return any(
        c.role == "container" and c is not seen
        and abs(seen.position[0] - c.position[0]) < c.size[0] / 2
        and abs(seen.position[1] - c.position[1]) < c.size[1] / 2
        and seen.position[2] < c.position[2] + c.size[2] / 2
        for c in detections)


def match(landmarks: Sequence[Landmark], detections: Sequence[Detection],
          threshold: float) -> list[Detection] | None:
    """A one-to-one assignment of detections to landmarks with every pair at least
    ``threshold`` alike, or None. Landmarks are served in the order the action uses
    them: the first gets the most alike object that leaves a match for the others,
    and so on (the cup to pick up is a single cup; the pile is what it goes on).
    Ties go to the object nearest the robot."""
    candidates = []
    for lm in landmarks:
        fits = [(similarity(lm, d), d) for d in detections
                if is_inside(d, detections) == lm.inside]
        fits = [(s, d) for s, d in fits if s >= threshold]
        fits.sort(key=lambda sd: (-sd[0], math.hypot(sd[1].position[0], sd[1].position[1])))
        if not fits:
            return None
        candidates.append(fits[:6])
    best: tuple[tuple[float, ...], list[Detection]] | None = None
    for combo in itertools.product(*candidates):
        ids = [d.body for _, d in combo]
        if len(set(ids)) != len(ids):
            continue
        key = tuple(s for s, _ in combo)  # in the order the action uses its landmarks
        if best is None or key > best[0]:
            best = (key, [d for _, d in combo])
    return None if best is None else best[1]


def landmark_frame(base: pin.SE3, seen: Detection) -> pin.SE3:
    """The frame a pose is relative to: the top centre of what was seen, with the
    orientation of the robot base. The top, so that what was put on a cup is put
    on top of a pile of them, and what was dropped into a box clears its rim."""
    top = np.array(seen.position) + [0.0, 0.0, seen.size[2] / 2]
    return pin.SE3(base.rotation, top)


@dataclass
class Plan:
    """Joint targets for each pose of an action, and what the gripper does there."""

    side: str
    targets: list[np.ndarray]
    grippers: list[str]


def plan(sim: Simulation, action: Action, matched: Sequence[Detection]) -> Plan | None:
    """IK for every pose placed on the matched objects; None if one is unreachable."""
    base = sim.base_transform()
    base_inv = base.inverse()
    frames = {lm.name: landmark_frame(base, d)
              for lm, d in zip(action.landmarks, matched, strict=True)}
    arm = sim.arms[action.arm]
    targets: list[np.ndarray] = []
    previous: np.ndarray | None = None
    for pose in action.poses:
        rel = pin.SE3(quat_to_rot(np.array(pose.orientation)), np.array(pose.position))
        target = rel if pose.frame == "base" else base_inv * frames[pose.frame] * rel
        seed = np.array(pose.seed) if len(pose.seed) == 7 else previous
        solution = arm.ik(target, seed)
        if solution is None and previous is not None:
            solution = arm.ik(target, previous)
        if solution is None:
            return None
        targets.append(solution.q)
        previous = solution.q
    return Plan(action.arm, targets, [p.gripper for p in action.poses])


@dataclass(frozen=True)
class Ramp:
    """How far along its path (0 to 1) a motion is at each moment: the joints speed
    up and slow down over ``ACCEL_TIME`` and go at full speed in between (or, for
    a short motion, speed up half way and slow down again). Starting and stopping
    at once would jerk what the hand carries: a pile of cups falls over."""

    cruise: float  # s the whole path takes at full speed

    @property
    def ramp(self) -> float:
        return min(ACCEL_TIME, self.cruise)

    @property
    def duration(self) -> float:
        return max(self.cruise + self.ramp, MIN_MOTION)

    def at(self, t: float) -> float:
        speed = 1.0 / self.cruise  # path per second at full speed
        ramp, end = self.ramp, self.cruise + self.ramp
        if t <= 0:
            return 0.0
        if t >= end:
            return 1.0
        if t < ramp:
            return 0.5 * speed * t * t / ramp
        if t > end - ramp:
            return 1.0 - 0.5 * speed * (end - t) ** 2 / ramp
        return speed * (t - ramp / 2)


def move_arm(sim: Simulation, side: str, target: np.ndarray) -> bool:
    """Move one arm to joint angles under physics along the straight line in joint
    space, at the arm's speed with smooth starts and stops (:class:`Ramp`); False if
    it did not get there (blocked)."""
    robot = sim.robot
    start = robot.arm_angles(side)
    delta = np.asarray(target) - start
    ramp = Ramp(max(float(np.abs(delta).max()) / ARM_SPEED, 1e-6))
    segments = max(1, math.ceil(ramp.duration / SEGMENT))
    for k in range(1, segments + 1):
        robot.command_arm(side, start + delta * ramp.at(ramp.duration * k / segments), SEGMENT)
        sim.step(round(SEGMENT / TIME_STEP))

    def arrived() -> bool:
        err = robot.arm_angles(side) - target
        err = (err + np.pi) % (2 * np.pi) - np.pi
        return bool(np.all(np.abs(err) < JOINT_TOLERANCE))

    return arrived() or sim.run_until(arrived, 1.0)


def is_tucked(sim: Simulation, side: str) -> bool:
    return bool(np.max(np.abs(sim.robot.arm_angles(side) - TUCKED[side])) < 0.05)


def untuck(sim: Simulation, side: str) -> bool:
    """From tucked to working height, through postures that clear a table."""
    return all(move_arm(sim, side, np.array(q)) for q in UNTUCK_VIA[side])


def tuck(sim: Simulation, side: str) -> bool:
    """Back to tucked for driving, the way :func:`untuck` came."""
    if is_tucked(sim, side):
        return True
    return all(move_arm(sim, side, np.array(q))
               for q in (*reversed(UNTUCK_VIA[side]), TUCKED[side]))


def execute(sim: Simulation, p: Plan) -> bool:
    """Run the motion; True when it finished unblocked and every grasp held.

    An arm that starts tucked is untucked first and tucked again at the end; any
    other arm goes back to where it started."""
    side = p.side
    start = sim.robot.arm_angles(side)
    was_tucked = is_tucked(sim, side)
    if was_tucked and not untuck(sim, side):
        tuck(sim, side)
        return False
    ok = True
    holding = sim.held(side) is not None
    for target, gripper in zip(p.targets, p.grippers, strict=True):
        if not move_arm(sim, side, target):
            ok = False  # blocked
            break
        if holding and sim.held(side) is None:
            ok = False  # slipped on the way
            break
        if gripper == "closed" and not holding:
            if sim.grasp(side) is None:
                ok = False  # nothing between the fingers
                sim.robot.command_gripper(side, GRIPPER_CLOSED)
                sim.settle(GRIP_TIME)
                break
            sim.robot.command_gripper(side, 0.15)
            sim.settle(GRIP_TIME)
            holding = True
        elif gripper == "open" and holding:
            sim.release(side)
            sim.robot.command_gripper(side, GRIPPER_OPEN)
            sim.settle(GRIP_TIME)
            holding = False
    if not ok and sim.held(side) is not None:
        sim.release(side)
    if sim.held(side) is None:  # an action may end holding what it picked up
        sim.robot.command_gripper(side, GRIPPER_OPEN)
    returned = tuck(sim, side) if was_tucked else move_arm(sim, side, start)
    return ok and returned
