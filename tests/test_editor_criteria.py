"""Object selection criteria in the editor (issue 18), in a real browser on the
simulated PR2: a Detect instantiated by clicking a cup in the head camera image,
its properties ticked, saved, run, and what it found outlined; a relation of a
Detect hovered in the inspector, drawn on the camera view; the relations that
held proposed when an action is saved, and the kept ones saved with it."""

from __future__ import annotations

import math
import re

import httpx
from editor_browser import select
from playwright.sync_api import Page, expect
from test_editor_state import add_box, wires

FOUND = re.compile(r"\bfound\b")
LIT = re.compile(r"\blit\b")


def teach_in(page: Page, scene: str) -> None:
    """Start teaching on the simulated PR2 in ``scene`` (seed 0), the head on the table."""
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("scene").select_option(scene)
    page.get_by_test_id("seed").fill("0")
    page.get_by_test_id("teach").click()
    expect(page.get_by_test_id("teach-panel")).to_be_visible(timeout=60_000)
    page.get_by_test_id("head-pose").select_option("table")
    page.get_by_test_id("look-at-pose").click()
    expect(page.locator("[data-testid^=detection-]").first).to_be_visible(timeout=30_000)


def click_on(page: Page, testid: str) -> None:
    """Click the head camera image in the middle of an object's outline (the outline
    lets clicks through to the image, as a user's click on the object)."""
    box = page.get_by_test_id(testid).bounding_box()
    assert box
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)


def names(page: Page) -> list[str]:
    ids = page.locator("[data-testid^=detection-]").evaluate_all(
        "els => els.map(e => e.dataset.testid)")
    return [i.removeprefix("detection-") for i in ids]


def test_a_detect_made_by_clicking_a_cup_finds_it_by_height_and_outlines_it(
        page: Page, server: str) -> None:
    """Three cups of 7, 10 and 13 cm: click one, tick height (±15 %), and only it
    fits, outlined; the Detect box made of it is saved with the clicked cup's
    measured description and the height chosen, and run on the robot it answers
    found, with the cup outlined in the camera view."""
    page.goto(server)
    page.once("dialog", lambda d: d.accept("detect_cup"))
    page.get_by_test_id("new").click()
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("detect_cup/main")
    add_box(page, "palette-pose-table", "look")
    teach_in(page, "cup_heights")
    cups = names(page)
    assert len(cups) == 3
    page.get_by_test_id("pick-object").click()
    click_on(page, f"detection-{cups[0]}")
    draft = page.get_by_test_id("detect-draft")
    expect(draft).to_contain_text(cups[0])
    expect(draft).to_contain_text("cylinder")
    expect(page.get_by_test_id(f"detection-{cups[0]}")).to_have_class(FOUND)  # the one clicked
    page.get_by_test_id("pick-properties-height").check()
    expect(page.get_by_test_id("pick-found")).to_have_text(f"fits now: {cups[0]}")
    for other in cups[1:]:
        expect(page.get_by_test_id(f"detection-{other}")).not_to_have_class(FOUND)
    # a loose height lets the others in: the outline follows the slider
    page.get_by_test_id("pick-properties-height-tolerance").fill("1")
    expect(page.get_by_test_id("pick-found")).to_contain_text(", ")
    page.get_by_test_id("pick-properties-height-tolerance").fill("0.15")
    expect(page.get_by_test_id("pick-found")).to_have_text(f"fits now: {cups[0]}")
    page.get_by_test_id("add-detect").click()
    expect(page.get_by_test_id("object-properties-height")).to_be_checked()
    detect = page.locator(".react-flow__node").last.get_attribute("data-id")
    assert detect
    page.get_by_test_id("stop").click()

    add_box(page, "palette-Success", "there")
    add_box(page, "palette-Failure", "none")
    wires(page, "look", success=detect)
    wires(page, detect, found="there", not_found="none")
    expect(page.get_by_test_id("problems")).to_have_text("No problems.")
    page.get_by_test_id("save").click()
    expect(page.get_by_test_id("message")).to_contain_text("Saved detect_cup")
    saved = httpx.get(f"{server}/api/programs/detect_cup", timeout=30).json()
    assert saved["valid"] is True
    op = next(n for n in saved["program"]["graphs"][0]["nodes"] if n["id"] == detect)
    obj = op["operation"]["params"]["object"]
    assert op["operation"]["type"] == "Detect" and obj["shape"] == "cylinder"
    assert obj["properties"]["height"] == 0.15
    assert 0.06 <= obj["size"][2] <= 0.14  # as perception measured the cup

    page.get_by_test_id("run").click()
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("status")).to_contain_text("success", timeout=120_000)
    expect(page.get_by_test_id("trace")).to_contain_text("found")
    expect(page.locator("[data-testid^=detection-].found")).to_have_count(1)
    page.get_by_test_id("stop").click()


def test_a_relation_hovered_is_drawn_and_a_kept_proposal_is_saved_with_the_action(
        page: Page, server: str) -> None:
    """The tray scene: the block clicked on the tray is told to be on it; ticked, only
    it fits. In the Detect box's inspector, hovering the relation outlines the block
    and draws an arrow to the tray. Demonstrating on the block, saving proposes
    'on' and 'in' the tray; 'on' kept and 'in' dropped, the action is saved with
    'on' in its criteria."""
    page.goto(server)
    page.once("dialog", lambda d: d.accept("detect_on_tray"))
    page.get_by_test_id("new").click()
    teach_in(page, "tray")
    # which block is on the tray, from what the robot saw (the tray: the flat open box)
    sid = httpx.get(f"{server}/api/sessions", timeout=30).json()[0]["id"]
    seen = httpx.get(f"{server}/api/sessions/{sid}", timeout=30).json()["state"]["world"][
        "detections"]
    tray = min((d for d in seen if d["shape"] == "open_box"), key=lambda d: d["size"][2])
    on = [min((d for d in seen if d["shape"] == "box"),
              key=lambda d: math.dist(d["position"][:2], tray["position"][:2]))["name"]]
    page.get_by_test_id("pick-object").click()
    click_on(page, f"detection-{on[0]}")
    relation = page.get_by_test_id(re.compile(r"pick-relation-on-"))
    expect(relation).to_have_count(1)
    relation.check()
    expect(page.get_by_test_id("pick-found")).to_have_text(f"fits now: {on[0]}")
    page.get_by_test_id("add-detect").click()
    detect = page.locator(".react-flow__node").last.get_attribute("data-id")
    assert detect
    select(page, f"box-{detect}")
    row = page.get_by_test_id("detect-where-0-0")
    expect(row).to_be_visible()
    row.hover()
    icon = page.locator("[data-testid^=relation-on-]")
    expect(icon).to_have_count(1)
    assert icon.get_attribute("data-testid").startswith(f"relation-on-{on[0]}-")
    expect(page.get_by_test_id(f"detection-{on[0]}")).to_have_class(LIT)
    # and in the 3D view (issue 20): an arrow from the block to the tray
    page.wait_for_function(
        "(b) => { let found = false; window.__roboflow3d.scene.traverse((o) => {"
        " if (o.name.startsWith(`relation:on:${b}:`)) found = true; }); return found; }",
        arg=on[0], timeout=10_000)
    page.mouse.move(5, 5)
    expect(icon).to_have_count(0)

    # demonstrate a pose over the block, then save: 'on the tray' is proposed
    page.get_by_test_id("start-action").click()
    expect(page.get_by_test_id("save-pose")).to_be_visible(timeout=60_000)
    x, y, z = next(d for d in seen if d["name"] == on[0])["position"]
    moved = httpx.post(f"{server}/api/sessions/{sid}/teach/move_gripper_to", timeout=120, json={
        "position": [x, y, z + 0.12], "orientation": [0.0, 0.7071068, 0.0, 0.7071068]}).json()
    assert moved["result"] is True
    page.get_by_test_id("save-pose").click()
    expect(page.get_by_test_id("teach-panel")).to_contain_text("1 pose saved")
    page.get_by_test_id("save-action").click()
    dialog = page.get_by_test_id("save-action-dialog")
    keep = dialog.get_by_test_id(re.compile(r"keep-block-on-"))
    expect(keep).to_be_checked()
    drop = dialog.get_by_test_id(re.compile(r"keep-block-in-"))  # on a tray's floor is in it
    expect(drop).to_be_checked()
    drop.uncheck()  # the user drops it
    page.get_by_test_id("action-name").fill("point_at_block")
    page.get_by_test_id("save-action-confirm").click()
    expect(page.get_by_test_id("message")).to_contain_text("Saved action point_at_block",
                                                           timeout=60_000)
    action = httpx.get(f"{server}/api/library/actions/point_at_block", timeout=30).json()
    where = action["criteria"]["block"]["where"]
    assert [r["relation"] for r in where[0]] == ["on"]
    assert where[0][0]["to"]["shape"] == "open_box"
    page.get_by_test_id("stop").click()
