"""The small-step semantics of spec section 4, and the runner with its limits.

A state is ``(n, Γ, σ)``: the current node, a non-empty call stack of frames
``(G, n_s, n_f)`` whose head is the running graph, and the world configuration.
The four rules:

- op:      ``G[n] = Op(o, ns)``, ``[[o]](σ, ns) = (σ', n')``  →  ``(n', Γ, σ')``
- call:    ``G[n] = Call(g, n's, n'f)``  →  ``(entry(P[g]), (P[g], n's, n'f) :: Γ, σ)``
- success: ``G[n] = Success``  →  ``(n_s, tail Γ, σ)``
- failure: ``G[n] = Failure``  →  ``(n_f, tail Γ, σ)``

A :class:`Machine` compiles a valid program once into flat tables (node
indices, successor maps, call frames) so a step is a few list look-ups; the
rules are applied in exactly one place, :meth:`Machine.advance`, which both
single-stepping (the debugger) and whole runs use.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from .events import Observer, Result, Rule, RunResult, StepEvent
from .model import Call, Failure, Op, Operation, Program, Success
from .operations import Registry
from .problems import ProgramError, has_errors
from .validate import validate
from .world import Configuration, OpSite, World, WorldFault

DEFAULT_MAX_STEPS = 100_000
DEFAULT_MAX_DEPTH = 256

TOP = -1
"""The halting mark ⊤ (success): not a node index."""
BOTTOM = -2
"""The halting mark ⊥ (failure): not a node index."""

_OP, _CALL, _SUCCESS, _FAILURE = 0, 1, 2, 3
_NO_SITE = OpSite("", "", Operation(""), (), "")
_NO_NEXT: dict[str, int] = {}
_NO_FRAME = (-3, -3, -3)


@dataclass(frozen=True, slots=True)
class Frame:
    """A call-stack frame ``(G, n_s, n_f)``: the running graph and where its caller
    goes on when it succeeds or fails (None for the halting marks ⊤ and ⊥)."""

    graph: str
    on_success: str | None
    on_failure: str | None


@dataclass(frozen=True, slots=True)
class State:
    """A snapshot of ``(n, Γ, σ)`` plus the step count.

    ``node`` is None once halted; ``result`` then says which mark was reached.
    ``stack`` lists frames head first, as in the spec.
    """

    graph: str | None
    node: str | None
    stack: tuple[Frame, ...]
    config: Configuration
    steps: int
    result: Result | None


class Machine:
    """One run of a program in a world, advanced step by step.

    Observers get a :class:`StepEvent` after every step and one
    :class:`RunResult` when the run halts or stops with an error.
    """

    def __init__(
        self,
        program: Program,
        registry: Registry,
        world: World,
        config: Configuration = None,
        *,
        max_steps: int = DEFAULT_MAX_STEPS,
        max_depth: int = DEFAULT_MAX_DEPTH,
        observers: Iterable[Observer] = (),
        final_fields: Callable[[], dict[str, Any]] | None = None,
    ) -> None:
        """``final_fields``, if given, is called when the run ends; what it returns is
        added to the final record (the sim world's goal and times)."""
        problems = validate(program, registry)
        if has_errors(problems):
            raise ProgramError([p for p in problems if p.is_error])
        if max_steps < 0 or max_depth < 1:
            raise ValueError("max_steps must be >= 0 and max_depth >= 1")
        self.program = program
        self.world = world
        self.max_steps = max_steps
        self.max_depth = max_depth
        self.observers: list[Observer] = list(observers)
        self._final_fields = final_fields
        self._compile(program, registry)
        self._n = self._entries[0]
        self._stack: list[tuple[int, int, int]] = [(0, TOP, BOTTOM)]
        self._config = config
        self._steps = 0
        self._result: RunResult | None = None

    # -- compilation -----------------------------------------------------------

    def _compile(self, program: Program, registry: Registry) -> None:
        graph_index = {g.id: i for i, g in enumerate(program.graphs)}
        index: list[dict[str, int]] = []
        names: list[tuple[str, str]] = []
        for g in program.graphs:
            local: dict[str, int] = {}
            for nid, _ in g.nodes:
                local[nid] = len(names)
                names.append((g.id, nid))
            index.append(local)
        self._names = names
        self._graph_ids = [g.id for g in program.graphs]
        self._entries = [index[i][g.nodes[0][0]] for i, g in enumerate(program.graphs)]
        # Tables indexed by node; slots that do not apply to a kind hold placeholders.
        kinds: list[int] = []
        sites: list[OpSite] = []
        nexts: list[dict[str, int]] = []
        frames: list[tuple[int, int, int]] = []
        for gi, g in enumerate(program.graphs):
            local = index[gi]
            for nid, node in g.nodes:
                site, nxt, frame = _NO_SITE, _NO_NEXT, _NO_FRAME
                if isinstance(node, Op):
                    kinds.append(_OP)
                    outcomes = registry[node.operation.type].outcomes
                    site = OpSite(g.id, nid, node.operation, outcomes, f"{g.id}.{nid}")
                    # a valid program has every output connected (no E007)
                    nxt = {o: local[str(s)] for o, s in zip(outcomes, node.successors,
                                                            strict=True)}
                elif isinstance(node, Call):
                    kinds.append(_CALL)
                    frame = (graph_index[node.graph], local[str(node.on_success)],
                             local[str(node.on_failure)])
                elif isinstance(node, Success):
                    kinds.append(_SUCCESS)
                else:
                    assert isinstance(node, Failure)
                    kinds.append(_FAILURE)
                sites.append(site)
                nexts.append(nxt)
                frames.append(frame)
        self._kinds = kinds
        self._sites = sites
        self._nexts = nexts
        self._frames = frames

    # -- inspection ------------------------------------------------------------

    @property
    def halted(self) -> bool:
        """True once the run has reached ⊤ or ⊥ or stopped with an error."""
        return self._result is not None

    @property
    def result(self) -> RunResult | None:
        return self._result

    @property
    def steps(self) -> int:
        return self._steps

    @property
    def config(self) -> Configuration:
        return self._config

    @property
    def at(self) -> tuple[str, str] | None:
        """The current (graph, node), None once halted: :attr:`state` without building
        the stack, for checks made at every step (breakpoints)."""
        n = self._n
        return self._names[n] if n >= 0 else None

    @property
    def depth(self) -> int:
        """The number of frames on the call stack, without building them."""
        return len(self._stack)

    def site(self, graph: str, node: str) -> OpSite | None:
        """The operation site of an Op node, or None for other nodes."""
        for i, name in enumerate(self._names):
            if name == (graph, node):
                return self._sites[i]
        raise KeyError(f"{graph}.{node}")

    @property
    def state(self) -> State:
        n = self._n
        graph, node = self._names[n] if n >= 0 else (None, None)
        frames = tuple(
            Frame(
                self._graph_ids[g],
                self._names[s][1] if s >= 0 else None,
                self._names[f][1] if f >= 0 else None,
            )
            for g, s, f in reversed(self._stack)
        )
        halted = None
        if self._result is not None:
            halted = self._result.result
        return State(graph, node, frames, self._config, self._steps, halted)

    # -- the rules ---------------------------------------------------------------

    def advance(self, budget: int) -> RunResult | None:
        """Apply up to ``budget`` steps; return the result if the run ended."""
        if self._result is not None:
            return self._result
        kinds, sites, nexts, frames = self._kinds, self._sites, self._nexts, self._frames
        entries = self._entries
        perform = self.world.perform
        observers = self.observers
        stack = self._stack
        max_depth = self.max_depth
        n, config, steps = self._n, self._config, self._steps
        stop = min(self.max_steps, steps + budget)
        error: str | None = None
        rule: Rule
        outcome = ""
        try:
            while n >= 0 and steps < stop:
                kind = kinds[n]
                if kind == _OP:
                    site = sites[n]
                    try:
                        config, outcome = perform(site, config)
                    except WorldFault as exc:
                        error = f"the world failed to perform {site.key}: {exc}"
                        break
                    nxt = nexts[n].get(outcome, BOTTOM - 1)
                    if nxt < BOTTOM:
                        error = (
                            f"the world answered outcome {outcome!r} at {site.key}, "
                            f"which {site.operation.type} does not have "
                            f"(it has {', '.join(site.outcomes)})"
                        )
                        break
                    rule = "op"
                elif kind == _CALL:
                    frame = frames[n]
                    if len(stack) >= max_depth:
                        graph, node = self._names[n]
                        error = (
                            f"the call at {graph}.{node} would make the call stack deeper "
                            f"than max_depth ({max_depth} frames): make the recursion end, "
                            f"or raise --max-depth"
                        )
                        break
                    stack.append(frame)
                    nxt = entries[frame[0]]
                    rule = "call"
                elif kind == _SUCCESS:
                    nxt = stack.pop()[1]
                    rule = "success"
                else:
                    nxt = stack.pop()[2]
                    rule = "failure"
                steps += 1
                if observers:
                    # the event describes the state before the step: undo the stack change
                    graph, node = self._names[n]
                    if kind == _OP:
                        event = StepEvent(steps, graph, node, rule, outcome, len(stack))
                    else:
                        depth = len(stack) + (-1 if kind == _CALL else 1)
                        event = StepEvent(steps, graph, node, rule, None, depth)
                    for obs in observers:
                        obs.on_step(event)
                n = nxt
        finally:
            self._n, self._config, self._steps = n, config, steps
        if error is None:
            if n == TOP:
                return self._halt(RunResult("success", steps))
            if n == BOTTOM:
                return self._halt(RunResult("failure", steps))
            if steps >= self.max_steps:
                error = (
                    f"the run took {self.max_steps} steps without halting (max_steps): "
                    f"raise --max-steps, or check for a loop that never ends"
                )
            else:
                return None
        return self._halt(RunResult("error", steps, error))

    def _halt(self, result: RunResult) -> RunResult:
        if self._final_fields is not None:
            result = RunResult(result.result, result.steps, result.error,
                               {**result.extra, **self._final_fields()})
        self._result = result
        for obs in self.observers:
            obs.on_halt(result)
        return result

    def step(self) -> RunResult | None:
        """Apply one rule; return the result if the run ended."""
        return self.advance(1)

    def run(self) -> RunResult:
        """Run until the program halts or a limit is reached."""
        result = self.advance(max(self.max_steps - self._steps, 0))
        assert result is not None  # the budget reaches max_steps, so the run has ended
        return result


def run(
    program: Program,
    registry: Registry,
    world: World,
    config: Configuration = None,
    *,
    max_steps: int = DEFAULT_MAX_STEPS,
    max_depth: int = DEFAULT_MAX_DEPTH,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Run ``program`` in ``world`` from configuration ``config`` to the end."""
    machine = Machine(
        program, registry, world, config,
        max_steps=max_steps, max_depth=max_depth, observers=observers,
    )
    return machine.run()
