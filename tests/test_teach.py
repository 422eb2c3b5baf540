"""Programming by demonstration on the simulated robot: instantiating look-at,
navigate and manipulate procedures, and the default program of a demonstrated run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from conftest import PROGRAMS
from roboflow.lang import Operation, parse, print_program
from roboflow.procedures import REGISTRY
from roboflow.procedures.bottom_up import default_program
from roboflow.procedures.library import Library
from roboflow.worlds.sim.kinematics import rot_to_quat
from roboflow.worlds.sim.manipulation import move_arm
from roboflow.worlds.sim.teach import Teacher, TeachError, library_teacher
from roboflow.worlds.sim.world import SimWorld

DOWN = rot_to_quat(pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)).tolist()
RAISED = np.array([-0.6, -0.35, -1.4, -1.9, 0.0, -0.9, 0.0])


DEFAULT = """
main {
  s1 -> Op(LookAt(pose="table"), [s2])
  s2 -> Op(Navigate(location="%s"), [s3, fail])
  s3 -> Op(Manipulate(action="%s"), [done, fail, fail, fail])
  done -> Success
  fail -> Failure
}"""
"""The default program of a run of look, drive, manipulate (paper Sec. III-D.2)."""


def test_default_program_of_a_demonstrated_run() -> None:
    run = [Operation("LookAt", {"pose": "table"}), Operation("Navigate", {"location": "t1"}),
           Operation("Manipulate", {"action": "pick"})]
    assert default_program(run, REGISTRY) == parse(DEFAULT % ("t1", "pick"))
    only_looks = default_program([Operation("LookAt", {"pan": 0.0, "tilt": 0.5})], REGISTRY)
    assert print_program(only_looks).splitlines()[1:3] == [
        "  s1   -> Op(LookAt(pan=0.0, tilt=0.5), [done])", "  done -> Success"]
    with pytest.raises(ValueError):
        default_program([], REGISTRY)


def teach_block_into_box(t: Teacher) -> None:
    seen = t.start_action("r")
    box = next(d for d in seen if d["role"] == "container")
    block = min((d for d in seen if d["role"] == "object"), key=lambda d: d["position"][1])
    b, c = np.array(block["position"]), np.array(box["position"])
    assert move_arm(t.sim, "r", RAISED)
    first = t.save_pose()
    assert first["frame"] == "base"  # far from every object: relative to the base
    for target, grip in ((b + [0, 0, 0.15], None), (b, "close"), (b + [0, 0, 0.2], None),
                         (c + [0, 0, 0.12], "open")):
        assert t.move_gripper_to(list(target), DOWN)
        if grip:
            held = t.gripper(open=grip == "open")
            assert (held is not None) == (grip == "close")
        pose = t.save_pose()
        assert pose["frame"] == ("box" if grip == "open" else "block")
    assert move_arm(t.sim, "r", RAISED)
    t.save_pose()
    t.save_action("taught", "a block into the box")


def test_a_taught_action_works_in_a_new_scene_with_the_objects_moved(tmp_path: Path) -> None:
    t = library_teacher("blocks", 1, tmp_path)
    try:
        t.world.look_at({"pan": 0.0, "tilt": 0.6})
        teach_block_into_box(t)
        assert t.replay("taught") == "success"  # replayed at once to check it
    finally:
        t.world.close()
    saved = json.loads((tmp_path / "actions" / "taught.json").read_text())
    assert [lm["name"] for lm in saved["landmarks"]] == ["block", "box"]
    library = Library.load(tmp_path)
    for seed in (4, 9):  # other positions, sizes and colours
        with SimWorld("blocks", seed, library) as world:
            world.look_at({"pan": 0.0, "tilt": 0.6})
            assert world.manipulate({"action": "taught"}) == "success"


def test_look_at_a_clicked_pixel_centres_it(tmp_path: Path) -> None:
    import math

    from roboflow.worlds.sim.perception import FOV, render

    t = library_teacher("blocks", 2, tmp_path)
    try:
        t.world.look_at({"pan": 0.35, "tilt": 0.45})
        box = max(t.world.camera.look(), key=lambda d: d.pixels)  # the box, part in view
        u, v = (box.bbox[0] + box.bbox[2]) / 2, (box.bbox[1] + box.bbox[3]) / 2
        f = 120 / math.tan(math.radians(FOV) / 2)
        z = float(render(t.sim).depth[int(v), int(u)])
        clicked = t.sim.camera_pose().act(np.array([(u + 0.5 - 160) / f * z,
                                                    (v + 0.5 - 120) / f * z, z]))
        t.look_at_pixel(u, v)
        local = t.sim.camera_pose().actInv(clicked)
        pu, pv = 160 + f * local[0] / local[2], 120 + f * local[1] / local[2]
        assert abs(pu - 160) < 4 and abs(pv - 120) < 4, (pu, pv)  # the point is centred
        pose = t.save_head_pose("box_view")
        saved = json.loads((tmp_path / "head_poses" / "box_view.json").read_text())
        assert saved["pan"] == pose.pan
        with pytest.raises(TeachError):
            t.look_at_pixel(400, 10)
    finally:
        t.world.close()


def test_driving_the_base_is_under_physics(tmp_path: Path) -> None:
    t = library_teacher("corridor", 0, tmp_path)
    try:
        start = t.drive()
        moved = t.drive(forward=1.0, seconds=1.0)
        assert moved["x"] - start["x"] > 0.2
        t.drive(left=1.0, seconds=1.0)
        for _ in range(12):  # into the wall on the left (y = 2.5): it stops there
            last = t.drive(left=1.0, seconds=1.0)
        assert last["y"] < 2.5 - 0.3
        loc = t.save_location("by_the_wall")
        assert Library.load(tmp_path).locations["by_the_wall"] == loc
        assert t.go_to(-2.0, 0.0, 0.0)
    finally:
        t.world.close()


def test_recording_a_run_makes_its_default_program(tmp_path: Path) -> None:
    t = library_teacher("blocks", 1, tmp_path)
    try:
        t.recording = True
        t.world.look_at({"pan": 0.0, "tilt": 0.6})
        t.save_head_pose("table")
        t.save_location("here")
        teach_block_into_box(t)
        program = t.default_program()
    finally:
        t.world.close()
    assert program == parse(DEFAULT % ("here", "taught"))


def test_the_shipped_library_was_taught_by_the_script() -> None:
    action = json.loads((PROGRAMS / "library" / "actions" / "block_into_box.json").read_text())
    assert action["poses"][0]["frame"] == "base"
    assert {p["frame"] for p in action["poses"][1:-1]} == {"block", "box"}


def test_two_landmarks_of_one_kind_get_names_of_their_own(tmp_path: Path) -> None:
    """A cup to pick up and a cup to put it on are two landmarks, named by what the
    camera sees (a round thing): cylinder and cylinder2."""
    t = library_teacher("stack_cups", 1, tmp_path)
    try:
        t.world.look_at({"pan": 0.0, "tilt": 0.6})
        seen = sorted((d for d in t.start_action("r") if d["role"] == "object"),
                      key=lambda d: d["position"][1])
        for cup in seen[:2]:
            assert t.move_gripper_to(list(np.add(cup["position"], [0, 0, 0.12])), DOWN)
            t.save_pose()
        action = t.save_action("two_cups")
    finally:
        t.world.close()
    assert [lm.name for lm in action.landmarks] == ["cylinder", "cylinder2"]
    assert [p.frame for p in action.poses] == ["cylinder", "cylinder2"]
