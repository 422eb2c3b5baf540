"""Navigation with the base's real footprint, and a base laser that sees what the
map does not know before the base runs into it."""

from __future__ import annotations

import math

from roboflow.worlds.sim import laser, navigation
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.world import SimWorld


def test_the_base_laser_sees_the_crate_and_the_base_never_touches_it() -> None:
    with SimWorld("corridor_blocked", 0) as world:  # a crate the map does not know
        sim = world.sim
        crate = sim.bodies["crate"]
        first = laser.scan(sim)
        assert len(first.hits) > 100  # the corridor's walls and the crate, at 0.3 m
        touched = []
        step = sim.step

        def watched(n: int = 1) -> None:
            step(n)
            touched.extend(p.getContactPoints(sim.robot.id, crate.id,
                                              physicsClientId=sim.client))

        sim.step = watched  # type: ignore[method-assign]
        assert world.navigate({"location": "far_room"}) == "success"
        assert not touched
        x, y, _ = sim.robot.base_pose()
        assert math.dist((x, y), (2.8, 0.5)) < 0.05
        # what it found is on the map's memory: laser hits on the crate's faces
        assert sim.blockages
        cx, cy = crate_at = (1.0, 0.0)
        for bx, by, radius in sim.blockages:
            assert radius == navigation.SEEN_RADIUS
            assert abs(bx - cx) < 0.25 + 0.05 and abs(by - cy) < 0.4 + 0.05, crate_at


def test_the_footprint_is_the_base_s_square_turned_as_it_drives() -> None:
    """A gap 0.9 m free on the map: wider than the base (0.67 m, 0.73 with its
    margin) square on, narrower than its diagonal (1.03 m), so the base fits
    through at yaw 0 and not at 45 degrees."""
    with SimWorld("corridor", 0) as world:
        grid = navigation.Grid(world.sim)
        grid.occupied[:] = False
        grid.mark_box((0.9, -3.0), (1.1, -0.475))
        grid.mark_box((0.9, 0.475), (1.1, 3.0))
        assert grid.footprint_free(1.0, 0.0, 0.0)
        assert not grid.footprint_free(1.0, 0.0, math.pi / 4)
        # a path through the gap fits when the base keeps square to it...
        grid.free = ~grid.inflate(grid.occupied, navigation.INSCRIBED)
        path = navigation.plan_path(grid, (0.0, 0.0), (2.0, 0.0))
        assert path is not None
        assert navigation.fits(grid, (0.0, 0.0, 0.0), path, 0.0)
        # ...and not when it turns by a quarter on the way (45 degrees in the gap)
        assert not navigation.fits(grid, (0.0, 0.0, 0.0), path, math.pi / 2)
