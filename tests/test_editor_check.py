"""The Check panel (issue 19), in a real browser: a drawer program with a planted
mutation (the branch that put the block in skips the close) is checked over
every outcome; its kept property is broken, the counterexample's boxes and wires
are marked on the canvas, and opened in the debugger it steps, with its
outcomes, to the end the property forbids. A property added in the panel is kept
in the program file."""

from __future__ import annotations

import re

import httpx
from playwright.sync_api import Page, expect

ON_PATH = re.compile(r"\bon-path\b")
DRAWER = "after Manipulate(open_drawer)=success eventually Manipulate(close_drawer) before end"


def mutated_drawer(server: str) -> str:
    """put_block_in_drawer saved as drawer_mutated, its move's success wired to done."""
    body = httpx.get(f"{server}/api/programs/put_block_in_drawer").json()["program"]
    move = next(n for n in body["graphs"][0]["nodes"] if n["id"] == "move")
    move["next"] = ["done", "close_anyway", "close_anyway", "close"]
    r = httpx.put(f"{server}/api/programs/drawer_mutated", json={**body, "name": "drawer_mutated"})
    assert r.status_code in (200, 201), r.text
    return "drawer_mutated"


def test_check_panel_finds_the_mutation_shows_its_path_and_steps_through_it(
        page: Page, server: str) -> None:
    name = mutated_drawer(server)
    page.goto(f"{server}/?program={name}")
    expect(page.get_by_test_id("rf-text")).to_contain_text("main {")
    page.get_by_test_id("check-summary-toggle").click()
    panel = page.get_by_test_id("check-panel")
    expect(panel.get_by_test_id("property-0")).to_have_text(re.compile(re.escape(DRAWER)))
    page.get_by_test_id("check").click()
    expect(page.get_by_test_id("check-summary")).to_contain_text("1 problem")
    verdicts = panel.locator("[data-testid^=verdict-]")
    expect(verdicts.filter(has_text=DRAWER)).to_have_class(re.compile(r"\bbroken\b"))
    expect(verdicts.filter(has_text="some run ends in success")).to_have_class(
        re.compile(r"\bholds\b"))
    path = page.get_by_test_id("violation-path-0")
    expect(path).to_contain_text("move → success")
    expect(path).to_contain_text("done")
    # the path on the canvas: the boxes it goes through, not the close it skips
    page.get_by_test_id("show-path-0").click()
    for box in ("open", "look", "move", "done"):
        expect(page.get_by_test_id(f"box-{box}")).to_have_class(ON_PATH)
    expect(page.get_by_test_id("box-close")).not_to_have_class(ON_PATH)
    expect(page.locator(".react-flow__edge.on-path")).not_to_have_count(0)
    # opened in the debugger, dry world, its outcomes forced: step through it
    page.get_by_test_id("debug-path-0").click()
    expect(page.get_by_test_id("world")).to_have_value("dry")
    step = page.get_by_test_id("step")
    expect(step).to_be_enabled()
    status = page.get_by_test_id("status")
    for _ in range(40):  # one step at a time, as a user steps
        if "after" in (status.text_content() or ""):
            break
        steps = page.locator("[data-testid^=trace-]").count()
        step.click()
        expect(page.locator("[data-testid^=trace-]")).not_to_have_count(steps)
    expect(status).to_contain_text("success after")
    trace = page.get_by_test_id("trace")
    expect(trace).to_contain_text("main.move")
    expect(trace).not_to_contain_text("drawer_close")  # the end without closing
    moves = page.locator("[data-testid^=trace-]").filter(has_text="main.move")
    expect(moves.last).to_contain_text("success")
    # a property added in the panel is kept with the program, and checked
    page.get_by_test_id("stop").click()
    page.get_by_test_id("new-property").fill("never Navigate(kitchen)")
    page.get_by_test_id("add-property").click()
    expect(panel.get_by_test_id("property-2")).to_contain_text("never Navigate(kitchen)")
    expect(page.get_by_test_id("check-stale")).to_be_visible()
    page.get_by_test_id("save").click()
    expect(page.get_by_test_id("save")).to_have_text("Save", timeout=10_000)
    saved = httpx.get(f"{server}/api/programs/{name}").json()["program"]
    assert saved["metadata"]["properties"][-1] == "never Navigate(kitchen)"
    page.get_by_test_id("check").click()
    expect(verdicts.filter(has_text="never Navigate(kitchen)")).to_have_class(
        re.compile(r"\bholds\b"))
    # a property that cannot be read: the check says what to write
    page.get_by_test_id("new-property").fill("sometimes Manipulate(x)")
    page.get_by_test_id("add-property").click()
    page.get_by_test_id("check").click()
    expect(page.get_by_test_id("message")).to_contain_text("is not a property")
