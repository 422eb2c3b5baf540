"""Benchmark of `roboflow fuzz` (issue 19): simulated runs needed to find a failing
scenario, against random search in the same run and budget.

For blocks_into_box on `blocks` and put_block_in_drawer on `drawer`:

- fuzz: the coverage-guided search, from ``--repeats`` search seeds;
- random seeds: the scene's own variation, seeds 1, 2, 3, ... in turn (what a
  seed sweep with `roboflow eval` does);
- random variations: every knob fuzz has (the same space, faults included)
  drawn at random for each run, no guidance, from ``--repeats`` seeds. This
  says what the guidance buys beyond the wider space.

Each search stops at its first failing run or at ``--budget`` runs (then
counted as the budget, and marked "none"). Goal: fuzz needs >= 3x fewer runs
than random seeds (medians). Run with `make bench-fuzz` or
`.venv/bin/python bench/fuzz.py` (about 10 to 20 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import random
import statistics
import time
from collections.abc import Callable
from pathlib import Path

from report import Row, print_table  # bench/report.py

from roboflow.evaluation.fuzz import Fuzzer, RunMany, failed, knobs, local_runner
from roboflow.worlds.sim.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
CASES = [("blocks_into_box", "blocks"), ("put_block_in_drawer", "drawer")]


def until_failure(fz: Fuzzer, make: Callable[[int], dict], budget: int) -> int | None:  # type: ignore[type-arg]
    """Runs of variations ``make(0)``, ``make(1)``, ... (two at a time) until one
    fails: how many, or None within the budget."""
    i = 0
    while i < budget:
        batch = [make(i + k) for k in range(min(fz.batch, budget - i))]
        records = fz.run_variations(batch)
        for k, record in enumerate(records):
            if failed(record):
                return i + k + 1
        i += len(batch)
    return None


def figure(found: list[int | None], budget: int) -> tuple[float, str]:
    runs = [budget if f is None else f for f in found]
    med = statistics.median(runs)
    shown = ", ".join("none" if f is None else str(f) for f in found)
    return med, f"{med:g} ({shown})"


def case(run: RunMany, name: str, scene_name: str, args: argparse.Namespace) -> list[Row]:
    """The three searches on one program and scene, as rows."""
    program = ROOT / "programs" / f"{name}.json"
    library = ROOT / "programs" / "library"
    scene = load_scene(scene_name)

    def fuzzer(rng_seed: int) -> Fuzzer:
        return Fuzzer(program, library, scene, run, rng_seed=rng_seed, batch=args.workers)

    guided = []
    for r in range(args.repeats):
        fz = fuzzer(r)
        guided.append(fz.runs if fz.search(args.budget) is not None else None)
    seeds = [until_failure(fuzzer(0), lambda i: {"seed": i + 1}, args.budget)]
    table = knobs(scene)
    blind = []
    for r in range(args.repeats):
        rng = random.Random(1000 + r)
        blind.append(until_failure(fuzzer(0), lambda i, rng=rng: {
            "seed": rng.randrange(2**31 - 1),
            **{k.name: k.draw(rng, False) for k in table}}, args.budget))
    g, g_text = figure(guided, args.budget)
    s, s_text = figure(seeds, args.budget)
    b, b_text = figure(blind, args.budget)
    lower = "" if seeds[0] is not None else " at least"
    return [(f"{name} on {scene_name}: runs to a failure, fuzz", g_text, "", None),
            ("  random seeds", s_text, "", None),
            ("  random variations (fuzz's knobs, no guidance)", b_text, "", None),
            (f"  random seeds / fuzz{lower}", f"{s / g:.1f}x", ">= 3x", s / g >= 3),
            ("  random variations / fuzz", f"{b / g:.1f}x", "", None)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    rows: list[Row] = []
    t0 = time.perf_counter()
    with local_runner(args.workers) as run:
        for name, scene_name in CASES:
            rows += case(run, name, scene_name, args)
    rows.append((f"wall time (budget {args.budget}, {args.workers} workers)",
                 f"{time.perf_counter() - t0:.0f} s", "", None))
    print_table(rows)


if __name__ == "__main__":
    main()
