"""The JSON file format, .rf <-> JSON conversion and linking programs by name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import PROGRAMS
from roboflow.lang import (
    FORMAT_VERSION,
    Document,
    ProgramError,
    check_file,
    dump_document,
    format_document,
    json_schema,
    load_document,
    parse,
    parse_document,
    read_document,
)
from roboflow.procedures import REGISTRY


def test_sample_program_reads_and_is_valid() -> None:
    checked = check_file(PROGRAMS / "blocks_into_box.json", REGISTRY)
    assert checked.valid and checked.problems == []
    assert checked.document.layout["main"]["look"] == (0.0, 0.0)


def test_json_round_trip_keeps_meaning_layout_and_metadata() -> None:
    doc = read_document(PROGRAMS / "blocks_into_box.json")
    again = load_document(json.loads(json.dumps(dump_document(doc))))
    assert again == doc


def test_rf_and_json_convert_both_ways_without_loss_of_meaning() -> None:
    doc = read_document(PROGRAMS / "blocks_into_box.json")
    text = format_document(doc, ".rf")
    back = parse_document(format_document(parse_document(text, ".rf", "x"), ".json"), ".json")
    assert back.program == doc.program


def test_layout_is_not_meaning() -> None:
    doc = read_document(PROGRAMS / "blocks_into_box.json")
    data = dump_document(doc)
    data["layout"]["main"]["look"] = {"x": 999, "y": -5}
    assert load_document(data).program == doc.program


def test_entry_may_be_any_node_and_becomes_first() -> None:
    data = {"graphs": [{"id": "main", "entry": "a", "nodes": [
        {"id": "s", "type": "Success"},
        {"id": "a", "type": "Op", "operation": {"type": "LookAt", "params": {"pose": "p"}},
         "next": ["s"]},
    ]}]}
    program = load_document(data).program
    assert program.graphs[0].entry == "a"
    data["graphs"][0]["entry"] = "zzz"
    with pytest.raises(ProgramError, match="entry 'zzz' names no node"):
        load_document(data)


def test_newer_format_version_is_a_clear_error() -> None:
    with pytest.raises(ProgramError) as info:
        load_document({"format_version": FORMAT_VERSION + 1, "graphs": []})
    [p] = info.value.problems
    assert p.code == "E000" and "upgrade RoboFlow" in p.message


def test_schema_is_generated_from_the_model() -> None:
    schema = json_schema()
    assert schema["title"] == "RoboFlow program"
    assert set(schema["required"]) == {"graphs"}
    assert "OpNodeFile" in schema["$defs"]


def test_invalid_json_text_is_e000_with_position() -> None:
    with pytest.raises(ProgramError) as info:
        parse_document('{"graphs": [\n  {"id": }]}', ".json")
    [p] = info.value.problems
    assert p.code == "E000" and p.line == 2 and "not valid JSON" in p.message


def _write(tmp: Path, name: str, text: str) -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def test_a_call_links_the_main_graph_of_another_program(tmp_path: Path) -> None:
    _write(tmp_path, "stack_cups.rf",
           "main { a -> Call(helper, s, f) s -> Success f -> Failure }"
           " helper { m -> Op(Manipulate(action=\"stack\"), [m, s, f, f])"
           " s -> Success f -> Failure }")
    top = _write(tmp_path, "top.rf",
                 "main { c -> Call(stack_cups, s, f) s -> Success f -> Failure }")
    checked = check_file(top, REGISTRY)
    assert checked.valid, checked.problems
    assert checked.program.graph_ids() == ["main", "stack_cups", "helper"]
    assert checked.program.graph("stack_cups").node("a").graph == "helper"  # type: ignore[union-attr]


def test_linked_graph_ids_that_clash_are_e001(tmp_path: Path) -> None:
    _write(tmp_path, "other.rf",
           "main { a -> Call(helper, s, f) s -> Success f -> Failure }"
           " helper { m -> Op(LookAt(pose=\"p\"), [s]) s -> Success }")
    top = _write(tmp_path, "top.rf",
                 "main { c -> Call(other, s, f) d -> Call(helper, s, f) s -> Success "
                 "f -> Failure } helper { m -> Op(LookAt(pose=\"p\"), [s]) s -> Success }")
    problems = check_file(top, REGISTRY).problems
    assert any(p.code == "E001" and p.graph == "helper" and "other" in p.message
               for p in problems)


def test_a_broken_callee_file_is_reported_at_the_call(tmp_path: Path) -> None:
    _write(tmp_path, "broken.rf", "main { a -> ")
    top = _write(tmp_path, "top.rf", "main { c -> Call(broken, s, s) s -> Success }")
    problems = check_file(top, REGISTRY).problems
    assert [(p.code, p.graph, p.node) for p in problems][:1] == [("E000", "main", "c")]
    assert "program 'broken'" in problems[0].message


def test_document_name_comes_from_the_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "fancy.rf", "main { a -> Op(LookAt(pose=\"p\"), [s]) s -> Success }")
    assert read_document(path) == Document(parse(path.read_text()), name="fancy")


def test_deeply_nested_json_is_e000_not_a_crash() -> None:
    with pytest.raises(ProgramError, match="nested more than 64 levels deep"):
        parse_document("[" * 100_000 + "]" * 100_000, ".json")
    with pytest.raises(ProgramError, match="nested more than 64 levels deep"):
        parse("main { a -> Op(LookAt(pan=" + "[" * 100_000 + "]" * 100_000 + "), [a]) }")


def test_unconnected_outputs_are_e007_and_have_no_rf_text() -> None:
    data = {"graphs": [{"id": "main", "nodes": [
        {"id": "a", "type": "Op", "operation": {"type": "Navigate", "params": {"x": 1, "y": 2}},
         "next": ["s", None]},
        {"id": "c", "type": "Call", "graph": "main", "success": None, "failure": "s"},
        {"id": "s", "type": "Success"}]}]}
    doc = load_document(data)
    from roboflow.lang import print_program, validate

    problems = validate(doc.program, REGISTRY)
    unconnected = [p for p in problems if p.code == "E007"]
    assert {p.node for p in unconnected} == {"a", "c"}
    assert "output 'failed' of node 'a' is not connected" in unconnected[0].message
    with pytest.raises(ProgramError):
        print_program(doc.program)
    assert "[s, ?]" in print_program(doc.program, draft=True)
    assert load_document(dump_document(doc)) == doc
