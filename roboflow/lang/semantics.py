"""The small-step semantics of spec sections 4 and 7.2, and the runner with its
limits.

A state is ``(n, Γ, σ)``: the current node, a non-empty call stack of frames
``(G, n_s, n_f, ρ)`` whose head is the running graph, and the world
configuration; ρ holds the frame's variables. The six rules:

- op:      ``G[n] = Op(o, ns)``, ``[[o[ρ]]](σ, ns) = (σ', n')``  →  ``(n', Γ, σ')``
- call:    ``G[n] = Call(g(es), n's, n'f)``  →
           ``(entry(P[g]), (P[g], n's, n'f, init(P[g])[xs ↦ [[es]]ρ]) :: Γ, σ)``
- success: ``G[n] = Success``  →  ``(n_s, tail Γ, σ)``
- failure: ``G[n] = Failure``  →  ``(n_f, tail Γ, σ)``
- set:     ``G[n] = Set(x, e, n')``  →  ``(n', (G, n_s, n_f, ρ[x ↦ [[e]]ρ]) :: tail Γ, σ)``
- test:    ``G[n] = Test(e, n_t, n_f')``  →  ``(n_t or n_f', Γ, σ)`` as ``[[e]]ρ`` says

A :class:`Machine` compiles a valid program once into flat tables (node
indices, successor maps, call frames, expressions as Python functions of a
frame's slots, :func:`.expressions.compile_expr`) so a step is a few list
look-ups; the rules are applied in exactly one place, :meth:`Machine.advance`,
which both single-stepping (the debugger) and whole runs use. A frame's ρ is a
list of slots (the graph's parameters, then its locals); a version 1 program's
frames have none.
"""

from __future__ import annotations

import gc
from array import array
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, assert_never

from .events import Observer, Result, Rule, RunResult, StateEvent, StepEvent
from .expressions import Compiled, compile_expr, variables_read
from .model import (
    Call,
    Failure,
    IntType,
    Op,
    Operation,
    Program,
    Set,
    Success,
    Test,
    Type,
    Value,
    fits,
    value_text,
)
from .operations import Registry
from .problems import ProgramError, has_errors
from .validate import validate
from .values import Params
from .world import Configuration, OpSite, World, WorldFault

DEFAULT_MAX_STEPS = 100_000
DEFAULT_MAX_DEPTH = 256

TOP = -1
"""The halting mark ⊤ (success): not a node index."""
BOTTOM = -2
"""The halting mark ⊥ (failure): not a node index."""

_OP, _CALL, _SUCCESS, _FAILURE, _BOUND, _SET, _TEST = 0, 1, 2, 3, 4, 5, 6
"""Node kinds. An Op with ``$x`` parameters is a kind of its own (``_BOUND``), so
a version 1 program's steps take the very path they took before version 2."""
_KIND_NAMES = {_CALL: "Call", _SUCCESS: "Success", _FAILURE: "Failure", _SET: "Set",
               _TEST: "Test"}
_NO_SITE = OpSite("", "", Operation(""), (), "")
_NO_NEXT: dict[str, int] = {}
_NO_FRAME = (-3, -3, -3)
_NO_ARGS: tuple[Compiled, ...] = ()


Snapshot = tuple[int, tuple[tuple[int, int, int, tuple[Value, ...]], ...]]
"""A run's ``(n, Γ)`` as :meth:`Machine.snapshot` gives it: hashable."""


End = tuple[str, str | None]
"""How a run ended: ``("success" | "failure" | "error", the error's message)``."""
_END: dict[int, End] = {TOP: ("success", None), BOTTOM: ("failure", None)}


@dataclass(frozen=True, slots=True)
class Explored:
    """The states of :meth:`Machine.explore` (``snap(i)``: state ``i`` as a
    :data:`Snapshot`), numbered in the order breadth-first
    search met them, and the steps between them, kept flat: state ``i``'s steps
    are ``first[i]`` to ``first[i + 1]``, each with the outcome it took (an
    Op's or a Test's, None for the others), the state after (``target``, -1
    where the run ended) and, where it ended, how (``ends``, by step; ``limit``
    where ``max_states`` cut it). ``pedge[j]`` is the step that first reached
    state ``j``, so those links give shortest runs; ``levels[d]`` is the first
    state ``d`` steps from the start."""

    keys: array[int]  # each state's node + width * its stack's number
    stacks: list[tuple[Any, ...]]
    width: int
    pedge: array[int]
    first: array[int]
    outcome: array[int]  # each step's outcome, by its code in outcome_names
    outcome_names: list[str | None]
    target: array[int]
    ends: dict[int, End]
    levels: list[int]
    complete: bool

    def node(self, state: int) -> int:
        return self.keys[state] % self.width

    def snap(self, state: int) -> Snapshot:
        sid, n = divmod(self.keys[state], self.width)
        return n, self.stacks[sid]


@dataclass(frozen=True, slots=True)
class Frame:
    """A call-stack frame ``(G, n_s, n_f, ρ)``: the running graph, where its caller
    goes on when it succeeds or fails (None for the halting marks ⊤ and ⊥), and
    its variables with their values, in declaration order (none in version 1)."""

    graph: str
    on_success: str | None
    on_failure: str | None
    variables: tuple[tuple[str, Value], ...] = ()


@dataclass(frozen=True, slots=True)
class _Bound:
    """An Op with ``$x`` parameters: its site is made afresh at each step, o[ρ]."""

    site: OpSite
    slots: tuple[tuple[str, int], ...]  # parameter -> slot of the variable


@dataclass(frozen=True, slots=True)
class _Store:
    """Where a Set or a Call argument stores a value: the slot, and the type whose
    range the value must be within (None: no range to check)."""

    slot: int
    name: str
    type: Type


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
        decide: Callable[[str, str], str | None] | None = None,
    ) -> None:
        """``final_fields``, if given, is called when the run ends; what it returns is
        added to the final record (the sim world's goal and times). ``decide``, if
        given, is asked at each Test step (graph, node) and may answer the outcome
        (``"true"`` or ``"false"``) in place of the expression: the debugger's
        forced outcome, as a forcing world answers for an Op; None lets the
        expression decide."""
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
        self._decide = decide
        self._compile(program, registry)
        self._n = self._entries[0]
        self._stack: list[tuple[int, int, int, list[Value]]] = [
            (0, TOP, BOTTOM, list(self._inits[0]))]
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
        # a frame's slots: the graph's parameters, then its locals
        self._variables = [tuple(v.name for v in g.variables()) for g in program.graphs]
        self._inits: list[tuple[Value, ...]] = [
            tuple(None for _ in g.params) + tuple(v.init for v in g.locals)  # type: ignore[misc]
            for g in program.graphs]
        # Tables indexed by node; slots that do not apply to a kind hold placeholders.
        kinds: list[int] = []
        sites: list[OpSite] = []
        nexts: list[dict[str, int]] = []
        frames: list[tuple[int, int, int]] = []
        exprs: list[Compiled | None] = []  # a Set's value, a Test's condition
        stores: list[_Store | None] = []  # where a Set stores
        args: list[tuple[Compiled, ...]] = []  # a Call's arguments
        bound: list[_Bound | None] = []  # an Op's $x
        for gi, g in enumerate(program.graphs):
            local = index[gi]
            slots = {name: i for i, name in enumerate(self._variables[gi])}
            types = {v.name: v.type for v in g.variables()}
            for nid, node in g.nodes:
                site, nxt, frame, expr, store, arg, bind = (
                    _NO_SITE, _NO_NEXT, _NO_FRAME, None, None, _NO_ARGS, None)
                match node:
                    case Op(operation=o, successors=successors):
                        kinds.append(_BOUND if o.variables() else _OP)
                        outcomes = registry[o.type].outcomes
                        site = OpSite(g.id, nid, o, outcomes, f"{g.id}.{nid}")
                        # a valid program has every output connected (no E007)
                        nxt = {o: local[str(s)] for o, s in zip(outcomes, successors,
                                                                strict=True)}
                        variables = o.variables()
                        if variables:
                            bind = _Bound(site, tuple((p, slots[x]) for p, x in variables.items()))
                    case Call(graph=callee, on_success=ns, on_failure=nf, args=call_args):
                        kinds.append(_CALL)
                        frame = (graph_index[callee], local[str(ns)], local[str(nf)])
                        arg = tuple(compile_expr(a, slots) for a in call_args)
                    case Set(var=x, expr=e, next=n):
                        kinds.append(_SET)
                        expr = compile_expr(e, slots)
                        store = _Store(slots[x], x, types[x])
                        nxt = {"next": local[str(n)]}
                    case Test(expr=e, on_true=t, on_false=f):
                        kinds.append(_TEST)
                        expr = compile_expr(e, slots)
                        nxt = {"true": local[str(t)], "false": local[str(f)]}
                    case Success():
                        kinds.append(_SUCCESS)
                    case Failure():
                        kinds.append(_FAILURE)
                    case _:
                        assert_never(node)
                sites.append(site)
                nexts.append(nxt)
                frames.append(frame)
                exprs.append(expr)
                stores.append(store)
                args.append(arg)
                bound.append(bind)
        self._kinds = kinds
        self._sites = sites
        self._nexts = nexts
        self._frames = frames
        self._exprs = exprs
        self._stores = stores
        self._args = args
        self._bound = bound
        self._params = [tuple(_Store(i, p.name, p.type) for i, p in enumerate(g.params))
                        for g in program.graphs]
        self._branches = [tuple(nxt.items()) for nxt in nexts]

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

    def variables(self) -> dict[str, Value]:
        """The running frame's variables and their values (empty once halted): what
        a breakpoint's condition is evaluated with, without building the stack."""
        if not self._stack:
            return {}
        g, _, _, rho = self._stack[-1]
        return dict(zip(self._variables[g], rho, strict=True))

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
                tuple(zip(self._variables[g], rho, strict=True)),
            )
            for g, s, f, rho in reversed(self._stack)
        )
        halted = None
        if self._result is not None:
            halted = self._result.result
        return State(graph, node, frames, self._config, self._steps, halted)

    # -- exploring every outcome (roboflow verify) ----------------------------------

    def snapshot(self) -> Snapshot:
        """The state ``(n, Γ)`` as a hashable value, without σ and the step count:
        the node index and each frame's graph, continuations and variables. With
        a world that keeps no configuration it is the whole state of the run, so
        a model checker can tell states apart and come back to them."""
        return self._n, tuple((g, s, f, tuple(rho)) for g, s, f, rho in self._stack)

    def restore(self, snap: Snapshot) -> None:
        """Go back to a state :meth:`snapshot` gave, not halted, at step 0."""
        n, stack = snap
        self._n = n
        self._stack = [(g, s, f, list(rho)) for g, s, f, rho in stack]
        self._steps = 0
        self._result = None

    def node_name(self, n: int) -> tuple[str, str]:
        """Node index ``n``'s (graph, node)."""
        return self._names[n]

    def node_kind(self, n: int) -> str:
        """Node index ``n``'s kind: Op, Call, Set, Test, Success or Failure."""
        kind = self._kinds[n]
        return "Op" if kind in (_OP, _BOUND) else _KIND_NAMES[kind]

    def is_op(self, n: int) -> bool:
        return self._kinds[n] in (_OP, _BOUND)

    def is_bound(self, n: int) -> bool:
        """Whether node index ``n`` is an Op with ``$x`` parameters."""
        return self._kinds[n] == _BOUND

    def site_at(self, snap: Snapshot) -> OpSite:
        """The site of the Op a snapshot is at, its ``$x`` put in (o[ρ])."""
        n, stack = snap
        bind = self._bound[n]
        return self._sites[n] if bind is None else _substitute(bind, stack[-1][3])

    @property
    def slot_names(self) -> list[tuple[str, ...]]:
        """Each graph's variables, in the order of a frame's slots."""
        return self._variables

    def explore(self, max_states: int, observed: Iterable[str] = ()) -> Explored:
        """Every state the run can reach from the current one, whatever the world
        answers: breadth first, each state once, an Op taking each of its outcomes
        and every other node the step its rule gives (see :class:`Explored`).

        These are the rules of :meth:`advance`, with the same tables, applied to
        snapshots rather than to the running state, for the model checker
        (``roboflow verify``), which takes every branch of every state once and
        cannot afford a restore and a step per branch. tests/test_verify.py holds
        them to agree with the reference interpreter over generated programs.

        A variable no step can read before it is set again (dead, as a compiler's
        liveness analysis has it) is put back to its initial value, so that
        states that differ in dead variables alone, which have the same futures,
        are one (the dead-variable reduction of explicit-state model checkers,
        as SPIN does). ``observed`` names variables that stay live everywhere:
        those a property reads."""
        collecting = gc.isenabled()
        gc.disable()  # millions of tuples made, none in a cycle: the collector would
        # walk the growing index again and again for nothing (8 s against 5.6 s)
        try:
            return self._explore(max_states, set(observed))
        finally:
            if collecting:
                gc.enable()

    def _explore(self, max_states: int, observed: set[str]) -> Explored:
        kinds, nexts, branches, exprs, stores = (self._kinds, self._nexts, self._branches,
                                                 self._exprs, self._stores)
        reset = self._dead_slots(observed)  # (node, target) -> the slots to put back
        inits = self._inits
        width = len(kinds)
        n0, stack0 = self.snapshot()
        # a state is one int, node + width * (its call stack's number): Ops and Tests
        # keep the stack, so their steps look up two ints, never a stack
        stacks: list[tuple[Any, ...]] = [stack0]
        stack_ids: dict[tuple[Any, ...], int] = {stack0: 0}
        keys = array("q", [n0])
        index: dict[int, int] = {n0: 0}
        get = index.get
        pedge = array("q", [-1])
        first = array("q", [0])
        names: list[str | None] = [None, "true", "false"]  # outcomes by code
        code = {o: i for i, o in enumerate(names)}
        coded = [tuple((code.setdefault(o, len(code)), t, reset.get((n, t)))
                       for o, t in b) for n, b in enumerate(branches)]
        names = list(code)
        true, false = code["true"], code["false"]
        outcome = array("b")
        target = array("q")
        ends: dict[int, End] = {}
        levels: list[int] = [0, 1]
        add_out, add_target, add_key, add_pedge = (outcome.append, target.append, keys.append,
                                                   pedge.append)
        def visit(key: int, step: int) -> int:
            """The number of the state ``key``, a new one if it is new (reached by
            ``step``); -1 past ``max_states``."""
            j = get(key)
            if j is None:
                if len(keys) >= max_states:
                    return -1
                j = index[key] = len(keys)
                add_key(key)
                add_pedge(step)
            return j

        steps = 0
        i = 0
        op_kinds = (_OP, _BOUND)
        for here in keys:  # the states found while going are gone through in turn
            if i == levels[-1]:
                levels.append(len(keys))
            sid, n = divmod(here, width)
            kind = kinds[n]
            if kind in op_kinds:  # each outcome; the call stack stays unless dead slots go
                base = width * sid
                for o, t, dead in coded[n]:
                    j = visit(t + base if dead is None else t + width * self._intern(
                        stacks, stack_ids, _revive(stacks[sid], dead, inits)), steps)
                    if j < 0:
                        ends[steps] = ("limit", None)
                    add_out(o)
                    add_target(j)
                    steps += 1
                first.append(steps)
                i += 1
                continue
            stack = stacks[sid]
            o = 0
            after: Snapshot | None
            end: End | None = None
            if kind == _TEST:
                if exprs[n](stack[-1][3]):  # type: ignore[misc]
                    o, after = true, (nexts[n]["true"], stack)
                else:
                    o, after = false, (nexts[n]["false"], stack)
                dead = reset.get((n, after[0]))
                if dead is not None:
                    after = (after[0], _revive(stack, dead, inits))
            elif kind == _SET:
                g, on_s, on_f, rho = stack[-1]
                value = exprs[n](rho)  # type: ignore[misc]
                store = stores[n]
                assert store is not None
                if type(store.type) is IntType and not fits(value, store.type):
                    after, end = None, ("error", _out_of_range(
                        self._names[n], f"store {value_text(value)} in '{store.name}'",
                        store.type))
                else:
                    k = store.slot
                    t = nexts[n]["next"]
                    after = (t, (*stack[:-1],
                                 (g, on_s, on_f, (*rho[:k], value, *rho[k + 1:]))))
                    dead = reset.get((n, t))
                    if dead is not None:
                        after = (t, _revive(after[1], dead, inits))
            else:
                after, end = self._leave_or_call(n, stack, reset)
            if after is None:  # the run ends here
                add_out(o)
                ends[steps] = end  # type: ignore[assignment]
                add_target(-1)
                steps += 1
                first.append(steps)
                i += 1
                continue
            t, new_stack = after
            j = visit(t + width * (sid if new_stack is stack else
                                   self._intern(stacks, stack_ids, new_stack)), steps)
            if j < 0:
                ends[steps] = ("limit", None)
            add_out(o)
            add_target(j)
            steps += 1
            first.append(steps)
            i += 1
        complete = "limit" not in (end[0] for end in ends.values())
        return Explored(keys, stacks, width, pedge, first, outcome, names, target, ends,
                        levels[:-1], complete)

    @staticmethod
    def _intern(stacks: list[tuple[Any, ...]], ids: dict[tuple[Any, ...], int],
                stack: tuple[Any, ...]) -> int:
        """A call stack's number (:meth:`explore`), a new one for a new stack."""
        sid = ids.get(stack)
        if sid is None:
            sid = ids[stack] = len(stacks)
            stacks.append(stack)
        return sid

    def _dead_slots(self, observed: set[str]) -> dict[tuple[int, int], tuple[int, ...]]:
        """For each step from node ``n`` to node ``t`` of its graph, the slots of the
        frame that may hold a value there but are dead at ``t``: put back to
        their initial values (:meth:`explore`). ``(n, -1 - e)``: a Call's callee
        frame at its entry ``e``; ``(-1, t)``: a caller's frame when a callee
        returns to ``t``. Liveness as compilers compute it, backwards to
        a fixed point: a node's live slots are those it reads, and those live
        after it that it does not set; ``observed`` names are live everywhere."""
        names, kinds = self._names, self._kinds
        reads: list[set[int]] = []
        writes: list[set[int]] = []
        succ: list[list[int]] = []
        graph_of: list[int] = []
        lookup = {name: i for i, name in enumerate(names)}
        for gi, g in enumerate(self.program.graphs):
            slots = {v: i for i, v in enumerate(self._variables[gi])}
            always = {i for v, i in slots.items() if v in observed}
            for nid, node in g.nodes:
                n = lookup[(g.id, nid)]
                graph_of.append(gi)
                match node:
                    case Op(operation=o):
                        r = {slots[x] for x in o.variables().values()}
                    case Call(args=call_args):
                        r = {slots[x] for a in call_args for x in variables_read(a)}
                    case Set(expr=e) | Test(expr=e):
                        r = {slots[x] for x in variables_read(e)}
                    case _:
                        r = set()
                reads.append(r | always)
                writes.append({slots[node.var]} if isinstance(node, Set) else set())
                if isinstance(node, Call):
                    succ.append([self._frames[n][1], self._frames[n][2]])
                else:
                    succ.append([t for t in self._nexts[n].values() if t >= 0])
        live = [set(r) for r in reads]
        changed = True
        while changed:
            changed = False
            for n in range(len(names) - 1, -1, -1):
                after = set().union(*(live[t] for t in succ[n])) if succ[n] else set()
                new = reads[n] | (after - writes[n])
                if new != live[n]:
                    live[n], changed = new, True
        out: dict[tuple[int, int], tuple[int, ...]] = {}
        for n in range(len(names)):
            width = len(self._variables[graph_of[n]])
            held = live[n] | writes[n]
            for t in succ[n]:
                dead = tuple(i for i in range(width) if i in held and i not in live[t])
                if dead:
                    out[(n, t)] = dead
            if kinds[n] == _CALL:  # the callee's frame, at its entry
                callee = self._frames[n][0]
                entry = self._entries[callee]
                dead = tuple(i for i in range(len(self._variables[callee]))
                             if i not in live[entry])
                if dead:
                    out[(n, -1 - entry)] = dead
                for t in succ[n]:  # the caller's, when the callee returns there
                    dead = tuple(i for i in range(width) if i not in live[t])
                    if dead:
                        out[(-1, t)] = dead
        return out

    def _leave_or_call(self, n: int, stack: tuple[Any, ...],
                       reset: dict[tuple[int, int], tuple[int, ...]]
                       ) -> tuple[Snapshot | None, End | None]:
        """The call, success or failure rule on a snapshot (:meth:`explore`), with
        the dead slots of the frame that goes on put back (``reset``)."""
        kind = self._kinds[n]
        if kind == _CALL:
            rho = stack[-1][3]
            callee, ns, nf = self._frames[n]
            new = list(self._inits[callee])
            for a, p in zip(self._args[n], self._params[callee], strict=True):
                v = a(rho)
                if type(p.type) is IntType and not fits(v, p.type):
                    return None, ("error", _out_of_range(
                        self._names[n], f"pass {value_text(v)} to parameter '{p.name}' of "
                        f"'{self._graph_ids[callee]}'", p.type))
                new[p.slot] = v
            if len(stack) >= self.max_depth:
                graph, node = self._names[n]
                return None, ("error", (
                    f"the call at {graph}.{node} would make the call stack deeper than "
                    f"max_depth ({self.max_depth} frames): make the recursion end, or raise "
                    f"--max-depth"))
            entry = self._entries[callee]
            frame = (callee, ns, nf, tuple(new))
            dead = reset.get((n, -1 - entry))
            if dead is not None:
                frame = _revive((frame,), dead, self._inits)[0]
            return (entry, (*stack, frame)), None
        _, on_s, on_f, _ = stack[-1]
        nxt = on_s if kind == _SUCCESS else on_f
        if nxt < 0:
            return None, _END[nxt]
        rest = stack[:-1]
        dead = reset.get((-1, nxt))  # the caller goes on at its Call's ns or nf
        if dead is not None:
            rest = _revive(rest, dead, self._inits)
        return (nxt, rest), None

    def frame_values(self) -> tuple[dict[str, Value], ...]:
        """Each frame's variables, the running frame first: :attr:`state`'s, without
        building the rest of it."""
        names = self._variables
        return tuple(dict(zip(names[g], rho, strict=True))
                     for g, _, _, rho in reversed(self._stack))

    def pending(self) -> tuple[str, OpSite | None]:
        """The kind of the node the run is at (``Op``, ``Call``, ``Set``, ``Test``,
        ``Success``, ``Failure``; ``halted`` once it ended) and, for an Op, its
        site with the running frame's values put in for its ``$x`` (o[ρ])."""
        n = self._n
        if n < 0 or self._result is not None:
            return "halted", None
        kind = self._kinds[n]
        if kind == _OP:
            return "Op", self._sites[n]
        if kind == _BOUND:
            return "Op", _substitute(self._bound[n], self._stack[-1][3])  # type: ignore[arg-type]
        return _KIND_NAMES[kind], None

    # -- the rules ---------------------------------------------------------------

    def advance(self, budget: int) -> RunResult | None:
        """Apply up to ``budget`` steps; return the result if the run ended."""
        if self._result is not None:
            return self._result
        kinds, sites, nexts, frames = self._kinds, self._sites, self._nexts, self._frames
        exprs, stores, args, bound = self._exprs, self._stores, self._args, self._bound
        entries, inits, params = self._entries, self._inits, self._params
        perform = self.world.perform
        decide = self._decide
        observers = self.observers
        stack = self._stack
        max_depth = self.max_depth
        n, config, steps = self._n, self._config, self._steps
        rho = stack[-1][3]
        stop = min(self.max_steps, steps + budget)
        error: str | None = None
        rule: Rule
        outcome = ""
        value: Value = None  # type: ignore[assignment]
        site = _NO_SITE
        try:
            while n >= 0 and steps < stop:
                kind = kinds[n]
                if kind == _OP:
                    site = sites[n]
                    try:
                        config, outcome = perform(site, config)
                    except WorldFault as exc:
                        error = _world_failed(site, exc)
                        break
                    nxt = nexts[n].get(outcome, BOTTOM - 1)
                    if nxt < BOTTOM:
                        error = _no_such_outcome(site, outcome)
                        break
                    rule = "op"
                elif kind == _CALL:
                    frame = frames[n]
                    callee = frame[0]
                    new = list(inits[callee])
                    for a, p in zip(args[n], params[callee], strict=True):
                        v = a(rho)
                        if type(p.type) is IntType and not fits(v, p.type):
                            error = _out_of_range(
                                self._names[n], f"pass {value_text(v)} to parameter "
                                f"'{p.name}' of '{self._graph_ids[callee]}'", p.type)
                            break
                        new[p.slot] = v
                    if error is not None:
                        break
                    if len(stack) >= max_depth:
                        graph, node = self._names[n]
                        error = (
                            f"the call at {graph}.{node} would make the call stack deeper "
                            f"than max_depth ({max_depth} frames): make the recursion end, "
                            f"or raise --max-depth"
                        )
                        break
                    stack.append((*frame, new))
                    rho = new
                    nxt = entries[callee]
                    rule = "call"
                elif kind == _SUCCESS:
                    nxt = stack.pop()[1]
                    if stack:
                        rho = stack[-1][3]
                    rule = "success"
                elif kind == _FAILURE:
                    nxt = stack.pop()[2]
                    if stack:
                        rho = stack[-1][3]
                    rule = "failure"
                elif kind == _BOUND:  # the op rule, with o[ρ]
                    site = _substitute(bound[n], rho)  # type: ignore[arg-type]
                    try:
                        config, outcome = perform(site, config)
                    except WorldFault as exc:
                        error = _world_failed(site, exc)
                        break
                    nxt = nexts[n].get(outcome, BOTTOM - 1)
                    if nxt < BOTTOM:
                        error = _no_such_outcome(site, outcome)
                        break
                    rule = "op"
                elif kind == _SET:
                    value = exprs[n](rho)  # type: ignore[misc]
                    store = stores[n]
                    assert store is not None
                    if type(store.type) is IntType and not fits(value, store.type):
                        error = _out_of_range(self._names[n], f"store {value_text(value)} in "
                                              f"'{store.name}'", store.type)
                        break
                    rho[store.slot] = value
                    nxt = nexts[n]["next"]
                    rule = "set"
                else:
                    decided = None if decide is None else decide(*self._names[n])
                    if decided is None:
                        outcome = "true" if exprs[n](rho) else "false"  # type: ignore[misc]
                    elif decided in ("true", "false"):
                        outcome = decided
                    else:
                        graph, node = self._names[n]
                        error = f"the outcome {decided!r} forced at {graph}.{node} is not " \
                                f"one of a Test's (true, false)"
                        break
                    nxt = nexts[n][outcome]
                    rule = "test"
                steps += 1
                if observers:
                    # the event describes the state before the step: undo the stack change
                    graph, node = self._names[n]
                    if kind == _OP:
                        event = StepEvent(steps, graph, node, rule, outcome, len(stack))
                    elif kind <= _FAILURE:
                        depth = len(stack) + (-1 if kind == _CALL else 1)
                        event = StepEvent(steps, graph, node, rule, None, depth)
                    elif kind == _BOUND:
                        event = StateEvent(steps, graph, node, rule, outcome, len(stack))
                        event.params = site.operation.params
                    elif kind == _SET:
                        event = StateEvent(steps, graph, node, rule, None, len(stack))
                        event.var, event.value = stores[n].name, value  # type: ignore[union-attr]
                    else:
                        event = StepEvent(steps, graph, node, rule, outcome, len(stack))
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


def _revive(stack: tuple[Any, ...], dead: tuple[int, ...], inits: list[tuple[Value, ...]]
            ) -> tuple[Any, ...]:
    """``stack`` with the running frame's ``dead`` slots put back to their initial
    values (:meth:`Machine.explore`)."""
    g, s, f, rho = stack[-1]
    init = inits[g]
    new = list(rho)
    for i in dead:
        new[i] = init[i]
    return (*stack[:-1], (g, s, f, tuple(new)))


def _substitute(bind: _Bound, rho: Sequence[Value]) -> OpSite:
    """The site of an Op with ``$x`` parameters at this step: o[ρ]."""
    site = bind.site
    params = dict(site.operation.params)
    for name, slot in bind.slots:
        params[name] = rho[slot]
    return OpSite(site.graph, site.node, Operation(site.operation.type, Params(params)),
                  site.outcomes, site.key)


def _world_failed(site: OpSite, exc: WorldFault) -> str:
    return f"the world failed to perform {site.key}: {exc}"


def _no_such_outcome(site: OpSite, outcome: str) -> str:
    return (f"the world answered outcome {outcome!r} at {site.key}, which "
            f"{site.operation.type} does not have (it has {', '.join(site.outcomes)})")


def _out_of_range(where: tuple[str, str], what: str, t: Type) -> str:
    """The range error of spec 7.2: names the node, the variable, the value, the range."""
    graph, node = where
    return (f"{graph}.{node} would {what}, outside {t}: widen the range, or change the "
            f"program so the value stays within it")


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
