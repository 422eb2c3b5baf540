"""An action's whole arm motion, planned before the arm moves.

From the arm's posture now, through a posture for each of the action's poses,
and back to where it started (or to tucked), every piece is found in the
planning scene of :mod:`.collision` before anything moves, so an action the
arm cannot do is ``unreachable`` with the reason, and leaves the world as it
was. Along the way the scene changes as the demonstration says it will: what
the hand closes on is attached to the hand from then on (and no longer an
obstacle), and what it lets go of is left out (it is no longer where it was
seen; a later look will tell where it is).

Each pose's posture is an IK solution that collides with nothing; IK restarts
until it finds one. Between poses the arm takes :func:`.motion.plan_path`:
the straight joint line when it is free, else RRT-Connect. Around the gripper
the hand moves on straight lines, as a PR2 grasping does:

- before closing it comes the last ``APPROACH`` metres straight in, along the
  tool's x axis (where the fingers point);
- after closing it first lifts what it took ``LIFT`` metres straight up, clear
  of what it stood on (what it held is not checked on that line);
- after opening it first backs ``RETREAT`` metres straight out;
- holding a drawer's handle, it keeps to straight lines between the poses (the
  drawer slides along with it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .collision import ArmCollision, Attached, Thing, solid_of
from .kinematics import ArmKinematics
from .motion import Path, hand_line, plan_path
from .perception import Detection

APPROACH = 0.05  # m
LIFT = 0.03  # m
RETREAT = 0.05  # m
IK_RESTARTS = 24  # collision-free IK solutions are rarer than solutions


@dataclass
class Motion:
    """One piece of an action's motion: postures to pass through (the first is
    where it starts), then what the gripper does ("" for nothing)."""

    waypoints: list[np.ndarray]
    gripper: str = ""
    planned: int = 0  # how many of its paths RRT-Connect found
    seconds: float = 0.0  # planning time, wall
    attach: Attached | None = None  # what the hand holds once the gripper closed


@dataclass
class Step:
    """A pose of the action as the planner needs it: the tool's pose in the base
    frame, the gripper there, an IK seed, and the detection the pose is relative
    to (None: the base)."""

    target: pin.SE3
    gripper: str
    seed: np.ndarray | None
    on: Detection | None


@dataclass
class Planner:
    """The arm's planning problem: one arm, the rest of the robot as it stands, and
    what the robot knows around it."""

    side: str
    arm: ArmKinematics
    posture: dict[str, float]
    things: list[Thing]
    touchable: set[str] = field(default_factory=set)
    paths: list[Path] = field(default_factory=list)

    def checker(self, held: Attached | None, *, without: Sequence[str] = ()) -> ArmCollision:
        things = [t for t in self.things if t.name.split(":")[0] not in without]
        return ArmCollision(self.side, self.posture, things, self.touchable, held)

    def path(self, checker: ArmCollision, a: np.ndarray, b: np.ndarray) -> list[np.ndarray] | str:
        found = plan_path(checker, self.arm, a, b)
        if isinstance(found, str):
            return found
        self.paths.append(found)
        return found.waypoints

    def posture_for(self, checker: ArmCollision, target: pin.SE3,
                    seeds: Sequence[np.ndarray | None]) -> np.ndarray | None:
        """A collision-free IK solution for the tool at ``target`` (base frame)."""
        for seed in seeds:
            if seed is None:
                continue
            solution = self.arm.ik(target, seed, restarts=IK_RESTARTS,
                                   accept=lambda q: not checker.collides(q))
            if solution is not None:
                return solution.q
        return None


def _shifted(target: pin.SE3, along_tool_x: float = 0.0, up: float = 0.0) -> pin.SE3:
    """``target`` moved along its own x axis, then up (base frame z)."""
    moved = target * pin.SE3(np.eye(3), np.array([along_tool_x, 0.0, 0.0]))
    return pin.SE3(moved.rotation, moved.translation + np.array([0.0, 0.0, up]))


def _attach(checker: ArmCollision, q: np.ndarray, d: Detection) -> Attached:
    """``d`` held in the hand as it stands at posture ``q``."""
    pose = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, d.yaw), np.array(d.position))
    return Attached(d.name, solid_of(d), checker.hand(q).inverse() * pose)


Home = Callable[[ArmCollision, np.ndarray, bool], "np.ndarray | str"]
"""Where the arm goes back to at the end, given the scene then, the posture the
arm is in and whether it holds something; or why there is nowhere."""


def plan_action(planner: Planner, steps: Sequence[Step], start: np.ndarray, home: Home,
                held: Attached | None, handle: bool = False
                ) -> tuple[list[Motion], list[np.ndarray]] | str:
    """The motions through ``steps`` from ``start``, and the way back ``home``; or
    why there are none (see the module docstring). ``held``: what the hand holds
    to begin with; ``handle``: whether that is a drawer's handle."""
    motions: list[Motion] = []
    q = np.asarray(start, dtype=float)
    gone: list[str] = []  # what the hand let go of
    after = ""  # what the gripper did last: "closed", "open" or ""
    previous: np.ndarray | None = None
    for k, step in enumerate(steps, start=1):
        way: list[np.ndarray] = [q]
        n_paths = len(planner.paths)
        check = planner.checker(held, without=gone)
        where = f"pose {k}"
        # out of the last grasp or release, straight
        if after:
            here = planner.arm.fk(q)
            out = _shifted(here, up=LIFT) if after == "closed" else _shifted(here, -RETREAT)
            line = hand_line(planner.checker(None if after == "closed" else held, without=gone),
                             planner.arm, q, out)
            if isinstance(line, str):
                return f"{where}: {'lifting' if after == 'closed' else 'backing out'}: {line}"
            way += line[1:]
            q = way[-1]
        closing = step.gripper == "closed" and held is None and not handle
        opening = step.gripper == "open" and (held is not None or handle)
        goal = planner.posture_for(check, step.target, [step.seed, previous, q])
        if goal is None:
            return f"{where}: no collision-free IK solution"
        if closing:  # the approach: to a pose short of it, then straight in
            pre_target = _shifted(step.target, -APPROACH)
            pre = planner.posture_for(check, pre_target, [goal, step.seed, q])
            if pre is None:
                return f"{where}: no collision-free IK solution {APPROACH:.2f} m before it"
            found = planner.path(check, q, pre)
            if isinstance(found, str):
                return f"{where}: {found}"
            line = hand_line(check, planner.arm, pre, step.target)
            if isinstance(line, str):
                return f"{where}: the approach: {line}"
            way += found[1:] + line[1:]
        elif handle:
            line = hand_line(check, planner.arm, q, step.target)
            if isinstance(line, str):
                return f"{where}: pulling the handle: {line}"
            way += line[1:]
        else:
            found = planner.path(check, q, goal)
            if isinstance(found, str):
                return f"{where}: {found}"
            way += found[1:]
        q = way[-1]
        new_paths = planner.paths[n_paths:]
        motions.append(Motion(way, step.gripper if (closing or opening) else "",
                              sum(p.planned for p in new_paths),
                              sum(p.seconds for p in new_paths)))
        after = "closed" if closing else "open" if opening else ""
        if closing and step.on is not None:
            if step.on.role == "handle":
                handle = True
            else:
                held = motions[-1].attach = _attach(check, q, step.on)
                gone.append(step.on.name)
        elif opening:
            held, handle = None, False
        previous = q
    back = [q]
    if after == "open":
        line = hand_line(planner.checker(None, without=gone), planner.arm, q,
                         _shifted(planner.arm.fk(q), -RETREAT))
        if isinstance(line, str):
            return f"going back: backing out: {line}"
        back += line[1:]
    check = planner.checker(held, without=gone)
    rest = home(check, back[-1], held is not None or handle)
    if isinstance(rest, str):
        return f"going back: {rest}"
    found = planner.path(check, back[-1], rest)
    if isinstance(found, str):
        return f"going back: {found}"
    return motions, back + found[1:]
