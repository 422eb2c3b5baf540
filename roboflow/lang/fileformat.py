"""The JSON file format of programs (``programs/NAME.json``).

A file holds the same graphs as the ``.rf`` syntax plus what is not meaning:
the layout of boxes in the editor (kept apart, so a moved box is not a changed
program) and free-form metadata. The pydantic models here are the format: they
check files on the way in and generate the JSON Schema.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .model import Call, Failure, Graph, Node, Op, Operation, Program, Success, is_ident
from .problems import Problem, ProgramError
from .values import JSONValue, json_problem, thaw

FORMAT_VERSION = 1
"""The newest file format this version of RoboFlow reads and the one it writes."""

Ident = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=200)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class OperationFile(_Strict):
    type: Ident = Field(description="Operation type: Manipulate, Navigate or LookAt.")
    params: dict[Ident, Any] = Field(default_factory=dict, description="Parameters.")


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
    success: Ident | None = Field(description="Where to go when the callee reaches Success.")
    failure: Ident | None = Field(description="Where to go when the callee reaches Failure.")


class SuccessNodeFile(_Strict):
    id: Ident
    type: Literal["Success"]


class FailureNodeFile(_Strict):
    id: Ident
    type: Literal["Failure"]


NodeFile = Annotated[
    OpNodeFile | CallNodeFile | SuccessNodeFile | FailureNodeFile, Field(discriminator="type")
]


class GraphFile(_Strict):
    id: Ident
    entry: Ident | None = Field(
        default=None, description="The start node; the first node when omitted."
    )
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


def _node(spec: OpNodeFile | CallNodeFile | SuccessNodeFile | FailureNodeFile) -> Node:
    if isinstance(spec, OpNodeFile):
        return Op(Operation(spec.operation.type, spec.operation.params), tuple(spec.next))
    if isinstance(spec, CallNodeFile):
        return Call(spec.graph, spec.success, spec.failure)
    if isinstance(spec, SuccessNodeFile):
        return Success()
    return Failure()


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
    problems = []
    for g in spec.graphs:
        nodes = [(n.id, _node(n)) for n in g.nodes]
        if g.entry is not None:
            at = next((i for i, (nid, _) in enumerate(nodes) if nid == g.entry), None)
            if at is None:
                problems.append(Problem(
                    "E000", f"graph '{g.id}': entry '{g.entry}' names no node of the graph",
                    graph=g.id,
                ))
            else:
                nodes.insert(0, nodes.pop(at))
        graphs.append(Graph(g.id, tuple(nodes)))
    if problems:
        raise ProgramError(problems)
    layout = {
        gid: {nid: (p.x, p.y) for nid, p in boxes.items()} for gid, boxes in spec.layout.items()
    }
    frames = {gid: [f.model_dump() for f in fs] for gid, fs in spec.frames.items() if fs}
    return Document(Program(tuple(graphs)), spec.name, layout, dict(spec.metadata), frames)


def _node_json(nid: str, node: Node) -> dict[str, Any]:
    if isinstance(node, Op):
        return {
            "id": nid,
            "type": "Op",
            "operation": {"type": node.operation.type, "params": thaw(node.operation.params)},
            "next": list(node.successors),
        }
    if isinstance(node, Call):
        return {
            "id": nid, "type": "Call", "graph": node.graph,
            "success": node.on_success, "failure": node.on_failure,
        }
    return {"id": nid, "type": node.kind}


def dump_document(doc: Document) -> dict[str, Any]:
    """The JSON object of a program file (always the newest format_version)."""
    return {
        "format_version": FORMAT_VERSION,
        "name": doc.name,
        "graphs": [
            {
                "id": g.id,
                "entry": g.entry,
                "nodes": [_node_json(nid, n) for nid, n in g.nodes],
            }
            for g in doc.program.graphs
        ],
        "layout": {
            gid: {nid: {"x": x, "y": y} for nid, (x, y) in boxes.items()}
            for gid, boxes in doc.layout.items()
        },
        **({"frames": {gid: [dict(f) for f in fs] for gid, fs in doc.frames.items()}}
           if doc.frames else {}),
        "metadata": thaw(doc.metadata),
    }
