"""Linking: a Call may name another saved program, whose main graph it runs.

The linker turns a document plus a way to find other programs by name into
one program P (spec section 1 knows only graph ids). A linked program's main
graph takes the program's name as its graph id, so ``Call(stack_cups, ...)``
runs the main graph of ``stack_cups`` whatever that graph is called inside its
own file; its other graphs keep their ids, and an id that clashes with one
already in P is reported as E001 rather than silently shadowed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from .fileformat import Document
from .model import Call, Graph, Program
from .problems import Problem, ProgramError

Finder = Callable[[str], Document | None]
"""Returns the saved program of that name, None if there is none; raises
:class:`ProgramError` if it exists but cannot be read."""


def _rename_calls(graph: Graph, old: str, new: str) -> Graph:
    nodes = tuple(
        (nid, replace(node, graph=new) if isinstance(node, Call) and node.graph == old else node)
        for nid, node in graph.nodes
    )
    return replace(graph, id=new if graph.id == old else graph.id, nodes=nodes)


def link(doc: Document, find: Finder) -> tuple[Program, list[Problem]]:
    """Return ``doc``'s program with every program it calls (transitively) appended,
    and the problems met while loading them (E000 in a callee file, E001 clashes)."""
    graphs = list(doc.program.graphs)
    owner = {g.id: doc.name or "this program" for g in graphs}
    problems: list[Problem] = []
    tried: set[str] = set()
    i = 0
    while i < len(graphs):
        for nid, node in graphs[i].nodes:
            name = node.graph if isinstance(node, Call) else None
            if name is None or name in owner or name in tried:
                continue
            tried.add(name)
            try:
                callee = find(name)
            except ProgramError as exc:
                for p in exc.problems:
                    problems.append(replace(
                        p, message=f"program '{name}' (called from {graphs[i].id}.{nid}) "
                                   f"cannot be read: {p.message}",
                        graph=graphs[i].id, node=nid, line=None, column=None,
                    ))
                continue
            if callee is None or not callee.program.graphs:
                continue  # the validator reports E008
            main_id = callee.program.graphs[0].id
            for g in callee.program.graphs:
                g = _rename_calls(g, main_id, name)
                if g.id in owner:
                    problems.append(Problem(
                        "E001",
                        f"graph '{g.id}' of program '{name}' has the same id as a graph of "
                        f"{owner[g.id]}: rename one of them",
                        graph=g.id,
                    ))
                    continue
                owner[g.id] = f"program '{name}'"
                graphs.append(g)
        i += 1
    return Program(tuple(graphs)), problems
