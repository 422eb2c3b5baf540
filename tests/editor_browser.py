"""The editor's browser tests' fixtures and helpers: a real `roboflow serve` over a
copy of the programs, Debian's Chromium under Playwright, and the gestures a user
makes (open a program, select, drop from the palette, wire, rename). A plugin of
the test suite (tests/conftest.py), so every browser test module has them."""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect, sync_playwright

from conftest import PROGRAMS, ROOT
from roboflow.server.local import LocalServer

DIST = Path(os.environ.get("ROBOFLOW_EDITOR_DIST", ROOT / "web" / "dist"))
"""The built editor under test; another build (say, an older one, to see a new test
fail on it first) with ROBOFLOW_EDITOR_DIST."""
CHROMIUM = os.environ.get("ROBOFLOW_CHROMIUM", "/usr/bin/chromium")
expect.set_options(timeout=10_000)  # a loaded 2-core machine can take more than 5 s

SHOTS = Path(os.environ.get("ROBOFLOW_SCREENSHOTS", "/tmp/roboflow-screenshots"))
"""Where the tests write their screenshots: outside the tracked tree (make screenshots
copies them into docs/screenshots when the docs are to be re-made)."""


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    if not (DIST / "index.html").is_file():
        pytest.fail("the editor is not built: run 'make test', which builds web/dist")
    root = tmp_path_factory.mktemp("e2e") / "programs"
    shutil.copytree(PROGRAMS, root)
    with LocalServer(root, "--editor", str(DIST)) as url:
        yield url


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    if not Path(CHROMIUM).is_file():
        pytest.fail(f"no Chromium at {CHROMIUM}: run 'make test', which installs Debian's chromium")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        yield b
        b.close()


@pytest.fixture
def page(browser: Browser) -> Iterator[Page]:
    context = browser.new_context(viewport={"width": 1500, "height": 920})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    context.close()
    assert errors == []


def open_program(page: Page, server: str, name: str) -> None:
    """Open a saved program and wait until the editor has checked it (its .rf text is
    shown): a click while the first check's answer re-draws the boxes can be lost."""
    page.goto(f"{server}/?program={name}")
    expect(page.get_by_test_id("rf-text")).to_contain_text("main {")


def select(page: Page, testid: str, tries: int = 5) -> None:
    """Click a box until it is selected. On a loaded machine a click while the
    editor re-draws its boxes (the validator's answer) is lost: in clean-clone
    runs the click on `find` once selected nothing (dc50348), a fault of the
    editor's to fix (issue 16)."""
    box = page.get_by_test_id(testid)
    for _ in range(tries):
        box.click()
        try:
            expect(box).to_have_class(SELECTED, timeout=2_000)
            return
        except AssertionError:
            continue
    expect(box).to_have_class(SELECTED)


SELECTED = re.compile(r"\bselected\b")


def drop(page: Page, testid: str, x: float, y: float) -> None:
    """Drag a palette item onto the canvas at (x, y) relative to the canvas."""
    canvas = page.get_by_test_id("canvas")
    page.get_by_test_id(testid).drag_to(canvas, target_position={"x": x, "y": y})


def wire(page: Page, source: str, target: str) -> None:
    """Drag from an output handle to a box's input handle."""
    a = page.get_by_test_id(source).bounding_box()
    b = page.get_by_test_id(target).bounding_box()
    assert a and b
    page.mouse.move(a["x"] + a["width"] / 2, a["y"] + a["height"] / 2)
    page.mouse.down()
    page.mouse.move((a["x"] + b["x"]) / 2, (a["y"] + b["y"]) / 2, steps=5)
    page.mouse.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2, steps=5)
    page.mouse.up()


def rename(page: Page, box: str, to: str) -> None:
    select(page, f"box-{box}")
    field = page.get_by_test_id("node-name")
    field.fill(to)
    field.press("Enter")
    expect(page.get_by_test_id(f"box-{to}")).to_be_visible()


def copy_of(server: str, program: str, name: str) -> str:
    """Save a copy of a saved program under another name (for a test that saves, so
    that the other tests of its module find the program as shipped)."""
    import httpx

    body = httpx.get(f"{server}/api/programs/{program}").json()["program"]
    assert httpx.put(f"{server}/api/programs/{name}", json={**body, "name": name},
                     headers={"If-None-Match": "*"}).status_code == 201
    return name
