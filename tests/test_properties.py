"""Property tests: random programs never crash the validator or the interpreter,
traces are well formed, and both syntaxes round-trip."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from roboflow.lang import (
    Call,
    Document,
    Failure,
    Graph,
    JsonLinesTrace,
    Machine,
    Node,
    Op,
    Operation,
    Program,
    Success,
    TraceRecorder,
    dump_document,
    has_errors,
    load_document,
    parse,
    print_program,
    validate,
)
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

IDS = st.sampled_from(["a", "b", "c", "d", "e", "main", "sub", "x_1", "Op", "Success"])
OPS = [
    Operation("LookAt", {"pan": 0.0, "tilt": 0.3}),
    Operation("LookAt", {"pose": "table"}),
    Operation("Navigate", {"location": "t1"}),
    Operation("Manipulate", {"action": "pick", "similarity": 0.5}),
]

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6)
    | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3)
    | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=6,
)


@st.composite
def any_node(draw: st.DrawFn) -> Node:
    kind = draw(st.sampled_from(["Op", "Call", "Success", "Failure"]))
    if kind == "Op":
        otype = draw(st.sampled_from(["LookAt", "Navigate", "Manipulate", "Grasp"]))
        params = draw(st.dictionaries(IDS, json_values, max_size=3))
        return Op(Operation(otype, params), tuple(draw(st.lists(IDS, max_size=5))))
    if kind == "Call":
        return Call(draw(IDS), draw(IDS), draw(IDS))
    return Success() if kind == "Success" else Failure()


any_program = st.builds(
    lambda graphs: Program(tuple(graphs)),
    st.lists(
        st.builds(lambda gid, nodes: Graph(gid, tuple(nodes)), IDS,
                  st.lists(st.tuples(IDS, any_node()), max_size=6)),
        max_size=4,
    ),
)


@st.composite
def valid_program(draw: st.DrawFn) -> Program:
    """Programs built to pass validation (possibly with warnings)."""
    n_graphs = draw(st.integers(1, 3))
    gids = [f"g{i}" for i in range(n_graphs)]
    graphs = []
    for gid in gids:
        n = draw(st.integers(2, 7))
        nids = [f"n{i}" for i in range(n)]
        kinds = ["Op"] + [draw(st.sampled_from(["Op", "Op", "Call", "Success", "Failure"]))
                          for _ in range(n - 2)] + ["Success"]
        if n_graphs == 1:
            kinds = ["Op" if k == "Call" else k for k in kinds]
        targets = st.sampled_from(nids)
        slots: list[list[str]] = []
        ops: list[Operation | None] = []
        for k in kinds:
            op = draw(st.sampled_from(OPS)) if k == "Op" else None
            ops.append(op)
            if op is not None:
                slots.append([draw(targets) for _ in REGISTRY[op.type].outcomes])
            elif k == "Call":
                slots.append([draw(targets), draw(targets)])
            else:
                slots.append([])
        # give every node but the entry an incoming edge where a slot is free to take it
        owners = [i for i, k in enumerate(kinds) if k in ("Op", "Call")]
        for j in range(1, n):
            if not any(nids[j] in s for s in slots):
                i = draw(st.sampled_from(owners))
                slots[i][draw(st.integers(0, len(slots[i]) - 1))] = nids[j]
        nodes: list[tuple[str, Node]] = []
        for nid, k, op, s in zip(nids, kinds, ops, slots, strict=True):
            if op is not None:
                nodes.append((nid, Op(op, tuple(s))))
            elif k == "Call":
                nodes.append((nid, Call(draw(st.sampled_from(gids)), s[0], s[1])))
            else:
                nodes.append((nid, Success() if k == "Success" else Failure()))
        graphs.append(Graph(gid, tuple(nodes)))
    program = Program(tuple(graphs))
    assume(not has_errors(validate(program, REGISTRY)))
    return program


def _script(draw: st.DrawFn, program: Program) -> dict[str, list[str]]:
    script = {}
    for g in program.graphs:
        for nid, node in g.nodes:
            if isinstance(node, Op):
                outcomes = REGISTRY[node.operation.type].outcomes
                script[f"{g.id}.{nid}"] = draw(st.lists(st.sampled_from(outcomes), max_size=6))
    return script


@settings(max_examples=300, deadline=None)
@given(any_program)
def test_the_validator_never_crashes(program: Program) -> None:
    problems = validate(program, REGISTRY)
    assert all(p.message and p.code for p in problems)


@settings(max_examples=300, deadline=None)
@given(any_program)
def test_rf_round_trip(program: Program) -> None:
    assume(program.graphs)
    assert parse(print_program(program)) == program


@settings(max_examples=300, deadline=None)
@given(any_program)
def test_rf_json_round_trip(program: Program) -> None:
    assume(program.graphs)
    data = json.loads(json.dumps(dump_document(Document(program, name="p"))))
    assert load_document(data).program == program
    assert parse(print_program(load_document(data).program)) == program


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.filter_too_much,
                                                                  HealthCheck.too_slow])
@given(valid_program(), st.data(), st.integers(1, 6))
def test_traces_are_well_formed(program: Program, data: st.DataObject, max_depth: int) -> None:
    script = _script(data.draw, program)
    recorder = TraceRecorder()
    machine = Machine(program, REGISTRY, DryWorld(script), max_steps=200, max_depth=max_depth,
                      observers=[recorder])
    result = machine.run()
    events = recorder.records()[:-1]
    assert [e["step"] for e in events] == list(range(1, len(events) + 1))
    assert result.steps == len(events)
    depth = 1
    for e in events:
        assert e["depth"] == depth
        node = program.graph(e["graph"]).node(e["node"])
        assert e["rule"] == {"Op": "op", "Call": "call", "Success": "success",
                             "Failure": "failure"}[node.kind]
        if e["rule"] == "op":
            assert isinstance(node, Op)
            assert e["outcome"] in REGISTRY[node.operation.type].outcomes
        else:
            assert "outcome" not in e
        depth += {"call": 1, "success": -1, "failure": -1}.get(e["rule"], 0)
    if result.result in ("success", "failure"):
        assert depth == 0 and events[-1]["rule"] == result.result
    else:
        assert result.result == "error" and depth >= 1
        assert result.steps == 200 or "max_depth" in (result.error or "")
    assert machine.halted


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.filter_too_much,
                                                                  HealthCheck.too_slow])
@given(valid_program())
def test_json_lines_trace_agrees_with_the_events(program: Program) -> None:
    import io

    recorder, stream = TraceRecorder(), io.StringIO()
    Machine(program, REGISTRY, DryWorld(), max_steps=50,
            observers=[recorder, JsonLinesTrace(stream)]).run()
    assert [json.loads(line) for line in stream.getvalue().splitlines()] == recorder.records()


@settings(max_examples=300, deadline=None)
@given(any_program, st.booleans())
def test_the_fast_path_parses_exactly_like_the_general_parser(
    program: Program, squeeze: bool
) -> None:
    from roboflow.lang.syntax import _Parser

    assume(program.graphs)
    text = print_program(program)
    if squeeze:  # blanks removed (also inside strings: then it is another program)
        text = text.replace(", ", ",").replace(" -> ", "->").replace("\n", " ")
    fast = _Parser(text, fast=True).program()
    assert fast == _Parser(text, fast=False).program()
    assert squeeze or fast == program
