"""A reference interpreter written from spec sections 4 and 7.2 directly.

It walks the AST with each rule written out as the spec states it, on states
``(n, Γ, σ)`` whose frames are ``(G, n_s, n_f, ρ)`` with ρ a dict, and shares
nothing with :class:`roboflow.lang.Machine` but the AST and the world: no
compiled tables, no compiled expressions (it evaluates each expression by
walking it, with its own evaluator below). The tests run both on the same
programs and compare the traces record by record.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from roboflow.lang import (
    Binary,
    BoolType,
    Call,
    EnumType,
    Expr,
    Failure,
    Graph,
    IntType,
    Lit,
    Op,
    Operation,
    OpSite,
    Program,
    Registry,
    Set,
    Success,
    Test,
    Type,
    Unary,
    Value,
    Var,
    VarRef,
    World,
)

TOP, BOTTOM = "⊤", "⊥"


@dataclass
class Frame:
    graph: Graph
    n_s: str
    n_f: str
    rho: dict[str, Value]


def value_of(e: Expr, rho: dict[str, Value]) -> Value:
    """[[e]]ρ."""
    if isinstance(e, Lit):
        return e.value
    if isinstance(e, Var):
        return rho[e.name]
    if isinstance(e, Unary):
        v = value_of(e.operand, rho)
        return (not v) if e.op == "not" else -v  # type: ignore[operator]
    assert isinstance(e, Binary)
    a, b = value_of(e.left, rho), value_of(e.right, rho)
    table: dict[str, Any] = {
        "+": lambda: a + b, "-": lambda: a - b,  # type: ignore[operator]
        "==": lambda: a == b, "!=": lambda: a != b,
        "<": lambda: a < b, "<=": lambda: a <= b,  # type: ignore[operator]
        ">": lambda: a > b, ">=": lambda: a >= b,  # type: ignore[operator]
        "and": lambda: bool(a) and bool(b), "or": lambda: bool(a) or bool(b),
    }
    return table[e.op]()  # type: ignore[no-any-return]


def within(v: Value, t: Type) -> bool:
    """v is within the type of x (only an int range can be left at run time)."""
    if isinstance(t, IntType):
        return t.lo <= v <= t.hi  # type: ignore[operator]
    return isinstance(t, BoolType | EnumType)


def init(g: Graph) -> dict[str, Value]:
    """init(G): each local at its initial value."""
    return {v.name: v.init for v in g.locals}


def run(program: Program, registry: Registry, world: World, config: Any = None, *,
        max_steps: int = 100_000, max_depth: int = 256) -> list[dict[str, Any]]:
    """The trace of spec 6 and 7.5, as records, then the final record (``result``,
    ``steps``; ``error`` only says that there was one)."""
    main = program.graphs[0]
    n: str = main.nodes[0][0]
    stack = [Frame(main, TOP, BOTTOM, init(main))]
    records: list[dict[str, Any]] = []
    steps = 0
    while n not in (TOP, BOTTOM):
        if steps >= max_steps:
            return [*records, {"result": "error", "steps": steps, "error": "max_steps"}]
        head = stack[0]
        g, rho = head.graph, head.rho
        node = g.node(n)
        record: dict[str, Any] = {"step": steps + 1, "graph": g.id, "node": n}
        if isinstance(node, Op):  # op: o' = o[ρ], [[o']](σ, ns) = (σ', n')
            bound = {k: rho[v.name] for k, v in node.operation.params.items()
                     if isinstance(v, VarRef)}
            o = Operation(node.operation.type, {**node.operation.params, **bound})
            outcomes = registry[o.type].outcomes
            config, outcome = world.perform(OpSite(g.id, n, o, outcomes, f"{g.id}.{n}"), config)
            record |= {"rule": "op", "outcome": str(outcome)}
            if bound:
                record["params"] = {k: v for k, v in o.params.items()}
            record["depth"] = len(stack)
            n = str(node.successors[outcomes.index(outcome)])
        elif isinstance(node, Call):  # call: each vi = [[ei]]ρ within the type of xi
            callee = program.graph(node.graph)
            new = init(callee)
            for e, param in zip(node.args, callee.params, strict=True):
                v = value_of(e, rho)
                if not within(v, param.type):
                    return [*records, {"result": "error", "steps": steps, "error": "range"}]
                new[param.name] = v
            if len(stack) >= max_depth:
                return [*records, {"result": "error", "steps": steps, "error": "max_depth"}]
            record |= {"rule": "call", "depth": len(stack)}
            stack.insert(0, Frame(callee, str(node.on_success), str(node.on_failure), new))
            n = callee.nodes[0][0]
        elif isinstance(node, Success):  # success: (n_s, Γ, σ); the callee's ρ dropped
            record |= {"rule": "success", "depth": len(stack)}
            n = stack.pop(0).n_s
        elif isinstance(node, Failure):  # failure: (n_f, Γ, σ)
            record |= {"rule": "failure", "depth": len(stack)}
            n = stack.pop(0).n_f
        elif isinstance(node, Set):  # set: ρ[x ↦ v], v within the type of x
            v = value_of(node.expr, rho)
            t = next(x.type for x in g.variables() if x.name == node.var)
            if not within(v, t):
                return [*records, {"result": "error", "steps": steps, "error": "range"}]
            rho[node.var] = v
            record |= {"rule": "set", "var": node.var, "value": v, "depth": len(stack)}
            n = str(node.next)
        else:  # test: n_t if [[e]]ρ = true, n_f' if false
            assert isinstance(node, Test)
            truth = value_of(node.expr, rho)
            record |= {"rule": "test", "outcome": "true" if truth else "false",
                       "depth": len(stack)}
            n = str(node.on_true if truth else node.on_false)
        steps += 1
        records.append(record)
    return [*records, {"result": "success" if n == TOP else "failure", "steps": steps}]
