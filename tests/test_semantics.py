"""The small-step semantics of spec section 4: each rule, the limits, the state."""

from __future__ import annotations

import pytest

from conftest import run_dry
from roboflow.lang import Frame, Machine, OpSite, ProgramError, WorldFault, parse
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

CALLS = """
main {
  go   -> Call(sub, ok, ko)
  ok   -> Success
  ko   -> Failure
}
sub {
  nav  -> Op(Navigate(location="table"), [yes, no])
  yes  -> Success
  no   -> Failure
}
"""


def test_op_rule_follows_the_successor_of_the_outcome() -> None:
    text = "main { a -> Op(Navigate(location=\"t\"), [s, f]) s -> Success f -> Failure }"
    result, trace = run_dry(text, {"main.a": ["failed"]})
    assert trace[0] == {"step": 1, "graph": "main", "node": "a", "rule": "op",
                        "outcome": "failed", "depth": 1}
    assert trace[1]["node"] == "f" and result.result == "failure"


def test_call_rule_pushes_a_frame_and_enters_the_callee() -> None:
    machine = Machine(parse(CALLS), REGISTRY, DryWorld())
    machine.step()
    state = machine.state
    assert (state.graph, state.node) == ("sub", "nav")
    assert state.stack == (Frame("sub", "ok", "ko"), Frame("main", None, None))
    assert state.config is None  # the call rule leaves σ alone


def test_success_rule_returns_to_the_callers_success_node() -> None:
    result, trace = run_dry(CALLS)
    assert [(r["graph"], r["node"], r["rule"], r["depth"]) for r in trace] == [
        ("main", "go", "call", 1),
        ("sub", "nav", "op", 2),
        ("sub", "yes", "success", 2),
        ("main", "ok", "success", 1),
    ]
    assert "outcome" not in trace[0] and "outcome" not in trace[2]
    assert result.result == "success" and result.steps == 4


def test_failure_rule_returns_to_the_callers_failure_node() -> None:
    result, trace = run_dry(CALLS, {"sub.nav": ["failed"]})
    assert [(r["node"], r["rule"]) for r in trace[2:]] == [("no", "failure"), ("ko", "failure")]
    assert result.result == "failure" and result.steps == 4


def test_halting_marks_end_the_run() -> None:
    machine = Machine(parse(CALLS), REGISTRY, DryWorld())
    result = machine.run()
    assert machine.halted and machine.state.node is None and machine.state.stack == ()
    assert machine.state.result == "success"
    assert machine.step() is result and machine.steps == 4  # nothing happens after halting


def test_max_steps_stops_with_an_error_after_exactly_n_steps() -> None:
    text = "main { a -> Op(Navigate(location=\"t\"), [b, s]) b -> Op(LookAt(pose=\"p\"), [a]) " \
           "s -> Success }"
    result, trace = run_dry(text, max_steps=10)
    assert result.result == "error" and result.steps == 10 and len(trace) == 10
    assert "max_steps" in (result.error or "")


def test_a_run_that_halts_on_the_last_allowed_step_succeeds() -> None:
    result, _ = run_dry(CALLS, max_steps=4)
    assert result.result == "success" and result.steps == 4
    result, _ = run_dry(CALLS, max_steps=3)
    assert result.result == "error"


def test_max_steps_zero_takes_no_step() -> None:
    result, trace = run_dry(CALLS, max_steps=0)
    assert result.result == "error" and result.steps == 0 and trace == []


RECURSE = """
main { c -> Call(main, s, f) s -> Success f -> Failure }
"""


def test_max_depth_counts_the_initial_frame() -> None:
    result, trace = run_dry(RECURSE, max_depth=3)
    # two calls fit (depth 1 -> 2 -> 3); the third would make 4 frames
    assert [r["depth"] for r in trace] == [1, 2]
    assert result.result == "error" and result.steps == 2 and "max_depth" in (result.error or "")
    result, _ = run_dry(RECURSE, max_depth=1)
    assert result.steps == 0 and result.result == "error"


def test_invalid_programs_are_not_run() -> None:
    with pytest.raises(ProgramError) as info:
        Machine(parse("main { s -> Success }"), REGISTRY, DryWorld())
    assert [p.code for p in info.value.problems] == ["E005"]


class _Faulty:
    def __init__(self, answer: str | None) -> None:
        self.answer = answer

    def perform(self, site: OpSite, config: object) -> tuple[object, str]:
        if self.answer is None:
            raise WorldFault("the simulator crashed")
        return config, self.answer


@pytest.mark.parametrize(("answer", "fragment"), [(None, "crashed"), ("exploded", "exploded")])
def test_world_faults_stop_the_run_with_an_error(answer: str | None, fragment: str) -> None:
    machine = Machine(parse(CALLS), REGISTRY, _Faulty(answer))
    result = machine.run()
    assert result.result == "error" and result.steps == 1 and fragment in (result.error or "")
    assert "sub.nav" in (result.error or "")


class _Counting:
    """A world whose configuration counts operations, to check σ is threaded."""

    def perform(self, site: OpSite, config: int) -> tuple[int, str]:
        return config + 1, site.outcomes[0]


def test_configuration_is_threaded_through_op_steps_only() -> None:
    machine = Machine(parse(CALLS), REGISTRY, _Counting(), 0)
    machine.run()
    assert machine.config == 1


def test_observers_see_every_step_and_one_halt() -> None:
    seen: list[str] = []

    class Obs:
        def on_step(self, event: object) -> None:
            seen.append("step")

        def on_halt(self, result: object) -> None:
            seen.append("halt")

    Machine(parse(CALLS), REGISTRY, DryWorld(), observers=[Obs()]).run()
    assert seen == ["step"] * 4 + ["halt"]


def test_advance_in_chunks_equals_one_run() -> None:
    text = "main { a -> Op(Navigate(location=\"t\"), [b, s]) b -> Call(sub, a, s) s -> Success }" \
           " sub { x -> Op(Manipulate(action=\"m\"), [y, y, y, n]) y -> Success n -> Failure }"
    script = {"main.a": ["success"] * 5 + ["failed"], "sub.x": ["failed", "not_found"]}
    whole, trace = run_dry(text, script)
    machine = Machine(parse(text), REGISTRY, DryWorld(script))
    while machine.advance(3) is None:
        pass
    assert machine.result == whole and machine.steps == len(trace)
