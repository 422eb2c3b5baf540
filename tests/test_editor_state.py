"""Program state in the editor (issue 17), in Debian's Chromium against a real
`roboflow serve`: Set and Test boxes, a graph's variables, expressions checked as
they are typed, `$x`, a conditional breakpoint and the debugger's variables."""

from __future__ import annotations

import re

import httpx
from editor_browser import open_program, rename, select
from playwright.sync_api import Page, expect
from test_state import TIDY

from conftest import doc


def save_tidy(server: str, name: str) -> None:
    r = httpx.put(f"{server}/api/programs/{name}", json=doc(TIDY, name=name), timeout=30)
    assert r.status_code in (200, 201), r.text


def show_graph(page: Page, gid: str) -> None:
    page.get_by_test_id("graph-select").select_option(gid)
    expect(page.get_by_test_id("graph-select")).to_have_value(gid)


def test_set_and_test_boxes_and_a_graphs_variables(page: Page, server: str) -> None:
    save_tidy(server, "tidy_boxes")
    open_program(page, server, "tidy_boxes")
    show_graph(page, "tidy")
    expect(page.get_by_test_id("detail-count")).to_have_text("thrown ← thrown + 1")
    expect(page.get_by_test_id("detail-full")).to_have_text("thrown >= 10 ?")
    expect(page.get_by_test_id("out-full-true")).to_be_attached()
    expect(page.get_by_test_id("out-full-false")).to_be_attached()
    expect(page.get_by_test_id("box-go")).to_contain_text("location=$where")
    # the graph's variables, with their types
    page.get_by_text("Variables of tidy").click()
    expect(page.get_by_test_id("param-name-0")).to_have_value("where")
    expect(page.get_by_test_id("local-name-0")).to_have_value("thrown")
    expect(page.get_by_test_id("local-type-0-hi")).to_have_value("10")
    # an expression is checked as it is typed: a Test that is not bool
    select(page, "box-full")
    field = page.get_by_test_id("test-expr")
    field.fill("thrown + 1")
    expect(page.get_by_test_id("box-field-problems")).to_contain_text("E012")
    expect(page.get_by_test_id("box-full")).to_have_class(re.compile(r"\binvalid\b"))
    field.fill("thrown >= 3")
    expect(page.get_by_test_id("box-field-problems")).to_have_count(0)
    expect(page.get_by_test_id("rf-text")).to_contain_text("full  -> Test(thrown >= 3, done, look)")
    # a new variable, then a Set box from the palette that sets it
    page.get_by_test_id("local-add").click()
    expect(page.get_by_test_id("local-name-1")).to_have_value("n1")
    page.get_by_test_id("palette-Set").click()
    expect(page.get_by_test_id("set-var")).to_be_visible()
    page.get_by_test_id("set-var").select_option("n1")
    page.get_by_test_id("set-expr").fill("thrown - 1")
    expect(page.get_by_test_id("rf-text")).to_contain_text("var n1: int[0..10] = 0")
    expect(page.get_by_test_id("rf-text")).to_contain_text("-> Set(n1, thrown - 1, ?)")


def test_an_operation_parameter_takes_a_variable(page: Page, server: str) -> None:
    save_tidy(server, "tidy_bind")
    open_program(page, server, "tidy_bind")
    show_graph(page, "tidy")
    select(page, "box-go")
    expect(page.get_by_test_id("bound-location")).to_contain_text("$where")
    page.get_by_test_id("bind-location").select_option("")
    expect(page.get_by_test_id("param-location")).to_be_visible()
    page.get_by_test_id("param-location").fill("start")
    expect(page.get_by_test_id("rf-text")).to_contain_text('go    -> Op(Navigate(location="start")')
    # the parameter is no longer read: W105 says so
    expect(page.get_by_test_id("problem-W105")).to_contain_text("where")
    page.get_by_test_id("bind-location").select_option("where")
    expect(page.get_by_test_id("rf-text")).to_contain_text("Navigate(location=$where)")


def test_a_conditional_breakpoint_and_the_variables_as_they_change(page: Page,
                                                                   server: str) -> None:
    save_tidy(server, "tidy_debug")
    open_program(page, server, "tidy_debug")
    show_graph(page, "tidy")
    select(page, "box-full")
    page.get_by_test_id("bp-condition").fill("thrown >= 2")
    page.get_by_test_id("bp-condition-set").click()
    expect(page.get_by_test_id("bp-full")).to_have_class(re.compile(r"\bon\b"))
    page.get_by_test_id("run").click()
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("status")).to_contain_text("tidy.full")
    expect(page.get_by_test_id("value-tidy-thrown")).to_have_text("2")
    expect(page.get_by_test_id("value-tidy-where")).to_have_text('"table_1"')
    page.get_by_test_id("continue").click()  # the condition holds again at 3
    expect(page.get_by_test_id("value-tidy-thrown")).to_have_text("3")
    expect(page.get_by_test_id("var-tidy-thrown")).to_have_attribute("data-changed", "true")
    expect(page.get_by_test_id("var-tidy-where")).to_have_attribute("data-changed", "false")
    # force the Test's outcome from its menu: it ends the first call at 3
    page.get_by_test_id("box-full").click(button="right")
    page.get_by_test_id("force-true").click()
    page.get_by_test_id("step").click()
    expect(page.get_by_test_id("status")).to_contain_text("tidy.done")
    page.get_by_test_id("stop").click()


def add_box(page: Page, palette: str, name: str) -> None:
    """Add a box by clicking its palette item, and name it."""
    before = page.locator(".react-flow__node").count()
    page.get_by_test_id(palette).click()
    expect(page.locator(".react-flow__node")).to_have_count(before + 1)
    new = page.locator(".react-flow__node").last.get_attribute("data-id")
    assert new
    if new != name:
        rename(page, new, name)


def wires(page: Page, box: str, **to: str) -> None:
    """Wire each output of ``box`` in the inspector."""
    select(page, f"box-{box}")
    for outcome, target in to.items():
        page.get_by_test_id(f"wire-{outcome}").select_option(target)


def graphs_of(program: dict) -> dict:
    """A program's graphs as a comparable value: order of nodes and layout aside."""
    return {g["id"]: {"entry": g["entry"], "params": g.get("params", []),
                      "locals": g.get("locals", []),
                      "nodes": sorted(g["nodes"], key=lambda n: n["id"])}
            for g in program["graphs"]}


def test_build_the_parameterized_trash_cleanup_by_clicking_and_debug_it_on_the_robot(
        page: Page, server: str) -> None:
    """Paper Fig. 7(a) with program state, built from nothing in the editor: a graph
    tidy(table) with its parameter typed name by name, its Navigate taking $table,
    three Calls in main; saved, it is the shipped trash_cleanup. On the simulated
    PR2 a breakpoint whose condition names the table stops it at the second
    table's Navigate, with table = "table2" in the variables, and a step drives
    there."""
    page.goto(server)
    page.once("dialog", lambda d: d.accept("tidy_built"))
    page.get_by_test_id("new").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("tidy_built/main")
    # checked against the simulated PR2 in the trash scene: its tables are locations
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("scene").select_option("trash_cleanup")
    page.get_by_test_id("seed").fill("0")
    page.once("dialog", lambda d: d.accept("tidy"))
    page.get_by_test_id("new-graph").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("tidy_built/tidy")
    page.get_by_text("Variables of tidy").click()
    page.get_by_test_id("param-add").click()
    page.get_by_test_id("param-name-0").fill("table")
    page.get_by_test_id("param-type-0-kind").select_option("enum")
    symbols = page.get_by_test_id("param-type-0-symbols")
    symbols.fill("")
    symbols.press_sequentially("table1, table2, table3")  # a comma typed stays
    expect(symbols).to_have_value("table1, table2, table3")
    expect(page.get_by_test_id("rf-text")).to_contain_text(
        'tidy(table: enum("table1", "table2", "table3")) {')

    add_box(page, "palette-Navigate", "go")
    page.get_by_test_id("bind-location").select_option("table")
    add_box(page, "palette-pose-table", "look")
    add_box(page, "palette-action-pick_paper_cup", "pick")
    add_box(page, "palette-Navigate", "to_trash")
    page.get_by_test_id("param-location").fill("trash")
    add_box(page, "palette-pose-trash", "aim")
    add_box(page, "palette-action-throw_into_trash", "throw")
    add_box(page, "palette-Success", "thrown")
    add_box(page, "palette-Failure", "none")
    wires(page, "go", success="look", failed="none")
    wires(page, "look", success="pick")
    wires(page, "pick", success="to_trash", not_found="none", unreachable="none",
          failed="none")
    wires(page, "to_trash", success="aim", failed="none")
    wires(page, "aim", success="throw")
    wires(page, "throw", success="thrown", not_found="none", unreachable="none",
          failed="none")

    show_graph(page, "main")
    for k in (1, 2, 3):
        add_box(page, "palette-graph-tidy", f"t{k}")
        page.get_by_test_id("arg-table").fill(f'"table{k}"')
    add_box(page, "palette-Success", "done")
    wires(page, "t1", success="t2", failure="t2")
    wires(page, "t2", success="t3", failure="t3")
    wires(page, "t3", success="done", failure="done")
    expect(page.get_by_test_id("problems")).to_have_text("No problems.")
    expect(page.get_by_test_id("rf-text")).to_contain_text('t2   -> Call(tidy("table2"), t3, t3)')
    page.get_by_test_id("save").click()
    expect(page.get_by_test_id("message")).to_contain_text("Saved tidy_built")
    saved = httpx.get(f"{server}/api/programs/tidy_built", timeout=30).json()
    shipped = httpx.get(f"{server}/api/programs/trash_cleanup", timeout=30).json()
    assert saved["valid"] is True
    assert graphs_of(saved["program"]) == graphs_of(shipped["program"])

    # on the simulated PR2, to a breakpoint that stops at the second table only
    show_graph(page, "tidy")
    select(page, "box-go")
    page.get_by_test_id("bp-condition").fill('table == "table2"')
    page.get_by_test_id("bp-condition-set").click()
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("scene").select_option("trash_cleanup")
    page.get_by_test_id("seed").fill("0")
    page.get_by_test_id("run").click()
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("status")).to_contain_text("tidy.go", timeout=120_000)
    expect(page.get_by_test_id("value-tidy-table")).to_have_text('"table2"')
    expect(page.get_by_test_id("var-tidy-table")).to_have_attribute("data-changed", "true")
    page.get_by_test_id("step").click()  # the Navigate to table2, on the robot
    expect(page.get_by_test_id("status")).to_contain_text("tidy.look", timeout=60_000)
    page.get_by_test_id("stop").click()


def test_a_graph_renamed_takes_its_calls_along_and_a_called_one_is_not_deleted(
        page: Page, server: str) -> None:
    open_program(page, server, "trash_cleanup")
    page.get_by_test_id("world").select_option("sim")  # where its locations are
    page.get_by_test_id("scene").select_option("trash_cleanup")
    expect(page.get_by_test_id("problems")).to_have_text("No problems.")
    show_graph(page, "tidy")
    page.once("dialog", lambda d: d.accept("clean"))
    page.get_by_test_id("rename-graph").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("trash_cleanup/clean")
    expect(page.get_by_test_id("rf-text")).to_contain_text('t1   -> Call(clean("table1"), t2, t2)')
    expect(page.get_by_test_id("problems")).to_have_text("No problems.")
    page.get_by_test_id("delete-graph").click()
    expect(page.get_by_test_id("message")).to_contain_text(
        "Not deleted: clean is called from main.t1, main.t2, main.t3")
    expect(page.get_by_test_id("graph-select")).to_have_value("clean")
    # a name taken already is refused, and says why
    page.once("dialog", lambda d: d.accept("main"))
    page.get_by_test_id("new-graph").click()
    expect(page.get_by_test_id("message")).to_contain_text("a graph named main already")
    # a new graph, undone while it is shown: the editor shows main again
    page.once("dialog", lambda d: d.accept("extra"))
    page.get_by_test_id("new-graph").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("trash_cleanup/extra")
    page.get_by_test_id("undo").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("trash_cleanup/main")
    expect(page.get_by_test_id("graph-select").locator("option")).to_have_count(2)
    # an uncalled graph is deleted, and comes back with Undo
    page.once("dialog", lambda d: d.accept("extra"))
    page.get_by_test_id("new-graph").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("trash_cleanup/extra")
    page.get_by_test_id("delete-graph").click()
    expect(page.get_by_test_id("message")).to_contain_text("Deleted graph extra")
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("trash_cleanup/main")
    page.get_by_test_id("undo").click()
    expect(page.get_by_test_id("graph-select").locator("option")).to_have_count(3)
    page.get_by_test_id("undo").click()  # the new graph
    page.get_by_test_id("undo").click()  # the rename
    expect(page.get_by_test_id("rf-text")).to_contain_text('t1   -> Call(tidy("table1"), t2, t2)')
