"""Program state in the editor (issue 17), in Debian's Chromium against a real
`roboflow serve`: Set and Test boxes, a graph's variables, expressions checked as
they are typed, `$x`, a conditional breakpoint and the debugger's variables."""

from __future__ import annotations

import re

import httpx
from editor_browser import open_program, select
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


def test_the_parameterized_trash_cleanup_on_the_simulated_pr2(page: Page, server: str) -> None:
    """The shipped trash_cleanup (one graph, tidy, called per table) runs on the
    simulated PR2 to a breakpoint whose condition names the table: the run stops
    at the second table's Navigate, with table = "table2" in the variables."""
    open_program(page, server, "trash_cleanup")
    show_graph(page, "tidy")
    expect(page.get_by_test_id("box-go")).to_contain_text("location=$table")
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
