"""Re-create the sample procedure library in programs/library by demonstration.

A scripted demonstrator guides the simulated PR2 through each action in a
fixed scene and seed, saving key poses with the demonstration recorder
(roboflow.worlds.sim.demonstration): nothing in the library is typed by hand,
and running this again gives the same files.

    .venv/bin/python scripts/make_library.py [--out programs/library]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pinocchio as pin

from roboflow.procedures.library import HeadPose, Library, Location
from roboflow.worlds.sim.demonstration import Recorder
from roboflow.worlds.sim.manipulation import move_arm, untuck
from roboflow.worlds.sim.world import SimWorld

ROOT = Path(__file__).resolve().parent.parent
DOWN = pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)  # tool x axis pointing down
RAISED = np.array([-0.6, -0.35, -1.4, -1.9, 0.0, -0.9, 0.0])  # right hand up, in front


def world_pose(position: np.ndarray, rotation: np.ndarray = DOWN) -> pin.SE3:
    return pin.SE3(rotation, np.asarray(position, dtype=float))


def demonstrate_block_into_box(world: SimWorld) -> Recorder:
    """Pick the block nearest the right hand and drop it into the box."""
    world.look_at({"pan": 0.0, "tilt": 0.6})
    rec = Recorder(world.sim, "r")
    seen = rec.perceive()
    box = next(d for d in seen if d.role == "container")
    block = min((d for d in seen if d.role == "object"), key=lambda d: d.position[1])
    b, c = np.array(block.position), np.array(box.position)
    steps = [
        (None, RAISED, "open"),
        (world_pose(b + [0, 0, 0.15]), None, "open"),
        (world_pose(b + [0, 0, 0.0]), None, "closed"),
        (world_pose(b + [0, 0, 0.2]), None, "closed"),
        (world_pose(c + [0, 0, 0.24]), None, "open"),
        (None, RAISED, "open"),
    ]
    assert untuck(world.sim, "r"), "the arm could not be untucked"
    for target, joints, gripper in steps:
        if joints is not None:
            assert move_arm(world.sim, "r", joints), "the arm could not be raised"
        else:
            assert rec.move_to(target), f"the demonstrator could not reach {target.translation}"
        if gripper == "closed":
            world.sim.grasp("r")
        else:
            world.sim.release("r")
        rec.save_pose(gripper)
    return rec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--out", type=Path, default=ROOT / "programs" / "library")
    args = parser.parse_args()
    library = Library()
    with SimWorld("blocks", seed=1) as world:
        rec = demonstrate_block_into_box(world)
        action = rec.action("block_into_box", "Pick up a block and drop it into the box.")
        print(library.save(args.out, action))
    print(library.save(args.out, HeadPose(name="table", pan=0.0, tilt=0.6)))
    print(library.save(args.out, Location(name="start", x=0.0, y=0.0, yaw=0.0)))


if __name__ == "__main__":
    main()
