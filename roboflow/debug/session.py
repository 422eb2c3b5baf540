"""Debugging sessions: one run of a program in one world, advanced on request.

A :class:`Session` steps the interpreter's :class:`~roboflow.lang.Machine` and
adds what a debugger needs: stepping over a Call and out of a graph, running
to a breakpoint (interruptible between steps), forcing the outcome of an Op
the next time it runs ("what if the grasp fails here?"), and rewinding to any
earlier step. Rewinding replays the run from the start in a new world with the
same forced outcomes: worlds are deterministic, so the state reached is exactly
the one left (trace and world alike), whatever the world is.

Events (each step, state changes, progress of long operations) go to
listeners, which the server turns into WebSocket messages.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from roboflow.lang import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_STEPS,
    Machine,
    Op,
    OpSite,
    Program,
    Registry,
    RunResult,
    StepEvent,
    World,
)

from .tracelog import TraceLog

Listener = Callable[[str, dict[str, Any]], None]
"""Called with an event kind ("step", "state", "progress") and its data."""

WorldFactory = Callable[[], World]

YIELD_EVERY = 64
"""Steps between moments when a long run lets the other threads of its process run.
A dry run is pure Python and never waits, so without them it would hold the
interpreter for whole switch intervals while the server's event loop, which
gives the interpreter up at every socket call, waits for it again each time:
a request would take many intervals. Yielding costs a system call per 64
steps."""


class SessionError(ValueError):
    """A request the session cannot do in its state: says why and what to do."""


@dataclass
class _Forcing:
    """Wraps a world: an Op with a forced outcome is not performed, it just takes it."""

    inner: World
    session: Session

    def perform(self, site: OpSite, config: Any) -> tuple[Any, str]:
        s = self.session
        step = s.machine.steps + 1
        outcome = s._forced_at.get(step)
        if outcome is None:
            outcome = s._forces.pop((site.graph, site.node), None)
            if outcome is not None:
                s._forced_at[step] = outcome
        if outcome is not None:
            return config, outcome
        return self.inner.perform(site, config)


@dataclass
class _Recorder:
    session: Session
    records: TraceLog = field(default_factory=TraceLog)

    def on_step(self, event: StepEvent) -> None:
        s = self.session
        record = event.to_json()
        record["wall_time"] = round(time.perf_counter() - s._started, 6)
        sim_time = s._sim_time()
        if sim_time is not None:
            record["sim_time"] = sim_time
        if s._forced_at.get(event.step) is not None and event.rule == "op":
            record["forced"] = True
        self.records.append(record)
        if not s._replaying:
            s._emit("step", record)

    def on_halt(self, result: RunResult) -> None:
        pass


class Session:
    """A debugging run (see the module docstring)."""

    def __init__(
        self,
        program: Program,
        registry: Registry,
        make_world: WorldFactory,
        *,
        max_steps: int = DEFAULT_MAX_STEPS,
        max_depth: int = DEFAULT_MAX_DEPTH,
    ) -> None:
        self.program = program
        self.registry = registry
        self.make_world = make_world
        self.max_steps = max_steps
        self.max_depth = max_depth
        self.breakpoints: set[tuple[str, str]] = set()
        self.listeners: list[Listener] = []
        self._forces: dict[tuple[str, str], str] = {}
        self._forced_at: dict[int, str] = {}
        self._pause = threading.Event()
        self._replaying = False
        self.running = False
        self.world: World | None = None
        self._start()

    # -- life cycle -----------------------------------------------------------------

    def _start(self) -> None:
        old = self.world
        if old is not None and hasattr(old, "close"):
            old.close()
        self.world = self.make_world()
        sim = getattr(self.world, "sim", None)
        if sim is not None and hasattr(sim, "on_progress"):
            sim.on_progress = lambda t: self.progress({"sim_time": t})
        self._recorder = _Recorder(self)
        self._started = time.perf_counter()
        final = getattr(self.world, "final_fields", None)
        self.machine = Machine(
            self.program, self.registry, _Forcing(self.world, self),
            max_steps=self.max_steps, max_depth=self.max_depth,
            observers=[self._recorder], final_fields=final,
        )

    def close(self) -> None:
        if self.world is not None and hasattr(self.world, "close"):
            self.world.close()
        self.world = None

    def _sim_time(self) -> float | None:
        sim = getattr(self.world, "sim", None)
        return round(float(sim.time), 4) if sim is not None else None

    def _emit(self, kind: str, data: dict[str, Any]) -> None:
        for listener in list(self.listeners):
            listener(kind, data)

    # -- inspection -------------------------------------------------------------------

    @property
    def trace(self) -> TraceLog:
        return self._recorder.records

    def node_kind(self) -> str | None:
        at = self.machine.at
        if at is None:
            return None
        return self.program.graph(at[0]).node(at[1]).kind

    def state(self) -> dict[str, Any]:
        st = self.machine.state
        result = self.machine.result
        summary = getattr(self.world, "summary", None)
        return {
            "graph": st.graph,
            "node": st.node,
            "kind": self.node_kind(),
            "stack": [{"graph": f.graph, "on_success": f.on_success, "on_failure": f.on_failure}
                      for f in st.stack],
            "steps": st.steps,
            "running": self.running,
            "result": None if result is None else result.to_json(),
            "breakpoints": [{"graph": g, "node": n} for g, n in sorted(self.breakpoints)],
            "forced": [{"graph": g, "node": n, "outcome": o}
                       for (g, n), o in sorted(self._forces.items())],
            "world": summary() if callable(summary) else {"config": _plain(st.config)},
        }

    # -- control ------------------------------------------------------------------------

    def _advance(self, stop: Callable[[], bool] | None) -> dict[str, Any]:
        """Step until ``stop()`` after a step, a breakpoint ahead, a halt or a pause
        (``stop`` None: only those last three)."""
        if self.machine.halted:
            raise SessionError("the run has ended: restart it or rewind to an earlier step")
        self._pause.clear()
        self.running = True
        self._emit("state", {"running": True})
        machine = self.machine
        try:
            first = True
            n = 0
            while True:
                if stop is None and not first and not self.breakpoints:
                    # nothing to check between steps: YIELD_EVERY of them at once (a
                    # breakpoint set meanwhile counts from the next batch)
                    if machine.advance(YIELD_EVERY) is not None or self._pause.is_set():
                        break
                    time.sleep(0)
                    continue
                if not first and self._at_breakpoint():
                    break
                first = False
                if machine.step() is not None or (stop is not None and stop()) \
                        or self._pause.is_set():
                    break
                n += 1
                if n % YIELD_EVERY == 0:
                    time.sleep(0)  # let the process's other threads in (see YIELD_EVERY)
        finally:
            self.running = False
        state = self.state()
        self._emit("state", state)
        return state

    def _at_breakpoint(self) -> bool:
        return self.machine.at in self.breakpoints

    def step(self) -> dict[str, Any]:
        """One small step of the semantics."""
        return self._advance(lambda: True)

    def step_over(self) -> dict[str, Any]:
        """A Call runs until it returns; any other node is one step."""
        if self.node_kind() != "Call":
            return self.step()
        depth = self.machine.depth
        return self._advance(lambda: self.machine.depth <= depth)

    def step_out(self) -> dict[str, Any]:
        """Run until the current graph returns to its caller (or the run ends)."""
        depth = self.machine.depth
        return self._advance(lambda: self.machine.depth < depth)

    def continue_(self) -> dict[str, Any]:
        """Run until a breakpoint, the end, a limit or :meth:`pause`."""
        return self._advance(None)

    def pause(self) -> None:
        """Interrupt a running :meth:`continue_` (or step over/out) between steps."""
        self._pause.set()

    def restart(self) -> dict[str, Any]:
        """A fresh run from the start; breakpoints stay, forced outcomes go."""
        self._forces.clear()
        self._forced_at.clear()
        self._start()
        state = self.state()
        self._emit("state", state)
        return state

    def rewind(self, step: int) -> dict[str, Any]:
        """Back to the state after ``step`` steps, world restored; the run goes on
        from there (outcomes forced later than ``step`` are forgotten)."""
        if not 0 <= step <= self.machine.steps:
            raise SessionError(f"step {step} is not in this run: rewind to 0..{self.machine.steps}")
        forced = {k: v for k, v in self._forced_at.items() if k <= step}
        pending = dict(self._forces)
        self._forced_at = forced
        self._start()
        self._replaying = True
        try:
            while self.machine.steps < step:
                if self.machine.step() is not None:
                    break
        finally:
            self._replaying = False
        self._forces = pending
        state = self.state()
        self._emit("state", state)
        return state

    # -- breakpoints and forced outcomes ------------------------------------------------

    def _op(self, graph: str, node: str) -> Op | None:
        try:
            found = self.program.graph(graph).node(node)
        except KeyError:
            raise SessionError(f"the program has no node {graph}.{node}") from None
        return found if isinstance(found, Op) else None

    def set_breakpoint(self, graph: str, node: str, on: bool = True) -> None:
        self._op(graph, node)  # checks that the node exists
        if on:
            self.breakpoints.add((graph, node))
        else:
            self.breakpoints.discard((graph, node))

    def force(self, graph: str, node: str, outcome: str | None) -> None:
        """The next time Op ``graph.node`` runs it takes ``outcome`` (None: undo)."""
        op = self._op(graph, node)
        if op is None:
            raise SessionError(f"{graph}.{node} is not an Op: only an operation's outcome "
                               f"can be forced")
        if outcome is None:
            self._forces.pop((graph, node), None)
            return
        outcomes = self.registry[op.operation.type].outcomes
        if outcome not in outcomes:
            raise SessionError(f"{op.operation.type} has no outcome '{outcome}': use one of "
                               f"{', '.join(outcomes)}")
        self._forces[(graph, node)] = outcome

    def progress(self, data: dict[str, Any]) -> None:
        """For worlds: report progress during a long operation."""
        if not self._replaying:
            self._emit("progress", data)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return repr(value)
