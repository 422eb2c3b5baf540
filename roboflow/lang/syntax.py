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
from .values import MAX_NESTING, JSONValue, json_problem, thaw

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
# One match per token: skip blanks and comments, then an identifier, an arrow, or
# any other single character (the grammar rejects what it does not expect).
_TOKEN = re.compile(r"(?:\s+|#[^\n]*)*([A-Za-z_][A-Za-z0-9_]*|->|\S)?")
_SPACE = re.compile(r"(?:\s+|#[^\n]*)*")
# The fast path: an Op node whose parameters are all JSON scalars (the usual case)
# is matched by one regular expression instead of token by token. It accepts a
# subset of the grammar only; anything else (comments inside, arrays, escapes,
# duplicate names) falls back to the general parser, which gives the same result
# or the error with its position.
_I = r"[A-Za-z_][A-Za-z0-9_]*"
_S = r"\s*"
_SCALAR = r'"[^"\\\x00-\x1f]*"|-?(?:0|[1-9][0-9]*)(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?|true|false|null'
_P = rf"{_I}{_S}={_S}(?:{_SCALAR}){_S}"
_FAST_OP = re.compile(
    rf"({_I}){_S}->{_S}Op{_S}\({_S}({_I}){_S}\({_S}((?:{_P}(?:,{_S}{_P})*)?)\){_S},{_S}"
    rf"\[{_S}((?:{_I}{_S}(?:,{_S}{_I}{_S})*)?)\]{_S}\)(?:{_S};)?",
    re.ASCII,
)
_FAST_PARAM = re.compile(rf"({_I}){_S}={_S}({_SCALAR})", re.ASCII)
_FAST_SUCC = re.compile(_I, re.ASCII)
_CONSTANTS: dict[str, JSONValue] = {"true": True, "false": False, "null": None}
_IDENT_START = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_")
_EOF = ""


def _reject_constant(name: str) -> JSONValue:
    raise ValueError(f"{name} is not a JSON value")


_DECODER = json.JSONDecoder(parse_constant=_reject_constant)


class _Parser:
    """A recursive-descent parser over a one-token lookahead.

    ``tok`` is the current token's text (``""`` at the end of the text) and ``end``
    the offset just after it; the token starts at ``end - len(tok)``.
    """

    def __init__(self, text: str, *, fast: bool = True) -> None:
        self.text = text
        self.fast = fast
        self.end = 0
        self.tok = _EOF
        self.advance()

    def advance(self) -> None:
        m = _TOKEN.match(self.text, self.end)
        self.tok = m.group(1) or _EOF  # type: ignore[union-attr]
        self.end = m.end()  # type: ignore[union-attr]

    @property
    def at(self) -> int:
        return self.end - len(self.tok)

    # -- errors and positions ------------------------------------------------

    def where(self, pos: int) -> tuple[int, int]:
        line = self.text.count("\n", 0, pos) + 1
        column = pos - (self.text.rfind("\n", 0, pos) + 1) + 1
        return line, column

    def fail(self, message: str, pos: int | None = None) -> ProgramError:
        line, column = self.where(self.at if pos is None else pos)
        return ProgramError(
            [Problem("E000", f"line {line}, column {column}: {message}", line=line, column=column)]
        )

    def found(self) -> str:
        return "the end of the file" if self.tok == _EOF else f"'{self.tok}'"

    # -- tokens ----------------------------------------------------------------

    def expect(self, punct: str, context: str) -> None:
        if self.tok != punct:
            raise self.fail(f"expected '{punct}' {context}, found {self.found()}")
        self.advance()

    def accept(self, punct: str) -> bool:
        if self.tok == punct:
            self.advance()
            return True
        return False

    def ident(self, what: str) -> str:
        name = self.tok
        if name[:1] not in _IDENT_START or not name:
            raise self.fail(f"expected {what}, found {self.found()}")
        self.advance()
        return name

    def json_value(self, name: str, start: int) -> JSONValue:
        try:
            value, end = _DECODER.raw_decode(self.text, start)
        except json.JSONDecodeError as exc:
            raise self.fail(
                f"the value of parameter '{name}' is not valid JSON ({exc.msg})", exc.pos
            ) from None
        except ValueError as exc:
            raise self.fail(f"the value of parameter '{name}': {exc}", start) from None
        except RecursionError:
            raise self.fail(f"the value of parameter {name}: nested more than "
                            f"{MAX_NESTING} levels deep; flatten it", start) from None
        unfit = json_problem(value, name)
        if unfit is not None:
            raise self.fail(f"the value of parameter {unfit}", start)
        self.end = end
        self.advance()
        return value

    # -- grammar ---------------------------------------------------------------

    def program(self) -> Program:
        graphs = []
        while self.tok != _EOF:
            graphs.append(self.graph())
        if not graphs:
            raise self.fail("the program is empty: write at least one graph, e.g. 'main { ... }'")
        return Program(tuple(graphs))

    def graph(self) -> Graph:
        gid = self.ident("a graph name")
        self.expect("{", f"after the graph name '{gid}'")
        nodes: list[tuple[str, Node]] = []
        while not self.accept("}"):
            if self.tok == _EOF:
                raise self.fail(f"graph '{gid}' is not closed: expected '}}'")
            fast = self.fast_op() if self.fast else None
            nodes.append(fast or self.node())
        return Graph(gid, tuple(nodes))

    def node(self) -> tuple[str, Node]:
        nid = self.ident("a node name or '}'")
        self.expect("->", f"after the node name '{nid}'")
        start = self.at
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
        self.accept(";")
        return nid, body

    def fast_op(self) -> tuple[str, Node] | None:
        """The node at the current token if it is a plain Op (see ``_FAST_OP``)."""
        m = _FAST_OP.match(self.text, self.at)
        if m is None:
            return None
        nid, otype, param_text, succ_text = m.groups()
        params: dict[str, JSONValue] = {}
        for name, raw in _FAST_PARAM.findall(param_text):
            if name in params:
                return None
            if raw[0] == '"':
                value: JSONValue = raw[1:-1]
            elif raw in _CONSTANTS:
                value = _CONSTANTS[raw]
            else:
                value = json.loads(raw)
                if isinstance(value, float) and not math.isfinite(value):
                    return None
            params[name] = value
        self.end = m.end()
        self.advance()
        successors = tuple(_FAST_SUCC.findall(succ_text))
        return nid, Op(Operation(otype, params), successors)

    def op(self) -> Op:
        self.expect("(", "after Op")
        otype = self.ident("an operation (Manipulate, Navigate or LookAt)")
        self.expect("(", f"after the operation '{otype}'")
        params: dict[str, JSONValue] = {}
        if not self.accept(")"):
            while True:
                at = self.at
                name = self.ident("a parameter name")
                if name in params:
                    raise self.fail(f"parameter '{name}' is given twice", at)
                if self.tok != "=":
                    raise self.fail(f"expected '=' after the parameter name '{name}', "
                                    f"found {self.found()}")
                # the value starts after '=' and blanks: read it with the JSON decoder
                start = _SPACE.match(self.text, self.end).end()  # type: ignore[union-attr]
                params[name] = self.json_value(name, start)
                if not self.accept(","):
                    break
            self.expect(")", f"to close the parameters of {otype}")
        self.expect(",", "after the operation, before its successor list")
        self.expect("[", "to open the successor list")
        successors: list[str] = []
        if not self.accept("]"):
            while True:
                successors.append(self.ident("a successor node name"))
                if not self.accept(","):
                    break
            self.expect("]", "to close the successor list")
        self.expect(")", "to close Op")
        return Op(Operation(otype, params), tuple(successors))


def parse(text: str) -> Program:
    """Parse ``.rf`` text into a program; raises :class:`ProgramError` (E000) with
    the line and column of the first syntax error."""
    return _Parser(text).program()


def _value(value: JSONValue) -> str:
    return json.dumps(thaw(value), ensure_ascii=False, allow_nan=False)


def _unconnected(node: Node) -> bool:
    return isinstance(node, Op | Call) and None in node.targets()


def format_node(node: Node) -> str:
    """The body of one node in ``.rf`` syntax (what follows ``nid ->``); an output
    that is not connected is written ``?``, which :func:`print_program` refuses."""
    if isinstance(node, Op):
        params = ", ".join(f"{k}={_value(v)}" for k, v in node.operation.params.items())
        succ = ", ".join(s or "?" for s in node.successors)
        return f"Op({node.operation.type}({params}), [{succ}])"
    if isinstance(node, Call):
        return f"Call({node.graph}, {node.on_success or '?'}, {node.on_failure or '?'})"
    return node.kind


def print_program(program: Program, *, draft: bool = False) -> str:
    """Print a program in ``.rf`` syntax; arrows are aligned within each graph.

    An output that is not connected has no ``.rf`` form: that raises
    :class:`ProgramError` (E007), unless ``draft`` asks for ``?`` in its place
    (for showing a draft, not for parsing back)."""
    if not draft:
        for g in program.graphs:
            for nid, node in g.nodes:
                if _unconnected(node):
                    raise ProgramError([Problem(
                        "E007", f"node '{nid}' has an output that is not connected, which "
                                f".rf text cannot show: connect it first", graph=g.id, node=nid)])
    blocks = []
    for graph in program.graphs:
        width = max((len(nid) for nid, _ in graph.nodes), default=0)
        lines = [f"{graph.id} {{"]
        lines += [f"  {nid.ljust(width)} -> {format_node(node)}" for nid, node in graph.nodes]
        lines.append("}")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"
