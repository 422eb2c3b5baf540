"""The robustness table: docs/robustness.md, re-made by ``make robustness``.

Every sample program runs over seeds 0 to 49 of each scene its scenarios file
uses, with the default perception noise, on both cores (``roboflow eval``'s
evaluation, in process). A scene's case is the file's scenario on it that
changes nothing (no ``vary``, no ``set``), else its first scenario. Where that
scenario expects the goal unmet (a corridor closed by crates), the program is
expected to stop there: the row says so and its runs are not counted as
failures. For every other row: the goal rate with its 95 % Wilson interval,
the runs that missed by failure class (:mod:`roboflow.evaluation.failures`),
and the wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from roboflow.evaluation import Scenario, ScenarioError, evaluate, seed_range
from roboflow.evaluation.failures import CLASSES, expected_to_miss
from roboflow.evaluation.report import wilson

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "robustness.md"
BEGIN, END = "<!-- robustness:begin -->", "<!-- robustness:end -->"
GOAL = {"stack_cups": 0.90}  # the goal rate asked of each program (default 0.95)


def cases(file: Path) -> list[dict[str, Any]]:
    """One scenario per scene of a scenarios file: the one that changes nothing,
    else the first."""
    scenarios = json.loads(file.read_text(encoding="utf-8"))["scenarios"]
    chosen: dict[str, dict[str, Any]] = {}
    for s in scenarios:
        plain = not s.get("vary") and not s.get("set")
        if s["scene"] not in chosen or (plain and (chosen[s["scene"]].get("vary")
                                                   or chosen[s["scene"]].get("set"))):
            chosen[s["scene"]] = s
    return list(chosen.values())


def run(program: str, case: dict[str, Any], seeds: range, workers: int) -> dict[str, Any]:
    scenarios = [Scenario.model_validate({**{k: v for k, v in case.items() if k != "seed"},
                                          "name": f"{case['name']} @{seed}", "seed": seed})
                 for seed in seeds]
    t0 = time.perf_counter()
    report = evaluate(ROOT / "programs" / f"{program}.json", scenarios,
                      ROOT / "programs" / "library", workers=workers)
    return {"program": program, "case": case, "runs": report["runs"],
            "wall": time.perf_counter() - t0}


def row(result: dict[str, Any]) -> str:
    runs, case = result["runs"], result["case"]
    n = len(runs)
    goal = sum(1 for r in runs if r["goal"])
    classes = Counter(r["failure"]["class"] for r in runs if r.get("failure"))
    where = f"`{result['program']}` | {case['scene']} ({case['name']})"
    wall = f"{result['wall'] / 60:.1f} min"
    if runs and expected_to_miss(runs[0]):
        stopped = sum(1 for r in runs if r["failure"] is not None)
        why = ", ".join(f"{k} {classes[k]}" for k in CLASSES if classes[k])
        return (f"| {where} | expected to stop: {stopped} of {n} stopped | – | {why} | {wall} |")
    lo, hi = wilson(goal, n)
    aim = GOAL.get(result["program"], 0.95)
    mark = "" if goal / max(n, 1) >= aim else f" (below {aim:.0%})"
    why = ", ".join(f"{k} {classes[k]}" for k in CLASSES if classes[k]) or "–"
    return (f"| {where} | {goal} / {n}{mark} | {lo:.0%} – {hi:.0%} | {why} | {wall} |")


def table(results: list[dict[str, Any]], seeds: range, total: float) -> str:
    head = ("| program | scene (scenario) | goal reached | 95 % interval (Wilson) | "
            "missed, by class | wall time |\n|---|---|---|---|---|---|\n")
    misses = [f"- `{r['program']}`, {r['case']['scene']}, seed {run['seed']}: "
              f"{run['failure']['class']}: "
              + (f"{run['failure']['node']} {run['failure']['outcome']}: "
                 if run['failure'].get('node') else "")
              + run["failure"]["detail"]
              for r in results for run in r["runs"]
              if run.get("failure") and not expected_to_miss(run)]
    return (f"Seeds {seeds.start} to {seeds.stop - 1} of each scene, default perception "
            f"noise, 2 workers; {total / 60:.0f} min in all.\n\n" + head
            + "\n".join(row(r) for r in results) + "\n\n**Every run that missed:**\n\n"
            + ("\n".join(misses) if misses else "none") + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0..49", help="A..B (default 0..49)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="*", help="these programs only")
    parser.add_argument("--print", action="store_true",
                        help="print the table; leave docs/robustness.md as it is")
    args = parser.parse_args()
    try:
        seeds = seed_range(args.seeds)
    except ScenarioError as exc:
        parser.error(str(exc))
    t0 = time.perf_counter()
    results = []
    for file in sorted((ROOT / "programs" / "scenarios").glob("*.json")):
        if args.only and file.stem not in args.only:
            continue
        for case in cases(file):
            result = run(file.stem, case, seeds, args.workers)
            results.append(result)
            print(row(result), flush=True)
    text = table(results, seeds, time.perf_counter() - t0)
    if args.print:
        print(text)
        return
    doc = DOC.read_text(encoding="utf-8")
    if BEGIN not in doc or END not in doc:
        sys.exit(f"{DOC}: the markers {BEGIN} and {END} are missing")
    before, rest = doc.split(BEGIN, 1)
    _, after = rest.split(END, 1)
    DOC.write_text(f"{before}{BEGIN}\n{text}{END}{after}", encoding="utf-8")
    print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
