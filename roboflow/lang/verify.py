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
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .events import RunResult, StepEvent
from .model import Program, Value
from .operations import Registry
from .properties import Event, Property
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
    """A world that answers the outcome it is told (and keeps no configuration, so
    a run's state is its snapshot alone)."""

    def __init__(self) -> None:
        self.outcome = ""

    def perform(self, site: OpSite, config: Configuration) -> tuple[Configuration, str]:
        return config, self.outcome


class _Last:
    """An observer keeping the last step's event (a Test's branch, a Set's value)."""

    def __init__(self) -> None:
        self.event: StepEvent | None = None

    def on_step(self, event: StepEvent) -> None:
        self.event = event

    def on_halt(self, result: RunResult) -> None:
        pass


End = tuple[str, str | None]
"""A run's end: ``("success" | "failure" | "error", the error's message)``."""


@dataclass(frozen=True, slots=True)
class _Edge:
    step: Step
    event: Event
    to: Snapshot | None  # the state after, None when the run ended
    end: End | None = None


class StateSpace:
    """Every state of a program's runs over all outcomes, with the steps between
    them (explored once; checks and properties read it)."""

    def __init__(self, program: Program, registry: Registry, *,
                 max_depth: int = DEFAULT_MAX_DEPTH, max_states: int = DEFAULT_MAX_STATES,
                 frames: bool = True) -> None:
        self.program = program
        self._world = _Choose()
        self._last = _Last()
        self.machine = Machine(program, registry, self._world, max_steps=2**62,
                               max_depth=max_depth, observers=[self._last])
        self._frames = frames
        self.start: Snapshot = self.machine.snapshot()
        self.start_event = Event("start", frames=self._variables())
        self.edges: dict[Snapshot, list[_Edge]] = {}
        self.parent: dict[Snapshot, tuple[Snapshot, Step] | None] = {self.start: None}
        self.depth: dict[Snapshot, int] = {self.start: 0}  # steps of its shortest run
        self.at: dict[Snapshot, tuple[str, str]] = {}
        self.complete = True
        self._explore(max_states)

    def _variables(self) -> tuple[dict[str, Value], ...]:
        return self.machine.frame_values() if self._frames else ()

    def _explore(self, max_states: int) -> None:
        m = self.machine
        queue: deque[Snapshot] = deque([self.start])
        while queue:
            snap = queue.popleft()
            m.restore(snap)
            here = m.at
            assert here is not None
            self.at[snap] = here
            kind, site = m.pending()
            here_frames = self._variables()  # what a step that ends the run is seen with
            choices: Sequence[str | None] = site.outcomes if site is not None else (None,)
            out: list[_Edge] = []
            for choice in choices:
                m.restore(snap)
                if choice is not None:
                    self._world.outcome = choice
                result = m.step()
                step_event = self._last.event
                outcome = choice if choice is not None else (
                    step_event.outcome if step_event is not None and kind == "Test" else None)
                step = Step(here[0], here[1], kind, outcome)
                event = Event(kind, here[0], here[1],
                              site.operation.type if site is not None else None,
                              dict(site.operation.params) if site is not None else None,
                              outcome,
                              frames=self._variables() if result is None else here_frames)
                if result is not None:
                    end: End = (result.result, result.error)
                    out.append(_Edge(step, event, None, end))
                    continue
                after = m.snapshot()
                out.append(_Edge(step, event, after))
                if after not in self.parent:
                    if len(self.parent) >= max_states:
                        self.complete = False
                        continue
                    self.parent[after] = (snap, step)
                    self.depth[after] = self.depth[snap] + 1
                    queue.append(after)
            self.edges[snap] = out

    @property
    def states(self) -> int:
        return len(self.edges)

    @property
    def transitions(self) -> int:
        return sum(len(e) for e in self.edges.values())

    def path_to(self, snap: Snapshot) -> list[Step]:
        """The shortest run's steps from the start to ``snap``."""
        steps: list[Step] = []
        link = self.parent.get(snap)
        while link is not None:
            snap, step = link
            steps.append(step)
            link = self.parent.get(snap)
        return steps[::-1]


def _nodes(program: Program) -> list[tuple[str, str]]:
    return [(g.id, nid) for g in program.graphs for nid, _ in g.nodes]


def builtin_checks(space: StateSpace) -> list[Violation]:
    """The violations of the built-in checks (see the module docstring)."""
    out: list[Violation] = []
    reached = set(space.at.values())
    for graph, node in _nodes(space.program):
        if (graph, node) not in reached:
            out.append(Violation("reachable", f"{graph}.{node} is reached by no run, whatever "
                                              f"the outcomes: connect it, or delete it"))
    ends = [(snap, e) for snap, edges in space.edges.items() for e in edges if e.end]
    if space.complete and not any(e.end and e.end[0] == "success" for _, e in ends):
        out.append(Violation("success", "no run ends in success, whatever the outcomes: "
                                        "wire a way to a Success of main"))
    errors = [(snap, e) for snap, e in ends if e.end and e.end[0] == "error"]
    if errors:  # the one at the end of a shortest run
        snap, e = min(errors, key=lambda se: space.depth[se[0]])
        out.append(Violation("error", str(e.end[1] if e.end else ""), path=[
            *space.path_to(snap), e.step], result="error"))
    loop = _livelock(space)
    if loop is not None:
        entry, cycle = loop
        nodes = " -> ".join(f"{s.graph}.{s.node}" for s in cycle)
        out.append(Violation(
            "livelock", f"a run can loop for ever without an Op: {nodes} -> ...: make a "
                        f"variable the loop tests change, or put an Op in it",
            path=[*space.path_to(entry), *cycle]))
    return out


def _livelock(space: StateSpace) -> tuple[Snapshot, list[Step]] | None:
    """A cycle of states joined by steps other than Ops (each has one successor),
    nearest the start: the state where it begins, and its steps."""
    nxt: dict[Snapshot, tuple[Snapshot, Step]] = {}
    for snap, edges in space.edges.items():
        if len(edges) == 1 and edges[0].step.kind != "Op" and edges[0].to is not None:
            nxt[snap] = (edges[0].to, edges[0].step)
    done: set[Snapshot] = set()
    best: tuple[int, Snapshot, list[Step]] | None = None
    for start in nxt:
        if start in done:
            continue
        trail: list[Snapshot] = []
        on: dict[Snapshot, int] = {}
        s: Snapshot | None = start
        while s is not None and s in nxt and s not in done and s not in on:
            on[s] = len(trail)
            trail.append(s)
            s = nxt[s][0]
        if s is not None and s in on:
            cycle_states = trail[on[s]:]
            entry = min(cycle_states, key=lambda c: space.depth[c])
            k = cycle_states.index(entry)
            ordered = cycle_states[k:] + cycle_states[:k]
            depth = space.depth[entry]
            if best is None or depth < best[0]:
                best = (depth, entry, [nxt[c][1] for c in ordered])
        done.update(trail)
    return None if best is None else (best[1], best[2])


def check_property(space: StateSpace, prop: Property) -> Violation | None:
    """The shortest run that breaks ``prop``, or None when every run that ends keeps
    it (breadth first over the states of the program and of the property's
    monitor)."""
    first, bad = prop.step(prop.start(), space.start_event)
    if bad:
        return Violation("property", f"'{prop.text}' does not hold at the start",
                         prop.text)
    start = (space.start, first)
    parent: dict[tuple[Snapshot, tuple[int, int]], tuple[Any, Step] | None] = {start: None}
    queue = deque([start])

    def path(key: Any) -> list[Step]:
        steps: list[Step] = []
        link = parent[key]
        while link is not None:
            key, step = link
            steps.append(step)
            link = parent[key]
        return steps[::-1]

    while queue:
        key = queue.popleft()
        snap, mon = key
        for edge in space.edges.get(snap, ()):
            after, broken = prop.step(mon, edge.event)
            if not broken and edge.end is not None:
                after, broken = prop.step(after, Event("end", result=edge.end[0]))
            if broken:
                run = [*path(key), edge.step]
                how = edge.end[0] if edge.end else None
                return Violation("property", _broken(prop, how), prop.text, run, how)
            if edge.to is None:
                continue
            nk = (edge.to, after)
            if nk not in parent:
                parent[nk] = (key, edge.step)
                queue.append(nk)
    return None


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
    space = StateSpace(program, registry, max_depth=max_depth, max_states=max_states,
                       frames=any(_uses_variables(p) for p in props))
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


def _uses_variables(prop: Property) -> bool:
    return any(a is not None and a.expr is not None for a in (prop.a, prop.b, prop.q, prop.r))


__all__ = ["CHECKS", "DEFAULT_MAX_STATES", "Report", "StateSpace", "Step", "Violation",
           "builtin_checks", "check_property", "outcomes_of", "verify"]
