"""Debugging sessions: one run of a program in one world, advanced on request.

A :class:`Session` steps the interpreter's :class:`~roboflow.lang.Machine` and
adds what a debugger needs: stepping over a Call and out of a graph, running
to a breakpoint (interruptible between steps; a breakpoint may carry a
condition over the running frame's variables, ``thrown >= 2``), forcing the
outcome of an Op or a Test the next time it runs ("what if the grasp fails
here?"), and rewinding to any earlier step (which restores the variables with
the rest of the state). Rewinding replays the run from the start in a new world with the
same forced outcomes: worlds are deterministic, so the state reached is exactly
the one left (trace and world alike), whatever the world is.

Events (each step, state changes, progress of long operations) go to
listeners, which the server turns into WebSocket messages.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from roboflow.lang import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_STEPS,
    ConditionError,
    Expr,
    Machine,
    Node,
    Op,
    OpSite,
    Program,
    Registry,
    RunResult,
    StepEvent,
    Test,
    World,
    eval_expr,
    parse_condition,
)

from .tracelog import TraceLog

Listener = Callable[[str, dict[str, Any]], None]
"""Called with an event kind ("step", "state", "progress", "pose") and its data."""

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
        outcome = self.session._take_forced(site.graph, site.node)
        if outcome is not None:
            return config, outcome
        config, actual = self.inner.perform(site, config)
        return config, self.session._followed(site.key, actual)


@dataclass
class _Returns:
    """Notes how each frame at ``depth`` ends (a previewed Call's callee)."""

    depth: int
    ends: list[str]

    def on_step(self, event: StepEvent) -> None:
        if event.depth == self.depth and event.rule in ("success", "failure"):
            self.ends.append(event.rule)

    def on_halt(self, result: RunResult) -> None:
        pass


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
        if s._forced_at.get(event.step) is not None and event.rule in ("op", "test"):
            record["forced"] = True
        actual = s._actual_at.get(event.step)
        if actual is not None and event.rule == "op":
            record["followed"] = True  # the outcome of the script, not of the world
            if actual != str(event.outcome):
                record["actual"] = actual
        predicted = s._prediction(event)
        if predicted is not None:
            record["predicted"] = predicted  # what the preview said this step would do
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
        follow: Mapping[str, Sequence[str]] | None = None,
    ) -> None:
        self.program = program
        self.follow = {key: list(names) for key, names in (follow or {}).items()}
        """Outcomes to follow (a counterexample's, ``{"graph.node": [...]}``): each Op
        is performed by the world, then takes the next of its list, so a run
        follows that path and the world shows where the robot would be on it."""
        self._used: dict[str, int] = {}
        self._actual_at: dict[int, str] = {}
        self.registry = registry
        self._types = {g.id: {v.name: v.type for v in g.variables()}
                       for g in reversed(program.graphs)}
        self.make_world = make_world
        self.max_steps = max_steps
        self.max_depth = max_depth
        self.breakpoints: set[tuple[str, str]] = set()
        self.conditions: dict[tuple[str, str], tuple[str, Expr]] = {}
        """The breakpoints that stop only where their condition holds: its text and
        its expression."""
        self.listeners: list[Listener] = []
        self._forces: dict[tuple[str, str], str] = {}
        self._forced_at: dict[int, str] = {}
        self._puts: list[tuple[int, str, list[float]]] = []
        """Objects moved by hand (:meth:`put`): after how many steps, which, where."""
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
        if sim is not None and hasattr(sim, "on_frame"):
            from roboflow.worlds.sim.live import Throttle

            sim.on_frame = Throttle(sim, self._pose)
        self._recorder = _Recorder(self)
        self._used = {}
        self._actual_at = {}
        self._predicted: tuple[int, str, str, str, int, str] | None = None
        self._started = time.perf_counter()
        final = getattr(self.world, "final_fields", None)
        self.machine = Machine(
            self.program, self.registry, _Forcing(self.world, self),
            max_steps=self.max_steps, max_depth=self.max_depth,
            observers=[self._recorder], final_fields=final, decide=self._take_forced,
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
            "stack": [{"graph": f.graph, "on_success": f.on_success, "on_failure": f.on_failure,
                       "variables": [{"name": name, "type": str(self._types[f.graph][name]),
                                      "value": value} for name, value in f.variables]}
                      for f in st.stack],
            "steps": st.steps,
            "running": self.running,
            "result": None if result is None else result.to_json(),
            "breakpoints": [{"graph": g, "node": n,
                             "condition": self.conditions.get((g, n), (None,))[0]}
                            for g, n in sorted(self.breakpoints)],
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
        at = self.machine.at
        if at not in self.breakpoints:
            return False
        condition = self.conditions.get(at)
        return condition is None or eval_expr(condition[1], self.machine.variables()) is True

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
        """A fresh run from the start; breakpoints stay, forced outcomes and objects
        moved by hand go."""
        self._forces.clear()
        self._forced_at.clear()
        self._puts.clear()
        self._start()
        state = self.state()
        self._emit("state", state)
        return state

    def rewind(self, step: int) -> dict[str, Any]:
        """Back to the state after ``step`` steps, world restored; the run goes on
        from there (outcomes forced later than ``step`` are forgotten, and so are
        objects moved by hand after it ran; those moved before are moved again
        where they were)."""
        if not 0 <= step <= self.machine.steps:
            raise SessionError(f"step {step} is not in this run: rewind to 0..{self.machine.steps}")
        forced = {k: v for k, v in self._forced_at.items() if k <= step}
        pending = dict(self._forces)
        self._forced_at = forced
        self._puts = [u for u in self._puts if u[0] < step]
        self._start()
        self._replaying = True
        try:
            while self.machine.steps < step:
                for at, name, position in self._puts:
                    if at == self.machine.steps:
                        self._world_put(name, position)
                if self.machine.step() is not None:
                    break
        finally:
            self._replaying = False
        self._forces = pending
        state = self.state()
        self._emit("state", state)
        return state

    def put(self, name: str, position: list[float]) -> list[float]:
        """Move an object of the world by hand (a sim world's ``Simulation.put``),
        remembered at this step: a rewind past it moves it again where it did."""
        rest = self._world_put(name, position)
        self._puts.append((self.machine.steps, name, list(position)))
        return rest

    def _world_put(self, name: str, position: list[float]) -> list[float]:
        put = getattr(getattr(self.world, "sim", None), "put", None)
        if put is None:
            raise SessionError("this world has no objects to move by hand: start a sim session")
        try:
            return list(put(name, position))
        except ValueError as exc:
            raise SessionError(str(exc)) from None

    # -- breakpoints and forced outcomes ------------------------------------------------

    def _node(self, graph: str, node: str) -> Node:
        try:
            return self.program.graph(graph).node(node)
        except KeyError:
            raise SessionError(f"the program has no node {graph}.{node}") from None

    def set_breakpoint(self, graph: str, node: str, on: bool = True,
                       condition: str | None = None) -> None:
        """Stop before ``graph.node`` runs (``on``), or no longer (not ``on``). With a
        ``condition``, a bool expression over the variables of ``graph``, only where
        it holds then."""
        self._node(graph, node)  # checks that the node exists
        if not on:
            self.breakpoints.discard((graph, node))
            self.conditions.pop((graph, node), None)
            return
        if condition is not None and condition.strip():
            self.conditions[(graph, node)] = (condition, self._condition(graph, condition))
        else:
            self.conditions.pop((graph, node), None)
        self.breakpoints.add((graph, node))

    def _condition(self, graph: str, text: str) -> Expr:
        """A breakpoint's condition, checked as a Test's expression is (spec 7.4)."""
        try:
            return parse_condition(self.program.graph(graph), text)
        except ConditionError as exc:
            raise SessionError(f"condition: {exc}") from None

    def force(self, graph: str, node: str, outcome: str | None) -> None:
        """The next time Op or Test ``graph.node`` runs it takes ``outcome`` (None: undo)."""
        found = self._node(graph, node)
        if isinstance(found, Op):
            kind, outcomes = found.operation.type, self.registry[found.operation.type].outcomes
        elif isinstance(found, Test):
            kind, outcomes = "Test", ("true", "false")
        else:
            raise SessionError(f"{graph}.{node} is a {found.kind} node: only the outcome of an "
                               f"Op or a Test can be forced")
        if outcome is None:
            self._forces.pop((graph, node), None)
            return
        if outcome not in outcomes:
            raise SessionError(f"{kind} has no outcome '{outcome}': use one of "
                               f"{', '.join(outcomes)}")
        self._forces[(graph, node)] = outcome

    def _take_forced(self, graph: str, node: str) -> str | None:
        """The outcome forced for the step about to be taken at ``graph.node``, if
        any: one forced at that step before (a rewind replays it), or the one
        pending for the node, used up now."""
        step = self.machine.steps + 1
        outcome = self._forced_at.get(step)
        if outcome is None:
            outcome = self._forces.pop((graph, node), None)
            if outcome is not None:
                self._forced_at[step] = outcome
        return outcome

    # -- previews ----------------------------------------------------------------------

    def preview(self, scope: Literal["op", "call"] = "op") -> dict[str, Any]:
        """What the next operation (``scope`` "op") or the next Call to its return
        ("call") would do, tried on a checkpoint of the world that is then put back
        exactly: the trace, the step count and the world stay as they were. The
        world performs it (a forced outcome or a followed script does not count),
        and the step that then runs it records the prediction (``predicted``), so
        a difference shows where the place changed in between and the program
        adapted."""
        machine, world = self.machine, self.world
        if machine.halted:
            raise SessionError("the run has ended: restart it or rewind to preview a step")
        if not hasattr(world, "preview"):
            raise SessionError("only the simulated robot can preview an operation: start "
                               "a sim session")
        kind, site = machine.pending()
        graph, node = machine.at or ("", "")
        want = "Op" if scope == "op" else "Call"
        if kind != want:
            hint = ("step to an Op to preview it" if scope == "op" else
                    "step to a Call to preview it, or preview the next operation")
            raise SessionError(f"the run is at {graph}.{node}, a {kind}, not an "
                               f"{'operation' if scope == 'op' else 'Call'}: {hint}")
        config = machine.state.config
        if scope == "op":
            assert site is not None

            def perform() -> str:
                return world.perform(site, config)[1]  # type: ignore[union-attr]
        else:
            def perform() -> str:
                return self._call_outcome(world, config)  # type: ignore[arg-type]

        result: dict[str, Any] = world.preview(perform)  # type: ignore[union-attr]
        step = machine.steps + 1
        self._predicted = (step, graph, node, scope, machine.depth, result["outcome"])
        return {"graph": graph, "node": node, "scope": scope, "step": step, **result}

    def _call_outcome(self, world: World, config: Any) -> str:
        """The run of the Call the machine is at, to its return, in a machine of its
        own over ``world``: "success" or "failure" (the callee's end), or "error"
        (the run ended inside it)."""
        scratch = Machine(self.program, self.registry, world, max_steps=self.max_steps,
                          max_depth=self.max_depth, config=config)
        scratch.restore(self.machine.snapshot())
        depth = scratch.depth
        ends: list[str] = []
        scratch.observers.append(_Returns(depth + 1, ends))
        budget = self.max_steps - self.machine.steps
        while budget > 0 and (scratch.step() is None) and scratch.depth > depth:
            budget -= 1
        return ends[-1] if ends and scratch.depth <= depth else "error"

    def _prediction(self, event: StepEvent) -> str | None:
        """The outcome a preview predicted for this step, if it did: an op step's, or
        the return of a previewed Call (then the prediction is used up)."""
        if self._predicted is None:
            return None
        step, graph, node, scope, depth, outcome = self._predicted
        if scope == "op":
            if event.step == step:
                self._predicted = None
                return outcome if (event.graph, event.node) == (graph, node) else None
            return None
        if event.step > step and event.depth == depth + 1 and event.rule in ("success",
                                                                             "failure"):
            self._predicted = None
            return outcome
        return None

    def _followed(self, key: str, actual: str) -> str:
        """The outcome an Op at ``key`` takes after the world answered ``actual``: the
        next one the script to follow has for it, if any (its visits counted as the
        dry world counts them)."""
        names = self.follow.get(key)
        used = self._used.get(key, 0)
        if not names or used >= len(names):
            return actual
        self._used[key] = used + 1
        self._actual_at[self.machine.steps + 1] = str(actual)
        return names[used]

    def _pose(self, frame: dict[str, Any]) -> None:
        """A frame of the 3D view while the robot moves (not while a rewind replays)."""
        if not self._replaying:
            self._emit("pose", frame)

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
