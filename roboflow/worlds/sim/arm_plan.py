"""An action's whole arm motion, planned before the arm moves.

From the arm's posture now, through a posture for each of the action's poses,
and back to where it started (or to tucked), every piece is found in the
planning scene of :mod:`.collision` before anything moves, so an action the
arm cannot do is ``unreachable`` with the reason, and leaves the world as it
was. Along the way the scene changes as the demonstration says it will: what
the hand closes on is attached to the hand from then on (and no longer an
obstacle), and what it lets go of is where the hand let it go (as MoveIt
detaches a placed object into the world at the pose it was released at), so
the arm going away does not sweep through the cup it just put on a pile.

Each pose's posture is an IK solution that collides with nothing; IK restarts
until it finds one. Between poses the arm takes :func:`.motion.plan_path`:
the straight joint line when it is free, else RRT-Connect. Around the gripper
the hand moves on straight lines, as a PR2 grasping does:

- before closing it comes the last ``APPROACH`` metres straight in, the way the
  demonstration came to that pose (down onto a block, in at a cup's side);
- after closing it first lifts what it took straight up, ``LIFT`` metres at a
  time until it is clear of what it stood on and stood by (``MAX_LIFT`` at
  most; what it holds is not checked on that line);
- after opening it first backs ``RETREAT`` metres straight out, where it can;
- holding a drawer's handle, it keeps to straight lines between the poses (the
  drawer slides along with it).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from .collision import ArmCollision, Attached, Thing, solid_of, together
from .kinematics import ArmKinematics
from .motion import Path, hand_line, plan_path
from .perception import Detection
from .robot import READY

APPROACH = 0.05  # m
LIFT = 0.03  # m
MAX_LIFT = 0.12  # m: the longest straight lift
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
    constrained: bool = False  # the hand holds a drawer's handle all along
    moved: np.ndarray | None = None  # how far (base frame) a drop was moved from its pose


@dataclass
class Step:
    """A pose of the action as the planner needs it: the tool's pose in the base
    frame, the gripper there, an IK seed, and the detection the pose is relative
    to (None: the base)."""

    target: pin.SE3
    gripper: str
    seed: np.ndarray | None
    on: Detection | None
    name: str = ""  # how a reason names it: "pose 2 of block_into_box (relative to block)"
    frame: str = ""  # the landmark it is relative to ("": the base)


@dataclass
class Planner:
    """The arm's planning problem: one arm, the rest of the robot as it stands, and
    what the robot knows around it."""

    side: str
    arm: ArmKinematics
    base: pin.SE3  # the robot's base in the world
    posture: dict[str, float]
    things: list[Thing]
    touchable: set[str] = field(default_factory=set)
    seen: list[Detection] = field(default_factory=list)  # what the things were seen as
    paths: list[Path] = field(default_factory=list)
    _checkers: dict[tuple[int, tuple[str, ...], bool, tuple[str, ...] | None],
                    tuple[Attached | None, ArmCollision]] = field(default_factory=dict, repr=False)

    def checker(self, held: Attached | None, *, without: Sequence[str] = (),
                touching: bool = True, only: Iterable[str] | None = None) -> ArmCollision:
        """The collision checker with ``held`` in the hand, without the things of
        ``without``; ``touching``: whether the hand may touch the touchable ones;
        ``only``: of those, only these (at a grasp, what it closes on). (One of
        each is built: building one takes tens of milliseconds.)"""
        key = (id(held), tuple(sorted(without)), touching,
               None if only is None else tuple(sorted(only)))
        kept = self._checkers.get(key)
        if kept is None or kept[0] is not held:  # (the held thing kept, so its id is its own)
            things = [t for t in self.things if not t.of(without)]
            touch = self.touchable if only is None else self.touchable & set(only)
            kept = held, ArmCollision(self.side, self.posture, things,
                                      touch if touching else (), held)
            self._checkers[key] = kept
        return kept[1]

    def place(self, held: Attached, q: np.ndarray) -> str:
        """Leave ``held`` in the scene where the hand at ``q`` lets it go, as an
        obstacle from then on; its name there. (It can only fall from there, onto
        what it was put on: the planner does not guess where it comes to rest.)"""
        name = f"placed {held.name}"
        pose = self.checker(held).hand(q) * held.in_hand
        self.things.append(Thing(name, held.geometry, pose))
        self._checkers.clear()  # each was built without it
        return name

    def path(self, held: Attached | None, without: Sequence[str], a: np.ndarray,
             b: np.ndarray) -> list[np.ndarray] | str:
        """A collision-free path from ``a`` to ``b``. On its way the hand touches
        nothing, not even what it works on (it passes by a handle; it does not
        sweep through its drawer), unless an end of the path touches it (the hand
        at a grasp, or at a push)."""
        strict = self.checker(held, without=without, touching=False)
        check = strict if not (strict.collides(a) or strict.collides(b)) \
            else self.checker(held, without=without)
        found = plan_path(check, self.arm, a, b)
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


    def no_posture(self, checker: ArmCollision, target: pin.SE3,
                   seeds: Sequence[np.ndarray | None]) -> str:
        """Why there is no posture for ``target``: out of reach, or what every
        posture found runs into."""
        for seed in seeds:
            solution = None if seed is None else self.arm.ik(target, seed, restarts=IK_RESTARTS)
            if solution is not None:
                contact = checker.contact(solution.q)
                into = "" if contact is None else f" ({contact[0]} against {contact[1]})"
                return f"no IK solution clear of what is around it{into}"
        return "no IK solution"


def _shifted(target: pin.SE3, along_tool_x: float = 0.0, up: float = 0.0) -> pin.SE3:
    """``target`` moved along its own x axis, then up (base frame z)."""
    moved = target * pin.SE3(np.eye(3), np.array([along_tool_x, 0.0, 0.0]))
    return pin.SE3(moved.rotation, moved.translation + np.array([0.0, 0.0, up]))


DROP_STEP = 0.0275  # m between the places tried for a drop into a container (half a block)
DROP_CLEAR = 0.05  # m a drop keeps from the container's walls
DROP_TAKEN = 0.045  # m: a place this near something seen in the container is taken
DROP_FAR = 0.08  # m at most from the demonstrated place (what it did is checked against it)
DROP_HIGHER = (0.0, 0.05, 0.1)  # m a drop may be let go from above the demonstrated height


GRASP_SHIFT = 0.01  # m a grasp may be moved across from where it was demonstrated


def _grasps(step: Step) -> list[pin.SE3]:
    """Where to close the hand: where demonstrated, then ``GRASP_SHIFT`` to either
    side, level (the fingers of a PR2 hold a thing as well a centimetre off its
    middle, and there may be room for them only there: a block by a drawer's
    wall)."""
    here = step.target
    shifts = [np.zeros(3)] + [np.array(d) * GRASP_SHIFT
                              for d in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))]
    return [pin.SE3(here.rotation, here.translation + s) for s in shifts]


def _drops(step: Step, base: pin.SE3, seen: Sequence[Detection]) -> list[pin.SE3]:
    """Where to let go of what the hand holds: the demonstrated place and, over a
    container, others within its opening (up to ``DROP_FAR`` away) or higher
    over it. Places clear of what is ``seen`` in the container come first, then
    the nearest: what was dropped before may stand in the way, any place inside
    does the same, and things dropped a block's width apart lie side by side
    rather than pile up (a pile falls over; blocks packed side by side are still
    seen as a box with blocks in it). The places lie on a grid half a block
    apart: at the edge of reach the one place the arm reaches may be 3 cm from
    the demonstrated one (a box 4.6 cm further left of the right arm than shown
    had none on a grid a block apart). ``base``: the robot's base in the world
    (``step.target`` is relative to it)."""
    box = step.on
    if box is None or box.role != "container":
        return [step.target]
    yaw = box.yaw - math.atan2(base.rotation[1, 0], base.rotation[0, 0])
    axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    centre = base.actInv(np.array(box.position))[:2]

    def local(xy: np.ndarray) -> np.ndarray:
        return np.asarray(axes @ (xy - centre))

    contents = [xy for d in seen if d is not box
                for xy in [base.actInv(np.array(d.position))[:2]]
                if np.all(np.abs(local(xy)) < np.array(box.size[:2]) / 2)]
    here = step.target.translation
    spots = []
    reach = int(DROP_FAR // DROP_STEP)
    for i, j in itertools.product(range(-reach, reach + 1), repeat=2):
        xy = here[:2] + np.array([i, j]) * DROP_STEP
        if math.hypot(i, j) * DROP_STEP > DROP_FAR:
            continue
        if np.all(np.abs(local(xy)) <= np.array(box.size[:2]) / 2 - DROP_CLEAR) or i == j == 0:
            over = any(float(np.linalg.norm(xy - c)) < DROP_TAKEN for c in contents)
            for up in DROP_HIGHER:
                cost = float(np.linalg.norm(xy - here[:2])) + up
                spots.append((over, cost, pin.SE3(step.target.rotation,
                                                  np.array([*xy, here[2] + up]))))
    spots.sort(key=lambda s: (s[0], s[1]))
    return [target for _, _, target in spots]


def _approach(target: pin.SE3, before: pin.SE3 | None) -> pin.SE3:
    """Where the straight approach to a grasp at ``target`` starts: ``APPROACH``
    back along the way the demonstration came (from the pose ``before`` it), or,
    with no such way, back along the tool's x axis (where the fingers point)."""
    if before is not None:
        way = target.translation - before.translation
        if float(np.linalg.norm(way)) > APPROACH / 2:
            back = target.translation - way / float(np.linalg.norm(way)) * APPROACH
            return pin.SE3(target.rotation, back)
    return _shifted(target, -APPROACH)


def _out_of(planner: Planner, after: str, q: np.ndarray, held: Attached | None,
            gone: Sequence[str], handle: bool = False) -> list[np.ndarray] | str:
    """The straight way out of what the gripper did last (``after``): having closed,
    lift what it took (not checked on that line: it stood on something), unless it
    is a drawer's handle, which only slides; having
    opened, back out, or not at all where that line is blocked (the path
    planner takes the open hand away). The postures past ``q``, or why there
    are none."""
    if after == "closed" and handle:
        return []
    if after == "closed":
        holding = planner.checker(held, without=gone)
        lift = LIFT
        while True:  # up until what it holds is clear of everything, or MAX_LIFT
            line = hand_line(planner.checker(None, without=gone), planner.arm, q,
                             _shifted(planner.arm.fk(q), up=lift))
            if isinstance(line, str):
                return f"lifting: {line}"
            if not holding.collides(line[-1]) or lift >= MAX_LIFT:
                return line[1:]
            lift += LIFT
    if after == "open":
        line = hand_line(planner.checker(held, without=gone), planner.arm, q,
                         _shifted(planner.arm.fk(q), -RETREAT))
        return [] if isinstance(line, str) else line[1:]
    return []


def _attach(checker: ArmCollision, q: np.ndarray, d: Detection) -> Attached:
    """``d`` held in the hand as it stands at posture ``q``."""
    pose = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, d.yaw), np.array(d.position))
    return Attached(d.name, solid_of(d), checker.hand(q).inverse() * pose)


Home = Callable[[ArmCollision, np.ndarray, bool], "np.ndarray | str"]
"""Where the arm goes back to at the end, given the scene then, the posture the
arm is in and whether it holds something; or why there is nowhere."""


def _into(planner: Planner, check: ArmCollision, q: np.ndarray, goal: np.ndarray,
          step: Step, before: pin.SE3 | None, held: Attached | None, gone: Sequence[str],
          closing: bool, handle: bool) -> list[np.ndarray] | str:
    """The postures past ``q`` that take the arm to ``goal``, the posture for
    ``step`` (the pose ``before`` it is where the demonstration came from); or why
    there are none, to follow the pose's name. Into a grasp: on a path to a
    posture ``APPROACH`` short of it, then straight in; holding a drawer's handle:
    straight; else on a path."""
    if closing:
        pre_target = _approach(step.target, before)
        pre = planner.posture_for(check, pre_target, [goal, step.seed, q])
        if pre is None:
            return f", {APPROACH:.2f} m before it: " \
                + planner.no_posture(check, pre_target, [goal, q])
        found = planner.path(held, gone, q, pre)
        if isinstance(found, str):
            return f": {found}"
        line = hand_line(check, planner.arm, pre, step.target)
        if isinstance(line, str):
            return f": the approach: {line}"
        return found[1:] + line[1:]
    if handle:
        line = hand_line(check, planner.arm, q, step.target)
        return f": pulling the handle: {line}" if isinstance(line, str) else line[1:]
    found = planner.path(held, gone, q, goal)
    return f": {found}" if isinstance(found, str) else found[1:]


def plan_action(planner: Planner, steps: Sequence[Step], start: np.ndarray, home: Home,
                held: Attached | None, handle: bool = False
                ) -> tuple[list[Motion], list[np.ndarray]] | str:
    """The motions through ``steps`` from ``start``, and the way back ``home``; or
    why there are none (see the module docstring). ``held``: what the hand holds
    to begin with; ``handle``: whether that is a drawer's handle."""
    motions: list[Motion] = []
    q = np.asarray(start, dtype=float)
    gone: list[str] = []  # what the hand took (no longer where it was seen)
    placed = ""  # what the hand let go of last: the way out of it may touch it
    after = ""  # what the gripper did last: "closed", "open" or ""
    previous: np.ndarray | None = None
    for k, step in enumerate(steps, start=1):
        way: list[np.ndarray] = [q]
        n_paths = len(planner.paths)
        closing = step.gripper == "closed" and held is None and not handle
        # at a grasp the hand touches what it closes on, not another landmark: the
        # fingers round a block by the box it goes into are not in the box's wall
        check = planner.checker(held, without=gone, only=together(
            planner.things, [step.on.name]) if closing and step.on is not None else None)
        where = step.name or f"pose {k}"
        # out of the last grasp or release, straight
        out = _out_of(planner, after, q, held, [*gone, placed], handle)
        if isinstance(out, str):
            return f"{where}: {out}"
        way += out
        q = way[-1]
        opening = step.gripper == "open" and (held is not None or handle)
        goal = None
        demonstrated = step.target
        if opening and held is not None:
            targets = _drops(step, planner.base, planner.seen)
        elif closing:
            targets = _grasps(step)
        else:
            targets = [step.target]
        for target in targets:
            goal = planner.posture_for(check, target, [step.seed, previous, q])
            if goal is not None:
                step = replace(step, target=target)
                break
        if goal is None:
            return f"{where}: {planner.no_posture(check, demonstrated, [step.seed, q])}"
        into = _into(planner, check, q, goal, step, steps[k - 2].target if k > 1 else None,
                     held, gone, closing, handle)
        if isinstance(into, str):
            return f"{where}{into}"
        way += into
        q = way[-1]
        new_paths = planner.paths[n_paths:]
        motions.append(Motion(way, step.gripper if (closing or opening) else "",
                              sum(p.planned for p in new_paths),
                              sum(p.seconds for p in new_paths), constrained=handle,
                              moved=step.target.translation - demonstrated.translation
                              if opening and held is not None else None))
        after = "closed" if closing else "open" if opening else ""
        if closing and step.on is not None:
            if step.on.role == "handle":
                handle = True  # its drawer goes where the hand takes it
            else:
                held = motions[-1].attach = _attach(check, q, step.on)
            gone += together(planner.things, [step.on.name])
        elif opening:
            if held is not None:
                placed = planner.place(held, q)
            held, handle = None, False
        previous = q
    out = _out_of(planner, after, q, held, [*gone, placed])
    if isinstance(out, str):
        return f"going back: {out}"
    back = [q, *out]
    check = planner.checker(held, without=gone)
    rest = home(check, back[-1], held is not None or handle)
    if isinstance(rest, str):
        return f"going back: {rest}"
    found = planner.path(held, gone, back[-1], rest)
    if isinstance(found, str):
        found = _by_the_side(planner, held, gone, back[-1], rest) or found
    if isinstance(found, str):
        return f"going back: {found}"
    return motions, back + found[1:]


def _by_the_side(planner: Planner, held: Attached | None, gone: Sequence[str],
                 a: np.ndarray, b: np.ndarray) -> list[np.ndarray] | None:
    """A path from ``a`` to ``b`` through the arm's ready posture (folded, out to
    its side, :data:`.robot.READY`), or None. Folding the left arm under the
    right is a narrow passage that RRT-Connect may not find in its budget from
    where an action ended; from the side it is the way the arm unfolds."""
    ready = np.array(READY[planner.side])
    there = planner.path(held, gone, a, ready)
    if isinstance(there, str):
        return None
    home = planner.path(held, gone, ready, b)
    return None if isinstance(home, str) else there + home[1:]
