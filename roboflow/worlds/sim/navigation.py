"""Navigate: plan a collision-free path for the base and drive it under physics.

The map is an occupancy grid of the scene's known static geometry (walls,
tables, cabinets, known obstacles), inflated by the base's half width. A* finds
a path, line-of-sight shortcuts smooth it, and the omnidirectional base drives
it segment by segment under physics. If the base stops making progress (an
obstacle the map did not know), the blockage is marked on the map and the path
is planned once more; a second blockage, or no path, is ``failed``. The map
remembers the blockages found (``Simulation.blockages``), so a later Navigate
plans around them: trying again after a failure can find another way.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .bullet import p
from .simulation import Simulation

RESOLUTION = 0.05  # m per cell
INFLATION = 0.36  # m: the base's half width and a margin
BLOCKAGE_RADIUS = 0.2  # m: what a blockage the base ran into marks on the map
ARRIVED = 0.03  # m
ARRIVED_YAW = 0.05  # rad

Cell = tuple[int, int]


class Grid:
    """An occupancy grid over the scene's floor."""

    def __init__(self, sim: Simulation) -> None:
        fx, fy = sim.scene.floor
        self.origin = np.array([-fx / 2, -fy / 2])
        self.shape = (int(fx / RESOLUTION), int(fy / RESOLUTION))
        self.occupied = np.zeros(self.shape, dtype=bool)
        known = {o.name for o in sim.scene.obstacles if o.known}
        for body in sim.bodies.values():
            if body.role in ("wall", "table", "drawer") or (body.role == "obstacle"
                                                             and body.name in known):
                lo, hi = p.getAABB(body.id, -1, physicsClientId=sim.client)
                if body.role == "drawer":  # and the drawer itself, as far as it opens
                    dlo, dhi = p.getAABB(body.id, 0, physicsClientId=sim.client)
                    lo, hi = np.minimum(lo, dlo), np.maximum(hi, dhi)
                self.mark_box(lo[:2], hi[:2])
        for centre in sim.blockages:
            self.mark_disc(centre, BLOCKAGE_RADIUS, update=False)
        self.free = ~self.inflate(self.occupied)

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
            self.free = ~self.inflate(self.occupied)

    @staticmethod
    def inflate(occ: np.ndarray) -> np.ndarray:
        r = int(math.ceil(INFLATION / RESOLUTION))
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
    """Waypoints from start to goal (both x, y), or None if there is no way."""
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


def _drive(sim: Simulation, waypoints: Sequence[tuple[float, float]], yaw: float) -> bool:
    """Drive through the waypoints, turning towards ``yaw`` along the way."""
    robot = sim.robot
    x0, y0, yaw0 = robot.base_pose()
    total = sum(math.dist(a, b) for a, b in zip([(x0, y0), *waypoints], waypoints,
                                                 strict=False)) or 1.0
    dyaw = math.atan2(math.sin(yaw - yaw0), math.cos(yaw - yaw0))
    done = 0.0
    prev = (x0, y0)
    for wx, wy in waypoints:
        done += math.dist(prev, (wx, wy))
        prev = (wx, wy)
        target_yaw = yaw0 + dyaw * min(done / total, 1.0)
        duration = robot.command_base(wx, wy, target_yaw)

        def arrived(wx: float = wx, wy: float = wy, ty: float = target_yaw) -> bool:
            x, y, cy = robot.base_pose()
            return (math.hypot(x - wx, y - wy) < ARRIVED
                    and abs(math.atan2(math.sin(ty - cy), math.cos(ty - cy))) < ARRIVED_YAW)

        if not sim.run_until(arrived, duration * 1.5 + 1.0):
            return False
    return True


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


def navigate(sim: Simulation, x: float, y: float, yaw: float) -> str | None:
    """Plan and drive to (x, y, yaw), with one replan after a blockage; None when
    there, else why not."""
    grid = Grid(sim)
    for attempt in range(2):
        bx, by, _ = sim.robot.base_pose()
        path = plan_path(grid, (bx, by), (x, y))
        if path is None:
            return (f"no path from ({bx:.2f}, {by:.2f}) to ({x:.2f}, {y:.2f})"
                    + (" around what blocked the way" if attempt else ""))
        if _drive(sim, path, yaw):
            return None
        # Mark what stopped us, 0.55 m further along the path, on this map and on
        # the map's memory for later plans.
        cx, cy, _ = sim.robot.base_pose()
        blocked = along([(bx, by), *path], (cx, cy), 0.55)
        grid.mark_disc(blocked, BLOCKAGE_RADIUS)
        sim.blockages.append(blocked)
        sim.robot.command_base(cx, cy, sim.robot.base_yaw_unwrapped())
    cx, cy, _ = sim.robot.base_pose()
    return f"blocked at ({cx:.2f}, {cy:.2f}) on the way to ({x:.2f}, {y:.2f}), twice"
