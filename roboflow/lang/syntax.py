"""The ``.rf`` text syntax (spec section 3): a parser with line and column in every
error, and a printer such that ``parse(print(p)) == p``.

    program   := graph+
    graph     := IDENT '{' node* '}'
    node      := IDENT '->' body [';']
    body      := 'Op' '(' operation ',' '[' [IDENT (',' IDENT)*] ']' ')'
               | 'Call' '(' IDENT ',' IDENT ',' IDENT ')' | 'Success' | 'Failure'
    operation := IDENT '(' [param (',' param)*] ')'
    param     := IDENT '=' JSON-value

The grammar names three operation types; the parser accepts any identifier
there so that an unknown type is reported by the validator as E010 with the
list of known types, which tells the user more than a syntax error would.
"""

from __future__ import annotations

import json
import math
import re

from .model import Call, Failure, Graph, Node, Op, Operation, Program, Success
from .problems import Problem, ProgramError
from .values import JSONValue, thaw

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SPACE = re.compile(r"(?:\s+|#[^\n]*)+")
_PUNCT = ("->", "{", "}", "(", ")", "[", "]", ",", ";", "=")


def _reject_constant(name: str) -> JSONValue:
    raise ValueError(f"{name} is not a JSON value")


_DECODER = json.JSONDecoder(parse_constant=_reject_constant)


class _Parser:
    """A recursive-descent parser over the text; positions are character offsets."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.pos = 0

    # -- errors and positions ------------------------------------------------

    def where(self, pos: int) -> tuple[int, int]:
        line = self.text.count("\n", 0, pos) + 1
        column = pos - (self.text.rfind("\n", 0, pos) + 1) + 1
        return line, column

    def fail(self, message: str, pos: int | None = None) -> ProgramError:
        line, column = self.where(self.pos if pos is None else pos)
        return ProgramError(
            [Problem("E000", f"line {line}, column {column}: {message}", line=line, column=column)]
        )

    def found(self) -> str:
        if self.pos >= len(self.text):
            return "the end of the file"
        m = _IDENT.match(self.text, self.pos)
        if m:
            return f"'{m.group()}'"
        return f"'{self.text[self.pos]}'"

    # -- tokens ----------------------------------------------------------------

    def skip(self) -> None:
        m = _SPACE.match(self.text, self.pos)
        if m:
            self.pos = m.end()

    def peek(self, punct: str) -> bool:
        self.skip()
        return self.text.startswith(punct, self.pos)

    def expect(self, punct: str, context: str) -> None:
        if not self.peek(punct):
            raise self.fail(f"expected '{punct}' {context}, found {self.found()}")
        self.pos += len(punct)

    def ident(self, what: str) -> str:
        self.skip()
        m = _IDENT.match(self.text, self.pos)
        if not m:
            raise self.fail(f"expected {what}, found {self.found()}")
        self.pos = m.end()
        return m.group()

    def json_value(self, name: str) -> JSONValue:
        self.skip()
        start = self.pos
        try:
            value, end = _DECODER.raw_decode(self.text, self.pos)
        except json.JSONDecodeError as exc:
            raise self.fail(
                f"the value of parameter '{name}' is not valid JSON ({exc.msg})", exc.pos
            ) from None
        except ValueError as exc:
            raise self.fail(f"the value of parameter '{name}': {exc}", start) from None
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(f"the value of parameter '{name}' must be a finite number", start)
        self.pos = end
        return value

    # -- grammar ---------------------------------------------------------------

    def program(self) -> Program:
        graphs = []
        self.skip()
        while self.pos < len(self.text):
            graphs.append(self.graph())
            self.skip()
        if not graphs:
            raise self.fail("the program is empty: write at least one graph, e.g. 'main { ... }'")
        return Program(tuple(graphs))

    def graph(self) -> Graph:
        gid = self.ident("a graph name")
        self.expect("{", f"after the graph name '{gid}'")
        nodes: list[tuple[str, Node]] = []
        while not self.peek("}"):
            if self.pos >= len(self.text):
                raise self.fail(f"graph '{gid}' is not closed: expected '}}'")
            nodes.append(self.node())
        self.pos += 1
        return Graph(gid, tuple(nodes))

    def node(self) -> tuple[str, Node]:
        nid = self.ident("a node name or '}'")
        self.expect("->", f"after the node name '{nid}'")
        self.skip()
        start = self.pos
        word = self.ident("Op, Call, Success or Failure")
        body: Node
        if word == "Op":
            body = self.op()
        elif word == "Call":
            self.expect("(", "after Call")
            gid = self.ident("the name of the graph to call")
            self.expect(",", "after the called graph's name")
            on_success = self.ident("the node to go to when the call succeeds")
            self.expect(",", "after the success node")
            on_failure = self.ident("the node to go to when the call fails")
            self.expect(")", "to close Call")
            body = Call(gid, on_success, on_failure)
        elif word == "Success":
            body = Success()
        elif word == "Failure":
            body = Failure()
        else:
            raise self.fail(f"expected Op, Call, Success or Failure, found '{word}'", start)
        if self.peek(";"):
            self.pos += 1
        return nid, body

    def op(self) -> Op:
        self.expect("(", "after Op")
        otype = self.ident("an operation (Manipulate, Navigate or LookAt)")
        self.expect("(", f"after the operation '{otype}'")
        params: dict[str, JSONValue] = {}
        if not self.peek(")"):
            while True:
                self.skip()
                at = self.pos
                name = self.ident("a parameter name")
                if name in params:
                    raise self.fail(f"parameter '{name}' is given twice", at)
                self.expect("=", f"after the parameter name '{name}'")
                params[name] = self.json_value(name)
                if not self.peek(","):
                    break
                self.pos += 1
        self.expect(")", f"to close the parameters of {otype}")
        self.expect(",", "after the operation, before its successor list")
        self.expect("[", "to open the successor list")
        successors: list[str] = []
        if not self.peek("]"):
            while True:
                successors.append(self.ident("a successor node name"))
                if not self.peek(","):
                    break
                self.pos += 1
        self.expect("]", "to close the successor list")
        self.expect(")", "to close Op")
        return Op(Operation(otype, params), tuple(successors))


def parse(text: str) -> Program:
    """Parse ``.rf`` text into a program; raises :class:`ProgramError` (E000) with
    the line and column of the first syntax error."""
    return _Parser(text).program()


def _value(value: JSONValue) -> str:
    return json.dumps(thaw(value), ensure_ascii=False, allow_nan=False)


def format_node(node: Node) -> str:
    """The body of one node in ``.rf`` syntax (what follows ``nid ->``)."""
    if isinstance(node, Op):
        params = ", ".join(f"{k}={_value(v)}" for k, v in node.operation.params.items())
        return f"Op({node.operation.type}({params}), [{', '.join(node.successors)}])"
    if isinstance(node, Call):
        return f"Call({node.graph}, {node.on_success}, {node.on_failure})"
    return node.kind


def print_program(program: Program) -> str:
    """Print a program in ``.rf`` syntax; arrows are aligned within each graph."""
    blocks = []
    for graph in program.graphs:
        width = max((len(nid) for nid, _ in graph.nodes), default=0)
        lines = [f"{graph.id} {{"]
        lines += [f"  {nid.ljust(width)} -> {format_node(node)}" for nid, node in graph.nodes]
        lines.append("}")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"
