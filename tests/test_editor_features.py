"""What users of Node-RED, Groot2 and ComfyUI expect of the editor (issue 16), one
browser test each, doing what a user would, against a real `roboflow serve` in
Debian's Chromium."""

from __future__ import annotations

import re

import httpx
from editor_browser import copy_of, open_program, select
from playwright.sync_api import Page, expect


def rf(page: Page) -> str:
    """The .rf text the editor shows (its panel may be folded)."""
    return page.get_by_test_id("rf-text").text_content() or ""


def test_quick_add_where_you_double_click_and_where_a_wire_is_let_go(page: Page,
                                                                     server: str) -> None:
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("canvas").dblclick(position={"x": 120, "y": 600})
    search = page.get_by_test_id("quick-add-search")
    expect(search).to_be_focused()
    search.fill("fail")
    search.press("Enter")
    expect(page.get_by_test_id("box-fail2")).to_be_visible()
    # a wire from find's "unreachable" let go on empty canvas: the new box is wired to it
    out = page.get_by_test_id("out-find-unreachable").bounding_box()
    assert out
    page.mouse.move(out["x"] + out["width"] / 2, out["y"] + out["height"] / 2)
    page.mouse.down()
    page.mouse.move(out["x"] + 120, out["y"] + 200, steps=6)
    page.mouse.up()
    expect(page.get_by_test_id("quick-add")).to_be_visible()
    page.get_by_test_id("quick-add-search").fill("success")
    page.get_by_test_id("quick-add-search").press("Enter")
    expect(page.get_by_test_id("rf-text")).to_contain_text("[look, done, done2, fail]")


def test_context_menus_on_the_canvas_and_on_a_wire(page: Page, server: str) -> None:
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("canvas").click(button="right", position={"x": 100, "y": 650})
    expect(page.get_by_test_id("pane-menu")).to_be_visible()
    page.get_by_test_id("menu-add").click()
    expect(page.get_by_test_id("quick-add")).to_be_visible()
    page.keyboard.press("Escape")
    edge = page.locator('[data-testid="rf__edge-find:1"]')
    box = edge.locator("path.react-flow__edge-interaction").bounding_box()
    assert box
    # right-click on the wire's curve: a point of the path, found by the browser
    x, y = page.evaluate(
        "() => { const p = document.querySelector('[data-testid=\"rf__edge-find:1\"] "
        "path.react-flow__edge-path'); const m = p.getScreenCTM(); const q = "
        "p.getPointAtLength(p.getTotalLength() / 2); return [q.x * m.a + m.e, q.y * m.d + m.f]; }")
    page.mouse.click(x, y, button="right")
    expect(page.get_by_test_id("edge-menu")).to_be_visible()
    page.get_by_test_id("menu-delete-wire").click()
    expect(page.get_by_test_id("rf-text")).to_contain_text("[look, ?, fail, fail]")


def test_dry_world_outcomes_chosen_per_box_end_fig8a(page: Page, server: str) -> None:
    """In the dry world Fig. 8(a) looped to max_steps (every Manipulate succeeds);
    with find taking success, success, not_found it ends after three blocks."""
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    field = page.get_by_test_id("dry-outcomes")
    field.fill("success, succes")
    expect(page.get_by_role("alert")).to_contain_text("not an outcome of this box: succes")
    field.fill("success, success, not_found")
    field.press("Enter")
    expect(page.get_by_test_id("message")).to_contain_text("find takes success, success, not_found")
    saved = httpx.get(f"{server}/api/outcomes/blocks_into_box").json()
    assert saved == {"main.find": ["success", "success", "not_found"]}
    page.get_by_test_id("run").click()
    page.get_by_test_id("continue").click()
    expect(page.get_by_test_id("status")).to_contain_text("success after 7 steps")
    # the run on the canvas: how often each box ran and each wire was taken
    expect(page.get_by_test_id("runs-find")).to_contain_text("×3 · not_found")
    expect(page.get_by_test_id("box-find")).to_have_class(re.compile(r"\blast-not_found\b"))
    tint = page.evaluate("() => getComputedStyle(document.querySelector("
                         "'[data-testid=box-find] .box-body')).backgroundColor")
    assert tint == "rgb(255, 246, 216)", tint
    label = page.locator('[data-testid="rf__edge-find:0"] .react-flow__edge-text')
    expect(label).to_have_text("2×")
    page.get_by_test_id("stop").click()
    page.reload()
    select(page, "box-find")
    expect(page.get_by_test_id("dry-outcomes")).to_have_value("success, success, not_found")


def test_versions_listed_diffed_and_restored(page: Page, server: str) -> None:
    open_program(page, server, copy_of(server, "drawer_open", "drawer_versions"))
    before = rf(page)
    assert "main {" in before
    page.get_by_test_id("palette-Success").click()
    page.get_by_test_id("save").click()
    expect(page.get_by_test_id("message")).to_contain_text("Saved drawer_versions")
    page.locator("summary", has_text="Versions").click()
    page.get_by_test_id("history-list").click()
    versions = page.locator("[data-testid^=version-]")
    expect(versions.first).to_contain_text("(saved now)")
    old = versions.nth(1)
    number = int(re.sub(r"\D", "", old.get_attribute("data-testid") or ""))
    old.click()
    diff = page.get_by_test_id("history-diff")
    expect(diff.locator(".added")).to_contain_text("-> Success")
    page.get_by_test_id(f"restore-{number}").click()
    expect(page.get_by_test_id("message")).to_contain_text(f"Restored version {number}")
    expect(page.get_by_test_id("box-done2")).to_have_count(0)
    expect(page.get_by_test_id("rf-text")).not_to_contain_text("done2")
    shipped = httpx.get(f"{server}/api/programs/drawer_open").json()["program"]["graphs"]
    mine = httpx.get(f"{server}/api/programs/drawer_versions").json()["program"]
    assert mine["graphs"] == shipped


def test_import_rf_text_and_undo_it(page: Page, server: str) -> None:
    open_program(page, server, "stack_cups")
    page.get_by_test_id("import-button").click()
    page.get_by_test_id("import-text").fill(
        "main {\n  look -> Op(LookAt(pan=0.0, tilt=0.6), [ok]\n}")
    page.get_by_test_id("import-go").click()
    expect(page.get_by_test_id("import-error")).to_contain_text("E0")
    page.get_by_test_id("import-text").fill(
        "main {\n  peek -> Op(LookAt(pan=0.2, tilt=0.6), [ok])\n  ok -> Success\n}")
    page.get_by_test_id("import-go").click()
    expect(page.get_by_test_id("box-peek")).to_be_visible()
    expect(page.get_by_test_id("rf-text")).to_contain_text(
        "peek -> Op(LookAt(pan=0.2, tilt=0.6), [ok])")
    page.get_by_test_id("undo").click()
    expect(page.get_by_test_id("box-peek")).to_have_count(0)


def test_export_the_graph_as_svg_png_and_json(page: Page, server: str) -> None:
    open_program(page, server, "blocks_into_box")
    for fmt, head in (("svg", b"<svg"), ("png", b"\x89PNG"), ("json", b"{")):
        with page.expect_download() as info:
            page.get_by_test_id("export").select_option(fmt)
        download = info.value
        assert download.suggested_filename.endswith(f".{fmt}")
        data = download.path().read_bytes()
        text = data.decode("utf-8", "replace")
        if fmt == "svg":
            assert "%3Csvg" in text or data.lstrip().startswith(head) or "<svg" in text
            assert "find" in text
        else:
            assert data.startswith(head), data[:20]
        if fmt == "json":
            assert '"find"' in text


def test_the_keyboard_alone_adds_wires_and_moves_a_box(page: Page, server: str) -> None:
    open_program(page, server, copy_of(server, "blocks_into_box", "blocks_keyboard"))
    item = page.get_by_test_id("palette-Success")
    item.focus()
    page.keyboard.press("Enter")
    expect(page.get_by_test_id("box-done2")).to_be_visible()
    # wire find's "unreachable" to it from the inspector
    select(page, "box-find")
    page.get_by_test_id("wire-unreachable").select_option("done2")
    expect(page.get_by_test_id("rf-text")).to_contain_text("[look, done, done2, fail]")
    # a selected box moves with the arrow keys
    page.get_by_test_id("save").click()
    expect(page.get_by_test_id("save")).to_have_text("Save")
    x0 = page.get_by_test_id("box-find").bounding_box()
    page.locator('.react-flow__node[data-id="find"]').focus()
    for _ in range(5):
        page.keyboard.press("ArrowRight")
    page.wait_for_timeout(200)
    x1 = page.get_by_test_id("box-find").bounding_box()
    assert x0 and x1 and x1["x"] > x0["x"] + 10, (x0, x1)
    expect(page.get_by_test_id("save")).to_have_text("Save*")


def test_a_box_menu_from_the_keyboard_forces_an_outcome(page: Page, server: str) -> None:
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("run").click()
    select(page, "box-find")
    page.keyboard.press("Shift+F10")
    menu = page.get_by_test_id("box-menu")
    expect(menu).to_be_visible()
    expect(menu.get_by_role("menuitem").first).to_be_focused()
    for _ in range(2):  # from the breakpoint, past force "success", to "not_found"
        page.keyboard.press("Tab")
    expect(page.get_by_test_id("force-not_found")).to_be_focused()
    page.keyboard.press("Enter")
    expect(page.get_by_test_id("forced-find")).to_be_visible()
    expect(page.get_by_test_id("box-find")).to_contain_text("forced not_found")
    page.get_by_test_id("stop").click()


def test_every_control_has_a_name_and_no_meaning_is_colour_alone(page: Page,
                                                                   server: str) -> None:
    open_program(page, server, "blocks_into_box")
    select(page, "box-find")
    page.get_by_test_id("param-action").fill("")
    expect(page.get_by_test_id("box-find").get_by_test_id("box-problems")).to_contain_text("✖")
    unnamed = page.evaluate("""() =>
      [...document.querySelectorAll('button, select, input, textarea')]
      .filter((el) => el.offsetParent !== null)
      .filter((el) => !(el.getAttribute('aria-label') || el.textContent.trim() || el.labels?.length
        || el.getAttribute('title') || el.getAttribute('placeholder')))
      .map((el) => el.outerHTML.slice(0, 120))""")
    assert unnamed == []


def test_a_dark_theme_follows_the_system(page: Page, server: str) -> None:
    box = "() => getComputedStyle(document.querySelector('.box.procedure')).backgroundColor"
    page.emulate_media(color_scheme="dark")
    open_program(page, server, "blocks_into_box")
    background = page.evaluate(box)
    r, g, b = (int(v) for v in re.findall(r"\d+", background)[:3])
    assert r + g + b < 200, background
    page.emulate_media(color_scheme="light")
    assert page.evaluate(box) == "rgb(255, 255, 255)"


def test_a_wire_dropped_on_a_box_body_connects_to_it(page: Page, server: str) -> None:
    open_program(page, server, "blocks_into_box")
    page.get_by_test_id("palette-Failure").click()
    expect(page.get_by_test_id("box-fail2")).to_be_visible()
    a = page.get_by_test_id("out-find-failed").bounding_box()
    b = page.get_by_test_id("box-fail2").bounding_box()
    assert a and b
    page.mouse.move(a["x"] + a["width"] / 2, a["y"] + a["height"] / 2)
    page.mouse.down()
    page.mouse.move(b["x"] + b["width"] * 0.6, b["y"] + b["height"] * 0.5, steps=8)
    page.mouse.up()
    expect(page.get_by_test_id("rf-text")).to_contain_text("[look, done, fail, fail2]")


def test_comments_and_groups_are_layout_and_a_group_takes_its_boxes_along(
        page: Page, server: str) -> None:
    open_program(page, server, copy_of(server, "blocks_into_box", "blocks_groups"))
    page.get_by_test_id("canvas").click(button="right", position={"x": 120, "y": 700})
    page.get_by_test_id("menu-comment").click()
    expect(page.get_by_test_id("frame-0")).to_be_visible()
    page.get_by_test_id("frame-title").fill("Fig. 8(a): the retry loop")
    expect(page.get_by_test_id("frame-0")).to_contain_text("the retry loop")
    # a group around look and find, then dragged by its title
    select(page, "box-look")
    page.get_by_test_id("box-find").click(modifiers=["Control"])
    page.keyboard.press("Control+g")
    group = page.get_by_test_id("frame-1")
    expect(group).to_be_visible()
    find0 = page.get_by_test_id("box-find").bounding_box()
    title = group.locator(".frame-title").bounding_box()
    assert find0 and title
    page.mouse.move(title["x"] + 20, title["y"] + 8)
    page.mouse.down()
    page.mouse.move(title["x"] + 80, title["y"] + 68, steps=6)
    page.mouse.up()
    find1 = page.get_by_test_id("box-find").bounding_box()
    assert find1 and find1["x"] > find0["x"] + 30 and find1["y"] > find0["y"] + 30, (find0, find1)
    page.get_by_test_id("save").click()
    expect(page.get_by_test_id("message")).to_contain_text("Saved blocks_groups")
    saved = httpx.get(f"{server}/api/programs/blocks_groups").json()["program"]
    frames = saved["frames"]["main"]
    assert [f["title"] for f in frames] == ["Fig. 8(a): the retry loop", ""]
    shipped = httpx.get(f"{server}/api/programs/blocks_into_box").json()["program"]
    assert saved["graphs"] == shipped["graphs"]  # layout, not meaning
    assert saved["layout"]["main"]["find"] != shipped["layout"]["main"]["find"]
    # one undo puts the group and its boxes back
    page.get_by_test_id("undo").click()
    page.wait_for_function(
        "([x, y]) => { const r = document.querySelector('[data-testid=box-find]')"
        ".getBoundingClientRect(); return Math.abs(r.x - x) < 2 && Math.abs(r.y - y) < 2; }",
        arg=[find0["x"], find0["y"]])


def test_fig8a_from_scratch_in_twelve_interactions(page: Page, server: str) -> None:
    """Fig. 8(a) built as a user would with quick-add: 12 interactions (a click, a
    drag, or a typed entry ended by Enter), counted here; 13 before (issue 16)."""
    page.goto(server)
    expect(page.get_by_test_id("rf-text")).to_contain_text("main {")
    count = 0

    def drag_to_empty(handle: str, dx: float, dy: float, query: str) -> None:
        nonlocal count
        a = page.get_by_test_id(handle).bounding_box()
        assert a
        page.mouse.move(a["x"] + a["width"] / 2, a["y"] + a["height"] / 2)
        page.mouse.down()
        page.mouse.move(a["x"] + dx, a["y"] + dy, steps=6)
        page.mouse.up()
        page.get_by_test_id("quick-add-search").fill(query)
        page.get_by_test_id("quick-add-search").press("Enter")
        count += 2

    def wire_to(handle: str, target: str) -> None:
        nonlocal count
        a = page.get_by_test_id(handle).bounding_box()
        b = page.get_by_test_id(target).bounding_box()
        assert a and b
        page.mouse.move(a["x"] + a["width"] / 2, a["y"] + a["height"] / 2)
        page.mouse.down()
        page.mouse.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2, steps=8)
        page.mouse.up()
        count += 1

    page.once("dialog", lambda d: d.accept("fig8a_quick"))
    page.get_by_test_id("new").click()
    count += 1
    expect(page.get_by_test_id("breadcrumb")).to_contain_text("fig8a_quick/main")
    page.get_by_test_id("palette-LookAt").click()
    count += 1
    drag_to_empty("out-look-success", 120, 0, "block into box")
    select(page, "box-block_into_box")
    page.get_by_test_id("node-name").fill("find")
    page.get_by_test_id("node-name").press("Enter")
    count += 2
    wire_to("out-find-success", "in-look")
    drag_to_empty("out-find-not_found", 40, -230, "success")
    drag_to_empty("out-find-unreachable", -250, 150, "failure")
    wire_to("out-find-failed", "box-fail")
    expect(page.get_by_test_id("rf-text")).to_contain_text(
        "find -> Op(Manipulate(action=\"block_into_box\"), [look, done, fail, fail])")
    expect(page.get_by_test_id("problems")).to_have_text("No problems.")
    assert count == 12
