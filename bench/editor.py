"""Benchmark of the editor with a 500-box program, in Debian's Chromium.

Measures, against a baseline of the same page with the 4-box sample program in
the same run: the time to open the program (until every box is drawn), and the
frame times while panning the canvas and while dragging a box (p50 and p95 from
requestAnimationFrame), against the goal of a p95 frame within 33 ms (GOAL_MS).
``--editor DIR`` measures another build (an older one, to compare; its 3D view
with ``--only-3d``).

Then the 3D view of a sim session (issue 20): the PR2 and the 20 blocks of the
clutter scene, drawn at every animation frame for 3 s idle and for 2 s while
the robot moves in blocks_into_box (its frames streaming), as fast as the
simulator can and at the real robot's pace (the editor's speed): frames drawn a second,
against the goal of 30 (GOAL_FPS), and the frames of the robot streamed and
applied a second (the goal is 20). WebGL is SwiftShader's, on the CPU.

Needs the built editor (make editor) and /usr/bin/chromium (make browser).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from playwright.sync_api import Page, sync_playwright

from roboflow.server.local import LocalServer

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = os.environ.get("ROBOFLOW_CHROMIUM", "/usr/bin/chromium")
GOAL_FPS = 30.0
"""Frames a second of the 3D view with the PR2 and 20 objects (issue 20)."""
SEED_3D = 4
"""The clutter scene's seed the 3D view is measured on: blocks_into_box looks, then
puts a block into the box (20 s of the robot's time moving its arm and the block)."""
GOAL_MS = 33.0
"""Frames of a pan or a drag at 500 boxes, p95 (issue 16): two frames at 60 Hz.
Frame intervals come in steps of 16.7 ms, so 33.4 is within it."""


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


def frame_times(page: Page, move: Callable[[], None]) -> list[float]:
    """Frame intervals (ms) while ``move`` drives the mouse."""
    page.evaluate(START)
    move()
    page.wait_for_timeout(100)
    times = page.evaluate(STOP)
    return sorted(times[2:]) or [0.0]


EMPTY_SPOT = """([x0, y0, w, h]) => {
  // a point of the canvas with no box, edge or control under it, near the middle
  for (let r = 0; r < Math.max(w, h) / 2; r += 7)
    for (let a = 0; a < 6.283; a += 0.4) {
      const x = x0 + w / 2 + r * Math.cos(a), y = y0 + h / 2 + r * Math.sin(a);
      const e = document.elementFromPoint(x, y);
      if (e && e.classList.contains("react-flow__pane")) return [x, y];
    }
  return null;
}"""
BOX_SPOT = """([x0, y0, w, h]) => {
  // the title of the box nearest the middle of the canvas
  let best = null, dist = Infinity;
  for (const n of document.querySelectorAll(".react-flow__node")) {
    const r = n.getBoundingClientRect();
    const x = r.x + Math.min(20, r.width / 2), y = r.y + Math.min(8, r.height / 2);
    const d = Math.hypot(x - x0 - w / 2, y - y0 - h / 2);
    const e = document.elementFromPoint(x, y);
    if (d < dist && e && n.contains(e) && !e.classList.contains("react-flow__handle")) {
      best = [x, y]; dist = d;
    }
  }
  return best;
}"""


def measure(page: Page, url: str, name: str, boxes: int) -> dict[str, float]:
    """Open time, and frame times of a pan and a box drag with every box in view
    (zoom to fit) and at zoom 1."""
    t0 = time.perf_counter()
    page.goto(f"{url}/?program={name}")
    page.wait_for_function(
        f"() => document.querySelectorAll('.react-flow__node').length >= {boxes + 1}",
        timeout=60_000)
    opened = time.perf_counter() - t0
    page.wait_for_timeout(1500)  # let the first layout settle before timing frames
    canvas = page.get_by_test_id("canvas").bounding_box()
    assert canvas
    rect = [canvas["x"], canvas["y"], canvas["width"], canvas["height"]]

    def stroke(spot: str, dx: float, dy: float) -> Callable[[], None]:
        def move() -> None:
            at = page.evaluate(spot, rect)
            assert at, f"no place to start a {spot[:40]!r} gesture"
            x, y = at
            page.mouse.move(x, y)
            page.mouse.down()
            for i in range(61):  # out and back, so the view ends where it began
                k = min(i, 60 - i)
                page.mouse.move(x + k * dx, y + k * dy)
                page.wait_for_timeout(16)
            page.mouse.up()
        return move

    def fit() -> None:
        page.get_by_role("button", name="fit view").click()
        page.wait_for_timeout(400)

    out: dict[str, float] = {"open_s": opened}
    zoom_in = page.get_by_role("button", name="zoom in")
    for zoom in ("fit", "1"):
        fit()
        if zoom == "1":
            for _ in range(12):  # to about zoom 1 (each click zooms by 1.2)
                if zoom_in.is_enabled():
                    zoom_in.click()
                    page.wait_for_timeout(30)
            page.wait_for_timeout(500)
        for gesture, spot, (dx, dy) in (("pan", EMPTY_SPOT, (-12, -6)),
                                        ("drag", BOX_SPOT, (8, 5))):
            times = frame_times(page, stroke(spot, dx, dy))
            for q in (50, 95):
                out[f"{gesture}_{zoom}_p{q}"] = times[min(len(times) - 1,
                                                          q * len(times) // 100)]
    return out


def frames_drawn(page: Page, seconds: float) -> tuple[float, float]:
    """Frames the 3D view drew a second over ``seconds``, drawing at every frame,
    and the milliseconds each took to draw (three.js's render call alone: the rest
    of a frame's time is the page's and the other processes')."""
    page.evaluate("() => { window.__roboflow3d.continuous = true; }")
    page.wait_for_timeout(300)
    probe = "() => [window.__roboflow3d.drawn, performance.now(), window.__roboflow3d.drawMs ?? 0]"
    before = page.evaluate(probe)
    page.wait_for_timeout(seconds * 1000)
    after = page.evaluate(probe)
    page.evaluate("() => { window.__roboflow3d.continuous = false; }")
    frames = after[0] - before[0]
    seconds_taken = (after[1] - before[1]) / 1000
    return float(frames / seconds_taken), float((after[2] - before[2]) / max(frames, 1))


def measure_3d(page: Page, url: str, speed: str = "fastest") -> dict[str, float]:
    """The 3D view's frames a second with the PR2 and 20 objects, idle and while
    the robot runs at ``speed`` (the editor's choice: fastest, real time), and the
    stream's frames applied a second while it runs."""
    page.goto(f"{url}/?program=blocks_into_box")
    page.wait_for_function("() => document.querySelectorAll('.react-flow__node').length >= 5")
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("scene").select_option("clutter")
    page.get_by_test_id("seed").fill(str(SEED_3D))
    if page.get_by_test_id("speed").count():  # (an older build has no choice: fastest)
        page.get_by_test_id("speed").select_option(label=speed)
    page.get_by_test_id("run").click()
    page.wait_for_selector("[data-testid=view3d-canvas][data-ready=true]", timeout=120_000)
    page.wait_for_function("() => window.__roboflow3d.scene.getObjectsByProperty('isMesh', true)"
                           ".filter((m) => m.userData.role === 'object').length === 20",
                           timeout=60_000)
    objects = 20
    idle, idle_ms = frames_drawn(page, 3.0)
    # (an older build counts no fresh frames apart: all of them then)
    counts = ("() => [window.__roboflow3d.applied, "
              "window.__roboflow3d.fresh ?? window.__roboflow3d.applied]")
    start = page.evaluate(counts)[1]
    page.get_by_test_id("continue").click()
    # the robot looks first and then moves: measure while it moves
    page.wait_for_function(f"() => ({counts})()[1] >= {start + 3}", timeout=60_000)
    applied, fresh = page.evaluate(counts)
    t0 = time.perf_counter()
    running, running_ms = frames_drawn(page, 2.0)
    applied_after, fresh_after = page.evaluate(counts)
    seconds = time.perf_counter() - t0
    streamed, moving = (applied_after - applied) / seconds, (fresh_after - fresh) / seconds
    still = page.get_by_test_id("pause").is_enabled()  # the run went on all along
    assert still, "the run ended before the measure did: use a longer one"
    page.get_by_test_id("pause").click()  # its simulator takes no more of the machine
    # paused, the state says what the robot perceived (the blocks and the box as
    # boxes, points and labels): drawn at every frame again, with them
    page.wait_for_function("() => window.__roboflow3d.scene.getObjectsByProperty("
                           "'type', 'LineSegments').length > 0", timeout=60_000)
    seen, seen_ms = frames_drawn(page, 3.0)
    calls = page.evaluate("() => window.__roboflow3d.renderer.info.render.calls")
    # a frame drawn to the end: the render call, then waiting for SwiftShader to
    # finish it (the frames above end when the render call does)
    finished = page.evaluate("""() => { const v = window.__roboflow3d;
        const gl = v.renderer.getContext(); v.continuous = false;
        const t0 = performance.now();
        for (let i = 0; i < 40; i++) { v.renderer.render(v.scene, v.camera); gl.finish(); }
        return (performance.now() - t0) / 40; }""")
    page.get_by_test_id("stop").click()
    return {"objects": objects, "idle_fps": idle, "running_fps": running,
            "idle_ms": idle_ms, "running_ms": running_ms, "streamed": streamed,
            "moving": moving, "seen_fps": seen, "seen_ms": seen_ms, "seen_calls": calls,
            "seen_finished_ms": finished}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--boxes", type=int, default=500)
    parser.add_argument("--editor", type=Path, help="another build of the editor to measure "
                        "(default: the one roboflow serve serves, web/dist)")
    parser.add_argument("--only-3d", action="store_true", help="measure the 3D view alone")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        programs = Path(tmp) / "programs"
        shutil.copytree(ROOT / "programs", programs)
        (programs / "big.json").write_text(json.dumps(big_program(args.boxes)))
        extra = ("--editor", str(args.editor)) if args.editor else ()
        with LocalServer(programs, *extra) as url, sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=[
                "--no-sandbox", "--disable-gpu", "--disable-background-networking"])
            page = browser.new_page(viewport={"width": 1500, "height": 920})
            if not args.only_3d:
                base = measure(page, url, "blocks_into_box", 4)
                big = measure(page, url, "big", args.boxes)
            views = {speed: measure_3d(page, url, speed) for speed in ("fastest", "real time")
                     } if args.only_3d or not args.editor else {}
            browser.close()
    if not args.only_3d:
        print_canvas(base, big, args.boxes)
    for speed, view in views.items():
        print_3d(view, speed)


def print_canvas(base: dict[str, float], big: dict[str, float], boxes: int) -> None:
    """The 500-box canvas's figures against the 4-box program's."""
    print(f"{'measure':34} {'4 boxes':>10} {f'{boxes} boxes':>10}  ratio")
    labels = {"open_s": "open (s)"}
    for zoom, where in (("fit", "all in view"), ("1", "zoom 1")):
        for gesture in ("pan", "drag"):
            for q in (50, 95):
                labels[f"{gesture}_{zoom}_p{q}"] = f"{gesture}, {where}, p{q} (ms)"
    for key, label in labels.items():
        ratio = big[key] / base[key] if base[key] else float("nan")
        print(f"{label:34} {base[key]:10.2f} {big[key]:10.2f}  {ratio:5.1f}")
    for zoom, where in (("fit", "all in view"), ("1", "zoom 1")):
        for gesture in ("pan", "drag"):
            p95 = big[f"{gesture}_{zoom}_p95"]
            print(f"{gesture} at {boxes} boxes, {where}: p95 frame {p95:.1f} ms, "
                  f"{'within' if p95 <= GOAL_MS + 0.5 else 'OVER'} the goal of {GOAL_MS:.0f} ms")


def print_3d(view: dict[str, float], speed: str) -> None:
    """The 3D view's frames a second, idle and while the robot runs."""
    n = int(view["objects"])
    for key, what in (("idle_fps", "idle"), ("running_fps", f"while the robot runs, {speed}"),
                      ("seen_fps", f"stopped, with what it perceived ({view['seen_calls']:.0f}"
                                   " draw calls a frame)")):
        fps = view[key]
        ms = view[key.replace("fps", "ms")]
        print(f"3D view, PR2 and {n} objects, {what}: {fps:.1f} frames/s "
              f"({ms:.1f} ms of drawing each), "
              f"{'within' if fps >= GOAL_FPS else 'UNDER'} the goal of {GOAL_FPS:.0f}")
    print(f"3D view, with what it perceived: {view['seen_finished_ms']:.1f} ms a frame drawn "
          f"to the end (the render call and SwiftShader's rasterizing)")
    print(f"3D view: {view['streamed']:.1f} frames/s of the robot applied while it runs "
          f"{speed}, "
          f"{view['moving']:.1f} of them fresh (the others repeat the last while it stands)")


if __name__ == "__main__":
    main()
