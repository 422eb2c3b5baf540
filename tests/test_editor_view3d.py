"""The editor's live 3D view (issue 20), in Chromium on SwiftShader's WebGL, with a
sim session on a real simulator: the PR2 is drawn from the simulator's URDF and
meshes; its joint angles, read back from the page's three.js scene, follow the
simulator's; a preview draws a translucent ghost and marks the predicted wire on
the canvas, and the step then records the prediction; in teaching, a click on a
block in 3D selects it as a click on the head camera image does."""

from __future__ import annotations

import math
import re
from typing import Any

import httpx
from editor_browser import SHOTS
from playwright.sync_api import Page, expect
from test_editor_criteria import teach_in
from test_editor_e2e import build_fig8a

PREDICTED = re.compile(r"\bpredicted\b")


def start_sim(page: Page, server: str, program: str, scene: str, seed: int,
              speed: str = "fastest") -> None:
    page.goto(f"{server}/?program={program}")
    expect(page.get_by_test_id("rf-text")).to_contain_text("main {")
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("scene").select_option(scene)
    page.get_by_test_id("seed").fill(str(seed))
    page.get_by_test_id("speed").select_option(label=speed)
    page.get_by_test_id("run").click()
    expect(page.get_by_test_id("view3d-canvas")).to_have_attribute("data-ready", "true",
                                                                    timeout=60_000)


def robot_joint(page: Page, name: str) -> float:
    value: float = page.evaluate(
        "(n) => window.__roboflow3d.robot.joints[n].angle", name)
    return value


def sessions(server: str) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = httpx.get(f"{server}/api/sessions").json()
    return out


def test_the_3d_view_draws_the_pr2_and_follows_the_simulator(page: Page, server: str) -> None:
    start_sim(page, server, "blocks_into_box", "blocks", 1)
    drawn = page.evaluate("""() => {
        const v = window.__roboflow3d; let meshes = 0;
        v.robot.traverse((o) => { if (o.isMesh) meshes++; });
        return {meshes, links: Object.keys(v.robot.links).length, fps: v.fps}; }""")
    assert drawn["meshes"] >= 15 and drawn["links"] > 50
    # three blocks, as boxes of the scene
    page.wait_for_function("() => window.__roboflow3d.scene.getObjectsByProperty"
                           "('isMesh', true).filter(m => m.userData.role === 'object')"
                           ".length === 3")
    sid = sessions(server)[0]["id"]
    page.get_by_test_id("step").click()  # look
    page.get_by_test_id("step").click()  # find: the arm moves
    expect(page.get_by_test_id("status")).to_contain_text("at main.", timeout=60_000)
    expect(page.get_by_test_id("trace-2")).to_be_visible(timeout=60_000)
    scene = httpx.get(f"{server}/api/sessions/{sid}/scene3d").json()
    for joint in ("r_shoulder_pan_joint", "r_elbow_flex_joint", "head_tilt_joint",
                  "torso_lift_joint"):
        want = scene["frame"]["joints"][scene["joints"].index(joint)]
        page.wait_for_function(
            "([n, w]) => Math.abs(window.__roboflow3d.robot.joints[n].angle - w) < 1e-3",
            arg=[joint, want], timeout=10_000)
    assert math.isclose(robot_joint(page, "base_x_joint"),
                        scene["frame"]["joints"][scene["joints"].index("base_x_joint")],
                        abs_tol=1e-3)
    # the views, and the head camera's inset
    for view in ("top", "head", "third"):
        page.get_by_test_id(f"view3d-{view}").click()
        expect(page.get_by_test_id(f"view3d-{view}")).to_have_class(re.compile(r"\bon\b"))
    expect(page.get_by_test_id("view3d-inset")).to_be_visible()


def test_a_run_at_the_real_robots_pace(page: Page, server: str) -> None:
    """The speed chosen before a run holds its session to it: real time, here."""
    start_sim(page, server, "blocks_into_box", "blocks", 1, speed="real time")
    expect(page.get_by_test_id("speed")).to_be_disabled()
    sid = sessions(server)[-1]["id"]
    state = httpx.get(f"{server}/api/sessions/{sid}").json()["state"]
    assert state["world"]["speed"] == 1


def test_a_preview_draws_a_ghost_and_marks_the_predicted_wire(page: Page, server: str) -> None:
    start_sim(page, server, "blocks_into_box", "blocks", 1)
    page.get_by_test_id("step").click()  # look: now at find, a Manipulate
    expect(page.get_by_test_id("status")).to_contain_text("main.find", timeout=60_000)
    before = robot_joint(page, "r_shoulder_lift_joint")
    page.get_by_test_id("preview").click()
    expect(page.get_by_test_id("view3d-ghost")).to_contain_text("find → success",
                                                                timeout=60_000)
    page.wait_for_timeout(1500)  # the ghost on its way, for the screenshot
    page.get_by_test_id("view3d").screenshot(path=str(SHOTS / "view3d.png"))
    ghost = page.evaluate("""() => { const g = window.__roboflow3d.ghost; let glass = 0;
        g.traverse((o) => { if (o.isMesh && o.material.transparent) glass++; });
        return {visible: g.visible, glass}; }""")
    assert ghost["visible"] and ghost["glass"] >= 15
    # the ghost's arm moves along the preview while the robot's stays where it is
    page.wait_for_function(
        "(b) => Math.abs(window.__roboflow3d.ghost.joints['r_shoulder_lift_joint'].angle - b)"
        " > 0.05", arg=before, timeout=10_000)
    assert abs(robot_joint(page, "r_shoulder_lift_joint") - before) < 1e-3
    expect(page.locator(".react-flow__edge.predicted")).to_have_count(1)
    expect(page.get_by_test_id("status")).to_contain_text("main.find")  # nothing ran
    page.get_by_test_id("step").click()
    expect(page.get_by_test_id("trace-2")).to_be_visible(timeout=60_000)
    expect(page.locator(".react-flow__edge.predicted")).to_have_count(0)
    sid = sessions(server)[-1]["id"]
    record = httpx.get(f"{server}/api/sessions/{sid}/trace").json()["records"][-1]
    assert record["predicted"] == record["outcome"] == "success"


def test_a_program_built_in_the_browser_previews_on_a_crowded_scene(
        page: Page, server: str) -> None:
    """Fig. 8(a) built box by box in the editor, never saved, run on the 20 blocks
    of clutter (a scene it was not built for): the preview of each of its first
    three operations says what the step then does."""
    build_fig8a(page, server)
    page.get_by_test_id("world").select_option("sim")
    page.get_by_test_id("scene").select_option("clutter")
    page.get_by_test_id("seed").fill("4")
    page.get_by_test_id("run").click()
    expect(page.get_by_test_id("view3d-canvas")).to_have_attribute("data-ready", "true",
                                                                    timeout=60_000)
    sid = sessions(server)[-1]["id"]
    for step, node in ((1, "look"), (2, "find"), (3, "look")):
        expect(page.get_by_test_id("status")).to_contain_text(f"main.{node}", timeout=120_000)
        page.get_by_test_id("preview").click()
        expect(page.get_by_test_id("view3d-ghost")).to_contain_text(f"{node} → ",
                                                                    timeout=120_000)
        said = page.get_by_test_id("view3d-ghost").inner_text().split("→ ")[-1].strip()
        page.get_by_test_id("step").click()
        expect(page.get_by_test_id(f"trace-{step}")).to_be_visible(timeout=120_000)
        record = httpx.get(f"{server}/api/sessions/{sid}/trace").json()["records"][-1]
        assert record["node"] == node and record["predicted"] == record["outcome"] == said, \
            record
        expect(page.get_by_test_id(f"adapted-{step}")).to_have_count(0)


def on_canvas(page: Page, point: list[float]) -> dict[str, float]:
    """Where a point of the place (x, y, z, z up) is drawn on the page."""
    at: dict[str, float] = page.evaluate("""(q) => { const v = window.__roboflow3d;
        v.world.updateMatrixWorld();
        const p = v.camera.position.clone().set(q[0], q[1], q[2])
          .applyMatrix4(v.world.matrixWorld).project(v.camera);
        const r = v.canvas.getBoundingClientRect();
        return {x: r.left + (p.x + 1) / 2 * r.width, y: r.top + (1 - p.y) / 2 * r.height}; }""",
                                          point)
    return at


def test_blocks_moved_by_hand_after_a_preview_make_the_step_say_it_adapted(
        page: Page, server: str) -> None:
    """The preview of find says success; the user then drags the three blocks off
    the table in 3D, the simulator puts them on the floor, and the step finds what
    the robot finds: its trace row says the program adapted."""
    start_sim(page, server, "blocks_into_box", "blocks", 1)
    page.get_by_test_id("step").click()  # look: now at find
    expect(page.get_by_test_id("status")).to_contain_text("main.find", timeout=60_000)
    page.get_by_test_id("preview").click()
    expect(page.get_by_test_id("view3d-ghost")).to_contain_text("find → success",
                                                                timeout=60_000)
    page.get_by_test_id("view3d-move").click()
    sid = sessions(server)[-1]["id"]
    for i, name in enumerate(("block1", "block2", "block3")):
        page.wait_for_function("(n) => window.__roboflow3d.screenOf(n) !== null", arg=name)
        start = page.evaluate("(n) => window.__roboflow3d.screenOf(n)", name)
        end = on_canvas(page, [0.1 + 0.12 * i, 0.75, 0.75])  # beside the table, at its height
        page.mouse.move(start["x"], start["y"])
        page.mouse.down()
        page.mouse.move((start["x"] + end["x"]) / 2, (start["y"] + end["y"]) / 2, steps=4)
        page.mouse.move(end["x"], end["y"], steps=4)
        page.mouse.up()
        expect(page.get_by_test_id("view3d-moved")).to_contain_text(f"{name} put at",
                                                                    timeout=30_000)
    place = httpx.get(f"{server}/api/sessions/{sid}/scene3d").json()
    blocks = [v for v in place["visuals"] if v["role"] == "object"]
    for v in blocks:  # on the floor now, beside the table
        pose = place["poses"][f"{v['body']}:{v['link']}"]
        assert pose[2] < 0.1 and pose[1] > 0.5, (v["name"], pose)
    # the 3D view draws them where the simulator has them
    page.wait_for_function("""(want) => want.every(([key, z]) => {
        const g = window.__roboflow3d.scene.getObjectByName(key);
        return g && Math.abs(g.position.z - z) < 0.01; })""",
                           arg=[[f"{v['body']}:{v['link']}",
                                 place["poses"][f"{v['body']}:{v['link']}"][2]] for v in blocks])
    page.get_by_test_id("view3d-move").click()
    page.get_by_test_id("step").click()  # find, where the robot saw the blocks
    expect(page.get_by_test_id("adapted-2")).to_contain_text("preview said success: adapted",
                                                             timeout=120_000)
    record = httpx.get(f"{server}/api/sessions/{sid}/trace").json()["records"][1]
    assert record["predicted"] == "success" and record["outcome"] != "success", record


def test_clicking_a_block_in_3d_selects_it_as_the_camera_does(page: Page, server: str) -> None:
    page.goto(server)
    teach_in(page, "blocks")
    expect(page.get_by_test_id("view3d-canvas")).to_have_attribute("data-ready", "true",
                                                                    timeout=60_000)
    # what the robot perceived, in 3D: each cluster's box, label and some of its
    # points, all the boxes one set of lines, all the points one cloud, all the
    # labels one mesh
    page.wait_for_function("() => window.__roboflow3d.scene.getObjectByName('perceived-points')")
    drawn = page.evaluate("""() => { const s = window.__roboflow3d.scene;
        const boxes = s.getObjectByName('perceived-boxes');
        const points = s.getObjectByName('perceived-points');
        const labels = s.getObjectByName('perceived-labels');
        return {names: boxes.userData.names, lines: boxes.geometry.attributes.position.count,
                points: points.userData.ranges.block1[1],
                cloud: points.geometry.attributes.position.count,
                labels: labels.userData.labels, quads: labels.geometry.index.count / 6}; }""")
    n = len(drawn["names"])
    assert "block1" in drawn["names"] and drawn["lines"] == 24 * n, drawn
    assert drawn["points"] >= 20 and drawn["cloud"] >= 20 * n, drawn
    assert "block1" in [t.split(" ")[0] for t in drawn["labels"]], drawn
    assert drawn["quads"] == n == len(drawn["labels"]), drawn
    page.get_by_test_id("view3d-canvas").scroll_into_view_if_needed()
    page.evaluate("""() => { const v = window.__roboflow3d;  // close, over the table
        v.camera.position.set(0.25, 1.35, 0.55); v.controls.target.set(0.8, 0.74, 0);
        v.controls.update(); v.invalidate(); }""")
    page.wait_for_timeout(300)
    page.get_by_test_id("view3d").screenshot(path=str(SHOTS / "view3d-perceived.png"))
    page.get_by_test_id("view3d-top").click()
    page.get_by_test_id("pick-object").click()
    page.get_by_test_id("view3d-canvas").scroll_into_view_if_needed()
    page.wait_for_timeout(300)  # the top view's camera has moved
    at = page.evaluate("""() => { const v = window.__roboflow3d;
        for (const name of ['block1', 'block2', 'block3']) {  // one not under the inset
            const p = v.screenOf(name);
            if (p && document.elementFromPoint(p.x, p.y) === v.canvas) return p; }
        return null; }""")
    assert at is not None
    hit = page.evaluate("(a) => window.__roboflow3d.pick(a.x, a.y)", at)
    assert hit["role"] == "object" and 0 <= hit["u"] <= 320 and 0 <= hit["v"] <= 240
    page.mouse.click(at["x"], at["y"])
    draft = page.get_by_test_id("detect-draft")
    expect(draft).to_be_visible(timeout=30_000)
    expect(draft).to_contain_text("box")
    found = page.locator(".detection.found")
    expect(found).to_have_count(1, timeout=30_000)
    # the one picked is the detection at that point of the head camera's image
    name = (found.get_attribute("data-testid") or "").removeprefix("detection-")
    sid = sessions(server)[-1]["id"]
    seen = httpx.get(f"{server}/api/sessions/{sid}").json()["state"]["world"]["detections"]
    u0, v0, u1, v1 = next(d["bbox"] for d in seen if d["name"] == name)
    assert u0 - 3 <= hit["u"] <= u1 + 3 and v0 - 3 <= hit["v"] <= v1 + 3, (hit, name)
