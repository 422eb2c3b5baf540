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
import html
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from roboflow.evaluation import Scenario, ScenarioError, evaluate, seed_range
from roboflow.evaluation.failures import CLASSES, expected_to_miss
from roboflow.evaluation.report import CSS, bars, failure_chart, wilson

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


def summary(result: dict[str, Any]) -> dict[str, Any]:
    """One row's figures: runs, goals, the runs that stopped where expected (None
    when the scenario expects the goal met), the misses by class, the rate asked."""
    runs = result["runs"]
    expected = bool(runs) and expected_to_miss(runs[0])
    return {"where": f"{result['program']} | {result['case']['scene']} ({result['case']['name']})",
            "n": len(runs), "goal": sum(1 for r in runs if r["goal"]),
            "stopped": sum(1 for r in runs if r["failure"] is not None) if expected else None,
            "classes": Counter(r["failure"]["class"] for r in runs if r.get("failure")),
            "aim": GOAL.get(result["program"], 0.95), "wall": result["wall"]}


def row(result: dict[str, Any]) -> str:
    f = summary(result)
    program, place = f["where"].split(" | ", 1)
    where = f"`{program}` | {place}"
    wall = f"{f['wall'] / 60:.1f} min"
    why = ", ".join(f"{k} {f['classes'][k]}" for k in CLASSES if f["classes"][k])
    if f["stopped"] is not None:
        return (f"| {where} | expected to stop: {f['stopped']} of {f['n']} stopped | – | "
                f"{why} | {wall} |")
    lo, hi = wilson(f["goal"], f["n"])
    mark = "" if f["goal"] / max(f["n"], 1) >= f["aim"] else f" (below {f['aim']:.0%})"
    return (f"| {where} | {f['goal']} / {f['n']}{mark} | {lo:.0%} – {hi:.0%} | "
            f"{why or '–'} | {wall} |")


def page(results: list[dict[str, Any]], heading: str) -> str:
    """The table as an HTML page: a bar of goal rate per program and scene (green
    at the rate asked, amber below it, grey where the program is expected to
    stop) and a bar per failure class, over the rows not expected to stop."""
    rows, misses = [], Counter[str]()
    for result in results:
        f = summary(result)
        n = max(f["n"], 1)
        if f["stopped"] is not None:
            rows.append((f["where"], f["stopped"] / n, "#8a94a6",
                         f"expected to stop: {f['stopped']} of {f['n']}"))
            continue
        lo, hi = wilson(f["goal"], f["n"])
        rows.append((f["where"], f["goal"] / n,
                     "#2e9d5a" if f["goal"] / n >= f["aim"] else "#d68910",
                     f"{f['goal']} of {f['n']} ({lo:.0%} – {hi:.0%})"))
        misses.update(f["classes"])
    e = html.escape
    return (f"<!doctype html><html lang=en><meta charset=utf-8>"
            f"<title>RoboFlow robustness</title><style>{CSS}</style>"
            f"<h1>Robustness: where each program stops working</h1><p>{e(heading)}</p>"
            f"<h2>Goal reached, per program and scene</h2>"
            f"{bars(rows, 'goal rate per program and scene')}"
            f"<h2>Runs that missed, by failure class</h2>"
            f"<p>Not counted: the rows where the program is expected to stop.</p>"
            f"{failure_chart({k: misses[k] for k in CLASSES})}</html>\n")


def heading(seeds: range, total: float) -> str:
    return (f"Seeds {seeds.start} to {seeds.stop - 1} of each scene, default perception "
            f"noise, 2 workers; {total / 60:.0f} min in all.")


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
    return (heading(seeds, total) + "\n\n" + head
            + "\n".join(row(r) for r in results) + "\n\n**Every run that missed:**\n\n"
            + ("\n".join(misses) if misses else "none") + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0..49", help="A..B (default 0..49)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="*", help="these programs only")
    parser.add_argument("--print", action="store_true",
                        help="print the table; leave docs/robustness.md as it is")
    parser.add_argument("--html", type=Path, metavar="FILE",
                        help="also write the table's charts as an HTML page to FILE")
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
    total = time.perf_counter() - t0
    text = table(results, seeds, total)
    if args.html:
        args.html.parent.mkdir(parents=True, exist_ok=True)
        args.html.write_text(page(results, heading(seeds, total)), encoding="utf-8")
        print(f"wrote {args.html}")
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
