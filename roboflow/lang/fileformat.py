"""The JSON file format of programs (``programs/NAME.json``).

A file holds the same graphs as the ``.rf`` syntax plus what is not meaning:
the layout of boxes in the editor (kept apart, so a moved box is not a changed
program) and free-form metadata. The pydantic models here are the format: they
check files on the way in and generate the JSON Schema.

Format version 2 carries language version 2 (spec section 7): a graph's
``params`` and ``locals`` with structured types, ``Set`` and ``Test`` nodes,
a Call's ``args`` and an operation's ``bind`` (parameter -> variable, for
``$x``; kept apart from ``params`` so that no JSON value of a parameter is
ever mistaken for a variable). Expressions are strings in the text syntax
(``"thrown + 1"``), read by the same parser as ``.rf`` files. A version 1 file
loads unchanged, and a program that uses nothing of version 2 is still
written as format version 1, which older RoboFlows read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Literal, assert_never

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .model import (
    BoolType,
    Call,
    EnumType,
    Expr,
    Failure,
    Graph,
    IntType,
    Local,
    Node,
    Op,
    Operation,
    Param,
    Program,
    Set,
    Success,
    Test,
    Type,
    is_ident,
)
from .problems import Problem, ProgramError
from .syntax import RESERVED, format_expr, parse_expr
from .values import JSONValue, VarRef, json_problem, thaw

FORMAT_VERSION = 2
"""The newest file format this version of RoboFlow reads (it writes the oldest
that holds the program: 1 for a program of language version 1)."""

Ident = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=200)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class OperationFile(_Strict):
    type: Ident = Field(description="Operation type: Manipulate, Navigate, LookAt or Detect.")
    params: dict[Ident, Any] = Field(default_factory=dict, description="Parameters.")
    bind: dict[Ident, Ident] = Field(
        default_factory=dict, description="(version 2) Parameters whose value is a variable "
        "of the graph ($x in .rf): parameter name -> variable name.")


ExprText = Annotated[str, Field(min_length=1, max_length=10_000, description=(
    'An expression in the .rf syntax of spec 7.3, e.g. "thrown + 1" or "where == \"a\"".'))]


class BoolTypeFile(_Strict):
    kind: Literal["bool"]


class IntTypeFile(_Strict):
    kind: Literal["int"]
    lo: int = Field(description="The lowest value, within ±10^9.")
    hi: int = Field(description="The highest value, within ±10^9, at least lo.")


class EnumTypeFile(_Strict):
    kind: Literal["enum"]
    symbols: list[str] = Field(min_length=1, description="The values, in order.")


TypeFile = Annotated[BoolTypeFile | IntTypeFile | EnumTypeFile, Field(discriminator="kind")]


class ParamFile(_Strict):
    name: Ident
    type: TypeFile


class LocalFile(_Strict):
    name: Ident
    type: TypeFile
    init: bool | int | str = Field(description="The initial value.")


class OpNodeFile(_Strict):
    id: Ident
    type: Literal["Op"]
    operation: OperationFile
    next: list[Ident | None] = Field(
        description="One successor node id per outcome, in order; null: not connected yet.")


class CallNodeFile(_Strict):
    id: Ident
    type: Literal["Call"]
    graph: Ident = Field(description="The called graph, or another program's name.")
    args: list[ExprText] = Field(
        default_factory=list, description="(version 2) One argument per parameter of the "
        "callee, in order.")
    success: Ident | None = Field(description="Where to go when the callee reaches Success.")
    failure: Ident | None = Field(description="Where to go when the callee reaches Failure.")


class SetNodeFile(_Strict):
    """(version 2) Store the expression's value in the variable, go on at ``next``."""

    id: Ident
    type: Literal["Set"]
    var: Ident
    expr: ExprText
    next: Ident | None


class TestNodeFile(_Strict):
    """(version 2) Go on at ``true`` or ``false`` as the bool expression says."""

    __test__ = False  # not a pytest test class
    id: Ident
    type: Literal["Test"]
    expr: ExprText
    true: Ident | None
    false: Ident | None


class SuccessNodeFile(_Strict):
    id: Ident
    type: Literal["Success"]


class FailureNodeFile(_Strict):
    id: Ident
    type: Literal["Failure"]


NodeFile = Annotated[
    OpNodeFile | CallNodeFile | SetNodeFile | TestNodeFile | SuccessNodeFile | FailureNodeFile,
    Field(discriminator="type")
]


class GraphFile(_Strict):
    id: Ident
    entry: Ident | None = Field(
        default=None, description="The start node; the first node when omitted."
    )
    params: list[ParamFile] = Field(
        default_factory=list, description="(version 2) Parameters, bound by each Call.")
    locals: list[LocalFile] = Field(
        default_factory=list, description="(version 2) Local variables and their initial "
        "values.")
    nodes: list[NodeFile] = Field(default_factory=list)


class Position(_Strict):
    x: float
    y: float


class FrameFile(_Strict):
    """A comment or a group: a titled, coloured frame the editor draws behind boxes.
    Layout, like a box's position: it means nothing to a run."""

    title: str = Field("", max_length=2000)
    color: str = Field("#8756c4", pattern=r"^#[0-9a-fA-F]{6}$")
    x: float
    y: float
    width: float = Field(gt=0, le=1e6)
    height: float = Field(gt=0, le=1e6)


class ProgramFile(_Strict):
    """A RoboFlow program file."""

    model_config = ConfigDict(extra="forbid", frozen=True, title="RoboFlow program")

    format_version: int = Field(FORMAT_VERSION, ge=1)
    name: str = Field("", max_length=200)
    graphs: list[GraphFile] = Field(min_length=1, description="The main graph first.")
    layout: dict[str, dict[str, Position]] = Field(
        default_factory=dict, description="Box positions: graph id -> node id -> position."
    )
    frames: dict[str, list[FrameFile]] = Field(
        default_factory=dict, description="Comments and groups, as layout: graph id -> the "
        "frames drawn behind its boxes."
    )
    metadata: dict[str, Any] = Field(default_factory=dict)


@dataclass(frozen=True)
class Document:
    """A program as it is saved: its meaning plus its layout and metadata."""

    program: Program
    name: str = ""
    layout: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)
    metadata: dict[str, JSONValue] = field(default_factory=dict)
    frames: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    """Comments and groups per graph (``FrameFile``): layout, as ``layout`` is."""


def json_schema() -> dict[str, Any]:
    """The JSON Schema of program files, generated from the models."""
    return ProgramFile.model_json_schema()


def _type(spec: BoolTypeFile | IntTypeFile | EnumTypeFile) -> Type:
    match spec:
        case BoolTypeFile():
            return BoolType()
        case IntTypeFile(lo=lo, hi=hi):
            return IntType(lo, hi)
        case EnumTypeFile(symbols=symbols):
            return EnumType(tuple(symbols))
    assert_never(spec)


def _type_json(t: Type) -> dict[str, Any]:
    match t:
        case BoolType():
            return {"kind": "bool"}
        case IntType(lo=lo, hi=hi):
            return {"kind": "int", "lo": lo, "hi": hi}
        case EnumType(symbols=symbols):
            return {"kind": "enum", "symbols": list(symbols)}
    assert_never(t)


def _expr(text: str, what: str, gid: str, nid: str) -> Expr:
    """An expression of a file, or E000 naming the node, the field and the column."""
    try:
        return parse_expr(text)
    except ProgramError as exc:
        p = exc.problems[0]
        message = p.message.removeprefix("line 1, ")
        raise ProgramError([Problem("E000", f"{what} of node '{nid}': {message}",
                                    graph=gid, node=nid)]) from None


def _node(gid: str, spec: OpNodeFile | CallNodeFile | SetNodeFile | TestNodeFile
          | SuccessNodeFile | FailureNodeFile) -> Node:
    match spec:
        case OpNodeFile(operation=o, next=nxt):
            unknown = sorted(set(o.bind) & set(o.params))
            if unknown:
                raise ProgramError([Problem(
                    "E000", f"node '{spec.id}': parameter '{unknown[0]}' is given both a "
                            f"value (params) and a variable (bind): keep one", graph=gid,
                    node=spec.id)])
            params = {**o.params, **{k: VarRef(v) for k, v in o.bind.items()}}
            return Op(Operation(o.type, params), tuple(nxt))
        case CallNodeFile(graph=g, success=ns, failure=nf, args=args):
            return Call(g, ns, nf, tuple(_expr(a, f"argument {i + 1}", gid, spec.id)
                                         for i, a in enumerate(args)))
        case SetNodeFile(var=x, expr=e, next=n):
            return Set(x, _expr(e, "the expression", gid, spec.id), n)
        case TestNodeFile(expr=e, true=t, false=f):
            return Test(_expr(e, "the expression", gid, spec.id), t, f)
        case SuccessNodeFile():
            return Success()
        case FailureNodeFile():
            return Failure()
    assert_never(spec)


def _where(data: Any, loc: tuple[Any, ...]) -> tuple[str | None, str | None]:
    """The graph and node ids that a pydantic error location points into, if any."""
    graph = node = None
    try:
        if len(loc) >= 2 and loc[0] == "graphs":
            g = data["graphs"][loc[1]]
            graph = g.get("id") if is_ident(g.get("id")) else None
            if len(loc) >= 4 and loc[2] == "nodes":
                n = g["nodes"][loc[3]]
                node = n.get("id") if is_ident(n.get("id")) else None
    except (KeyError, IndexError, TypeError, AttributeError):
        pass
    return graph, node


def _reserved_names(spec: ProgramFile) -> list[Problem]:
    """E000 for a variable named by a word of expressions (``true``, ``not``, ...):
    the text syntax could not write it (spec 7.3)."""
    out = []
    for g in spec.graphs:
        named: list[tuple[str | None, str]] = [(None, v.name) for v in g.params]
        named += [(None, v.name) for v in g.locals]
        for n in g.nodes:
            if isinstance(n, SetNodeFile):
                named.append((n.id, n.var))
            elif isinstance(n, OpNodeFile):
                named += [(n.id, x) for x in n.operation.bind.values()]
        for nid, name in named:
            if name in RESERVED:
                out.append(Problem("E000", f"'{name}' cannot name a variable: it is a word of "
                                           f"expressions; rename it", graph=g.id, node=nid))
    return out


def load_document(data: Any) -> Document:
    """Read a parsed JSON program file; raises :class:`ProgramError` (E000) saying
    what is malformed, or that the file is from a newer RoboFlow."""
    if not isinstance(data, dict):
        raise ProgramError([Problem("E000", "a program file must hold a JSON object")])
    unfit = json_problem(data, "file")
    if unfit is not None:
        raise ProgramError([Problem("E000", unfit)])
    version = data.get("format_version", FORMAT_VERSION)
    if isinstance(version, int) and version > FORMAT_VERSION:
        raise ProgramError([Problem(
            "E000",
            f"this file has format_version {version}, but this RoboFlow reads format_version "
            f"{FORMAT_VERSION} at most: upgrade RoboFlow to open it",
        )])
    try:
        spec = ProgramFile.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = tuple(err["loc"])
            graph, node = _where(data, loc)
            # Drop the discriminator tag pydantic puts in union locations.
            path = ".".join(str(p) for p in loc if p not in ("Op", "Call", "Success", "Failure"))
            problems.append(Problem(
                "E000", f"{path or 'file'}: {err['msg']}", graph=graph, node=node
            ))
        raise ProgramError(problems) from None
    graphs = []
    problems = _reserved_names(spec)
    for g in spec.graphs:
        nodes = []
        for n in g.nodes:
            try:
                nodes.append((n.id, _node(g.id, n)))
            except ProgramError as exc:
                problems += exc.problems
        if g.entry is not None:
            at = next((i for i, (nid, _) in enumerate(nodes) if nid == g.entry), None)
            if at is None:
                problems.append(Problem(
                    "E000", f"graph '{g.id}': entry '{g.entry}' names no node of the graph",
                    graph=g.id,
                ))
            else:
                nodes.insert(0, nodes.pop(at))
        graphs.append(Graph(
            g.id, tuple(nodes), tuple(Param(p.name, _type(p.type)) for p in g.params),
            tuple(Local(v.name, _type(v.type), v.init) for v in g.locals)))
    if problems:
        raise ProgramError(problems)
    layout = {
        gid: {nid: (p.x, p.y) for nid, p in boxes.items()} for gid, boxes in spec.layout.items()
    }
    frames = {gid: [f.model_dump() for f in fs] for gid, fs in spec.frames.items() if fs}
    return Document(Program(tuple(graphs)), spec.name, layout, dict(spec.metadata), frames)


def _node_json(nid: str, node: Node) -> dict[str, Any]:
    match node:
        case Op(operation=o, successors=succ):
            bind = o.variables()
            operation: dict[str, Any] = {
                "type": o.type,
                "params": {k: thaw(v) for k, v in o.params.items() if k not in bind}}
            if bind:
                operation["bind"] = bind
            return {"id": nid, "type": "Op", "operation": operation, "next": list(succ)}
        case Call(graph=g, on_success=ns, on_failure=nf, args=args):
            return {"id": nid, "type": "Call", "graph": g,
                    **({"args": [format_expr(a) for a in args]} if args else {}),
                    "success": ns, "failure": nf}
        case Set(var=x, expr=e, next=n):
            return {"id": nid, "type": "Set", "var": x, "expr": format_expr(e), "next": n}
        case Test(expr=e, on_true=t, on_false=f):
            return {"id": nid, "type": "Test", "expr": format_expr(e), "true": t, "false": f}
        case Success() | Failure():
            return {"id": nid, "type": node.kind}
    assert_never(node)


def _graph_json(g: Graph) -> dict[str, Any]:
    out: dict[str, Any] = {"id": g.id, "entry": g.entry}
    if g.params:
        out["params"] = [{"name": p.name, "type": _type_json(p.type)} for p in g.params]
    if g.locals:
        out["locals"] = [{"name": v.name, "type": _type_json(v.type), "init": v.init}
                         for v in g.locals]
    out["nodes"] = [_node_json(nid, n) for nid, n in g.nodes]
    return out


def dump_document(doc: Document) -> dict[str, Any]:
    """The JSON object of a program file, in the oldest format_version that holds
    it (1 unless the program uses language version 2)."""
    return {
        "format_version": doc.program.version,
        "name": doc.name,
        "graphs": [_graph_json(g) for g in doc.program.graphs],
        "layout": {
            gid: {nid: {"x": x, "y": y} for nid, (x, y) in boxes.items()}
            for gid, boxes in doc.layout.items()
        },
        **({"frames": {gid: [dict(f) for f in fs] for gid, fs in doc.frames.items()}}
           if doc.frames else {}),
        "metadata": thaw(doc.metadata),
    }
