"""Re-record the sample procedure library in programs/library by demonstration.

A scripted demonstrator teaches the simulated PR2 through the teaching API
(roboflow.worlds.sim.teach, the same one the editor's teaching controls use):
it looks at the table and saves the head pose, saves the start location, and
demonstrates putting a block into the box, pose by pose. Nothing in the library
is typed by hand, and running this again gives the same files.

    .venv/bin/python scripts/make_library.py [--out programs/library]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pinocchio as pin

from roboflow.worlds.sim.kinematics import rot_to_quat
from roboflow.worlds.sim.manipulation import move_arm
from roboflow.worlds.sim.teach import Teacher, library_teacher

ROOT = Path(__file__).resolve().parent.parent
DOWN = rot_to_quat(pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)).tolist()  # tool x pointing down
RAISED = np.array([-0.6, -0.35, -1.4, -1.9, 0.0, -0.9, 0.0])  # right hand up, in front


def demonstrate_block_into_box(t: Teacher) -> None:
    """Pick the block nearest the right hand and drop it into the box."""
    seen = t.start_action("r")
    box = next(d for d in seen if d["role"] == "container")
    block = min((d for d in seen if d["role"] == "object"), key=lambda d: d["position"][1])
    b, c = np.array(block["position"]), np.array(box["position"])
    assert move_arm(t.sim, "r", RAISED), "the arm could not be raised"
    t.save_pose()  # far from every object: relative to the base
    for target, grip in ((b + [0, 0, 0.15], None), (b, "close"), (b + [0, 0, 0.2], None),
                         (c + [0, 0, 0.12], "open")):
        assert t.move_gripper_to(list(target), DOWN), f"cannot reach {target}"
        if grip:
            t.gripper(open_=grip == "open")
        t.save_pose()
    assert move_arm(t.sim, "r", RAISED)
    t.save_pose()
    t.save_action("block_into_box", "Pick up a block and drop it into the box.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--out", type=Path, default=ROOT / "programs" / "library")
    args = parser.parse_args()
    t = library_teacher("blocks", 1, args.out)
    try:
        t.world.look_at({"pan": 0.0, "tilt": 0.6})
        t.save_head_pose("table")
        t.save_location("start")
        demonstrate_block_into_box(t)
    finally:
        t.world.close()
    for kind, entries in (("actions", t.world.library.actions), ("locations",
                          t.world.library.locations), ("head_poses", t.world.library.head_poses)):
        for name in entries:
            print(args.out / kind / f"{name}.json")


if __name__ == "__main__":
    main()
