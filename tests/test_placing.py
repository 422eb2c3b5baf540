"""The look before letting go of a cup on a pile (roboflow.worlds.sim.placing), on
point clouds made to measure: what it must find, and what it must refuse."""

from __future__ import annotations

import math

import numpy as np

from roboflow.worlds.sim import placing

DIAMETER, HEIGHT, TAPER = 0.06, 0.09, 0.1167  # a stacking cup: 6 cm rim, 3.9 cm bottom
CAMERA = np.array([0.0, 0.0, 1.35])  # the head, looking down and forward at the table


def _cone(bottom: np.ndarray, lean: tuple[float, float], rng: np.random.Generator,
          n: int = 400, noise: float = 0.001) -> np.ndarray:
    """The near half of a tapered cup's outer wall, its axis leaning ``lean`` (run per
    metre up, x and y), from its bottom up to 2 cm under its rim, with depth noise."""
    up = rng.uniform(0.0, HEIGHT - 0.02, n)
    radius = DIAMETER / 2 - (HEIGHT - up) * TAPER
    axis = bottom[:2] + np.outer(up, lean)
    towards = math.atan2(CAMERA[1] - bottom[1], CAMERA[0] - bottom[0])
    angle = towards + rng.uniform(-math.pi / 2, math.pi / 2, n)
    pts = np.column_stack([axis[:, 0] + radius * np.cos(angle),
                           axis[:, 1] + radius * np.sin(angle), bottom[2] + up])
    return pts + rng.normal(0.0, noise, pts.shape)


def _rim(middle: np.ndarray, rng: np.random.Generator, n: int = 150) -> np.ndarray:
    """A cup's rim seen from above: a ring 3 mm wide at ``middle``."""
    angle = rng.uniform(0, 2 * math.pi, n)
    radius = DIAMETER / 2 - rng.uniform(0.0, 0.003, n)
    return np.column_stack([middle[0] + radius * np.cos(angle),
                            middle[1] + radius * np.sin(angle),
                            middle[2] - rng.uniform(0.0, 0.004, n)])


def _scene(rim_at: np.ndarray, bottom_at: np.ndarray, lean: tuple[float, float],
           seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.vstack([_rim(rim_at, rng), _cone(bottom_at, lean, rng)])


TOP = np.array([0.6, -0.1, 0.90])  # where the first look saw the pile's top
TOOL_OVER = 0.075  # m: the tool point over the held cup's bottom (grasped 1.5 cm under its rim)


def test_the_shift_puts_the_held_cup_where_the_plan_meant_it() -> None:
    """The pile is 5 mm off where it was seen and the cup sits 4 mm off in the hand,
    leaning 3 degrees: the shift makes good both, to a millimetre."""
    rim = TOP + np.array([0.004, -0.003, 0.0])
    believed = TOP + np.array([0.0, 0.0, 0.04])  # the plan's bottom: 4 cm over the top
    bottom = believed + np.array([-0.003, 0.0025, 0.0])
    lean = (math.tan(math.radians(3.0)), 0.0)
    points = _scene(rim, bottom, lean)
    tool = believed + np.array([0.0, 0.0, TOOL_OVER])
    shift = placing.release_shift(points, tool, placing.Held(DIAMETER, HEIGHT, believed), TOP)
    assert shift is not None
    wanted = (rim - TOP)[:2] - (bottom - believed)[:2]
    assert np.linalg.norm(shift - wanted) < 0.001, (shift, wanted)


def test_a_leaning_cup_is_found_by_its_bottom_not_its_middle() -> None:
    """Leaning 5 degrees, the middle of the wall seen is 2 to 3 mm from its
    bottom: the fitted axis leans, and the bottom is where it starts."""
    believed = TOP + np.array([0.0, 0.0, 0.04])
    lean = (0.0, math.tan(math.radians(5.0)))
    points = _cone(believed, lean, np.random.default_rng(3))
    found = placing.held_bottom(points, believed + np.array([0.0, 0.0, TOOL_OVER]),
                                placing.Held(DIAMETER, HEIGHT, believed), TOP[2] + 0.015)
    assert found is not None
    assert np.linalg.norm(found - believed[:2]) < 0.001, found - believed[:2]


def test_a_view_that_says_too_little_changes_nothing() -> None:
    believed = TOP + np.array([0.0, 0.0, 0.04])
    tool = believed + np.array([0.0, 0.0, TOOL_OVER])
    held = placing.Held(DIAMETER, HEIGHT, believed)
    rng = np.random.default_rng(1)
    # the rim hidden (too few of its points), the wall whole
    few_rim = np.vstack([_rim(TOP, rng, n=20), _cone(believed, (0.0, 0.0), rng)])
    assert placing.release_shift(few_rim, tool, held, TOP) is None
    # the wall hidden behind the fingers
    few_wall = np.vstack([_rim(TOP, rng), _cone(believed, (0.0, 0.0), rng, n=30)])
    assert placing.release_shift(few_wall, tool, held, TOP) is None
    # a wall that is no cone (a scatter of points where the cup should be)
    scatter = believed + rng.uniform(-0.03, 0.03, (300, 3)) + np.array([0.0, 0.0, 0.03])
    assert placing.release_shift(np.vstack([_rim(TOP, rng), scatter]), tool, held,
                                 TOP) is None
    # a pile 3 cm off: a wrong view, not a wrong plan
    far = np.vstack([_rim(TOP + np.array([0.03, 0.0, 0.0]), rng),
                     _cone(believed, (0.0, 0.0), rng)])
    assert placing.release_shift(far, tool, held, TOP) is None


def test_the_hand_looks_only_over_where_it_lets_go() -> None:
    release = np.array([0.6, -0.1, 0.95])
    assert placing.hovers(release + [0.005, 0.0, 0.05], release)
    assert not placing.hovers(release + [0.03, 0.0, 0.05], release)  # beside it
    assert not placing.hovers(release + [0.0, 0.0, -0.01], release)  # under it
