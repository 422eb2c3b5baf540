"""The .rf text syntax: parsing, syntax errors with positions, printing."""

from __future__ import annotations

import pytest

from roboflow.lang import (
    Call,
    Failure,
    Graph,
    Op,
    Operation,
    Program,
    ProgramError,
    Success,
    parse,
    print_program,
)

FIG_8A = """
main {
  look   -> Op(LookAt(pan=0.0, tilt=0.6), [find])
  find   -> Op(Manipulate(action="block_into_box"), [look, done, fail, fail])
  done   -> Success
  fail   -> Failure
}
"""


def test_parses_the_paper_example_into_the_abstract_syntax() -> None:
    program = parse(FIG_8A)
    assert program == Program((
        Graph("main", (
            ("look", Op(Operation("LookAt", {"pan": 0.0, "tilt": 0.6}), ("find",))),
            ("find", Op(Operation("Manipulate", {"action": "block_into_box"}),
                        ("look", "done", "fail", "fail"))),
            ("done", Success()),
            ("fail", Failure()),
        )),
    ))
    assert program.main is not None and program.main.entry == "look"


def test_comments_semicolons_calls_and_json_values() -> None:
    program = parse("""
    # a comment
    main { a -> Call(sub, ok, ko); ok -> Success; ko -> Failure }  # trailing
    sub {
      n -> Op(Navigate(x=1, y=-2.5e0, yaw=null), [s, f])
      s -> Success f -> Failure
      w -> Op(Manipulate(action="a", extra={"k": [1, true, "x"]}), [])
    }
    """)
    assert program.graph("main").node("a") == Call("sub", "ok", "ko")
    params = program.graph("sub").node("w").operation.params  # type: ignore[union-attr]
    assert params["extra"] == {"k": (1, True, "x")}
    assert program.graph("sub").node("n").operation.params["yaw"] is None  # type: ignore[union-attr]


def test_empty_graph_and_duplicates_are_representable() -> None:
    program = parse("main { } main { a -> Success a -> Failure }")
    assert [g.id for g in program.graphs] == ["main", "main"]
    assert program.graphs[0].entry is None
    assert [nid for nid, _ in program.graphs[1].nodes] == ["a", "a"]


@pytest.mark.parametrize(
    ("text", "line", "column", "fragment"),
    [
        ("", 1, 1, "empty"),
        ("main {\n  a -> Op(LookAt(pan=0.0, tilt=0.5), [b]\n}", 3, 1, "expected ')'"),
        ("main {\n  a => Success\n}", 2, 5, "expected '->'"),
        ("main {\n  a -> Succes\n}", 2, 8, "expected Op, Call, Set, Test, Success or Failure"),
        ("main {\n  a -> Op(LookAt(pan=0.0,\n     tilt=0.5x), [b])\n}", 3, 14, "expected ')'"),
        ("main {\n  a -> Op(LookAt(pan=[1,), [b])\n}", 2, 25, "not valid JSON"),
        ("main {\n  a -> Op(LookAt(pan=NaN), [b])\n}", 2, 22, "NaN"),
        ("main {\n  a -> Op(LookAt(pan=1, pan=2), [b])\n}", 2, 25, "given twice"),
        ("main {\n  a -> Success\n", 3, 1, "not closed"),
        ("main {\n  a -> Call(x, y)\n}", 2, 17, "expected ','"),
        ("1main { }", 1, 1, "expected a graph name"),
    ],
)
def test_syntax_errors_carry_line_and_column(
    text: str, line: int, column: int, fragment: str
) -> None:
    with pytest.raises(ProgramError) as info:
        parse(text)
    [problem] = info.value.problems
    assert problem.code == "E000"
    assert (problem.line, problem.column) == (line, column), problem.message
    assert fragment in problem.message
    assert problem.message.startswith(f"line {line}, column {column}: ")


def test_printer_round_trip_and_alignment() -> None:
    program = parse(FIG_8A)
    text = print_program(program)
    assert parse(text) == program
    assert text.splitlines()[1] == "  look -> Op(LookAt(pan=0.0, tilt=0.6), [find])"
    assert print_program(parse(text)) == text


def test_printer_keeps_numbers_exactly() -> None:
    program = parse("main { a -> Op(LookAt(pan=0.1, tilt=1e-7), [b]) b -> Success }")
    again = parse(print_program(program))
    params = again.graph("main").node("a").operation.params  # type: ignore[union-attr]
    assert params["pan"] == 0.1 and params["tilt"] == 1e-7
