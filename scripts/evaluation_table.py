"""Reproduce the evaluation table of docs/evaluation.md (the paper's Sec. IV).

Runs every sample program that has a scenarios file (programs/scenarios/) over
its scenarios with `roboflow eval`'s machinery, and writes the table of program
x scenario (result, goal, steps, simulated time) between the markers of
docs/evaluation.md. Deterministic: the same files give the same table.

    .venv/bin/python scripts/evaluation_table.py [--workers 2] [--check]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from roboflow.evaluation import evaluate, load_scenarios

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "evaluation.md"
BEGIN, END = "<!-- table: scripts/evaluation_table.py -->", "<!-- end of table -->"


def table(workers: int) -> str:
    lines = ["| program | scenario | scene, seed | result | goal | steps | sim time (s) | "
             "as expected |", "|---|---|---|---|---|---:|---:|---|"]
    totals = [0, 0]
    for path in sorted((ROOT / "programs" / "scenarios").glob("*.json")):
        program = ROOT / "programs" / f"{path.stem}.json"
        report = evaluate(program, load_scenarios(path), ROOT / "programs" / "library",
                          workers=workers)
        for r in report["runs"]:
            goal = {True: "yes", False: "no", None: "-"}[r["goal"]]
            lines.append(f"| {path.stem} | {r['name']} | {r['scene']}, {r['seed']} | "
                         f"{r['result']} | {goal} | {r['steps']} | {r['sim_time']:.1f} | "
                         f"{'yes' if r['met'] else 'NO'} |")
            totals[0] += 1
            totals[1] += bool(r["met"])
        taken, total = report["branches_taken"]
        print(f"{path.stem}: {len(report['runs'])} scenarios, {report['met']} as expected, "
              f"branches {taken}/{total}", file=sys.stderr)
    lines.append("")
    lines.append(f"{totals[1]} of {totals[0]} runs as expected.")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--check", action="store_true",
                        help="only say whether docs/evaluation.md is up to date (exit 1 if not)")
    args = parser.parse_args()
    text = DOC.read_text(encoding="utf-8")
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    new = text[:start] + "\n" + table(args.workers) + "\n" + text[end:]
    if args.check:
        return 0 if new == text else 1
    DOC.write_text(new, encoding="utf-8")
    print(f"wrote {DOC}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
