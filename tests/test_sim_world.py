"""The simulated PR2, for real: PyBullet scenes built to cause each outcome of each
procedure, blocks_into_box on 0, 1, 3 and 5 blocks, determinism, perception
against ground truth."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from conftest import PROGRAMS
from roboflow.lang import (
    JsonLinesTrace,
    Machine,
    Op,
    OpSite,
    TraceRecorder,
    parse,
    read_document,
)
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library
from roboflow.worlds.sim import goals, manipulation, selection
from roboflow.worlds.sim.bodies import DRAWER_LINK, HANDLE_LINK, HANDLE_OUT
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.kinematics import ArmKinematics
from roboflow.worlds.sim.scene import Scene, list_scenes, load_scene, resolve, vary_scene
from roboflow.worlds.sim.world import SimWorld

LIBRARY = Library.load(PROGRAMS / "library")
SCENES = Path(load_scene.__globals__["SCENES_DIR"])
BLOCKS = json.loads((SCENES / "blocks.json").read_text())
DRAWER = json.loads((SCENES / "drawer.json").read_text())


def scene(base: dict[str, Any], **changes: Any) -> Scene:
    return vary_scene(Scene.model_validate(base), {k.replace("__", "."): v
                                                   for k, v in changes.items()})


def perform(world: SimWorld, text: str) -> str:
    """The outcome of one Op (written in .rf syntax) performed by ``world``."""
    op = parse(f"main {{ a -> {text} }}").graph("main").node("a")
    assert isinstance(op, Op)
    site = OpSite("main", "a", op.operation, REGISTRY[op.operation.type].outcomes, "main.a")
    _, outcome = world.perform(site, None)
    assert outcome in site.outcomes
    world.last_outcome = outcome  # type: ignore[attr-defined]
    return outcome


def why(world: SimWorld) -> tuple[str | None, str | None]:
    """The cause and detail the world gave for the last outcome :func:`perform` got."""
    outcome = world.last_outcome  # type: ignore[attr-defined]
    return getattr(outcome, "cause", None), getattr(outcome, "detail", None)


MANIP = 'Op(Manipulate(action="block_into_box"), [s, f, f, f])'


# -- scenes, kinematics, perception ---------------------------------------------------


@pytest.mark.parametrize("name", list_scenes())
def test_every_shipped_scene_builds(name: str) -> None:
    with SimWorld(name, seed=3) as world:
        assert world.sim.time > 0
        assert world.goal_reached() in (True, False, None)


def test_randomization_is_driven_by_the_seed() -> None:
    varied = scene(BLOCKS, objects__0__count={"min": 0, "max": 5})
    counts = {len(resolve(varied, s)) for s in range(12)}
    assert len(counts) > 2 and counts <= set(range(6))
    assert resolve(varied, 4) == resolve(varied, 4)


def test_ik_round_trips_and_respects_limits() -> None:
    arm = ArmKinematics("r", 0.2)
    rng = np.random.default_rng(0)
    for _ in range(30):
        theta = rng.uniform(arm.lower, arm.upper)
        target = arm.fk(theta)
        result = arm.ik(target, np.clip(theta + rng.normal(0, 0.2, 7), arm.lower, arm.upper))
        assert result is not None
        assert np.all(result.q >= arm.lower - 1e-9) and np.all(result.q <= arm.upper + 1e-9)
        reached = arm.fk(result.q)
        assert np.linalg.norm(reached.translation - target.translation) < 1e-3
    far = pin.SE3(np.eye(3), np.array([2.0, 0.0, 1.0]))
    assert arm.ik(far, restarts=2) is None


def nearest_body(world: SimWorld, d: Any) -> Any:
    """The body a detection shows: the one nearest its centre (the truth, for tests)."""
    return min(world.sim.bodies.values(),
               key=lambda b: float(np.linalg.norm(world.sim.position(b)[:2] - d.position[:2])))


def test_detections_agree_with_ground_truth() -> None:
    """Each object and the box seen once, as what it is: centre within 1.5 cm of the
    body's, each dimension within 20 %, colour within 0.25 (shading darkens it)."""
    with SimWorld("blocks", seed=5, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        seen = world.camera.look()
        assert sorted(d.name for d in seen) == ["block1", "block2", "block3", "box1"]
        bodies = [nearest_body(world, d) for d in seen]
        assert sorted(b.name for b in bodies) == ["block1", "block2", "block3", "box"]
        for d, body in zip(seen, bodies, strict=True):
            assert d.role == ("container" if body.role == "container" else "object")
            centre = world.sim.position(body)
            assert np.linalg.norm(np.array(d.position[:2]) - centre[:2]) < 0.015, body.name
            truth = [*sorted(body.size[:2], reverse=True), body.size[2]]
            assert np.allclose(d.size, truth, rtol=0.2), body.name
            assert np.all(np.abs(np.array(d.color) - body.color) < 0.25), body.name


def test_only_what_is_in_view_is_detected() -> None:
    with SimWorld("blocks", seed=5, library=LIBRARY) as world:
        world.look_at({"pan": 2.5, "tilt": 0.3})
        assert world.camera.look() == []


# -- LookAt ----------------------------------------------------------------------------


def test_lookat_forms_move_the_head_and_always_succeed() -> None:
    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        assert perform(world, "Op(LookAt(pan=0.5, tilt=0.3), [s])") == "success"
        assert np.allclose(world.sim.robot.head_angles(), (0.5, 0.3), atol=0.02)
        assert perform(world, 'Op(LookAt(pose="table"), [s])') == "success"
        table = LIBRARY.head_poses["table"]
        assert np.allclose(world.sim.robot.head_angles(), (table.pan, table.tilt), atol=0.02)
        assert perform(world, "Op(LookAt(target=[0.63, -0.3, 0.77]), [s])") == "success"
        cam = world.sim.camera_pose()
        ray = cam.actInv(np.array([0.63, -0.3, 0.77]))
        assert math.hypot(ray[0], ray[1]) / ray[2] < 0.03  # the point is at the centre


def test_collision_groups_spare_the_robot_itself_and_the_floor() -> None:
    with SimWorld("blocks", seed=1) as world:
        sim = world.sim
        c, robot = sim.client, sim.robot.id
        block = next(b for b in sim.bodies.values() if b.role == "object")
        tool = sim.tool_pose("r")
        pos = tool.translation + tool.rotation @ np.array([-0.05, 0.0, 0.0])
        p.resetBasePositionAndOrientation(block.id, pos.tolist(), [0, 0, 0, 1],
                                          physicsClientId=c)
        sim.step(1)
        assert p.getContactPoints(robot, block.id, physicsClientId=c)  # objects collide
        assert not p.getContactPoints(robot, robot, physicsClientId=c)
        assert not p.getContactPoints(robot, sim.floor.id, physicsClientId=c)


def test_a_drawer_handle_is_seen_apart_from_its_cabinet_and_moves_with_the_drawer() -> None:
    with SimWorld("drawer", seed=0) as world:
        sim = world.sim
        cabinet = sim.bodies["cabinet"]
        world.look_at({"pan": 0.1, "tilt": 0.85})
        for opening in (0.0, 0.15):
            p.resetJointState(cabinet.id, DRAWER_LINK, opening, physicsClientId=sim.client)
            sim.settle()
            handle = [d for d in world.camera.look() if d.role == "handle"]
            assert [d.name for d in handle] == ["handle1"]
            bar = p.getLinkState(cabinet.id, HANDLE_LINK, physicsClientId=sim.client)[0]
            # the centre of what is seen: the bar and its posts, towards the drawer
            assert np.allclose(handle[0].position, np.add(bar, [HANDLE_OUT / 2, 0, 0]),
                               atol=0.02)


@pytest.mark.parametrize(("travel", "outcome"), [(0.28, "success"), (0.05, "failed")])
def test_a_drawer_opens_by_its_handle_as_far_as_it_goes(travel: float, outcome: str) -> None:
    """Pulling a drawer that stops after 5 cm tears the handle from the hand."""
    with SimWorld(scene(DRAWER, drawers__0__travel=travel), seed=0, library=LIBRARY) as world:
        world.look_at({"pose": "cabinet"})
        assert perform(world, 'Op(Manipulate(action="open_drawer"), [s, f, f, f])') == outcome
        opening = world.sim.drawer_opening(world.sim.bodies["cabinet"])
        assert opening == pytest.approx(0.2, abs=0.04) if outcome == "success" \
            else opening < travel + 0.04


def test_the_idle_arm_steps_aside_when_its_fold_stands_in_the_way() -> None:
    """Pushed shut from 2 cm to the left, the drawer is so near the torso that the
    right forearm passes where the folded left arm is: the left arm swings out of the
    way (it holds nothing), and the right arm closes the drawer."""
    drawer = scene(DRAWER, drawers__0__opening=0.22,
                   robot__pose=[0.02338, 0.00343, 0.03009],
                   robot__spread={"xy": [0.0, 0.0], "yaw": 0.0})
    with SimWorld(drawer, seed=0, library=LIBRARY) as world:
        cabinet = world.sim.bodies["cabinet"]
        assert world.sim.drawer_opening(cabinet) > 0.15
        world.look_at({"pose": "cabinet"})
        assert perform(world, 'Op(Manipulate(action="close_drawer"), [s, f, f, f])') \
            == "success", why(world)
        assert world.sim.drawer_opening(cabinet) < 0.03
        assert not manipulation.is_tucked(world.sim, "l")


def test_a_drawer_pushed_as_shown_slides_on_to_closed_and_that_is_the_effect() -> None:
    """Open 22 cm where the demonstration's was open 20: the push shown slides it
    on to closed, past where the demonstration's stopped, and the handle is seen
    4 cm from where the demonstration left it. What the push was for happened, and
    the post-condition says so: the handle is as far along its runners, or further."""
    drawer = scene(DRAWER, drawers__0__opening=0.22, robot__pose=[0.0041, 0.0078, -0.0196],
                   robot__spread={"xy": [0.0, 0.0], "yaw": 0.0})
    with SimWorld(drawer, seed=6, library=LIBRARY) as world:
        world.look_at({"pose": "cabinet"})
        assert perform(world, 'Op(Manipulate(action="close_drawer"), [s, f, f, f])') \
            == "success", why(world)
        assert world.sim.drawer_opening(world.sim.bodies["cabinet"]) <= goals.DRAWER_SHUT


def test_a_push_shown_on_a_drawer_open_further_stops_where_the_drawer_is_closed() -> None:
    """close_drawer was shown pushing a drawer open 19 cm; this one is open 15 cm.
    The push's last pose, 19 cm on from the handle, lies 4 cm inside the cabinet's
    front, where the hand has no posture (unreachable, at 2 seeds of 50 of
    take_block_out_of_drawer): holding the handle, the hand goes only as far as
    the drawer goes, to closed."""
    drawer = scene(DRAWER, drawers__0__opening=0.15)
    with SimWorld(drawer, seed=0, library=LIBRARY) as world:
        world.look_at({"pose": "cabinet"})
        assert perform(world, 'Op(Manipulate(action="close_drawer"), [s, f, f, f])') \
            == "success", why(world)
        assert world.sim.drawer_opening(world.sim.bodies["cabinet"]) <= goals.DRAWER_SHUT


def test_a_drop_at_the_edge_of_reach_goes_to_a_place_half_a_block_nearer() -> None:
    """Seed 32 of drawer_full: the robot's start and the box's place put the box
    4.6 cm further left of the right arm than shown. The arm reaches no place over
    it a block's width from the demonstrated one, but one half a block nearer."""
    with SimWorld("drawer_full", seed=32, library=LIBRARY) as world:
        world.look_at({"pose": "cabinet"})
        assert perform(world, 'Op(Manipulate(action="open_drawer"), [s, f, f, f])') \
            == "success", why(world)
        world.look_at({"pose": "cabinet"})
        assert perform(world, 'Op(Manipulate(action="block_out_of_drawer"), [s, f, f, f])') \
            == "success", why(world)
        sim = world.sim
        assert goals.inside(sim, sim.bodies["block"], sim.bodies["box"])


def test_a_cup_is_returned_only_upright_on_the_table_it_started_on() -> None:
    """The goal of show_and_return reads where the cup started, whichever table
    the seed put it on, so one goal holds for every seed."""
    for seed in (0, 1):
        with SimWorld("two_tables", seed=seed, library=LIBRARY) as world:
            sim = world.sim
            cup = sim.bodies["cup"]
            returned = goals.Returned(returned=goals.Descriptor(kind="paper_cup"))
            assert goals.holds(sim, returned)  # where it was put
            x, y, z = sim.position(cup)
            p.resetBasePositionAndOrientation(cup.id, (x, -y, z), (0, 0, 0, 1),
                                              physicsClientId=sim.client)
            assert not goals.holds(sim, returned)  # on the other table
            p.resetBasePositionAndOrientation(cup.id, (x + 0.05, y, z), (0, 0, 0, 1),
                                              physicsClientId=sim.client)
            assert goals.holds(sim, returned)  # elsewhere on its own table
            lying = p.getQuaternionFromEuler((math.pi / 2, 0, 0))
            p.resetBasePositionAndOrientation(cup.id, (x, y, 0.72 + 0.033), lying,
                                              physicsClientId=sim.client)
            assert not goals.holds(sim, returned)  # knocked over


# -- Manipulate --------------------------------------------------------------------------


def test_manipulate_success_puts_a_block_into_the_box() -> None:
    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert perform(world, MANIP) == "success"
        inside = [b for b in world.sim.bodies.values()
                  if b.role == "object" and goals.inside(world.sim, b, world.sim.bodies["box"])]
        assert len(inside) == 1


def test_manipulate_not_found_when_no_block_is_in_view() -> None:
    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        world.look_at({"pan": -2.0, "tilt": 0.6})
        assert perform(world, MANIP) == "not_found"
        assert why(world) == ("perception", "block: best match 0.00 < 0.80; "
                                            "box: best match 0.00 < 0.80")


def test_the_trace_says_why_an_op_did_not_succeed() -> None:
    """Op records of outcomes other than success carry the world's detail and cause,
    in the JSON Lines trace as in the recorder; success records have neither."""
    import io

    program = parse('main { look -> Op(LookAt(pan=-2.0, tilt=0.6), [find]) '
                    'find -> Op(Manipulate(action="block_into_box"), [ok, no, no, no]) '
                    'ok -> Success no -> Failure }')
    stream, recorder = io.StringIO(), TraceRecorder()
    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        Machine(program, REGISTRY, world, observers=[JsonLinesTrace(stream), recorder]).run()
    lines = [json.loads(line) for line in stream.getvalue().splitlines()]
    assert lines[:-1] == recorder.records()[:-1]
    assert "detail" not in lines[0]
    assert lines[1]["outcome"] == "not_found" and lines[1]["cause"] == "perception"
    assert lines[1]["detail"].startswith("block: best match 0.00 < 0.80")
    assert list(lines[1]) == ["step", "graph", "node", "rule", "outcome", "detail", "cause",
                              "depth"]


def test_matching_is_one_optimal_assignment_that_says_why_it_failed() -> None:
    """Two landmarks of one kind: the first gets the better object (the single cup,
    not the pile); with one object for two landmarks the reason says so."""
    from roboflow.procedures.library import Landmark
    from roboflow.worlds.sim.manipulation import match
    from roboflow.worlds.sim.perception import Detection

    cup = Landmark(name="cylinder", shape="cylinder", size=(0.06, 0.06, 0.09),
                   color=(0.8, 0.75, 0.2))
    onto = cup.model_copy(update={"name": "cylinder2"})

    def seen(name: str, x: float, height: float) -> Detection:
        return Detection(name, "cylinder", (0.06, 0.06, height), (0.8, 0.75, 0.2),
                         (x, 0.0, 0.75), 300, "object", fill=0.79)

    single, pile = seen("cylinder1", 0.6, 0.09), seen("cylinder2", 0.5, 0.18)
    found = match([cup, onto], [pile, single], 0.8)
    assert found.matched == [single, pile]
    alone = match([cup, onto], [single], 0.8)
    assert alone.matched is None
    assert alone.reason([cup, onto], 0.8) == ("2 landmarks (cylinder, cylinder2) but 1 "
                                              "object seen alike enough to them")
    far, near = seen("cylinder3", 1.2, 0.09), seen("cylinder4", 0.55, 0.09)
    assert match([cup], [far, near], 0.8).matched == [near]  # a tie: the nearer one


def test_a_shape_in_doubt_matches_either_shape() -> None:
    """A block seen small (in a drawer, 160 pixels) fills 0.857 of its box, under
    the line between round and square (0.86): labelled a cylinder, it is in
    doubt, and matches the block shown; a footprint that fills 0.80 is round."""
    from roboflow.procedures.library import Landmark
    from roboflow.worlds.sim.manipulation import match
    from roboflow.worlds.sim.perception import Detection

    block = Landmark(name="block", shape="box", size=(0.05, 0.05, 0.05),
                     color=(0.08, 0.49, 0.16))

    def seen(fill: float) -> Detection:
        return Detection("cylinder1", "cylinder", (0.052, 0.049, 0.053), (0.07, 0.54, 0.17),
                         (0.58, -0.24, 0.5), 160, "object", fill=fill)

    assert seen(0.857).doubtful and selection.similarity(block, seen(0.857)) > 0.9
    assert not seen(0.80).doubtful and selection.similarity(block, seen(0.80)) < 0.5
    assert match([block], [seen(0.857)], 0.8).matched is not None


def test_similarity_threshold_decides_what_matches() -> None:
    green = scene(BLOCKS, objects__0__color=[0.15, 0.75, 0.2])
    with SimWorld(green, seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert perform(world, MANIP) == "not_found"
        cause, detail = why(world)
        assert cause == "perception"
        assert re.fullmatch(r"block: best match 0\.[67]\d < 0\.80", detail or ""), detail
        assert perform(world, 'Op(Manipulate(action="block_into_box", similarity=0.6), '
                              '[s, f, f, f])') == "success"


def test_manipulate_unreachable_when_the_block_is_too_far() -> None:
    far = scene(BLOCKS, objects__0__region={"min": [0.95, 0.0], "max": [1.0, 0.2]},
                objects__0__count=1, robot__spread={"xy": [0.0, 0.0], "yaw": 0.0})
    with SimWorld(far, seed=1, library=LIBRARY) as world:
        world.look_at({"target": [0.95, 0.1, 0.72]})
        assert perform(world, MANIP) == "unreachable"
        cause, detail = why(world)
        assert cause == "reach"
        assert re.fullmatch(r"pose \d of block_into_box \(relative to block\): no IK solution",
                            detail or ""), detail


def test_manipulate_failed_when_an_obstacle_blocks_the_arm() -> None:
    """A post beside the table, in the right arm's way but not in the camera's (one
    in front of the box hides it: not_found)."""
    post = scene(BLOCKS, obstacles=[{"name": "post", "size": [0.04, 0.3, 1.25],
                                      "at": [0.35, -0.45]}])
    with SimWorld(post, seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert perform(world, MANIP) == "failed"
        cause, detail = why(world)
        assert cause == "motion" and "blocked" in (detail or ""), detail


def test_manipulate_failed_when_the_grasp_slips() -> None:
    slippery = scene(BLOCKS, faults={"grasp_slip": 1.0})
    with SimWorld(slippery, seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert perform(world, MANIP) == "failed"
        assert world.sim.held("r") is None
        cause, detail = why(world)
        assert cause == "grasp" and "slipped" in (detail or ""), detail


# -- Navigate ----------------------------------------------------------------------------


NAV = 'Op(Navigate(location="far_room"), [s, f])'


def test_navigate_reaches_the_far_room() -> None:
    with SimWorld("corridor", seed=0) as world:
        assert perform(world, NAV) == "success"
        assert world.goal_reached() is True


def test_navigate_fails_when_a_wall_closes_the_way() -> None:
    closed = load_scene("corridor").model_dump()
    closed["walls"] = [*closed["walls"], {"start": [1.0, -0.6], "end": [1.0, 0.6]},
                       {"start": [1.0, 1.2], "end": [1.0, 2.4]}]
    with SimWorld(Scene.model_validate(closed), seed=0) as world:
        t0 = world.sim.time
        assert perform(world, NAV) == "failed"
        assert world.sim.time - t0 < 1.0  # no path: it does not even start
        cause, detail = why(world)
        assert cause == "navigation" and (detail or "").startswith("no path from"), detail


def test_navigate_replans_around_an_unknown_blockage() -> None:
    with SimWorld("corridor_blocked", seed=0) as world:
        assert perform(world, NAV) == "success"
        assert world.sim.robot.base_pose()[1] > 1.0 or world.goal_reached()


def test_navigate_fails_when_the_way_stays_blocked() -> None:
    blocked = load_scene("corridor_blocked").model_dump()
    crate = {"name": "crate2", "size": [0.5, 1.0, 0.6], "at": [1.0, 1.8], "known": False}
    blocked["obstacles"] = [*blocked["obstacles"], crate]
    with SimWorld(Scene.model_validate(blocked), seed=0) as world:
        assert perform(world, NAV) == "failed"
        cause, detail = why(world)
        assert cause == "navigation" and detail is not None, detail


def test_objects_appear_during_the_run() -> None:
    late = scene(BLOCKS, objects=[*BLOCKS["objects"], {
        "name": "late", "shape": "box", "size": [0.05, 0.05, 0.05], "color": [0.85, 0.15, 0.1],
        "on": "table", "at": [0.55, -0.02], "appear_at": 5.0}])
    with SimWorld(late, seed=1, library=LIBRARY) as world:
        assert "late" not in world.sim.bodies
        world.sim.settle(5.0)
        assert "late" in world.sim.bodies


# -- whole programs ----------------------------------------------------------------------


def run_blocks(count: int, seed: int) -> tuple[dict[str, Any], list[dict[str, Any]], Any]:
    variant = scene(BLOCKS, objects__0__count=count)
    program = read_document(PROGRAMS / "blocks_into_box.json").program
    with SimWorld(variant, seed=seed, library=LIBRARY) as world:
        rec = TraceRecorder()
        result = Machine(program, REGISTRY, world, observers=[rec],
                         final_fields=world.final_fields).run()
        final = {name: tuple(np.round(world.sim.position(b), 6))
                 for name, b in world.sim.bodies.items() if b.role == "object"}
    return result.to_json(), rec.records()[:-1], final


@pytest.mark.parametrize("count", [0, 1, 3, 5])
def test_blocks_into_box_on_any_number_of_blocks(count: int) -> None:
    result, trace, _ = run_blocks(count, seed=2)
    assert result["result"] == "success" and result["goal"] is True
    finds = [r["outcome"] for r in trace if r["node"] == "find"]
    # one success per block, and more when a dropped block missed the box and the loop
    # picked it up again; the run ends when no block is left outside the box
    assert finds[-1] == "not_found" and set(finds[:-1]) <= {"success"}
    assert len(finds) - 1 >= count
    assert result["sim_time"] > 0 and result["wall_time"] > 0


def test_same_scene_and_seed_same_run() -> None:
    a = run_blocks(2, seed=7)
    b = run_blocks(2, seed=7)
    assert a[1] == b[1] and a[2] == b[2]
    assert {k: v for k, v in a[0].items() if k != "wall_time"} == \
        {k: v for k, v in b[0].items() if k != "wall_time"}


def test_same_run_across_processes() -> None:
    def trace() -> list[dict[str, Any]]:
        out = subprocess.run(
            [sys.executable, "-m", "roboflow.cli", "run", str(PROGRAMS / "blocks_into_box.json"),
             "--world", "sim", "--scene", "blocks", "--seed", "11", "--trace", "-"],
            capture_output=True, text=True, timeout=300, check=True)
        lines = [json.loads(line) for line in out.stdout.splitlines()]
        lines[-1].pop("wall_time")
        return lines

    first = trace()
    assert first[-1]["result"] == "success" and first[-1]["goal"] is True
    assert trace() == first


def test_objects_appear_before_a_given_operation() -> None:
    late = scene(BLOCKS, objects__0__count=1, objects=[*BLOCKS["objects"][:0], {
        "name": "late", "shape": "box", "size": [0.05, 0.05, 0.05], "color": [0.85, 0.15, 0.1],
        "on": "table", "at": [0.55, 0.05], "appear_at_op": 2}])
    with SimWorld(late, seed=1, library=LIBRARY) as world:
        assert perform(world, "Op(LookAt(pose=\"table\"), [s])") == "success"
        assert "late" not in world.sim.bodies
        assert perform(world, MANIP) == "success"  # the 2nd operation: the block came first
        assert goals.inside(world.sim, world.sim.bodies["late"], world.sim.bodies["box"])


def test_grasp_slip_is_also_a_run_option() -> None:
    with SimWorld("blocks", seed=1, library=LIBRARY, grasp_slip=1.0) as world:
        world.look_at({"pose": "table"})
        assert perform(world, MANIP) == "failed"


def test_objects_standing_on_one_another_are_seen_as_one_pile() -> None:
    """As a tabletop segmenter sees them: the pile is named after its lowest object
    and is as tall as the two nested."""

    with SimWorld("stack_cups", seed=1, library=LIBRARY) as world:
        cups = sorted((b for b in world.sim.bodies.values() if b.role == "object"),
                      key=lambda b: b.name)
        lower, upper = cups[1], cups[2]
        x, y, z = world.sim.position(lower)
        p.resetBasePositionAndOrientation(upper.id, [x, y, z + lower.size[2] + 0.002],
                                          [0, 0, 0, 1], physicsClientId=world.sim.client)
        world.sim.settle(0.5)
        # the upper cup sank into the lower one (they nest): the pile reaches from
        # the lower one's bottom to the upper one's rim
        tall = world.sim.position(upper)[2] + upper.size[2] / 2 \
            - (world.sim.position(lower)[2] - lower.size[2] / 2)
        assert tall < lower.size[2] + 0.6 * upper.size[2]
        world.look_at({"pose": "table"})
        detections = world.camera.look()
        # the upper cup stands right over the lower one: the pile is the detection
        # over both, the other one is the third cup
        at = world.sim.position(lower)[:2]
        pile = min(detections, key=lambda d: float(np.linalg.norm(np.array(d.position[:2]) - at)))
        others = {nearest_body(world, d).name: d for d in detections if d is not pile}
    assert len(detections) == 2 and set(others) == {cups[0].name}
    assert float(np.linalg.norm(np.array(pile.position[:2]) - at)) < 0.015
    assert pile.size[2] == pytest.approx(tall, abs=0.015)
    assert others[cups[0].name].size[2] == pytest.approx(cups[0].size[2], abs=0.01)


@pytest.mark.parametrize("nests", [True, False])
def test_a_pile_of_nesting_cups_comes_up_whole_with_its_lowest_cup(nests: bool) -> None:
    """Paper cups nest: the pile taken by its lowest cup comes along into the box,
    the upper cup inside it, held by nothing but its walls. Solid cups do not
    nest: stood on one another, the upper one is 9 cm up, not the 3.8 cm the
    stacking was shown with, and the robot, looking again, sees that it failed."""
    varied = scene(json.loads((SCENES / "stack_cups_box.json").read_text()),
                   objects__0__nests=nests)
    # seed 1 (seeds 1 and 2 pass): at seed 0 both cups go into the box, but the
    # pile spills there and ends 14 cm from where the demonstration left it, an
    # `effect` miss of the kind docs/evaluation.md counts
    with SimWorld(varied, seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        stacked = perform(world, 'Op(Manipulate(action="stack_cup"), [s, f, f, f])')
        if not nests:
            assert stacked == "failed"
            return
        assert stacked == "success"
        world.look_at({"pose": "table"})
        assert perform(world, 'Op(Manipulate(action="pile_into_box"), [s, f, f, f])') \
            == "success"
        box = world.sim.bodies["box"]
        cups = [b for b in world.sim.bodies.values() if b.role == "object"]
        assert sum(goals.inside(world.sim, b, box) for b in cups) == 2
        assert p.getNumConstraints(physicsClientId=world.sim.client) == 0  # let go


def test_a_side_grasp_shown_low_on_a_pile_of_two_takes_a_pile_of_three_whole() -> None:
    """pile_into_box was shown on a pile of two, its fingers 6 cm over the pile's
    foot. They keep that height over the foot of what they take
    (``manipulation.pose_target``): kept as far below the top, they took a pile
    of three by its middle cup and left the lowest behind (and came 3 cm lower
    at a single cup, where the forearm met the table: the scenario *one cup*)."""
    varied = scene(json.loads((SCENES / "stack_cups_box.json").read_text()),
                   objects__0__count=3,
                   objects__0__region={"min": [0.48, -0.1], "max": [0.64, 0.22]})
    # seed 2: kept under the top, the grasp takes two cups of three, and the robot,
    # looking again, does not see the lowest left behind (over seeds 10 to 29 the
    # three-cup scenario reached its goal 9 times of 20 so, 15 now)
    with SimWorld(varied, seed=2, library=LIBRARY) as world:
        sim = world.sim
        cups = [b for b in sim.bodies.values() if b.role == "object"]
        foot = sim.position(cups[0])
        for lower, upper in zip(cups, cups[1:], strict=False):  # each 1 cm into the one below
            top = sim.position(lower)[2] + lower.size[2] / 2
            p.resetBasePositionAndOrientation(
                upper.id, [foot[0], foot[1], top - 0.01 + upper.size[2] / 2], [0, 0, 0, 1],
                physicsClientId=sim.client)
            sim.settle(1.5)
        world.look_at({"pose": "table"})
        outcome = world.manipulate({"action": "pile_into_box"})
        assert outcome == "success", outcome.detail
        assert goals.inside_all(sim, cups, sim.bodies["box"]) == {b.name for b in cups}


def test_arm_motions_start_and_stop_smoothly() -> None:
    from roboflow.worlds.sim.motion import ACCELERATION, VELOCITY, timed

    a = np.zeros(7)
    for longest in (0.02, 0.3, 2.0):
        b = np.array([longest, -longest / 2, 0.0, longest / 4, 0.0, 0.0, -longest])
        segment = timed(a, b)
        ts = np.linspace(0.0, segment.duration, 400)
        path = np.array([segment.at(t)[0] for t in ts])
        speed = np.array([segment.at(t)[1] for t in ts])
        assert np.allclose(path[0], a) and np.allclose(path[-1], b, atol=1e-9)
        # on the straight line, every joint in step, never faster than the limit
        s = path[:, 0] / longest
        assert np.allclose(path, s[:, None] * b[None, :], atol=1e-9)
        assert np.all(np.diff(s) >= -1e-12)
        assert np.abs(speed).max() <= VELOCITY + 1e-6
        # from rest to rest, speeding up no faster than the limit allows
        assert np.abs(speed[0]).max() < 1e-6 and np.abs(speed[-1]).max() < 1e-6
        accel = np.diff(speed[:, 0]) / np.diff(ts)
        assert np.abs(accel).max() <= ACCELERATION * 1.05


def test_a_blockage_is_marked_further_along_the_path_not_behind() -> None:
    from roboflow.worlds.sim.navigation import along

    path = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]
    assert along(path, (0.5, 0.05), 0.3) == pytest.approx((0.8, 0.0))
    assert along(path, (0.9, 0.0), 0.3) == pytest.approx((1.0, 0.2))  # round the corner
    assert along(path, (1.0, 0.9), 0.5) == pytest.approx((1.0, 1.0))  # not past the end
