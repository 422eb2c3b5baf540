"""The defects a new user hit in the editor's first hour (issue 16), one browser
test each, against a real `roboflow serve` in Debian's Chromium. Each was run
first against the editor as it was (ROBOFLOW_EDITOR_DIST pointing at a build of
632607b) and failed there for the reason its docstring names."""

from __future__ import annotations

import re

import httpx
from editor_browser import open_program, select
from playwright.sync_api import Page, expect


def rect(page: Page, css: str) -> dict[str, float]:
    """The on-screen box of the first element matching css."""
    out = page.evaluate("(css) => { const r = document.querySelector(css).getBoundingClientRect();"
                        " return {x: r.x, y: r.y, width: r.width, height: r.height}; }", css)
    assert isinstance(out, dict)
    return out


def test_a_misspelt_action_is_a_problem_in_the_list_before_run(page: Page, server: str) -> None:
    """Defect 2: with action="block_into_bx" the panel said "No problems"; the
    server's E010, which lists the valid actions, now reaches the list."""
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    page.get_by_test_id("param-action").fill("block_into_bx")
    problem = page.get_by_test_id("problem-E010")
    expect(problem).to_contain_text("block_into_bx")
    expect(problem).to_contain_text("block_into_box")  # what the library has
    # a dry run needs no library: a warning there, an error for the simulated PR2
    badge = page.get_by_test_id("box-find").get_by_test_id("box-problems")
    expect(badge).to_contain_text("1 warning")
    page.get_by_test_id("world").select_option("sim")
    expect(badge).to_contain_text("1 error")
    page.get_by_test_id("param-action").fill("block_into_box")
    expect(page.get_by_test_id("problems")).to_have_text("No problems.")


def test_a_rename_that_cannot_be_taken_says_why_and_the_inspector_stays(page: Page,
                                                                         server: str) -> None:
    """Defect 3: after an invalid or duplicate rename the inspector went dead
    ("Select a box to edit it") until Ctrl+A and a click."""
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    name = page.get_by_test_id("node-name")
    for bad, why in (("2find", "letters, digits"), ("look", "already has a box named look")):
        name.fill(bad)
        name.press("Enter")
        expect(page.get_by_test_id("name-problem")).to_contain_text(why)
        expect(page.get_by_test_id("inspector")).to_be_visible()
        expect(page.get_by_test_id("box-find")).to_be_visible()
    name.press("Escape")
    expect(page.get_by_test_id("name-problem")).to_have_count(0)
    expect(name).to_have_value("find")
    name.fill("grab")
    name.press("Enter")
    expect(page.get_by_test_id("box-grab")).to_be_visible()
    expect(page.get_by_test_id("node-name")).to_have_value("grab")  # still selected


def test_a_loop_back_and_a_self_loop_go_around_the_boxes(page: Page, server: str) -> None:
    """Defect 4: the loop find -> look was drawn behind the boxes, like a second
    forward wire, and a self-loop showed as a stub."""
    open_program(page, server, "blocks_into_box")
    page.keyboard.press("l")  # look left of find, so find -> look goes back
    page.wait_for_timeout(300)
    loop = rect(page, '[data-testid="rf__edge-find:0"] path.react-flow__edge-path')
    look = rect(page, '[data-testid="box-look"]')
    find = rect(page, '[data-testid="box-find"]')
    assert look["x"] < find["x"]
    bottom = max(look["y"] + look["height"], find["y"] + find["height"])
    assert loop["y"] + loop["height"] > bottom + 10, (loop, look, find)
    # a wire from find's "not_found" to its own input
    a = page.get_by_test_id("out-find-not_found").bounding_box()
    b = page.get_by_test_id("in-find").bounding_box()
    assert a and b
    page.mouse.move(a["x"] + a["width"] / 2, a["y"] + a["height"] / 2)
    page.mouse.down()
    page.mouse.move(a["x"] + 80, a["y"] + 120, steps=5)
    page.mouse.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2, steps=8)
    page.mouse.up()
    expect(page.locator('[data-testid="rf__edge-find:1"]')).to_have_count(1)
    self_loop = rect(page, '[data-testid="rf__edge-find:1"] path.react-flow__edge-path')
    find = rect(page, '[data-testid="box-find"]')
    assert self_loop["width"] > find["width"], (self_loop, find)
    assert self_loop["y"] + self_loop["height"] > find["y"] + find["height"] + 10


def test_an_error_badge_is_readable(page: Page, server: str) -> None:
    """Defect 5: error badges were red text on red."""
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    page.get_by_test_id("param-action").fill("")
    badge = page.get_by_test_id("box-find").get_by_test_id("box-problems")
    expect(badge).to_be_visible()
    colour, background = page.evaluate(
        "() => { const s = getComputedStyle("
        "document.querySelector('[data-testid=box-find] .badge'));"
        " return [s.color, s.backgroundColor]; }")
    assert colour == "rgb(255, 255, 255)", (colour, background)
    assert colour != background


def test_continue_moves_the_running_mark_and_the_slider(page: Page, server: str) -> None:
    """Defect 6: during Continue the highlight stayed on the first box and the
    slider at step 0 while the camera went on."""
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("seed").fill("2")
    page.get_by_test_id("run").click()
    expect(page.get_by_test_id("stop")).to_be_visible(timeout=20_000)
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("status")).to_contain_text("running")
    # after the first LookAt the robot is in find, going on
    expect(page.get_by_test_id("box-find")).to_have_attribute("data-running", "true",
                                                              timeout=30_000)
    expect(page.get_by_test_id("box-look")).to_have_attribute("data-running", "false")
    page.wait_for_function(
        "() => Number(document.querySelector('[data-testid=rewind]').max) >= 2", timeout=60_000)
    expect(page.get_by_test_id("runs-look")).to_contain_text("×")
    page.get_by_test_id("pause").click()
    expect(page.get_by_test_id("status")).not_to_contain_text("running", timeout=60_000)
    page.get_by_test_id("stop").click()


def test_breakpoints_are_set_before_run_and_kept_after_stop(page: Page, server: str) -> None:
    """Defect 7: breakpoints could not be set before Run, and were lost on Stop."""
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("bp-find").click()
    expect(page.get_by_test_id("bp-find")).to_have_class(re.compile(r"\bon\b"))
    page.get_by_test_id("run").click()
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("box-find")).to_have_attribute("data-current", "true")
    expect(page.get_by_test_id("status")).to_contain_text("main.find")
    page.get_by_test_id("stop").click()
    expect(page.get_by_test_id("bp-find")).to_have_class(re.compile(r"\bon\b"))
    page.get_by_test_id("run").click()
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("status")).to_contain_text("main.find")
    page.get_by_test_id("stop").click()


def test_a_forced_outcome_is_marked_on_its_box_and_rewind_says_where(page: Page,
                                                                      server: str) -> None:
    """Defect 7: a forced outcome left no mark on its box; rewind gave no feedback."""
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("run").click()
    page.get_by_test_id("step").click()
    page.get_by_test_id("box-find").click(button="right")
    page.get_by_test_id("force-failed").click()
    expect(page.get_by_test_id("forced-find")).to_be_visible()
    expect(page.get_by_test_id("box-find")).to_contain_text("forced")
    page.get_by_test_id("step").click()
    expect(page.get_by_test_id("box-fail")).to_have_attribute("data-current", "true")
    slider = page.get_by_test_id("rewind")
    slider.focus()
    page.keyboard.press("Home")
    expect(page.get_by_test_id("message")).to_contain_text("Rewound to step 0")
    page.get_by_test_id("stop").click()


def test_start_is_in_view_in_a_new_program_and_clicked_boxes_do_not_overlap(
        page: Page, server: str) -> None:
    """Defect 7: Start was off-screen in a new program; a box added by clicking the
    palette landed on top of the one before."""
    page.goto(server)
    page.once("dialog", lambda d: d.accept("fresh"))
    page.get_by_test_id("new").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("fresh/main")
    canvas = page.get_by_test_id("canvas").bounding_box()
    start = page.get_by_test_id("box-start").bounding_box()
    assert canvas and start
    assert start["x"] >= canvas["x"] and start["y"] >= canvas["y"], (start, canvas)
    page.get_by_test_id("palette-LookAt").click()
    page.get_by_test_id("palette-LookAt").click()
    a = page.get_by_test_id("box-look").bounding_box()
    b = page.get_by_test_id("box-look2").bounding_box()
    assert a and b
    apart = (a["x"] + a["width"] <= b["x"] or b["x"] + b["width"] <= a["x"]
             or a["y"] + a["height"] <= b["y"] or b["y"] + b["height"] <= a["y"])
    assert apart, (a, b)


def test_typing_a_name_is_one_undo_step(page: Page, server: str) -> None:
    """Defect 7: undo worked per keystroke (typing an action name took 13 undos)."""
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    field = page.get_by_test_id("param-action")
    field.fill("")
    field.press_sequentially("block_into_bx", delay=30)
    expect(page.get_by_test_id("problem-E010")).to_be_visible()
    page.get_by_test_id("canvas").click(position={"x": 20, "y": 20})
    page.keyboard.press("Control+z")
    select(page, "box-find")
    expect(page.get_by_test_id("param-action")).to_have_value("block_into_box")
    expect(page.get_by_test_id("save")).to_have_text("Save")


def test_no_draft_is_offered_after_undoing_back_to_the_saved_program(page: Page,
                                                                      server: str) -> None:
    """Defect 7: a stale draft was offered after undoing back to the saved state."""
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("layout").click()
    expect(page.get_by_test_id("save")).to_have_text("Save*")
    page.get_by_test_id("undo").click()
    expect(page.get_by_test_id("save")).to_have_text("Save")
    page.reload()
    expect(page.get_by_test_id("rf-text")).to_contain_text("main {")
    page.wait_for_timeout(500)
    expect(page.get_by_test_id("draft-banner")).to_have_count(0)


def test_save_mine_under_another_name_opens_it_at_its_address(page: Page, server: str) -> None:
    """Defect 7: "save mine under another name" left the old URL, so a reload
    opened theirs."""
    open_program(page, server, "stack_cups")
    page.get_by_test_id("layout").click()
    theirs = httpx.get(f"{server}/api/programs/stack_cups")
    body = {**theirs.json()["program"], "metadata": {"description": "changed elsewhere"}}
    assert httpx.put(f"{server}/api/programs/stack_cups", json=body,
                     headers={"If-Match": theirs.json()["etag"]}).status_code == 200
    page.get_by_test_id("save").click()
    page.once("dialog", lambda d: d.accept("stack_cups_mine"))
    page.get_by_test_id("conflict-copy").click()
    expect(page.get_by_test_id("message")).to_contain_text("Saved stack_cups_mine")
    assert "program=stack_cups_mine" in page.url
    page.reload()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("stack_cups_mine/main")


def test_the_selection_stays_with_the_graph_it_was_made_in(page: Page, server: str) -> None:
    """Defect 7: the selection carried into an opened callee: a Call box named
    look, opened, showed the callee's own box look selected."""
    program = {"format_version": 1, "name": "two_graphs", "layout": {}, "metadata": {}, "graphs": [
        {"id": "main", "entry": "look", "nodes": [
            {"id": "look", "type": "Call", "graph": "scan", "success": "done", "failure": "done"},
            {"id": "done", "type": "Success"}]},
        {"id": "scan", "entry": "look", "nodes": [
            {"id": "look", "type": "Op", "next": ["ok"],
             "operation": {"type": "LookAt", "params": {"pan": 0, "tilt": 0.6}}},
            {"id": "ok", "type": "Success"}]}]}
    assert httpx.put(f"{server}/api/programs/two_graphs", json=program).status_code == 201
    open_program(page, server, "two_graphs")
    select(page, "box-look")
    page.get_by_test_id("box-look").dblclick()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("two_graphs/scan")
    expect(page.get_by_test_id("box-ok")).to_be_visible()
    expect(page.get_by_test_id("box-look")).to_contain_text("LookAt")
    expect(page.locator(".box.selected")).to_have_count(0)
    expect(page.get_by_text("Select a box to edit it.")).to_be_visible()


def test_a_long_name_does_not_widen_its_box(page: Page, server: str) -> None:
    """Defect 7: a 117-character name widened a box to 900 px."""
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    long = "pick_the_block_" + "x" * 102
    assert len(long) == 117
    page.get_by_test_id("node-name").fill(long)
    page.get_by_test_id("node-name").press("Enter")
    box = page.get_by_test_id(f"box-{long}").bounding_box()
    assert box and box["width"] < 300, box
    expect(page.get_by_test_id(f"box-{long}").locator(".name")).to_have_attribute("title", long)


def test_the_palette_filters_as_you_type(page: Page, server: str) -> None:
    """Defect 7: the palette was 1,700 px tall with no search."""
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("palette-search").fill("drawer")
    items = page.locator("[data-testid=palette] .palette-item")
    expect(items.first).to_be_visible()
    texts = items.all_inner_texts()
    assert texts and all("drawer" in t.lower() for t in texts), texts
    page.get_by_test_id("palette-search").fill("")
    assert items.count() > len(texts)


def test_teaching_shows_what_it_records_and_what_it_sees(page: Page, server: str) -> None:
    """Defect 7: the "record a run" checkbox did not show its state; "Start
    demonstrating" showed no detections; detection outlines outlived the view they
    were seen in; an action saved with no landmarks gave no warning."""
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("teach").click()
    expect(page.get_by_test_id("camera-head")).to_be_visible(timeout=20_000)
    record = page.get_by_test_id("record")
    expect(record).not_to_be_checked()
    record.click()
    expect(record).to_be_checked()
    # looking ahead, over the table, the head sees nothing: said, not silent
    page.get_by_test_id("start-action").click()
    expect(page.get_by_test_id("teach-note")).to_contain_text("sees nothing", timeout=30_000)
    page.get_by_test_id("jog-z+").click()
    page.get_by_test_id("save-pose").click()
    expect(page.get_by_test_id("teach-panel")).to_contain_text("1 pose saved")
    page.get_by_test_id("save-action").click()  # no relations to propose: only the name
    expect(page.get_by_test_id("save-action-dialog")).to_contain_text("No relation held")
    page.get_by_test_id("action-name").fill("lift_nothing")
    page.get_by_test_id("save-action-confirm").click()
    expect(page.get_by_test_id("teach-note")).to_contain_text("no landmarks", timeout=30_000)
    expect(record).to_be_checked()
    # looking down at the table, a demonstration shows what it relates the poses to
    camera = page.get_by_test_id("camera-head")
    box = camera.bounding_box()
    assert box
    for _ in range(2):  # each click turns the head to where it was clicked
        camera.click(position={"x": box["width"] / 2, "y": box["height"] - 4})
        page.wait_for_timeout(500)
    page.get_by_test_id("start-action").click()
    outlines = page.locator("[data-testid^=detection-]")
    expect(outlines.first).to_be_visible(timeout=30_000)
    # the head turns away: what was seen is not drawn on the new view (the head
    # looks again where it turned, and outlines what it sees from there, if any)
    def drawn() -> set[str]:
        return set(outlines.evaluate_all("els => els.map(e => e.getAttribute('style'))"))

    before = drawn()
    page.get_by_test_id("camera-head").click(position={"x": 10, "y": 10})
    for _ in range(40):
        if not drawn() & before:
            break
        page.wait_for_timeout(500)
    assert not drawn() & before, "the old view's outlines are still drawn"
    page.get_by_test_id("stop").click()
