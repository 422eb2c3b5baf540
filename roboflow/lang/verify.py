"""Checking a program over every outcome of its procedures (issue 19): the whole
state space of its runs in the dry world, where each Op (and Detect) may take
any of its outcomes, Tests follow the variables and Calls go up to
``max_depth``.

A state is the run's ``(n, Γ)``: the node, and the call stack with each
frame's variables (:meth:`.semantics.Machine.snapshot`); with finite types and
a bounded stack there are finitely many. The exploration applies the rules
through :meth:`.semantics.Machine.advance` itself, the one place they are
applied, from each state once with each outcome an Op may have, breadth
first, so the path found to anything is a shortest one.

Built-in checks (no property needed):

- ``reachable``: every node of every graph is reached by some run;
- ``success``: some run ends in success;
- ``livelock``: no loop of Set, Test and Call steps can run forever without an
  Op (a Test whose variables nothing changes, a recursion with no way out);
- ``error``: no run reaches a range error (spec 7.2) or a call stack deeper
  than ``max_depth``.

Each property (:mod:`.properties`) is checked over every run that ends, on the
product of the program's states with the property's monitor. A violation
comes with a counterexample: the shortest run that shows it, as the dry
world's outcomes file (``{"graph.node": [outcomes in turn]}``, the
``roboflow run --world dry --outcomes`` format), which replays it step by step.
"""

from __future__ import annotations

import time
from array import array
from bisect import bisect_right
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from .expressions import compile_expr, variables_read
from .model import Program, Value
from .operations import Registry
from .properties import Atom, Event, Property
from .semantics import DEFAULT_MAX_DEPTH, Machine, Snapshot
from .world import Configuration, OpSite

DEFAULT_MAX_STATES = 1_000_000
CHECKS = ("reachable", "success", "livelock", "error")


@dataclass(frozen=True, slots=True)
class Step:
    """One step of a counterexample: the node stepped and, for an Op or a Test, its
    outcome."""

    graph: str
    node: str
    kind: str
    outcome: str | None

    def __str__(self) -> str:
        return f"{self.graph}.{self.node}" + (f" -> {self.outcome}" if self.outcome else "")


def outcomes_of(path: Iterable[Step]) -> dict[str, list[str]]:
    """A run's steps as a dry-world outcomes file: each Op's outcomes in the order
    the run takes them (what the dry world answers at each of its visits)."""
    out: dict[str, list[str]] = {}
    for s in path:
        if s.kind == "Op" and s.outcome is not None:
            out.setdefault(f"{s.graph}.{s.node}", []).append(s.outcome)
    return out


@dataclass
class Violation:
    """A check or property that does not hold, and the shortest run that shows it
    (none for what no run shows: a node never reached)."""

    check: str  # one of CHECKS, "property", or "limit"
    message: str
    prop: str | None = None  # the property's text
    path: list[Step] = field(default_factory=list)
    result: str | None = None  # how that run ends: success, failure, error, or None

    @property
    def outcomes(self) -> dict[str, list[str]]:
        """The counterexample as a dry-world outcomes file (:func:`outcomes_of`)."""
        return outcomes_of(self.path)

    def to_json(self) -> dict[str, Any]:
        return {"check": self.check, "property": self.prop, "message": self.message,
                "outcomes": self.outcomes, "path": [str(s) for s in self.path],
                "result": self.result}


@dataclass
class Report:
    """What verify found: the violations, each check and property with its
    verdict, and how much it explored."""

    violations: list[Violation]
    verdicts: list[dict[str, Any]]
    states: int
    transitions: int
    seconds: float
    complete: bool = True

    @property
    def holds(self) -> bool:
        return self.complete and not self.violations

    def to_json(self) -> dict[str, Any]:
        return {"holds": self.holds, "complete": self.complete, "states": self.states,
                "transitions": self.transitions, "seconds": round(self.seconds, 4),
                "verdicts": self.verdicts,
                "violations": [v.to_json() for v in self.violations]}


class _Choose:
    """A world that keeps no configuration (a run's state is its snapshot alone); the
    exploration never asks it to perform, it takes every outcome itself."""

    def perform(self, site: OpSite, config: Configuration) -> tuple[Configuration, str]:
        raise AssertionError("the state space is explored by Machine.successors")


class _Outcomes:
    """Each step's outcome (None for a step that has none), read from the
    explorer's codes."""

    def __init__(self, codes: array[int], names: list[str | None]) -> None:
        self._codes, self._names = codes, names

    def __getitem__(self, step: int) -> str | None:
        return self._names[self._codes[step]]


class StateSpace:
    """Every state of a program's runs over all outcomes, with the steps between
    them (:meth:`.semantics.Machine.explore`), explored once; the checks and
    the properties read it. States are numbered breadth first, so the run to a
    state along the links that first reached it is a shortest one, and a lower
    number is never farther from the start."""

    def __init__(self, program: Program, registry: Registry, *,
                 max_depth: int = DEFAULT_MAX_DEPTH, max_states: int = DEFAULT_MAX_STATES,
                 observed: Iterable[str] = ()) -> None:
        """``observed``: the variables the properties read (kept live everywhere by
        the dead-variable reduction, :meth:`.semantics.Machine.explore`)."""
        self.program = program
        self.machine = Machine(program, registry, _Choose(), max_steps=2**62,
                               max_depth=max_depth)
        x = self._explored = self.machine.explore(max_states, observed)
        self.first, self.target, self.ends = x.first, x.target, x.ends
        self.outcome = _Outcomes(x.outcome, x.outcome_names)
        self._pedge, self._levels = x.pedge, x.levels
        self.complete = x.complete
        self._arrays: tuple[Any, Any, Any] | None = None
        self._values: dict[str, Any] = {}
        self._classes: tuple[list[str | None], int, Any, Any] | None = None

    @property
    def states(self) -> int:
        return len(self._explored.keys)

    def snap(self, state: int) -> Snapshot:
        """State ``state`` as the machine's snapshot (node index, call stack)."""
        return self._explored.snap(state)

    @property
    def transitions(self) -> int:
        return len(self.target)

    def depth(self, state: int) -> int:
        """The steps of the shortest run to ``state``."""
        return bisect_right(self._levels, state) - 1

    def source(self, step: int) -> int:
        """The state step ``step`` is taken from."""
        return bisect_right(self.first, step) - 1

    def node(self, state: int) -> tuple[str, str]:
        """The (graph, node) a state is at."""
        return self.machine.node_name(self._explored.node(state))

    def step(self, state: int, outcome: str | None) -> Step:
        """The step taken from ``state`` with ``outcome``."""
        graph, node = self.node(state)
        return Step(graph, node, self.machine.node_kind(self._explored.node(state)), outcome)

    def path_to(self, state: int) -> list[Step]:
        """The shortest run's steps from the start to ``state``."""
        steps: list[Step] = []
        while state > 0:
            e = self._pedge[state]
            state = self.source(e)
            steps.append(self.step(state, self.outcome[e]))
        return steps[::-1]

    def frames(self, state: int) -> tuple[dict[str, Value], ...]:
        """A state's variables, each frame's, innermost first."""
        names = self.machine.slot_names
        return tuple(dict(zip(names[g], rho, strict=True))
                     for g, _, _, rho in reversed(self.snap(state)[1]))

    def arrays(self) -> tuple[Any, Any, Any]:
        """numpy arrays: each step's source state and target (-1: the run ended),
        and each state's node index."""
        if self._arrays is None:
            import numpy as np

            x = self._explored  # the explorer's arrays, read in place
            first = np.frombuffer(x.first, dtype=np.int64)
            src = np.repeat(np.arange(self.states, dtype=np.int64), np.diff(first))
            tgt = np.frombuffer(x.target, dtype=np.int64)
            keys = np.frombuffer(x.keys, dtype=np.int64)
            self._arrays = (src, tgt, keys % x.width)
        return self._arrays

    def classes(self) -> tuple[list[str | None], int, Any, Any]:
        """The kinds of step: each step's (node, outcome) as ``node * k + code``, the
        outcomes by code, ``k``, the distinct kinds and each step's among them."""
        if self._classes is None:
            import numpy as np

            src, _, nodes = self.arrays()
            names = self._explored.outcome_names
            k = len(names)
            codes = np.frombuffer(self._explored.outcome, dtype=np.int8).astype(np.int64)
            kinds, inverse = np.unique(nodes[src] * k + codes, return_inverse=True)
            self._classes = (names, k, kinds, inverse)
        return self._classes

    def truth(self, atom: Atom) -> Any:
        """An expression atom's value in each state (a numpy bool array), read in
        the innermost frame that has every variable it names (false where none
        has), computed once per expression."""
        import numpy as np

        cached = self._values.get(atom.text)
        if cached is None:
            assert atom.expr is not None
            names = set(variables_read(atom.expr))
            fns = [compile_expr(atom.expr, {v: i for i, v in enumerate(slots)})
                   if names <= set(slots) else None for slots in self.machine.slot_names]

            def value(stack: tuple[Any, ...]) -> bool:
                for g, _, _, rho in reversed(stack):
                    fn = fns[g]
                    if fn is not None:
                        return fn(rho) is True
                return False

            x = self._explored  # once per call stack, then per state by its stack
            by_stack = np.fromiter((value(s) for s in x.stacks), dtype=bool,
                                   count=len(x.stacks))
            keys = np.frombuffer(x.keys, dtype=np.int64)
            cached = self._values[atom.text] = by_stack[keys // x.width]
        return cached


def _nodes(program: Program) -> list[tuple[str, str]]:
    return [(g.id, nid) for g in program.graphs for nid, _ in g.nodes]


def builtin_checks(space: StateSpace) -> list[Violation]:
    """The violations of the built-in checks (see the module docstring)."""
    import numpy as np

    out: list[Violation] = []
    _, _, nodes = space.arrays()
    reached = {space.machine.node_name(int(n)) for n in np.unique(nodes)}
    for graph, node in _nodes(space.program):
        if (graph, node) not in reached:
            out.append(Violation("reachable", f"{graph}.{node} is reached by no run, whatever "
                                              f"the outcomes: connect it, or delete it"))
    results = {end[0] for end in space.ends.values()}
    if space.complete and "success" not in results:
        out.append(Violation("success", "no run ends in success, whatever the outcomes: "
                                        "wire a way to a Success of main"))
    errors = [e for e, end in space.ends.items() if end[0] == "error"]
    if errors:  # the one at the end of a shortest run (a lower state is never farther)
        e = min(errors, key=space.source)
        src = space.source(e)
        out.append(Violation("error", str(space.ends[e][1]), path=[
            *space.path_to(src), space.step(src, space.outcome[e])], result="error"))
    loop = _livelock(space)
    if loop is not None:
        entry, cycle = loop
        names = " -> ".join(f"{s.graph}.{s.node}" for s in cycle)
        out.append(Violation(
            "livelock", f"a run can loop for ever without an Op: {names} -> ...: make a "
                        f"variable the loop tests change, or put an Op in it",
            path=[*space.path_to(entry), *cycle]))
    return out


def _livelock(space: StateSpace) -> tuple[int, list[Step]] | None:
    """A cycle of states joined by steps other than Ops (each such state has one
    step), nearest the start: the state where it begins, and its steps."""
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    src, tgt, nodes = space.arrays()
    n = space.states
    first = np.asarray(space.first, dtype=np.int64)
    ops = np.fromiter((space.machine.is_op(i) for i in range(_node_count(space))), dtype=bool)
    head = tgt[first[:-1]]  # each state's first step's target (every state has a step)
    follow = (np.diff(first) == 1) & (head >= 0) & ~ops[nodes]
    states = np.nonzero(follow)[0]
    if not len(states):
        return None
    graph = csr_matrix((np.ones(len(states), dtype=bool), (states, head[states])),
                       shape=(n, n))
    _, label = connected_components(graph, directed=True, connection="strong")
    sizes = np.bincount(label[states], minlength=label.max() + 1)
    cyclic = states[(sizes[label[states]] > 1) | (head[states] == states)]
    if not len(cyclic):
        return None
    entry = int(cyclic.min())  # the lowest state: nearest the start
    cycle = [entry]
    while int(head[cycle[-1]]) != entry:
        cycle.append(int(head[cycle[-1]]))
    return entry, [space.step(c, space.outcome[space.first[c]]) for c in cycle]


def _node_count(space: StateSpace) -> int:
    return sum(len(g.nodes) for g in space.program.graphs)


_END_CODES = ("success", "failure", "error")


def _letters(space: StateSpace, prop: Property) -> Any:
    """What the property's monitor reads at each step (:meth:`Property.letter`,
    the end not included), as a numpy array: computed once per node and outcome
    for operation and node atoms (per step for an Op with ``$x``), and from each
    state's value for expression atoms."""
    import numpy as np

    src, tgt, nodes = space.arrays()
    names, k, kinds, inverse = space.classes()
    machine = space.machine

    def static(c: int) -> int:
        n, o = divmod(c, k)
        graph, node = machine.node_name(n)
        op = machine.is_op(n)
        site = machine.site_at((n, ())) if op and not machine.is_bound(n) else None
        return prop.letter(Event(machine.node_kind(n), graph, node,
                                 site.operation.type if site is not None else None,
                                 dict(site.operation.params) if site is not None else None,
                                 names[o]))

    table = np.fromiter((static(int(c)) for c in kinds), dtype=np.int64, count=len(kinds))
    letters = table[inverse]
    bound = np.fromiter((machine.is_bound(i) for i in range(_node_count(space))), dtype=bool)
    for step in np.nonzero(bound[nodes[src]])[0]:  # an Op with $x: its parameters per step
        e = int(step)
        s = int(src[e])
        graph, node = space.node(s)
        site = machine.site_at(space.snap(s))
        letters[e] = prop.letter(Event("Op", graph, node, site.operation.type,
                                       dict(site.operation.params), space.outcome[e]))
    after = np.where(tgt >= 0, tgt, src)  # the variables after the step (the end: before)
    for bit, atom in ((1, prop.a), (2, prop.b), (4, prop.q), (8, prop.r)):
        if atom is not None and atom.expr is not None:
            letters = letters & ~bit | np.where(space.truth(atom)[after], bit, 0)
    return letters


def _tabulate(prop: Property, first: tuple[int, int]) -> tuple[Any, Any]:
    """The monitor as tables over its states reachable from ``first`` (numbered from
    0) and the 32 letters: the next state, and whether the step breaks it."""
    import numpy as np

    index = {first: 0}
    states = [first]
    rows: list[list[tuple[int, bool]]] = []
    i = 0
    while i < len(states):
        row = []
        for letter in range(32):
            after, broken = prop.step_on(states[i], letter)
            row.append((index.setdefault(after, len(index)), broken))
            if len(index) > len(states):
                states.append(after)
        rows.append(row)
        i += 1
    return (np.array([[t for t, _ in r] for r in rows], dtype=np.int64),
            np.array([[b for _, b in r] for r in rows], dtype=bool))


def check_property(space: StateSpace, prop: Property) -> Violation | None:
    """The shortest run that breaks ``prop``, or None when every run that ends keeps
    it: reachability over the product of the program's states with the
    property's monitor (tabulated), breadth first, in scipy."""
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    start_letter = prop.letter(Event("start", frames=space.frames(0)))
    m0, bad = prop.step_on(prop.start(), start_letter)
    if bad:
        return Violation("property", f"'{prop.text}' does not hold at the start", prop.text)
    nxt, broken = _tabulate(prop, m0)
    m_count = len(nxt)
    src, tgt, _ = space.arrays()
    letters = _letters(space, prop)
    n = space.states * m_count
    live = tgt >= 0
    # the product's steps in CSR form, made directly: row s * m_count + m holds the
    # live steps of state s, each to its target with the monitor after it
    live_src = src[live]
    degree = np.bincount(live_src, minlength=space.states)
    indptr = np.zeros(n + 1, dtype=np.int64)
    indptr[1:] = np.cumsum(np.repeat(degree, m_count))
    live_tgt, live_letters = tgt[live], letters[live]  # by source state: steps come so
    within = np.arange(len(live_tgt)) - np.repeat(np.cumsum(degree) - degree, degree)
    base = indptr[live_src * m_count] + within
    step_degree = degree[live_src]
    indices = np.empty(len(live_tgt) * m_count, dtype=np.int64)
    for m in range(m_count):
        indices[base + m * step_degree] = live_tgt * m_count + nxt[m, live_letters]
    graph = csr_matrix((np.ones(len(indices), dtype=bool), indices, indptr), shape=(n, n))
    order, pred = breadth_first_order(graph, 0, directed=True, return_predecessors=True)
    rank = np.full(n, n, dtype=np.int64)
    rank[order] = np.arange(len(order))
    # the steps that break it: in the step itself, or at the run's end just after
    bad_step = broken[:, letters]  # (monitor, step)
    ended = np.nonzero(~live)[0]
    result = np.array([_END_CODES.index(space.ends[int(e)][0])
                       if space.ends[int(e)][0] in _END_CODES else -1 for e in ended],
                      dtype=np.int64)
    if len(ended):
        end_table = np.array([[broken[m, 16 | _end_letter(prop, r)] for r in _END_CODES]
                              for m in range(m_count)], dtype=bool)
        mid = nxt[:, letters[ended]]  # the monitor after the step, before the end
        at_end = np.where(result >= 0, end_table[mid, result.clip(min=0)], False)
        bad_step[:, ended] |= at_end & (result >= 0)
    mon_i, step_i = np.nonzero(bad_step)
    if not len(step_i):
        return None
    where = src[step_i] * m_count + mon_i
    best = int(np.argmin(rank[where]))
    if rank[where[best]] >= n:
        return None  # no breaking step is reached
    e = int(step_i[best])
    s = int(src[e])
    how = space.ends[e][0] if tgt[e] < 0 and space.ends[e][0] in _END_CODES else None
    run = [*_product_path(space, pred, int(where[best]), m_count, nxt, letters),
           space.step(s, space.outcome[e])]
    return Violation("property", _broken(prop, how), prop.text, run, how)


def _end_letter(prop: Property, result: str) -> int:
    return prop.letter(Event("end", result=result)) & 15


def _product_path(space: StateSpace, pred: Any, node: int, m_count: int, nxt: Any,
                  letters: Any) -> list[Step]:
    """The steps of the breadth-first path to product state ``node``."""
    chain = [node]
    while pred[chain[-1]] >= 0:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    steps: list[Step] = []
    for u, v in zip(chain, chain[1:], strict=False):
        (s, m), (t, m2) = divmod(u, m_count), divmod(v, m_count)
        e = next(e for e in range(space.first[s], space.first[s + 1])
                 if space.target[e] == t and nxt[m, letters[e]] == m2)
        steps.append(space.step(s, space.outcome[e]))
    return steps


def _broken(prop: Property, end: str | None) -> str:
    where = f"a run that ends in {end}" if end else "a run"
    return f"'{prop.text}' is broken by {where}: step through it with its outcomes"


def verify(program: Program, registry: Registry, properties: Iterable[Property] = (), *,
           checks: bool = True, max_depth: int = DEFAULT_MAX_DEPTH,
           max_states: int = DEFAULT_MAX_STATES) -> Report:
    """Explore the program over every outcome; check the built-in checks (unless
    ``checks`` is False) and each property."""
    props = list(properties)
    t0 = time.perf_counter()
    observed = {name for p in props for atom in (p.a, p.b, p.q, p.r)
                if atom is not None and atom.expr is not None
                for name in variables_read(atom.expr)}
    space = StateSpace(program, registry, max_depth=max_depth, max_states=max_states,
                       observed=observed)
    violations: list[Violation] = []
    verdicts: list[dict[str, Any]] = []
    if checks:
        found = builtin_checks(space)
        violations += found
        for name in CHECKS:
            verdicts.append({"check": name, "holds": not any(v.check == name for v in found)})
    for prop in props:
        v = check_property(space, prop)
        verdicts.append({"check": "property", "property": prop.text, "holds": v is None})
        if v is not None:
            violations.append(v)
    if not space.complete:
        violations.append(Violation(
            "limit", f"the runs have more than {max_states} states: what holds was checked "
                     f"on those only; raise --max-states"))
    return Report(violations, verdicts, space.states, space.transitions,
                  time.perf_counter() - t0, space.complete)


__all__ = ["CHECKS", "DEFAULT_MAX_STATES", "Report", "StateSpace", "Step", "Violation",
           "builtin_checks", "check_property", "outcomes_of", "verify"]
