"""Point-cloud perception (issue 13, first step): the RGB-D pipeline scored against
the simulator's truth in real PyBullet scenes with the default sensor noise, and
shown to depend on the image alone."""

from __future__ import annotations

import statistics
import sys

import numpy as np
import pybullet as p
import pytest

from conftest import ROOT
from roboflow.worlds.sim import cloud
from roboflow.worlds.sim.perception import FOV, render
from roboflow.worlds.sim.sensor import SensorModel
from roboflow.worlds.sim.world import SimWorld

sys.path.insert(0, str(ROOT / "bench"))
import perception as scoring  # noqa: E402  (bench/perception.py scores against the truth)


@pytest.mark.parametrize("scene", [
    "blocks", "stack_cups_box", "cup_grasp", "stack_cups",
    pytest.param("drawer", marks=pytest.mark.xfail(strict=True, reason=(
        "known gap: the small box beside the drawer (15 cm) is seen as its front wall "
        "only, about 5 cm from its centre"))),
])
def test_clusters_are_the_objects_where_they_are(scene: str) -> None:
    total = scoring.Score()
    for seed in range(5):
        total.add(scoring.score(scene, seed, SensorModel()))
    assert total.objects >= 5
    assert total.found / total.objects >= 0.98, total.missed
    assert total.true_clusters / total.clusters >= 0.98
    assert statistics.median(total.position) <= 0.01
    assert statistics.median(total.size) <= 0.015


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


def test_perception_reads_the_image_not_the_bodies() -> None:
    """Scramble every body's name, role and shape: the clusters are the same."""
    model = SensorModel()

    def clusters(scramble: bool) -> list[tuple[float, ...]]:
        with SimWorld("stack_cups_box", 3) as world:
            scoring.look(world)
            sim = world.sim
            if scramble:
                for body in sim.bodies.values():
                    body.name, body.role, body.shape = "x", "wall", "sphere"
            rng = np.random.default_rng(3)
            frame = render(sim)
            camera = sim.base_transform().inverse() * sim.camera_pose() * model.pointing(rng)
            seen = cloud.perceive(frame.rgb, model.depth(frame.depth, rng), camera, FOV,
                                  model.depth_sigma)
            return sorted((*c.centre, *c.size, c.pixels, c.open_top) for c in seen.clusters)

    assert clusters(False) == clusters(True)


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
