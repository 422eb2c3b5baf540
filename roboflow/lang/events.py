"""The event stream of a run: what observers see, and the JSON Lines trace.

Tracing, debugging and statistics are observers of step events (as in
BehaviorTree.CPP's loggers), not special cases inside the step rules: the
interpreter calls ``on_step`` after each rule application and ``on_halt`` once
when the run ends.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import IO, Any, Literal, Protocol

from .values import thaw

Rule = Literal["op", "call", "success", "failure", "set", "test"]
Result = Literal["success", "failure", "error"]


class StepEvent:
    """One rule application. ``graph``, ``node`` and ``depth`` describe the state
    *before* the step; ``outcome`` is set on op steps (the world's answer) and test
    steps (``"true"`` or ``"false"``) only. A set step has the variable and the
    value it stored (``var``, ``value``); an op step with ``$x`` parameters has
    the parameters it ran with (``params``, spec 7.5): those are
    :class:`StateEvent`, so every other step costs what it did in version 1."""

    __slots__ = ("step", "graph", "node", "rule", "outcome", "depth")

    var: str | None = None
    value: Any = None
    params: Mapping[str, Any] | None = None

    def __init__(
        self, step: int, graph: str, node: str, rule: Rule, outcome: str | None, depth: int
    ) -> None:
        self.step = step
        self.graph = graph
        self.node = node
        self.rule = rule
        self.outcome = outcome
        self.depth = depth

    @property
    def detail(self) -> str | None:
        """The world's reason for the outcome, if it gave one (see ``Outcome``)."""
        return getattr(self.outcome, "detail", None)

    def to_json(self) -> dict[str, Any]:
        """The trace record of spec section 6; an op record whose world said why
        also has ``detail`` and ``cause``."""
        out: dict[str, Any] = {
            "step": self.step, "graph": self.graph, "node": self.node, "rule": self.rule,
        }
        if self.var is not None:
            out["var"] = self.var
            out["value"] = self.value
        if self.outcome is not None:
            out["outcome"] = str(self.outcome)
            detail = self.detail
            if detail is not None:
                out["detail"] = detail
                cause = getattr(self.outcome, "cause", None)
                if cause is not None:
                    out["cause"] = cause
        if self.params is not None:
            out["params"] = thaw(self.params)
        out["depth"] = self.depth
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StepEvent):
            return NotImplemented
        return self.to_json() == other.to_json()

    def __repr__(self) -> str:
        return f"StepEvent({self.to_json()!r})"


class StateEvent(StepEvent):
    """A set step (``var``, ``value``) or an op step with ``$x`` parameters
    (``params``)."""

    __slots__ = ("var", "value", "params")

    def __init__(
        self, step: int, graph: str, node: str, rule: Rule, outcome: str | None, depth: int
    ) -> None:
        super().__init__(step, graph, node, rule, outcome, depth)
        self.var = None
        self.value = None
        self.params = None


@dataclass(frozen=True)
class RunResult:
    """How a run ended: its result, the number of steps taken, the error message when
    the result is ``error``, and extra fields a world adds to the final record."""

    result: Result
    steps: int
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The final trace record of spec section 6."""
        out: dict[str, Any] = {"result": self.result, "steps": self.steps}
        if self.error is not None:
            out["error"] = self.error
        out.update(self.extra)
        return out


class Observer(Protocol):
    """Something that watches a run."""

    def on_step(self, event: StepEvent) -> None: ...

    def on_halt(self, result: RunResult) -> None: ...


class TraceRecorder:
    """Keeps every step event and the result in memory (tests, the debugger)."""

    def __init__(self) -> None:
        self.events: list[StepEvent] = []
        self.result: RunResult | None = None

    def on_step(self, event: StepEvent) -> None:
        self.events.append(event)

    def on_halt(self, result: RunResult) -> None:
        self.result = result

    def records(self) -> list[dict[str, Any]]:
        out = [e.to_json() for e in self.events]
        if self.result is not None:
            out.append(self.result.to_json())
        return out


class JsonLinesTrace:
    """Writes the trace of spec section 6 as JSON Lines, one object per step, then the
    final record.

    Records are written key by key in the spec's order; the fixed part of each
    line (graph, node, rule) is rendered once per node and cached, which keeps
    a traced run within a few times the cost of an untraced one.
    """

    def __init__(self, stream: IO[str]) -> None:
        self._write = stream.write
        self._stream = stream
        self._fixed: dict[tuple[str, str, str, str | None], str] = {}

    def on_step(self, event: StepEvent) -> None:
        if event.detail is not None or type(event) is StateEvent:
            # a reason, a stored value, substituted parameters: not the cached fixed part
            self._write(json.dumps(event.to_json()) + "\n")
            return
        key = (event.graph, event.node, event.rule, event.outcome)
        fixed = self._fixed.get(key)
        if fixed is None:
            fixed = (
                f', "graph": {json.dumps(event.graph)}, "node": {json.dumps(event.node)}, '
                f'"rule": "{event.rule}"'
                + ("" if event.outcome is None else f', "outcome": {json.dumps(event.outcome)}')
                + ', "depth": '
            )
            self._fixed[key] = fixed
        self._write(f'{{"step": {event.step}{fixed}{event.depth}}}\n')

    def on_halt(self, result: RunResult) -> None:
        self._write(json.dumps(result.to_json()) + "\n")
        self._stream.flush()
