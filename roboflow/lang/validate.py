"""Validity of programs (spec sections 5 and 7.4): every problem in one pass.

Errors make a program invalid (it is not run); warnings do not. The paper's
rules (i)-(v) are E003, E004, E005, E006/E007 and E009. Reachability and call
cycles are computed with networkx on the graph of edges that name real nodes,
so one broken edge (E007) does not hide the other problems.
"""

from __future__ import annotations

from collections import Counter
from typing import assert_never

import networkx as nx

from .model import (
    SET_OUTCOMES,
    TEST_OUTCOMES,
    Call,
    Failure,
    Graph,
    Node,
    Op,
    Program,
    Set,
    Success,
    Test,
    Type,
)
from .operations import CALL_OUTCOMES, Registry
from .problems import Problem
from .validate_state import candidates, state_problems, type_problems
from .values import Params, VarRef

_END = "<end>"  # not an identifier, so never a node id


def validate(program: Program, registry: Registry) -> list[Problem]:
    """Return every problem of ``program``, program-level ones first, then per graph
    in file order, each graph's problems in node order."""
    if not program.graphs:  # the text syntax cannot say this; a built Program can
        return [Problem("E003", "the program has no graph, so no start: add a main graph")]
    problems: list[Problem] = []
    counts = Counter(g.id for g in program.graphs)
    reported: set[str] = set()
    for g in program.graphs:
        if counts[g.id] > 1 and g.id not in reported:
            reported.add(g.id)
            problems.append(Problem(
                "E001",
                f"{counts[g.id]} graphs are named '{g.id}': rename all but one",
                graph=g.id,
            ))
    graph_ids = set(counts)
    # a version 1 program has no state to check: its validation costs what it did
    stateful = program.version == 2
    for i, g in enumerate(program.graphs):
        problems += _graph_problems(g, graph_ids, registry, is_main=(i == 0))
        if stateful:
            problems += state_problems(g, program, registry, is_main=(i == 0))
    problems += _recursion_problems(program)
    return problems


def _graph_problems(
    g: Graph, graph_ids: set[str], registry: Registry, *, is_main: bool
) -> list[Problem]:
    out: list[Problem] = []
    gid = g.id
    if not g.nodes:
        return [Problem("E003", f"graph '{gid}' has no nodes: add a start node", graph=gid)]

    ids = Counter(nid for nid, _ in g.nodes)
    for nid, n in ids.items():
        if n > 1:
            out.append(Problem(
                "E002", f"{n} nodes of graph '{gid}' are named '{nid}': rename all but one",
                graph=gid, node=nid,
            ))
    if not any(isinstance(node, Success) for _, node in g.nodes):
        out.append(Problem(
            "E004", f"graph '{gid}' has no Success node: add one for the task's goal",
            graph=gid,
        ))
    if not any(isinstance(node, Op | Call) for _, node in g.nodes):
        out.append(Problem(
            "E005", f"graph '{gid}' has no Op or Call node: add a procedure for it to run",
            graph=gid,
        ))

    edges: nx.DiGraph[str] = nx.DiGraph()
    edges.add_nodes_from(ids)
    pointed_at: set[str] = set()
    scope = {v.name: v.type for v in reversed(g.variables())}
    for nid, node in g.nodes:
        match node:
            case Op():
                out += _op_problems(gid, nid, node, registry, scope)
            case Call(graph=callee) if callee not in graph_ids:
                out.append(Problem(
                    "E008",
                    f"node '{nid}' calls '{node.graph}', which is no graph of this program "
                    f"and no program beside it: create it or call an existing one",
                    graph=gid, node=nid,
                ))
            case Call() | Set() | Test() | Success() | Failure():
                pass
            case _:
                assert_never(node)
        for i, target in enumerate(node.targets()):
            if target is None:
                out.append(Problem(
                    "E007",
                    f"output '{_output_name(node, i, registry)}' of node '{nid}' is not "
                    f"connected: connect it to a node",
                    graph=gid, node=nid,
                ))
            elif target in ids:
                edges.add_edge(nid, target)
                pointed_at.add(target)
            else:
                out.append(Problem(
                    "E007",
                    f"node '{nid}' continues at '{target}', which is no node of graph "
                    f"'{gid}': connect it to an existing node",
                    graph=gid, node=nid,
                ))

    entry = g.nodes[0][0]
    unpointed = set()
    for nid in ids:
        if nid != entry and nid not in pointed_at:
            unpointed.add(nid)
            out.append(Problem(
                "E009",
                f"no edge leads to node '{nid}': connect an outcome to it or delete it",
                graph=gid, node=nid,
            ))

    reachable = nx.descendants(edges, entry) | {entry}
    for nid in ids:
        if nid not in reachable and nid not in unpointed:
            out.append(Problem(
                "W101",
                f"node '{nid}' can never run: nothing reachable from the start leads to it",
                graph=gid, node=nid,
            ))

    # One reverse search from a sink that every terminal leads to.
    for nid, node in g.nodes:
        match node:
            case Success() | Failure():
                edges.add_edge(nid, _END)
            case Op() | Call() | Set() | Test():
                pass
            case _:
                assert_never(node)
    can_end = nx.ancestors(edges, _END) if _END in edges else set()
    for nid in ids:
        if nid not in can_end:
            out.append(Problem(
                "W102",
                f"a run that reaches node '{nid}' can never end: give it a path to "
                f"Success or Failure",
                graph=gid, node=nid,
            ))

    if is_main:
        successes = {nid for nid, node in g.nodes if isinstance(node, Success)}
        if successes and not (successes & reachable):
            out.append(Problem(
                "W103",
                f"the main graph '{gid}' can never succeed: no Success node is reachable "
                f"from its start",
                graph=gid,
            ))
    return out


def _output_name(node: Node, i: int, registry: Registry) -> str:
    match node:
        case Call():
            return CALL_OUTCOMES[i]
        case Set():
            return SET_OUTCOMES[i]
        case Test():
            return TEST_OUTCOMES[i]
        case Op(operation=o) if o.type in registry and i < len(registry[o.type].outcomes):
            return registry[o.type].outcomes[i]
        case Op() | Success() | Failure():
            return str(i + 1)
    assert_never(node)


def _op_problems(gid: str, nid: str, node: Op, registry: Registry,
                 scope: dict[str, Type]) -> list[Problem]:
    otype = registry.get(node.operation.type)
    if otype is None:
        known = ", ".join(sorted(registry))
        return [Problem(
            "E010",
            f"node '{nid}' uses unknown operation type '{node.operation.type}': "
            f"use one of {known}",
            graph=gid, node=nid,
        )]
    params = node.operation.params
    bound = node.operation.variables()
    if bound:
        # each $x at one value of its type; what a value of x makes invalid is E014
        params = Params({k: _one_value(scope.get(v.name)) if isinstance(v, VarRef) else v
                         for k, v in params.items()})
    out = [
        Problem("E010", f"node '{nid}' ({otype.name}): {msg}", graph=gid, node=nid)
        for msg in otype.check_params(params)
        if not any(f"'{p}'" in msg for p in bound)
    ]
    want, got = len(otype.outcomes), len(node.successors)
    if want != got:
        out.append(Problem(
            "E006",
            f"node '{nid}' ({otype.name}) has {got} successor{'s' * (got != 1)} but "
            f"{otype.name} has {want} outcome{'s' * (want != 1)} "
            f"({', '.join(otype.outcomes)}): give one successor per outcome, in that order",
            graph=gid, node=nid,
        ))
    return out


def _one_value(t: Type | None) -> object:
    """A value of ``t`` to check an operation's other parameters with (None for an
    undeclared variable, E011: whatever it makes of its parameter is not reported)."""
    return None if t is None or type_problems(t) else candidates(t)[0]


def _recursion_problems(program: Program) -> list[Problem]:
    calls: nx.DiGraph[str] = nx.DiGraph()
    first_call: dict[tuple[str, str], str] = {}
    graph_ids = set(program.graph_ids())
    for g in program.graphs:
        calls.add_node(g.id)
        for nid, node in g.nodes:
            match node:
                case Call(graph=callee) if callee in graph_ids:
                    calls.add_edge(g.id, callee)
                    first_call.setdefault((g.id, callee), nid)
                case Op() | Call() | Set() | Test() | Success() | Failure():
                    pass
                case _:
                    assert_never(node)
    order = {gid: i for i, gid in reversed(list(enumerate(program.graph_ids())))}
    out = []
    for component in nx.strongly_connected_components(calls):
        members = sorted(component, key=order.__getitem__)
        head = members[0]
        if len(members) == 1 and not calls.has_edge(head, head):
            continue
        cycle = _cycle_from(calls, head, component)
        path = " -> ".join(cycle)
        out.append(Problem(
            "W104",
            f"graphs call each other in a cycle ({path}): make sure the recursion ends, "
            f"or the run stops at max_depth",
            graph=head, node=first_call[(cycle[0], cycle[1])],
        ))
    out.sort(key=lambda p: order[p.graph or ""])
    return out


def _cycle_from(calls: nx.DiGraph[str], head: str, component: set[str]) -> list[str]:
    """A shortest cycle through ``head`` inside its strongly connected component."""
    if calls.has_edge(head, head):
        return [head, head]
    sub = calls.subgraph(component)
    best: list[str] | None = None
    for pred in sub.predecessors(head):
        path = nx.shortest_path(sub, head, pred)
        if best is None or len(path) < len(best):
            best = path
    assert best is not None
    return [*best, head]
