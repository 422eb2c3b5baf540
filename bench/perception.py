"""Point-cloud perception (roboflow/worlds/sim/cloud.py) scored against the
simulator's truth, and timed against the render alone in the same run.

For each scene and seed the head looks at the first table (or the first
object), one RGB-D view goes through the sensor model and the cloud pipeline,
and every cluster is paired with the body most of its pixels show (the
segmentation mask is used here, to score, and nowhere in perception). Figures:

- precision: clusters that are an object, a container or a drawer's handle
  (the rest are pieces of furniture or walls) over all clusters;
- recall: objects and containers with at least MIN_VISIBLE pixels in view that
  a cluster shows (an object standing on another is the pile's);
- median position and size errors of single objects, and the yaw error of
  objects whose footprint is not square;
- the time of a perception pass: render, noise, cloud, segmentation and
  descriptors, against the render alone.

Run with `.venv/bin/python bench/perception.py [--seeds 20] [--first-seed 0] [--scenes a,b]
[--wide] [--noise default]`: `--first-seed 20` scores seeds no test uses, `--wide` wider
variations of the scenes than they ship with.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from report import Row, print_table  # bench/report.py

from roboflow.worlds.sim import cloud
from roboflow.worlds.sim.bodies import HANDLE_LINK
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.perception import render
from roboflow.worlds.sim.scene import Scene, list_scenes, load_scene, vary_scene
from roboflow.worlds.sim.sensor import SensorModel
from roboflow.worlds.sim.world import SimWorld

MIN_VISIBLE = 100  # pixels of an object in view for it to count


@dataclass
class Score:
    clusters: int = 0
    true_clusters: int = 0
    duplicates: int = 0  # clusters of an object another cluster already shows
    objects: int = 0
    found: int = 0
    position: list[float] = field(default_factory=list)
    size: list[float] = field(default_factory=list)
    yaw: list[float] = field(default_factory=list)
    render_ms: list[float] = field(default_factory=list)
    pass_ms: list[float] = field(default_factory=list)
    missed: list[str] = field(default_factory=list)

    def add(self, other: Score) -> None:
        for name, value in vars(other).items():
            setattr(self, name, getattr(self, name) + value)


def _yaw(sim: Any, body: int) -> float:
    _, quat = p.getBasePositionAndOrientation(body, physicsClientId=sim.client)
    return float(p.getEulerFromQuaternion(quat)[2])


def look(world: SimWorld) -> bool:
    scene = world.scene
    if scene.tables:
        t = scene.tables[0]
        target = [t.center[0], t.center[1], t.height]
    elif world.sim.bodies:
        objects = [b for b in world.sim.bodies.values() if b.role in ("object", "container")]
        if not objects:
            return False
        target = list(world.sim.position(objects[0]))
    else:
        return False
    world.look_at({"target": target})
    return True


def score(scene: str | Scene, seed: int, model: SensorModel) -> Score:
    out = Score()
    with SimWorld(scene, seed) as world:
        if not look(world):
            return out
        sim = world.sim
        world.camera.sensor = model
        t0 = time.perf_counter()
        world.camera.look()  # the robot's own perception pass
        t1 = time.perf_counter()
        frame = render(sim)  # the same view, for the truth of its mask
        t2 = time.perf_counter()
        seen = world.camera.last
        assert seen is not None
        out.pass_ms.append((t1 - t0) * 1e3)
        out.render_ms.append((t2 - t1) * 1e3)
        base = sim.base_transform()
        bodies = {b.id: b for b in sim.bodies.values()}
        counts = np.bincount(frame.mask.ravel() + 1, minlength=max(bodies) + 2)
        things = [b for b in bodies.values() if b.role in ("object", "container")]
        lower: dict[int, int] = {}  # an object standing on another -> the one below
        for a in things:
            for b in things:
                pa, pb = sim.position(a), sim.position(b)
                if a is not b and a.role == b.role == "object" \
                        and abs(pa[0] - pb[0]) < b.size[0] / 2 \
                        and abs(pa[1] - pb[1]) < b.size[1] / 2 and pa[2] > pb[2] + 0.01:
                    lower[a.id] = b.id
        shown: dict[int, cloud.Cluster] = {}
        for c in seen.clusters:
            out.clusters += 1
            ids = frame.mask[c.mask]
            ids = ids[ids >= 0]
            if not len(ids):
                continue
            body = int(np.bincount(ids).argmax())
            while body in lower:
                body = lower[body]
            if c.handle:  # a handle is true when it shows a drawer's handle link
                links = frame.link[c.mask] if frame.link is not None else np.array([])
                out.true_clusters += bool(body in bodies and bodies[body].role == "drawer"
                                          and len(links) and np.median(links) == HANDLE_LINK)
                continue
            if body in bodies and bodies[body].role in ("object", "container"):
                out.true_clusters += 1
                if body in shown:
                    out.duplicates += 1
                    out.missed.append(f"twice: {getattr(scene, 'name', scene)}/{seed}/"
                                      f"{bodies[body].name}")
                shown.setdefault(body, c)
        for b in things:
            if b.id in lower or counts[b.id + 1] < MIN_VISIBLE:
                continue
            out.objects += 1
            c = shown.get(b.id)
            if c is None:
                out.missed.append(f"{getattr(scene, 'name', scene)}/{seed}/{b.name}")
                continue
            out.found += 1
            if any(v == b.id for v in lower.values()):
                continue  # a pile: its box is the pile's, not this object's
            centre = base.act(np.array(c.centre))
            truth = sim.position(b)
            out.position.append(float(np.linalg.norm(centre - truth)))
            dims = sorted(b.size[:2], reverse=True)
            out.size.append(float(np.mean(np.abs(np.subtract(
                [c.size[0], c.size[1], c.size[2]], [dims[0], dims[1], b.size[2]])))))
            if b.shape == "box" and abs(b.size[0] - b.size[1]) > 0.2 * max(b.size[:2]):
                long = 0 if b.size[0] >= b.size[1] else 1
                truth_yaw = _yaw(sim, b.id) + (0.0 if long == 0 else math.pi / 2)
                seen_yaw = c.yaw + math.atan2(base.rotation[1, 0], base.rotation[0, 0])
                d = (seen_yaw - truth_yaw + math.pi / 2) % math.pi - math.pi / 2
                out.yaw.append(abs(math.degrees(d)))
    return out


WIDE: dict[str, dict[str, Any]] = {
    "blocks": {"objects.0.count": 6, "objects.0.region": {"min": [0.47, -0.05], "max": [0.75, 0.5]},
               "objects.0.jitter": {"color": 0.12, "size": 0.3, "yaw": math.pi}},
    "stack_cups": {"objects.0.count": 5,
                   "objects.0.region": {"min": [0.47, -0.45], "max": [0.7, 0.45]},
                   "objects.0.jitter": {"color": 0.1, "size": 0.25, "yaw": math.pi}},
    "bottle": {"objects.0.region": {"min": [0.5, -0.3], "max": [0.7, 0.5]},
               "objects.0.jitter": {"color": 0.1, "size": 0.25, "yaw": math.pi}},
}
"""Wider variations than the scenes ship with (``--wide``): more objects, over more
of the table, with more varied sizes, colours and turns; for figures on cases
perception was not tuned on."""


def median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--scenes", default=",".join(list_scenes()))
    parser.add_argument("--first-seed", type=int, default=0,
                        help="score seeds from this one on (20: seeds no test uses)")
    parser.add_argument("--noise", default="default", help="default, none, or a factor")
    parser.add_argument("--wide", action="store_true",
                        help="wider variations of the scenes than they ship with (WIDE)")
    args = parser.parse_args()
    model = SensorModel.parse(args.noise)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    total = Score()
    rows: list[Row] = []
    for scene in args.scenes.split(","):
        s = Score()
        variant: str | Scene = vary_scene(load_scene(scene), WIDE[scene]) \
            if args.wide and scene in WIDE else scene
        for seed in seeds:
            s.add(score(variant, seed, model))
        total.add(s)
        if s.objects or s.clusters:
            rows.append((f"{scene}: found/objects, true/clusters, twice",
                         f"{s.found}/{s.objects}, {s.true_clusters}/{s.clusters}, "
                         f"{s.duplicates}", "", None))
    # no shipped scene has an oblong object turned at random: one, for the yaw
    oblong = vary_scene(load_scene("blocks"), {"objects.0.size": [0.12, 0.04, 0.05],
                                               "objects.0.count": 1,
                                               "objects.0.jitter.yaw": math.pi})
    turned = Score()
    for seed in seeds:
        turned.add(score(oblong, seed, model))
    total.yaw = turned.yaw
    precision = total.true_clusters / max(1, total.clusters)
    recall = total.found / max(1, total.objects)
    pos, size = median(total.position) * 100, median(total.size) * 100
    rows += [
        ("precision (all scenes)", f"{precision:.3f}", ">= 0.98", precision >= 0.98),
        ("recall (all scenes)", f"{recall:.3f}", ">= 0.98", recall >= 0.98),
        ("objects seen as two clusters", f"{total.duplicates}", "0", total.duplicates == 0),
        ("median position error", f"{pos:.2f} cm", "<= 1 cm", pos <= 1.0),
        ("median size error", f"{size:.2f} cm", "<= 1.5 cm", size <= 1.5),
        (f"yaw error, median / max ({len(total.yaw)} oblong blocks turned at random)",
         f"{median(total.yaw):.1f} / {max(total.yaw, default=float('nan')):.1f} deg",
         "<= 10 deg", (max(total.yaw) <= 10) if total.yaw else None),
        ("render alone, median", f"{median(total.render_ms):.1f} ms", "baseline", None),
        ("perception pass, median", f"{median(total.pass_ms):.1f} ms", "< 30 ms",
         median(total.pass_ms) < 30),
    ]
    print_table(rows)
    if total.missed:
        print("missed:", ", ".join(total.missed[:20]))


if __name__ == "__main__":
    main()
