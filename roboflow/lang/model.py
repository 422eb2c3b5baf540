"""The abstract syntax of RoboFlow programs (spec sections 1 and 7.1), as
immutable values.

    P ::= nil | gid(xs) { D G } P
    D ::= nil | var x : T = v ; D
    T ::= bool | int[lo..hi] | enum(s1, ..., sk)
    G ::= nil | nid -> N :: G
    N ::= Op(O, nids) | Call(gid(es), nid_s, nid_f) | Set(x, e, nid)
        | Test(e, nid_t, nid_f) | Success | Failure
    O ::= Manipulate(params) | Navigate(params) | LookAt(params) | Detect(params)

A version 1 program is one with no parameters, locals, Set, Test, Call
arguments or ``$x``: every v2 field defaults to empty, so a v1 program built
by v1 code is equal to the same program read by v2 code.

An output that is not connected yet (a draft in the editor) has ``None`` as
its successor; it is reported as E007 and cannot be written in ``.rf`` text.

Graphs and programs are *lists*, as in the spec: duplicate ids are
representable so that the validator can report them (E001, E002) instead of a
parser silently dropping one. The entry of a graph is its first node and the
main graph is the first graph.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import ClassVar, assert_never

from .values import JSONValue, Params, VarRef

# -- types and values (spec 7.1) ---------------------------------------------------

MAX_BOUND = 10**9
"""Integer range bounds lie within ±MAX_BOUND (E012 outside)."""


@dataclass(frozen=True, slots=True)
class BoolType:
    """``bool``."""

    kind: ClassVar[str] = "bool"

    def __str__(self) -> str:
        return "bool"


@dataclass(frozen=True, slots=True)
class IntType:
    """``int[lo..hi]``: the integers from ``lo`` to ``hi``, both included."""

    lo: int
    hi: int

    kind: ClassVar[str] = "int"

    def __str__(self) -> str:
        return f"int[{self.lo}..{self.hi}]"


@dataclass(frozen=True, slots=True)
class EnumType:
    """``enum("a", "b", ...)``: one of the symbols, in the order declared (two enum
    types are the same when their lists are equal, in order)."""

    symbols: tuple[str, ...]

    kind: ClassVar[str] = "enum"

    def __str__(self) -> str:
        return "enum(" + ", ".join(json.dumps(s, ensure_ascii=False) for s in self.symbols) + ")"


Type = BoolType | IntType | EnumType
Value = bool | int | str
"""A run-time value: a bool, an int, or an enum symbol."""


def value_text(value: Value) -> str:
    """A value as the text syntax writes it: ``true``, ``3``, ``"table_1"``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return json.dumps(value, ensure_ascii=False)


def fits(value: Value, t: Type) -> bool:
    """Whether ``value`` is a value of type ``t`` (an int within its range, a symbol
    of its enum)."""
    match t:
        case BoolType():
            return isinstance(value, bool)
        case IntType(lo, hi):
            return isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi
        case EnumType(symbols):
            return isinstance(value, str) and value in symbols
    assert_never(t)


@dataclass(frozen=True, slots=True)
class Param:
    """A graph's parameter ``x : T``."""

    name: str
    type: Type


@dataclass(frozen=True, slots=True)
class Local:
    """A graph's local ``var x : T = v``."""

    name: str
    type: Type
    init: Value


# -- expressions (spec 7.1) --------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Lit:
    """A literal: an integer, ``true``/``false``, or a string (an enum symbol)."""

    value: Value


@dataclass(frozen=True, slots=True)
class Var:
    """A variable of the running graph."""

    name: str


@dataclass(frozen=True, slots=True)
class Unary:
    """``-e`` or ``not e``."""

    op: str
    operand: Expr


@dataclass(frozen=True, slots=True)
class Binary:
    """``e op e`` for op in ``+ - == != < <= > >= and or``."""

    op: str
    left: Expr
    right: Expr


Expr = Lit | Var | Unary | Binary

IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
"""Graph ids, node ids, operation types and parameter names are identifiers."""


def is_ident(name: object) -> bool:
    """True when ``name`` is a valid identifier of the ``.rf`` syntax."""
    return isinstance(name, str) and IDENT.match(name) is not None


@dataclass(frozen=True, slots=True)
class Operation:
    """An operation ``O``: its type name and its parameters."""

    type: str
    params: Params = field(default_factory=Params)

    def __init__(self, type: str, params: Mapping[str, JSONValue] | None = None) -> None:
        object.__setattr__(self, "type", type)
        object.__setattr__(
            self, "params", params if isinstance(params, Params) else Params(params)
        )

    def variables(self) -> dict[str, str]:
        """The parameters given as ``$x``: parameter name -> variable name."""
        return {k: v.name for k, v in self.params.items() if isinstance(v, VarRef)}


@dataclass(frozen=True, slots=True)
class Op:
    """``Op(O, nids)``: run ``operation``, continue at the successor of its outcome."""

    operation: Operation
    successors: tuple[str | None, ...]

    kind: ClassVar[str] = "Op"

    def targets(self) -> tuple[str | None, ...]:
        return self.successors


@dataclass(frozen=True, slots=True)
class Call:
    """``Call(gid(es), nid_s, nid_f)``: run graph ``graph`` as a procedure, its
    parameters bound to the values of ``args`` (none: ``Call(gid, ...)``)."""

    graph: str
    on_success: str | None
    on_failure: str | None
    args: tuple[Expr, ...] = ()

    kind: ClassVar[str] = "Call"

    def targets(self) -> tuple[str | None, ...]:
        return (self.on_success, self.on_failure)


@dataclass(frozen=True, slots=True)
class Set:
    """``Set(x, e, nid)``: store the value of ``expr`` in ``var``, go on at ``next``."""

    var: str
    expr: Expr
    next: str | None

    kind: ClassVar[str] = "Set"

    def targets(self) -> tuple[str | None, ...]:
        return (self.next,)


@dataclass(frozen=True, slots=True)
class Test:
    """``Test(e, nid_t, nid_f)``: go on at ``on_true`` or ``on_false`` as the bool
    ``expr`` says."""

    expr: Expr
    on_true: str | None
    on_false: str | None

    kind: ClassVar[str] = "Test"
    __test__: ClassVar[bool] = False  # not a pytest test class

    def targets(self) -> tuple[str | None, ...]:
        return (self.on_true, self.on_false)


@dataclass(frozen=True, slots=True)
class Success:
    """The success terminal: return to the caller's success continuation."""

    kind: ClassVar[str] = "Success"

    def targets(self) -> tuple[str | None, ...]:
        return ()


@dataclass(frozen=True, slots=True)
class Failure:
    """The failure terminal: return to the caller's failure continuation."""

    kind: ClassVar[str] = "Failure"

    def targets(self) -> tuple[str | None, ...]:
        return ()


Node = Op | Call | Set | Test | Success | Failure

SET_OUTCOMES: tuple[str] = ("next",)
"""The one output of a Set node."""
TEST_OUTCOMES: tuple[str, str] = ("true", "false")
"""The outputs of a Test node, in order."""


@dataclass(frozen=True, slots=True)
class Graph:
    """A graph ``gid(xs) { D G }``: its parameters and locals, then an ordered list
    of ``(nid, node)``; the first node is the entry."""

    id: str
    nodes: tuple[tuple[str, Node], ...] = ()
    params: tuple[Param, ...] = ()
    locals: tuple[Local, ...] = ()

    def variables(self) -> tuple[Param | Local, ...]:
        """Its parameters, then its locals: the variables of its frames, in slot order."""
        return (*self.params, *self.locals)

    @property
    def entry(self) -> str | None:
        """``entry(G)``, or None for an empty graph (E003)."""
        return self.nodes[0][0] if self.nodes else None

    def node(self, nid: str) -> Node:
        """The first node named ``nid``; KeyError if there is none."""
        for name, node in self.nodes:
            if name == nid:
                return node
        raise KeyError(nid)

    def ids(self) -> Iterator[str]:
        return (name for name, _ in self.nodes)


@dataclass(frozen=True, slots=True)
class Program:
    """A program ``P``: an ordered list of graphs; the first is the main graph."""

    graphs: tuple[Graph, ...] = ()

    @property
    def main(self) -> Graph | None:
        return self.graphs[0] if self.graphs else None

    def graph(self, gid: str) -> Graph:
        """The first graph named ``gid``; KeyError if there is none."""
        for g in self.graphs:
            if g.id == gid:
                return g
        raise KeyError(gid)

    def graph_ids(self) -> list[str]:
        return [g.id for g in self.graphs]

    @property
    def version(self) -> int:
        """1 when the program uses nothing of language version 2 (state, or the
        Detect operation), else 2."""
        return 2 if any(_uses_state(g) for g in self.graphs) else 1


def _uses_state(g: Graph) -> bool:
    if g.params or g.locals:
        return True
    for _, node in g.nodes:
        match node:
            case Set() | Test():
                return True
            case Call(args=args) if args:
                return True
            case Op(operation=o) if o.variables() or o.type == "Detect":
                return True  # Detect is of version 2 (spec section 2)
    return False
