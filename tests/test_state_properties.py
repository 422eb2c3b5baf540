"""Property tests of language version 2: generated programs never crash the
validator or the interpreter, both syntaxes round-trip, and the Machine agrees
step for step with the reference interpreter of ``tests/reference.py``, on v2
programs biased towards nested Calls with arguments, Failures deep in the
stack and Tests on variables the program changed, and on v1 programs."""

from __future__ import annotations

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from reference import run as reference_run
from test_properties import _script, any_program, valid_program

from roboflow.lang import (
    Binary,
    BoolType,
    Call,
    Document,
    EnumType,
    Expr,
    Failure,
    Graph,
    IntType,
    Lit,
    Local,
    Machine,
    Node,
    Op,
    Operation,
    Param,
    Program,
    Set,
    Success,
    Test,
    TraceRecorder,
    Type,
    Unary,
    Var,
    VarRef,
    dump_document,
    has_errors,
    load_document,
    parse,
    print_program,
    validate,
)
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

COUNT = IntType(0, 3)
PLACE = EnumType(("table_1", "table_2"))
FLAG = BoolType()
OPS = [
    Operation("LookAt", {"pan": 0.0, "tilt": 0.3}),
    Operation("Navigate", {"location": "t1"}),
    Operation("Manipulate", {"action": "pick"}),
]


def _int_expr(draw: st.DrawFn, ints: list[str]) -> Expr:
    atom = st.sampled_from([Var(v) for v in ints] + [Lit(0), Lit(1), Lit(2)])
    e: Expr = draw(atom)
    for _ in range(draw(st.integers(0, 2))):
        e = Binary(draw(st.sampled_from(["+", "-"])), e, draw(atom))
    if draw(st.booleans()):
        e = Unary("-", Unary("-", e))
    return e


def _bool_expr(draw: st.DrawFn, scope: dict[str, Type]) -> Expr:
    ints = [v for v, t in scope.items() if isinstance(t, IntType)]
    bools = [v for v, t in scope.items() if isinstance(t, BoolType)]
    places = [v for v, t in scope.items() if t == PLACE]
    choices = ["lit"] + ["cmp"] * bool(ints) + ["var"] * bool(bools) + ["place"] * bool(places)
    match draw(st.sampled_from(choices)):
        case "cmp":
            e: Expr = Binary(draw(st.sampled_from(["<", "<=", ">", ">=", "==", "!="])),
                             _int_expr(draw, ints), _int_expr(draw, ints))
        case "var":
            e = Var(draw(st.sampled_from(bools)))
        case "place":
            e = Binary("==", Var(draw(st.sampled_from(places))),
                       Lit(draw(st.sampled_from(PLACE.symbols))))
        case _:
            e = Lit(draw(st.booleans()))
    if draw(st.integers(0, 3)) == 0:
        e = Binary(draw(st.sampled_from(["and", "or"])), e, _bool_expr(draw, scope))
    if draw(st.integers(0, 4)) == 0:
        e = Unary("not", e)
    return e


def _value_expr(draw: st.DrawFn, t: Type, scope: dict[str, Type]) -> Expr:
    if isinstance(t, IntType):
        return _int_expr(draw, [v for v, u in scope.items() if isinstance(u, IntType)])
    if isinstance(t, BoolType):
        return _bool_expr(draw, scope)
    same = [Var(v) for v, u in scope.items() if u == t]
    return draw(st.sampled_from(same + [Lit(s) for s in t.symbols]))  # type: ignore[union-attr]


@st.composite
def v2_program(draw: st.DrawFn) -> Program:
    """Valid version 2 programs: every graph but the main one has parameters,
    every graph has locals, and the nodes are Ops, Calls with arguments, Sets, Tests
    and terminals (several Failures), linked so that every node is pointed at."""
    n_graphs = draw(st.integers(1, 4))
    gids = [f"g{i}" for i in range(n_graphs)]
    signatures: list[tuple[Param, ...]] = [()]
    for _ in gids[1:]:
        chosen = draw(st.lists(st.sampled_from([("k", COUNT), ("where", PLACE), ("on", FLAG)]),
                               min_size=1, max_size=3, unique=True))
        signatures.append(tuple(Param(name, t) for name, t in chosen))
    graphs = []
    for gi, gid in enumerate(gids):
        locals_ = (Local("c", IntType(0, draw(st.integers(2, 6))), 0), Local("f", FLAG, False))
        scope: dict[str, Type] = {p.name: p.type for p in signatures[gi]}
        scope |= {v.name: v.type for v in locals_}
        n = draw(st.integers(3, 9))
        nids = [f"n{i}" for i in range(n)]
        kinds = ["Op"] + [draw(st.sampled_from(["Op", "Call", "Call", "Set", "Set", "Test",
                                                "Test", "Failure", "Success"]))
                          for _ in range(n - 2)] + ["Success"]
        if n_graphs == 1:
            kinds = ["Set" if k == "Call" else k for k in kinds]
        ops = {i: draw(st.sampled_from(OPS)) for i, k in enumerate(kinds) if k == "Op"}
        targets = st.sampled_from(nids)
        slots = [[draw(targets) for _ in range(
            len(REGISTRY[ops[i].type].outcomes) if k == "Op"
            else {"Call": 2, "Set": 1, "Test": 2}.get(k, 0))] for i, k in enumerate(kinds)]
        # every node but the entry is pointed at by a slot of another node, a slot
        # kept for it (one drawn at random afterwards could take another's only one)
        free = [(i, o) for i, s in enumerate(slots) for o in range(len(s))]
        for j in range(1, n):
            mine = [(i, o) for i, o in free if i != j]
            if not mine:
                break
            i, o = draw(st.sampled_from(mine))
            slots[i][o] = nids[j]
            free.remove((i, o))
        nodes: list[tuple[str, Node]] = []
        for index, (nid, k, s) in enumerate(zip(nids, kinds, slots, strict=True)):
            node: Node
            match k:
                case "Op":
                    op = ops[index]
                    if op.type == "Navigate" and "where" in scope and draw(st.booleans()):
                        op = Operation("Navigate", {"location": VarRef("where")})
                    node = Op(op, tuple(s))
                case "Call":
                    callee = draw(st.integers(1, n_graphs - 1))
                    args = tuple(_value_expr(draw, p.type, scope) for p in signatures[callee])
                    node = Call(gids[callee], s[0], s[1], args)
                case "Set":
                    var = draw(st.sampled_from(sorted(scope)))
                    node = Set(var, _value_expr(draw, scope[var], scope), s[0])
                case "Test":
                    node = Test(_bool_expr(draw, scope), s[0], s[1])
                case "Failure":
                    node = Failure()
                case _:
                    node = Success()
            nodes.append((nid, node))
        graphs.append(Graph(gid, tuple(nodes), signatures[gi], locals_))
    program = Program(tuple(graphs))
    assume(not has_errors(validate(program, REGISTRY)))
    return program


HEALTH = [HealthCheck.filter_too_much, HealthCheck.too_slow]


def _agree(program: Program, script: dict[str, list[str]], max_depth: int) -> None:
    trace = TraceRecorder()
    Machine(program, REGISTRY, DryWorld(script), max_steps=400, max_depth=max_depth,
            observers=[trace]).run()
    mine = trace.records()
    theirs = reference_run(program, REGISTRY, DryWorld(script), max_steps=400,
                           max_depth=max_depth)
    assert mine[:-1] == theirs[:-1]
    assert {k: mine[-1][k] for k in ("result", "steps")} == \
        {k: theirs[-1][k] for k in ("result", "steps")}
    assert ("error" in mine[-1]) == ("error" in theirs[-1])


@settings(max_examples=300, deadline=None, suppress_health_check=HEALTH)
@given(v2_program(), st.data(), st.integers(1, 6))
def test_the_machine_agrees_with_the_reference_on_v2_programs(
        program: Program, data: st.DataObject, max_depth: int) -> None:
    _agree(program, _draw_script(data, program), max_depth)


def _draw_script(data: st.DataObject, program: Program) -> dict[str, list[str]]:
    return data.draw(st.composite(lambda draw: _script(draw, program))())


@settings(max_examples=200, deadline=None, suppress_health_check=HEALTH)
@given(valid_program(), st.data(), st.integers(1, 6))
def test_the_machine_agrees_with_the_reference_on_v1_programs(
        program: Program, data: st.DataObject, max_depth: int) -> None:
    _agree(program, _draw_script(data, program), max_depth)


@settings(max_examples=200, deadline=None, suppress_health_check=HEALTH)
@given(v2_program())
def test_v2_programs_round_trip_through_both_syntaxes(program: Program) -> None:
    text = print_program(program)
    assert parse(text) == program
    assert load_document(dump_document(Document(program))).program == program


@settings(max_examples=300, deadline=None, suppress_health_check=HEALTH)
@given(any_program, st.data())
def test_the_validator_never_crashes_on_programs_with_state(program: Program,
                                                             data: st.DataObject) -> None:
    """Any program, with variables, Sets and Tests sprinkled over it (of any type,
    declared or not, out of range or not)."""
    names = st.sampled_from(["c", "f", "where", "true", "x"])
    types = st.sampled_from([COUNT, FLAG, PLACE, IntType(3, 1), EnumType(("a", "a"))])
    graphs = []
    for g in program.graphs:
        params = tuple(data.draw(st.lists(st.builds(Param, names, types), max_size=2)))
        locals_ = tuple(data.draw(st.lists(st.builds(
            Local, names, types, st.sampled_from([0, 5, True, "a", "table_1"])), max_size=2)))
        extra: list[tuple[str, Node]] = data.draw(st.lists(st.tuples(
            st.sampled_from(["s", "t", "a"]),
            st.one_of(st.builds(Set, names, st.builds(Var, names), st.just("a")),
                      st.builds(Test, st.builds(Lit, st.sampled_from([1, True, "x"])),
                                st.just("a"), st.none()))), max_size=2))
        graphs.append(Graph(g.id, g.nodes + tuple(extra), params, locals_))
    problems = validate(Program(tuple(graphs)), REGISTRY)
    assert all(p.code and p.message for p in problems)
