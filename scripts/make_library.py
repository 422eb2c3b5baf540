"""Re-record the sample procedure library in programs/library by demonstration.

A scripted demonstrator teaches the simulated PR2 through the teaching API
(roboflow.worlds.sim.teach, the same one the editor's teaching controls use):
it looks at the table and saves the head pose, saves the start location, and
demonstrates putting a block into the box, pose by pose; then, in the scenes of
the other sample programs, picking up a mug and a paper cup, throwing into the
trash can, putting a cup down on a table, grasping a cup from the side and from
the top, grasping a bottle with the right arm and pushing it with the left,
stacking cups and putting the pile into a box, and opening and closing a drawer
and putting a block into it and taking it out. Nothing in the library is typed
by hand, and running this again gives the same files.

    .venv/bin/python scripts/make_library.py [--out programs/library]
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from roboflow.worlds.sim.bodies import HANDLE_LINK
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.kinematics import rot_to_quat
from roboflow.worlds.sim.manipulation import move_arm, tuck
from roboflow.worlds.sim.scene import load_scene, vary_scene
from roboflow.worlds.sim.teach import Teacher, library_teacher

ROOT = Path(__file__).resolve().parent.parent
DOWN = rot_to_quat(pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)).tolist()  # tool x pointing down
LAB_SEED = 11  # the seed of the lab scene that puts the mug on bench1
TRASH_SEED = 0  # a seed of the trash scene with a cup on table1
TWO_TABLES_SEED = 1  # a seed of the two-table scene with the cup on table1
# fingers down and opening along the robot's x: a flat side of the hand pushes
DOWN_ACROSS = rot_to_quat(pin.utils.rpyToMatrix(0.0, 0.0, np.pi / 2)
                          @ pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)).tolist()
# tool x pointing forward and a little down: a hand level with an object's middle
# has its forearm in the table, so a side grasp takes it higher, the wrist raised
SIDE = rot_to_quat(pin.utils.rpyToMatrix(0.0, 0.2, 0.0)).tolist()
SIDE_UP = 0.02  # m above the middle of what is taken from the side
# tool x pointing forward, the fingers closing up and down: around a horizontal bar
UPRIGHT = rot_to_quat(pin.utils.rpyToMatrix(np.pi / 2, 0.0, 0.0)).tolist()
DRAWER_PULL = 0.2  # m the drawer is opened by
PUSH_ON = 0.008  # m the hand pushing a drawer closed goes on past where it stops
TABLE_TILT = 0.7
"""rad the head tilts down to look at a table: the image's lower edge then meets the
table 42 cm in front of the robot. At 0.6 it met it at 53 cm and cut off the near
side of a cup standing 50 cm in front: perception saw the cup up to 2.5 cm
narrower and its middle up to 1.6 cm away, and a cup put on it missed."""
RAISED = np.array([-0.6, -0.35, -1.4, -1.9, 0.0, -0.9, 0.0])  # right hand up, in front


TOP_DEPTH = 0.015
"""m below its top where the tool point takes a thing from above. The pads reach
from 1.2 cm above the tool point to 3 cm below it, so they take the top 4.5 cm of
it; deeper, the inner links of the fingers, which slope in towards the pads, meet
a cup's rim first and tip the cup over."""
DROP_CLEAR = -0.01
"""m from the rim of the cup below to the bottom of a cup let go into it: 1 cm
inside, where the gap between them is 6 mm all round. Let go 2.5 cm inside (4.6
mm of gap) a cup a few millimetres off pushed on the lower cup's wall and stuck
there, wedged; let go 1 cm above the rim, a tilted cup landed on it and tipped
the pile over. Three cups, seeds 10 to 29, the head tilted 0.6: 13, 8 and 18 of
20 piles for 2.5 cm inside, 1 cm above and 1 cm inside."""
CARRY = 0.2
"""m over the middle of the cup it took where the hand carries it from: the held
cup hangs 8 cm over the table. From there to over the pile the planner takes it
around the cups and piles the robot saw, so the hand goes no higher than it
must. With the hand 20 cm over the pile between taking and letting go, as
first shown, a pile of four at the table's far left (x 0.63, y 0.21) was out of
the right arm's reach, or put its upper arm against the torso: 5 of 20 five-cup
runs."""
INTO_BOX = 0.08
"""m over the middle of the box where the hand lets a pile go, 3 cm over its rim:
the pile's foot 6 cm over the box's floor. Let go 7 cm higher, a pile fell 13 cm
and spilled (a pile of three ended 14 cm from where the demonstration's did)."""
PILE_SHOWN = 3  # cups in the pile the stacking action is shown on
ANY = "*"  # what a demonstration grasps: anything (perception names no bodies)
Step = tuple[object, str | None]  # where the gripper goes (None: stays), then close/open


@contextmanager
def teaching(scene: str, seed: int, out: Path, vary: dict[str, Any] | None = None
             ) -> Iterator[Teacher]:
    """A teacher on a fresh world of ``scene`` (changed by ``vary``, as a scenario's
    ``vary`` does), saving into ``out``."""
    t = library_teacher(vary_scene(load_scene(scene), vary or {}), seed, out)
    try:
        yield t
    finally:
        t.world.close()


def raised(side: str) -> np.ndarray:
    return RAISED if side == "r" else RAISED * [-1, 1, -1, 1, -1, 1, -1]  # mirrored


def demonstrate(t: Teacher, side: str, orientation: list[float], steps: list[Step],
                grasps: str | None = None, end_raised: bool = True) -> None:
    """Guide the arm as a demonstrator does, saving a pose at each step: from the
    raised hand, through ``steps``, and back to the raised hand. Closing must
    grasp ``grasps`` (when given: the body's name, or ANY for something)."""
    assert move_arm(t.sim, side, raised(side)), "the arm could not be raised"
    t.save_pose()  # far from every object: relative to the base
    for target, grip in steps:
        if target is not None:
            assert t.move_gripper_to(list(target), orientation), f"cannot reach {target}"
        if grip == "close":
            held = t.gripper(open=False)
            assert grasps is None or held == grasps or (grasps == ANY and held), \
                f"{grasps} was not grasped"
        elif grip == "open":
            t.gripper(open=True)
        t.save_pose()
    if end_raised:
        assert move_arm(t.sim, side, raised(side))
        t.save_pose()


def in_steps(start: Sequence[float], end: Sequence[float], n: int = 4) -> list[np.ndarray]:
    """``n`` points along the line from ``start`` to ``end`` (not ``start``, ``end``
    last): a joint-space motion between far poses is no straight line, so a hand
    that must keep to one (a sweep, a drawer's pull, a carried pile) goes in steps."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    return [a + (b - a) * k / n for k in range(1, n + 1)]


def nearest(seen: list[dict[str, Any]], to: Sequence[float]) -> dict[str, Any]:
    """The detected object nearest ``to`` (x, y)."""
    return min((d for d in seen if d["role"] == "object"),
               key=lambda d: float(np.hypot(*np.subtract(d["position"][:2], to[:2]))))


def from_above(obj: dict[str, Any]) -> np.ndarray:
    """Where the tool point goes to take ``obj`` (a detection) from above."""
    x, y, z = obj["position"]
    return np.array([x, y, z + obj["size"][2] / 2 - TOP_DEPTH])


def demonstrate_block_into_box(t: Teacher) -> None:
    """Pick the block nearest the right hand and drop it into the box."""
    seen = t.start_action("r")
    box = next(d for d in seen if d["role"] == "container")
    block = min((d for d in seen if d["role"] == "object"), key=lambda d: d["position"][1])
    b, c = np.array(block["position"]), np.array(box["position"])
    demonstrate(t, "r", DOWN, [(b + [0, 0, 0.15], None), (from_above(block), "close"),
                               (b + [0, 0, 0.2], None), (c + [0, 0, 0.12], "open")])
    t.save_action("block_into_box", "Pick up a block and drop it into the box.")


def demonstrate_pick(t: Teacher, name: str, description: str) -> None:
    """Pick up the object nearest in front of the robot, lift it and keep it."""
    obj = nearest(t.start_action("r"), t.sim.robot.base_pose())
    o = np.array(obj["position"])
    demonstrate(t, "r", DOWN, [(o + [0, 0, 0.15], None), (from_above(obj), "close"),
                               (o + [0, 0, 0.2], None)], grasps=ANY)
    t.save_action(name, description, keep_holding=True)


def demonstrate_side_grasp(t: Teacher, side: str, name: str, description: str) -> None:
    """Grasp the object in front from the side, the hand level and coming from the
    robot, lift it and keep it."""
    seen = t.start_action(side)
    obj = min((d for d in seen if d["role"] == "object"), key=lambda d: d["position"][0])
    o = np.array(obj["position"])
    demonstrate(t, side, SIDE, [(o + [-0.12, 0, SIDE_UP + 0.02], None),
                                (o + [-0.01, 0, SIDE_UP], "close"),
                                (o + [-0.01, 0, 0.15], None)],
                grasps=ANY, end_raised=False)
    t.save_action(name, description, keep_holding=True)


def demonstrate_push(t: Teacher, side: str, name: str, description: str, shift: float
                     ) -> None:
    """Push the object in front sideways by ``shift`` metres (negative: to the
    robot's right) with the flat of the hand, fingers down and low, then take the
    hand back."""
    seen = t.start_action(side)
    obj = min((d for d in seen if d["role"] == "object"), key=lambda d: d["position"][0])
    o = np.array(obj["position"])
    low = o[2] - obj["size"][2] / 2 + 0.03  # the finger tips just above the table
    away = -np.sign(shift) * 0.1  # the open hand comes down clear of the object
    end = shift + away / 3
    start = [o[0] + 0.01, o[1] + away, low]
    sweep = [start, *in_steps(start, [o[0] + 0.01, o[1] + end, low])]
    demonstrate(t, side, DOWN_ACROSS, [(target, None) for target in (
        o + [0, away, 0.15], *sweep, [o[0], o[1] + end, low + 0.2])])
    t.save_action(name, description)


def stack_steps(first: dict[str, Any], onto: dict[str, Any]) -> list[Step]:
    """The hand's way to put the cup ``first`` on ``onto`` (a cup or a pile), both
    detections: down onto the cup, up to CARRY, to just over the pile (the
    planner takes what is carried around the other cups and piles), down into
    it, and straight up out of it after letting go."""
    a, b = np.array(first["position"]), np.array(onto["position"])
    b_top = b + [0, 0, onto["size"][2] / 2]
    half = first["size"][2] / 2
    # let go of it just inside the rim of the one below (DROP_CLEAR): it sinks in,
    # and the taper guides it to the middle
    drop = 2 * half - TOP_DEPTH + DROP_CLEAR
    return [(a + [0, 0, 0.1], None), (from_above(first), "close"), (a + [0, 0, CARRY], None),
            (b_top + [0, 0, drop + 0.05], None), (b_top + [0, 0, drop], "open"),
            (b_top + [0, 0, drop + 0.05], None)]


def demonstrate_stack(t: Teacher, name: str, description: str) -> None:
    """Put the cup furthest to the right on top of a pile of PILE_SHOWN cups.

    The demonstrator first makes the pile, guiding the arm cup by cup from the
    left without saving those demonstrations, so that the saved action's second
    landmark is a pile: a replay then puts each cup on the pile rather than
    starting another one beside it (taught on a single cup, five cups ended as
    two piles, which a grasp of the top cup cannot join)."""
    def cups() -> list[dict[str, Any]]:
        return sorted((d for d in t.start_action("r") if d["role"] == "object"),
                      key=lambda d: d["position"][1])  # right to left

    for _ in range(PILE_SHOWN - 1):
        seen = cups()
        demonstrate(t, "r", DOWN, stack_steps(seen[-2], seen[-1]), grasps=ANY)
        assert tuck(t.sim, "r", t.world.known()) is None, "the arm could not be folded"
    seen = cups()
    demonstrate(t, "r", DOWN, stack_steps(seen[0], seen[-1]), grasps=ANY)
    t.save_action(name, description)


def demonstrate_drop_into(t: Teacher, name: str, description: str, lift: float) -> None:
    """Holding something, drop it into the container in front of the robot."""
    box = next(d for d in t.start_action("r") if d["role"] == "container")
    demonstrate(t, "r", DOWN, [(np.array(box["position"]) + [0, 0, lift], None),
                               (None, "open")])
    t.save_action(name, description)


PUT_DOWN_AT = (0.6, -0.1)  # m, base frame: where a cup is put down, in front of the right hand
LET_GO = 0.01  # m over the table where the hand lets go of what it puts down


def demonstrate_put_down(t: Teacher, name: str, description: str) -> None:
    """Take the cup in front of the robot (not saved: the demonstration starts with
    it held, as a replay does after the pick), fold the arm, then put the cup down
    at PUT_DOWN_AT, on the table, and let go of it there."""
    obj = nearest(t.start_action("r"), t.sim.robot.base_pose())
    o = np.array(obj["position"])
    demonstrate(t, "r", DOWN, [(o + [0, 0, 0.15], None), (from_above(obj), "close"),
                               (o + [0, 0, 0.2], None)], grasps=ANY)
    assert tuck(t.sim, "r", t.world.known()) is None, "the arm could not be folded"
    t.start_action("r")
    x, y, yaw = t.sim.robot.base_pose()
    ax, ay = PUT_DOWN_AT
    spot = np.array([x + ax * np.cos(yaw) - ay * np.sin(yaw),
                     y + ax * np.sin(yaw) + ay * np.cos(yaw), from_above(obj)[2] + LET_GO])
    demonstrate(t, "r", DOWN, [(spot + [0, 0, 0.15], None), (spot, "open"),
                               (spot + [0, 0, 0.15], None)])
    t.save_action(name, description)


def handle_bar(t: Teacher) -> np.ndarray:
    """Where the demonstrator puts the fingers: on the bar of the drawer's handle."""
    cabinet = t.sim.bodies["cabinet"]
    return np.array(p.getLinkState(cabinet.id, HANDLE_LINK, physicsClientId=t.sim.client)[0])


def demonstrate_drawer(t: Teacher, name: str, description: str, pull: float) -> None:
    """Take the handle, move it ``pull`` metres towards the robot (negative: push
    the drawer in) in short steps, let go and take the hand back."""
    t.start_action("r")
    bar = handle_bar(t)
    end = bar + [-pull, 0, 0]
    moves = [(target, None) for target in in_steps(bar, end)]
    # the hand comes straight at the handle, the bar between the fingers (from
    # close by when the drawer stands open: further back, the forearm would meet
    # the tucked left hand), and backs out and up once it let go
    approach = 0.12 if pull > 0 else 0.05
    demonstrate(t, "r", UPRIGHT, [(bar + [-approach, 0, 0], None), (bar, "close"), *moves,
                                  (None, "open"), (end + [-0.08, 0, 0.12], None)],
                grasps="cabinet")
    t.save_action(name, description)


def demonstrate_block_into_drawer(t: Teacher) -> None:
    """Pick up the block on the table and put it down in the open drawer."""
    seen = t.start_action("r")
    # the block on the table: the highest object (the open drawer's walls may be
    # seen as objects too)
    top = max((d for d in seen if d["role"] == "object"), key=lambda d: d["position"][2])
    block = np.array(top["position"])
    into = handle_bar(t) + [0.13, 0, 0.0]  # inside the drawer, behind its front
    demonstrate(t, "r", DOWN, [(block + [0, 0, 0.15], None), (from_above(top), "close"),
                               (block + [0, 0, 0.2], None), (into + [0, 0, 0.16], None),
                               (into + [0, 0, 0.01], "open"), (into + [0, 0, 0.16], None)],
                grasps="block")
    t.save_action("block_into_drawer", "Put the block from the table into the open drawer.")


def demonstrate_block_out_of_drawer(t: Teacher) -> None:
    """Pick up the block in the open drawer and drop it into the box on the table."""
    seen = t.start_action("r")
    # the block in the drawer: the object nearest the handle
    block = np.array(nearest(seen, handle_bar(t))["position"])
    box = np.array(next(d for d in seen if d["role"] == "container")["position"])
    # taken by its upper half: the palm stays over the drawer's walls
    demonstrate(t, "r", DOWN, [(block + [0, 0, 0.15], None), (block + [0, 0, 0.015], "close"),
                               (block + [0, 0, 0.18], None), (box + [0, 0, 0.15], "open")],
                grasps="block")
    t.save_action("block_out_of_drawer", "Take the block out of the open drawer and drop "
                  "it into the box.")


def record_drawer(out: Path) -> None:
    """The drawer: the head pose that sees the cabinet and the table, opening and
    closing the drawer by its handle, and putting a block into it and taking it
    out. Each action is shown with only its own objects near the hand, so closing
    is shown on an empty drawer."""
    with teaching("drawer", 0, out) as t:
        t.world.look_at({"pan": 0.1, "tilt": 0.85})
        t.save_head_pose("cabinet")
        demonstrate_drawer(t, "open_drawer", "Pull the drawer open by its handle.",
                           DRAWER_PULL)
        t.world.look_at({"pose": "cabinet"})
        demonstrate_block_into_drawer(t)
    with teaching("drawer", 0, out) as t:
        t.world.look_at({"pose": "cabinet"})
        assert t.replay("open_drawer") == "success", "the drawer did not open"
        t.world.look_at({"pose": "cabinet"})
        opening = t.sim.drawer_opening(t.sim.bodies["cabinet"])
        # all the way in, and a little on, as a hand pushes a drawer until it stops
        demonstrate_drawer(t, "close_drawer", "Push the drawer closed by its handle.",
                           -opening - PUSH_ON)
    with teaching("drawer_full", 0, out) as t:
        t.world.look_at({"pose": "cabinet"})
        assert t.replay("open_drawer") == "success", "the drawer did not open"
        t.world.look_at({"pose": "cabinet"})
        demonstrate_block_out_of_drawer(t)


def demonstrate_pile_into_box(t: Teacher) -> None:
    """Take the pile of cups by its lowest cup from the side, carry it over the box
    in short steps, the hand level, and let it down into the box."""
    seen = t.start_action("r")
    box = np.array(next(d for d in seen if d["role"] == "container")["position"])
    pile = np.array(next(d for d in seen if d["role"] == "object")["position"])
    # the demonstrator takes the lowest cup of the pile
    lowest = min((b for b in t.sim.bodies.values() if b.role == "object"
                  and float(np.hypot(*(t.sim.position(b) - pile)[:2])) < 0.05),
                 key=lambda b: float(t.sim.position(b)[2]))
    o = t.sim.position(lowest) + [0, 0, SIDE_UP]
    lift = o + [-0.01, 0, 0.15]
    over = box + [0, 0, 0.25]
    carry = [(target, None) for target in in_steps(lift, over)]
    # in short steps, the fingers straight at the lowest cup
    demonstrate(t, "r", SIDE, [(o + [-0.14, 0, 0], None), (o + [-0.075, 0, 0], None),
                                (o + [-0.01, 0, 0], "close"), (lift, None), *carry,
                                (box + [0, 0, INTO_BOX], "open"), (over, None)],
                grasps=ANY)
    t.save_action("pile_into_box", "Take a pile of cups by its lowest cup and put it "
                  "into the box.")


def record_blocks(out: Path) -> None:
    """The blocks scene: the head pose looking at the table, the start location,
    and putting a block into the box."""
    with teaching("blocks", 1, out) as t:
        t.world.look_at({"pan": 0.0, "tilt": TABLE_TILT})
        t.save_head_pose("table")
        t.save_location("start")
        demonstrate_block_into_box(t)


def record_lab(out: Path) -> None:
    """In the lab, with the mug on the first bench: pick up a mug."""
    with teaching("lab", LAB_SEED, out) as t:
        assert t.go_to(0.6, 2.0, 0.0), "cannot drive to bench1"
        t.world.look_at({"pose": "table"})
        demonstrate_pick(t, "pick_mug", "Pick up a mug and hold it.")


def record_trash(out: Path) -> None:
    """At a table of the trash scene: pick up a paper cup; at the trash can: throw
    what the hand holds away; the head pose that looks down at the trash can."""
    with teaching("trash_cleanup", TRASH_SEED, out) as t:
        assert t.go_to(0.6, 2.0, 0.0), "cannot drive to table1"
        t.world.look_at({"pose": "table"})
        demonstrate_pick(t, "pick_paper_cup", "Pick up a paper cup and hold it.")
        trash = t.world.library.locations["trash"]
        assert t.go_to(trash.x, trash.y, trash.yaw), "cannot drive to the trash can"
        t.world.look_at({"pan": 0.0, "tilt": 0.75})
        t.save_head_pose("trash")
        demonstrate_drop_into(t, "throw_into_trash", "Drop what the hand holds into the "
                              "trash can.", lift=0.35)


def record_two_tables(out: Path) -> None:
    """At the table with the cup: put what the hand holds down on the table."""
    with teaching("two_tables", TWO_TABLES_SEED, out) as t:
        assert t.go_to(0.6, 1.0, 0.0), "cannot drive to table1"
        t.world.look_at({"pose": "table"})
        demonstrate_put_down(t, "put_down", "Put what the hand holds down on the table "
                                            "in front of the robot.")


def record_cup_grasp(out: Path) -> None:
    """A cup on a table: grasp it from the side, and from the top."""
    with teaching("cup_grasp", 0, out) as t:
        t.world.look_at({"pose": "table"})
        demonstrate_side_grasp(t, "r", "side_grasp_cup", "Grasp a cup from the side and lift it.")
    with teaching("cup_grasp", 0, out) as t:
        t.world.look_at({"pose": "table"})
        demonstrate_pick(t, "top_grasp_cup", "Grasp a cup from the top and lift it.")


def record_bottle(out: Path) -> None:
    """A bottle on the table: grasp it with the right arm (where that arm reaches
    it), and push it to the right with the left arm (where it does not)."""
    with teaching("bottle", 10, out) as t:
        t.world.look_at({"target": [0.6, 0.3, 0.75]})
        t.save_head_pose("table_left")
        demonstrate_side_grasp(t, "r", "right_grasp_bottle",
                               "Grasp a bottle from the side with the right arm.")
    with teaching("bottle", 5, out) as t:
        t.world.look_at({"pose": "table_left"})
        demonstrate_push(t, "l", "push_bottle_right",
                         "Push a bottle to the right with the left hand.", shift=-0.2)


def record_stack(out: Path) -> None:
    """Cups on a table: put one on top of a pile of three; then, with two cups
    stacked, put the pile into the box."""
    with teaching("stack_cups", 1, out, {"objects.0.count": PILE_SHOWN + 1}) as t:
        t.world.look_at({"pose": "table"})
        demonstrate_stack(t, "stack_cup", "Put a cup on top of another cup or a pile.")
    with teaching("stack_cups_box", 1, out) as t:
        t.world.look_at({"pose": "table"})
        assert t.replay("stack_cup") == "success", "the cups were not stacked"
        t.world.look_at({"pose": "table"})
        demonstrate_pile_into_box(t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--out", type=Path, default=ROOT / "programs" / "library")
    args = parser.parse_args()
    record_blocks(args.out)
    record_lab(args.out)
    record_trash(args.out)
    record_two_tables(args.out)
    record_cup_grasp(args.out)
    record_bottle(args.out)
    record_stack(args.out)
    record_drawer(args.out)
    for path in sorted(args.out.glob("*/*.json")):
        print(path)


if __name__ == "__main__":
    main()
