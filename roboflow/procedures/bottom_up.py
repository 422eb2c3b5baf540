"""Bottom-up programming (paper Sec. III-D.2): the default program of one
demonstrated run.

The demonstrated procedures run in sequence; if any of them does not succeed the
program fails, and after the last one it succeeds. It is the starting point the
user then adds loops and branches to.
"""

from __future__ import annotations

from collections.abc import Sequence

from roboflow.lang import Failure, Graph, Op, Operation, Program, Registry, Success


def default_program(operations: Sequence[Operation], registry: Registry,
                    graph: str = "main") -> Program:
    """``s1 .. sn`` in sequence: each one's first (success) outcome leads to the next
    (the last to ``done``), every other outcome to ``fail``."""
    if not operations:
        raise ValueError("a demonstrated run needs at least one procedure")
    nodes: list[tuple[str, Op | Success | Failure]] = []
    for i, op in enumerate(operations):
        outcomes = registry[op.type].outcomes
        nxt = f"s{i + 2}" if i + 1 < len(operations) else "done"
        nodes.append((f"s{i + 1}", Op(op, (nxt, *(["fail"] * (len(outcomes) - 1))))))
    nodes.append(("done", Success()))
    if any(len(registry[op.type].outcomes) > 1 for op in operations):
        nodes.append(("fail", Failure()))
    return Program((Graph(graph, tuple(nodes)),))
