"""Arm motions: collision-free paths, straight hand lines, and their timing.

A motion between two arm postures is, in order of preference:

1. the straight line in joint space, when :class:`~.collision.ArmCollision`
   finds it free at every ``RESOLUTION`` radians of the joint that moves most
   (the shortest path there is, and the one a demonstration's short steps mean);
2. else a path found by OMPL's RRT-Connect in the arm's seven-dimensional joint
   space, then shortcut by OMPL's path simplifier (vertex reduction and rope
   shortcutting, bounded in steps), within ``BUDGET`` collision checks of
   planning; no path within it is ``unreachable``. Both are counted in steps
   and checks, not seconds, so that whether a path is found, and which, does
   not depend on how fast or busy the machine is: a preview, the step after it
   and a run on another machine plan the same.

A start that collides (within the margins kept from everything, as a fingertip
left on the table) is left first by a short move to a free posture near it
(:func:`_escape`).

Approach and retreat are straight lines of the hand (:func:`hand_line`): the
hand's path in Cartesian space, followed by IK a centimetre at a time, each
posture checked.

Each straight piece of a path is timed by Ruckig (:class:`Segment`): every
joint starts and stops together, so the arm stays on the line that was
checked, within the joint velocity, acceleration and jerk limits
(``VELOCITY``, ``ACCELERATION``, ``JERK``). A spline through the waypoints
(TOPP-RA's way) would be faster
at the corners, but it leaves the checked line, and a shortcut path has few
corners. The motors are sent the timed set points at 20 Hz with their
velocities fed forward.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou
from ruckig import InputParameter, Result, Ruckig, Trajectory

from .collision import ArmCollision
from .kinematics import ArmKinematics
from .simulation import CHECK_EVERY, TIME_STEP, Simulation

ou.setLogLevel(ou.LogLevel.LOG_NONE)  # OMPL logs to standard output, where traces go

RESOLUTION = 0.02  # rad: the largest joint step between two collision checks
OMPL_RESOLUTION = 0.035  # rad, OMPL's measure: the length of a step in all seven joints
# (coarser than RESOLUTION, so the search is quicker; the path found is checked again,
# and searched for at finer steps if it fails)
OMPL_STEPS = (OMPL_RESOLUTION, RESOLUTION, RESOLUTION / 2)
"""OMPL's step in each search, in turn, while the path found fails our check. OMPL's
checks fall at other points of a line than ours do, so at its 0.02 a path can
still cut the corner of the table that ours meets between them: the right
hand raised over an empty table, folding, found a path at 0.035 and at 0.02
that failed ours, and one at 0.01 that passed (0.8 s)."""
BUDGET = 60_000
"""Collision checks of planning per motion: about 2 s of it here (30,000 a second).
A time budget made the same seed's plan succeed or not with the machine's load:
bottle seed 318's push needed 2.08 s, just over the 2 s it had."""
HAND_STEP = 0.01  # m between checked postures along a straight hand line
JUMP = 0.3  # rad: IK along a hand line that jumps further has left the line
VELOCITY = 0.9  # rad/s, every arm joint (the PR2's limits are 2.1 to 3.6; replays go slower)
ACCELERATION = 3.0  # rad/s^2
JERK = 30.0  # rad/s^3
TRACKING = 0.5  # rad behind its set point: blocked (free, no joint lags more than 0.03)
SETTLE = 1.0  # s a motion may take after its last set point to arrive
ARRIVED = 0.03  # rad
ARRIVED_GRASP = 0.005
"""rad, before the fingers close: an arm still settling onto its target after the
grasp drags what it took (a drawer's handle, which only slides, pushed the fingers
open)."""
ARRIVED_HELD = 0.1  # rad, when the hand holds something that holds it (a drawer's handle):
# the drawer lets the hand move along its runners only, so where the grasp is not
# quite where it was planned the joints cannot all reach their targets
SEED = 1  # OMPL's random seed, for every plan
ESCAPE = 0.05  # rad per joint, at most: how far a free posture near a colliding start is
ESCAPE_TRIES = 60  # postures sampled at each of three distances


@dataclass
class Path:
    """Postures to pass through, in order (the first is where the arm starts), and
    how they were found."""

    waypoints: list[np.ndarray]
    planned: bool = False  # True: by RRT-Connect; False: a straight line
    seconds: float = 0.0  # planning time (wall)
    checks: int = 0  # collision checks it took


def line_free(checker: ArmCollision, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the straight joint-space line from ``a`` to ``b`` is free (``a``
    and ``b`` included)."""
    n = max(1, math.ceil(float(np.max(np.abs(b - a))) / RESOLUTION))
    return not any(checker.collides(a + (b - a) * k / n) for k in range(n + 1))


def _escape(checker: ArmCollision, arm: ArmKinematics, start: np.ndarray
            ) -> np.ndarray | None:
    """A free posture near ``start``, which collides: the nearest of those sampled
    within ESCAPE radians of it (within a quarter, a half, then all of it), or
    None. An arm that ended a motion touching something, a fingertip on the table
    after a grasp low on it, is within the margins kept from everything, and a
    plan from there would never start; MoveIt's start-state adapter frees it the
    same way, by a short move to a free posture nearby."""
    rng = np.random.default_rng(SEED)
    for reach in (ESCAPE / 4, ESCAPE / 2, ESCAPE):
        near = start + rng.uniform(-reach, reach, (ESCAPE_TRIES, len(start)))
        bounded = ~arm.continuous  # continuous joints (forearm roll, wrist roll) wrap
        near[:, bounded] = np.clip(near[:, bounded], arm.lower[bounded], arm.upper[bounded])
        free = [q for q in near if not checker.collides(q)]
        if free:
            best: np.ndarray = min(free, key=lambda q: float(np.max(np.abs(q - start))))
            return best
    return None


def _in_the_way(checker: ArmCollision, q: np.ndarray) -> str:
    contact = checker.contact(q)
    return "" if contact is None else f" ({contact[0]} against {contact[1]})"


def plan_path(checker: ArmCollision, arm: ArmKinematics, start: np.ndarray,
              goal: np.ndarray, budget: int = BUDGET) -> Path | str:
    """A collision-free path from ``start`` to ``goal`` (see the module docstring),
    or why there is none."""
    t0, checks0 = time.perf_counter(), checker.checks
    start = np.asarray(start, dtype=float)
    continuous = arm.continuous
    goal = arm.nearest(start, np.asarray(goal, dtype=float))
    if checker.collides(goal):
        return "the goal posture collides" + _in_the_way(checker, goal)
    first: list[np.ndarray] = []  # where the arm is, when a free posture near it starts
    if checker.collides(start):
        free = _escape(checker, arm, start)
        if free is None:
            return "the arm starts in collision" + _in_the_way(checker, start)
        first, start = [start], free
    if line_free(checker, start, goal):
        return Path([*first, start, goal], False, time.perf_counter() - t0,
                    checker.checks - checks0)
    lower = np.where(continuous, np.minimum(start, goal) - np.pi, arm.lower)
    upper = np.where(continuous, np.maximum(start, goal) + np.pi, arm.upper)
    waypoints: list[np.ndarray] | None = None
    for resolution in OMPL_STEPS:
        # OMPL checks at its own step; a path that runs through something thin
        # between two of its checks is searched for again at a finer step
        left = budget - (checker.checks - checks0)
        if left <= 0:
            break
        waypoints = _rrt_connect(checker, lower, upper, start, goal, left, resolution)
        if waypoints is None or all(line_free(checker, a, b)
                                    for a, b in zip(waypoints, waypoints[1:], strict=False)):
            break
        waypoints = None
    seconds = time.perf_counter() - t0
    if waypoints is None:
        return f"no collision-free path found in {budget:,} collision checks of planning"
    return Path([*first, *waypoints], True, seconds, checker.checks - checks0)


def _rrt_connect(checker: ArmCollision, lower: np.ndarray, upper: np.ndarray,
                 start: np.ndarray, goal: np.ndarray, budget: int, resolution: float
                 ) -> list[np.ndarray] | None:
    """OMPL's RRT-Connect and path simplifier on the arm's joint space. OMPL's
    random numbers are seeded afresh for each plan, so a plan depends on its
    problem alone, not on what was planned before it in the process."""
    ou.RNG.setSeed(SEED)
    n = len(start)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(
        lambda s: not checker.collides([s[i] for i in range(n)]))
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
    a, b = space.allocState(), space.allocState()
    for i in range(n):
        a[i], b[i] = float(start[i]), float(goal[i])
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(og.RRTConnect(info))
    until = checker.checks + budget
    solved = setup.solve(ob.PlannerTerminationCondition(lambda: checker.checks >= until))
    if not solved or not setup.haveExactSolutionPath():
        setup.clear()
        return None
    path = setup.getSolutionPath()
    # shortcut by steps, not by time: a time budget makes the path depend on
    # how busy the machine is (OMPL's simplifySolution takes one)
    simplifier = setup.getPathSimplifier()
    simplifier.reduceVertices(path)
    simplifier.ropeShortcutPath(path)
    simplifier.reduceVertices(path)
    out = [np.array([path.getState(k)[i] for i in range(n)])
           for k in range(path.getStateCount())]
    setup.clear()  # OMPL's objects hold the Python checker: let them go now
    return out


def hand_line(checker: ArmCollision, arm: ArmKinematics, start: np.ndarray,
              end: pin.SE3) -> list[np.ndarray] | str:
    """Postures moving the hand on the straight line from where it is at ``start``
    to ``end`` (base frame), its orientation turning evenly, each one checked; or
    why not."""
    begin = arm.fk(start)
    steps = max(1, math.ceil(float(np.linalg.norm(end.translation - begin.translation))
                             / HAND_STEP))
    out, q = [np.asarray(start, dtype=float)], np.asarray(start, dtype=float)
    for k in range(1, steps + 1):
        target = pin.SE3.Interpolate(begin, end, k / steps)
        solution = arm.ik(target, q, restarts=0)
        if solution is None or float(np.max(np.abs(arm.nearest(q, solution.q)
                                                    - q))) > JUMP:
            return f"the hand cannot keep to a straight line ({k * HAND_STEP:.2f} m along)"
        nxt = arm.nearest(q, solution.q)
        if checker.collides(nxt):
            return "a straight line of the hand collides" + _in_the_way(checker, nxt)
        out.append(nxt)
        q = nxt
    return out


@dataclass(frozen=True)
class Segment:
    """A straight joint-space motion from rest at ``a`` to rest at ``b``, timed by
    Ruckig along the line: the path parameter s (0 to 1) gets the time-optimal,
    jerk-limited profile for the limits of the joint that moves most, so every
    joint starts and stops together and stays on the line that was checked."""

    a: np.ndarray
    b: np.ndarray
    profile: Trajectory

    @property
    def duration(self) -> float:
        return float(self.profile.duration)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities at time ``t``."""
        s, ds, _ = self.profile.at_time(t)
        return self.a + (self.b - self.a) * s[0], (self.b - self.a) * ds[0]


def timed(a: np.ndarray, b: np.ndarray) -> Segment:
    """The straight motion from rest at ``a`` to rest at ``b``, timed."""
    longest = max(float(np.max(np.abs(b - a))), 1e-9)
    otg, params, profile = Ruckig(1), InputParameter(1), Trajectory(1)
    params.current_position, params.target_position = [0.0], [1.0]
    params.max_velocity = [VELOCITY / longest]
    params.max_acceleration = [ACCELERATION / longest]
    params.max_jerk = [JERK / longest]
    result = otg.calculate(params, profile)
    if result not in (Result.Working, Result.Finished):
        raise RuntimeError(f"Ruckig could not time a motion ({result})")
    return Segment(np.asarray(a, dtype=float), np.asarray(b, dtype=float), profile)


def _merged(waypoints: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The waypoints with those on a straight line with their neighbours left out
    (a hand line's postures), so that the arm does not stop at each."""
    pts = [np.asarray(w, dtype=float) for w in waypoints]
    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        d1, d2 = pts[k] - out[-1], pts[k + 1] - pts[k]
        n1, n2 = float(np.linalg.norm(d1)), float(np.linalg.norm(d2))
        if n1 < 1e-9:
            continue
        if n2 > 1e-9 and float(d1 @ d2) / (n1 * n2) > 0.995 and n1 < 0.2:
            continue
        out.append(pts[k])
    out.append(pts[-1])
    return out


def duration(waypoints: Sequence[np.ndarray]) -> float:
    """How long following ``waypoints`` takes (s)."""
    pts = _merged(waypoints)
    return float(sum(timed(a, b).duration for a, b in zip(pts, pts[1:], strict=False)))


def follow(sim: Simulation, side: str, waypoints: Sequence[np.ndarray],
           arrived_within: float = ARRIVED) -> bool:
    """Drive arm ``side`` through ``waypoints`` under physics; False if it was
    blocked (a joint fell ``TRACKING`` behind, or it did not arrive within
    ``arrived_within`` of the last waypoint)."""
    robot = sim.robot
    pts = _merged(waypoints)
    here = robot.arm_angles(side)
    if float(np.max(np.abs(here - pts[0]))) > 1e-3:
        pts = [here, *pts]
    dt = CHECK_EVERY * TIME_STEP
    for a, b in zip(pts, pts[1:], strict=False):
        if float(np.max(np.abs(b - a))) < 1e-6:
            continue
        trajectory = timed(a, b)
        t = 0.0
        while t < trajectory.duration:
            t = min(t + dt, trajectory.duration)
            position, velocity = trajectory.at(t)
            robot.command_arm(side, position, velocity)
            sim.step(CHECK_EVERY)
            if float(np.max(np.abs(robot.arm_angles(side) - position))) > TRACKING:
                robot.command_arm(side, robot.arm_angles(side), [0.0] * len(a))
                return False
    target = pts[-1]

    def arrived() -> bool:
        return bool(np.all(np.abs(robot.arm_angles(side) - target) < arrived_within))

    return arrived() or sim.run_until(arrived, SETTLE)
