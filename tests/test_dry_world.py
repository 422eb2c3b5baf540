"""The dry world of spec section 6 and its outcomes scripts."""

from __future__ import annotations

import pytest

from conftest import run_dry
from roboflow.lang import parse
from roboflow.procedures import REGISTRY
from roboflow.worlds.dry import OutcomeScriptError, check_outcome_script

LOOP = """
main {
  look -> Op(LookAt(pan=0.0, tilt=0.6), [find])
  find -> Op(Manipulate(action="block_into_box"), [look, done, fail, fail])
  done -> Success
  fail -> Failure
}
"""


def test_each_run_of_a_node_takes_the_next_name_then_success() -> None:
    result, trace = run_dry(LOOP, {"main.find": ["success", "success", "not_found"]})
    finds = [r["outcome"] for r in trace if r["node"] == "find"]
    assert finds == ["success", "success", "not_found"]
    assert result.result == "success" and result.steps == 7


def test_unlisted_nodes_and_used_up_lists_take_the_first_outcome() -> None:
    text = "main { a -> Op(Navigate(location=\"t\"), [b, f]) " \
           "b -> Op(Navigate(location=\"t\"), [a, s]) s -> Success f -> Failure }"
    result, trace = run_dry(text, {"main.b": ["success", "failed"]}, max_steps=50)
    assert [r["outcome"] for r in trace if r["rule"] == "op"] == ["success"] * 3 + ["failed"]
    assert result.result == "success"


def test_empty_list_means_success() -> None:
    result, _ = run_dry(LOOP, {"main.find": []}, max_steps=20)
    assert result.result == "error"  # the loop never ends when every find succeeds


@pytest.mark.parametrize(
    ("script", "fragment"),
    [
        ([], "JSON object"),
        ({"main.nope": ["success"]}, "names no Op node"),
        ({"main.done": ["success"]}, "names no Op node"),
        ({"main.find": "success"}, "list of outcome names"),
        ({"main.find": ["exploded"]}, "has no outcome 'exploded'"),
    ],
)
def test_bad_scripts_are_refused_with_the_reason(script: object, fragment: str) -> None:
    with pytest.raises(OutcomeScriptError) as info:
        check_outcome_script(script, parse(LOOP), REGISTRY)
    assert fragment in str(info.value)
