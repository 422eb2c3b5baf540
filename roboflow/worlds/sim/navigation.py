"""Navigate: plan a collision-free path for the base and drive it under physics.

The map is an occupancy grid of the scene's known static geometry (walls,
tables, cabinets, boxes and bins, known obstacles). A* finds a path on the map inflated by the
base's inscribed radius (half its width), line-of-sight shortcuts smooth it,
and the base's real footprint, a 0.67 m square turned as the base turns along
the way, is checked at every 5 cm of it. Where the square does not fit, the
path is planned again on the map inflated by the circumscribed radius, which
any yaw fits. The omnidirectional base drives the path segment by segment under
physics, sweeping its base laser (``laser.py``) at 20 Hz: what the laser sees
in the way that the map does not know stops the base before it touches it, is
put on the map, and the path is planned again. A base that stops making
progress regardless (something below the laser) marks a blockage ahead. A
second blockage, or no path, is ``failed``. The map remembers what was found
(``Simulation.blockages``), so a later Navigate plans around it.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import laser
from .bullet import p
from .simulation import Simulation

RESOLUTION = 0.05  # m per cell
BASE_HALF = 0.334  # m: half the PR2 base's side (a 0.668 m square)
MARGIN = 0.03  # m kept between the base and what it passes
INSCRIBED = BASE_HALF + MARGIN
CIRCUMSCRIBED = BASE_HALF * math.sqrt(2.0) + MARGIN
BLOCKAGE_RADIUS = 0.2  # m: what a stall marks on the map, ahead of the base
SEEN_RADIUS = 0.05  # m: what each laser hit on something new marks
LOOKAHEAD = 0.5  # m beyond the base's front edge the laser watches the way
KNOWN_NEAR = 0.08  # m: a laser hit this near the map's known things is one of them
FOOTPRINT_STEP = 0.05  # m between the poses whose footprint is checked
ARRIVED = 0.03  # m
ARRIVED_YAW = 0.05  # rad

Cell = tuple[int, int]


class Grid:
    """An occupancy grid over the scene's floor."""

    def __init__(self, sim: Simulation, inflation: float = INSCRIBED) -> None:
        self.inflation = inflation
        fx, fy = sim.scene.floor
        self.origin = np.array([-fx / 2, -fy / 2])
        self.shape = (int(fx / RESOLUTION), int(fy / RESOLUTION))
        self.occupied = np.zeros(self.shape, dtype=bool)
        known = {o.name for o in sim.scene.obstacles if o.known}
        for body in sim.bodies.values():
            if body.role in ("wall", "table", "drawer", "container") or (
                    body.role == "obstacle" and body.name in known):
                lo, hi = p.getAABB(body.id, -1, physicsClientId=sim.client)
                if body.role == "drawer":  # and the drawer itself, as far as it opens
                    dlo, dhi = p.getAABB(body.id, 0, physicsClientId=sim.client)
                    lo, hi = np.minimum(lo, dlo), np.maximum(hi, dhi)
                self.mark_box(lo[:2], hi[:2])
        self.known_near = self.inflate(self.occupied, KNOWN_NEAR)
        """Within KNOWN_NEAR of the map as it was known: what the laser sees there
        is no news (worked out once: the laser is read at 20 Hz)."""
        for x, y, radius in sim.blockages:
            self.mark_disc((x, y), radius, update=False)
        self.free = ~self.inflate(self.occupied, self.inflation)

    def mark_box(self, lo: Sequence[float], hi: Sequence[float]) -> None:
        (i0, j0), (i1, j1) = self.cell(lo), self.cell(hi)
        self.occupied[max(i0, 0):max(i1 + 1, 0), max(j0, 0):max(j1 + 1, 0)] = True

    def mark_disc(self, centre: Sequence[float], radius: float, update: bool = True) -> None:
        ci, cj = self.cell(centre)
        r = int(math.ceil(radius / RESOLUTION))
        for i in range(ci - r, ci + r + 1):
            for j in range(cj - r, cj + r + 1):
                if (i - ci) ** 2 + (j - cj) ** 2 <= r * r and self.inside((i, j)):
                    self.occupied[i, j] = True
        if update:
            self.free = ~self.inflate(self.occupied, self.inflation)

    @staticmethod
    def inflate(occ: np.ndarray, by: float) -> np.ndarray:
        r = int(math.ceil(by / RESOLUTION))
        out = occ.copy()
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                if di * di + dj * dj > r * r:
                    continue
                shifted = np.zeros_like(occ)
                si = slice(max(di, 0), occ.shape[0] + min(di, 0))
                sj = slice(max(dj, 0), occ.shape[1] + min(dj, 0))
                ti = slice(max(-di, 0), occ.shape[0] + min(-di, 0))
                tj = slice(max(-dj, 0), occ.shape[1] + min(-dj, 0))
                shifted[si, sj] = occ[ti, tj]
                out |= shifted
        return out

    def cell(self, xy: Sequence[float]) -> Cell:
        return (int((xy[0] - self.origin[0]) / RESOLUTION),
                int((xy[1] - self.origin[1]) / RESOLUTION))

    def point(self, c: Cell) -> tuple[float, float]:
        return (self.origin[0] + (c[0] + 0.5) * RESOLUTION,
                self.origin[1] + (c[1] + 0.5) * RESOLUTION)

    def inside(self, c: Cell) -> bool:
        return 0 <= c[0] < self.shape[0] and 0 <= c[1] < self.shape[1]

    def passable(self, c: Cell) -> bool:
        return self.inside(c) and bool(self.free[c])

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cells of points (n, 2), clipped to the grid."""
        ij = np.floor((xy - self.origin) / RESOLUTION).astype(int)
        return (np.clip(ij[:, 0], 0, self.shape[0] - 1), np.clip(ij[:, 1], 0, self.shape[1] - 1))

    def footprint_free(self, x: float, y: float, yaw: float) -> bool:
        """Whether the base's square, turned by ``yaw``, covers no occupied cell."""
        half = BASE_HALF + MARGIN
        ticks = np.arange(-half, half + 1e-9, RESOLUTION / 2)
        u, v = np.meshgrid(ticks, ticks)
        c, s = math.cos(yaw), math.sin(yaw)
        xy = np.column_stack([x + c * u.ravel() - s * v.ravel(), y + s * u.ravel() + c * v.ravel()])
        return not bool(self.occupied[self.cells(xy)].any())

    def news(self, hits: np.ndarray) -> np.ndarray:
        """The laser hits that are not near anything the map knew."""
        if not len(hits):
            return hits
        return np.asarray(hits[~self.known_near[self.cells(hits)]])

    def nearest_free(self, c: Cell, limit: int = 12) -> Cell | None:
        """The start or goal itself when free, else the nearest free cell nearby
        (a robot parked close to a table stands inside the inflated margin)."""
        if self.passable(c):
            return c
        for r in range(1, limit + 1):
            ring = [(c[0] + di, c[1] + dj) for di in range(-r, r + 1) for dj in (-r, r)]
            ring += [(c[0] + di, c[1] + dj) for di in (-r, r) for dj in range(-r + 1, r)]
            free = [x for x in ring if self.passable(x)]
            if free:
                return min(free, key=lambda x: (x[0] - c[0]) ** 2 + (x[1] - c[1]) ** 2)
        return None

    def line_free(self, a: Cell, b: Cell) -> bool:
        n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
        return all(self.passable((round(a[0] + (b[0] - a[0]) * t / n),
                                  round(a[1] + (b[1] - a[1]) * t / n))) for t in range(n + 1))

    def astar(self, start: Cell, goal: Cell) -> list[Cell] | None:
        moves = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
                 (1, 1, 1.4142), (1, -1, 1.4142), (-1, 1, 1.4142), (-1, -1, 1.4142)]
        frontier = [(0.0, 0.0, start)]
        came: dict[Cell, Cell | None] = {start: None}
        cost = {start: 0.0}
        while frontier:
            _, g, cur = heapq.heappop(frontier)
            if cur == goal:
                path = [cur]
                while came[path[-1]] is not None:
                    path.append(came[path[-1]])  # type: ignore[arg-type]
                return path[::-1]
            if g > cost[cur]:
                continue
            for di, dj, w in moves:
                nxt = (cur[0] + di, cur[1] + dj)
                if not self.passable(nxt):
                    continue
                ng = g + w
                if ng < cost.get(nxt, math.inf):
                    cost[nxt] = ng
                    came[nxt] = cur
                    h = math.hypot(goal[0] - nxt[0], goal[1] - nxt[1])
                    heapq.heappush(frontier, (ng + h, ng, nxt))
        return None

    def shortcut(self, path: list[Cell]) -> list[Cell]:
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not self.line_free(path[i], path[j]):
                j -= 1
            out.append(path[j])
            i = j
        return out


def plan_path(grid: Grid, start: Sequence[float], goal: Sequence[float]
              ) -> list[tuple[float, float]] | None:
    """Waypoints from start to goal (both x, y) on ``grid``, or None if there is
    no way."""
    s = grid.nearest_free(grid.cell(start))
    g = grid.nearest_free(grid.cell(goal))
    if s is None or g is None:
        return None
    cells = grid.astar(s, g)
    if cells is None:
        return None
    points = [grid.point(c) for c in grid.shortcut(cells)]
    return [*points[1:-1], (float(goal[0]), float(goal[1]))] if len(points) > 1 \
        else [(float(goal[0]), float(goal[1]))]


def _yaws(start: Sequence[float], waypoints: Sequence[tuple[float, float]], yaw0: float,
          yaw: float) -> list[float]:
    """The yaw the base is driven towards at each waypoint: turning from ``yaw0``
    to ``yaw`` in step with the distance covered."""
    total = sum(math.dist(a, b) for a, b in zip([start, *waypoints], waypoints,
                                                 strict=False)) or 1.0
    dyaw = math.atan2(math.sin(yaw - yaw0), math.cos(yaw - yaw0))
    out, done, prev = [], 0.0, start
    for w in waypoints:
        done += math.dist(prev, w)
        prev = w
        out.append(yaw0 + dyaw * min(done / total, 1.0))
    return out


def fits(grid: Grid, start: tuple[float, float, float],
         waypoints: Sequence[tuple[float, float]], yaw: float) -> bool:
    """Whether the base's footprint fits all along the path, turned as it will be,
    checked every FOOTPRINT_STEP (the start and the goal may be tight: the robot
    stands where it stands, and parks close to tables)."""
    x, y, yaw0 = start
    prev, prev_yaw = (x, y), yaw0
    yaws = _yaws((x, y), waypoints, yaw0, yaw)
    for k, (w, wy) in enumerate(zip(waypoints, yaws, strict=True)):
        n = max(1, math.ceil(math.dist(prev, w) / FOOTPRINT_STEP))
        for i in range(1, n + 1):
            t = i / n
            last = k == len(waypoints) - 1 and i == n
            if (k > 0 or i > 1) and not last and not grid.footprint_free(
                    prev[0] + (w[0] - prev[0]) * t, prev[1] + (w[1] - prev[1]) * t,
                    prev_yaw + (wy - prev_yaw) * t):
                return False
        prev, prev_yaw = w, wy
    return True


def _in_the_way(here: tuple[float, float], to: tuple[float, float], hits: np.ndarray
                ) -> np.ndarray:
    """The hits in the corridor the base sweeps from ``here`` towards ``to``, up to
    LOOKAHEAD past its front edge."""
    heading = np.subtract(to, here)
    length = float(np.linalg.norm(heading))
    if length < 1e-6 or not len(hits):
        return hits[:0]
    heading /= length
    rel = hits - np.asarray(here)
    along_ = rel @ heading
    across = np.abs(rel @ np.array([-heading[1], heading[0]]))
    reach = min(length + BASE_HALF, BASE_HALF + LOOKAHEAD)
    return np.asarray(hits[(along_ > 0.0) & (along_ < reach) & (across < INSCRIBED)])


def _drive(sim: Simulation, grid: Grid, waypoints: Sequence[tuple[float, float]], yaw: float
           ) -> np.ndarray | str | None:
    """Drive through the waypoints, turning towards ``yaw`` along the way; None
    when there, else why the base stopped: the laser's hits on something new in
    the way, or "stalled"."""
    robot = sim.robot
    x0, y0, yaw0 = robot.base_pose()
    seen: list[np.ndarray] = []
    for (wx, wy), target_yaw in zip(waypoints, _yaws((x0, y0), waypoints, yaw0, yaw),
                                    strict=True):
        duration = robot.command_base(wx, wy, target_yaw)

        def arrived(wx: float = wx, wy: float = wy, ty: float = target_yaw) -> bool:
            x, y, cy = robot.base_pose()
            ahead = _in_the_way((x, y), (wx, wy), grid.news(laser.scan(sim).hits))
            if len(ahead):
                seen.append(ahead)
                return True
            return (math.hypot(x - wx, y - wy) < ARRIVED
                    and abs(math.atan2(math.sin(ty - cy), math.cos(ty - cy))) < ARRIVED_YAW)

        if not sim.run_until(arrived, duration * 1.5 + 1.0):
            return "stalled"
        if seen:
            return seen[-1]
    return None


def along(polyline: Sequence[Sequence[float]], at: Sequence[float], distance: float
          ) -> tuple[float, float]:
    """The point ``distance`` further along ``polyline`` than its point nearest ``at``."""
    best = (math.inf, 0, 0.0)
    for i, (a, b) in enumerate(zip(polyline, polyline[1:], strict=False)):
        seg = np.subtract(b, a)
        length2 = float(seg @ seg) or 1e-12
        t = min(1.0, max(0.0, float(np.subtract(at, a) @ seg) / length2))
        d = math.dist(at, np.add(a, t * seg))
        if d < best[0]:
            best = (d, i, t)
    _, i, t = best
    point = np.add(polyline[i], t * np.subtract(polyline[i + 1], polyline[i])) \
        if len(polyline) > 1 else np.asarray(polyline[0], dtype=float)
    left = distance
    starts: list[Any] = [point, *polyline[i + 1:]]
    for a, b in zip(starts, polyline[i + 1:], strict=False):
        step = math.dist(a, b)
        if step >= left:
            p_ = np.add(a, np.subtract(b, a) * (left / step))
            return float(p_[0]), float(p_[1])
        left -= step
    end = polyline[-1]
    return float(end[0]), float(end[1])


def _plan(sim: Simulation, grid: Grid, goal: tuple[float, float, float]
          ) -> list[tuple[float, float]] | None:
    """A path the base's footprint fits along: on ``grid`` (inflated by the
    inscribed radius), else on the map inflated by the circumscribed one."""
    start = sim.robot.base_pose()
    path = plan_path(grid, start[:2], goal[:2])
    if path is not None and fits(grid, start, path, goal[2]):
        return path
    wide = Grid(sim, CIRCUMSCRIBED)
    wide.occupied |= grid.occupied
    wide.free = ~wide.inflate(wide.occupied, CIRCUMSCRIBED)
    return plan_path(wide, start[:2], goal[:2])


def navigate(sim: Simulation, x: float, y: float, yaw: float) -> str | None:
    """Plan and drive to (x, y, yaw), with one replan after a blockage; None when
    there, else why not."""
    grid = Grid(sim)
    for attempt in range(2):
        bx, by, _ = sim.robot.base_pose()
        path = _plan(sim, grid, (x, y, yaw))
        if path is None:
            return (f"no path from ({bx:.2f}, {by:.2f}) to ({x:.2f}, {y:.2f})"
                    + (" around what blocked the way" if attempt else ""))
        blocked = _drive(sim, grid, path, yaw)
        if blocked is None:
            return None
        cx, cy, _ = sim.robot.base_pose()
        sim.robot.command_base(cx, cy, sim.robot.base_yaw_unwrapped())
        sim.settle(0.5)  # come to a stop
        if not isinstance(blocked, str):  # what the laser saw in the way: on the map
            marks = [(float(hx), float(hy), SEEN_RADIUS) for hx, hy in blocked]
        else:  # it stalled on something the laser does not see: mark the way ahead
            ax, ay = along([(bx, by), *path], (cx, cy), 0.55)
            marks = [(ax, ay, BLOCKAGE_RADIUS)]
        for mx, my, radius in marks:
            grid.mark_disc((mx, my), radius, update=False)
        grid.free = ~grid.inflate(grid.occupied, grid.inflation)
        sim.blockages.extend(marks)
    cx, cy, _ = sim.robot.base_pose()
    return f"blocked at ({cx:.2f}, {cy:.2f}) on the way to ({x:.2f}, {y:.2f}), twice"
