"""Benchmark of `roboflow verify` (issue 19), measured in one run.

- States explored per second, on a generated program of ``--nodes`` nodes (1,000)
  in one graph with four ``int[0..10]`` variables: Ops of one and of four
  outcomes, Sets (a constant, a copy, one more under a Test that keeps it in
  range) and Tests, every output wired to a node drawn at random, every node
  pointed at. Goal: its whole state space, the built-in checks and four
  properties, in < 10 s.
- Every sample program in programs/ with three properties (two of its own when it
  keeps them in its metadata, else generic ones): each < 1 s.

Prints figures against the goals. Run with `make bench` or
`.venv/bin/python bench/verify.py`.
"""

from __future__ import annotations

import argparse
import json
import random
import time
from pathlib import Path

from report import Row, print_table  # bench/report.py

from roboflow.lang import check_file, parse, parse_property, verify
from roboflow.procedures import REGISTRY

ROOT = Path(__file__).resolve().parent.parent
VARS = ("a", "b", "c", "d")
GENERIC = ["eventually end", "never failure before Manipulate", "always {true}"]


def generated(n: int, seed: int = 1) -> str:
    """A valid program of ``n`` nodes with four int[0..10] variables (see above)."""
    rng = random.Random(seed)
    kinds = ["Op"] + [rng.choice(["Op", "Op", "Set", "Set", "Test", "Test"])
                      for _ in range(n - 3)] + ["Success", "Failure"]
    ids = [f"n{i}" for i in range(n)]
    outs = []
    for k in kinds:
        if k == "Op":
            outs.append(4 if rng.random() < 0.3 else 1)
        else:
            outs.append({"Set": 1, "Test": 2}.get(k, 0))
    slots = [[rng.choice(ids) for _ in range(m)] for m in outs]
    # every node but the entry pointed at: node j by a slot of node j-1's, or another
    free = [(i, o) for i, s in enumerate(slots) for o in range(len(s))]
    rng.shuffle(free)
    for j in range(1, n):
        pick = next(((i, o) for i, o in free if i != j), None)
        if pick is None:
            break
        slots[pick[0]][pick[1]] = ids[j]
        free.remove(pick)
    lines = [f"  var {v}: int[0..10] = 0" for v in VARS]
    for i, (k, s) in enumerate(zip(kinds, slots, strict=True)):
        x, y = rng.sample(VARS, 2)
        match k:
            case "Op" if len(s) == 4:
                lines.append(f'  {ids[i]} -> Op(Manipulate(action="act{i % 7}"), [{", ".join(s)}])')
            case "Op":
                lines.append(f'  {ids[i]} -> Op(LookAt(pose="p{i % 5}"), [{s[0]}])')
            case "Set":
                expr = rng.choice([str(rng.randint(0, 10)), y, f"{x} + 1"])
                if expr == f"{x} + 1":  # kept within range by a Test in front of it
                    lines.append(f"  {ids[i]} -> Test({x} < 10, {ids[i]}_inc, {s[0]})")
                    lines.append(f"  {ids[i]}_inc -> Set({x}, {x} + 1, {s[0]})")
                else:
                    lines.append(f"  {ids[i]} -> Set({x}, {expr}, {s[0]})")
            case "Test":
                lines.append(f"  {ids[i]} -> Test({x} < {y}, {s[0]}, {s[1]})")
            case _:
                lines.append(f"  {ids[i]} -> {k}")
    return "main {\n" + "\n".join(lines) + "\n}\n"


def machine_speed() -> float:
    """Seconds for a fixed pure-Python workload (3 million dictionary inserts): the
    baseline measured in the same run, as this machine's speed varies by 1.5x
    from one minute to the next."""
    t0 = time.perf_counter()
    d = {}
    for i in range(3_000_000):
        d[i * 7] = i
    return time.perf_counter() - t0


def props(texts: list[str]) -> list:  # type: ignore[type-arg]
    return [parse_property(t, list(REGISTRY)) for t in texts]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=1000)
    args = ap.parse_args()
    rows: list[Row] = []
    program = parse(generated(args.nodes))
    big = props(["eventually end", "never {a > b} before success",
                 "Manipulate precedes failure", "always {c <= 10}"])
    before = machine_speed()
    t0 = time.perf_counter()
    report = verify(program, REGISTRY, big, max_states=5_000_000)
    seconds = time.perf_counter() - t0
    base = (before + machine_speed()) / 2
    rows.append((f"generated {args.nodes}-node program, 4 int[0..10]: states",
                 f"{report.states:,}", "", None))
    rows.append(("  its steps explored", f"{report.transitions:,}", "", None))
    rows.append(("  states explored per second", f"{report.states / seconds:,.0f}", "", None))
    rows.append(("  whole space, 4 checks and 4 properties", f"{seconds:.2f} s", "< 10 s",
                 seconds < 10 and report.complete))
    rows.append(("  baseline: 3 million dict inserts, same run", f"{base:.2f} s", "", None))
    rows.append(("  verify / baseline", f"{seconds / base:.1f}x", "", None))
    worst = 0.0
    for path in sorted((ROOT / "programs").glob("*.json")):
        checked = check_file(path, REGISTRY)
        assert checked.program is not None
        kept = json.loads(path.read_text())["metadata"].get("properties", [])
        texts = (kept + GENERIC)[:3]
        t0 = time.perf_counter()
        verify(checked.program, REGISTRY, props(texts))
        took = time.perf_counter() - t0
        worst = max(worst, took)
        rows.append((f"  {path.stem} (3 properties)", f"{took * 1000:.1f} ms", "< 1 s", took < 1))
    rows.insert(6, ("every sample program, 3 properties each: the slowest",
                    f"{worst * 1000:.1f} ms", "< 1 s", worst < 1))
    print_table(rows)


if __name__ == "__main__":
    main()
