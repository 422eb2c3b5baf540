"""What a scene asks of the world at the end of a run, and whether it holds.

A scene's ``goal`` is a conjunction of predicates over the simulation's truth:
objects in a container or a drawer, a drawer open or closed, the robot near a
location, objects stacked, something held, an object put back on the table it
started on. They are the evaluation's ground truth, so they read the
simulator's bodies, as no part of the robot may (perception, manipulation and
navigation know only what the sensors tell).
The schema (the scene file's ``goal``) and the evaluation live here together,
one predicate kind per ``case``, so that a new kind cannot be declared without
being evaluated (``assert_never``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal, assert_never

import numpy as np
from pydantic import Field

from .bullet import p
from .fields import Model, Shape

if TYPE_CHECKING:
    from .bodies import Body
    from .scene import Table
    from .simulation import Simulation

OVER_RIM = 0.05  # m an object's centre may stand over a container's rim and be in it
DRAWER_SHUT = 0.02  # m out, at most, for a drawer to count as closed


class Descriptor(Model):
    """Which objects a goal speaks of: any field left out matches everything."""

    name: str | None = None
    shape: Shape | None = None
    kind: str | None = None


class Inside(Model):
    """Every matching object is in the container (at least ``min_count`` of them);
    with ``exactly``, that many of them are, and the others are not (a program
    that stops after N objects)."""

    inside: str = Field(description="container name")
    objects: Descriptor = Descriptor()
    min_count: int = 0
    exactly: int | None = Field(None, ge=0)


class InDrawer(Model):
    in_drawer: str
    objects: Descriptor = Descriptor()
    min_count: int = 1


class DrawerClosed(Model):
    drawer_closed: str


class DrawerOpen(Model):
    """The drawer is out by at least ``at_least`` metres."""

    drawer_open: str
    at_least: float = Field(0.15, gt=0)


class Near(Model):
    near: str = Field(description="location name")
    within: float = 0.3


class Stacked(Model):
    """The matching objects stand one on another (within ``within`` m in x, y)."""

    stacked: Descriptor
    within: float = 0.04
    min_count: int = 2


class Held(Model):
    held: Descriptor
    arm: Literal["r", "l", "any"] = "any"


class Returned(Model):
    """Every matching object (at least ``min_count`` of them) stands again, upright,
    on the table it stood on at the start, and no hand holds it: it was put back
    where it came from (the program remembered which table that was)."""

    returned: Descriptor
    min_count: int = 1


Predicate = Inside | InDrawer | DrawerClosed | DrawerOpen | Near | Held | Stacked | Returned


class Goal(Model):
    """Every predicate holds."""

    all: tuple[Predicate, ...]




def reached(sim: Simulation, goal: Goal | None) -> bool | None:
    """Whether every predicate of ``goal`` holds now; None for a scene without one."""
    if goal is None:
        return None
    return all(holds(sim, pred) for pred in goal.all)


def holds(sim: Simulation, pred: Predicate) -> bool:
    """Whether one predicate holds in the simulation now."""
    match pred:
        case Inside():
            objs = matching(sim, pred.objects)
            inside = inside_all(sim, objs, sim.bodies[pred.inside])
            if pred.exactly is not None:
                return len(inside) == pred.exactly
            return len(inside) == len(objs) and len(objs) >= pred.min_count
        case InDrawer():
            drawer = sim.bodies[pred.in_drawer]
            return sum(in_drawer(sim, o, drawer)
                       for o in matching(sim, pred.objects)) >= pred.min_count
        case DrawerClosed():
            return sim.drawer_opening(sim.bodies[pred.drawer_closed]) <= DRAWER_SHUT
        case DrawerOpen():
            return sim.drawer_opening(sim.bodies[pred.drawer_open]) >= pred.at_least
        case Near():
            x, y, _ = sim.robot.base_pose()
            lx, ly, _ = sim.scene.locations[pred.near]
            return math.hypot(x - lx, y - ly) <= pred.within
        case Stacked():
            objs = matching(sim, pred.stacked)
            if len(objs) < pred.min_count:
                return False
            xy = np.array([sim.position(o)[:2] for o in objs])
            return bool(np.max(np.linalg.norm(xy - xy.mean(axis=0), axis=1)) <= pred.within)
        case Held():
            held = matching(sim, pred.held)
            return any(sim.held(s) in held for s in ("rl" if pred.arm == "any" else pred.arm))
        case Returned():
            objs = matching(sim, pred.returned)
            return len(objs) >= pred.min_count and all(back_on_table(sim, o) for o in objs)
        case _:
            assert_never(pred)


def matching(sim: Simulation, d: Descriptor) -> list[Body]:
    """The free objects ``d`` speaks of (a name also matches its numbered copies)."""
    return [b for b in sim.bodies.values() if b.role == "object"
            and (d.name is None or b.name == d.name or b.name.rstrip("0123456789") == d.name)
            and (d.shape is None or b.shape == d.shape)
            and (d.kind is None or b.kind == d.kind)]


def within_walls(sim: Simulation, obj: Body, container: Body) -> bool:
    """Whether ``obj``'s centre is within the container's walls, seen from above."""
    cpos, opos = sim.position(container), sim.position(obj)
    sx, sy, _ = container.size
    return bool(abs(opos[0] - cpos[0]) < sx / 2 and abs(opos[1] - cpos[1]) < sy / 2)


def inside(sim: Simulation, obj: Body, container: Body) -> bool:
    """True when ``obj``'s centre lies within the container's walls, no more than
    OVER_RIM over its rim."""
    cz, oz = sim.position(container)[2], sim.position(obj)[2]
    return within_walls(sim, obj, container) \
        and bool(cz - 0.01 < oz < cz + container.size[2] + OVER_RIM)


def inside_all(sim: Simulation, objs: Sequence[Body], container: Body) -> set[str]:
    """The names of those of ``objs`` in the container: inside it
    (:func:`inside`), or within its walls and resting on one that is. A pile of
    three cups standing upright in a 10 cm box has its top cup's centre 5 to 6 cm
    over the rim, nested in the cup below."""
    found = {o.name for o in objs if inside(sim, o, container)}
    grew = True
    while grew:
        grew = False
        for o in objs:
            if o.name in found or not within_walls(sim, o, container):
                continue
            if any(p.getContactPoints(o.id, q.id, physicsClientId=sim.client)
                   for q in objs if q.name in found):
                found.add(o.name)
                grew = True
    return found


ON_TABLE = 0.02  # m: how far an object's centre may be from standing on its table
UPRIGHT = math.radians(20)  # how far from upright it may lean


def table_under(sim: Simulation, xy: Sequence[float] | np.ndarray) -> Table | None:
    """The table whose top is over the point ``xy`` (world), if any."""
    for t in sim.scene.tables:
        c, s = math.cos(t.yaw), math.sin(t.yaw)
        dx, dy = xy[0] - t.center[0], xy[1] - t.center[1]
        if abs(c * dx + s * dy) <= t.size[0] / 2 and abs(-s * dx + c * dy) <= t.size[1] / 2:
            return t
    return None


def back_on_table(sim: Simulation, obj: Body) -> bool:
    """Whether ``obj`` stands upright on the table it started on, held by no hand."""
    start = sim.started.get(obj.name)
    table = None if start is None else table_under(sim, start[:2])
    now = sim.position(obj)
    quat = p.getBasePositionAndOrientation(obj.id, physicsClientId=sim.client)[1]
    up = p.getMatrixFromQuaternion(quat)[8]  # the body's z axis, upwards
    return table is not None and table_under(sim, now[:2]) is table \
        and abs(now[2] - (table.height + obj.size[2] / 2)) <= ON_TABLE \
        and up >= math.cos(UPRIGHT) and all(sim.held(s) is not obj for s in "rl")


def in_drawer(sim: Simulation, obj: Body, drawer: Body) -> bool:
    """Whether ``obj``'s centre is within the drawer's box (up to 5 cm over it)."""
    lo, hi = sim.drawer_box(drawer)
    opos = sim.position(obj)
    return bool(all(lo[i] - 0.005 < opos[i] < hi[i] + 0.05 for i in range(3)))
