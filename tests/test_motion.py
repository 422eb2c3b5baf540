"""Arm motion for real: collision checking of the PR2 model against a planning
scene, RRT-Connect around what the straight joint line runs into, IK that turns
down colliding solutions, and timed paths followed under PyBullet physics."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import pytest

from conftest import PROGRAMS
from roboflow.procedures.library import Library
from roboflow.worlds.sim import arm_plan, collision, manipulation, motion
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.robot import READY, TUCKED
from roboflow.worlds.sim.world import SimWorld

DOWN = pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)  # the tool pointing down


@pytest.fixture
def world() -> Iterator[SimWorld]:
    w = SimWorld("blocks", 1)
    yield w
    w.close()


def _posture(world: SimWorld, where: list[float]) -> np.ndarray:
    """An IK solution with the tool pointing down at ``where`` (base frame)."""
    arm = world.sim.arms["r"]
    solution = arm.ik(pin.SE3(DOWN, np.array(where)), np.array(READY["r"]), restarts=16)
    assert solution is not None
    return solution.q


def _post(at: np.ndarray, height: float = 0.6) -> collision.Thing:
    """A 6 cm square post standing on the table, centred at ``at`` (world, x y)."""
    return collision.Thing("post", coal.Box(0.06, 0.06, height),
                           pin.SE3(np.eye(3), np.array([at[0], at[1], 0.72 + height / 2])))


def test_a_planned_path_goes_around_a_post_the_straight_line_runs_into(world: SimWorld
                                                                      ) -> None:
    sim = world.sim
    arm = sim.arms["r"]
    start = _posture(world, [0.55, -0.35, 0.95])
    goal = _posture(world, [0.55, 0.15, 0.95])
    # the post stands where the straight joint line takes the hand half way
    middle = sim.base_transform().act(arm.fk((start + goal) / 2).translation)
    post = _post(middle)
    checker = collision.ArmCollision("r", sim.robot.posture(),
                                     world.arm_map + [post])
    assert not checker.collides(start) and not checker.collides(goal)
    assert not motion.line_free(checker, start, goal)
    found = motion.plan_path(checker, arm, start, goal)
    assert isinstance(found, motion.Path), found
    assert found.planned and len(found.waypoints) >= 3
    assert all(motion.line_free(checker, a, b)
               for a, b in zip(found.waypoints, found.waypoints[1:], strict=False))
    # under physics, with the post really there: the arm gets round it untouched
    c = sim.client
    half = [0.03, 0.03, 0.3]
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
    body = p.createMultiBody(0.0, shape, -1, post.pose.translation.tolist(),
                             physicsClientId=c)
    sim.robot.reset_joint(sim.robot.arm["r"], start.tolist())
    sim.robot.command_arm("r", start, [0.0] * 7)
    touched = []
    step = sim.step

    def watched(n: int = 1) -> None:
        step(n)
        touched.extend(p.getContactPoints(sim.robot.id, body, physicsClientId=c))

    sim.step = watched  # type: ignore[method-assign]
    assert motion.follow(sim, "r", found.waypoints)
    assert not touched
    assert np.max(np.abs(sim.robot.arm_angles("r") - found.waypoints[-1])) < motion.ARRIVED
    # the straight line, followed for real, hits the post
    sim.step = step  # type: ignore[method-assign]
    sim.robot.reset_joint(sim.robot.arm["r"], start.tolist())
    sim.step = watched  # type: ignore[method-assign]
    motion.follow(sim, "r", [start, goal])
    assert touched


def test_no_path_is_a_reason_that_names_what_is_in_the_way(world: SimWorld) -> None:
    sim = world.sim
    arm = sim.arms["r"]
    start = _posture(world, [0.55, -0.35, 0.95])
    into_table = _posture(world, [0.6, -0.1, 0.70])  # the tool 2 cm inside the table top
    checker = collision.ArmCollision("r", sim.robot.posture(), world.arm_map)
    why = motion.plan_path(checker, arm, start, into_table)
    assert isinstance(why, str)
    assert why.startswith("the goal posture collides") and "table" in why


def test_ik_turns_down_colliding_solutions_and_restarts(world: SimWorld) -> None:
    sim = world.sim
    arm = sim.arms["r"]
    target = arm.fk(_posture(world, [0.55, -0.1, 0.9]))
    seed = arm.ik(target, np.array(READY["r"])).q  # type: ignore[union-attr]
    # a post where the elbow of that solution is
    model = collision.ArmCollision("r", sim.robot.posture(), [])
    pin.forwardKinematics(model.model, model.data, model._set(seed))
    elbow_at = model.data.oMi[model.model.getJointId("r_elbow_flex_joint")].translation
    post = collision.Thing("post", coal.Box(0.08, 0.08, 0.08), pin.SE3(np.eye(3), elbow_at))
    checker = collision.ArmCollision("r", sim.robot.posture(), [post])
    assert checker.collides(seed)
    other = arm.ik(target, seed, restarts=24, accept=lambda q: not checker.collides(q))
    assert other is not None and other.restarts > 0
    assert not checker.collides(other.q)
    reached = arm.fk(other.q)
    assert np.linalg.norm(reached.translation - target.translation) < 2e-3


def test_a_timed_path_keeps_every_joint_on_the_straight_line(world: SimWorld) -> None:
    sim = world.sim
    start = _posture(world, [0.55, -0.35, 0.95])
    goal = _posture(world, [0.45, -0.05, 1.1])
    sim.robot.reset_joint(sim.robot.arm["r"], start.tolist())
    sim.robot.command_arm("r", start, [0.0] * 7)
    off = []
    step = sim.step

    def watched(n: int = 1) -> None:
        step(n)
        q = sim.robot.arm_angles("r")
        s = float(np.clip((q - start) @ (goal - start) / ((goal - start) @ (goal - start)),
                          0, 1))
        off.append(float(np.max(np.abs(q - (start + s * (goal - start))))))

    sim.step = watched  # type: ignore[method-assign]
    t0 = sim.time
    assert motion.follow(sim, "r", [start, goal])
    took = sim.time - t0
    assert max(off) < 0.05  # rad off the line, at worst
    # no joint faster than the limit: the motion takes at least the distance / speed
    assert took >= float(np.max(np.abs(goal - start))) / motion.VELOCITY


def test_a_held_cup_never_enters_the_torso_when_the_arm_folds_for_driving() -> None:
    """What the hand holds is attached to the hand in the planning scene: the arm
    does not tuck it into the torso (it did, when the arm folded in straight joint
    lines), but carries it beside the base, and the robot can still drive."""
    with SimWorld("cup_grasp", 0, Library.load(PROGRAMS / "library")) as world:
        sim = world.sim
        world.look_at({"pose": "table"})
        assert world.manipulate({"action": "top_grasp_cup"}) == "success"
        cup = sim.held("r")
        assert cup is not None
        body = [sim.robot.link["base_footprint"], sim.robot.link["torso_lift_link"]]
        near: list[float] = []
        step = sim.step

        def watched(n: int = 1) -> None:
            step(n)
            for link in body:
                for c in p.getClosestPoints(cup.id, sim.robot.id, 0.05, linkIndexB=link,
                                            physicsClientId=sim.client):
                    near.append(c[8])

        sim.step = watched  # type: ignore[method-assign]
        assert world.tuck() is None
        assert world.navigate({"x": -0.3, "y": 0.0, "yaw": 0.0}) == "success"
        sim.step = step  # type: ignore[method-assign]
        assert sim.held("r") is cup
        # never inside the torso or the base, nor within a centimetre of them (folded
        # in straight joint lines, the cup ended 1.9 cm inside the torso)
        assert not near or min(near) > 0.01, min(near)


def test_an_arm_that_starts_touching_the_table_moves_off_it_first(world: SimWorld) -> None:
    """A fingertip within the margin of the table (after a grasp low on it) is a
    start in collision; the plan begins with a short move to a free posture near
    it, as MoveIt's start-state adapter does, instead of giving up."""
    sim = world.sim
    arm = sim.arms["r"]
    checker = collision.ArmCollision("r", sim.robot.posture(), world.arm_map)
    free = _posture(world, [0.55, -0.25, 0.95])
    # lower the hand until the margin kept from the table is breached
    start = None
    for z in np.arange(0.90, 0.70, -0.005):
        q = _posture(world, [0.55, -0.25, float(z)])
        if checker.collides(q):
            start = q
            break
    assert start is not None
    found = motion.plan_path(checker, arm, start, free)
    assert isinstance(found, motion.Path), found
    assert np.array_equal(found.waypoints[0], start)  # from where the arm is
    first_free = found.waypoints[1]
    assert not checker.collides(first_free)
    assert float(np.max(np.abs(first_free - start))) <= motion.ESCAPE + 1e-9
    # deep in the table there is no free posture near it: still refused, saying why
    deep = _posture(world, [0.55, -0.25, 0.70])
    assert checker.collides(deep)
    refused = motion.plan_path(checker, arm, deep, free)
    assert isinstance(refused, str) and refused.startswith("the arm starts in collision")


def test_what_the_hand_lets_go_of_stays_in_the_scene_where_it_was_let_go(
        world: SimWorld) -> None:
    """Once the hand opens, what it held is an obstacle where the hand left it (as
    MoveIt detaches a placed object into the world), so the arm going on does not
    sweep through it: the cup just put on a pile, which the last look did not see."""
    sim = world.sim
    arm = sim.arms["r"]
    at_a = [0.55, -0.35, 0.95]
    q_a, q_b = _posture(world, at_a), _posture(world, [0.55, 0.15, 0.95])
    planner = arm_plan.Planner("r", arm, sim.base_transform(), sim.robot.posture(),
                               list(world.arm_map))
    check = planner.checker(None)
    # a post held (in this test) beside the hand, so that it is let go of where
    # the straight line to B would take the arm through it
    middle = sim.base_transform().act(arm.fk((q_a + q_b) / 2).translation)
    post = collision.Thing("post", coal.Box(0.06, 0.06, 0.3), pin.SE3(np.eye(3), middle))
    held = collision.Attached("post", post.geometry, check.hand(q_a).inverse() * post.pose)
    steps = [arm_plan.Step(pin.SE3(DOWN, np.array(at_a)), "open", q_a, None),
             arm_plan.Step(arm.fk(q_b), "", q_b, None)]
    found = arm_plan.plan_action(planner, steps, q_a, lambda _c, q, _h: q, held)
    assert not isinstance(found, str), found
    motions, _back = found
    placed = [t for t in planner.things if t.name == "placed post"]
    assert len(placed) == 1
    assert np.allclose(placed[0].pose.translation, post.pose.translation, atol=1e-6)
    with_it = planner.checker(None)
    to_b = motions[1].waypoints
    assert np.allclose(to_b[-1], q_b)
    assert not motion.line_free(with_it, to_b[0], q_b)  # straight, it hits the post
    assert all(motion.line_free(with_it, a, b) for a, b in zip(to_b, to_b[1:], strict=False))


@pytest.fixture
def folding() -> Iterator[tuple[collision.ArmCollision, Any, np.ndarray, np.ndarray]]:
    """The right hand raised in front over a table, to be folded (tucked): a
    problem RRT-Connect must solve, the straight line being blocked. The checker,
    the arm, where it starts and where it goes."""
    raised = np.array([-0.6, -0.35, -1.4, -1.9, 0.0, -0.9, 0.0])
    with SimWorld("trash_cleanup", 0) as world:
        sim = world.sim
        assert world.navigate({"x": 0.6, "y": 2.0, "yaw": 0.0}) == "success"
        world.look_at({"pan": 0.0, "tilt": 0.7})
        assert manipulation.move_arm(sim, "r", raised)
        check = manipulation.planner(sim, "r", world.arm_map).checker(None, touching=False)
        yield check, sim.arms["r"], sim.robot.arm_angles("r"), np.array(TUCKED["r"])


def test_a_path_that_cuts_a_corner_between_ompl_checks_is_searched_for_finer(
        folding: tuple[collision.ArmCollision, Any, np.ndarray, np.ndarray],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Folding the raised right hand: at OMPL's steps of 0.035 and 0.02 rad the
    path found runs through the table's edge between two of OMPL's checks, and
    fails ours; at 0.01 OMPL finds one that passes. (Before the third step, a
    demonstration that put a cup down could not fold the arm.)"""
    check, arm, start, goal = folding
    found = motion.plan_path(check, arm, start, goal)
    assert not isinstance(found, str), found
    assert all(motion.line_free(check, a, b)
               for a, b in zip(found.waypoints, found.waypoints[1:], strict=False))
    monkeypatch.setattr(motion, "OMPL_STEPS", motion.OMPL_STEPS[:2])
    assert motion.plan_path(check, arm, start, goal) \
        == "no collision-free path found in 60,000 collision checks of planning"


def test_a_plan_is_the_same_on_a_slow_machine(
        folding: tuple[collision.ArmCollision, Any, np.ndarray, np.ndarray],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The planner's budget is collision checks, not seconds: with a clock that
    runs 10 s at every reading (a machine loaded past reason), folding the raised
    hand still finds a path, the very same one. (With 2 s of wall time, the same
    seed's plan succeeded or not with the machine's load.)"""
    check, arm, start, goal = folding
    here = motion.plan_path(check, arm, start, goal)
    assert not isinstance(here, str) and here.planned, here
    now = [0.0]

    def slow() -> float:
        now[0] += 10.0
        return now[0]

    monkeypatch.setattr(motion.time, "perf_counter", slow)
    there = motion.plan_path(check, arm, start, goal)
    assert not isinstance(there, str), there
    assert there.seconds >= 10.0  # it did read the slow clock
    assert len(there.waypoints) == len(here.waypoints)
    assert all(np.array_equal(a, b) for a, b in zip(here.waypoints, there.waypoints,
                                                    strict=True))
