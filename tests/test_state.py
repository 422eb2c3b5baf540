"""Language version 2 (spec section 7): program state.

Each rule of 7.2 on a program built for it, the range error, every new problem
code with a program that has it and a near miss that does not, the text
syntax's corner cases, the JSON format, and the version 1 programs' traces
held to what the version 1 interpreter wrote (``tests/data/v1_traces.json``,
``scripts/v1_traces.py``)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from reference import run as reference_run

from roboflow.lang import (
    FORMAT_VERSION,
    Binary,
    Document,
    IntType,
    JsonLinesTrace,
    Lit,
    Machine,
    Program,
    ProgramError,
    Set,
    TraceRecorder,
    Var,
    dump_document,
    format_expr,
    load_document,
    parse,
    parse_expr,
    print_program,
    validate,
)
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

ROOT = Path(__file__).resolve().parent.parent

TIDY = """
main {
  a    -> Call(tidy("table_1"), b, fail)
  b    -> Call(tidy("table_2"), ok, fail)
  ok   -> Success
  fail -> Failure
}
tidy(where: enum("table_1", "table_2")) {
  var thrown: int[0..10] = 0
  go    -> Op(Navigate(location=$where), [look, out])
  look  -> Op(LookAt(pose="table"), [pick])
  pick  -> Op(Manipulate(action="pick_paper_cup"), [throw, done, done, out])
  throw -> Op(Manipulate(action="throw_into_trash"), [count, out, out, out])
  count -> Set(thrown, thrown + 1, full)
  full  -> Test(thrown >= 10, done, look)
  done  -> Success
  out   -> Failure
}
"""


def records(text: str, script: dict[str, list[str]] | None = None, **limits: int
            ) -> list[dict[str, object]]:
    program = parse(text)
    trace = TraceRecorder()
    Machine(program, REGISTRY, DryWorld(script), observers=[trace], **limits).run()
    return trace.records()


def codes(text: str) -> list[str]:
    return [p.code for p in validate(parse(text), REGISTRY)]


# -- the rules of 7.2 ----------------------------------------------------------------


def test_the_spec_example_counts_per_call_and_substitutes_its_parameter() -> None:
    script = {"tidy.pick": ["success", "not_found"]}  # one cup at the first table
    out = records(TIDY, script)
    sets = [r for r in out if r.get("rule") == "set"]
    # the first call throws one cup; the second starts again from 0 (a fresh frame)
    assert [s["value"] for s in sets] == [1, *range(1, 11)]
    goes = [r for r in out if r.get("node") == "go"]
    assert [g["params"] for g in goes] == [{"location": "table_1"}, {"location": "table_2"}]
    tests = [r["outcome"] for r in out if r.get("rule") == "test"]
    assert tests == ["false"] + ["false"] * 9 + ["true"]
    assert out[-1] == {"result": "success", "steps": len(out) - 1}
    assert out == reference_run(parse(TIDY), REGISTRY, DryWorld(script))


def test_set_changes_only_the_running_frame_and_a_return_restores_the_callers() -> None:
    text = """
    main {
      var x: int[0..5] = 1
      c  -> Call(g(x + 1), t, t)
      t  -> Test(x == 1, ok, no)
      ok -> Success
      no -> Failure
    }
    g(x: int[0..5]) {
      s    -> Set(x, x + 3, look)
      look -> Op(LookAt(pan=0.0, tilt=0.3), [done])
      done -> Success
    }
    """
    out = records(text)
    assert [r["rule"] for r in out[:-1]] == ["call", "set", "op", "success", "test", "success"]
    assert out[1] == {"step": 2, "graph": "g", "node": "s", "rule": "set", "var": "x",
                      "value": 5, "depth": 2}
    assert out[4]["outcome"] == "true" and out[-1]["result"] == "success"


def test_the_machine_shows_each_frames_variables() -> None:
    program = parse(TIDY)
    machine = Machine(program, REGISTRY, DryWorld())
    for _ in range(6):  # into tidy, then look, pick, throw and the Set
        machine.step()
    frames = machine.state.stack
    assert frames[0].graph == "tidy"
    assert frames[0].variables == (("where", "table_1"), ("thrown", 1))
    assert frames[1].graph == "main" and frames[1].variables == ()


def test_a_value_out_of_its_range_stops_the_run_before_the_step() -> None:
    text = """
    main {
      var n: int[0..2] = 2
      up   -> Set(n, n + 1, look)
      look -> Op(LookAt(pan=0.0, tilt=0.3), [done])
      done -> Success
    }
    """
    out = records(text)
    assert out == [{"result": "error", "steps": 0, "error": out[0]["error"]}]
    message = str(out[0]["error"])
    assert "main.up" in message and "3" in message and "'n'" in message
    assert "int[0..2]" in message


def test_a_calls_arguments_are_checked_before_the_depth_limit() -> None:
    text = """
    main {
      c  -> Call(g(7), ok, ok)
      ok -> Success
    }
    g(k: int[0..5]) {
      t    -> Test(k > 0, look, done)
      look -> Op(LookAt(pan=0.0, tilt=0.3), [done])
      done -> Success
    }
    """
    out = records(text, max_depth=1)
    assert len(out) == 1 and out[0]["steps"] == 0
    assert "parameter 'k'" in str(out[0]["error"]) and "int[0..5]" in str(out[0]["error"])
    ok = records(text.replace("g(7)", "g(5)"), max_depth=1)
    assert "max_depth" in str(ok[0]["error"])


def test_an_intermediate_value_is_unbounded_and_only_a_stored_one_is_checked() -> None:
    text = """
    main {
      var n: int[0..3] = 3
      t    -> Test(n + 1000000000000 - 1000000000000 == 3, set, no)
      set  -> Set(n, n + 10 - 10, look)
      look -> Op(LookAt(pan=0.0, tilt=0.3), [done])
      done -> Success
      no   -> Failure
    }
    """
    assert records(text)[-1] == {"result": "success", "steps": 4}


# -- the problems of 7.4, each with a near miss ---------------------------------------

ONE = """
main {{
  {decl}
  a    -> {node}
  look -> Op(LookAt(pan=0.0, tilt=0.3), [done])
  done -> Success
}}
"""


@pytest.mark.parametrize(("decl", "node", "code"), [
    ("var n: int[0..3] = 0", "Set(m, 1, look)", "E011"),  # sets an undeclared variable
    ("var n: int[0..3] = 0", "Set(n, m, look)", "E011"),  # reads one
    ("var n: int[0..3] = 0\n var n: bool = true", "Set(n, 1, look)", "E011"),
    ("var n: int[0..3] = 0", "Set(n, true, look)", "E012"),
    ("var n: int[0..3] = 0", "Test(n + 1, look, done)", "E012"),
    ("var n: int[0..3] = 0", "Test(n == true, look, done)", "E012"),
    ("var n: int[0..3] = 0", "Test(not n, look, done)", "E012"),
    ("var e: enum(\"a\", \"b\") = \"a\"", "Test(e == \"c\", look, done)", "E012"),
    ("var e: enum(\"a\", \"b\") = \"a\"", "Test(\"a\" == \"a\", look, done)", "E012"),
    ("var e: enum(\"a\", \"b\") = \"c\"", "Test(e == \"a\", look, done)", "E012"),
    ("var n: int[0..3] = 4", "Test(n > 1, look, done)", "E012"),
    ("var n: int[3..0] = 0", "Test(n > 1, look, done)", "E012"),
    ("var n: int[0..1000000001] = 0", "Test(n > 1, look, done)", "E012"),
    ("var e: enum(\"a\", \"a\") = \"a\"", "Test(e == \"a\", look, done)", "E012"),
    ("var p: int[-3..3] = 0\n var e: enum(\"a\") = \"a\"", "Test(p == e, look, done)", "E012"),
    ("var p: int[0..5] = 0", "Op(LookAt(pan=$p, tilt=0.3), [look])", "E014"),
    ("var b: bool = true", "Op(LookAt(pan=$b, tilt=0.3), [look])", "E014"),
    ("var s: enum(\"table\", \"no way\") = \"table\"", "Op(LookAt(pose=$s), [look])", "E014"),
    ("var n: int[0..3] = 0", "Op(LookAt(pan=0.0, tilt=0.3), [look])", "W105"),
])
def test_each_problem_of_state_is_reported(decl: str, node: str, code: str) -> None:
    found = codes(ONE.format(decl=decl, node=node))
    assert code in found, found


@pytest.mark.parametrize(("decl", "node"), [
    ("var n: int[0..3] = 0", "Set(n, 1, look)"),  # sets, never reads: only W105
    ("var n: int[0..3] = 0", "Test(n + 1 > 3, look, done)"),
    ("var e: enum(\"a\", \"b\") = \"b\"", "Test(\"a\" == e, look, done)"),
    ("var n: int[-3..3] = -3", "Test(n >= -3, look, done)"),
    ("var p: int[-3..3] = 0", "Op(LookAt(pan=$p, tilt=0.3), [look])"),
    ("var s: enum(\"table\", \"trash\") = \"table\"", "Op(LookAt(pose=$s), [look])"),
    ("var n: int[-1000000000..1000000000] = 0", "Test(n == 0, look, done)"),
])
def test_near_misses_have_no_error(decl: str, node: str) -> None:
    found = [c for c in codes(ONE.format(decl=decl, node=node)) if c.startswith("E")]
    assert found == []


def test_call_arguments_and_a_main_graph_with_parameters() -> None:
    callee = """
    g(k: int[0..3], e: enum("a", "b")) {
      t    -> Test(k > 1 and e == "a", look, done)
      look -> Op(LookAt(pan=0.0, tilt=0.3), [done])
      done -> Success
    }"""
    fine = "main {\n c -> Call(g(1, \"b\"), ok, ok)\n ok -> Success\n}" + callee
    assert [c for c in codes(fine) if c.startswith("E")] == []
    for call in ('g(1)', 'g(1, "b", 2)', 'g(true, "b")', 'g(1, "c")', 'g'):
        text = fine.replace('g(1, "b")', call)
        assert "E013" in codes(text), call
    assert "E013" in codes("main(x: bool) {\n t -> Test(x, ok, ok)\n ok -> Success\n}")


def test_set_and_test_are_nodes_for_the_graph_rules_but_not_for_e005() -> None:
    text = """
    main {
      var n: int[0..3] = 0
      s    -> Set(n, 1, t)
      t    -> Test(n == 1, done, nowhere)
      lost -> Set(n, 2, done)
      done -> Success
    }"""
    found = codes(text)
    assert {"E005", "E007", "E009"} <= set(found)


def test_an_outcomes_file_that_names_a_set_or_a_test_is_an_invalid_input(tmp_path: Path
                                                                        ) -> None:
    program = tmp_path / "p.rf"
    program.write_text("main {\n var n: int[0..3] = 0\n t -> Test(n == 0, l, l)\n"
                       " l -> Op(LookAt(pan=0.0, tilt=0.3), [d])\n d -> Success\n}\n")
    for key in ("main.t", "main.d"):
        outcomes = tmp_path / "o.json"
        outcomes.write_text(json.dumps({key: ["true"]}))
        run = subprocess.run([sys.executable, "-m", "roboflow", "run", str(program), "--world",
                              "dry", "--outcomes", str(outcomes)], capture_output=True,
                             text=True, check=False)
        assert run.returncode == 2, run.stderr
        assert key in run.stderr


# -- the text syntax ---------------------------------------------------------------------


def test_the_spec_example_prints_back_to_itself() -> None:
    program = parse(TIDY)
    assert parse(print_program(program)) == program
    assert program.version == 2


@pytest.mark.parametrize(("text", "tree"), [
    ("-1", "Unary(op='-', operand=Lit(value=1))"),
    ("--1", "Unary(op='-', operand=Unary(op='-', operand=Lit(value=1)))"),
    ("x-1", "Binary(op='-', left=Var(name='x'), right=Lit(value=1))"),
    ("a or b and c", "Binary(op='or', left=Var(name='a'), right=Binary(op='and', "
                     "left=Var(name='b'), right=Var(name='c')))"),
    ("not a == b", "Unary(op='not', operand=Binary(op='==', left=Var(name='a'), "
                   "right=Var(name='b')))"),
])
def test_expressions_parse_as_the_grammar_says(text: str, tree: str) -> None:
    assert repr(parse_expr(text)) == tree
    assert parse_expr(format_expr(parse_expr(text))) == parse_expr(text)


@pytest.mark.parametrize(("text", "fragment"), [
    ("main { var true: bool = true\n a -> Success }", "cannot name a variable"),
    ("main {\n a -> Test(x < y < z, a, a)\n}", "do not chain"),
    ("main { var n: int[- 1..3] = 0 \n a -> Success }", "lowest value"),
    ("main {\n a -> Op(LookAt(pan=$ x), [a])\n}", "directly after '$'"),
    ("main {\n a -> Op(LookAt(target=[$x, 0, 0]), [a])\n}", "not valid JSON"),
    ("main {\n a -> Set(n, , a)\n}", "expected an expression"),
])
def test_syntax_errors_in_state_have_a_position(text: str, fragment: str) -> None:
    with pytest.raises(ProgramError) as info:
        parse(text)
    [problem] = info.value.problems
    assert problem.code == "E000" and problem.line is not None and problem.column is not None
    assert fragment in problem.message


def test_keywords_are_keywords_only_where_the_grammar_expects_them() -> None:
    program = parse('main {\n var -> Op(LookAt(pose="$x"), [Set])\n Set -> Success\n}')
    graph = program.graphs[0]
    assert [nid for nid, _ in graph.nodes] == ["var", "Set"]
    assert graph.node("var").operation.params["pose"] == "$x"  # type: ignore[union-attr]


def test_negative_literals_and_ranges_in_declarations() -> None:
    program = parse("main {\n var n: int[-5..-1] = -3\n t -> Test(n == -3, l, l)\n"
                    " l -> Op(LookAt(pan=0.0, tilt=0.3), [ok])\n ok -> Success\n}")
    [local] = program.graphs[0].locals
    assert local.type == IntType(-5, -1) and local.init == -3
    assert records(print_program(program))[-1] == {"result": "success", "steps": 3}


# -- the file format ----------------------------------------------------------------------


def test_v2_programs_round_trip_through_json_and_v1_stays_format_1() -> None:
    doc = Document(parse(TIDY), name="tidy")
    data = dump_document(doc)
    assert data["format_version"] == 2 == FORMAT_VERSION
    tidy = data["graphs"][1]
    assert tidy["params"] == [{"name": "where", "type": {"kind": "enum",
                                                         "symbols": ["table_1", "table_2"]}}]
    assert tidy["locals"] == [{"name": "thrown", "type": {"kind": "int", "lo": 0, "hi": 10},
                               "init": 0}]
    go = tidy["nodes"][0]
    assert go["operation"] == {"type": "Navigate", "params": {}, "bind": {"location": "where"}}
    assert load_document(json.loads(json.dumps(data))).program == doc.program
    v1 = json.loads((ROOT / "programs" / "blocks_into_box.json").read_text())
    assert dump_document(load_document(v1))["format_version"] == 1


def test_expression_errors_in_a_json_file_name_the_node() -> None:
    data = dump_document(Document(parse(TIDY)))
    data["graphs"][1]["nodes"][4]["expr"] = "thrown +"
    with pytest.raises(ProgramError) as info:
        load_document(data)
    [problem] = info.value.problems
    assert problem.code == "E000" and (problem.graph, problem.node) == ("tidy", "count")
    assert "column 9" in problem.message


# -- version 1 traces unchanged ----------------------------------------------------------


def test_the_shipped_programs_traces_are_those_of_the_version_1_interpreter() -> None:
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import v1_traces
    finally:
        sys.path.pop(0)
    expected = json.loads((ROOT / "tests" / "data" / "v1_traces.json").read_text())
    v1 = {p.stem for p in (ROOT / "programs").glob("*.json") if v1_traces.is_v1(p)}
    # every program the version 1 interpreter ran is still of version 1; one added
    # since (clear_tray, whose Manipulate has criteria that interpreter's registry
    # does not know) has no trace of it to keep
    fingerprinted = {key.split("/")[0] for key in expected}
    assert len(fingerprinted) == 11 and len(expected) == 33 and fingerprinted <= v1
    for key, want in expected.items():
        name, script = key.split("/")
        path = ROOT / "programs" / f"{name}.json"
        program = v1_traces.check_file(path, REGISTRY).program
        digest, steps = v1_traces.trace(path, v1_traces.scripts(program)[script])
        assert (digest, steps) == (want["sha256"], want["steps"]), key


def test_the_json_lines_trace_of_a_set_and_a_test() -> None:
    out = io.StringIO()
    Machine(parse(TIDY), REGISTRY, DryWorld({"tidy.pick": ["not_found"] * 2}),
            observers=[JsonLinesTrace(out)]).run()
    lines = [json.loads(line) for line in out.getvalue().splitlines()]
    assert lines[1] == {"step": 2, "graph": "tidy", "node": "go", "rule": "op",
                        "outcome": "success", "params": {"location": "table_1"}, "depth": 2}
    assert lines[-1] == {"result": "success", "steps": len(lines) - 1}


def test_a_set_node_is_a_value() -> None:
    node = Set("n", Binary("+", Var("n"), Lit(1)), "t")
    assert node.targets() == ("t",) and Program().version == 1


def test_fmt_converts_a_v2_program_both_ways_and_the_schema_describes_it(tmp_path: Path
                                                                         ) -> None:
    rf = tmp_path / "tidy.rf"
    rf.write_text(TIDY)
    js, back = tmp_path / "tidy.json", tmp_path / "back.rf"
    for a, b in ((rf, js), (js, back)):
        run = subprocess.run([sys.executable, "-m", "roboflow", "fmt", str(a), str(b)],
                             capture_output=True, text=True, check=False)
        assert run.returncode == 0, run.stderr
    assert json.loads(js.read_text())["format_version"] == 2
    assert parse(back.read_text()) == parse(TIDY)
    schema = json.loads(subprocess.run([sys.executable, "-m", "roboflow", "schema"],
                                       capture_output=True, text=True, check=True).stdout)
    defs = schema["$defs"]
    assert {"SetNodeFile", "TestNodeFile", "ParamFile", "LocalFile", "IntTypeFile"} <= set(defs)
    assert set(defs["GraphFile"]["properties"]) >= {"params", "locals", "nodes"}
    assert "bind" in defs["OperationFile"]["properties"]


def test_a_json_file_cannot_name_a_variable_by_a_word_of_expressions() -> None:
    data = dump_document(Document(parse(TIDY)))
    data["graphs"][1]["locals"][0]["name"] = "not"
    with pytest.raises(ProgramError) as info:
        load_document(data)
    assert any(p.code == "E000" and "'not' cannot name a variable" in p.message
               and p.graph == "tidy" for p in info.value.problems)
