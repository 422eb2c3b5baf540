"""The abstract syntax of RoboFlow programs (spec section 1), as immutable values.

    P ::= nil | gid { G } P
    G ::= nil | nid -> N :: G
    N ::= Op(O, nids) | Call(gid, nid_s, nid_f) | Success | Failure
    O ::= Manipulate(params) | Navigate(params) | LookAt(params)

An output that is not connected yet (a draft in the editor) has ``None`` as
its successor; it is reported as E007 and cannot be written in ``.rf`` text.

Graphs and programs are *lists*, as in the spec: duplicate ids are
representable so that the validator can report them (E001, E002) instead of a
parser silently dropping one. The entry of a graph is its first node and the
main graph is the first graph.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

from .values import JSONValue, Params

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
    """``Call(gid, nid_s, nid_f)``: run graph ``graph`` as a procedure."""

    graph: str
    on_success: str | None
    on_failure: str | None

    kind: ClassVar[str] = "Call"

    def targets(self) -> tuple[str | None, ...]:
        return (self.on_success, self.on_failure)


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


Node = Op | Call | Success | Failure


@dataclass(frozen=True, slots=True)
class Graph:
    """A graph ``gid { G }``: an ordered list of ``(nid, node)``; the first is the entry."""

    id: str
    nodes: tuple[tuple[str, Node], ...] = ()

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
