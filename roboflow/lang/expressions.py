"""Expressions over a frame's variables (spec 7.1): their static types and their
compiled form.

Types are checked by kind (section 7.1): every ``int[lo..hi]`` and every
integer literal is of kind int, two enum types are the same when their symbol
lists are equal, and a string literal takes the enum type of the other operand
(or of where it is stored). :func:`infer` gives an expression's type and the
type errors it holds, each as a message a user can act on; the validator turns
them into E012 (E013 for a Call's arguments).

:func:`compile_expr` turns an expression into one Python function of the
frame's variable slots, built once per node when a :class:`~.semantics.Machine`
is made, so a step evaluates it with no walk over the tree. The program has
been type checked by then, so Python's operators are the language's: ``+``
and ``-`` on ints, ``==`` on two values of one type, ``and``/``or``/``not``
on bools (both sides of ``and``/``or`` are free of side effects, so Python's
short cut changes no result).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import assert_never

from .model import Binary, BoolType, EnumType, Expr, IntType, Lit, Type, Unary, Value, Var

Compiled = Callable[[Sequence[Value]], Value]
"""An expression as a function of the frame's variable slots."""


@dataclass(frozen=True, slots=True)
class _IntKind:
    """The type of an int expression: kind int, no range (a range is checked only
    where a value is stored)."""

    def __str__(self) -> str:
        return "int"


@dataclass(frozen=True, slots=True)
class _Symbol:
    """The type of a string literal before it meets an enum: its text."""

    text: str


INT = _IntKind()
BOOL = BoolType()
Static = BoolType | _IntKind | EnumType | _Symbol | None
"""An expression's static type; None where an error already said it is wrong (so
one mistake is reported once, not at every operator above it)."""


def kind_of(t: Type) -> BoolType | _IntKind | EnumType:
    """The kind a declared type checks by: ``int[0..3]`` and ``int[5..9]`` are one."""
    return INT if isinstance(t, IntType) else t


def describe(t: Static | Type) -> str:
    match t:
        case BoolType():
            return "bool"
        case _IntKind() | IntType():
            return "int"
        case EnumType():
            return str(t)
        case _Symbol(text=text):
            return f'the string "{text}"'
        case None:
            return "?"
    assert_never(t)


def variables_read(e: Expr) -> Iterator[str]:
    """The names of the variables ``e`` reads, in order, with repeats."""
    match e:
        case Var(name=name):
            yield name
        case Lit():
            return
        case Unary(operand=x):
            yield from variables_read(x)
        case Binary(left=a, right=b):
            yield from variables_read(a)
            yield from variables_read(b)
        case _:
            assert_never(e)


def infer(e: Expr, scope: Mapping[str, Type], errors: list[str]) -> Static:
    """The static type of ``e`` among the variables of ``scope``; appends a message to
    ``errors`` for each type error. An undeclared variable is E011, reported by the
    caller: here it is only of no type."""
    match e:
        case Lit(value=v):
            if isinstance(v, bool):
                return BOOL
            if isinstance(v, int):
                return INT
            return _Symbol(v)
        case Var(name=name):
            t = scope.get(name)
            return None if t is None else kind_of(t)
        case Unary(op=op, operand=x):
            tx = infer(x, scope, errors)
            want = BOOL if op == "not" else INT
            if tx is not None and tx != want:
                errors.append(f"'{op}' takes {describe(want)}, not {describe(tx)}")
            return want
        case Binary(op=op, left=a, right=b):
            ta, tb = infer(a, scope, errors), infer(b, scope, errors)
            if op in ("and", "or"):
                _both(op, ta, tb, BOOL, errors)
                return BOOL
            if op in ("+", "-"):
                _both(op, ta, tb, INT, errors)
                return INT
            if op in ("<", "<=", ">", ">="):
                _both(op, ta, tb, INT, errors)
                return BOOL
            if op in ("==", "!="):
                _comparable(op, ta, tb, errors)
                return BOOL
            raise ValueError(f"unknown operator {op!r}")
    assert_never(e)


def _both(op: str, ta: Static, tb: Static, want: Static, errors: list[str]) -> None:
    for side, t in (("left", ta), ("right", tb)):
        if t is not None and t != want:
            errors.append(f"'{op}' takes {describe(want)} on both sides; its {side} side is "
                          f"{describe(t)}")


def _comparable(op: str, ta: Static, tb: Static, errors: list[str]) -> None:
    if ta is None or tb is None:
        return
    if isinstance(ta, _Symbol) and isinstance(tb, _Symbol):
        errors.append(f"'{op}' compares two string literals: compare a variable with one")
    elif isinstance(ta, _Symbol) or isinstance(tb, _Symbol):
        symbol, other = (ta, tb) if isinstance(ta, _Symbol) else (tb, ta)
        assert isinstance(symbol, _Symbol) and not isinstance(other, _Symbol)
        problem = fits_type(symbol, other)
        if problem:
            errors.append(f"'{op}': {problem}")
    elif ta != tb:
        errors.append(f"'{op}' compares {describe(ta)} with {describe(tb)}: both sides must "
                      f"be of one type")


def fits_type(t: Static, target: Type | BoolType | _IntKind | EnumType) -> str:
    """Why a value of static type ``t`` cannot be stored in (or compared with) a
    ``target``; "" when it can. A string literal fits an enum that has it."""
    if t is None:
        return ""
    want = kind_of(target) if isinstance(target, IntType) else target
    if isinstance(t, _Symbol):
        if isinstance(want, EnumType):
            if t.text in want.symbols:
                return ""
            return (f'"{t.text}" is not a symbol of {want}: use one of '
                    + ", ".join(f'"{s}"' for s in want.symbols))
        return f'the string "{t.text}" is not {describe(want)}'
    if t != want:
        return f"{describe(t)} is not {describe(want)}"
    return ""


# -- compiled form ---------------------------------------------------------------------

_PYTHON = {"and": "and", "or": "or", "==": "==", "!=": "!=", "<": "<", "<=": "<=",
           ">": ">", ">=": ">=", "+": "+", "-": "-"}


def _source(e: Expr, slots: Mapping[str, int]) -> str:
    match e:
        case Lit(value=v):
            return repr(v)  # a bool, an int or a str: their reprs are Python literals
        case Var(name=name):
            return f"r[{slots[name]}]"
        case Unary(op=op, operand=x):
            return f"(not {_source(x, slots)})" if op == "not" else f"(-{_source(x, slots)})"
        case Binary(op=op, left=a, right=b):
            return f"({_source(a, slots)} {_PYTHON[op]} {_source(b, slots)})"
    assert_never(e)


def compile_expr(e: Expr, slots: Mapping[str, int]) -> Compiled:
    """``e`` as a function of the frame's slots (``slots``: variable -> index). The
    source is made from the tree alone (names become indices, literals their
    reprs), so nothing a user wrote is run as Python."""
    f: Compiled = eval(f"lambda r: {_source(e, slots)}", {"__builtins__": {}})  # noqa: S307
    return f


def eval_expr(e: Expr, env: Mapping[str, Value]) -> Value:
    """The value of ``e`` with the variables of ``env`` (the debugger's conditions,
    the reference check): walks the tree, for a one-off evaluation."""
    match e:
        case Lit(value=v):
            return v
        case Var(name=name):
            return env[name]
        case Unary(op=op, operand=inner):
            v = eval_expr(inner, env)
            return (not v) if op == "not" else -int(v)
        case Binary(op=op, left=a, right=b):
            x, y = eval_expr(a, env), eval_expr(b, env)
            match op:
                case "and":
                    return bool(x) and bool(y)
                case "or":
                    return bool(x) or bool(y)
                case "==":
                    return x == y
                case "!=":
                    return x != y
                case "+":
                    return int(x) + int(y)
                case "-":
                    return int(x) - int(y)
                case "<":
                    return int(x) < int(y)
                case "<=":
                    return int(x) <= int(y)
                case ">":
                    return int(x) > int(y)
                case ">=":
                    return int(x) >= int(y)
            raise ValueError(f"unknown operator {op!r}")
    assert_never(e)
