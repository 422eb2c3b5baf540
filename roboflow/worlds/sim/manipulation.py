"""Manipulate: a demonstrated action performed on the objects the robot sees now.

The paper's conditions, in order (Sec. III-B):

1. every landmark of the action is matched one-to-one to a detected object at
   least ``similarity`` alike, else ``not_found``;
2. every pose, placed relative to its matched object (or the base), has an IK
   solution, else ``unreachable``;
3. the arm moves through the poses under physics (joint-space motion at
   realistic speed), opening and closing the gripper as demonstrated, then back
   to where it started;
4. the motion finished unblocked and every grasp held, else ``failed``;
5. looking again, the robot sees what the demonstration did (each moved landmark
   where it ended then, relative to the landmark it was let go at; the hand
   holding something or not), else ``failed`` (post-conditions).

Landmark frames are the top centre of the object as it is seen (where the
camera saw the middle of its top: a leaning pile's rim), turned by the
object's yaw, so a pose demonstrated relative to a block follows the block as it
lies, and one on top of a cup goes on top of a pile of cups. A pose shown in the
lower half of an object (not a handle) keeps its height over the object's
bottom instead (:func:`pose_target`): a side grasp low on a pile takes it by its
lowest cup however tall the pile is, and on a single cup it does not put the
forearm in the table. A square block
looks the same turned by a quarter, an oblong one by a half, a round one by any
angle: of the yaws the object may have, the frame takes the one nearest the
yaw demonstrated (relative to the robot), and a round object's frame keeps the
demonstrated one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from scipy.optimize import linear_sum_assignment

from roboflow.procedures.criteria import Criteria, Description
from roboflow.procedures.library import Action, Effect, Landmark

from . import placing
from .arm_plan import Motion, Planner, Step, plan_action
from .collision import ArmCollision, Attached, Thing, together
from .furniture import Point, drawer_at, opening_at, short_of_closed, stands_in
from .kinematics import arm_joint_names, quat_to_rot
from .motion import ARRIVED, ARRIVED_GRASP, ARRIVED_HELD, follow
from .perception import SQUARE, Detection, is_square
from .robot import GRIP_STILL, GRIP_TICK, GRIPPER_OPEN, READY, TUCKED
from .scene import Drawer
from .selection import described, is_inside, property_fit, rank_key, satisfied, similarity
from .simulation import TIME_STEP, Simulation

GRIP_TIME = 0.5  # s to open the gripper, and for what it let go to settle
GRIP_TIMEOUT = 1.5  # s the fingers are given to close


def grip(sim: Simulation, side: str) -> bool:
    """Close the gripper of ``side`` until its fingers stop, as the PR2's gripper
    action does, then steady what both pads press on (:meth:`Simulation.grasp`).
    Whether the robot feels it holds something: the fingers stopped short of shut.
    The gripper's controller ticks at 60 Hz (:meth:`PR2.close_gripper`)."""
    robot = sim.robot
    limit = sim.steps + round(GRIP_TIMEOUT / TIME_STEP)
    still = 0
    while sim.steps < limit and still < GRIP_STILL:
        robot.close_gripper(side)
        sim.step(GRIP_TICK)
        still = still + 1 if robot.fingers_still(side) else 0
    if not robot.feels_held(side):
        return False
    sim.grasp(side)
    return True


PRIORITY = 10.0  # how much more each landmark's similarity weighs than the next one's
NEAR_WEIGHT = 1e-4  # of similarity per metre from the robot: ties go to the nearer object
RANK_WEIGHT = 10.0  # of similarity per place in a criterion's rank: the rank decides


@dataclass(frozen=True)
class Match:
    """The objects matched to an action's landmarks (None where it failed), and
    each landmark's best similarity, to say why a match failed."""

    matched: list[Detection] | None
    best: list[float]
    alike: int = 0  # objects at least as alike as the threshold to some landmark
    why: tuple[str, ...] = ()  # landmarks whose criteria left no object, and why

    def reason(self, landmarks: Sequence[Landmark], threshold: float) -> str:
        if self.why:
            return "; ".join(self.why)
        short = [f"{lm.name}: best match {b:.2f} < {threshold:.2f}"
                 for lm, b in zip(landmarks, self.best, strict=True) if b < threshold]
        if short:
            return "; ".join(short)
        names = ", ".join(lm.name for lm in landmarks)
        return (f"{len(landmarks)} landmarks ({names}) but {self.alike} "
                f"object{'' if self.alike == 1 else 's'} seen alike enough to them")


def landmark_fit(lm: Landmark, c: Criteria | None, d: Detection,
                 detections: Sequence[Detection], threshold: float) -> tuple[float, bool]:
    """How alike ``d`` is to a landmark, and whether it may stand for it, before
    relations and rank: the chosen properties of its criteria, else the overall
    similarity at ``threshold``; inside a container as it was demonstrated, unless
    the criteria say where it must be."""
    if (c is None or not c.where) and is_inside(d, detections) != lm.inside:
        return 0.0, False
    if c is None or c.properties is None or not c.properties.chosen():
        alike = similarity(lm, d)
        return alike, alike >= threshold
    fit = property_fit(lm, d, c.properties)
    return (fit, True) if fit is not None else (0.0, False)


def landmark_others(landmarks: Sequence[Landmark], detections: Sequence[Detection],
                    threshold: float, criteria: Mapping[str, Criteria]
                    ) -> Callable[[str | Description], list[Detection]]:
    """What a relation's ``to`` stands for among ``detections``: the objects that fit
    the landmark it names (:func:`landmark_fit`), or its description."""
    by_name = {lm.name: lm for lm in landmarks}

    def others(to: str | Description) -> list[Detection]:
        if isinstance(to, str):
            lm = by_name.get(to)
            return [] if lm is None else [
                d for d in detections
                if landmark_fit(lm, criteria.get(lm.name), d, detections, threshold)[1]]
        return described(to, detections)

    return others


def match(landmarks: Sequence[Landmark], detections: Sequence[Detection], threshold: float,
          robot: Sequence[float] = (0.0, 0.0), criteria: Mapping[str, Criteria] | None = None,
          base: pin.SE3 | None = None) -> Match:
    """A one-to-one assignment of detections to landmarks, every pair at least
    ``threshold`` alike (pr2_pbd's descriptor comparison), found for all the
    action's landmarks at once by an optimal assignment (Hungarian method), so a
    landmark never takes the only object another one could have.

    Among the assignments that match every landmark, the landmarks the action uses
    first get the more alike objects (each landmark's similarity weighs PRIORITY
    times the next one's): the cup to pick up is a single cup, and the pile is
    what it goes on. Ties go to the objects nearest the robot (at ``robot``, x y).

    A landmark's ``criteria`` (:mod:`.selection`) change what fits it: the chosen
    properties instead of the similarity, the relations its object must stand in
    (which also stand in for where it was demonstrated, inside a container or
    not), and a rank that decides among those that fit. ``base``: the robot's
    pose, for left and right (default: at ``robot``, facing +x)."""
    criteria = criteria or {}
    base = base if base is not None else pin.SE3(np.eye(3), np.array([*robot[:2], 0.0]))
    n, m = len(landmarks), len(detections)
    if n == 0:
        return Match([], [])
    alike = np.zeros((n, m))
    allowed = np.zeros((n, m), dtype=bool)
    for i, lm in enumerate(landmarks):
        for j, d in enumerate(detections):
            alike[i, j], allowed[i, j] = landmark_fit(lm, criteria.get(lm.name), d, detections,
                                                      threshold)
    best = [float(row.max()) if m else 0.0 for row in alike]
    others = landmark_others(landmarks, detections, threshold, criteria)

    why: list[str] = []
    bonus = np.zeros((n, m))
    for i, lm in enumerate(landmarks):
        c = criteria.get(lm.name)
        if c is None:
            continue
        fit = int(allowed[i].sum())
        for j in range(m):
            if allowed[i, j] and not satisfied(c.where, detections[j], others, base):
                allowed[i, j] = False
        if c.where and fit and not allowed[i].any():
            why.append(f"{lm.name}: {fit} object{'' if fit == 1 else 's'} fit, none where "
                       f"the criteria ask")
        elif not fit and c.properties is not None and c.properties.chosen():
            why.append(f"{lm.name}: no object within the chosen properties' tolerances")
        if c.rank is not None:
            key = rank_key(c.rank, base)
            order = sorted((j for j in range(m) if allowed[i, j]), key=lambda j: key(detections[j]))
            for place, j in enumerate(order):
                bonus[i, j] = RANK_WEIGHT * (len(order) - place)
    fitting = int(allowed.any(axis=0).sum()) if m else 0
    if m < n or not bool(allowed.any(axis=1).all()):
        return Match(None, best, fitting, tuple(why))
    near = np.array([math.hypot(d.position[0] - robot[0], d.position[1] - robot[1])
                     for d in detections])
    weight = PRIORITY ** np.arange(n - 1, -1, -1, dtype=float)[:, None]
    gain = np.where(allowed, (alike + bonus - NEAR_WEIGHT * near[None, :]) * weight,
                    -1e6 * weight[0] * (1 + RANK_WEIGHT * m))
    rows, cols = linear_sum_assignment(gain, maximize=True)
    if not all(allowed[r, c] for r, c in zip(rows, cols, strict=True)):
        return Match(None, best, fitting, tuple(why))
    chosen = dict(zip(rows.tolist(), cols.tolist(), strict=True))
    return Match([detections[chosen[i]] for i in range(n)], best, fitting)


def _wrap(angle: float, period: float = 2 * math.pi) -> float:
    """``angle`` in [-period/2, period/2)."""
    return (angle + period / 2) % period - period / 2


def frame_yaw(seen: Detection, base_yaw: float, demonstrated: float | None,
              period: float | None) -> float:
    """The yaw of a landmark's frame relative to the robot base (see the module
    docstring); ``demonstrated`` None: the one the demonstration records.
    ``period``: the turn the object looks the same after (:func:`symmetry`; None
    for a round one)."""
    if period is None:
        return demonstrated or 0.0
    seen_yaw = _wrap(seen.yaw - base_yaw, period)
    if demonstrated is None:
        return seen_yaw
    return demonstrated + _wrap(seen_yaw - demonstrated, period)


def landmark_frame(base: pin.SE3, seen: Detection, yaw: float | None = 0.0) -> pin.SE3:
    """The frame a pose is relative to: the top centre of what was seen, turned by
    ``yaw`` relative to the robot base. The top, so that what was put on a cup is
    put on top of a pile of them, and what was dropped into a box clears its rim."""
    return pin.SE3(base.rotation @ pin.utils.rpyToMatrix(0.0, 0.0, yaw or 0.0), seen.top)


def pose_target(frame: pin.SE3, rel: pin.SE3, shown: float, seen: Detection) -> pin.SE3:
    """Where a pose ``rel`` demonstrated in a landmark's ``frame`` (its top centre)
    goes on the object ``seen`` matched to it (the landmark ``shown`` metres
    tall): above the middle of what it was shown on, as far below the top;
    below it, as far over the bottom. What the hand takes low, by the lowest cup
    of a pile or at a bottle's foot, is taken there on a taller or shorter one;
    what it puts on top goes on top. A handle is taken at its bar as under its
    top: it is seen a few millimetres taller or shorter from one look to the
    next, and kept over its bottom, the fingers met the bar off its middle (a
    closed drawer opened 18 times in 20, not 20)."""
    if rel.translation[2] >= -shown / 2 or seen.role != "object":
        return frame * rel
    return frame * pin.SE3(np.eye(3), np.array([0.0, 0.0, shown - seen.size[2]])) * rel


ROUND_TURN = math.pi / 4  # rad: the turns tried of a round object's frame


def action_frame(base: pin.SE3, landmark: Landmark, seen: Detection, turn: int = 0
                 ) -> pin.SE3:
    """A landmark's frame on the object matched to it. A landmark recorded with no
    yaw (by an older RoboFlow) keeps the base's orientation, as it was taught.

    ``turn`` takes another of the frames the object looks the same in: turned by
    ``turn`` times its symmetry (a quarter for a square block, a half for an
    oblong one; ``ROUND_TURN`` for a round one). A hand that cannot take a block
    where its fingers would hit the next one can take it turned by a quarter."""
    if landmark.yaw is None:
        return landmark_frame(base, seen, 0.0)
    base_yaw = math.atan2(base.rotation[1, 0], base.rotation[0, 0])
    period = symmetry(landmark, seen)
    step = period or ROUND_TURN
    return landmark_frame(base, seen, frame_yaw(seen, base_yaw, landmark.yaw, period)
                          + turn * step)


def symmetry(landmark: Landmark, seen: Detection) -> float | None:
    """The turn the object matched to ``landmark`` looks the same after: the seen
    object's symmetry, except that a square landmark seen oblong but no longer
    than it is was seen in part (a block behind the front of a drawer, its near
    side hidden) and is square still. Taken as oblong, a block seen 5 by 2.8 cm
    had its grasp turned by a quarter, the fingers closing along the side the
    camera saw short and 1.3 cm off, and they closed on nothing."""
    period = seen.symmetry
    length, width = landmark.size[0], landmark.size[1]
    if period == math.pi and is_square(length, width) and seen.size[0] <= length * (1 + SQUARE):
        return math.pi / 2
    return period


TURNS = (0, 1, -1, 2)  # the frames tried of what an action takes, in order


Replan = Callable[[Sequence[Step]], "tuple[list[Motion], list[np.ndarray]] | str"]
"""The rest of an action's motion planned again through ``steps``, from the arm's
posture now and with what the hand holds now, and back: or why there is none."""


@dataclass
class Plan:
    """An action's motion, planned whole (:mod:`.arm_plan`), and the frames and
    sizes of the objects its landmarks were matched to (for its post-conditions)."""

    side: str
    motions: list[Motion]
    back: list[np.ndarray]  # from the last pose to where the arm started, or to tucked
    base: pin.SE3  # where the robot's base was
    frames: dict[str, pin.SE3] = field(default_factory=dict)  # landmark -> its frame (world)
    sizes: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # as matched
    steps: list[Step] = field(default_factory=list)  # the poses as planned, one per motion
    replan: Replan | None = None  # the motion from a step on again, from where the arm is

    def drop_moves(self, base: pin.SE3) -> list[np.ndarray]:
        """How far (world frame) each release was moved from where it was
        demonstrated, in the order of the releases (of the action's effects)."""
        return [base.rotation @ m.moved for m in self.motions if m.moved is not None]

    @property
    def targets(self) -> list[np.ndarray]:
        """The posture at each of the action's poses."""
        return [m.waypoints[-1] for m in self.motions]


def planner(sim: Simulation, side: str, things: Sequence[Thing],
            touchable: Iterable[str] = (), seen: Sequence[Detection] = (),
            posture: dict[str, float] | None = None) -> Planner:
    """A planning problem for arm ``side`` as the robot stands now (or would stand in
    ``posture``), among ``things`` (what it knows: the map and what it saw, ``seen``);
    the hand may touch the ``touchable`` things."""
    return Planner(side, sim.arms[side], sim.base_transform(),
                   sim.robot.posture() if posture is None else posture,
                   list(things), set(touchable), list(seen))


def carried(sim: Simulation, side: str) -> Attached | None:
    """What the arm planner attaches to the hand of ``side``: what it took, for as
    long as the gripper's opening says it holds something. A cup that slipped
    out on the way is not carried on into the torso when the arm folds."""
    return sim.carried.get(side) if sim.robot.feels_held(side) else None


def other(side: str) -> str:
    return "l" if side == "r" else "r"


def aside(sim: Simulation, side: str) -> dict[str, float] | None:
    """The robot's posture with the arm other than ``side`` swung out to its side
    (:data:`READY`), if that arm is folded and holds nothing; else None. The PR2's
    left arm folds under the right, in front of the torso, where the right forearm
    passes to work close to the body (a drawer pushed shut): an arm that is not in
    use steps aside for the one that is, as its operators do."""
    idle = other(side)
    if not is_tucked(sim, idle) or sim.robot.feels_held(idle):
        return None
    return {**sim.robot.posture(), **dict(zip(arm_joint_names(idle), READY[idle], strict=True))}


def plan(sim: Simulation, action: Action, matched: Sequence[Detection],
         things: Sequence[Thing], seen: Sequence[Detection] = (),
         posture: dict[str, float] | None = None) -> Plan | str:
    """The action's motion among ``things``, its poses placed on the matched
    objects; if there is none, why (``unreachable``).

    If there is none with the frames nearest the demonstration, the frame of the
    first landmark the hand takes is turned by the object's symmetry
    (:func:`action_frame`) and tried again (``TURNS``): the same grasp of a
    block, from another of its sides."""
    taken = next((p.frame for p in action.poses if p.gripper == "closed"
                  and p.frame != "base"), None)
    first: str | None = None
    for turn in TURNS:
        found = _plan(sim, action, matched, things, seen, {taken: turn} if taken else {},
                      posture)
        if not isinstance(found, str):
            return found
        first = first or found
        pair = next(((lm, d) for lm, d in zip(action.landmarks, matched, strict=True)
                     if lm.name == taken), None)
        if taken is None or pair is None or symmetry(*pair) == math.pi and turn == 1:
            break  # an oblong thing turned by a half is the same again
    return first or "no plan"


def _plan(sim: Simulation, action: Action, matched: Sequence[Detection],
          things: Sequence[Thing], seen: Sequence[Detection], turns: dict[str, int],
          posture: dict[str, float] | None = None) -> Plan | str:
    base = sim.base_transform()
    base_inv = base.inverse()
    frames = {lm.name: action_frame(base, lm, d, turns.get(lm.name, 0))
              for lm, d in zip(action.landmarks, matched, strict=True)}
    seen_as = {lm.name: d for lm, d in zip(action.landmarks, matched, strict=True)}
    shown = {lm.name: lm for lm in action.landmarks}
    steps = []
    for k, pose in enumerate(action.poses, start=1):
        rel = pin.SE3(quat_to_rot(np.array(pose.orientation)), np.array(pose.position))
        target = rel if pose.frame == "base" else base_inv * pose_target(
            frames[pose.frame], rel, shown[pose.frame].size[2], seen_as[pose.frame])
        where = "the base" if pose.frame == "base" else pose.frame
        steps.append(Step(target, pose.gripper,
                          np.array(pose.seed) if len(pose.seed) == 7 else None,
                          seen_as.get(pose.frame),
                          f"pose {k} of {action.name} (relative to {where})",
                          "" if pose.frame == "base" else pose.frame))
    steps = _short_of_closed(steps, base, sim.scene.drawers)
    side = action.arm
    # the hand may touch what the action is on, and the drawer of a handle it takes
    handles = [d.name for d in matched if d.role == "handle"]
    touchable = {d.name for d in matched} | together(things, handles)
    problem = planner(sim, side, things, touchable, seen, posture)
    tucked = is_tucked(sim, side)
    start = sim.arms[side].nearest(sim.robot.arm_angles(side), np.array(TUCKED[side])) \
        if tucked else sim.robot.arm_angles(side)

    def home(check: ArmCollision, q: np.ndarray, holding: bool) -> np.ndarray | str:
        """Where it started; or, holding what it took and having started tucked
        (or where what it holds would collide), the posture for carrying it."""
        if not holding or not tucked and not check.collides(start):
            return start
        carry = carry_posture(sim, side, check, q)
        return "no posture to carry what the hand holds" if carry is None else carry

    found = plan_action(problem, steps, start, home, carried(sim, side))
    if isinstance(found, str):
        return found if found.startswith("pose ") else f"{action.name}, {found}"
    motions, back = found

    def replan(rest: Sequence[Step]) -> tuple[list[Motion], list[np.ndarray]] | str:
        done = steps[:len(steps) - len(rest)]
        gone = together(things, [s.on.name for s in done
                                 if s.gripper == "closed" and s.on is not None])
        again = planner(sim, side, [t for t in things if not t.of(gone)], touchable, seen)
        return plan_action(again, rest, sim.robot.arm_angles(side), home,
                           carried(sim, side))

    return Plan(side, motions, back, base, frames,
                {lm.name: d.size for lm, d in zip(action.landmarks, matched, strict=True)},
                steps, replan)


def _short_of_closed(steps: list[Step], base: pin.SE3, drawers: Sequence[Drawer]
                     ) -> list[Step]:
    """``steps`` with the poses of a hand holding a drawer's handle (from where it
    takes it to where it lets go) kept where the drawer can go: pushed no further
    than closed (:func:`.furniture.short_of_closed`; the map knows the cabinets)."""
    out: list[Step] = []
    held: tuple[Drawer, Point, np.ndarray] | None = None
    for s in steps:
        if held is None and s.gripper == "closed" and s.on is not None \
                and s.on.role == "handle":
            spec = next((d for d in drawers if opening_at(d, s.on.position) is not None), None)
            if spec is not None:
                held = spec, s.on.position, (base * s.target).translation
        elif held is not None:
            world = short_of_closed(*held, (base * s.target).translation)
            s = replace(s, target=pin.SE3(s.target.rotation, base.actInv(world)))
            if s.gripper == "open":
                held = None
        out.append(s)
    return out


def move_arm(sim: Simulation, side: str, target: np.ndarray) -> bool:
    """Move one arm to joint angles along the straight line in joint space, timed
    as every motion is (:func:`.motion.follow`), checking nothing: how a
    demonstrator guides the arm. False if it was blocked."""
    return follow(sim, side, [sim.robot.arm_angles(side), np.asarray(target, dtype=float)])


def reach(sim: Simulation, side: str, target: np.ndarray, things: Sequence[Thing],
          touchable: Iterable[str] = ()) -> str | None:
    """Move one arm to joint angles on a collision-free path among ``things`` (the
    hand may touch ``touchable`` ones); None when it got there, else why not."""
    found = planner(sim, side, things, touchable).path(
        carried(sim, side), (), sim.robot.arm_angles(side), np.asarray(target, dtype=float))
    if isinstance(found, str):
        return found
    return None if follow(sim, side, found) else "the arm was blocked"


def is_tucked(sim: Simulation, side: str) -> bool:
    """Whether the arm is folded for driving (a roll joint a turn off is as folded)."""
    tucked = np.array(TUCKED[side])
    q = sim.arms[side].nearest(tucked, sim.robot.arm_angles(side))
    return bool(np.max(np.abs(q - tucked)) < 0.05)


CARRY_AT = (0.25, 0.4, 1.0)  # m, base frame, y out to the arm's side: a carrying hand
DOWN = pin.utils.rpyToMatrix(0.0, math.pi / 2, 0.0)  # the tool pointing down


def carry_posture(sim: Simulation, side: str, check: ArmCollision, q: np.ndarray
                  ) -> np.ndarray | None:
    """Where an arm holding something goes to drive: the hand over the front of
    the base, turned as it is now (or pointing down), clear of the body with what
    it holds. Folded, what it holds would end inside the torso."""
    arm = sim.arms[side]
    x, y, z = CARRY_AT
    where = np.array([x, y if side == "l" else -y, z])
    for rotation in (arm.fk(q).rotation, DOWN):
        solution = arm.ik(pin.SE3(rotation, where), q, restarts=16,
                          accept=lambda th: not check.collides(th))
        if solution is not None:
            return solution.q
    return None


def tuck(sim: Simulation, side: str, things: Sequence[Thing]) -> str | None:
    """Fold the arm for driving, on a path clear of ``things`` (holding something:
    to the posture for carrying it); None when done."""
    if is_tucked(sim, side):
        return None
    if not sim.robot.feels_held(side):
        return reach(sim, side, np.array(TUCKED[side]), things)
    check = planner(sim, side, things).checker(carried(sim, side))
    carry = carry_posture(sim, side, check, sim.robot.arm_angles(side))
    if carry is None:
        return "no posture to carry what the hand holds"
    return reach(sim, side, carry, things)


Failure = tuple[str, str]
"""Why an action failed: its cause (one of roboflow.lang.CAUSES) and a short detail."""


def execute(sim: Simulation, p: Plan, things: Sequence[Thing] = (),
            look: Callable[[], np.ndarray] | None = None) -> Failure | None:
    """Run the planned motion; None when it finished unblocked and every grasp
    held, else why not. After a failure the arm goes back on a path planned
    afresh among ``things``. ``look``: the camera's points now (world frame),
    to check a cup over a pile before letting go of it (:func:`look_before_release`)."""
    side = p.side
    failure: Failure | None = None
    feels = sim.robot.feels_held
    holding = feels(side)
    motions, back = list(p.motions), p.back
    trail: list[np.ndarray] = []  # the postures the arm passed through, in order
    for k in range(1, len(motions) + 1):
        if look is not None and holding and motions[k - 1].gripper == "open":
            better = look_before_release(sim, p, motions, k - 1, look)
            if better is not None:
                motions[k - 1:], back = better
        motion = motions[k - 1]
        within = ARRIVED_HELD if motion.constrained else (
            ARRIVED_GRASP if motion.gripper == "closed" else ARRIVED)
        waypoints = motion.waypoints
        if motion.constrained:
            # from where the hand took the handle, not where the plan put it: the
            # handle only slides, and the few millimetres between them, made good
            # at once, pushed the fingers off it
            shift = sim.robot.arm_angles(side) - waypoints[0]
            waypoints = [w + shift for w in waypoints]
        if not follow(sim, side, waypoints, within):
            trail += _passed(waypoints, sim.robot.arm_angles(side))
            failure = ("motion", f"the arm was blocked on its way to pose {k}")
            break
        trail += waypoints
        if holding and not feels(side):
            failure = ("grasp", f"what the hand held slipped on the way to pose {k}")
            break
        if motion.gripper == "closed":
            if not grip(sim, side):
                failure = ("grasp", f"nothing grasped at pose {k}: the gripper closed fully")
                break
            holding = True
            if motion.attach is not None:
                sim.carried[side] = motion.attach
        elif motion.gripper == "open":
            sim.release(side)
            sim.carried.pop(side, None)
            sim.robot.command_gripper(side, GRIPPER_OPEN)
            sim.settle(GRIP_TIME)  # let what it held settle before the hand retreats
            holding = False
    if failure is not None and holding:
        sim.release(side)
        sim.carried.pop(side, None)
        holding = False
    if not holding:  # an action may end holding what it picked up
        sim.robot.command_gripper(side, GRIPPER_OPEN)
    if failure is None:
        if not follow(sim, side, back):
            failure = ("motion", "the arm was blocked on its way back")
    else:  # it holds nothing now: back to where it started, not to carrying
        recover(sim, side, trail, motions[0].waypoints[0], things)
    return failure


def _passed(waypoints: Sequence[np.ndarray], q: np.ndarray) -> list[np.ndarray]:
    """The waypoints a motion stopped at ``q`` went through: those up to the
    one nearest ``q``."""
    nearest = min(range(len(waypoints)),
                  key=lambda i: float(np.max(np.abs(waypoints[i] - q))))
    return list(waypoints[:nearest + 1])


def recover(sim: Simulation, side: str, trail: Sequence[np.ndarray], home: np.ndarray,
            things: Sequence[Thing]) -> None:
    """After a failed action, take the arm ``home`` on a path planned afresh. Where
    it cannot start (fingers closed on nothing beside what they were to take, so
    the hand touches it), the arm first backs out the way it came, through the
    postures of ``trail`` in reverse, to the first that is clear: the way in was
    clear when it was planned, and the hand came the last centimetres straight in."""
    if reach(sim, side, home, things) is None or not trail:
        return
    check = planner(sim, side, things).checker(carried(sim, side))
    out = [sim.robot.arm_angles(side)]
    for q in reversed(trail):
        out.append(q)
        if not check.collides(q):
            break
    if follow(sim, side, out):
        reach(sim, side, home, things)


def look_before_release(sim: Simulation, p: Plan, motions: Sequence[Motion], k: int,
                        look: Callable[[], np.ndarray]
                        ) -> tuple[list[Motion], list[np.ndarray]] | None:
    """The rest of the motion from ``motions[k]`` (a release) on, with the release
    moved to where one look says the held cup goes on the pile (:mod:`.placing`);
    None where it stays as planned: the hand does not hold a round thing over
    the round thing it is let go on, the look says nothing sure, or no motion
    goes there. Every pose from there on relative to the pile moves alike (the
    hand rises out of the cup it let go)."""
    steps = p.steps
    if p.replan is None or len(steps) != len(motions):
        return None
    on, frame = steps[k].on, p.frames.get(steps[k].frame)
    closed = [j for j in range(k) if motions[j].gripper == "closed"]
    grasp = steps[closed[-1]] if closed else None  # where the hand closed on what it holds
    if on is None or frame is None or grasp is None or grasp.on is None:
        return None
    taken, taken_frame = grasp.on, p.frames.get(grasp.frame)
    if taken_frame is None or not (on.role == taken.role == "object" and on.round
                                   and taken.round):
        return None
    arm, base = sim.arms[p.side], sim.base_transform()
    tool = base * arm.fk(sim.robot.arm_angles(p.side))
    release = base * arm.fk(motions[k].waypoints[-1])
    if not placing.hovers(tool.translation, release.translation):
        return None
    # where the cup's bottom is in the hand, as the demonstration held it
    in_tool = (taken_frame.inverse() * p.base * grasp.target).actInv(
        np.array([0.0, 0.0, -taken.size[2]]))
    held = placing.Held(max(taken.size[:2]), taken.size[2], tool.act(in_tool))
    shift = placing.release_shift(look(), tool.translation, held, frame.translation)
    if shift is None:
        return None
    move = p.base.rotation.T @ np.array([*shift, 0.0])  # base frame
    # each pose's IK seeded by the posture planned for it, a few millimetres away
    rest = [replace(s, seed=m.waypoints[-1], target=pin.SE3(
        s.target.rotation, s.target.translation + (move if s.frame == steps[k].frame else 0.0)))
        for s, m in zip(steps[k:], motions[k:], strict=True)]
    found = p.replan(rest)
    return None if isinstance(found, str) else (found[0], found[1])


EFFECT_HEIGHT = 0.03  # m: how far the top of what was moved may end from where it did
EFFECT_NEAR = 0.04  # m, at least: how far across; or half the target's narrower side
SAME = 0.015  # m: a detection this close in place and size to one before acting is unmoved


def unchanged(d: Detection, before: Sequence[Detection]) -> bool:
    """Whether a detection was there before, in the same place and of the same size."""
    return any(math.dist(d.position, b.position) < SAME
               and max(abs(x - y) for x, y in zip(d.size, b.size, strict=True)) < SAME
               for b in before)


def check_effects(action: Action, p: Plan, before: Sequence[Detection],
                  after: Sequence[Detection], holding: bool,
                  drawers: Sequence[Drawer] = ()) -> Failure | None:
    """Whether what the robot sees after acting is what the demonstration did (the
    action's post-conditions); None if so, else why not. ``holding``: whether the
    hand feels something between its fingers now; ``drawers``: the map's.

    A moved landmark must be seen where it ended when demonstrated: something new
    (not there before acting) whose top is within EFFECT_HEIGHT of the place and
    within EFFECT_NEAR across, or half the target's narrower side. What ended
    inside a container must be seen inside one, over the same place, at any height
    (a block dropped into a box may land on another), or anywhere else inside
    that container (a pile let go in it may lie down: a pile of three lay with
    its rim 12 to 16 cm from where the demonstration's pile of two stood, in the
    box, and was called a failure). So with a drawer the robot sees open: what
    the demonstration left in it may be seen anywhere in it (a block let go 17 cm
    over a drawer's bottom lands where its bounce takes it: 4 to 5 cm further in
    than the demonstration's did, at 2 seeds of 20). And what was moved away
    must have left its place: nothing may stand there still (the lowest cup of a
    pile left behind when the rest came up). What was put down where no landmark
    was near (frame ``base``) must be seen standing where the robot put it,
    relative to where the robot stands."""
    if action.holding is True and not holding:
        return ("grasp", "the hand holds nothing at the end (it did when demonstrated)")
    moves = p.drop_moves(p.base)
    for k, e in enumerate(action.effects):
        frame = p.base if e.frame == "base" else p.frames.get(e.frame)
        if frame is None:
            continue
        expected = frame.act(np.array(e.top)) + (moves[k] if k < len(moves) else 0.0)
        size = p.sizes.get(e.frame)
        near = EFFECT_NEAR if size is None else max(EFFECT_NEAR, min(size[:2]) / 2)
        best = math.inf
        for d in after:
            if unchanged(d, before) or (e.inside and not is_inside(d, after)):
                continue
            top = d.top
            off = float(np.linalg.norm((top - expected)[:2]))
            if e.inside or abs(top[2] - expected[2]) <= EFFECT_HEIGHT:
                best = min(best, off)
        if best > near and e.inside and _new_inside(frame, p.sizes[e.frame], before, after):
            best = 0.0  # elsewhere in that container
        if best > near and _slid_further(p, e.frame, expected, after, drawers, near):
            best = 0.0  # a drawer pushed or pulled as shown, on to where it stops
        if best > near and _new_in_drawer(expected, before, after, drawers):
            best = 0.0  # elsewhere in that drawer
        if best > near:
            where = "inside a container " if e.inside else ""
            seen = "nothing new there" if best == math.inf else f"the nearest {best:.2f} m off"
            to = "the robot" if e.frame == "base" else e.frame
            return ("effect", f"{e.landmark} did not end {where}where the demonstration left "
                              f"it (relative to {to}): {seen}")
        left = _left_behind(e, p, expected, after)
        if left is not None:
            return ("effect", f"{e.landmark} did not leave its place: {left} is still there")
    return None


SAME_HANDLE = 0.02  # m: a handle seen after acting is the one seen before, this alike


def _slid_further(p: Plan, landmark: str, expected: np.ndarray, after: Sequence[Detection],
                  drawers: Sequence[Drawer], near: float) -> bool:
    """Whether the handle matched to ``landmark`` is seen after acting as far along
    its drawer's runners as the demonstration left it (``expected``), or further on
    towards the stop, within ``near``. A drawer open 22 cm pushed as the
    demonstration pushed one open 20 cm slid on to closed, 3 to 4 cm past where
    the demonstration's stopped, and was closed: what the push was for (seen 4 cm
    off, it was called a failure at one start pose in ten). A push shown further
    than the drawer is open goes as far as closed (:func:`_short_of_closed`), and
    closed is where the handle should be."""
    handle = next((s.on for s in p.steps if s.frame == landmark and s.on is not None
                   and s.on.role == "handle"), None)
    if handle is None:
        return False
    for spec in drawers:
        start = opening_at(spec, handle.position)
        shown = opening_at(spec, (*expected[:2], handle.position[2]), clip=False)
        if start is None or shown is None or abs(shown - start) < near:
            continue
        for d in after:
            alike = d.role == "handle" and all(  # its bar's length and height
                abs(d.size[k] - handle.size[k]) < SAME_HANDLE for k in (0, 2))
            seen = opening_at(spec, d.position) if alike else None
            if seen is not None and (seen <= max(shown, 0.0) + near if shown < start
                                     else seen >= min(shown, spec.travel) - near):
                return True
    return False


def _new_in_drawer(expected: np.ndarray, before: Sequence[Detection],
                   after: Sequence[Detection], drawers: Sequence[Drawer]) -> bool:
    """Whether ``expected`` stands in a drawer of the map, placed where a handle
    seen ``after`` acting says it is, and something new is seen standing in it."""
    for spec in drawers:
        for handle in (d for d in after if d.role == "handle"):
            drawer = drawer_at(spec, handle.position)
            if drawer is not None and stands_in(drawer, expected) and any(
                    d.role == "object" and not unchanged(d, before)
                    and stands_in(drawer, d.position) for d in after):
                return True
    return False


def _new_inside(frame: pin.SE3, size: tuple[float, float, float],
                before: Sequence[Detection], after: Sequence[Detection]) -> bool:
    """Whether something new is seen ``after`` the action inside the container an
    effect is relative to (seen before it at ``frame``, of ``size``): the
    container seen nearest there, within a quarter of its narrower side."""
    near = min(size[:2]) / 4
    boxes = [(math.dist(d.top[:2], frame.translation[:2]), d) for d in after
             if d.role == "container"]
    best = min(boxes, key=lambda b: b[0], default=None)
    if best is None or best[0] > near:
        return False
    box = best[1]
    return any(d is not box and not unchanged(d, before) and is_inside(d, [box]) for d in after)


def _left_behind(e: Effect, p: Plan, expected: np.ndarray, after: Sequence[Detection]
                 ) -> str | None:
    """What still stands where a landmark the action moved away stood before it,
    other than a container (the tray the block was taken from: a block standing
    where the taken one stood, as it stood, is left behind)."""
    start, size = p.frames.get(e.landmark), p.sizes.get(e.landmark)
    if start is None or size is None:
        return None
    was = start.translation  # the top centre of what was seen (landmark_frame)
    if math.dist(expected[:2], was[:2]) <= 2 * EFFECT_NEAR:
        return None  # it was not moved away (it was turned, or lifted where it stood)
    bottom = was[2] - size[2]
    for d in after:
        if d.role == "container":
            continue
        if math.dist(d.position[:2], was[:2]) <= EFFECT_NEAR \
                and abs(d.position[2] - d.size[2] / 2 - bottom) <= EFFECT_HEIGHT:
            return d.name
    return None
