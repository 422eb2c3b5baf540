"""Validity of program state (spec 7.4): E011-E014 and W105, in one pass per graph.

- E011: a variable used but not declared in its graph, or declared twice;
- E012: a type error (section 7.1), a bad range, enum or initial value;
- E013: a Call whose arguments do not match the callee's parameters, or a main
  graph with parameters;
- E014: an operation parameter ``$x`` that some value of x's type makes invalid
  for the operation (every symbol of an enum, both bounds of an int range; a
  bool never fits a number);
- W105: a variable that is never read (being set is not a read).

A version 1 program has no variables, so none of these can be reported for it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from typing import Any, assert_never

from .expressions import fits_type, infer, variables_read
from .model import (
    MAX_BOUND,
    BoolType,
    Call,
    EnumType,
    Expr,
    Failure,
    Graph,
    IntType,
    Local,
    Op,
    Program,
    Set,
    Success,
    Test,
    Type,
    Value,
    fits,
    value_text,
)
from .operations import Registry
from .problems import Problem, ProgramError
from .syntax import parse_expr
from .values import Params, VarRef


def state_problems(g: Graph, program: Program, registry: Registry, *, is_main: bool
                   ) -> list[Problem]:
    """The problems of 7.4 in graph ``g``: declarations first, then node by node."""
    out: list[Problem] = []
    gid = g.id

    def problem(code: str, message: str, node: str | None = None) -> None:
        out.append(Problem(code, message, graph=gid, node=node))

    if is_main and g.params:
        problem("E013", f"the main graph '{gid}' has parameters "
                        f"({', '.join(p.name for p in g.params)}): nothing calls it to give "
                        f"them values; make them locals (var) instead")
    counts = Counter(v.name for v in g.variables())
    for name, n in counts.items():
        if n > 1:
            problem("E011", f"variable '{name}' is declared {n} times in graph '{gid}': "
                            f"rename all but one")
    scope: dict[str, Type] = {}
    for v in g.variables():
        scope.setdefault(v.name, v.type)
        for message in type_problems(v.type):
            problem("E012", f"the type of '{v.name}': {message}")
        if isinstance(v, Local) and not type_problems(v.type) and not fits(v.init, v.type):
            problem("E012", f"the initial value {value_text(v.init)} of '{v.name}' is not "
                            f"a value of {v.type}: give one that is")
    read: set[str] = set()
    graphs = {h.id: h for h in reversed(program.graphs)}  # the first of a name (E001)
    for nid, node in g.nodes:
        match node:
            case Set(var=x, expr=e):
                read.update(_undeclared(variables_read(e), scope, problem, nid))
                if x not in scope:
                    problem("E011", f"node '{nid}' sets '{x}', which graph '{gid}' does not "
                                    f"declare: declare it (var {x}: ...) or set another")
                errors: list[str] = []
                t = infer(e, scope, errors)
                for message in errors:
                    problem("E012", f"node '{nid}': {message}", nid)
                if x in scope and not errors:
                    why = fits_type(t, scope[x])
                    if why:
                        problem("E012", f"node '{nid}' sets '{x}' ({scope[x]}) to a value "
                                        f"of another type: {why}", nid)
            case Test(expr=e):
                read.update(_undeclared(variables_read(e), scope, problem, nid))
                errors = []
                t = infer(e, scope, errors)
                for message in errors:
                    problem("E012", f"node '{nid}': {message}", nid)
                if not errors and t is not None and t != BoolType():
                    problem("E012", f"node '{nid}' tests an expression that is not bool: "
                                    f"compare it, e.g. x == ... or x > ...", nid)
            case Call(graph=callee, args=args):
                for a in args:
                    read.update(_undeclared(variables_read(a), scope, problem, nid))
                target = graphs.get(callee)
                out += _call_problems(gid, nid, args, target, scope)
            case Op(operation=o):
                names = o.variables()
                read.update(_undeclared(names.values(), scope, problem, nid))
                if names and o.type in registry:
                    out += _bound_problems(gid, nid, o.type, o.params, names, scope, registry)
            case Success() | Failure():
                pass
            case _:
                assert_never(node)
    for v in g.variables():
        if v.name not in read and counts[v.name] == 1:
            kind = "parameter" if v in g.params else "variable"
            problem("W105", f"{kind} '{v.name}' of graph '{gid}' is never read: use it in a "
                            f"Test, an expression or a parameter ($" f"{v.name}), or delete it")
    return out


class ConditionError(ValueError):
    """A condition (a debugger's breakpoint) that is not a bool expression over the
    variables of its graph: says why."""


def parse_condition(graph: Graph, text: str) -> Expr:
    """``text`` as a bool expression over the variables of ``graph``, checked as a
    Test's expression is; raises :class:`ConditionError` saying what to fix."""
    try:
        e = parse_expr(text)
    except ProgramError as exc:
        raise ConditionError(exc.problems[0].message) from None
    scope = {v.name: v.type for v in reversed(graph.variables())}
    unknown = [v for v in variables_read(e) if v not in scope]
    if unknown:
        known = ", ".join(scope) or "none"
        raise ConditionError(f"graph '{graph.id}' has no variable '{unknown[0]}' (its "
                             f"variables: {known})")
    errors: list[str] = []
    t = infer(e, scope, errors)
    if errors:
        raise ConditionError(errors[0])
    if t != BoolType():
        raise ConditionError("it must be true or false: compare, e.g. x >= 2")
    return e


def type_problems(t: Type) -> list[str]:
    """What is wrong with a declared type: an empty or too wide range, a repeated
    enum symbol."""
    match t:
        case BoolType():
            return []
        case IntType(lo=lo, hi=hi):
            out = []
            if not (-MAX_BOUND <= lo <= MAX_BOUND and -MAX_BOUND <= hi <= MAX_BOUND):
                out.append(f"the range {t} reaches beyond ±{MAX_BOUND}: narrow it")
            if lo > hi:
                out.append(f"the range {t} is empty: write the lower bound first")
            return out
        case EnumType(symbols=symbols):
            twice = sorted(s for s, n in Counter(symbols).items() if n > 1)
            return [f'the symbol "{s}" is repeated in {t}: give each once' for s in twice]
    assert_never(t)


def _undeclared(names: Iterable[str], scope: Mapping[str, Type],
                problem: Callable[[str, str, str | None], None], nid: str) -> list[str]:
    """The names read at node ``nid``, reporting those not declared (E011)."""
    read = list(names)
    for name in dict.fromkeys(read):
        if name not in scope:
            problem("E011", f"node '{nid}' reads '{name}', which its graph does not declare: "
                            f"declare it (var {name}: ...) or use a variable it has", nid)
    return read


def _call_problems(gid: str, nid: str, args: tuple[Any, ...], target: Graph | None,
                   scope: Mapping[str, Type]) -> list[Problem]:
    if target is None:
        return []  # E008
    out: list[Problem] = []
    want = target.params
    if len(args) != len(want):
        listed = ", ".join(f"{p.name}: {p.type}" for p in want) or "none"
        out.append(Problem(
            "E013", f"node '{nid}' calls '{target.id}' with {len(args)} argument"
                    f"{'s' * (len(args) != 1)}, but it has {len(want)} parameter"
                    f"{'s' * (len(want) != 1)} ({listed}): give one argument per parameter, "
                    f"in order", graph=gid, node=nid))
    for i, (a, p) in enumerate(zip(args, want, strict=False), start=1):
        errors: list[str] = []
        t = infer(a, scope, errors)
        out += [Problem("E012", f"node '{nid}', argument {i}: {m}", graph=gid, node=nid)
                for m in errors]
        if not errors:
            why = fits_type(t, p.type)
            if why:
                out.append(Problem(
                    "E013", f"node '{nid}': argument {i} of '{target.id}' is for parameter "
                            f"'{p.name}' ({p.type}): {why}", graph=gid, node=nid))
    return out


def candidates(t: Type) -> list[Value]:
    """The values of ``t`` that E014 tries: every symbol, both bounds, both bools."""
    match t:
        case BoolType():
            return [True, False]
        case IntType(lo=lo, hi=hi):
            return [lo] if lo == hi else [lo, hi]
        case EnumType(symbols=symbols):
            return list(dict.fromkeys(symbols))
    assert_never(t)


def _bound_problems(gid: str, nid: str, otype: str, params: Params, names: dict[str, str],
                    scope: Mapping[str, Type], registry: Registry) -> list[Problem]:
    """E014 for each ``$x`` of an Op: the operation's parameters checked with each
    value x may take (the other variables at their first value)."""
    kind = registry[otype]
    declared = {p: x for p, x in names.items() if x in scope and not type_problems(scope[x])}
    first = {p: candidates(scope[x])[0] for p, x in declared.items()}
    schema = kind.params_schema().get("properties", {})
    out: list[Problem] = []
    for param, x in declared.items():
        t = scope[x]
        if isinstance(t, BoolType) and _is_number(schema.get(param, {})):
            out.append(Problem(
                "E014", f"node '{nid}' ({otype}): parameter '{param}' is a number, and "
                        f"'{x}' is a bool: use an int variable or a number", graph=gid,
                node=nid))
            continue
        for value in candidates(t):
            concrete = {k: (first.get(k, v) if isinstance(v, VarRef) else v)
                        for k, v in params.items()}
            concrete[param] = value
            wrong = [m for m in kind.check_params(Params(concrete)) if f"'{param}'" in m]
            if wrong:
                out.append(Problem(
                    "E014", f"node '{nid}' ({otype}): with {x} = {value_text(value)}, "
                            f"{wrong[0]}: narrow the type of '{x}' to values that fit",
                    graph=gid, node=nid))
                break
    return out


def _is_number(schema: Mapping[str, Any]) -> bool:
    """Whether a parameter's JSON Schema takes numbers (and so no bool)."""
    kinds = {schema.get("type")} | {s.get("type") for s in schema.get("anyOf", [])}
    return bool(kinds & {"number", "integer"})
