"""Post-conditions by perception: after acting, the robot looks again and answers
``failed`` when what the demonstration did did not happen, with the reason.

Each test really runs the action in PyBullet and disturbs the world as it ends
(what a person, a slip or a jam would do): the block taken back out of the box,
the pile knocked over, the drawer jammed or pushed back. The disturbance uses
the simulator's truth; the robot's judgement uses only its camera.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

from conftest import PROGRAMS
from roboflow.lang import OpSite, parse
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library
from roboflow.worlds.sim import goals, manipulation
from roboflow.worlds.sim.bodies import DRAWER_LINK
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.scene import load_scene, vary_scene
from roboflow.worlds.sim.world import SimWorld

LIBRARY = Library.load(PROGRAMS / "library")


def manipulate(world: SimWorld, action: str) -> Any:
    """The outcome (with its cause and detail) of Manipulate(action) in ``world``."""
    op = parse(f'main {{ a -> Op(Manipulate(action="{action}"), [s, f, f, f]) }}')
    node = op.graph("main").node("a")
    site = OpSite("main", "a", node.operation, REGISTRY["Manipulate"].outcomes,  # type: ignore[union-attr]
                  "main.a")
    return world.perform(site, None)[1]


@contextmanager
def after_acting(disturb: Callable[[SimWorld], None], world: SimWorld) -> Iterator[None]:
    """Run ``disturb`` when the arm has finished its motion, before the robot looks."""
    execute = manipulation.execute

    def disturbed(sim: Any, plan: Any, things: Any = (), look: Any = None) -> Any:
        failure = execute(sim, plan, things, look)
        disturb(world)
        sim.settle(0.5)
        return failure

    manipulation.execute = disturbed  # type: ignore[assignment]
    try:
        yield
    finally:
        manipulation.execute = execute  # type: ignore[assignment]


def move(world: SimWorld, name: str, x: float, y: float, z: float,
         quat: tuple[float, float, float, float] = (0, 0, 0, 1)) -> None:
    p.resetBasePositionAndOrientation(world.sim.bodies[name].id, [x, y, z], quat,
                                      physicsClientId=world.sim.client)


def in_box(world: SimWorld) -> list[str]:
    box = world.sim.bodies["box"]
    return [b.name for b in world.sim.bodies.values()
            if b.role == "object" and goals.inside(world.sim, b, box)]


def test_an_undisturbed_action_still_succeeds() -> None:
    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert manipulate(world, "block_into_box") == "success"
        assert len(in_box(world)) == 1


def test_a_block_taken_back_out_of_the_box_is_a_failed_effect() -> None:
    def take_out(world: SimWorld) -> None:
        for name in in_box(world):
            move(world, name, 0.55, 0.3, 0.75)

    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        with after_acting(take_out, world):
            outcome = manipulate(world, "block_into_box")
        assert in_box(world) == []
    assert outcome == "failed"
    assert outcome.cause == "effect"
    assert outcome.detail.startswith("block did not end inside a container"), outcome.detail


def test_a_block_in_a_far_corner_of_the_box_is_in_the_box() -> None:
    """Into a container means anywhere in it: the block moved, once let go, to the
    corner of the box furthest from where it landed (more than half the box's
    narrower side away, which bounded the check before) is still a success."""
    def to_corner(world: SimWorld) -> None:
        box = world.sim.bodies["box"]
        pos, quat = p.getBasePositionAndOrientation(box.id, physicsClientId=world.sim.client)
        rot = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        (name,) = in_box(world)
        here = world.sim.position(world.sim.bodies[name])
        corners = [np.array(pos) + rot @ np.array([i * (box.size[0] / 2 - 0.04),
                                                   j * (box.size[1] / 2 - 0.04), 0.0])
                   for i in (-1, 1) for j in (-1, 1)]
        corner = max(corners, key=lambda c: float(np.linalg.norm((c - here)[:2])))
        assert np.linalg.norm((corner - here)[:2]) > min(box.size[:2]) / 2
        move(world, name, corner[0], corner[1], 0.8)

    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        with after_acting(to_corner, world):
            outcome = manipulate(world, "block_into_box")
        assert len(in_box(world)) == 1
    assert outcome == "success", outcome.detail


def test_something_left_where_the_moved_thing_stood_is_a_failed_effect() -> None:
    """As when the top of a pile comes up and its lowest cup stays: the block is in
    the box, but another stands where it stood (moved there after the motion)."""
    with SimWorld("blocks", seed=1, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        start = {b.name: world.sim.position(b).copy() for b in world.sim.bodies.values()
                 if b.role == "object"}

        def leave_one(world: SimWorld) -> None:
            moved = max(start, key=lambda n: float(np.linalg.norm(
                world.sim.position(world.sim.bodies[n]) - start[n])))
            other = next(n for n in start if n != moved)
            move(world, other, *start[moved])

        with after_acting(leave_one, world):
            outcome = manipulate(world, "block_into_box")
        assert len(in_box(world)) == 1
    assert outcome == "failed" and outcome.cause == "effect"
    assert outcome.detail.startswith("block did not leave its place: block"), outcome.detail


def test_a_pile_knocked_over_is_a_failed_effect() -> None:
    def knock_over(world: SimWorld) -> None:
        cups = sorted((b for b in world.sim.bodies.values() if b.role == "object"),
                      key=lambda b: -world.sim.position(b)[2])
        x, y, _ = world.sim.position(cups[0])
        radius = cups[0].size[0] / 2
        move(world, cups[0].name, x - 0.12, y, 0.72 + radius, (0.7071, 0, 0, 0.7071))

    with SimWorld("stack_cups", seed=2, library=LIBRARY) as world:  # two cups
        world.look_at({"pose": "table"})
        with after_acting(knock_over, world):
            outcome = manipulate(world, "stack_cup")
    assert outcome == "failed" and outcome.cause == "effect"
    assert "relative to cylinder2" in outcome.detail, outcome.detail


def test_the_same_stack_undisturbed_succeeds() -> None:
    with SimWorld("stack_cups", seed=2, library=LIBRARY) as world:
        world.look_at({"pose": "table"})
        assert manipulate(world, "stack_cup") == "success"


@pytest.mark.parametrize("how", ["jammed", "pushed back"])
def test_a_drawer_that_did_not_move_is_a_failed_action(how: str) -> None:
    """Jammed as the hand pulls (it stays shut: the handle tears from the hand, or
    the robot sees it did not move), or pushed back in once the hand lets go."""
    with SimWorld("drawer", seed=0, library=LIBRARY) as world:
        cabinet = world.sim.bodies["cabinet"]
        client = world.sim.client

        def jam(*_: Any) -> None:  # a strong motor holds the drawer where it is
            p.setJointMotorControl2(cabinet.id, DRAWER_LINK, p.POSITION_CONTROL,
                                    targetPosition=world.sim.drawer_opening(cabinet),
                                    force=5000.0, physicsClientId=client)

        def push_back(_: SimWorld) -> None:
            p.resetJointState(cabinet.id, DRAWER_LINK, 0.0, physicsClientId=client)

        world.look_at({"pose": "cabinet"})
        grasp = world.sim.grasp
        if how == "jammed":
            def grasp_and_jam(side: str) -> Any:
                held = grasp(side)
                jam()
                return held
            world.sim.grasp = grasp_and_jam  # type: ignore[method-assign]
            outcome = manipulate(world, "open_drawer")
        else:
            with after_acting(push_back, world):
                outcome = manipulate(world, "open_drawer")
        assert world.sim.drawer_opening(cabinet) < 0.05
    assert outcome == "failed"
    assert outcome.cause in ("effect", "grasp") and outcome.detail, (outcome.cause,
                                                                     outcome.detail)
    if how == "pushed back":
        assert outcome.cause == "effect" and "handle" in outcome.detail, outcome.detail


@pytest.mark.parametrize(("where", "expected"), [("across the drawer", "success"),
                                                 ("onto the table", "failed")])
def test_what_was_put_into_an_open_drawer_may_lie_anywhere_in_it(where: str,
                                                                 expected: str) -> None:
    """A block let go over a drawer falls 17 cm to its bottom and lands where its
    bounce takes it (4 to 5 cm further in than the demonstration's, at 2 seeds of
    20 with the block spread over the reachable table). Moved 8 cm across the
    drawer's bottom once let go, it is still in the drawer, as the demonstration
    left it: success. Moved onto the table instead, it is not: failed."""
    drawer = vary_scene(load_scene("drawer"), {"drawers.0.opening": 0.19})

    def shift(world: SimWorld) -> None:
        x, y, z = world.sim.position(world.sim.bodies["block"])
        if where == "across the drawer":
            move(world, "block", x, y + 0.08, z + 0.003)
        else:
            move(world, "block", 0.5, 0.25, 0.75)

    with SimWorld(drawer, seed=0, library=LIBRARY) as world:
        world.look_at({"pose": "cabinet"})
        with after_acting(shift, world):
            outcome = manipulate(world, "block_into_drawer")
        inside = goals.in_drawer(world.sim, world.sim.bodies["block"],
                                 world.sim.bodies["cabinet"])
    assert inside == (where == "across the drawer")
    assert outcome == expected, outcome.detail
    if expected == "failed":
        assert outcome.cause == "effect"
        assert outcome.detail.startswith("block did not end where the demonstration left it")


def _holding_a_cup_at_its_table(world: SimWorld) -> None:
    world.navigate({"location": "table1"})
    world.look_at({"pose": "table"})
    assert manipulate(world, "pick_paper_cup") == "success"
    assert world.sim.held("r") is world.sim.bodies["cup"]


@pytest.mark.parametrize("knocked", [False, True], ids=["stands", "knocked_off"])
def test_a_cup_put_down_must_be_seen_where_the_robot_put_it(knocked: bool) -> None:
    """put_down lets go where no landmark is near: its effect is where the cup stands
    relative to the robot. Swept off the table as the arm folds, it is not there."""
    def sweep(world: SimWorld) -> None:
        if knocked:
            move(world, "cup", 1.3, 1.45, 0.77)  # to the table's far side, out of view

    with SimWorld("two_tables", seed=1, library=LIBRARY) as world:
        _holding_a_cup_at_its_table(world)
        world.look_at({"pose": "table"})
        with after_acting(sweep, world):
            outcome = manipulate(world, "put_down")
        assert world.sim.held("r") is None
    if not knocked:
        assert outcome == "success", outcome.detail
        return
    assert outcome == "failed"
    assert outcome.cause == "effect"
    assert outcome.detail.startswith("held did not end where the demonstration left it "
                                     "(relative to the robot)"), outcome.detail
