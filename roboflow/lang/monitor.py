"""Properties watched over one real run (issue 19): what ``roboflow eval`` reports
of the properties a program file keeps.

``verify`` checks a property over every run the dry world allows; on the
simulated robot only some of those runs happen, and which ones is up to the
world. :class:`PropertyMonitor` is a run's observer that steps each property's
monitor (:meth:`.properties.Property.step`) with the run's steps as they come,
so an evaluation can say, per property, in how many of its runs it held.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from .events import RunResult, StepEvent
from .model import Op, Program, Value
from .properties import Event, Property

_KINDS = {"op": "Op", "call": "Call", "set": "Set", "test": "Test", "success": "Success",
          "failure": "Failure"}

Frames = Callable[[], tuple[Mapping[str, Value], ...]]


class PropertyMonitor:
    """An observer of one run: for each property, whether the run so far broke it.

    ``frames`` gives the run's variables after a step, innermost frame first
    (:meth:`.semantics.Machine.frame_values`); needed only by properties with
    ``{EXPR}`` atoms."""

    def __init__(self, program: Program, properties: Iterable[Property],
                 frames: Frames | None = None) -> None:
        self.properties = list(properties)
        self._frames = frames
        self._params: dict[tuple[str, str], Mapping[str, Any]] = {
            (g.id, nid): dict(node.operation.params)
            for g in program.graphs for nid, node in g.nodes if isinstance(node, Op)}
        self._types = {key: node.operation.type
                       for g in program.graphs for nid, node in g.nodes
                       if isinstance(node, Op) for key in [(g.id, nid)]}
        self.states = [p.start() for p in self.properties]
        self.broken = [False] * len(self.properties)
        self._last: tuple[Mapping[str, Value], ...] = ()
        self._feed(Event("start", frames=self._now()))

    def _now(self) -> tuple[Mapping[str, Value], ...]:
        """The variables after the step; after the step that ends the run (no frame
        left), those it was taken with, as ``verify`` sees that step."""
        if self._frames is not None:
            self._last = self._frames() or self._last
        return self._last

    def _feed(self, event: Event) -> None:
        for i, prop in enumerate(self.properties):
            if self.broken[i]:
                continue
            self.states[i], bad = prop.step(self.states[i], event)
            self.broken[i] = bad

    def on_step(self, event: StepEvent) -> None:
        key = (event.graph, event.node)
        op = event.rule == "op"
        params = event.params if op and event.params is not None else self._params.get(key)
        self._feed(Event(_KINDS[event.rule], event.graph, event.node,
                         self._types.get(key) if op else None, params if op else None,
                         str(event.outcome) if event.outcome is not None else None,
                         frames=self._now()))

    def on_halt(self, result: RunResult) -> None:
        self._feed(Event("end", result=result.result))

    def verdicts(self) -> dict[str, bool]:
        """Each property's text, and whether it held over the run."""
        return {p.text: not bad for p, bad in zip(self.properties, self.broken, strict=True)}


__all__ = ["PropertyMonitor"]
