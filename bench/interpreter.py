"""Benchmark of the dry-world interpreter against py_trees, measured in one run.

- Steps per second on a 10-node loop for 2,000,000 steps, (a) untraced and (b) with
  the JSON Lines trace written to /dev/null.
- py_trees ticking an equivalent sequence of 10 behaviours that always succeed:
  behaviour updates per second (one update is the work of one of our steps).
- Parse and validation time of a generated 1,000-node program.
- Language version 2: a loop that counts with a Set and a Test (2 steps a turn),
  untraced and traced, against py_trees ticking a Sequence of two behaviours that
  count on its blackboard the same way (one increments a blackboard variable,
  one checks it), in the same run.

Goals (issue 2): untraced >= 1,000,000 steps/s and >= 10x py_trees; traced
>= 200,000 steps/s; parse and validation < 20 ms each. Goals (issue 17): the
counting loop untraced >= 1,000,000 steps/s and >= 10x py_trees' blackboard
counter. Prints figures and ratios.
Run with `make bench` or `.venv/bin/python bench/interpreter.py`.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import py_trees
from report import Row, print_table  # bench/report.py

from roboflow.lang import JsonLinesTrace, Machine, Program, parse, print_program, validate
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld


def loop_program(n: int = 10) -> str:
    """A cycle of n Op nodes; the last, a Navigate, leaves the loop on `failed`, which
    the dry world never answers unscripted, so the loop runs until max_steps."""
    nodes = [f"n{i} -> Op(LookAt(pan=0.0, tilt=0.5), [n{i + 1}])" for i in range(n - 1)]
    nodes.append(f"n{n - 1} -> Op(Navigate(location=\"home\"), [n0, done])")
    return "main {\n  " + "\n  ".join(nodes) + "\n  done -> Success\n}\n"


def big_program(n: int = 1000) -> str:
    """A valid program of n nodes: a chain of Manipulate/Navigate/LookAt with back edges."""
    lines = []
    for i in range(n - 2):
        nxt = f"n{i + 1}" if i + 1 < n - 2 else "ok"
        if i % 3 == 0:
            lines.append(f"n{i} -> Op(Manipulate(action=\"a{i}\", similarity=0.7), "
                         f"[{nxt}, n{max(i - 1, 0)}, ko, ko])")
        elif i % 3 == 1:
            lines.append(f"n{i} -> Op(Navigate(location=\"l{i}\"), [{nxt}, ko])")
        else:
            lines.append(f"n{i} -> Op(LookAt(pan=0.1, tilt=0.2), [{nxt}])")
    lines += ["ok -> Success", "ko -> Failure"]
    return "main {\n  " + "\n  ".join(lines) + "\n}\n"


COUNTER = """
main {
  var i: int[0..1000000000] = 0
  inc  -> Set(i, i + 1, more)
  more -> Test(i < 1000000000, inc, look)
  look -> Op(LookAt(pan=0.0, tilt=0.5), [done])
  done -> Success
}
"""
"""The version 2 loop: it counts until max_steps stops it."""


class _Increment(py_trees.behaviour.Behaviour):  # type: ignore[misc]
    def __init__(self) -> None:
        super().__init__(name="increment")
        self.board = self.attach_blackboard_client(name="counter")
        self.board.register_key(key="i", access=py_trees.common.Access.WRITE)

    def update(self) -> py_trees.common.Status:
        self.board.i = self.board.i + 1
        return py_trees.common.Status.SUCCESS


class _Below(py_trees.behaviour.Behaviour):  # type: ignore[misc]
    def __init__(self, limit: int) -> None:
        super().__init__(name="below")
        self.limit = limit
        self.board = self.attach_blackboard_client(name="check")
        self.board.register_key(key="i", access=py_trees.common.Access.READ)

    def update(self) -> py_trees.common.Status:
        ok = self.board.i < self.limit
        return py_trees.common.Status.SUCCESS if ok else py_trees.common.Status.FAILURE


def py_trees_counter_updates_per_second(ticks: int) -> float:
    """Behaviour updates per second of a Sequence of an increment and a check on the
    blackboard: one update does what one of our Set or Test steps does."""
    py_trees.blackboard.Blackboard.clear()
    writer = py_trees.blackboard.Client(name="init")
    writer.register_key(key="i", access=py_trees.common.Access.WRITE)
    writer.i = 0
    root = py_trees.composites.Sequence(name="count", memory=False,
                                        children=[_Increment(), _Below(10**9)])
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    t0 = time.perf_counter()
    for _ in range(ticks):
        tree.tick()
    elapsed = time.perf_counter() - t0
    assert writer.i == ticks and root.status == py_trees.common.Status.SUCCESS
    return ticks * 2 / elapsed


def best_of(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def run_interpreter(program: Program, steps: int, traced: bool) -> float:
    """Seconds for `steps` steps of the loop (the run ends at max_steps)."""
    with open("/dev/null", "w") as sink:
        observers = [JsonLinesTrace(sink)] if traced else []
        machine = Machine(program, REGISTRY, DryWorld(), max_steps=steps, observers=observers)
        t0 = time.perf_counter()
        result = machine.run()
        elapsed = time.perf_counter() - t0
    assert result.steps == steps and result.result == "error"
    return elapsed


def py_trees_updates_per_second(ticks: int) -> float:
    """Behaviour updates per second of a 10-child Sequence of Success behaviours."""
    root = py_trees.composites.Sequence(name="seq", memory=False, children=[
        py_trees.behaviours.Success(name=f"b{i}") for i in range(10)])
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    t0 = time.perf_counter()
    for _ in range(ticks):
        tree.tick()
    elapsed = time.perf_counter() - t0
    assert root.status == py_trees.common.Status.SUCCESS
    return ticks * 10 / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=2_000_000)
    parser.add_argument("--ticks", type=int, default=20_000, help="py_trees ticks")
    parser.add_argument("--repeats", type=int, default=3, help="best of N")
    args = parser.parse_args()

    loop = parse(loop_program())
    untraced = min(run_interpreter(loop, args.steps, False) for _ in range(args.repeats))
    traced = min(run_interpreter(loop, args.steps, True) for _ in range(args.repeats))
    baseline = max(py_trees_updates_per_second(args.ticks) for _ in range(args.repeats))

    counter = parse(COUNTER)
    counted = min(run_interpreter(counter, args.steps, False) for _ in range(args.repeats))
    counted_traced = min(run_interpreter(counter, args.steps // 4, True)
                         for _ in range(args.repeats))
    board = max(py_trees_counter_updates_per_second(args.ticks) for _ in range(args.repeats))

    text = big_program()
    program = parse(text)
    n_nodes = sum(len(g.nodes) for g in program.graphs)
    assert not any(p.is_error for p in validate(program, REGISTRY))
    parse_t = best_of(lambda: parse(text), 10)
    validate_t = best_of(lambda: validate(program, REGISTRY), 10)
    print_t = best_of(lambda: print_program(program), 10)

    untraced_rate = args.steps / untraced
    traced_rate = args.steps / traced
    rows: list[Row] = [
        ("untraced interpreter", f"{untraced_rate:,.0f} steps/s", ">= 1,000,000",
         untraced_rate >= 1e6),
        ("traced (JSON Lines to /dev/null)", f"{traced_rate:,.0f} steps/s", ">= 200,000",
         traced_rate >= 2e5),
        ("py_trees (10-behaviour sequence)", f"{baseline:,.0f} updates/s", "baseline", None),
        ("untraced / py_trees", f"{untraced_rate / baseline:.1f}x", ">= 10x",
         untraced_rate / baseline >= 10),
        ("traced / py_trees", f"{traced_rate / baseline:.1f}x", "", None),
        (f"parse {n_nodes}-node program", f"{parse_t * 1e3:.2f} ms", "< 20 ms", parse_t < 0.02),
        (f"validate {n_nodes}-node program", f"{validate_t * 1e3:.2f} ms", "< 20 ms",
         validate_t < 0.02),
        (f"print {n_nodes}-node program", f"{print_t * 1e3:.2f} ms", "", None),
        ("v2 counter (Set + Test), untraced", f"{args.steps / counted:,.0f} steps/s",
         ">= 1,000,000", args.steps / counted >= 1e6),
        ("v2 counter, traced", f"{args.steps // 4 / counted_traced:,.0f} steps/s", "", None),
        ("py_trees blackboard counter", f"{board:,.0f} updates/s", "baseline", None),
        ("v2 counter / py_trees counter", f"{args.steps / counted / board:.1f}x", ">= 10x",
         args.steps / counted / board >= 10),
    ]
    print_table(rows)


if __name__ == "__main__":
    main()
