"""Point-cloud perception: the robot's RGB-D pipeline scored against the
simulator's truth (the segmentation mask, used here and in bench/perception.py
only) in real PyBullet scenes with the default sensor noise, and shown to depend
on the image alone."""

from __future__ import annotations

import math
import statistics
import sys

import numpy as np
import pytest

from conftest import ROOT
from roboflow.worlds.sim import cloud, perception
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.perception import FOV, render
from roboflow.worlds.sim.scene import list_scenes, load_scene, vary_scene
from roboflow.worlds.sim.sensor import SensorModel
from roboflow.worlds.sim.world import SimWorld

sys.path.insert(0, str(ROOT / "bench"))
import perception as scoring  # noqa: E402  (bench/perception.py scores against the truth)


def test_clusters_are_the_objects_where_they_are_in_every_scene(
        request: pytest.FixtureRequest) -> None:
    """Every shipped scene, seeds 0 to 9 (make test-all: 0 to 19), default noise: of
    the objects and containers at least half in view (MIN_VISIBLE pixels),
    precision and recall at least 0.98, median position error at most 1 cm and
    size error 1.5 cm."""
    total = scoring.Score()
    seeds = range(20 if request.config.getoption("--all-scenarios") else 10)
    for scene in list_scenes():
        for seed in seeds:
            total.add(scoring.score(scene, seed, SensorModel()))
    assert total.objects >= 200
    assert total.found / total.objects >= 0.98, total.missed
    assert total.true_clusters / total.clusters >= 0.98
    assert statistics.median(total.position) <= 0.01
    assert statistics.median(total.size) <= 0.015


def test_the_yaw_of_oblong_blocks_is_seen_within_10_degrees() -> None:
    """An oblong block (12 x 4 cm) turned at random beside the box, 30 seeds: its yaw
    is seen within 10 degrees of the truth (modulo its half-turn symmetry)."""
    oblong = vary_scene(load_scene("blocks"), {"objects.0.size": [0.12, 0.04, 0.05],
                                               "objects.0.count": 1,
                                               "objects.0.jitter.yaw": math.pi})
    total = scoring.Score()
    for seed in range(30):
        total.add(scoring.score(oblong, seed, SensorModel()))
    assert total.found == total.objects and len(total.yaw) >= 25, total.missed
    assert max(total.yaw) <= 10.0, sorted(total.yaw)[-5:]


def test_a_box_is_one_open_container_and_blocks_stand_beside_it() -> None:
    with SimWorld("blocks", 1) as world:
        scoring.look(world)
        sim = world.sim
        frame = render(sim)
        camera = sim.base_transform().inverse() * sim.camera_pose()
        seen = cloud.perceive(frame.rgb, frame.depth, camera, FOV)
        containers = [c for c in seen.clusters if c.open_top]
        blocks = [c for c in seen.clusters if not c.open_top]
        assert len(containers) == 1 and len(blocks) == 3
        box = containers[0]
        assert abs(box.size[0] - 0.28) < 0.02 and abs(box.size[2] - 0.1) < 0.01
        assert all(abs(b.size[2] - 0.05) < 0.005 for b in blocks)


def test_a_box_with_blocks_packed_in_it_is_still_one_box() -> None:
    """Four blocks packed two by two in the box: their tops make one flat square,
    as large as a small box's bottom, but it is the top of a pile, not a surface
    with walls round it; the box is one container of its own size, ten seeds of
    noise (it was seen as three or four boxes, and the robot then found none)."""
    block = load_scene("blocks").objects[0].model_dump(mode="json")
    packed = [{**block, "name": f"packed{i}", "count": 1, "region": None, "on": "box",
               "at": [0.6 + 0.051 * (i % 2), -0.33 + 0.051 * (i // 2)], "jitter": {}}
              for i in range(4)]
    variant = vary_scene(load_scene("blocks"), {"objects": [{**block, "count": 1}, *packed]})
    for seed in range(10):
        with SimWorld(variant, seed) as world:
            scoring.look(world)
            seen = world.camera.look()
            boxes = [d for d in seen if d.role == "container"]
            assert len(boxes) == 1, (seed, [(d.name, d.size) for d in seen])
            assert abs(boxes[0].size[0] - 0.28) < 0.02 and abs(boxes[0].size[1] - 0.24) < 0.02
            assert any(d.name.startswith("block") and abs(d.size[0] - 0.05) < 0.01
                       and d.position[1] > -0.1 for d in seen), seed  # the one outside


@pytest.mark.parametrize("seed", [3, 21, 23])
def test_each_cup_on_a_tray_is_one_thing_and_the_tray_its_own_height(seed: int) -> None:
    """A tray is 3 cm tall and the cups on it are near its colour. A cup standing
    near its near wall was taken for a piece of the wall (the tray then seen 10 cm
    tall, and clear_tray found no cup on it: seeds 3, 9, 21 and 46 of 50), and a
    cup standing on two pieces of the tray's bottom (its own shadow in view splits
    it) was seen as two things (bench/perception.py, seed 23)."""
    with SimWorld("cups_tray", seed) as world:
        scoring.look(world)
        seen = world.camera.look()
        sim = world.sim
        tray = next(b for b in sim.bodies.values() if b.name == "tray")
        trays = [d for d in seen if d.role == "container"
                 and math.dist(d.position[:2], sim.position(tray)[:2]) < 0.03]
        assert len(trays) == 1 and abs(trays[0].size[2] - 0.03) < 0.01, trays
        for cup in (b for b in sim.bodies.values() if b.name.startswith("on_tray")):
            where = sim.position(cup)[:2]
            near = [d for d in seen if d.role == "object"
                    and math.dist(d.position[:2], where) < 0.06]
            assert len(near) == 1, (cup.name, [(d.name, d.position, d.size) for d in seen])
            assert math.dist(near[0].position[:2], where) < 0.01
            assert abs(near[0].size[0] - 0.06) < 0.01 and abs(near[0].size[1] - 0.06) < 0.01


def test_perception_reads_the_image_not_the_bodies() -> None:
    """Scramble every body's name, role and shape: the robot's detections (its
    camera with the default noise, as Manipulate sees) are the same."""

    def detections(scene: str, scramble: bool) -> list[dict[str, object]]:
        with SimWorld(scene, 3) as world:
            scoring.look(world)
            if scramble:
                for body in world.sim.bodies.values():
                    body.name, body.role, body.shape = "x", "wall", "sphere"
            return [d.to_json() for d in world.camera.look()]

    for scene in ("stack_cups_box", "drawer"):
        seen = detections(scene, False)
        assert len(seen) >= 2
        assert seen == detections(scene, True)


def test_the_head_camera_sees_at_a_start_pose_where_its_own_head_blanked_the_frame() -> None:
    """At this start pose (2 cm back, 1.6 degrees turned) the software renderer,
    drawing the head the camera sits in, returned a frame with no colour and no depth
    at all, and the drawer's handle went unseen. The head camera renders without
    the head, and the overview still draws it."""
    drawer = vary_scene(load_scene("drawer"), {
        "robot.pose": [-0.019914668646917807, 0.009881765078253203, -0.027243435890677382],
        "robot.spread": {"xy": [0.0, 0.0], "yaw": 0.0}})
    with SimWorld(drawer, 0) as world:
        world.look_at({"pan": 0.1, "tilt": 0.8403})  # the library's "cabinet"
        frame = render(world.sim, segmentation=False)
        assert np.isfinite(frame.depth).mean() > 0.95 and frame.rgb.mean() > 50
        assert [d.role for d in world.camera.look()].count("handle") >= 1
        head = world.sim.robot.link["head_tilt_link"]
        overview = render(world.sim, 160, 120, overview=True)
        assert np.any((overview.mask == world.sim.robot.id) & (overview.link == head))


def test_what_the_image_border_cuts_is_looked_at_whole(monkeypatch: pytest.MonkeyPatch) -> None:
    """The box beside the cabinet, half out of the picture, is seen cut by one look:
    round, 3 cm narrower than it is and its centre 2 cm off. The camera glances at
    it, sees a square box where it is, and turns back to where it was asked to look."""
    full = vary_scene(load_scene("drawer_full"), {
        "containers.0.at": [0.48, 0.36], "containers.0.spread": {"xy": [0.0, 0.0]},
        "robot.spread": {"xy": [0.0, 0.0], "yaw": 0.0}})
    glances = perception.GLANCES

    def box_seen(glances: int) -> list[tuple[str, float, float, tuple[int, int, int, int]]]:
        """Shape, width, distance from the truth and image box of what is seen on the
        box's side."""
        monkeypatch.setattr(perception, "GLANCES", glances)
        with SimWorld(full, 0) as world:
            world.look_at({"pan": -0.05, "tilt": 0.84})
            head = world.sim.robot.head_angles()
            truth = world.sim.position(world.sim.bodies["box"])
            seen = [(d.shape, d.size[1], math.dist(d.position[:2], truth[:2]), d.bbox)
                    for d in world.camera.look() if d.position[1] > 0.2]
            assert np.allclose(world.sim.robot.head_angles(), head, atol=0.01)
            return seen

    [(shape, width, off, cut)] = box_seen(0)
    assert shape == "open_cylinder" and width < 0.14 and off > 0.015
    [(shape, width, off, bbox)] = box_seen(glances)
    assert shape == "open_box" and abs(width - 0.16) < 0.01 and off < 0.01
    assert bbox == cut  # drawn where it is in the view asked for, not in the glance's


def test_the_robot_sees_the_same_with_the_same_seed_and_otherwise_with_other_noise() -> None:
    """Perception is deterministic for a seed; ``none`` is a perfect sensor, and more
    noise moves what is seen (a little)."""

    def seen(noise: str, seed: int = 1) -> list[dict[str, object]]:
        with SimWorld("blocks", seed, perception_noise=noise) as world:
            world.look_at({"pose": "table"} if "table" in world.library.head_poses
                          else {"pan": 0.0, "tilt": 0.6})
            assert world.camera.sensor.perfect == (noise == "none")
            return [d.to_json() for d in world.camera.look()]

    default = seen("default")
    assert default == seen("default")
    assert len(default) == len(seen("none")) == 4
    assert default != seen("none") and default != seen("3")


def test_the_sensor_model_is_seeded_and_grows_with_distance() -> None:
    model = SensorModel()
    depth = np.full((60, 80), 1.0)
    depth[:, 40:] = 2.0
    a = model.depth(depth, np.random.default_rng(5))
    b = model.depth(depth, np.random.default_rng(5))
    assert np.array_equal(a, b, equal_nan=True)
    near, far = a[:, 5:35], a[:, 45:75]
    assert 0.5 < np.nanstd(far) / np.nanstd(near) / 4 < 2.0  # noise grows with z squared
    assert np.isnan(a[:, 38:42]).any() and not np.isnan(a[:, 10:30]).any()  # edge dropouts
    assert SensorModel.parse("none").depth(depth, np.random.default_rng(1)) is depth
    with pytest.raises(ValueError, match="default, none, or a number"):
        SensorModel.parse("loud")
    assert p.isNumpyEnabled() in (0, 1)  # pybullet is importable alongside (one client each)


def test_a_block_dropped_into_a_box_is_seen_in_it_the_box_open() -> None:
    """The block let go over the box beside the cabinet, as take_block_out_of_drawer
    leaves it, seen with the head at the cabinet (the box at the image's edge, then
    glanced at). A pixel of the box's rim went with the block it lies beside,
    4 cm above its top: the block was seen 12 cm long, the box, its middle taken,
    closed, and the block dropped into it not in it (3 seeds of 50)."""
    from roboflow.procedures.library import Library
    from roboflow.worlds.sim.selection import is_inside

    library = Library.load(ROOT / "programs" / "library")
    for seed in (17, 33, 38):
        with SimWorld("drawer_full", seed, library) as world:
            sim = world.sim
            box, block = sim.bodies["box"], sim.bodies["block"]
            x, y, _ = sim.position(box)
            p.resetBasePositionAndOrientation(block.id, [x, y, 0.755], [0, 0, 0, 1],
                                              physicsClientId=sim.client)
            sim.settle(0.5)
            world.look_at({"pose": "cabinet"})
            seen = world.camera.look()
            boxes = [d for d in seen if d.role == "container"]
            blocks = [d for d in seen if d.role == "object" and math.dist(
                d.position[:2], sim.position(block)[:2]) < 0.03]
            assert len(boxes) == 1, (seed, [(d.name, d.size) for d in seen])
            assert len(blocks) == 1 and max(blocks[0].size[:2]) < 0.065, (seed, blocks)
            assert is_inside(blocks[0], seen), seed
