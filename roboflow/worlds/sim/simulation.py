"""One simulated place: a PyBullet client of its own with a scene and a PR2.

Everything physical goes through :class:`Simulation`: it counts physics steps
(simulated time), inserts objects that appear during a run, steadies grasps
the fingers hold; :mod:`.goals` checks a scene's goal against it. No
module-level client: several simulations can live in one process.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from . import bodies
from .bodies import Body
from .bullet import p, quiet_stdout
from .kinematics import ArmKinematics, HeadKinematics
from .robot import GRIP_FORCE, GRIP_STILL, GRIP_TICK, GRIPPER_OPEN, PAD_FRICTION, PR2
from .scene import Placed, Scene, concrete, resolve, support_height

if TYPE_CHECKING:
    from .collision import Attached

TIME_STEP = 1.0 / 120.0
SOLVER_ITERATIONS = 10
PILE_ITERATIONS = 50
"""Solver iterations in a scene with cups that nest. At 10, a pile of nested cups
jitters in its walls and, four or five cups tall, tips over by itself: five cups
let go one by one into a pile, each centred and upright, stood in 0 of 6 seeds at
10 iterations, 4 at 30 and 5 at 50. Contacts between 32 wall slices make each
iteration dear (a five-cup run takes 2.2 times the wall time), so other scenes
keep 10."""
CHECK_EVERY = 6  # physics steps between checks of a running motion (20 Hz)
GRASP_TORN = 0.03  # m the held thing may be pulled from where the hand holds it
PAD_GAP = 0.002  # m: a pad this near what it holds still touches it
LOST_AFTER = 0.1  # s both pads must be off what a broken hold held for it to be out of the hand
PRESS = 0.5  # N: a pad presses on what it touches with at least this normal force
OPPOSED = -0.7  # the cosine of the angle between the two pads' contact normals, at most
PROGRESS_EVERY = 60  # physics steps between progress reports (0.5 s simulated)
FLOOR_RGBA = (0.92, 0.92, 0.9, 1.0)
HEAD_LINKS = ("head_pan_link", "head_tilt_link")  # what the head camera renders without
# Collision groups. Bullet's own put moving bodies in group 1 and static ones in
# group 2, which collides with everything but itself; ours are clear of Bullet's
# (1 dynamic, 2 static, 4 ... 32).
DYNAMIC_GROUP = 1 << 0
STATIC_GROUP = 1 << 1
ROBOT_GROUP = 1 << 6
FLOOR_GROUP = 1 << 7


PUT_HEIGHT = 2.5
"""m: the highest a hand puts an object (:meth:`Simulation.put`)."""


@dataclass
class Grasp:
    constraint: int
    body: Body
    slips_at: float | None  # sim time at which the fault injection lets it go
    link: int = -1  # what of the body is held: its base, or a drawer's handle
    offset: tuple[Sequence[float], Sequence[float]] = ((0, 0, 0), (0, 0, 0, 1))
    """Where the held thing is in the palm's frame, as grasped."""
    limit: float = 0.0
    """N: the most the assist holds with, what friction can hold."""


class Simulation:
    """A scene, a robot and their physics, stepped at a fixed time step."""

    def __init__(self, scene: Scene, seed: int = 0, *, gui: bool = False) -> None:
        scene = concrete(scene, seed)  # the robot, containers and obstacles placed
        self.scene = scene
        self.seed = seed
        self.rng = np.random.default_rng(seed + 1_000_003)
        with quiet_stdout():
            self.client = p.connect(p.GUI if gui else p.DIRECT)
        c = self.client
        p.setTimeStep(TIME_STEP, physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        # collisionFilterMode=0: two bodies collide when each one's group is in the
        # other's mask (Bullet's own rule; PyBullet's default needs only one way).
        piles = any(o.nests for o in scene.objects)
        p.setPhysicsEngineParameter(
            numSolverIterations=PILE_ITERATIONS if piles else SOLVER_ITERATIONS,
            deterministicOverlappingPairs=1, collisionFilterMode=0, physicsClientId=c)
        self.steps = 0
        self.on_progress: Callable[[float], None] | None = None
        """Called with the simulated time about twice a simulated second (debuggers)."""
        self.on_frame: Callable[[], None] | None = None
        """Called after each step: the 3D view's frames, a preview's trajectory
        (:mod:`.live`)."""
        self.pacer: Callable[[], None] | None = None
        """Called after each step to hold the physics to a watchable pace
        (:class:`.live.Pace`); none: as fast as it can."""
        self.bodies: dict[str, Body] = {}
        self.started: dict[str, np.ndarray] = {}
        """Where each object's centre was when it was put into the scene (for goals:
        an object put back where it was)."""
        for i, w in enumerate(scene.walls):
            self._add(bodies.wall(c, w, i))
        for t in scene.tables:
            self._add(bodies.table(c, t))
        for d in scene.drawers:
            self._add(bodies.drawer_cabinet(c, d))
        for o in scene.obstacles:
            self._add(bodies.obstacle(c, o))
        for k in scene.containers:
            self._add(bodies.container(c, k, support_height(scene, k.on, None)))
        self.pending: list[Placed] = []  # inserted when their time comes
        self.pending_ops: list[Placed] = []  # inserted before the N-th operation
        for obj in resolve(scene, seed):
            if obj.appear_at:
                self.pending.append(obj)
            elif obj.appear_at_op:
                self.pending_ops.append(obj)
            else:
                self._add(bodies.movable(c, obj))
        self.pending.sort(key=lambda o: o.appear_at or 0.0)
        # The floor comes last: the renderer draws bodies in order, and what is drawn
        # first hides the floor behind it from being shaded at all.
        fx, fy = scene.floor
        self.floor = Body(bodies.floor(c, (fx, fy), FLOOR_RGBA), "floor", "floor")
        self.robot = PR2(c, scene.robot.pose, scene.robot.torso)
        shapes = p.getVisualShapeData(self.robot.id, physicsClientId=c)
        self._head_rgba = {link: next(v[7] for v in shapes if v[1] == link)
                           for link in (self.robot.link[name] for name in HEAD_LINKS)}
        self.arms = {s: ArmKinematics(s, scene.robot.torso) for s in "rl"}
        self.head = HeadKinematics()
        self.grasps: dict[str, Grasp] = {}
        self.loose: dict[str, tuple[Grasp, float | None]] = {}
        """Hands whose hold broke while their fingers stay where they stopped, what
        they held, and since when neither pad has touched it (:meth:`_slacken`)."""
        self.closing: dict[str, int] = {}
        """Hands closing on because what they held left the pads, and for how many
        controller ticks their fingers have stood still (:meth:`_close_on`)."""
        self.carried: dict[str, Attached] = {}
        """What the robot believes each hand holds, as it saw it before the grasp (the
        arm planner's memory: it attaches it to the hand)."""
        self.blockages: list[tuple[float, float, float]] = []
        """What the base found in its way that the map did not know: centres and
        radii (navigation's memory)."""
        self._collision_groups()
        self.settle()

    def _collision_groups(self) -> None:
        """The robot never collides with itself, and its base rolls on the floor
        without touching it.
        All of it is said with collision groups, never with per-pair filters: the
        broadphase drops such pairs at once, while a single pair filter sends every
        candidate pair through PyBullet's filter plugin, and self-pairs were added,
        sorted and dropped again at every step the arm moved (together about 5%
        of a run's physics, measured with perf)."""
        c, robot, floor = self.client, self.robot.id, self.floor.id
        for link in range(-1, p.getNumJoints(robot, physicsClientId=c)):
            p.setCollisionFilterGroupMask(robot, link, ROBOT_GROUP, ~(ROBOT_GROUP | FLOOR_GROUP),
                                          physicsClientId=c)
        p.setCollisionFilterGroupMask(floor, -1, STATIC_GROUP | FLOOR_GROUP,
                                      ~(STATIC_GROUP | ROBOT_GROUP), physicsClientId=c)

    def show_floor(self, visible: bool) -> None:
        """Draw the floor or not. Perception leaves it out: nothing can hide under
        it, and shading it is a third of a camera render."""
        rgba = [*FLOOR_RGBA[:3], 1.0 if visible else 0.0]
        p.changeVisualShape(self.floor.id, -1, rgbaColor=rgba, physicsClientId=self.client)

    def show_head(self, visible: bool) -> None:
        """Draw the head or not. The head camera renders without it: the camera sits
        inside the head's meshes, which it never sees, and PyBullet's software
        renderer, given a triangle through the camera's own plane, returned a frame
        with no colour and no depth at all (one start pose in ten of the drawer
        scene, 2 cm and 1.6 degrees off). A link's shapes can only be coloured
        together: shown again, each has the colour of its first (the head's mesh)."""
        for link, rgba in self._head_rgba.items():
            p.changeVisualShape(self.robot.id, link,
                                rgbaColor=rgba if visible else (0.0, 0.0, 0.0, 0.0),
                                physicsClientId=self.client)

    def _add(self, body: Body) -> None:
        self.bodies[body.name] = body
        if body.role == "object":
            self.started[body.name] = self.position(body)

    def close(self) -> None:
        if self.client >= 0:
            p.disconnect(physicsClientId=self.client)
            self.client = -1

    # -- time --------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since the start."""
        return self.steps * TIME_STEP

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps, inserting due objects and slipping
        grasps whose time has come."""
        c = self.client
        before = self.steps
        for _ in range(n):
            p.stepSimulation(physicsClientId=c)
            self.steps += 1
            if (self.loose or self.closing) and self.steps % GRIP_TICK == 0:
                self._gripper_tick()
            # each step, not each call: a call of several steps is a frame's time
            if self.on_frame is not None:
                self.on_frame()
            if self.pacer is not None:
                self.pacer()
        now = self.time
        if self.on_progress and self.steps // PROGRESS_EVERY != before // PROGRESS_EVERY:
            self.on_progress(round(now, 4))
        while self.pending and (self.pending[0].appear_at or 0.0) <= now:
            self._add(bodies.movable(c, self.pending.pop(0)))
        for side, g in list(self.grasps.items()):
            if g.slips_at is not None and now >= g.slips_at:
                self.release(side)  # the injected fault: the hand lets go
                self.robot.command_gripper(side, GRIPPER_OPEN)
            elif self._torn(side, g) or not self._pads_touch(side, g):
                self.release(side)  # the assist breaks; friction alone holds what it can
                self.loose[side] = (g, None)

    def before_operation(self, n: int) -> None:
        """Insert the objects due before the world's ``n``-th operation."""
        for obj in [o for o in self.pending_ops if (o.appear_at_op or 0) <= n]:
            self.pending_ops.remove(obj)
            self._add(bodies.movable(self.client, obj))

    def settle(self, seconds: float = 0.25) -> None:
        self.step(max(1, round(seconds / TIME_STEP)))

    def run_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Step until ``done()`` (checked at 20 Hz) or ``timeout`` simulated seconds."""
        limit = self.steps + math.ceil(timeout / TIME_STEP)
        while self.steps < limit:
            self.step(CHECK_EVERY)
            if done():
                return True
        return False

    # -- a person's hand ------------------------------------------------------------

    def put(self, name: str, position: Sequence[float]) -> list[float]:
        """Put an object elsewhere by hand, as a person would while the robot waits
        (to try a program against a changed place): at x, y, and z if given, else
        1 cm above where it is; then the physics runs a second, for it to settle.
        What the robot perceived stays as it was: it knows of the change when it
        looks again. Answers where the object came to rest. Raises ValueError, with
        what to do, for a body that is not a free object, one a hand holds, or a
        place off the floor."""
        c = self.client
        movable = sorted(n for n, b in self.bodies.items() if b.role in ("object", "container")
                         and p.getDynamicsInfo(b.id, -1, physicsClientId=c)[0] > 0)
        if name not in movable:
            what = f"the {name} is fixed in place" if name in self.bodies else \
                f"no object {name!r} here"
            raise ValueError(f"{what}: move one of "
                             f"{', '.join(movable) or 'none (this place has none)'}")
        held = {g.body.name for g in self.grasps.values()} | {
            g.body.name for g, _ in self.loose.values()}
        if name in held:
            raise ValueError(f"the robot holds {name}: run on until it lets go, or move "
                             f"another object")
        if len(position) not in (2, 3):
            raise ValueError("a position is x, y or x, y, z in metres")
        half = (self.scene.floor[0] / 2, self.scene.floor[1] / 2)
        if abs(position[0]) > half[0] or abs(position[1]) > half[1]:
            raise ValueError(f"({position[0]:.3g}, {position[1]:.3g}) is off the floor, "
                             f"which spans ±{half[0]:.1f} m by ±{half[1]:.1f} m")
        if len(position) == 3 and not 0.0 <= position[2] <= PUT_HEIGHT:
            raise ValueError(f"z {position[2]:.3g} m: put it between the floor (0) and "
                             f"{PUT_HEIGHT:.1f} m up")
        body = self.bodies[name].id
        where, quat = p.getBasePositionAndOrientation(body, physicsClientId=c)
        z = position[2] if len(position) == 3 else where[2] + 0.01
        p.resetBasePositionAndOrientation(body, (position[0], position[1], z), quat,
                                          physicsClientId=c)
        p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        self.settle(1.0)
        return [round(v, 4) for v in p.getBasePositionAndOrientation(body, physicsClientId=c)[0]]

    # -- poses ---------------------------------------------------------------------

    def base_transform(self) -> pin.SE3:
        """The base frame (base_footprint) in the world."""
        x, y, yaw = self.robot.base_pose()
        return pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, 0.0]))

    def tool_pose(self, side: str) -> pin.SE3:
        """The tool frame of arm ``side`` in the world."""
        return self.base_transform() * self.arms[side].fk(self.robot.arm_angles(side))

    def turn_head(self, pan: float, tilt: float, timeout: float = 5.0) -> bool:
        """Turn the head to (pan, tilt) (clipped to its limits) and wait until it is
        there, at most ``timeout`` simulated seconds; whether it got there."""
        target = self.robot.command_head(pan, tilt)

        def arrived() -> bool:
            return bool(np.max(np.abs(np.subtract(self.robot.head_angles(), target))) < 0.01)

        return self.run_until(arrived, timeout)

    def camera_pose(self) -> pin.SE3:
        pan, tilt = self.robot.head_angles()
        return self.base_transform() * self.head.camera(pan, tilt, self.robot.torso_height)

    def position(self, body: Body) -> np.ndarray:
        pos, _ = p.getBasePositionAndOrientation(body.id, physicsClientId=self.client)
        return np.array(pos)

    # -- grasps -------------------------------------------------------------------

    def _grippable(self, body_id: int, link: int) -> Body | None:
        """The body a pad may hold by what it touches: a free object, or a drawer
        by its handle."""
        for b in self.bodies.values():
            if b.id == body_id and ((b.role == "object" and link < 0)
                                    or (b.role == "drawer" and link == bodies.HANDLE_LINK)):
                return b
        return None

    def _pressed(self, side: str) -> list[dict[tuple[int, int], tuple[float, np.ndarray]]]:
        """For each pad of ``side``: what it touches (body id, link), with the
        normal force it presses with and the mean contact normal."""
        out = []
        for pad in self.robot.pads[side]:
            touch: dict[tuple[int, int], tuple[float, np.ndarray]] = {}
            for cp in p.getContactPoints(bodyA=self.robot.id, linkIndexA=pad,
                                         physicsClientId=self.client):
                key = (cp[2], cp[4])
                force, normal = touch.get(key, (0.0, np.zeros(3)))
                touch[key] = (force + cp[9], normal + np.array(cp[7]) * max(cp[9], 1e-6))
            out.append(touch)
        return out

    def _link_pose(self, body: int, link: int) -> tuple[Sequence[float], Sequence[float]]:
        """A link's centre-of-mass frame in the world (a base's when ``link`` is -1),
        the frame PyBullet's constraints are relative to."""
        pose: tuple[Sequence[float], Sequence[float]] = (
            p.getBasePositionAndOrientation(body, physicsClientId=self.client) if link < 0
            else p.getLinkState(body, link, physicsClientId=self.client)[:2])
        return pose

    def _fix(self, parent: int, parent_link: int, child: int, child_link: int,
             max_force: float) -> tuple[int, tuple[Sequence[float], Sequence[float]]]:
        """A fixed constraint of bounded force holding ``child`` where it is now
        relative to ``parent``; returns it and the child's pose in the parent's frame."""
        inv = p.invertTransform(*self._link_pose(parent, parent_link))
        rel = p.multiplyTransforms(*inv, *self._link_pose(child, child_link))
        return self.constrain(parent, parent_link, child, child_link, rel, max_force), rel

    def constrain(self, parent: int, parent_link: int, child: int, child_link: int,
                  rel: tuple[Sequence[float], Sequence[float]], max_force: float) -> int:
        """A fixed constraint of bounded force holding ``child`` at ``rel`` in the
        frame of ``parent``'s link; also how a checkpoint puts a grasp back."""
        c = self.client
        cid = p.createConstraint(parent, parent_link, child, child_link, p.JOINT_FIXED,
                                 [0, 0, 0], rel[0], [0, 0, 0], rel[1], physicsClientId=c)
        p.changeConstraint(cid, maxForce=max_force, physicsClientId=c)
        return int(cid)

    def grasp(self, side: str) -> Body | None:
        """Hold what both pads of ``side`` press on from opposite sides, once the
        fingers have closed on it (:meth:`PR2.close_gripper`), with a grasp-assist
        constraint; None (and no constraint) when nothing is held so.

        The fingers keep their collisions and stop where PyBullet's contacts stop
        them; then they hold there, as the PR2's gripper holds a stalled grasp. The
        constraint stands for the friction of the squeeze, which a solver of 10
        iterations does not build up (a blocked finger motor reached 8% of its
        effort). It holds at most what that friction holds, the friction
        coefficient times both pads' GRIP_FORCE, and :meth:`step` breaks it as
        soon as a pad comes off what it holds."""
        if side in self.grasps:
            return self.grasps[side].body
        left, right = self._pressed(side)
        best: tuple[float, Body, int] | None = None
        for key in left.keys() & right.keys():
            (fl, nl), (fr, nr) = left[key], right[key]
            body = self._grippable(*key)
            if body is None or min(fl, fr) < PRESS:
                continue
            if float(np.dot(nl / np.linalg.norm(nl), nr / np.linalg.norm(nr))) > OPPOSED:
                continue  # both pads on one side of it: the fingers do not enclose it
            if best is None or min(fl, fr) > best[0]:
                best = (min(fl, fr), body, key[1])
        if best is None:
            return None
        _, body, link = best
        self.robot.hold_fingers(side)
        mu = PAD_FRICTION * float(p.getDynamicsInfo(body.id, link, physicsClientId=self.client)[1])
        limit = mu * 2 * GRIP_FORCE
        cid, offset = self._fix(self.robot.id, self.robot.palm[side], body.id, link, limit)
        slip = self.scene.faults.grasp_slip
        slips_at = None
        if slip > 0 and self.rng.random() < slip:
            slips_at = self.time + float(self.rng.uniform(0.5, 2.0))
        self.grasps[side] = Grasp(cid, body, slips_at, link, offset, limit)
        return body

    def _pads_on(self, side: str, g: Grasp) -> list[bool]:
        """For each pad of ``side``, whether it touches what ``g`` held (within
        PAD_GAP: a pad pressing on a thing flickers in and out of PyBullet's
        contact list)."""
        return [bool(p.getClosestPoints(self.robot.id, g.body.id, PAD_GAP, pad, g.link,
                                        physicsClientId=self.client))
                for pad in self.robot.pads[side]]

    def _pads_touch(self, side: str, g: Grasp) -> bool:
        """Whether both pads of ``side`` still touch what they hold."""
        return all(self._pads_on(side, g))

    def _torn(self, side: str, g: Grasp) -> bool:
        """Whether the held thing was pulled out of the hand: the assist holds with
        what friction can, so what is stuck (a drawer at the end of its travel) or
        caught stays behind, and the hand loses it."""
        palm = self._link_pose(self.robot.id, self.robot.palm[side])
        expected, _ = p.multiplyTransforms(*palm, *g.offset)
        actual, _ = self._link_pose(g.body.id, g.link)
        return math.dist(expected, actual) > GRASP_TORN

    def _gripper_tick(self) -> None:
        """One tick of the gripper's controller (60 Hz) for the hands whose hold
        broke: how it holds on, or closes on."""
        now = self.time
        for side, (g, off) in list(self.loose.items()):
            self._slacken(side, g, off, now)
        self._close_on()

    def _slacken(self, side: str, g: Grasp, off: float | None, now: float) -> None:
        """Follow a hand whose hold broke (``off``: since when neither pad has
        touched what it held). Its fingers stay where they stopped, as the PR2's
        gripper holds a stalled grasp, for as long as either pad still touches what
        they held: the fingers are one linkage, so one pad pressed on it stalls
        both, and friction alone carries what it can. Where both pads press on it
        from opposite sides again (:meth:`grasp`), it is held again: a paper cup
        that turned in the hand as the wrist rolled, and came off one pad for a
        tick, was lost (trash_cleanup, seed 18). Once both have been off it
        for LOST_AFTER, nothing stalls the fingers and the gripper, still told to
        close, closes on (:meth:`_close_on`). Closing on at once instead pushed a
        cup that friction carried out of the hand (trash_cleanup, seeds 10-29:
        80 of 80 goals fell to 68)."""
        del self.loose[side]
        if self.grasp(side) is not None:
            return  # both pads press on it from opposite sides again: held again
        if any(self._pads_on(side, g)):
            self.loose[side] = (g, None)
        elif off is None:
            self.loose[side] = (g, now)
        elif now - off < LOST_AFTER:
            self.loose[side] = (g, off)
        else:
            self.closing[side] = 0

    def _close_on(self) -> None:
        """Close on, one tick, each hand that what it held has left: until both
        pads press on something from opposite sides, which is then held again
        (:meth:`grasp`), or until the fingers stand still. Shut, they tell the
        robot that the hand is empty (:meth:`PR2.feels_held`), and it forgets
        what it carried; stopped against something they do not enclose, they
        hold there."""
        robot = self.robot
        for side in list(self.closing):
            robot.close_gripper(side)
            if self.grasp(side) is not None:
                del self.closing[side]
                continue
            still = self.closing[side] + 1 if robot.fingers_still(side) else 0
            self.closing[side] = still
            if still >= GRIP_STILL:
                del self.closing[side]
                if robot.feels_held(side):
                    robot.hold_fingers(side)
                else:
                    self.carried.pop(side, None)

    def release(self, side: str) -> Body | None:
        """Let go of what the hand of ``side`` holds (the grasp assist); the fingers
        are the caller's to open or to keep closed."""
        self.loose.pop(side, None)
        self.closing.pop(side, None)
        g = self.grasps.pop(side, None)
        if g is None:
            return None
        p.removeConstraint(g.constraint, physicsClientId=self.client)
        return g.body

    def held(self, side: str) -> Body | None:
        g = self.grasps.get(side)
        return g.body if g else None

    # -- drawers ------------------------------------------------------------------

    def drawer_box(self, drawer: Body) -> tuple[Sequence[float], Sequence[float]]:
        """The drawer's bounds (lowest and highest corner in the world)."""
        lo, hi = p.getAABB(drawer.id, bodies.DRAWER_LINK, physicsClientId=self.client)
        return lo, hi

    def drawer_opening(self, drawer: Body) -> float:
        """How far the drawer of ``drawer``'s cabinet is out (m)."""
        return float(p.getJointState(drawer.id, bodies.DRAWER_LINK,
                                     physicsClientId=self.client)[0])
