"""Properties of a program's runs, in the specification patterns of Dwyer, Avrunin
and Corbett (ICSE 1999), which end users can read (issue 19).

A property is a pattern over the steps of a run, within a scope::

    never A [SCOPE]              absence: no step in the scope is an A
    eventually A [SCOPE]         existence: some step in the scope is an A
    always A [SCOPE]             universality: every step in the scope is an A
    A precedes B [SCOPE]         precedence: no B in the scope before the first A
    after A eventually B [SCOPE] response: every A in the scope is followed by a B
                                 (also written ``A leads to B``)

    SCOPE:  before A | after A | between A and B

``before A`` is the run up to the first A (none: the scope is empty, as Dwyer et
al. have it); ``after A`` the run from the first A on; ``between A and B`` each
stretch from an A to the next B (a stretch the run leaves open does not count).
No scope: the whole run.

An atom A is one of:

- ``success``, ``failure``, ``end``: the run ends so (``end``: either way);
- an operation, by its type and, in parentheses, the value of one of its
  parameters (``Manipulate(open_drawer)``, ``Navigate(kitchen)``) or a
  parameter by name (``Navigate(location=kitchen)``), with ``=OUTCOME`` for a
  step that had that outcome (``Manipulate(open_drawer)=success``);
- ``node G.N`` (``=OUTCOME`` likewise): a step of that node, of any kind;
- ``{EXPR}``: a bool expression over variables (``{thrown >= 2}``), read in the
  innermost frame that has every variable it names (false where none has).

The steps are those of the small-step semantics, and the end of the run is a
step of its own (the one ``success``, ``failure`` and ``end`` are about). A
property is checked over every finite run; a run that never ends is the
business of the livelock check (:mod:`.verify`).

Each property becomes a small monitor, whose state the model checker keeps
with the program's: :meth:`Property.start`, :meth:`Property.step`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from .expressions import eval_expr, variables_read
from .model import Expr, Value
from .syntax import parse_expr

Pattern = Literal["absence", "existence", "universality", "precedence", "response"]
ScopeKind = Literal["global", "before", "after", "between"]


class PropertyError(ValueError):
    """A property that cannot be read: says where and what is expected."""


@dataclass(frozen=True, slots=True)
class Event:
    """One step of a run, as properties see it: the node stepped (or the end of
    the run, ``kind == "end"``), its operation and outcome, and the frames'
    variables after the step (innermost first)."""

    kind: str  # Op, Call, Set, Test, Success, Failure; start; end
    graph: str | None = None
    node: str | None = None
    op_type: str | None = None
    params: Mapping[str, object] | None = None
    outcome: str | None = None
    result: str | None = None  # for the end: success, failure (error: an error)
    frames: tuple[Mapping[str, Value], ...] = ()


@dataclass(frozen=True, slots=True)
class Atom:
    """What a step may be (see the module docstring)."""

    text: str
    result: str | None = None  # success, failure, end
    op_type: str | None = None
    param: str | None = None  # a parameter's name, or None: any parameter
    value: str | None = None
    node: tuple[str, str] | None = None
    outcome: str | None = None
    expr: Expr | None = None

    def holds(self, e: Event) -> bool:
        if self.result is not None:
            return e.kind == "end" and (self.result == "end" or e.result == self.result)
        if self.expr is not None:
            return _true_in(self.expr, e.frames)
        if e.kind == "end" or e.kind == "start":
            return False
        if self.outcome is not None and e.outcome != self.outcome:
            return False
        if self.node is not None:
            return (e.graph, e.node) == self.node
        if e.op_type != self.op_type:
            return False
        if self.value is None:
            return True
        params = e.params or {}
        if self.param is not None:
            return str(params.get(self.param)) == self.value
        return any(str(v) == self.value for v in params.values())


def _true_in(expr: Expr, frames: Sequence[Mapping[str, Value]]) -> bool:
    names = set(variables_read(expr))
    for env in frames:
        if names <= env.keys():
            return eval_expr(expr, env) is True
    return False


@dataclass(frozen=True, slots=True)
class Property:
    """A pattern within a scope. ``a`` is the pattern's atom (precedence: the one
    that must come first; response: the trigger), ``b`` its second (precedence:
    the one that must wait; response: the answer); ``q`` and ``r`` the scope's."""

    text: str
    pattern: Pattern
    a: Atom
    b: Atom | None = None
    scope: ScopeKind = "global"
    q: Atom | None = None
    r: Atom | None = None

    # A monitor state: (phase, mark), phase 0 before the scope opens, 1 in it, 2
    # after it closed for good; mark what the pattern saw in the open stretch
    # (absence, universality: a step that breaks it; existence: the A it needs;
    # precedence: 1 the first A seen, 2 a B before it; response: an A waiting).

    def start(self) -> tuple[int, int]:
        return (1 if self.scope in ("global", "before") else 0), 0

    def letter(self, e: Event) -> int:
        """What the monitor reads of a step: which of its atoms hold, as bits (``a``
        1, ``b`` 2, ``q`` 4, ``r`` 8), and 16 for the end of the run. A monitor's
        step is a function of its state and the letter, so a model checker can
        tabulate it (:meth:`step_on`)."""
        return ((self.a.holds(e)) | (self.b is not None and self.b.holds(e)) << 1
                | (self.q is not None and self.q.holds(e)) << 2
                | (self.r is not None and self.r.holds(e)) << 3 | (e.kind == "end") << 4)

    def step(self, state: tuple[int, int], e: Event) -> tuple[tuple[int, int], bool]:
        """The monitor after step ``e``, and whether the property is broken for good
        by the run so far (a violation found)."""
        return self.step_on(state, self.letter(e))

    def step_on(self, state: tuple[int, int], letter: int) -> tuple[tuple[int, int], bool]:
        """:meth:`step` on the letter of the step (:meth:`letter`)."""
        end = bool(letter & 16)
        phase, mark = state
        if phase == 2:
            return state, False
        if phase == 0:  # after or between: waiting for the scope to open
            if letter & 4:
                phase, mark = 1, 0
                if self.scope == "between":
                    return (phase, self._see(mark, letter)), False
            else:
                return state, False
        # in the scope: does this step close it?
        if letter & 8:
            bad = self._unmet(mark)
            if self.scope == "before":
                return (2, 0), bad
            return (0, 0), bad  # between: wait for the next A
        mark = self._see(mark, letter)
        if end:  # the whole run, or after A: the end closes the scope
            if self.scope in ("global", "after"):
                return (2, 0), self._unmet(mark)
            return (2, 0), False  # before, between: a scope the run left open
        if self.scope in ("global", "after") and self._broken(mark):
            return (2, 0), True  # a safety pattern is broken at once
        return (phase, mark), False

    def _see(self, mark: int, letter: int) -> int:
        p = self.pattern
        a = bool(letter & 1)
        if p == "absence":
            return 1 if a or mark else 0
        if p == "existence":
            return 1 if a or mark else 0
        if p == "universality":
            return 1 if mark or (not a and not letter & 16) else 0
        b = bool(letter & 2)
        if p == "precedence":
            if mark:
                return mark
            return 1 if a else 2 if b else 0
        # response: waiting unless this step answers; a new trigger waits again
        if a and not b:
            return 1
        return 0 if b else mark

    def _broken(self, mark: int) -> bool:
        """A safety pattern's mark that no later step can mend."""
        p = self.pattern
        return (p in ("absence", "universality") and mark == 1) or \
            (p == "precedence" and mark == 2)

    def _unmet(self, mark: int) -> bool:
        """Whether the stretch closing now breaks the pattern."""
        p = self.pattern
        if p == "existence":
            return mark == 0
        if p == "response":
            return mark == 1
        return self._broken(mark)


# -- reading properties -----------------------------------------------------------------

_ATOM = r"(\{[^}]*\}|node\s+[A-Za-z_][\w]*\.[A-Za-z_][\w]*(?:=\w+)?|" \
        r"[A-Za-z_]\w*(?:\([^)]*\))?(?:=\w+)?)"
_SCOPE = re.compile(rf"^(.*?)\s+(?:(before|after)\s+{_ATOM}|between\s+{_ATOM}\s+and\s+{_ATOM})\s*$")


def parse_atom(text: str, operation_types: Sequence[str] = ()) -> Atom:
    """One atom; ``operation_types``: the names an operation atom may start with
    (empty: any)."""
    t = text.strip()
    if t in ("success", "failure", "end"):
        return Atom(t, result=t)
    if t.startswith("{"):
        if not t.endswith("}"):
            raise PropertyError(f"'{t}': an expression atom is {{EXPR}}, closed by '}}'")
        try:
            return Atom(t, expr=parse_expr(t[1:-1]))
        except ValueError as exc:
            raise PropertyError(f"'{t}': {exc}") from None
    outcome = None
    m = re.fullmatch(r"(.*?)=(\w+)", t)
    if m:  # (a parameter by name, Navigate(location=x), ends in ")": not an outcome)
        t, outcome = m.group(1).strip(), m.group(2)
    if t.startswith("node "):
        where = t[5:].strip()
        graph, _, node = where.partition(".")
        if not graph or not node:
            raise PropertyError(f"'{text}': name a node as node GRAPH.NODE")
        return Atom(text.strip(), node=(graph, node), outcome=outcome)
    m = re.fullmatch(r"([A-Za-z_]\w*)(?:\(\s*(?:([A-Za-z_]\w*)\s*=\s*)?\"?([^\")]*)\"?\s*\))?", t)
    if not m:
        raise PropertyError(f"'{text}' is not an atom: write success, failure, end, "
                            f"TYPE(VALUE)[=OUTCOME], node GRAPH.NODE[=OUTCOME] or {{EXPR}}")
    op_type, param, value = m.group(1), m.group(2), m.group(3)
    if operation_types and op_type not in operation_types:
        raise PropertyError(f"'{text}': no operation type '{op_type}' (there are: "
                            f"{', '.join(operation_types)}; or success, failure, end)")
    return Atom(text.strip(), op_type=op_type, param=param, value=value or None,
                outcome=outcome)


def parse_property(text: str, operation_types: Sequence[str] = ()) -> Property:
    """A property in the syntax of the module docstring; :class:`PropertyError` says
    what to fix."""
    body = " ".join(text.split())
    if not body:
        raise PropertyError("a property is empty: write e.g. 'never Manipulate(throw)'")
    scope: ScopeKind = "global"
    q = r = None
    m = _SCOPE.match(body)
    # a scope only where the rest still reads as a pattern ("after A eventually B"
    # starts with after, and is a pattern, not a scope)
    if m and _reads(m.group(1), operation_types):
        body = m.group(1)
        if m.group(2):
            atom = parse_atom(m.group(3), operation_types)
            scope = "before" if m.group(2) == "before" else "after"
            q, r = (None, atom) if scope == "before" else (atom, None)
        else:
            scope = "between"
            q, r = parse_atom(m.group(4), operation_types), parse_atom(m.group(5), operation_types)
    found = _pattern_of(body, operation_types)
    if found is None:
        raise PropertyError(
            f"'{text}' is not a property: write 'never A', 'eventually A', 'always A', "
            f"'A precedes B' or 'after A eventually B', then optionally 'before A', "
            f"'after A' or 'between A and B'")
    pattern, a, b = found
    return Property(text.strip(), pattern, a, b, scope, q, r)


def kept_properties(metadata: Mapping[str, object]) -> tuple[list[str], list[str]]:
    """The property texts a program file keeps in ``metadata.properties``, and what
    is wrong with that list (a message for each entry that is not a text)."""
    kept = metadata.get("properties", [])
    if not isinstance(kept, list):
        return [], ["metadata.properties must be a list of property texts, e.g. "
                    "[\"never Manipulate(throw)\"]"]
    texts = [t for t in kept if isinstance(t, str)]
    wrong = [f"metadata.properties[{i}] is not a text: write the property in quotes"
             for i, t in enumerate(kept) if not isinstance(t, str)]
    return texts, wrong


def read_properties(metadata: Mapping[str, object], operation_types: Sequence[str]
                    ) -> tuple[list[Property], list[str]]:
    """The properties a program file keeps, parsed, and a message for each that
    cannot be read (W106: the program still runs; the property is not checked)."""
    texts, wrong = kept_properties(metadata)
    props: list[Property] = []
    for i, text in enumerate(texts):
        try:
            props.append(parse_property(text, operation_types))
        except PropertyError as exc:
            wrong.append(f"metadata.properties[{i}]: {exc}")
    return props, wrong


def _reads(body: str, types: Sequence[str]) -> bool:
    try:
        return _pattern_of(body, types) is not None
    except PropertyError:
        return False


def _pattern_of(body: str, types: Sequence[str]) -> tuple[Pattern, Atom, Atom | None] | None:
    body = body.strip()
    for word, pattern in (("never ", "absence"), ("eventually ", "existence"),
                          ("always ", "universality")):
        if body.startswith(word):
            return pattern, parse_atom(body[len(word):], types), None  # type: ignore[return-value]
    m = re.fullmatch(rf"after\s+{_ATOM}\s+eventually\s+{_ATOM}", body)
    if m:
        return "response", parse_atom(m.group(1), types), parse_atom(m.group(2), types)
    m = re.fullmatch(rf"{_ATOM}\s+leads to\s+{_ATOM}", body)
    if m:
        return "response", parse_atom(m.group(1), types), parse_atom(m.group(2), types)
    m = re.fullmatch(rf"{_ATOM}\s+precedes\s+{_ATOM}", body)
    if m:
        return "precedence", parse_atom(m.group(1), types), parse_atom(m.group(2), types)
    return None
