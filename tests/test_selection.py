"""Object selection criteria and Detect (issue 18), in real PyBullet scenes with the
head camera's default noise: per-property matching, spatial relations and their
disjunctions, ranks, and Detect answering as objects come and go during a run."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from conftest import PROGRAMS
from roboflow.lang import Machine, TraceRecorder, parse
from roboflow.procedures import REGISTRY
from roboflow.procedures.criteria import Criteria
from roboflow.procedures.library import Library
from roboflow.worlds.sim import manipulation
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.scene import load_scene, vary_scene
from roboflow.worlds.sim.world import SimWorld

LIBRARY = Library.load(PROGRAMS / "library")
TRAY = {"shape": "open_box", "size": [0.22, 0.22, 0.03], "color": [0.55, 0.45, 0.3]}
BOX = {"shape": "open_box", "size": [0.28, 0.24, 0.1], "color": [0.25, 0.37, 0.67],
       "similarity": 0.85}
CUP = {"shape": "cylinder", "size": [0.07, 0.07, 0.1], "color": [0.8, 0.3, 0.6]}
BLUE = [0.0, 0.45, 0.95]


def rf(value: Any) -> str:
    """A parameter value in .rf syntax (JSON)."""
    return json.dumps(value)


def perform(world: SimWorld, text: str) -> Any:
    """The outcome of one Op (in .rf syntax), with its cause and detail."""
    from roboflow.lang import Op, OpSite

    op = parse(f"main {{ a -> {text} }}").graph("main").node("a")
    assert isinstance(op, Op)
    assert REGISTRY[op.operation.type].check_params(op.operation.params) == []
    site = OpSite("main", "a", op.operation, REGISTRY[op.operation.type].outcomes, "main.a")
    return world.perform(site, None)[1]


def chosen(world: SimWorld, action: str, criteria: dict[str, Any]) -> str | None:
    """The body the action's first landmark is matched to, with ``criteria``, in a
    look from where the robot stands (the name of the body under the detection)."""
    seen = world.camera.look()
    x, y, _ = world.sim.robot.base_pose()
    found = manipulation.match(
        LIBRARY.actions[action].landmarks, seen, 0.8, (x, y),
        {k: Criteria.model_validate(v) for k, v in criteria.items()}, world.sim.base_transform())
    if found.matched is None:
        return None
    d = found.matched[0]
    return min((b for b in world.sim.bodies.values() if b.role == "object"),
               key=lambda b: math.dist(world.sim.position(b)[:2], d.position[:2])).name


def test_the_tallest_of_three_cups_over_twenty_seeds() -> None:
    """Heights 7, 10 and 13 cm (±5 %), anywhere in reach: width decides what is a cup,
    tallest which one; then the grasp takes it on three of the seeds."""
    criteria = {"cylinder": {"properties": {"width": 0.3}, "rank": "tallest"}}
    picks = []
    for seed in range(20):
        with SimWorld("cup_heights", seed, LIBRARY) as world:
            world.look_at({"pose": "table"})
            picks.append(chosen(world, "top_grasp_cup", criteria))
            if seed < 3:
                assert perform(world, f'Op(Manipulate(action="top_grasp_cup", '
                                      f'criteria={rf(criteria)}), [s, n, u, f])') == "success"
                assert world.sim.held("r").name == "tall"
    assert picks == ["tall"] * 20
    # the same three cups by the overall similarity alone: the tallest is not the one
    with SimWorld("cup_heights", 0, LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert chosen(world, "top_grasp_cup", {}) != "tall"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_block_on_the_tray_and_not_the_blocks_beside_it(seed: int) -> None:
    criteria = {"block": {"where": [[{"relation": "on", "to": TRAY}]]}}
    with SimWorld("tray", seed, LIBRARY) as world:
        world.look_at({"pose": "table"})
        # without the criterion, a block beside the tray (nearer, not inside anything)
        assert chosen(world, "block_into_box", {}).startswith("beside")
        assert perform(world, f'Op(Manipulate(action="block_into_box", '
                              f'criteria={rf(criteria)}), [s, n, u, f])') == "success"
        assert world.goal_reached()  # on_tray in the box, neither block beside it
        # nothing is on the tray now: the criterion finds none, and says why
        world.look_at({"pose": "table"})
        again = perform(world, f'Op(Manipulate(action="block_into_box", '
                               f'criteria={rf(criteria)}), [s, n, u, f])')
        assert again == "not_found"
        # the two beside it and the one in the box: where is asked, inside or not
        assert again.detail == "block: 3 objects fit, none where the criteria ask"


def test_height_alone_takes_a_blue_cup_shown_a_magenta_one_and_colour_alone_refuses() -> None:
    scene = vary_scene(load_scene("cup_grasp"), {"objects.0.color": BLUE})
    act = 'Op(Manipulate(action="top_grasp_cup"{}), [s, n, u, f])'
    with SimWorld(scene, 0, LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert perform(world, act.format("")) == "not_found"  # overall similarity: too blue
        colour = {"cylinder": {"properties": {"color": 0.2}}}
        refused = perform(world, act.format(f", criteria={rf(colour)}"))
        assert refused == "not_found"
        assert refused.detail == "cylinder: no object within the chosen properties' tolerances"
        height = {"cylinder": {"properties": {"height": 0.15}}}
        assert perform(world, act.format(f", criteria={rf(height)}")) == "success"
        assert world.sim.held("r").name == "cup"


def test_a_disjunction_selects_from_either_side() -> None:
    """[[on the tray], [near the box]]: the leftmost that fits is the block on the tray,
    the rightmost a block by the box; the block that is neither is never taken."""
    scene = vary_scene(load_scene("tray"), {
        "objects.1.region": {"min": [0.52, -0.1], "max": [0.56, 0.08]},
        "objects.1.min_spacing": 0.16})
    either = [[{"relation": "on", "to": TRAY}],
              [{"relation": "near", "to": BOX, "within": 0.26}]]
    # a block by its size, whatever shape a look takes it for (in some looks the
    # camera sees the block by the box round: its fill near a cup's)
    size = {"height": 0.25, "width": 0.25}
    with SimWorld(scene, 1, LIBRARY) as world:
        world.look_at({"pose": "table"})
        box = world.sim.position(world.sim.bodies["box"])
        near = {b.name for b in world.sim.bodies.values() if b.name.startswith("beside")
                and math.dist(world.sim.position(b)[:2], box[:2]) <= 0.24}
        assert len(near) == 1  # the layout: one block by the box, one further up
        assert chosen(world, "block_into_box", {"block": {
            "where": either, "rank": "leftmost", "properties": size}}) == "on_tray"
        assert chosen(world, "block_into_box", {"block": {
            "where": either, "rank": "rightmost", "properties": size}}) in near
        neither = {"block": {"properties": size, "where": [[
            {"relation": "on", "to": TRAY, "negated": True},
            {"relation": "near", "to": BOX, "within": 0.26, "negated": True}]]}}
        far = chosen(world, "block_into_box", neither)
        assert far is not None and far.startswith("beside") and far not in near


DETECT = f"Detect(object={rf({**CUP, 'properties': {'height': 0.2, 'width': 0.3}})})"


def test_detect_answers_as_a_cup_appears_and_is_taken_away() -> None:
    """A program that looks for a cup three times: none at first; one put on the table
    before the third operation; none once the robot holds it."""
    scene = vary_scene(load_scene("cup_grasp"), {"objects.0.appear_at_op": 3})
    program = parse(f"""
    main {{
      look  -> Op(LookAt(pose="table"), [first])
      first -> Op({DETECT}, [bad, again])
      again -> Op({DETECT}, [pick, bad])
      pick  -> Op(Manipulate(action="top_grasp_cup"), [last, bad, bad, bad])
      last  -> Op({DETECT}, [bad, done])
      done  -> Success
      bad   -> Failure
    }}""")
    assert program.version == 2
    with SimWorld(scene, 0, LIBRARY) as world:
        trace = TraceRecorder()
        Machine(program, REGISTRY, world, observers=[trace]).run()
        records = trace.records()
        assert [r["outcome"] for r in records if r.get("rule") == "op"] == \
            ["success", "not_found", "found", "success", "not_found"]
        assert records[-1]["result"] == "success"
        assert world.sim.held("r") is world.sim.bodies["cup"]


def test_detect_with_a_relation_and_its_reasons() -> None:
    block = {"shape": "box", "size": [0.05, 0.05, 0.05], "color": [0.85, 0.15, 0.1]}
    with SimWorld("tray", 0, LIBRARY) as world:
        world.look_at({"pose": "table"})
        on_tray = [[{"relation": "on", "to": TRAY}]]
        assert perform(world, f"Op(Detect(object={rf(block)}, where={rf(on_tray)}), "
                              f"[y, n])") == "found"
        assert len(world.last_found) == 1
        tray = world.sim.bodies["on_tray"]
        p.resetBasePositionAndOrientation(tray.id, (0.9, 0.5, 0.75), (0, 0, 0, 1),
                                          physicsClientId=world.sim.client)
        world.sim.settle(0.3)
        gone = perform(world, f"Op(Detect(object={rf(block)}, where={rf(on_tray)}), [y, n])")
        assert gone == "not_found"
        assert gone.detail == "3 fit the description, none where the criteria ask"
        cup = perform(world, f"Op(Detect(object={rf(CUP)}), [y, n])")
        assert (cup, cup.detail) == ("not_found", "5 seen, none fits the description")


def test_criteria_of_landmarks_the_action_lacks_are_e010() -> None:
    from roboflow.procedures.library import check_library

    crit = {"blok": {"rank": "tallest"},
            "block": {"where": [[{"relation": "near", "to": "bin"}, {"relation": "in",
                                                                     "to": "box"}]]}}
    program = parse(f'main {{ pick -> Op(Manipulate(action="block_into_box", '
                    f'criteria={rf(crit)}), [done, done, done, done])\n done -> Success }}')
    problems = check_library(program, LIBRARY, "here")
    assert [(p.code, p.message) for p in problems] == [
        ("E010", "node 'pick' gives criteria for landmark 'blok', which action "
                 "'block_into_box' does not have (it has: block, box)"),
        ("E010", "node 'pick' gives criteria for landmark 'bin', which action "
                 "'block_into_box' does not have (it has: block, box)")]
    # well-formed criteria of the action's own landmarks: none
    good = {"block": {"rank": "nearest", "where": [[{"relation": "near", "to": "box"}]]}}
    program = parse(f'main {{ pick -> Op(Manipulate(action="block_into_box", '
                    f'criteria={rf(good)}), [done, done, done, done])\n done -> Success }}')
    assert check_library(program, LIBRARY, "here") == []


def test_criteria_parameters_are_checked_against_their_schema() -> None:
    manipulate, detect = REGISTRY["Manipulate"], REGISTRY["Detect"]
    assert manipulate.check_params({"action": "a", "criteria": {"c": {"rank": "tall"}}}) == [
        "parameter 'criteria.c.rank': Input should be 'nearest', 'farthest', 'leftmost', "
        "'rightmost', 'tallest', 'shortest', 'largest' or 'smallest'"]
    assert manipulate.check_params({"action": "a", "criteria": {"c": {"where": [[]]}}}) == [
        "parameter 'criteria.c.where': each alternative lists at least one relation"]
    assert manipulate.check_params(
        {"action": "a", "criteria": {"c": {"properties": {"height": 0}}}}) == [
        "parameter 'criteria.c.properties.height': Input should be greater than 0"]
    assert detect.check_params({"object": CUP}) == []
    named = detect.check_params({"object": CUP, "where": [[{"relation": "on", "to": "tray"}]]})
    assert named == ["where: a Detect has no other landmarks; describe the other object "
                     "(shape, size, colour)"]


def _centre(world: SimWorld, body: str) -> tuple[float, float]:
    """The pixel of the head image the detection nearest ``body`` is centred on (what
    a user clicks)."""
    pos = world.sim.position(world.sim.bodies[body])
    d = min(world.last_detections, key=lambda d: math.dist(d.position[:2], pos[:2]))
    return (d.bbox[0] + d.bbox[2]) / 2, (d.bbox[1] + d.bbox[3]) / 2


def test_a_clicked_block_is_described_with_its_relations_and_a_detect_of_it_outlines_it(
        ) -> None:
    """The teacher's side of instantiating a Detect from the camera view: the object
    clicked, as perception measures it, with the relation that holds (on the tray);
    a Detect of it by height alone finds every block; adding 'on the tray' finds the
    clicked one only, and the robot view is told which to outline."""
    from roboflow.worlds.sim.teach import Teacher
    from roboflow.worlds.sim.teach_commands import Detect

    with SimWorld("tray", 0, LIBRARY) as world:
        teacher = Teacher(world)
        world.look_at({"pose": "table"})
        world.last_detections = world.camera.look()
        u, v = _centre(world, "on_tray")
        got = teacher.describe_at_pixel(u, v)
        on_tray = got["object"]
        desc = got["description"]
        assert desc["shape"] == "box" and all(abs(s - 0.05) < 0.012 for s in desc["size"])
        relations = [(r["relation"]["relation"], r["relation"]["to"]["shape"])
                     for r in got["relations"]]
        assert ("on", "open_box") in relations  # the tray, described
        assert world.summary()["found"] == [on_tray]  # the clicked one is outlined
        by_height = {**desc, "properties": {"height": 0.2}}
        every = teacher.detect(Detect(object=by_height))
        assert every["outcome"] == "found" and len(every["found"]) == 3  # the blocks
        on = next(r["relation"] for r in got["relations"] if r["relation"]["relation"] == "on")
        only = teacher.detect(Detect(object=by_height, where=((on,),)))
        assert only["found"] == [on_tray] and world.summary()["found"] == [on_tray]
        off = {**on, "negated": True}
        beside = teacher.detect(Detect(object=by_height, where=((off,),)))
        assert len(beside["found"]) == 2 and on_tray not in beside["found"]
        with pytest.raises(ValueError, match="no object there"):
            teacher.describe_at_pixel(2, 2)


def test_teaching_proposes_the_relations_that_held_and_the_kept_ones_pick_the_object(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Demonstrating on the block on the tray: the teacher is told it was on the tray;
    kept at save, the action's replay takes the block on the tray, where one saved
    without it takes the nearest block beside it (and which() shows what the
    relation lets in, and the tray it holds to)."""
    from roboflow.worlds.sim.teach import Teacher

    with SimWorld("tray", 1, LIBRARY) as world:
        teacher = Teacher(world)
        world.look_at({"pose": "table"})
        teacher.start_action("r")
        target = world.sim.position(world.sim.bodies["on_tray"])
        down = pin.SE3(pin.utils.rpyToMatrix(0.0, math.pi / 2, 0.0),
                       np.array([target[0], target[1], target[2] + 0.12]))
        assert teacher.recorder is not None and teacher.recorder.move_to(down)
        teacher.save_pose()
        proposed = teacher.propose_relations()
        assert list(proposed) == ["block"]
        kinds = {(r["relation"]["relation"], r["relation"]["to"]["shape"])
                 for r in proposed["block"]}
        assert ("on", "open_box") in kinds
        on = next(r["relation"] for r in proposed["block"] if r["relation"]["relation"] == "on")
        with pytest.raises(ValueError, match="no landmark of"):
            teacher.save_action("touch", criteria={"tray": Criteria()})
        action = teacher.save_action("touch", criteria={
            "block": Criteria.model_validate({"where": [[on]]})})
        assert action.criteria["block"].where[0][0].relation == "on"
        world.look_at({"pose": "table"})
        world.last_detections = world.camera.look()
        shown = teacher.which("touch", "block", action.criteria["block"])
        assert len(shown) == 1 and shown[0]["relations"][0]["relation"]["relation"] == "on"
        tray = shown[0]["relations"][0]["object"]
        seen = {d.name: d for d in world.last_detections}
        assert seen[tray].role == "container"
        # with no relation, the block stood in a container as demonstrated: the same one
        assert [o["object"] for o in teacher.which("touch", "block", Criteria())] == \
            [shown[0]["object"]]
        # not on the tray: the relation stands in for where it was demonstrated
        off = Criteria.model_validate({"where": [[{**on, "negated": True}]]})
        beside = teacher.which("touch", "block", off)
        assert len(beside) == 2 and shown[0]["object"] not in {o["object"] for o in beside}
        # replayed, the kept relation picks the block on the tray; a box's own criteria
        # for the landmark stand instead of it
        planned = []  # the object each replay planned its motion on
        real_plan = manipulation.plan
        monkeypatch.setattr(manipulation, "plan", lambda sim, action, matched, *a, **k: (
            planned.append(matched[0].position[:2]), real_plan(sim, action, matched, *a, **k))[1])
        assert world.manipulate({"action": "touch"}) == "success"
        assert math.dist(planned[-1], target[:2]) < 0.03
        world.look_at({"pose": "table"})
        assert world.manipulate({"action": "touch", "criteria": {
            "block": off.model_dump(mode="json")}}) == "success"
        assert min(math.dist(planned[-1], seen[o["object"]].position[:2]) for o in beside) < 0.03
