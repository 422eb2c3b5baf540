"""Validation (spec section 5): for each code, a program that triggers it and a near
one that does not; all problems come in one pass with graph and node."""

from __future__ import annotations

import json

import pytest

from conftest import codes
from roboflow.lang import ProgramError, load_document, parse, validate
from roboflow.procedures import REGISTRY

OK = """
main {
  look -> Op(LookAt(pan=0.0, tilt=0.6), [find])
  find -> Op(Manipulate(action="block_into_box"), [look, done, fail, fail])
  done -> Success
  fail -> Failure
}
"""

CASES = {
    # code: (triggers, near miss)
    "E001": (
        "main { a -> Call(sub, s, s) s -> Success } sub { b -> Op(LookAt(pose=\"p\"), [t]) "
        "t -> Success } sub { c -> Op(LookAt(pose=\"p\"), [t]) t -> Success }",
        "main { a -> Call(sub, s, s) s -> Success } sub { b -> Op(LookAt(pose=\"p\"), [t]) "
        "t -> Success } sub2 { c -> Op(LookAt(pose=\"p\"), [t]) t -> Success }",
    ),
    "E002": (
        "main { a -> Op(LookAt(pose=\"p\"), [b]) b -> Success b -> Failure }",
        "main { a -> Op(LookAt(pose=\"p\"), [b]) b -> Success c -> Failure }",
    ),
    "E003": (
        "main { a -> Call(sub, s, s) s -> Success } sub { }",
        "main { a -> Call(sub, s, s) s -> Success } sub { b -> Op(LookAt(pose=\"p\"), [t]) "
        "t -> Success }",
    ),
    "E004": (
        "main { a -> Op(Navigate(location=\"t1\"), [f, f]) f -> Failure }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, f]) s -> Success f -> Failure }",
    ),
    "E005": (
        "main { s -> Success }",
        "main { a -> Op(LookAt(pose=\"p\"), [s]) s -> Success }",
    ),
    "E006": (
        "main { a -> Op(Navigate(location=\"t1\"), [s]) s -> Success }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, s]) s -> Success }",
    ),
    "E007": (
        "main { a -> Op(Navigate(location=\"t1\"), [s, nowhere]) s -> Success }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, a]) s -> Success }",
    ),
    "E008": (
        "main { a -> Call(missing, s, s) s -> Success }",
        "main { a -> Call(sub, s, s) s -> Success } sub { b -> Op(LookAt(pose=\"p\"), [t]) "
        "t -> Success }",
    ),
    "E009": (
        "main { a -> Op(LookAt(pose=\"p\"), [s]) s -> Success f -> Failure }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, f]) s -> Success f -> Failure }",
    ),
    "E010": (
        "main { a -> Op(Grasp(object=\"cup\"), [s]) s -> Success }",
        "main { a -> Op(LookAt(target=[1, 0, 0.7]), [s]) s -> Success }",
    ),
    "W101": (
        "main { a -> Op(LookAt(pose=\"p\"), [s]) s -> Success "
        "x -> Op(LookAt(pose=\"p\"), [y]) y -> Op(LookAt(pose=\"p\"), [x]) }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, x]) s -> Success "
        "x -> Op(LookAt(pose=\"p\"), [y]) y -> Op(Navigate(x=1, y=2), [x, s]) }",
    ),
    "W102": (
        "main { a -> Op(Navigate(location=\"t1\"), [s, x]) s -> Success "
        "x -> Op(LookAt(pose=\"p\"), [x]) }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, x]) s -> Success "
        "x -> Op(LookAt(pose=\"p\"), [s]) }",
    ),
    "W103": (
        "main { a -> Op(Navigate(location=\"t1\"), [f, f]) f -> Failure s -> Success "
        "x -> Op(LookAt(pose=\"p\"), [s]) y -> Op(LookAt(pose=\"p\"), [x]) "
        "z -> Op(LookAt(pose=\"p\"), [y]) }",
        "main { a -> Op(Navigate(location=\"t1\"), [s, f]) f -> Failure s -> Success }",
    ),
    "W104": (
        "main { a -> Call(sub, s, s) s -> Success } "
        "sub { b -> Call(main, t, t) t -> Success }",
        "main { a -> Call(sub, s, s) s -> Success } "
        "sub { b -> Op(LookAt(pose=\"p\"), [t]) t -> Success }",
    ),
}


def test_the_paper_example_is_clean() -> None:
    assert codes(OK) == []


@pytest.mark.parametrize("code", sorted(CASES))
def test_each_code_triggers_and_its_near_miss_does_not(code: str) -> None:
    bad, near = CASES[code]
    assert code in codes(bad)
    assert code not in codes(near)


def test_all_problems_in_one_pass_with_locations() -> None:
    text = """
    main {
      a -> Op(Navigate(location="t1"), [b])
      b -> Op(Manipulate(action="x", similarity=2), [c, c, c, c])
      c -> Call(nothing, d, e)
      d -> Success
      e -> Failure
      lonely -> Op(LookAt(pan=0.0, tilt=0.1), [d])
    }
    """
    problems = validate(parse(text), REGISTRY)
    found = {(p.code, p.graph, p.node) for p in problems}
    assert ("E006", "main", "a") in found
    assert ("E010", "main", "b") in found
    assert ("E008", "main", "c") in found
    assert ("E009", "main", "lonely") in found
    assert all(p.message for p in problems)


def test_self_recursion_is_w104_and_names_the_call() -> None:
    problems = validate(parse(
        "main { a -> Call(main, s, f) s -> Success f -> Failure }"), REGISTRY)
    [w] = [p for p in problems if p.code == "W104"]
    assert (w.graph, w.node) == ("main", "a")
    assert w.severity == "warning"
    assert "main -> main" in w.message


@pytest.mark.parametrize(
    ("params", "fragment"),
    [
        ("pan=0.0", "both pan and tilt"),
        ("pan=0.0, tilt=0.1, pose=\"p\"", "exactly one"),
        ("pan=9.0, tilt=0.0", "pan"),
        ("zoom=2", "unknown parameter 'zoom'"),
        ("target=[1, 2]", "target"),
    ],
)
def test_e010_messages_say_what_to_fix(params: str, fragment: str) -> None:
    problems = validate(parse(f"main {{ a -> Op(LookAt({params}), [s]) s -> Success }}"),
                        REGISTRY)
    messages = [p.message for p in problems if p.code == "E010"]
    assert messages and any(fragment in m for m in messages), messages


def test_e010_unknown_type_lists_the_known_ones() -> None:
    [p] = validate(parse("main { a -> Op(Grasp(), [s]) s -> Success }"), REGISTRY)
    assert p.code == "E010" and "LookAt, Manipulate, Navigate" in p.message


def test_manipulate_needs_an_action() -> None:
    problems = validate(parse("main { a -> Op(Manipulate(), [s, s, s, s]) s -> Success }"),
                        REGISTRY)
    assert [p.code for p in problems] == ["E010"]
    assert "missing parameter 'action'" in problems[0].message


def test_malformed_json_files_are_e000_with_locations() -> None:
    data = {"format_version": 1, "graphs": [
        {"id": "main", "nodes": [{"id": "a", "type": "Op", "next": []}]}]}
    with pytest.raises(ProgramError) as info:
        load_document(data)
    [p] = info.value.problems
    assert p.code == "E000" and (p.graph, p.node) == ("main", "a")
    assert "operation" in p.message


def test_json_ids_must_be_identifiers() -> None:
    data = {"graphs": [{"id": "main", "nodes": [{"id": "my node", "type": "Success"}]}]}
    with pytest.raises(ProgramError) as info:
        load_document(data)
    assert info.value.problems[0].code == "E000"


def test_json_program_validates_like_text() -> None:
    doc = load_document(json.loads("""{"graphs": [{"id": "main", "nodes": [
        {"id": "s", "type": "Success"}]}]}"""))
    assert [p.code for p in validate(doc.program, REGISTRY)] == ["E005"]
