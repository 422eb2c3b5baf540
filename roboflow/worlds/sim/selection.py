"""What object selection criteria mean for what the robot sees (issue 18).

The criteria themselves (:mod:`roboflow.procedures.criteria`) say which
properties of a landmark matter, where the object must be relative to other
objects, and which of those that fit to take. Here they are read against the
head camera's detections: sizes, colours and places measured from the point
cloud (:mod:`.perception`), never the simulator's bodies.

- By default a landmark matches by one overall **similarity** (:func:`similarity`).
- A **property** fits when the detection's measure is within its tolerance of
  the landmark's: heights and sides as a fraction of the landmark's (the
  longer side seen from above is the depth, the shorter the width, so an
  object turned a quarter still fits), the footprint as a fraction of its area,
  the colour as a fraction of the largest colour distance; open-topped when
  both are containers or neither is. Its score is 1 less half the worst
  property's share of its tolerance: within tolerance, 0.5 to 1.
- A **relation** of x to y holds when some seen object y (not x) that fits
  y's description, or the landmark y names, stands in it to x:

  - ``on``: x's centre over y's footprint, its foot no more than ``ON_GAP``
    above y's top nor below y's bottom: standing on it, or on a tray's floor
    under its rim (a cup touching the tray's wall makes the camera see the
    tray as tall as the cup: its foot is still within the tray's box);
  - ``in``: y a container, x within its walls, x's foot below its rim;
  - ``near``: their centres within ``within`` m, seen from above;
  - ``left_of``, ``right_of``: x's centre ``SIDE_MARGIN`` further to the
    robot's left (right) than y's, in the robot's frame;
  - ``aligned``: turned alike within ``ALIGNED`` as their shapes allow (a square
    is alike every quarter turn, an oblong every half; a round one is aligned
    with anything).

  A negated relation holds when no such y does.
- A **rank** orders what fits: by distance from the robot, by how far to its
  left or right, by height, or by volume (the box perception measured).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol, assert_never

import numpy as np
import pinocchio as pin

from roboflow.procedures.criteria import Description, Properties, Rank, Relation

from .perception import Detection

ON_GAP = 0.03  # m between x's foot and y's top for x to be on y
SIDE_MARGIN = 0.01  # m further to a side for left_of and right_of
ALIGNED = math.radians(10)


class Looks(Protocol):
    """What a landmark or a description says an object looks like."""

    @property
    def shape(self) -> str: ...
    @property
    def size(self) -> tuple[float, float, float]: ...
    @property
    def color(self) -> tuple[float, float, float]: ...


def similarity(landmark: Looks, seen: Detection) -> float:
    """How alike a detection is to a landmark, from 0 to 1.

    Size counts as much as colour; another shape halves the score, so a loose
    threshold lets other kinds of objects stand in (paper Fig. 4 d-e). A shape
    perception is in doubt of (:attr:`Detection.doubtful`) is either.
    """
    size = np.mean([abs(a - b) / max(a, b, 1e-6) for a, b in zip(landmark.size, seen.size,
                                                                   strict=True)])
    color = np.linalg.norm(np.subtract(landmark.color, seen.color)) / math.sqrt(3)
    score = 0.5 * max(0.0, 1 - float(size)) + 0.5 * max(0.0, 1 - float(color))
    return score * (1.0 if landmark.shape == seen.shape or seen.doubtful else 0.5)


def is_inside(seen: Detection, detections: Sequence[Detection]) -> bool:
    """Whether a detection stands inside a detected container: within its walls,
    its foot below the rim, and smaller than it. (Its foot, not its middle: a
    pile of three cups standing upright in a 10 cm box rises 10 cm over the rim.)"""
    for c in detections:
        if c.role != "container" or c is seen or c.size[0] <= seen.size[0] \
                or c.size[1] <= seen.size[1]:
            continue
        dx, dy = seen.position[0] - c.position[0], seen.position[1] - c.position[1]
        along = dx * math.cos(c.yaw) + dy * math.sin(c.yaw)
        across = -dx * math.sin(c.yaw) + dy * math.cos(c.yaw)
        if abs(along) < c.size[0] / 2 and abs(across) < c.size[1] / 2 \
                and seen.position[2] - seen.size[2] / 2 < c.position[2] + c.size[2] / 2:
            return True
    return False


def _sides(size: Sequence[float]) -> tuple[float, float, float]:
    """(depth, width, height): the longer and the shorter side seen from above."""
    return max(size[0], size[1]), min(size[0], size[1]), size[2]


def property_fit(looks: Looks, seen: Detection, props: Properties) -> float | None:
    """How well ``seen`` fits ``looks`` in the chosen properties (0.5 to 1), or None
    when one of them is out of its tolerance."""
    shares: list[float] = []
    (d0, w0, h0), (d1, w1, h1) = _sides(looks.size), _sides(seen.size)
    measures = {"height": (h0, h1), "width": (w0, w1), "depth": (d0, d1),
                "footprint": (d0 * w0, d1 * w1)}
    for name, (want, got) in measures.items():
        tol = getattr(props, name)
        if tol is None:
            continue
        off = abs(got - want) / max(want, 1e-6)
        if off > tol:
            return None
        shares.append(off / tol)
    if props.color is not None:
        off = float(np.linalg.norm(np.subtract(looks.color, seen.color))) / math.sqrt(3)
        if off > props.color:
            return None
        shares.append(off / props.color)
    if props.open_top and (seen.role == "container") != looks.shape.startswith("open_"):
        return None
    return 1.0 - 0.5 * max(shares, default=0.0)


def _in_robot(base: pin.SE3, d: Detection) -> np.ndarray:
    return np.asarray(base.actInv(np.asarray(d.position, dtype=float)))


def _over(x: Detection, y: Detection) -> bool:
    """Whether x's centre is over y's footprint (y's box, turned by its yaw)."""
    dx, dy = x.position[0] - y.position[0], x.position[1] - y.position[1]
    along = dx * math.cos(y.yaw) + dy * math.sin(y.yaw)
    across = -dx * math.sin(y.yaw) + dy * math.cos(y.yaw)
    return abs(along) <= y.size[0] / 2 and abs(across) <= y.size[1] / 2


def _turned_alike(x: Detection, y: Detection) -> bool:
    periods = [s for s in (x.symmetry, y.symmetry) if s is not None]
    if len(periods) < 2:
        return True  # a round one looks the same turned any way
    period = min(periods)
    off = (x.yaw - y.yaw) % period
    return min(off, period - off) <= ALIGNED


def holds(relation: Relation, x: Detection, y: Detection, base: pin.SE3) -> bool:
    """Whether ``relation`` holds of x to y (not negated: that is :func:`satisfied`)."""
    match relation.relation:
        case "on":
            foot = x.position[2] - x.size[2] / 2
            bottom, top = y.position[2] - y.size[2] / 2, y.position[2] + y.size[2] / 2
            return _over(x, y) and bottom - ON_GAP <= foot <= top + ON_GAP
        case "in":
            return y.role == "container" and is_inside(x, [y])
        case "near":
            return math.dist(x.position[:2], y.position[:2]) <= relation.within
        case "left_of":
            return bool(_in_robot(base, x)[1] > _in_robot(base, y)[1] + SIDE_MARGIN)
        case "right_of":
            return bool(_in_robot(base, x)[1] < _in_robot(base, y)[1] - SIDE_MARGIN)
        case "aligned":
            return _turned_alike(x, y)
        case _:
            assert_never(relation.relation)


Others = Callable[[str | Description], list[Detection]]
"""The seen objects a relation's ``to`` stands for: those fitting a landmark of the
action (by its name) or a description."""


def fit_score(desc: Description, seen: Detection) -> float | None:
    """How well ``seen`` fits a description: by its properties when it chooses any,
    else by the overall similarity; None when it does not fit."""
    if desc.properties is not None and desc.properties.chosen():
        return property_fit(desc, seen, desc.properties)
    score = similarity(desc, seen)
    return score if score >= desc.similarity else None


def described(desc: Description, detections: Sequence[Detection]) -> list[Detection]:
    """The detections that fit a description (:func:`fit_score`)."""
    return [d for d in detections if fit_score(desc, d) is not None]


def described_only(detections: Sequence[Detection]) -> Others:
    """The objects a relation's ``to`` stands for where there are no landmarks to
    name (a Detect): those fitting its description."""
    return lambda to: [] if isinstance(to, str) else described(to, detections)


def satisfied(where: Sequence[Sequence[Relation]], x: Detection, others: Others,
              base: pin.SE3) -> bool:
    """Whether x satisfies one of the conjunctions of ``where`` in full (True for none)."""
    if not where:
        return True

    def one(r: Relation) -> bool:
        found = any(holds(r, x, y, base) for y in others(r.to) if y is not x)
        return found != r.negated

    return any(all(one(r) for r in conj) for conj in where)


def rank_key(rank: Rank, base: pin.SE3) -> Callable[[Detection], float]:
    """A sort key putting the object ``rank`` asks for first."""
    x0, y0 = base.translation[0], base.translation[1]
    keys: dict[str, Callable[[Detection], float]] = {
        "nearest": lambda d: math.hypot(d.position[0] - x0, d.position[1] - y0),
        "farthest": lambda d: -math.hypot(d.position[0] - x0, d.position[1] - y0),
        "leftmost": lambda d: -float(_in_robot(base, d)[1]),
        "rightmost": lambda d: float(_in_robot(base, d)[1]),
        "tallest": lambda d: -d.size[2],
        "shortest": lambda d: d.size[2],
        "largest": lambda d: -float(np.prod(d.size)),
        "smallest": lambda d: float(np.prod(d.size)),
    }
    return keys[rank]


# -- for the teacher: describing what was clicked, proposing what held ------------------

PROPOSED_NEAR = 0.25  # m: the farthest a neighbour is proposed as near
NEAR_STEP = 0.05  # m: a proposed near's distance, rounded up to this


def describe(d: Detection) -> Description:
    """A seen object as a description of it (a Detect's object, a relation's other
    object): its shape, measured size and colour, rounded to what perception tells."""
    return Description(shape=d.shape, size=tuple(max(round(v, 3), 0.001) for v in d.size),
                       color=tuple(min(max(round(c, 3), 0.0), 1.0) for c in d.color))


def proposals(x: Detection, seen: Sequence[Detection], base: pin.SE3,
              names: Mapping[str, str] | None = None) -> list[tuple[Relation, Detection]]:
    """The relations that hold now of x to the other seen objects, to propose to a
    teacher: ``on`` and ``in`` whenever they hold, ``near`` the nearest other within
    :data:`PROPOSED_NEAR` that x is neither on nor in (its distance rounded up).
    The other object is named by its landmark (``names``: detection to landmark)
    when it is one, else described. Side and turn relations hold of too many
    pairs to propose; they are chosen by hand."""
    names = names or {}
    out: list[tuple[Relation, Detection]] = []
    near: tuple[float, Detection] | None = None
    for y in seen:
        if y is x:
            continue
        to: str | Description = names.get(y.name) or describe(y)
        held = [r for r in (Relation(relation="on", to=to), Relation(relation="in", to=to))
                if holds(r, x, y, base)]
        if held:  # on a tray's floor is in it too: both, to keep either
            out.extend((r, y) for r in held)
            continue
        dist = math.dist(x.position[:2], y.position[:2])
        if dist <= PROPOSED_NEAR and (near is None or dist < near[0]):
            near = (dist, y)
    if near is not None:
        dist, y = near
        within = min(math.ceil((dist + 0.01) / NEAR_STEP) * NEAR_STEP, 5.0)
        out.append((Relation(relation="near", to=names.get(y.name) or describe(y),
                             within=round(within, 2)), y))
    return out


def witnesses(where: Sequence[Sequence[Relation]], x: Detection, others: Others,
              base: pin.SE3) -> list[tuple[Relation, Detection]] | None:
    """The relations of the first conjunction of ``where`` that x satisfies, each with
    the object it holds to (none for a negated one): what the editor draws. None
    when x satisfies none."""
    for conj in where:
        shown: list[tuple[Relation, Detection]] = []
        for r in conj:
            y = next((y for y in others(r.to) if y is not x and holds(r, x, y, base)), None)
            if (y is not None) == r.negated:
                break
            if y is not None:
                shown.append((r, y))
        else:
            return shown
    return [] if not where else None
