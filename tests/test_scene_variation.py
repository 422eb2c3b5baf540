"""What a scene varies with the seed: spreads of the robot's start, containers,
obstacles and spots, and the ends of walls (a door's width), drawn apart from
the objects' own draws; ``roboflow scenes --describe`` says what varies."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from roboflow.worlds.sim.goals import inside
from roboflow.worlds.sim.scene import (
    Scene,
    concrete,
    describe,
    list_scenes,
    load_scene,
    resolve,
    vary_scene,
)
from roboflow.worlds.sim.simulation import Simulation

CELL = 0.02  # m: two layouts differ when something stands in another 2 cm cell
SPREAD = {"robot.spread": {"xy": [0.03, 0.03], "yaw": 0.05},
          "containers.0.spread": {"xy": [0.03, 0.04]}}


def _layout(scene: Scene, seed: int) -> tuple[tuple[object, ...], ...]:
    """Where everything but the robot is for ``seed``, to the cell."""
    s = concrete(scene, seed)

    def q(v: float) -> int:
        return round(v / CELL)

    return (
        *((k.name, q(k.at[0]), q(k.at[1])) for k in s.containers),
        *((o.name, q(o.at[0]), q(o.at[1])) for o in s.obstacles),
        *((q(w.start[0]), q(w.start[1]), q(w.end[0]), q(w.end[1])) for w in s.walls),
        *sorted((o.name, q(o.position[0]), q(o.position[1])) for o in resolve(s, seed)),
    )


def _start_and_layout(scene: Scene, seed: int) -> tuple[object, ...]:
    """The robot's start (to the cell and the degree) and where everything else is."""
    x, y, yaw = concrete(scene, seed).robot.pose
    return (round(x / CELL), round(y / CELL), round(math.degrees(yaw)), _layout(scene, seed))


def still(scene: Scene) -> Scene:
    """``scene`` with every spread taken off: the robot's start, the walls' ends,
    the obstacles and the containers where the file puts them."""
    return vary_scene(scene, {
        "robot.spread": {"xy": [0.0, 0.0], "yaw": 0.0},
        **{f"walls.{i}.ends": [0.0, 0.0] for i in range(len(scene.walls))},
        **{f"obstacles.{i}.spread": {"xy": [0.0, 0.0], "yaw": 0.0}
           for i in range(len(scene.obstacles))},
        **{f"containers.{i}.spread": {"xy": [0.0, 0.0]} for i in range(len(scene.containers))}})


@pytest.mark.parametrize("name", list_scenes())
def test_twenty_seeds_give_at_least_fifteen_layouts(name: str) -> None:
    """A sweep over seeds tests a program only as far as the seeds differ: 20 seeds
    must place the robot's start and the scene's things in 15 ways at least (2 cm
    cells, whole degrees)."""
    scene = load_scene(name)
    assert len({_start_and_layout(scene, seed) for seed in range(20)}) >= 15


def test_spreads_and_wall_ends_give_layouts_that_objects_alone_do_not() -> None:
    """The corridor has nothing random but its spreads: without them, 1 layout in
    20 seeds; with its doors' ends and its crates spread, 20 in 20."""
    corridor = load_scene("corridor_two_crates")
    assert len({_layout(still(corridor), seed) for seed in range(20)}) == 1
    assert len({_layout(corridor, seed) for seed in range(20)}) == 20


@pytest.mark.parametrize("name", list_scenes())
def test_what_varies_stays_within_its_spread_and_leaves_the_objects_alone(name: str) -> None:
    scene = vary_scene(load_scene(name), {"robot.spread": SPREAD["robot.spread"]})
    if scene.containers:
        scene = vary_scene(scene, {"containers.0.spread": SPREAD["containers.0.spread"]})
    for seed in range(10):
        s = concrete(scene, seed)
        (x0, y0, t0), (x, y, t) = scene.robot.pose, s.robot.pose
        dx, dy = scene.robot.spread.xy
        assert abs(x - x0) <= dx and abs(y - y0) <= dy and abs(t - t0) <= scene.robot.spread.yaw
        assert (x, y, t) != (x0, y0, t0)
        for k0, k in zip(scene.containers, s.containers, strict=True):
            assert all(abs(a - b) <= e for a, b, e in zip(k.at, k0.at, k0.spread.xy, strict=True))
        for w0, w in zip(scene.walls, s.walls, strict=True):
            assert math.dist(w.start, w0.start) <= w0.ends[0] + 1e-9
            assert math.dist(w.end, w0.end) <= w0.ends[1] + 1e-9
        assert concrete(s, seed) == s, "a concrete scene varies no more"
        # the objects' own stream: the same seed places them alike with spreads or without
        if not any(spec.one_of for spec in scene.objects):
            assert resolve(s, seed) == resolve(load_scene(name), seed)


def test_a_moved_box_and_robot_are_where_the_simulation_puts_them() -> None:
    scene = vary_scene(load_scene("blocks"), SPREAD)
    moved = {concrete(scene, seed).containers[0].at for seed in range(3)}
    assert len(moved) == 3
    for seed in range(3):
        sim = Simulation(scene, seed)
        try:
            box = sim.bodies["box"]
            x, y, _ = sim.position(box)
            assert math.dist((x, y), sim.scene.containers[0].at) < 1e-6
            assert (x, y) != tuple(scene.containers[0].at)
            x0, y0, _ = sim.robot.base_pose()
            assert math.dist((x0, y0), sim.scene.robot.pose[:2]) < 0.005
            assert (x0, y0) != (0.0, 0.0)
            assert not any(inside(sim, b, box) for b in sim.bodies.values() if b.role == "object")
        finally:
            sim.close()


def test_describe_says_what_varies_and_how_much() -> None:
    scene = vary_scene(load_scene("blocks"), SPREAD)
    lines = describe(scene)
    assert "robot start: ±3 × ±3 cm, ±3°" in lines
    assert "container box: ±3 × ±4 cm" in lines
    assert "block (3): anywhere in 12 × 26 cm on table, 9 cm apart" in lines
    assert "block: colour ±0.04 per channel, size ±5%, yaw ±17°" in lines
    corridor = still(load_scene("corridor"))
    assert describe(corridor) == ["nothing: every seed gives the same layout"]
    wall = next(i for i, w in enumerate(corridor.walls) if w.start == (1.0, 0.65))
    assert describe(vary_scene(corridor, {f"walls.{wall}.ends": [0.05, 0.0]})) == [
        f"wall {wall + 1}: its ends ±5 and ±0 cm along it"]


def test_scenes_describe_prints_it_for_every_scene() -> None:
    out = subprocess.run([sys.executable, "-m", "roboflow", "scenes", "--describe"],
                         capture_output=True, text=True, check=True).stdout
    assert out.count("varies: ") >= len(list_scenes())
    blocks = out[out.index("blocks "):out.index("bottle ")]
    assert "varies: block (3): anywhere in 12 × 26 cm on table, 9 cm apart" in blocks
    corridor = out[out.index("corridor "):out.index("corridor_blocked ")]
    assert "varies: robot start: ±10 × ±10 cm, ±6°" in corridor
    assert "varies: wall 6: its ends ±5 and ±5 cm along it" in corridor
