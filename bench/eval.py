"""Benchmark of roboflow eval: the speed-up from 1 to 2 workers on the same scenarios.

Runs blocks_into_box over a range of seeds of the blocks scene with one worker
process, then with two, in the same run, and prints both wall times and their
ratio (the machine has 2 cores: the ideal is 2x). Each pass starts its own
worker processes, as a user's `roboflow eval` does.

Run with `make bench` or `.venv/bin/python bench/eval.py [--seeds 1..8]`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from report import Row, print_table  # bench/report.py

from roboflow.evaluation import evaluate, seed_scenarios

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", default="1..8", help="seeds of the blocks scene (A..B)")
    parser.add_argument("--program", default=str(ROOT / "programs" / "blocks_into_box.json"))
    parser.add_argument("--scene", default="blocks")
    args = parser.parse_args()
    scenarios = seed_scenarios(args.scene, args.seeds)
    library = ROOT / "programs" / "library"
    walls = {}
    for workers in (1, 2):
        report = evaluate(Path(args.program), scenarios, library, workers=workers)
        assert report["results"]["error"] == 0, report["runs"]
        walls[workers] = report["wall_time"]
        print(f"{workers} worker{'s' if workers > 1 else ''}: {len(scenarios)} runs, "
              f"{report['sim_time']:.0f} s simulated in {report['wall_time']:.2f} s wall "
              f"(the runs themselves: {report['run_wall_time']:.2f} s)")
    speedup = walls[1] / walls[2]
    rows: list[Row] = [
        ("wall time, 1 worker", f"{walls[1]:.2f} s", "", None),
        ("wall time, 2 workers", f"{walls[2]:.2f} s", "", None),
        ("speed-up 1 -> 2 workers", f"{speedup:.2f}x", f"> 1.5x on {os.cpu_count()} cores",
         speedup > 1.5),
    ]
    print_table(rows)


if __name__ == "__main__":
    main()
