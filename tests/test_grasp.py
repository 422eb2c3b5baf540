"""Grasps held by the fingers: the pads stop at what they close on and hold it by
their contacts; a grasp-assist constraint forms only while both pads press on it
from opposite sides, and the robot tells an empty grasp from its gripper's
opening, as the PR2 does."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from conftest import PROGRAMS
from roboflow.procedures.library import Library
from roboflow.worlds.sim import goals, manipulation
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.manipulation import symmetry
from roboflow.worlds.sim.perception import Detection
from roboflow.worlds.sim.robot import GRIPPER_EMPTY, GRIPPER_OPEN, TUCKED
from roboflow.worlds.sim.scene import load_scene, vary_scene
from roboflow.worlds.sim.world import SimWorld

LIBRARY = Library.load(PROGRAMS / "library")
TABLE_TOP = 0.72  # m, the blocks scene's table


@pytest.fixture
def world() -> Iterator[SimWorld]:
    w = SimWorld("blocks", 1, LIBRARY)
    w.look_at({"pose": "table"})
    yield w
    w.close()


def test_the_robot_has_no_phantom_mass() -> None:
    """Frames without an <inertial> (tool frames, the gripper's gap joint, camera
    frames) weigh nothing: PyBullet would hang 1 kg with a 1 kg m^2 inertia on each."""
    with SimWorld("blocks", 1) as world:
        sim = world.sim
        for side in "rl":
            for link in [sim.robot.palm[side], *sim.robot.pads[side]]:
                mass, _, inertia = p.getDynamicsInfo(sim.robot.id, link,
                                                     physicsClientId=sim.client)[:3]
                assert mass < 1.5 and max(inertia) < 0.1, (side, link, mass, inertia)


def test_a_lifted_block_is_touched_by_both_pads_and_nothing_else_of_the_robot(
        world: SimWorld) -> None:
    sim = world.sim
    lifted: list[set[str]] = []
    names = {v: k for k, v in sim.robot.link.items()}
    step = sim.step

    def watched(n: int = 1) -> None:
        step(n)
        g = sim.grasps.get("r")
        if g is None:
            return
        bottom = sim.position(g.body)[2] - g.body.size[2] / 2
        if bottom > TABLE_TOP + 0.03:  # in the air, away from the table
            touching = p.getContactPoints(sim.robot.id, g.body.id, physicsClientId=sim.client)
            lifted.append({names[cp[3]] for cp in touching})
            others = [b for b in sim.bodies.values() if b is not g.body and
                      p.getContactPoints(g.body.id, b.id, physicsClientId=sim.client)]
            assert not others, others

    sim.step = watched  # type: ignore[method-assign]
    assert world.manipulate({"action": "block_into_box"}) == "success"
    assert len(lifted) > 10  # sampled all the way from the table to the box
    pads = {"r_gripper_l_finger_link", "r_gripper_r_finger_link"}
    assert all(touched == pads for touched in lifted), lifted


def test_a_tool_point_above_the_block_lifts_nothing(world: SimWorld) -> None:
    action = LIBRARY.actions["block_into_box"]
    closing = next(k for k, pose in enumerate(action.poses) if pose.gripper == "closed")
    grasp = action.poses[closing]
    # 4.5 cm above the block's top: the pads' ends are clear above it
    above = grasp.model_copy(update={"position": (grasp.position[0], grasp.position[1],
                                                  0.045)})
    poses = list(action.poses)
    poses[closing] = above
    world.library.actions["block_above"] = action.model_copy(
        update={"name": "block_above", "poses": tuple(poses)})
    block = next(b for b in world.sim.bodies.values() if b.role == "object"
                 and world.sim.position(b)[1] < -0.0)
    before = {b.name: world.sim.position(b) for b in world.sim.bodies.values()
              if b.role == "object"}
    outcome = world.manipulate({"action": "block_above"})
    assert outcome == "failed" and outcome.cause == "grasp", (outcome, outcome.detail)
    assert "nothing grasped" in (outcome.detail or "")
    assert world.sim.held("r") is None and not world.sim.grasps
    after = {b.name: world.sim.position(b) for b in world.sim.bodies.values()
             if b.role == "object"}
    assert all(np.linalg.norm(after[n] - before[n]) < 0.01 for n in before), block.name
    assert world.sim.robot.gripper_opening("r") > GRIPPER_EMPTY  # opened again after


def _holding_a_block(world: SimWorld) -> int:
    """Take a block up with the fingers (block_into_box's poses up to the lift, as
    an action that ends holding it); the id of the block held."""
    action = LIBRARY.actions["block_into_box"]
    lift = next(k for k, pose in enumerate(action.poses) if pose.gripper == "closed") + 1
    world.library.actions["pick_block"] = action.model_copy(update={
        "name": "pick_block", "poses": action.poses[:lift + 1], "effects": (),
        "holding": None})
    assert world.manipulate({"action": "pick_block"}) == "success"
    g = world.sim.grasps["r"]
    assert world.sim.robot.feels_held("r")
    return g.body.id


def test_the_grasp_assist_breaks_when_a_pad_comes_off_and_forms_only_with_both(
        world: SimWorld) -> None:
    sim = world.sim
    block = _holding_a_block(world)
    assert p.getNumConstraints(physicsClientId=sim.client) == 1
    # one finger opens: that pad comes off, and the assist lets go at once
    p.setJointMotorControl2(sim.robot.id, sim.robot.fingers["r"][0], p.POSITION_CONTROL,
                            targetPosition=0.5, force=20.0, physicsClientId=sim.client)
    sim.step(12)
    assert "r" not in sim.grasps
    assert p.getNumConstraints(physicsClientId=sim.client) == 0
    # one pad still on the block: no grasp forms again
    touching = {cp[3] for cp in p.getContactPoints(sim.robot.id, block,
                                                   physicsClientId=sim.client)}
    assert sim.grasp("r") is None, touching
    assert p.getNumConstraints(physicsClientId=sim.client) == 0


def test_a_hand_that_loses_what_it_held_closes_on_feels_it_and_forgets_it(
        world: SimWorld) -> None:
    """Knocked out of the hand, the block is gone from between the pads: the
    gripper, still told to close, shuts, the robot feels an empty hand and its arm
    planner no longer carries the block (before, the fingers stayed where they had
    held it, and the robot went on believing it held the block)."""
    sim = world.sim
    block = _holding_a_block(world)
    assert "r" in sim.carried
    x, y, _ = sim.position(sim.grasps["r"].body)
    for _ in range(2):  # put 25 cm away, at rest: torn out of the hand in one step
        p.resetBasePositionAndOrientation(block, [x, y + 0.25, TABLE_TOP + 0.03],
                                          [0, 0, 0, 1], physicsClientId=sim.client)
        p.resetBaseVelocity(block, [0, 0, 0], [0, 0, 0], physicsClientId=sim.client)
        sim.step(1)
    sim.settle(1.0)
    assert "r" not in sim.grasps and p.getNumConstraints(physicsClientId=sim.client) == 0
    assert sim.robot.gripper_opening("r") < GRIPPER_EMPTY
    assert not sim.robot.feels_held("r")
    assert "r" not in sim.carried


def test_a_hold_whose_assist_broke_is_held_again_while_both_pads_press_on_it(
        world: SimWorld) -> None:
    """With the assist gone but the block still between the pads, the fingers stay
    where they stopped (the gripper does not squeeze on: that pushed cups out of the
    hand that friction had carried), and as both pads press on it from opposite
    sides, the assist forms again, once, on the same block."""
    sim = world.sim
    block = _holding_a_block(world)
    q = sim.robot.gripper_opening("r")
    g = sim.grasps["r"]
    sim.release("r")  # the assist alone goes, as when a pad lifts for a moment
    assert p.getNumConstraints(physicsClientId=sim.client) == 0
    sim.loose["r"] = (g, None)
    sim.settle(1.0)
    assert "r" not in sim.loose and "r" not in sim.closing
    assert sim.grasps["r"].body.id == block
    assert p.getNumConstraints(physicsClientId=sim.client) == 1
    assert abs(sim.robot.gripper_opening("r") - q) < 0.01
    assert sim.robot.feels_held("r")
    assert sim.position(g.body)[2] > TABLE_TOP + 0.05, "the block fell"
    touching = {cp[3] for cp in p.getContactPoints(sim.robot.id, block,
                                                   physicsClientId=sim.client)}
    assert set(sim.robot.pads["r"]) <= touching


def test_the_grasp_assist_holds_what_friction_can_and_no_more(world: SimWorld) -> None:
    sim = world.sim
    block = _holding_a_block(world)
    limit = sim.grasps["r"].limit
    assert 10.0 < limit < 100.0  # friction 1 times both pads' 20 N

    def pull(force: float, seconds: float) -> None:
        for _ in range(round(seconds * 120)):
            p.applyExternalForce(block, -1, [force, 0.0, 0.0], [0.0, 0.0, 0.0], p.LINK_FRAME,
                                 physicsClientId=sim.client)
            sim.step(1)

    pull(0.5 * limit, 0.5)
    assert "r" in sim.grasps  # half of it: held
    pull(3.0 * limit, 0.5)
    assert "r" not in sim.grasps  # three times it: torn out of the hand


def test_an_action_shown_holding_something_fails_when_the_hand_holds_nothing(
        world: SimWorld) -> None:
    """The second half of block_into_box (from the lift: shown holding the block)
    with an empty hand: the robot feels it holds nothing, and does not start."""
    action = LIBRARY.actions["block_into_box"]
    lift = next(k for k, pose in enumerate(action.poses) if pose.gripper == "closed") + 1
    world.library.actions["drop_block"] = action.model_copy(update={
        "name": "drop_block", "poses": action.poses[lift:], "effects": ()})
    assert action.poses[lift].gripper == "closed"
    arm = world.sim.robot.arm_angles("r")
    outcome = world.manipulate({"action": "drop_block"})
    assert outcome == "failed" and outcome.cause == "grasp"
    assert "holds nothing" in (outcome.detail or "")
    assert np.allclose(world.sim.robot.arm_angles("r"), arm, atol=1e-3)  # nothing moved


def test_a_block_behind_the_drawer_s_front_seen_in_part_is_taken_as_square() -> None:
    """The drawer's front hides the near side of a block close behind it: seen 5 by
    2.8 cm, it is still the square block the action was shown on, so the grasp is
    not turned by a quarter (it was, and the fingers closed on nothing)."""
    lm = LIBRARY.actions["block_out_of_drawer"].landmarks[1]
    assert lm.name == "block"
    part = Detection("block1", "box", (0.05, 0.028, 0.053), lm.color, (0.54, -0.25, 0.5),
                     400, "object", yaw=math.pi / 2)
    assert part.symmetry == math.pi  # oblong, as seen
    assert symmetry(lm, part) == math.pi / 2
    long = Detection("block1", "box", (0.09, 0.045, 0.05), lm.color, (0.54, -0.25, 0.5),
                     400, "object", yaw=math.pi / 2)
    assert symmetry(lm, long) == math.pi  # longer than the landmark: oblong indeed
    shipped = vary_scene(load_scene("drawer_full"), {  # the robot where it was shown
        "robot.spread": {"xy": [0.0, 0.0], "yaw": 0.0}, "containers.0.spread": {"xy": [0.0, 0.0]}})
    with SimWorld(shipped, 11, LIBRARY) as world:
        world.look_at({"pose": "cabinet"})
        assert world.manipulate({"action": "open_drawer"}) == "success"
        world.look_at({"pose": "cabinet"})  # the block is seen 5 by 2.8 cm (seed 11)
        outcome = world.manipulate({"action": "block_out_of_drawer"})
        assert outcome == "success", outcome.detail
        sim = world.sim
        block = next(b for b in sim.bodies.values() if b.role == "object")
        assert goals.inside(sim, block, sim.bodies["box"])


def test_an_arm_that_closed_on_nothing_beside_the_bottle_backs_out_and_folds() -> None:
    """Seed 15 of the bottle scene: the right grasp closes on nothing, its fingertips
    against the bottle, where no path can start. The arm backs out the way it came
    and folds again (before, it stayed where it closed, and the left arm's push
    found the right gripper in its way: supported_right_grasp missed its goal)."""
    with SimWorld("bottle", 15, LIBRARY) as w:
        w.look_at({"pose": "table_left"})
        bottle = next(b for b in w.sim.bodies.values() if b.role == "object")
        before = w.sim.position(bottle)
        outcome = w.manipulate({"action": "right_grasp_bottle"})
        assert outcome == "failed" and "nothing grasped" in (outcome.detail or ""), \
            "seed 15 no longer closes on nothing: choose a seed that does"
        assert manipulation.is_tucked(w.sim, "r")
        assert abs(w.sim.position(bottle)[2] - before[2]) < 0.01  # nudged, still standing
        assert w.manipulate({"action": "push_bottle_right"}) == "success"


def test_a_roll_joint_a_turn_off_is_as_folded(world: SimWorld) -> None:
    sim = world.sim
    q = np.array(TUCKED["r"])
    q[4] += 2 * math.pi  # the forearm roll turns without limits
    sim.robot.reset_joint(sim.robot.arm["r"], q.tolist())
    assert manipulation.is_tucked(sim, "r")
    q[4] += 0.2
    sim.robot.reset_joint(sim.robot.arm["r"], q.tolist())
    assert not manipulation.is_tucked(sim, "r")


def test_the_arm_planner_carries_only_what_the_gripper_feels(world: SimWorld) -> None:
    """A block that slipped out unseen is no longer attached to the hand the arm
    plans for: folding the arm does not plan around a block that is not there."""
    sim = world.sim
    _holding_a_block(world)
    assert manipulation.carried(sim, "r") is sim.carried["r"]
    sim.release("r")
    sim.robot.command_gripper("r", GRIPPER_OPEN)
    sim.settle(1.0)
    assert "r" in sim.carried  # the memory of what it took...
    assert manipulation.carried(sim, "r") is None  # ...but the gripper feels nothing


@pytest.mark.parametrize("seed", [0, 1])
def test_a_block_by_the_box_it_goes_into_is_grasped_from_the_side_clear_of_the_wall(
        seed: int) -> None:
    """A 5.2 cm block 5 cm from the wall of the box it goes into, turned so that the
    grasp shown would close across the wall: the fingers there would stand in the
    wall (the box is a landmark of the action, but at a grasp the hand touches
    only what it closes on), so the grasp is turned a quarter, and the block goes
    into the box. Before, the plan let a finger into the wall, the finger came
    down on it, and the gripper closed on nothing three times (sort_blocks, seed 15)."""
    scene = vary_scene(load_scene("sort_blocks"), {
        "objects.0.count": 0, "objects.1.count": 1,
        "objects.1.region": {"min": [0.6, -0.105], "max": [0.61, -0.095]},
        "objects.1.jitter.yaw": 0.0})
    with SimWorld(scene, seed, Library.load(PROGRAMS / "library")) as world:
        world.look_at({"pose": "table"})
        out = world.manipulate({"action": "block_into_box", "criteria": {
            "block": {"properties": {"height": 0.6, "width": 0.6}},
            "box": {"rank": "rightmost"}}})
        assert out == "success", out.detail
        assert world.goal_reached()  # the large block in the right box
