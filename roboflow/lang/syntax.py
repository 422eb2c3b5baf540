"""The ``.rf`` text syntax (spec sections 3 and 7.3): a parser with line and column
in every error, and a printer such that ``parse(print(p)) == p``.

    program   := graph+
    graph     := IDENT ['(' [pdecl (',' pdecl)*] ')'] '{' vardecl* node* '}'
    pdecl     := IDENT ':' type
    vardecl   := 'var' IDENT ':' type '=' literal [';']
    type      := 'bool' | 'int' '[' SINT '..' SINT ']' | 'enum' '(' STRING (',' STRING)* ')'
    node      := IDENT '->' body [';']
    body      := 'Op' '(' operation ',' '[' [IDENT (',' IDENT)*] ']' ')'
               | 'Call' '(' IDENT ['(' [expr (',' expr)*] ')'] ',' IDENT ',' IDENT ')'
               | 'Set' '(' IDENT ',' expr ',' IDENT ')'
               | 'Test' '(' expr ',' IDENT ',' IDENT ')'
               | 'Success' | 'Failure'
    operation := IDENT '(' [param (',' param)*] ')'
    param     := IDENT '=' (JSON-value | '$' IDENT)
    expr      := or ; or := and ('or' and)* ; and := not ('and' not)*
    not       := 'not' not | cmp ; cmp := sum [('=='|'!='|'<'|'<='|'>'|'>=') sum]
    sum       := unary (('+'|'-') unary)* ; unary := '-' unary | atom
    atom      := INT | 'true' | 'false' | STRING | IDENT | '(' expr ')'

A version 1 text is parsed exactly as before: every version 2 form starts
with a token that version 1 rejects there.

The grammar names three operation types; the parser accepts any identifier
there so that an unknown type is reported by the validator as E010 with the
list of known types, which tells the user more than a syntax error would.
"""

from __future__ import annotations

import json
import math
import re
from typing import assert_never

from .model import (
    Binary,
    BoolType,
    Call,
    EnumType,
    Expr,
    Failure,
    Graph,
    IntType,
    Lit,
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
    Unary,
    Value,
    Var,
    value_text,
)
from .problems import Problem, ProgramError
from .values import MAX_NESTING, JSONValue, VarRef, json_problem, thaw

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
# One match per token: skip blanks and comments, then an identifier, an arrow, or
# any other single character (the grammar rejects what it does not expect).
_TOKEN = re.compile(r"(?:\s+|#[^\n]*)*([A-Za-z_][A-Za-z0-9_]*|->|==|!=|<=|>=|\.\.|[0-9]+|\S)?")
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
RESERVED = frozenset({"true", "false", "not", "and", "or"})
"""Words that cannot name a variable (spec 7.3)."""
_COMPARE = frozenset({"==", "!=", "<", "<=", ">", ">="})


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
        params: list[Param] = []
        if self.accept("(") and not self.accept(")"):
            while True:
                name = self.variable("a parameter name")
                self.expect(":", f"after the parameter name '{name}'")
                params.append(Param(name, self.type()))
                if not self.accept(","):
                    break
            self.expect(")", f"to close the parameters of graph '{gid}'")
        self.expect("{", f"after the graph name '{gid}'"
                    + ("" if params else " (or '(' and its parameters)"))
        local: list[Local] = []
        while self.tok == "var" and self.peek()[:1] in _IDENT_START:
            self.advance()
            name = self.variable("a variable name")
            self.expect(":", f"after the variable name '{name}'")
            t = self.type()
            self.expect("=", f"after the type of '{name}': give its initial value")
            local.append(Local(name, t, self.literal(name)))
            self.accept(";")
        nodes: list[tuple[str, Node]] = []
        while not self.accept("}"):
            if self.tok == _EOF:
                raise self.fail(f"graph '{gid}' is not closed: expected '}}'")
            fast = self.fast_op() if self.fast else None
            nodes.append(fast or self.node())
        return Graph(gid, tuple(nodes), tuple(params), tuple(local))

    # -- version 2: declarations -------------------------------------------------

    def peek(self) -> str:
        """The token after the current one."""
        m = _TOKEN.match(self.text, self.end)
        return m.group(1) or _EOF  # type: ignore[union-attr]

    def variable(self, what: str) -> str:
        at = self.at
        name = self.ident(what)
        if name in RESERVED:
            raise self.fail(f"'{name}' cannot name a variable: it is a word of expressions", at)
        return name

    def type(self) -> Type:
        at = self.at
        word = self.ident("a type: bool, int[lo..hi] or enum(...)")
        if word == "bool":
            return BoolType()
        if word == "int":
            self.expect("[", "after int: write int[lo..hi]")
            lo = self.sint("the lowest value of the range")
            self.expect("..", "between the two bounds of the range")
            hi = self.sint("the highest value of the range")
            self.expect("]", "to close the range")
            return IntType(lo, hi)
        if word == "enum":
            self.expect("(", 'after enum: write enum("a", "b")')
            symbols = [self.string("a symbol of the enum (a quoted string)")]
            while self.accept(","):
                symbols.append(self.string("a symbol of the enum (a quoted string)"))
            self.expect(")", "to close the enum")
            return EnumType(tuple(symbols))
        raise self.fail(f"expected a type (bool, int[lo..hi] or enum(...)), found '{word}'", at)

    def sint(self, what: str) -> int:
        """``['-'] INT`` with the sign written directly before the digits."""
        at = self.at
        negative = self.tok == "-" and self.text[self.end:self.end + 1].isdigit()
        if negative:
            self.advance()
        if not self.tok.isdigit():
            raise self.fail(f"expected {what} (an integer), found {self.found()}", at)
        value = int(self.tok)
        self.advance()
        return -value if negative else value

    def string(self, what: str) -> str:
        at = self.at
        if self.tok != '"':
            raise self.fail(f"expected {what}, found {self.found()}")
        try:
            value, end = _DECODER.raw_decode(self.text, at)
        except ValueError as exc:
            raise self.fail(f"a string that is not valid JSON ({getattr(exc, 'msg', exc)})",
                            at) from None
        self.end = end
        self.advance()
        return str(value)

    def literal(self, name: str) -> Value:
        if self.tok in ("true", "false"):
            value = self.tok == "true"
            self.advance()
            return value
        if self.tok == '"':
            return self.string(f"the initial value of '{name}'")
        return self.sint(f"the initial value of '{name}' (an integer, true, false or "
                         f"a quoted string)")

    # -- version 2: expressions --------------------------------------------------

    def expr(self) -> Expr:
        e = self.conj()
        while self.accept("or"):
            e = Binary("or", e, self.conj())
        return e

    def conj(self) -> Expr:
        e = self.negation()
        while self.accept("and"):
            e = Binary("and", e, self.negation())
        return e

    def negation(self) -> Expr:
        if self.accept("not"):
            return Unary("not", self.negation())
        return self.comparison()

    def comparison(self) -> Expr:
        e = self.sum()
        if self.tok in _COMPARE:
            op = self.tok
            self.advance()
            e = Binary(op, e, self.sum())
            if self.tok in _COMPARE:
                raise self.fail(f"comparisons do not chain: write (a {op} b) and "
                                f"(b {self.tok} c)")
        return e

    def sum(self) -> Expr:
        e = self.unary()
        while self.tok in ("+", "-"):
            op = self.tok
            self.advance()
            e = Binary(op, e, self.unary())
        return e

    def unary(self) -> Expr:
        if self.accept("-"):
            return Unary("-", self.unary())
        return self.atom()

    def atom(self) -> Expr:
        tok = self.tok
        if tok.isdigit():
            self.advance()
            return Lit(int(tok))
        if tok in ("true", "false"):
            self.advance()
            return Lit(tok == "true")
        if tok == '"':
            return Lit(self.string("a string"))
        if self.accept("("):
            e = self.expr()
            self.expect(")", "to close the parenthesis")
            return e
        if tok[:1] in _IDENT_START and tok not in RESERVED:
            self.advance()
            return Var(tok)
        raise self.fail(f"expected an expression (a number, true, false, a quoted string, "
                        f"a variable or '('), found {self.found()}")

    def node(self) -> tuple[str, Node]:
        nid = self.ident("a node name or '}'")
        self.expect("->", f"after the node name '{nid}'")
        start = self.at
        word = self.ident("Op, Call, Set, Test, Success or Failure")
        body: Node
        if word == "Op":
            body = self.op()
        elif word == "Call":
            self.expect("(", "after Call")
            gid = self.ident("the name of the graph to call")
            args: list[Expr] = []
            if self.accept("(") and not self.accept(")"):
                args.append(self.expr())
                while self.accept(","):
                    args.append(self.expr())
                self.expect(")", f"to close the arguments of '{gid}'")
            self.expect(",", "after the called graph" + ("" if args else " (or its arguments)"))
            on_success = self.ident("the node to go to when the call succeeds")
            self.expect(",", "after the success node")
            on_failure = self.ident("the node to go to when the call fails")
            self.expect(")", "to close Call")
            body = Call(gid, on_success, on_failure, tuple(args))
        elif word == "Set":
            self.expect("(", "after Set")
            var = self.variable("the variable to set")
            self.expect(",", f"after the variable '{var}'")
            e = self.expr()
            self.expect(",", "after the expression")
            nxt = self.ident("the node to go to next")
            self.expect(")", "to close Set")
            body = Set(var, e, nxt)
        elif word == "Test":
            self.expect("(", "after Test")
            e = self.expr()
            self.expect(",", "after the expression")
            on_true = self.ident("the node to go to when it is true")
            self.expect(",", "after the true node")
            on_false = self.ident("the node to go to when it is false")
            self.expect(")", "to close Test")
            body = Test(e, on_true, on_false)
        elif word == "Success":
            body = Success()
        elif word == "Failure":
            body = Failure()
        else:
            raise self.fail(f"expected Op, Call, Set, Test, Success or Failure, found '{word}'",
                            start)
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
                if self.text[start:start + 1] == "$":
                    self.advance()
                    if self.text[self.end:self.end + 1] not in _IDENT_START:
                        raise self.fail(f"expected a variable name directly after '$' in "
                                        f"parameter '{name}'", self.end)
                    self.advance()
                    params[name] = VarRef(self.variable("a variable name"))
                else:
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


def parse_expr(text: str) -> Expr:
    """Parse one expression (spec 7.3, as the JSON file format and the editor write
    them); raises :class:`ProgramError` (E000) with the column of the error."""
    parser = _Parser(text, fast=False)
    e = parser.expr()
    if parser.tok != _EOF:
        raise parser.fail(f"unexpected {parser.found()} after the expression")
    return e


def parse_type(text: str) -> Type:
    """Parse a type: ``bool``, ``int[lo..hi]`` or ``enum("a", ...)``."""
    parser = _Parser(text, fast=False)
    t = parser.type()
    if parser.tok != _EOF:
        raise parser.fail(f"unexpected {parser.found()} after the type")
    return t


def _value(value: JSONValue) -> str:
    if isinstance(value, VarRef):
        return f"${value.name}"
    return json.dumps(thaw(value), ensure_ascii=False, allow_nan=False)


_LEVEL = {"or": 1, "and": 2, "==": 4, "!=": 4, "<": 4, "<=": 4, ">": 4, ">=": 4,
          "+": 5, "-": 5}
"""How tightly each binary operator binds (``not`` is 3, unary minus 6, atoms 7)."""


def _level(e: Expr) -> int:
    match e:
        case Binary(op=op):
            return _LEVEL[op]
        case Unary(op=op):
            return 3 if op == "not" else 6
        case Lit(value=v) if isinstance(v, int) and not isinstance(v, bool) and v < 0:
            return 6  # written as a minus sign before digits
        case Lit() | Var():
            return 7
    assert_never(e)


def format_expr(e: Expr) -> str:
    """An expression in the text syntax, with the parentheses it needs and no more:
    ``parse_expr(format_expr(e)) == e`` for every expression the parser makes."""
    match e:
        case Lit(value=v):
            return value_text(v)
        case Var(name=name):
            return name
        case Unary(op=op, operand=x):
            inner = format_expr(x)
            if _level(x) < _level(e):
                inner = f"({inner})"
            return f"not {inner}" if op == "not" else f"-{inner}"
        case Binary(op=op, left=a, right=b):
            level = _LEVEL[op]
            # left-associative; a comparison does not chain, so either side that is
            # a comparison (or looser) takes parentheses
            left, right = format_expr(a), format_expr(b)
            if _level(a) < level or (level == 4 and _level(a) == 4):
                left = f"({left})"
            if _level(b) <= level:
                right = f"({right})"
            return f"{left} {op} {right}"
    assert_never(e)



def _unconnected(node: Node) -> bool:
    return None in node.targets()


def format_node(node: Node) -> str:
    """The body of one node in ``.rf`` syntax (what follows ``nid ->``); an output
    that is not connected is written ``?``, which :func:`print_program` refuses."""
    match node:
        case Op(operation=o, successors=succ):
            params = ", ".join(f"{k}={_value(v)}" for k, v in o.params.items())
            return f"Op({o.type}({params}), [{', '.join(s or '?' for s in succ)}])"
        case Call(graph=g, on_success=ns, on_failure=nf, args=args):
            callee = f"{g}({', '.join(format_expr(a) for a in args)})" if args else g
            return f"Call({callee}, {ns or '?'}, {nf or '?'})"
        case Set(var=x, expr=e, next=n):
            return f"Set({x}, {format_expr(e)}, {n or '?'})"
        case Test(expr=e, on_true=t, on_false=f):
            return f"Test({format_expr(e)}, {t or '?'}, {f or '?'})"
        case Success() | Failure():
            return node.kind
    assert_never(node)


def format_header(graph: Graph) -> list[str]:
    """A graph's first line and its declarations, in ``.rf`` syntax."""
    params = ", ".join(f"{p.name}: {p.type}" for p in graph.params)
    lines = [f"{graph.id}({params}) {{" if graph.params else f"{graph.id} {{"]
    lines += [f"  var {v.name}: {v.type} = {value_text(v.init)}" for v in graph.locals]
    return lines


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
        lines = format_header(graph)
        lines += [f"  {nid.ljust(width)} -> {format_node(node)}" for nid, node in graph.nodes]
        lines.append("}")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"
