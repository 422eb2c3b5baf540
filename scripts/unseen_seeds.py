"""Goal rates on seeds the programs were not shown: docs/evaluation.md, Unseen seeds.

Every scenario of ``programs/scenarios/`` that reaches its goal is run again over
seeds 10 to 29 of its scene (``--seeds A..B`` for others), with the same
``vary`` and the default perception noise, by ``roboflow eval`` (one scenarios
file per program, in a temporary folder). Prints, per program and scenario, how
many runs reached the goal, and the reasons of the runs that did not (their
last outcome other than success). ``--extra`` adds the five-cup stacking (the
stacking region widened to hold them).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

from roboflow.evaluation import ScenarioError, seed_range

ROOT = Path(__file__).resolve().parent.parent
SEEDS = "10..29"
FIVE_CUPS = {"name": "five cups", "scene": "stack_cups", "vary": {
    "objects.0.count": 5, "objects.0.min_spacing": 0.13,
    "objects.0.region": {"min": [0.46, -0.32], "max": [0.66, 0.30]}},
    "expect": {"goal": True}}


def _sweep(program: str, scenarios: list[dict[str, Any]], seeds: range, workers: int,
           out: Path, library: Path | None) -> list[dict[str, Any]]:
    runs = [{**{k: v for k, v in s.items() if k != "seed"}, "name": f"{s['name']} @{seed}",
             "seed": seed, "expect": {}} for s in scenarios for seed in seeds]
    path = out / f"{program}.json"
    path.write_text(json.dumps({"scenarios": runs}), encoding="utf-8")
    report = out / f"{program}.report.json"
    subprocess.run([sys.executable, "-m", "roboflow", "eval",
                    str(ROOT / "programs" / f"{program}.json"), "--scenarios", str(path),
                    "--workers", str(workers), "--json", str(report),
                    *(["--library", str(library)] if library else [])],
                   check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs_out: list[dict[str, Any]] = json.loads(report.read_text(encoding="utf-8"))["runs"]
    return runs_out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="*", help="these programs only")
    parser.add_argument("--extra", action="store_true", help="and five cups")
    parser.add_argument("--seeds", default=SEEDS, help=f"A..B (default {SEEDS})")
    parser.add_argument("--library", type=Path, help="the procedure library (default: "
                        "programs/library)")
    args = parser.parse_args()
    try:
        seeds = seed_range(args.seeds)
    except ScenarioError as exc:
        parser.error(str(exc))
    with tempfile.TemporaryDirectory() as tmp:
        for file in sorted((ROOT / "programs" / "scenarios").glob("*.json")):
            program = file.stem
            if args.only and program not in args.only:
                continue
            scenarios = [s for s in json.loads(file.read_text(encoding="utf-8"))["scenarios"]
                         if s.get("expect", {}).get("goal") is True]
            if program == "stack_cups" and args.extra:
                scenarios.append(FIVE_CUPS)
            if not scenarios:
                continue
            runs = _sweep(program, scenarios, seeds, args.workers, Path(tmp), args.library)
            for s in scenarios:
                mine = [r for r in runs if r["name"].rsplit(" @", 1)[0] == s["name"]]
                goal = sum(1 for r in mine if r.get("goal"))
                why = Counter(
                    f"{r['reasons'][-1].get('cause')}: {r['reasons'][-1].get('detail')}"
                    if r.get("reasons") else (r.get("error") or r["result"])
                    for r in mine if not r.get("goal"))
                print(f"{program} | {s['name']} | {goal} / {len(mine)}", flush=True)
                for reason, n in why.most_common():
                    print(f"    {n} x {reason}", flush=True)


if __name__ == "__main__":
    main()
