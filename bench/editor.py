"""Benchmark of the editor with a 500-box program, in Debian's Chromium.

Measures, against a baseline of the same page with the 4-box sample program in
the same run: the time to open the program (until every box is drawn), and the
frame times while panning the canvas and while dragging a box (p50 and p95 from
requestAnimationFrame). "Smooth" is frames well under 50 ms.

Needs the built editor (make editor) and /usr/bin/chromium (make browser).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from playwright.sync_api import Page, sync_playwright

from roboflow.server.local import LocalServer

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = os.environ.get("ROBOFLOW_CHROMIUM", "/usr/bin/chromium")


def big_program(n: int) -> dict[str, object]:
    """n boxes: a chain of Navigate/LookAt/Manipulate with back edges, in a grid."""
    nodes: list[dict[str, object]] = []
    layout: dict[str, dict[str, float]] = {}
    for i in range(n - 2):
        nxt = f"n{i + 1}" if i + 1 < n - 2 else "ok"
        if i % 3 == 0:
            node = {"id": f"n{i}", "type": "Op",
                    "operation": {"type": "Manipulate", "params": {"action": "block_into_box"}},
                    "next": [nxt, f"n{max(i - 1, 0)}", "ko", "ko"]}
        elif i % 3 == 1:
            node = {"id": f"n{i}", "type": "Op", "operation": {"type": "Navigate",
                    "params": {"location": "start"}}, "next": [nxt, "ko"]}
        else:
            node = {"id": f"n{i}", "type": "Op", "operation": {"type": "LookAt",
                    "params": {"pose": "table"}}, "next": [nxt]}
        nodes.append(node)
        layout[f"n{i}"] = {"x": (i % 25) * 280.0, "y": (i // 25) * 200.0}
    nodes += [{"id": "ok", "type": "Success"}, {"id": "ko", "type": "Failure"}]
    layout["ok"] = {"x": 0.0, "y": -200.0}
    layout["ko"] = {"x": 300.0, "y": -200.0}
    return {"format_version": 1, "name": "big", "graphs": [{"id": "main", "entry": "n0",
            "nodes": nodes}], "layout": {"main": layout}, "metadata": {}}


START = """() => {
  window.__frames = [];
  window.__running = true;
  let last = performance.now();
  const tick = (t) => {
    window.__frames.push(t - last);
    last = t;
    if (window.__running) requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}"""
STOP = "() => { window.__running = false; return window.__frames; }"


def frame_times(page: Page, move: callable) -> list[float]:  # type: ignore[valid-type]
    """Frame intervals (ms) while ``move`` drives the mouse."""
    page.evaluate(START)
    move()
    page.wait_for_timeout(100)
    times = page.evaluate(STOP)
    return sorted(times[2:]) or [0.0]


def measure(page: Page, url: str, name: str, boxes: int) -> dict[str, float]:
    t0 = time.perf_counter()
    page.goto(f"{url}/?program={name}")
    page.wait_for_function(
        f"() => document.querySelectorAll('.react-flow__node').length >= {boxes + 1}",
        timeout=60_000)
    opened = time.perf_counter() - t0
    page.wait_for_timeout(1500)  # let the first layout settle before timing frames
    canvas = page.get_by_test_id("canvas").bounding_box()
    assert canvas
    cx, cy = canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2

    def pan() -> None:
        page.mouse.move(cx, cy)
        page.mouse.down()
        for i in range(60):
            page.mouse.move(cx - i * 8, cy - i * 4)
            page.wait_for_timeout(16)
        page.mouse.up()

    def drag() -> None:
        box = page.locator(".react-flow__node").nth(1).bounding_box()
        assert box
        x, y = box["x"] + 40, box["y"] + 12
        page.mouse.move(x, y)
        page.mouse.down()
        for i in range(60):
            page.mouse.move(x + i * 5, y + i * 3)
            page.wait_for_timeout(16)
        page.mouse.up()

    pan_t = frame_times(page, pan)
    # the same pan at zoom 1, where editing happens (a few dozen boxes on screen)
    page.mouse.click(cx, cy)
    zoom_in = page.get_by_role("button", name="zoom in")
    for _ in range(12):  # to about zoom 1 (each click zooms by 1.2)
        if zoom_in.is_enabled():
            zoom_in.click()
            page.wait_for_timeout(30)
    page.wait_for_timeout(500)
    pan1_t = frame_times(page, pan)
    page.mouse.click(cx, cy)
    page.keyboard.press("f")  # zoom to fit again, so boxes are under the mouse
    page.wait_for_timeout(300)
    drag_t = frame_times(page, drag)
    pct = lambda xs, q: xs[min(len(xs) - 1, int(q * len(xs)))]  # noqa: E731
    return {"open_s": opened, "pan_p50": pct(pan_t, 0.5), "pan_p95": pct(pan_t, 0.95),
            "pan1_p50": pct(pan1_t, 0.5), "pan1_p95": pct(pan1_t, 0.95),
            "drag_p50": pct(drag_t, 0.5), "drag_p95": pct(drag_t, 0.95)}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--boxes", type=int, default=500)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        programs = Path(tmp) / "programs"
        shutil.copytree(ROOT / "programs", programs)
        (programs / "big.json").write_text(json.dumps(big_program(args.boxes)))
        with LocalServer(programs) as url, sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=[
                "--no-sandbox", "--disable-gpu", "--disable-background-networking"])
            page = browser.new_page(viewport={"width": 1500, "height": 920})
            base = measure(page, url, "blocks_into_box", 4)
            big = measure(page, url, "big", args.boxes)
            browser.close()
    print(f"{'measure':32} {'4 boxes':>10} {f'{args.boxes} boxes':>10}  ratio")
    for key, label in (("open_s", "open (s)"), ("pan_p50", "pan, all in view, p50 (ms)"),
                       ("pan_p95", "pan, all in view, p95 (ms)"),
                       ("pan1_p50", "pan at zoom 1, p50 (ms)"),
                       ("pan1_p95", "pan at zoom 1, p95 (ms)"),
                       ("drag_p50", "drag frame p50 (ms)"),
                       ("drag_p95", "drag frame p95 (ms)")):
        ratio = big[key] / base[key] if base[key] else float("nan")
        print(f"{label:32} {base[key]:10.2f} {big[key]:10.2f}  {ratio:5.1f}")
    smooth = big["pan1_p95"] < 50 and big["drag_p95"] < 50
    print(f"smooth at {args.boxes} boxes, zoom 1 (p95 frame < 50 ms): {'yes' if smooth else 'NO'}")
    print(f"smooth at {args.boxes} boxes, all in view: {'yes' if big['pan_p95'] < 50 else 'NO'}")


if __name__ == "__main__":
    main()
