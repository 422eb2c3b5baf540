"""Paper cups that behave: hollow and tapered, so that they really nest, with no
constraint between them; a pile of them stands still; a knocked-over cup stops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import PROGRAMS
from roboflow.procedures.library import Library
from roboflow.worlds.sim import cups, manipulation
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.scene import load_scene, vary_scene
from roboflow.worlds.sim.world import SimWorld

PILE_DRIFT = 0.008  # m in 5 s: the nested walls jitter by 2-6 mm, and do not walk away


def _drop_onto(world: SimWorld, upper: int, lower: int, height: float) -> None:
    """Let ``upper`` fall from 1 cm above the rim of ``lower``."""
    sim = world.sim
    at = p.getBasePositionAndOrientation(lower, physicsClientId=sim.client)[0]
    p.resetBasePositionAndOrientation(upper, [at[0], at[1], at[2] + height + 0.01],
                                      [0, 0, 0, 1], physicsClientId=sim.client)
    sim.settle(1.5)


def test_three_hollow_cups_nest_with_no_constraint_between_them() -> None:
    with SimWorld("stack_cups", 1) as world:  # three cups, 6 cm wide, 9 cm tall
        sim = world.sim
        pile = [b for b in sim.bodies.values() if b.role == "object"]
        assert len(pile) == 3 and all(b.nests for b in pile)
        height = pile[0].size[2]
        _drop_onto(world, pile[1].id, pile[0].id, height)
        _drop_onto(world, pile[2].id, pile[1].id, height)
        assert p.getNumConstraints(physicsClientId=sim.client) == 0
        z = [sim.position(b)[2] for b in pile]
        steps = np.diff(z)
        # each sank into the one below: far less than a cup's height above it
        assert np.all(steps > 0.5 * cups.pitch(0.06, height)), steps
        assert np.all(steps < 0.6 * height), steps  # stood on the rim: a full height
        xy = np.array([sim.position(b)[:2] for b in pile])
        assert np.max(np.linalg.norm(xy - xy[0], axis=1)) < 0.005  # centred in each other
        # the pile stands: in 5 s no cup moves more than a few millimetres
        before = [sim.position(b) for b in pile]
        sim.settle(5.0)
        drift = [float(np.linalg.norm(sim.position(b) - a)) for b, a in
                 zip(pile, before, strict=True)]
        assert max(drift) < PILE_DRIFT, drift
        # and the camera sees one cup, as tall as the pile
        world.look_at({"pan": 0.0, "tilt": 0.6})
        seen = [d for d in world.camera.look() if math.dist(d.position[:2], xy[0]) < 0.05]
        assert len(seen) == 1 and seen[0].role == "object" and seen[0].shape == "cylinder"
        assert abs(seen[0].size[2] - (height + z[2] - z[0])) < 0.015, seen[0].size


def test_a_pile_of_five_cups_let_go_one_by_one_stands() -> None:
    """Five cups, each let go upright 1 cm inside the rim of the pile's top cup
    (where the robot lets a cup go), make a pile that stands by itself, for as
    long as a five-cup run takes. At the solver's 10 iterations it jittered in its
    walls and tipped over (0 of 6 seeds); a scene with cups that nest runs at
    ``PILE_ITERATIONS``. Without friction anchors on the cups it crept over in
    tens of seconds (a pile of four fell in 16 s)."""
    scene = vary_scene(load_scene("stack_cups"), {
        "objects.0.count": 5, "objects.0.min_spacing": 0.13,
        "objects.0.region": {"min": [0.46, -0.32], "max": [0.66, 0.30]}})
    with SimWorld(scene, 1) as world:
        sim = world.sim
        pile = [b for b in sim.bodies.values() if b.role == "object"]
        height = pile[0].size[2]
        bottom = sim.position(pile[0])
        for lower, upper in zip(pile, pile[1:], strict=False):
            top = sim.position(lower)[2] + height / 2
            p.resetBasePositionAndOrientation(
                upper.id, [bottom[0], bottom[1], top - 0.01 + height / 2], [0, 0, 0, 1],
                physicsClientId=sim.client)
            sim.settle(1.5)
        sim.settle(30.0)
        z = np.array([sim.position(b)[2] for b in pile])
        assert np.all(np.diff(z) > 0.5 * cups.pitch(0.06, height)), np.diff(z)
        assert np.all(np.diff(z) < 0.6 * height), np.diff(z)  # nested, not on a rim
        xy = np.array([sim.position(b)[:2] for b in pile])
        assert np.max(np.linalg.norm(xy - bottom[:2], axis=1)) < 0.01  # upright, in place
        tilt = [math.degrees(math.acos(min(1.0, p.getMatrixFromQuaternion(
            p.getBasePositionAndOrientation(b.id, physicsClientId=sim.client)[1])[8])))
            for b in pile]
        assert max(tilt) < 5.0, tilt


@pytest.mark.parametrize("scene", ["stack_cups", "trash_cleanup"])  # hollow; solid
def test_a_knocked_over_cup_rolls_a_little_and_stops(scene: str) -> None:
    """Rolling and wobbling as one let go in the hand hit the floor (seed 13 of
    trash_cleanup, traced): with no rolling resistance of the floor a solid cup
    rolled on 4 m in 8 s, and once off the edge of the floor."""
    with SimWorld(scene, 1) as world:
        sim = world.sim
        cup = next(b for b in sim.bodies.values() if b.role == "object")
        assert cup.kind.endswith("cup")
        start = [-1.0, -1.0, cup.size[0] / 2 + 0.001]  # on the floor, behind the robot
        p.resetBasePositionAndOrientation(cup.id, start, p.getQuaternionFromEuler(
            (-1.56, -0.17, -2.16)), physicsClientId=sim.client)
        p.resetBaseVelocity(cup.id, [0.5, 0.61, 0.0], [-21.3, 10.9, -0.3],
                            physicsClientId=sim.client)
        sim.settle(6.0)  # knocked at 0.8 m/s
        assert math.dist(sim.position(cup)[:2], start[:2]) < 0.8
        assert np.linalg.norm(p.getBaseVelocity(cup.id, physicsClientId=sim.client)[0]) < 0.01


def test_the_table_pose_sees_every_cup_of_the_stacking_scene_whole() -> None:
    """The library's head pose for a table keeps a cup at the front of the stacking
    region inside the image: cut off by the image's lower edge, it was seen up to
    2.5 cm narrower and its middle 1.6 cm off (seeds 12 and 29, tilt 0.6)."""
    library = Library.load(PROGRAMS / "library")
    shown = vary_scene(load_scene("stack_cups"),  # the robot where the pose was shown
                       {"robot.spread": {"xy": [0.0, 0.0], "yaw": 0.0}})
    for seed in (12, 29):
        with SimWorld(shown, seed, library) as world:
            world.look_at({"pose": "table"})
            seen = world.camera.look()
            for cup in (b for b in world.sim.bodies.values() if b.role == "object"):
                at = world.sim.position(cup)  # detections are in the world frame
                d = min(seen, key=lambda d: math.dist(d.position[:2], at[:2]))
                assert math.dist(d.position[:2], at[:2]) < 0.009, (seed, cup.name, d)
                assert min(d.size[:2]) > cup.size[0] - 0.012, (seed, cup.name, d.size)
            assert all(c.bbox[3] < world.camera.last.clusters[0].mask.shape[0]
                       for c in world.camera.last.clusters), "a cluster meets the lower edge"


LEAN = math.radians(10.0)


def test_a_cup_goes_on_a_leaning_pile_where_its_top_is_seen() -> None:
    """A pile's top is where the camera sees its rim, not over the middle of what
    it sees of the pile: the rim of a pile of two leaning 10 degrees is seen 1.4
    mm from where it is, the middle of the pile 2.8 mm (3.9 before the cups had
    friction anchors, which nest them a little differently). (The pile is held where it
    leans: made static. Leaning 12 degrees, a pile of three was seen as two
    things, its near wall and its far rim, and the nearer was taken for it.)"""
    library = Library.load(PROGRAMS / "library")
    scene = vary_scene(load_scene("stack_cups"), {
        "objects.0.count": 3, "robot.spread": {"xy": [0.0, 0.0], "yaw": 0.0}})
    with SimWorld(scene, 1, library) as world:
        sim = world.sim
        *pile, single = [b for b in sim.bodies.values() if b.role == "object"]
        height = pile[0].size[2]
        # the pile in the middle of the table, the single cup 20 cm to its left
        for b, y in ((pile[0], -0.05), (single, 0.15)):
            p.resetBasePositionAndOrientation(b.id, [0.6, y, sim.position(b)[2]], [0, 0, 0, 1],
                                              physicsClientId=sim.client)
        for lower, upper in zip(pile, pile[1:], strict=False):
            _drop_onto(world, upper.id, lower.id, height)
        foot = sim.position(pile[0]) - [0.0, 0.0, height / 2]
        lean = p.getQuaternionFromEuler((LEAN, 0.0, 0.0))  # its top towards the right
        turn = np.array(p.getMatrixFromQuaternion(lean)).reshape(3, 3)
        for b in pile:
            at, orientation = p.getBasePositionAndOrientation(b.id, physicsClientId=sim.client)
            p.resetBasePositionAndOrientation(
                b.id, foot + turn @ (np.array(at) - foot),
                p.multiplyTransforms((0, 0, 0), lean, (0, 0, 0), orientation)[1],
                physicsClientId=sim.client)
            p.changeDynamics(b.id, -1, mass=0.0, physicsClientId=sim.client)
        top = pile[-1]
        rim = sim.position(top) + turn @ [0.0, 0.0, height / 2]
        world.look_at({"pose": "table"})
        seen = min(world.camera.look(), key=lambda d: math.dist(d.position[:2], foot[:2]))
        off_top, off_middle = (math.dist(at[:2], rim[:2]) for at in (seen.top, seen.position))
        assert off_top < 0.0025 and off_top < off_middle, (off_top, off_middle)
        outcome = world.manipulate({"action": "stack_cup"})
        assert outcome == "success", outcome.detail
        # it went into the top cup, along the pile's axis
        inside = sim.position(single) - sim.position(top)
        assert 0.0 < inside[2] < 0.6 * height, inside
        assert np.linalg.norm(inside[:2] - turn[:2, 2] / turn[2, 2] * inside[2]) < 0.006, inside


MOVED = (0.006, -0.006)  # m: the pile moved after the robot looked (8.5 mm; 6 mm of room)


@pytest.mark.parametrize("looks", [True, False])
def test_a_cup_is_let_go_where_a_look_over_the_pile_sees_it(looks: bool,
                                                            monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    """Holding the cup over the pile, the robot looks once more and lets go where
    the held cup and the pile's rim are seen in one view (:mod:`.placing`): the
    pile moved 8.5 mm after the look the plan was made on, more than the cup's
    room to go in, and the cup still nests. Without that look it meets the rim."""
    library = Library.load(PROGRAMS / "library")
    scene = vary_scene(load_scene("stack_cups"), {"objects.0.count": 2})
    with SimWorld(scene, 1, library) as world:
        sim = world.sim
        run = manipulation.execute

        def moved_then_run(sim_: object, plan: manipulation.Plan, things: object = (),
                           look: object = None) -> object:
            pile = plan.steps[5].on  # pose 6 lets the cup go on the pile
            assert pile is not None
            body = min((b for b in sim.bodies.values() if b.role == "object"),
                       key=lambda b: math.dist(sim.position(b)[:2], pile.position[:2]))
            at, turn = p.getBasePositionAndOrientation(body.id, physicsClientId=sim.client)
            p.resetBasePositionAndOrientation(body.id, [at[0] + MOVED[0], at[1] + MOVED[1],
                                                        at[2]], turn, physicsClientId=sim.client)
            return run(sim, plan, things, look if looks else None)  # type: ignore[arg-type]

        monkeypatch.setattr(manipulation, "execute", moved_then_run)
        world.look_at({"pose": "table"})
        outcome = world.manipulate({"action": "stack_cup"})
        lower, upper = sorted((b for b in sim.bodies.values() if b.role == "object"),
                              key=lambda b: sim.position(b)[2])
        rise = sim.position(upper) - sim.position(lower)
        nested = 0.0 < rise[2] < 0.6 * lower.size[2] and np.linalg.norm(rise[:2]) < 0.004
        if looks:
            assert outcome == "success", outcome.detail
            assert nested, rise
        else:
            assert not nested, rise
