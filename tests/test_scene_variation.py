"""Scenes that really vary with the seed: every shipped scene gives at least 15
different layouts over 20 seeds, what varies stays within what its file says,
and ``roboflow scenes --describe`` says it."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from roboflow.worlds.sim.goals import inside
from roboflow.worlds.sim.scene import Scene, concrete, describe, list_scenes, load_scene, resolve
from roboflow.worlds.sim.simulation import Simulation

CELL = 0.02  # m: two layouts differ when something stands in another 2 cm cell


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


@pytest.mark.parametrize("name", list_scenes())
def test_twenty_seeds_give_at_least_fifteen_layouts(name: str) -> None:
    scene = load_scene(name)
    layouts = {_layout(scene, seed) for seed in range(20)}
    assert len(layouts) >= 15, f"{name}: {len(layouts)} layouts; {describe(scene)}"
    starts = {tuple(round(v / CELL) for v in concrete(scene, seed).robot.pose[:2])
              + (round(concrete(scene, seed).robot.pose[2] / 0.02),) for seed in range(20)}
    assert len(starts) >= 15, f"{name}: the robot starts in {len(starts)} places"


@pytest.mark.parametrize("name", list_scenes())
def test_what_varies_stays_within_its_spread_and_leaves_the_objects_alone(name: str) -> None:
    scene = load_scene(name)
    for seed in range(10):
        s = concrete(scene, seed)
        (x0, y0, t0), (x, y, t) = scene.robot.pose, s.robot.pose
        dx, dy = scene.robot.spread.xy
        assert abs(x - x0) <= dx and abs(y - y0) <= dy and abs(t - t0) <= scene.robot.spread.yaw
        for k0, k in zip(scene.containers, s.containers, strict=True):
            assert all(abs(a - b) <= e for a, b, e in zip(k.at, k0.at, k0.spread.xy, strict=True))
        for w0, w in zip(scene.walls, s.walls, strict=True):
            assert math.dist(w.start, w0.start) <= w0.ends[0] + 1e-9
            assert math.dist(w.end, w0.end) <= w0.ends[1] + 1e-9
        assert concrete(s, seed) == s, "a concrete scene varies no more"
        # the objects' own stream: the same seed places them alike with spreads or without
        if not any(spec.one_of for spec in scene.objects):
            assert resolve(s, seed) == resolve(scene, seed)


def test_a_moved_box_is_where_the_simulation_puts_it() -> None:
    scene = load_scene("blocks")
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
            assert not any(inside(sim, b, box) for b in sim.bodies.values() if b.role == "object")
        finally:
            sim.close()


def test_scenes_describe_says_what_varies() -> None:
    out = subprocess.run([sys.executable, "-m", "roboflow", "scenes", "--describe"],
                         capture_output=True, text=True, check=True).stdout
    blocks = out[out.index("blocks "):out.index("bottle ")]
    assert "varies: robot start: ±3 × ±3 cm, ±3°" in blocks
    assert "varies: container box: ±3 × ±4 cm" in blocks
    assert "varies: block (3): anywhere in 12 × 26 cm on table, 9 cm apart" in blocks
    corridor = out[out.index("corridor "):out.index("corridor_blocked ")]
    assert "its ends ±0 and ±5 cm along it" in corridor
    assert "nothing: every seed gives the same layout" not in out
