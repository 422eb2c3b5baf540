"""Scenes: the JSON format of a simulated place, its randomization and its goal.

A scene names the floor and walls, tables and shelves, the objects (primitive
shapes with size, colour and mass), containers, drawer cabinets, obstacles, the
named locations, the robot's start, how ``--seed`` varies it, fault injection,
and an optional goal checked at the end of a run. :func:`resolve` turns a scene
and a seed into one concrete layout (every count, position, colour and size
decided), so that building the physics is deterministic and separate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from roboflow.jsonfile import JsonFileError, first_error, read_json

from .fields import Color, Model, Shape, Vec2, Vec3
from .goals import Goal

SCENES_DIR = Path(__file__).parent / "scenes"


class Region(Model):
    """An axis-aligned rectangle on a support, in world x, y."""

    min: Vec2
    max: Vec2


class Count(Model):
    min: int = Field(ge=0, le=20)
    max: int = Field(ge=0, le=20)


class Jitter(Model):
    color: float = Field(0.0, ge=0, le=0.5, description="+- per RGB channel")
    size: float = Field(0.0, ge=0, le=0.5, description="+- fraction of each dimension")
    yaw: float = Field(0.0, ge=0, le=math.pi, description="+- radians")


class Table(Model):
    name: str
    center: Vec2
    size: Vec2 = Field(description="x, y extent of the top, metres")
    height: float = Field(0.72, gt=0.1, le=2.0)
    yaw: float = 0.0
    color: Color = (0.55, 0.4, 0.25)
    levels: tuple[float, ...] = Field((), description="extra board heights: a shelf")


class Wall(Model):
    start: Vec2
    end: Vec2
    ends: Vec2 = Field((0.0, 0.0), description="+- metres the start and the end move along "
                                                "the wall with the seed: a door's width")
    thickness: float = 0.1
    height: float = 1.2
    color: Color = (0.85, 0.85, 0.8)


class Spread(Model):
    """How far a placement varies with the seed: uniformly within ±``xy`` metres
    along x and along y, and ±``yaw`` radians (``roboflow scenes --describe``)."""

    xy: Vec2 = Field((0.0, 0.0), description="+- metres along x and along y")
    yaw: float = Field(0.0, ge=0, le=math.pi, description="+- radians")

    def __bool__(self) -> bool:
        return any(self.xy) or self.yaw > 0


class Spot(Model):
    on: str
    at: Vec2
    spread: Spread = Spread()


class ObjectSpec(Model):
    """Objects to place: one at ``at``, ``count`` of them within ``region``, or one at
    a spot drawn from ``one_of``."""

    name: str
    shape: Shape
    size: Vec3 = Field(description="box: x, y, z; cylinder: diameter, diameter, height; "
                                   "sphere: diameter thrice")
    color: Color
    mass: float = Field(0.1, gt=0, le=20)
    friction: float = Field(1.0, gt=0, le=2, description="sliding friction with what it stands on")
    on: str | None = Field(None, description="the table (or drawer) it stands on")
    at: Vec2 | None = None
    z: float | None = Field(None, description="height of the bottom when not on a table")
    region: Region | None = None
    one_of: tuple[Spot, ...] = ()
    count: Annotated[int, Field(ge=0, le=50)] | Count = 1
    yaw: float = 0.0
    jitter: Jitter = Jitter()
    kind: str = Field("object", description="a free-form category, e.g. 'paper_cup'")
    nests: bool = Field(False, description="a hollow tapered cup (round objects): another "
                                           "of its kind nests in it, and comes up in it "
                                           "when it is taken (paper cups)")
    appear_at: float | None = Field(None, ge=0, description="inserted at this sim time (s)")
    appear_at_op: int | None = Field(
        None, ge=1, description="inserted just before the world performs its N-th operation")
    min_spacing: float = 0.09

    @model_validator(mode="after")
    def _placed(self) -> ObjectSpec:
        if sum((self.at is not None, self.region is not None, bool(self.one_of))) != 1:
            raise ValueError(f"object '{self.name}': give exactly one of at, region or one_of")
        return self


class Container(Model):
    name: str
    kind: Literal["open_box", "trash_can"] = "open_box"
    size: Vec3 = Field(description="outer x, y, z")
    at: Vec2
    on: str | None = None
    color: Color = (0.3, 0.45, 0.8)
    wall: float = 0.01
    spread: Spread = Spread()


class Drawer(Model):
    """A cabinet with one drawer on a prismatic joint, opening along the cabinet's -x
    (its front faces the robot when yaw is 0 and the robot stands at smaller x)."""

    name: str
    at: Vec2
    yaw: float = 0.0
    size: Vec3 = (0.4, 0.5, 0.5)
    drawer_height: float = 0.12
    travel: float = 0.3
    opening: float = Field(0.0, ge=0)
    color: Color = (0.7, 0.7, 0.72)

    TOP_GAP: ClassVar[float] = 0.03  # m from the cabinet's top down to the drawer's rim
    BOTTOM: ClassVar[float] = 0.008  # m, the drawer's walls and bottom

    def drawer_floor(self) -> float:
        """The height of the drawer's bottom, where what is put in it stands."""
        return self.size[2] - self.TOP_GAP - self.drawer_height + self.BOTTOM


class Obstacle(Model):
    name: str
    size: Vec3
    at: Vec2
    yaw: float = 0.0
    color: Color = (0.5, 0.5, 0.5)
    known: bool = Field(True, description="on the robot's map; False: a surprise blockage")
    spread: Spread = Spread()


class RobotStart(Model):
    pose: Vec3 = (0.0, 0.0, 0.0)
    torso: float = Field(0.2, ge=0.0, le=0.31)
    spread: Spread = Spread()


class Faults(Model):
    grasp_slip: float = Field(0.0, ge=0, le=1, description="probability a grasp slips")


class Scene(Model):
    """A simulated place (see the module docstring)."""

    name: str
    description: str = ""
    floor: Vec2 = (12.0, 12.0)
    walls: tuple[Wall, ...] = ()
    tables: tuple[Table, ...] = ()
    objects: tuple[ObjectSpec, ...] = ()
    containers: tuple[Container, ...] = ()
    drawers: tuple[Drawer, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    locations: dict[str, Vec3] = Field(default_factory=dict)
    robot: RobotStart = RobotStart()
    faults: Faults = Faults()
    goal: Goal | None = None


class SceneError(ValueError):
    """A scene that cannot be found or read: the message says what to fix."""


def list_scenes() -> list[str]:
    """The names of the scenes shipped with the simulator."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.json"))


def load_scene(name_or_path: str) -> Scene:
    """A shipped scene by name, or a scene file by path."""
    path = Path(name_or_path)
    if path.suffix != ".json":
        path = SCENES_DIR / f"{name_or_path}.json"
        if not path.is_file():
            raise SceneError(f"no scene named '{name_or_path}': use one of "
                             f"{', '.join(list_scenes())}, or a path to a .json scene")
    try:
        return Scene.model_validate(read_json(path))
    except JsonFileError as exc:
        raise SceneError(str(exc)) from None
    except ValidationError as exc:
        raise SceneError(f"{path}: {first_error(exc)}") from None


def vary_scene(scene: Scene, changes: dict[str, Any]) -> Scene:
    """``scene`` with values changed by dotted path (``objects.0.count``,
    ``containers.0.at``): how an evaluation scenario makes a variant of a scene."""
    data = scene.model_dump(mode="json")
    for path, value in changes.items():
        target: Any = data
        keys = path.split(".")
        try:
            for k in keys[:-1]:
                target = target[int(k)] if isinstance(target, list) else target[k]
            if isinstance(target, list):
                target[int(keys[-1])] = value
            elif keys[-1] in target:  # every field is in the dump, defaults too
                target[keys[-1]] = value
            else:
                raise KeyError(keys[-1])
        except (KeyError, IndexError, ValueError, TypeError):
            raise SceneError(f"vary: {path}: the scene '{scene.name}' has no such value") from None
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise SceneError(f"vary: {first_error(exc)}") from None


# -- resolving randomization ---------------------------------------------------


class Placed(Model):
    """One object with every random choice made."""

    name: str
    shape: Shape
    size: Vec3
    color: Color
    mass: float
    friction: float = 1.0
    position: Vec3  # centre
    yaw: float
    kind: str
    nests: bool = False
    appear_at: float | None = None
    appear_at_op: int | None = None


def concrete(scene: Scene, seed: int) -> Scene:
    """``scene`` with the robot's start, the containers, the obstacles, the spots
    an object may be at and the ends of walls moved within their ``spread`` (a
    wall's ``ends``) for ``seed``, the spreads spent. Drawn from a stream of its
    own, so that the objects a seed places (:func:`resolve`) are the same with
    spreads and without."""
    rng = np.random.default_rng([seed, 1])

    def moved(xy: Vec2, spread: Spread) -> Vec2:
        dx, dy = spread.xy
        return (float(xy[0] + rng.uniform(-dx, dx)), float(xy[1] + rng.uniform(-dy, dy)))

    def turned(yaw: float, spread: Spread) -> float:
        return float(yaw + rng.uniform(-spread.yaw, spread.yaw))

    none = Spread()

    def stretched(w: Wall) -> Wall:
        (x0, y0), (x1, y1) = w.start, w.end
        length = math.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        a, b = (float(rng.uniform(-e, e)) for e in w.ends)
        return w.model_copy(update={"start": (x0 + a * ux, y0 + a * uy),
                                    "end": (x1 + b * ux, y1 + b * uy), "ends": (0.0, 0.0)})

    walls = tuple(stretched(w) if any(w.ends) else w for w in scene.walls)
    x, y, yaw = scene.robot.pose
    robot = scene.robot.model_copy(update={
        "pose": (*moved((x, y), scene.robot.spread), turned(yaw, scene.robot.spread)),
        "spread": none})
    containers = tuple(k.model_copy(update={"at": moved(k.at, k.spread), "spread": none})
                       for k in scene.containers)
    obstacles = tuple(o.model_copy(update={"at": moved(o.at, o.spread),
                                           "yaw": turned(o.yaw, o.spread), "spread": none})
                      for o in scene.obstacles)
    objects = tuple(spec.model_copy(update={"one_of": tuple(
        spot.model_copy(update={"at": moved(spot.at, spot.spread), "spread": none})
        for spot in spec.one_of)}) for spec in scene.objects)
    return scene.model_copy(update={"robot": robot, "containers": containers, "walls": walls,
                                    "obstacles": obstacles, "objects": objects})


def describe(scene: Scene) -> list[str]:
    """What varies with the seed in ``scene``, and how much: one line each."""
    out: list[str] = []

    def spread(what: str, s: Spread) -> None:
        if s:
            out.append(f"{what}: ±{s.xy[0] * 100:.0f} × ±{s.xy[1] * 100:.0f} cm"
                       + (f", ±{math.degrees(s.yaw):.0f}°" if s.yaw else ""))

    spread("robot start", scene.robot.spread)
    for i, w in enumerate(scene.walls):
        if any(w.ends):
            out.append(f"wall {i + 1}: its ends ±{w.ends[0] * 100:.0f} and "
                       f"±{w.ends[1] * 100:.0f} cm along it")
    for spec in scene.objects:
        n = spec.count if isinstance(spec.count, int) else f"{spec.count.min} to {spec.count.max}"
        if spec.region is not None:
            (x0, y0), (x1, y1) = spec.region.min, spec.region.max
            apart = "" if spec.count == 1 else f", {spec.min_spacing * 100:.0f} cm apart"
            out.append(f"{spec.name} ({n}): anywhere in {(x1 - x0) * 100:.0f} × "
                       f"{(y1 - y0) * 100:.0f} cm on {spec.on or 'the floor'}{apart}")
        elif spec.one_of:
            out.append(f"{spec.name}: at one of {len(spec.one_of)} spots "
                       f"({', '.join(s.on for s in spec.one_of)})")
            for i, spot in enumerate(spec.one_of):
                spread(f"  spot {i + 1} on {spot.on}", spot.spread)
        elif not isinstance(spec.count, int):
            out.append(f"{spec.name}: {n} of it")
        j = spec.jitter
        parts = ([f"colour ±{j.color:.2f} per channel"] if j.color else []) \
            + ([f"size ±{j.size:.0%}"] if j.size else []) \
            + ([f"yaw ±{math.degrees(j.yaw):.0f}°"] if j.yaw else [])
        if parts:
            out.append(f"{spec.name}: {', '.join(parts)}")
    for k in scene.containers:
        spread(f"container {k.name}", k.spread)
    for o in scene.obstacles:
        spread(f"obstacle {o.name}", o.spread)
    return out or ["nothing: every seed gives the same layout"]


def support_height(scene: Scene, on: str | None, z: float | None) -> float:
    if on is None:
        return z or 0.0
    for t in scene.tables:
        if t.name == on:
            return t.height
    for c in scene.containers:
        if c.name == on:
            return support_height(scene, c.on, None)
    for d in scene.drawers:
        if d.name == on:
            return d.drawer_floor()
    raise SceneError(f"'{on}' is no table, container or drawer of scene '{scene.name}'")


def resolve(scene: Scene, seed: int) -> list[Placed]:
    """Decide every count, position, size, colour and yaw for ``seed``."""
    rng = np.random.default_rng(seed)
    placed: list[Placed] = []
    for spec in scene.objects:
        count = spec.count if isinstance(spec.count, int) else \
            int(rng.integers(spec.count.min, spec.count.max + 1))
        on = spec.on
        if spec.one_of:
            spot = spec.one_of[int(rng.integers(len(spec.one_of)))]
            on = spot.on
        base_z = support_height(scene, on, spec.z)
        taken: list[Vec2] = [(p.position[0], p.position[1]) for p in placed]
        spots = _spots(rng, spec, count, taken)
        for i in range(count):
            j = spec.jitter
            size = tuple(float(s * (1 + rng.uniform(-j.size, j.size))) for s in spec.size)
            color = tuple(float(np.clip(c + rng.uniform(-j.color, j.color), 0, 1))
                          for c in spec.color)
            yaw = float(spec.yaw + rng.uniform(-j.yaw, j.yaw))
            if spec.at is not None:
                xy = spec.at
            elif spec.one_of:
                xy = spot.at
            else:
                xy = spots[i]
            taken.append(xy)
            single = count == 1 and isinstance(spec.count, int)
            name = spec.name if single else f"{spec.name}{i + 1}"
            placed.append(Placed(
                name=name, shape=spec.shape, size=size, color=color,
                mass=spec.mass, friction=spec.friction,
                position=(xy[0], xy[1], base_z + size[2] / 2), yaw=yaw,
                kind=spec.kind, nests=spec.nests, appear_at=spec.appear_at,
                appear_at_op=spec.appear_at_op,
            ))
    return placed


def _spots(rng: np.random.Generator, spec: ObjectSpec, count: int,
           taken: Sequence[Vec2]) -> list[Vec2]:
    """``count`` points in the spec's region, ``min_spacing`` apart from each other and
    from what is placed already (whole sets are drawn again until one fits)."""
    if spec.region is None:
        return []
    region, spacing = spec.region, spec.min_spacing
    for _ in range(200):
        out: list[Vec2] = []
        for _ in range(count):
            for _ in range(50):
                x = float(rng.uniform(region.min[0], region.max[0]))
                y = float(rng.uniform(region.min[1], region.max[1]))
                if all(math.hypot(x - tx, y - ty) >= spacing for tx, ty in [*taken, *out]):
                    out.append((x, y))
                    break
            else:
                break
        if len(out) == count:
            return out
    raise SceneError(f"cannot place {count} '{spec.name}' in its region {spacing} m apart: "
                     f"make the region larger or the count smaller")
