"""Benchmark of the simulated PR2, measured in one run against a baseline.

- Real-time factor (simulated seconds per wall second) of blocks_into_box on the
  `blocks` scene, headless. Goal >= 20x.
- That run's wall time divided by the wall time of bare stepSimulation for the
  same number of physics steps in the same scene, measured in the same run (how
  close we are to the physics limit). Goal <= 1.2.
- One perception pass (render 320x240, sensor noise, point cloud, segmentation,
  descriptors), against the render alone in the same run. Goal < 30 ms.
- IK median and 95th percentile, seeded as demonstrations seed it and unseeded.
- Arm planning time per motion (median < 100 ms, p95 < 500 ms) over runs of
  blocks_into_box, stack_cups and adaptive_grasp, and how many motions needed
  RRT-Connect; beside it, in the same run, the straight joint-space line the arm
  took before planning (no checks), with its real-time factor.

Run with `make bench` or `.venv/bin/python bench/sim.py [--seeds 1 2 3]`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from report import Row, print_table  # bench/report.py

from roboflow.lang import Machine, read_document
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library
from roboflow.worlds.sim import arm_plan, motion
from roboflow.worlds.sim.bullet import p
from roboflow.worlds.sim.kinematics import ArmKinematics
from roboflow.worlds.sim.perception import render
from roboflow.worlds.sim.world import SimWorld

ROOT = Path(__file__).resolve().parent.parent


def program_run(seed: int, library: Library, *, timed: bool = False
                ) -> tuple[float, float, int, bool, float]:
    """(wall seconds, sim seconds, physics steps, goal, seconds inside stepSimulation)
    of blocks_into_box. Only a ``timed`` run times each stepSimulation call (the
    timer itself costs about 1% of the run, so the wall time of such a run is not
    used); otherwise the last figure is 0."""
    program = read_document(ROOT / "programs" / "blocks_into_box.json").program
    inside = 0.0
    step = p.stepSimulation

    def timed_step(**kwargs: int) -> None:
        nonlocal inside
        t = time.perf_counter()
        step(**kwargs)
        inside += time.perf_counter() - t

    t0 = time.perf_counter()
    if timed:
        p.stepSimulation = timed_step
    try:
        with SimWorld("blocks", seed=seed, library=library) as world:
            result = Machine(program, REGISTRY, world, final_fields=world.final_fields).run()
            steps = world.sim.steps
    finally:
        p.stepSimulation = step
    wall = time.perf_counter() - t0
    return wall, float(result.extra["sim_time"]), steps, bool(result.extra.get("goal")), inside


PLANNED = (("blocks_into_box", "blocks"), ("stack_cups", "stack_cups"),
           ("adaptive_grasp", "cup_grasp"))


def straight(checker: object, arm: object, start: np.ndarray, goal: np.ndarray,
             budget: float = 0.0) -> motion.Path:
    """The straight joint-space line, unchecked: how the arm moved before planning."""
    return motion.Path([np.asarray(start, dtype=float), np.asarray(goal, dtype=float)])


def planning(seeds: list[int], library: Library, plan: object) -> tuple[list[float], int, float]:
    """Over runs of the PLANNED programs: each motion's planning time (ms), how many
    took RRT-Connect, and the real-time factor of the runs, with ``plan`` as the
    planner (motion.plan_path, or :func:`straight`)."""
    times: list[float] = []
    planned = 0
    sim_total = wall_total = 0.0

    def timed_plan(*args: object, **kwargs: object) -> object:
        nonlocal planned
        t = time.perf_counter()
        found = plan(*args, **kwargs)  # type: ignore[operator]
        times.append((time.perf_counter() - t) * 1e3)
        planned += isinstance(found, motion.Path) and found.planned
        return found

    before = arm_plan.plan_path
    arm_plan.plan_path = timed_plan  # type: ignore[assignment]
    try:
        for name, scene in PLANNED:
            program = read_document(ROOT / "programs" / f"{name}.json").program
            for seed in seeds:
                t0 = time.perf_counter()
                with SimWorld(scene, seed=seed, library=library) as world:
                    result = Machine(program, REGISTRY, world,
                                     final_fields=world.final_fields).run()
                wall_total += time.perf_counter() - t0
                sim_total += float(result.extra["sim_time"])
    finally:
        arm_plan.plan_path = before
    return times, planned, sim_total / wall_total


def bare_stepping(seed: int, steps: int) -> float:
    """Wall seconds of scene construction plus `steps` bare stepSimulation calls."""
    t0 = time.perf_counter()
    with SimWorld("blocks", seed=seed) as world:
        client = world.sim.client
        for _ in range(steps - world.sim.steps):
            p.stepSimulation(physicsClientId=client)
    return time.perf_counter() - t0


def perception_ms(repeats: int) -> tuple[list[float], list[float]]:
    """The times of whole perception passes and of the render alone, interleaved."""
    with SimWorld("blocks", seed=1) as world:
        world.look_at({"pan": 0.0, "tilt": 0.6})
        passes, renders = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            world.camera.look()
            t1 = time.perf_counter()
            render(world.sim)
            t2 = time.perf_counter()
            passes.append((t1 - t0) * 1e3)
            renders.append((t2 - t1) * 1e3)
    return passes, renders


def ik_ms(n: int, seeded: bool) -> list[float]:
    arm = ArmKinematics("r", 0.2)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        theta = rng.uniform(arm.lower, arm.upper)
        target = arm.fk(theta)
        seed = np.clip(theta + rng.normal(0, 0.2, 7), arm.lower, arm.upper) if seeded else None
        t0 = time.perf_counter()
        arm.ik(target, seed)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--ik", type=int, default=500, help="IK problems")
    parser.add_argument("--repeats", type=int, default=3,
                        help="runs of each side per seed (the fastest counts)")
    args = parser.parse_args()
    library = Library.load(ROOT / "programs" / "library")

    rtfs, ratios, overheads = [], [], []
    for seed in args.seeds:
        # The run is deterministic, so both sides are measured the same number of
        # times, interleaved, and the fastest of each is kept (this machine is noisy).
        runs, bares = [], []
        for _ in range(args.repeats):
            runs.append(program_run(seed, library))
            bares.append(bare_stepping(seed, runs[-1][2]))
        wall, sim_time, steps, goal, _ = min(runs)
        bare = min(bares)
        inside = program_run(seed, library, timed=True)[4]
        rtfs.append(sim_time / wall)
        ratios.append(wall / bare)
        overheads.append(wall / inside)
        print(f"seed {seed}: {sim_time:.1f} s simulated in {wall:.2f} s wall ({steps} physics "
              f"steps, {inside:.2f} s of them inside stepSimulation; bare stepping of the "
              f"resting scene {bare:.2f} s), goal {goal}")
    plan_times, rrt, plan_rtf = planning(args.seeds, library, motion.plan_path)
    line_times, _, line_rtf = planning(args.seeds, library, straight)
    percep, renders = perception_ms(20)
    seeded, unseeded = ik_ms(args.ik, True), ik_ms(args.ik // 5, False)

    def pct(xs: list[float], q: float) -> float:
        return float(np.percentile(xs, q))

    rows: list[Row] = [
        ("real-time factor (median)", f"{statistics.median(rtfs):.1f}x", ">= 20x",
         statistics.median(rtfs) >= 20),
        ("wall / bare stepSimulation (median)", f"{statistics.median(ratios):.2f}", "<= 1.2",
         statistics.median(ratios) <= 1.2),
        ("wall / the run's own stepSimulation time", f"{statistics.median(overheads):.2f}", "",
         None),
        ("render alone 320x240 (median)", f"{statistics.median(renders):.1f} ms", "baseline",
         None),
        ("perception pass 320x240 (median)", f"{statistics.median(percep):.1f} ms", "< 30 ms",
         statistics.median(percep) < 30),
        ("perception pass / render",
         f"{statistics.median(percep) / statistics.median(renders):.2f}",
         "", None),
        ("IK seeded: median / p95", f"{pct(seeded, 50):.3f} / {pct(seeded, 95):.3f} ms",
         "median < 1 ms", pct(seeded, 50) < 1),
        ("IK unseeded: median / p95", f"{pct(unseeded, 50):.3f} / {pct(unseeded, 95):.3f} ms",
         "", None),
        (f"arm planning per motion ({len(plan_times)}, {rrt} by RRT-Connect): median / p95",
         f"{pct(plan_times, 50):.1f} / {pct(plan_times, 95):.1f} ms",
         "< 100 / < 500 ms", pct(plan_times, 50) < 100 and pct(plan_times, 95) < 500),
        (f"straight joint line per motion ({len(line_times)}): median / p95",
         f"{pct(line_times, 50):.3f} / {pct(line_times, 95):.3f} ms", "baseline", None),
        ("real-time factor, planned / straight line (3 programs)",
         f"{plan_rtf:.1f}x / {line_rtf:.1f}x", ">= 20x", plan_rtf >= 20),
    ]
    print_table(rows)


if __name__ == "__main__":
    main()
