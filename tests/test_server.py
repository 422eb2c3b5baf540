"""The server through its HTTP API: programs and history, library, validation,
debugging sessions (dry and sim), events, errors, limits and the token."""

from __future__ import annotations

import json
import os
import re
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from conftest import PROGRAMS, doc, problem, serve, start
from roboflow.lang import parse
from roboflow.worlds.sim.scene import concrete, load_scene

CALLS = """
main { go -> Call(sub, ok, ko) ok -> Success ko -> Failure }
sub {
  look -> Op(LookAt(pose="table"), [nav])
  nav  -> Op(Navigate(location="start"), [yes, no])
  yes  -> Success
  no   -> Failure
}
"""


@pytest.fixture
def client(programs: Path) -> Iterator[TestClient]:
    with serve(programs, max_body=200_000) as c:
        yield c


# -- programs -------------------------------------------------------------------------


def test_list_and_read_programs(client: TestClient) -> None:
    shipped = sorted(p.stem for p in PROGRAMS.glob("*.json"))
    assert [p["name"] for p in client.get("/api/programs").json()] == shipped
    r = client.get("/api/programs/blocks_into_box")
    assert r.status_code == 200 and r.headers["ETag"] == r.json()["etag"]
    assert r.json()["valid"] is True and r.json()["program"]["graphs"][0]["id"] == "main"
    assert client.get("/api/programs/blocks_into_box/rf").text.startswith("main {")
    problem(client.get("/api/programs/nothing"), 404)


def test_a_program_names_the_scenes_its_scenarios_run_in(client: TestClient,
                                                         programs: Path) -> None:
    """From scenarios/NAME.json beside the programs: its scenes in order, once each,
    only the shipped ones; none without a file, or with one that cannot be read."""
    def scenes(name: str) -> list[str]:
        return list(client.get(f"/api/programs/{name}").json()["scenes"])

    assert scenes("stack_cups") == ["stack_cups", "stack_cups_late"]
    assert scenes("navigate_with_recovery")[:2] == ["corridor", "corridor_blocked"]
    client.put("/api/programs/calls", json=doc(CALLS))
    assert scenes("calls") == []
    (programs / "scenarios" / "calls.json").write_text('{"scenarios": [{"name": "x"}]}')
    assert scenes("calls") == []  # no scene given: not a scenarios file
    (programs / "scenarios" / "calls.json").write_text(json.dumps({"scenarios": [
        {"name": "own", "scene": "my_place.json", "seed": 0},
        {"name": "shipped", "scene": "drawer", "seed": 1}]}))
    assert scenes("calls") == ["drawer"]


def test_save_keeps_every_version_and_checks_etags(client: TestClient) -> None:
    first = client.put("/api/programs/calls", json=doc(CALLS))
    assert first.status_code == 201 and first.json()["valid"] is True
    etag = first.headers["ETag"]
    changed = doc(CALLS.replace('pose="table"', "pan=0.1, tilt=0.2"))
    second = client.put("/api/programs/calls", json=changed, headers={"If-Match": etag})
    assert second.status_code == 200 and second.json()["version"] == 2
    stale = client.put("/api/programs/calls", json=doc(CALLS), headers={"If-Match": etag})
    assert "changed by someone else" in problem(stale, 412)["detail"]
    assert client.get("/api/programs/calls").json()["etag"] == second.json()["etag"]
    versions = client.get("/api/history/calls").json()
    assert [v["version"] for v in versions] == [1, 2] and versions[-1]["current"]
    old = client.get("/api/history/calls/1").json()
    assert old["program"]["graphs"] == first.json()["program"]["graphs"]
    restored = client.post("/api/history/calls/1/restore")
    assert restored.json()["version"] == 3
    assert restored.json()["program"]["graphs"] == first.json()["program"]["graphs"]
    problem(client.put("/api/programs/calls", json=doc(CALLS),
                       headers={"If-None-Match": "*"}), 409)


def test_drafts_with_problems_are_saved_and_report_them(client: TestClient) -> None:
    r = client.put("/api/programs/draft", json=doc("main { a -> Op(Navigate(location=\"x\"), "
                                                   "[b]) b -> Success }"))
    assert r.status_code == 201 and r.json()["valid"] is False
    assert [p["code"] for p in r.json()["problems"]] == ["E006"]
    assert client.get("/api/programs/draft").status_code == 200


def test_malformed_programs_are_refused_with_e000(client: TestClient) -> None:
    body = problem(client.put("/api/programs/bad", json={"graphs": [{"id": "1x"}]}), 422)
    assert body["code"] == "E000" and body["problems"][0]["code"] == "E000"
    problem(client.put("/api/programs/bad", content=b"{not json",
                       headers={"content-type": "application/json"}), 422)
    assert client.get("/api/programs/bad").status_code == 404


def test_delete_keeps_the_last_version_in_history(client: TestClient, programs: Path) -> None:
    client.put("/api/programs/calls", json=doc(CALLS))
    assert client.delete("/api/programs/calls").status_code == 204
    problem(client.get("/api/programs/calls"), 404)
    assert (programs / ".history" / "calls" / "1.json").is_file()


@pytest.mark.parametrize("name", ["..", ".hidden", "a" * 65, "1abc", "a-b", "%2e%2e%2fetc"])
def test_bad_names_are_refused(client: TestClient, name: str) -> None:
    r = client.put(f"/api/programs/{name}", json=doc(CALLS))
    assert r.status_code in (404, 405, 422), r.text
    assert r.headers["content-type"].startswith("application/problem+json")


def test_traversal_never_leaves_the_store(client: TestClient, programs: Path) -> None:
    r = client.get("/api/programs/..%2F..%2Fetc%2Fpasswd")
    assert r.status_code in (400, 404)
    assert not (programs.parent / "etc").exists()


def test_oversize_bodies_get_413(client: TestClient) -> None:
    big = {"graphs": [], "metadata": {"pad": "x" * 300_000}}
    problem(client.put("/api/programs/big", json=big), 413)


def test_concurrent_saves_keep_every_version(client: TestClient) -> None:
    client.put("/api/programs/busy", json=doc(CALLS))
    errors: list[int] = []

    def save(i: int) -> None:
        body = doc(CALLS)
        body["metadata"] = {"writer": i}
        r = client.put("/api/programs/busy", json=body)
        if r.status_code != 200:
            errors.append(r.status_code)

    threads = [threading.Thread(target=save, args=(i,)) for i in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    versions = client.get("/api/history/busy").json()
    assert len(versions) == 17
    writers = {client.get(f"/api/history/busy/{v['version']}").json()["program"]
               ["metadata"].get("writer") for v in versions}
    assert writers == {None, *range(16)}


# -- language routes and library ------------------------------------------------------


def test_registry_validate_convert_and_scenes(client: TestClient) -> None:
    reg = client.get("/api/registry").json()
    ops = {o["name"]: o for o in reg["operations"]}
    assert ops["Manipulate"]["outcomes"] == ["success", "not_found", "unreachable", "failed"]
    assert "similarity" in ops["Manipulate"]["params_schema"]["properties"]
    assert reg["library"]["actions"] == sorted(
        p.stem for p in (PROGRAMS / "library" / "actions").glob("*.json"))
    assert "block_into_box" in reg["library"]["actions"]
    v = client.post("/api/validate", json={"rf": "main { s -> Success }"}).json()
    assert v["valid"] is False and v["problems"][0]["code"] == "E005"
    v = client.post("/api/validate", json={"rf": "main {"}).json()
    assert v["problems"][0]["code"] == "E000"
    conv = client.post("/api/convert", json={"rf": CALLS}).json()
    assert conv["program"]["graphs"][1]["id"] == "sub"
    back = client.post("/api/convert", json={"program": conv["program"]}).json()
    assert parse(back["rf"]) == parse(CALLS)
    problem(client.post("/api/convert", json={"rf": CALLS, "program": {}}), 422)
    assert "blocks" in {s["name"] for s in client.get("/api/scenes").json()}


def test_library_read_and_write(client: TestClient, programs: Path) -> None:
    lib = client.get("/api/library").json()
    assert "block_into_box" in lib["actions"] and "table" in lib["head_poses"]
    r = client.put("/api/library/locations/door", json={"x": 1.0, "y": 2.0, "yaw": 0.5})
    assert r.status_code == 200 and r.json()["name"] == "door"
    assert (programs / "library" / "locations" / "door.json").is_file()
    assert client.get("/api/library/locations/door").json()["y"] == 2.0
    problem(client.put("/api/library/head_poses/up", json={"pan": "left"}), 422)
    problem(client.get("/api/library/actions/nope"), 404)
    problem(client.get("/api/library/gadgets"), 422)


# -- dry sessions -------------------------------------------------------------------------


def test_stepping_a_dry_session(client: TestClient) -> None:
    client.put("/api/programs/calls", json=doc(CALLS))
    s = start(client, program="calls")
    sid = s["id"]
    assert (s["state"]["graph"], s["state"]["node"], s["state"]["steps"]) == ("main", "go", 0)
    st = client.post(f"/api/sessions/{sid}/step").json()["state"]
    assert (st["graph"], st["node"]) == ("sub", "look")
    assert [f["graph"] for f in st["stack"]] == ["sub", "main"]
    assert st["stack"][0] == {"graph": "sub", "on_success": "ok", "on_failure": "ko",
                              "variables": []}
    st = client.post(f"/api/sessions/{sid}/step_out").json()["state"]
    assert (st["graph"], st["node"], st["steps"]) == ("main", "ok", 4)
    st = client.post(f"/api/sessions/{sid}/step").json()["state"]
    assert st["result"] == {"result": "success", "steps": 5}
    problem(client.post(f"/api/sessions/{sid}/step"), 409)
    st = client.post(f"/api/sessions/{sid}/restart").json()["state"]
    assert st["steps"] == 0
    st = client.post(f"/api/sessions/{sid}/step_over").json()["state"]
    assert (st["graph"], st["node"], st["steps"]) == ("main", "ok", 4)


def test_breakpoints_forced_outcomes_and_rewind(client: TestClient) -> None:
    client.put("/api/programs/calls", json=doc(CALLS))
    sid = start(client, program="calls", breakpoints=[{"graph": "sub", "node": "nav"}])["id"]
    client.post(f"/api/sessions/{sid}/continue")
    st = wait_idle(client, sid)
    assert (st["graph"], st["node"], st["steps"]) == ("sub", "nav", 2)
    r = client.post(f"/api/sessions/{sid}/force",
                    json={"graph": "sub", "node": "nav", "outcome": "failed"})
    assert r.json()["state"]["forced"] == [{"graph": "sub", "node": "nav", "outcome": "failed"}]
    problem(client.post(f"/api/sessions/{sid}/force",
                        json={"graph": "sub", "node": "nav", "outcome": "exploded"}), 409)
    before = client.get(f"/api/sessions/{sid}").json()["state"]
    client.post(f"/api/sessions/{sid}/continue")
    st = wait_idle(client, sid)
    assert st["result"]["result"] == "failure"
    trace = client.get(f"/api/sessions/{sid}/trace").json()["records"]
    assert trace[2]["outcome"] == "failed" and trace[2]["forced"] is True
    st = client.post(f"/api/sessions/{sid}/rewind", json={"step": 2}).json()["state"]
    assert {k: v for k, v in st.items() if k != "forced"} == \
        {k: v for k, v in before.items() if k != "forced"}
    again = client.get(f"/api/sessions/{sid}/trace").json()["records"]
    assert [strip(r) for r in again] == [strip(r) for r in trace[:2]]
    problem(client.post(f"/api/sessions/{sid}/rewind", json={"step": 99}), 409)
    client.delete(f"/api/sessions/{sid}/breakpoints/sub/nav")
    client.post(f"/api/sessions/{sid}/continue")
    assert wait_idle(client, sid)["result"]["result"] == "success"


def strip(record: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in record.items() if k not in ("wall_time",)}


def wait_idle(client: TestClient, sid: str, timeout: float = 60) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = client.get(f"/api/sessions/{sid}").json()["state"]
        if not st["running"]:
            return dict(st)
        time.sleep(0.02)
    raise AssertionError("the session did not stop")


def test_pause_interrupts_a_long_continue(client: TestClient) -> None:
    sid = start(client, program="blocks_into_box", max_steps=1_000_000)["id"]
    r = client.post(f"/api/sessions/{sid}/continue")
    assert r.status_code == 202
    time.sleep(0.2)
    assert client.get("/api/programs").status_code == 200  # other requests go on meanwhile
    st = client.post(f"/api/sessions/{sid}/pause").json()["state"]
    assert not st["running"] and st["result"] is None and 0 < st["steps"] < 1_000_000


def test_trace_paging_filtering_and_download(client: TestClient) -> None:
    sid = start(client, program="blocks_into_box",
                world={"kind": "dry", "outcomes": {"main.find": ["success", "not_found"]}})["id"]
    client.post(f"/api/sessions/{sid}/continue")
    wait_idle(client, sid)
    page = client.get(f"/api/sessions/{sid}/trace?offset=1&limit=2").json()
    assert page["total"] == 5 and [r["step"] for r in page["records"]] == [2, 3]
    finds = client.get(f"/api/sessions/{sid}/trace?node=find").json()["records"]
    assert [r["outcome"] for r in finds] == ["success", "not_found"]
    assert client.get(f"/api/sessions/{sid}/trace?rule=success").json()["total"] == 1
    lines = client.get(f"/api/sessions/{sid}/trace.jsonl").text.splitlines()
    first = json.loads(lines[0])
    assert list(first)[:6] == ["step", "graph", "node", "rule", "outcome", "depth"]
    assert "wall_time" in first
    assert json.loads(lines[-1]) == {"result": "success", "steps": 5}


def test_session_errors(client: TestClient) -> None:
    problem(client.get("/api/sessions/nope"), 404)
    problem(client.post("/api/sessions/nope/step"), 404)
    body = problem(client.post("/api/sessions", json={
        "inline": doc("main { s -> Success }"), "world": {"kind": "dry"}}), 422)
    assert body["problems"][0]["code"] == "E005"
    problem(client.post("/api/sessions", json={"program": "blocks_into_box", "world": {
        "kind": "dry", "outcomes": {"main.find": ["exploded"]}}}), 422)
    problem(client.post("/api/sessions", json={"program": "zzz", "world": {"kind": "dry"}}), 404)
    problem(client.post("/api/sessions", json={"world": {"kind": "moon"}}), 422)
    sid = start(client, program="blocks_into_box")["id"]
    problem(client.get(f"/api/sessions/{sid}/camera/head.png"), 409)
    problem(client.put(f"/api/sessions/{sid}/breakpoints/main/nowhere"), 409)
    assert client.delete(f"/api/sessions/{sid}").status_code == 204
    problem(client.get(f"/api/sessions/{sid}"), 404)


def test_session_limit(programs: Path) -> None:
    with serve(programs, max_sessions=2) as c:
        start(c, program="blocks_into_box")
        start(c, program="blocks_into_box")
        problem(c.post("/api/sessions", json={"program": "blocks_into_box",
                                             "world": {"kind": "dry"}}), 429)


def test_two_clients_watch_one_session(client: TestClient) -> None:
    sid = start(client, program="blocks_into_box")["id"]
    with client.websocket_connect(f"/api/sessions/{sid}/events") as a, \
            client.websocket_connect(f"/api/sessions/{sid}/events") as b:
        assert a.receive_json()["type"] == "state" and b.receive_json()["type"] == "state"
        client.post(f"/api/sessions/{sid}/step")
        for ws in (a, b):
            kinds = []
            while "steps" not in kinds:
                msg = ws.receive_json()
                kinds.append(msg["type"])
                if msg["type"] == "steps":
                    assert msg["records"][0]["node"] == "look"


# -- sim sessions ---------------------------------------------------------------------------


def test_sim_session_steps_rewinds_exactly_and_shows_the_camera(client: TestClient) -> None:
    s = start(client, program="blocks_into_box", world={"kind": "sim", "scene": "blocks",
                                                        "seed": 2})
    sid = s["id"]
    after_look = client.post(f"/api/sessions/{sid}/step").json()["state"]
    png = client.get(f"/api/sessions/{sid}/camera/head.png")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get(f"/api/sessions/{sid}/camera/overview.png?width=200&height=150"
                      ).status_code == 200
    after_find = client.post(f"/api/sessions/{sid}/step").json()["state"]
    assert after_find["world"]["sim_time"] > after_look["world"]["sim_time"]
    trace = client.get(f"/api/sessions/{sid}/trace").json()["records"]
    rewound = client.post(f"/api/sessions/{sid}/rewind", json={"step": 1}).json()["state"]
    assert rewound == after_look
    again = client.post(f"/api/sessions/{sid}/step").json()["state"]
    assert again == after_find
    assert [strip(r) for r in client.get(f"/api/sessions/{sid}/trace").json()["records"]] == \
        [strip(r) for r in trace]


def test_sim_sessions_default_to_the_servers_scene(client: TestClient) -> None:
    scenes = client.get("/api/scenes").json()
    assert [s["name"] for s in scenes if s["default"]] == ["blocks"]
    s = start(client, program="blocks_into_box", world={"kind": "sim"})
    x, y, yaw = concrete(load_scene("blocks"), 0).robot.pose  # seed 0's start
    assert s["state"]["world"]["base"] == pytest.approx({"x": x, "y": y, "yaw": yaw}, abs=2e-3)
    problem(client.post("/api/sessions", json={"program": "blocks_into_box", "world": {
        "kind": "sim", "scene": "../../etc/passwd"}}), 422)
    problem(client.post("/api/sessions", json={"program": "blocks_into_box", "world": {
        "kind": "sim", "scene": "moon"}}), 422)
    problem(client.post("/api/sessions", json={"program": "blocks_into_box", "world": {
        "kind": "sim", "perception_noise": "loud"}}), 422)
    quiet = start(client, program="blocks_into_box",
                  world={"kind": "sim", "perception_noise": "none"})
    assert quiet["state"]["world"]["base"] == s["state"]["world"]["base"]  # noise or none


def test_a_crashed_simulator_leaves_other_sessions_working(client: TestClient) -> None:
    world = {"kind": "sim", "scene": "blocks", "seed": 1}
    doomed = start(client, program="blocks_into_box", world=world)["id"]
    other = start(client, program="blocks_into_box", world=world)["id"]
    entry = client.app.state.sessions.get(doomed)  # type: ignore[attr-defined]
    os.kill(entry.session.pid, signal.SIGKILL)
    r = client.post(f"/api/sessions/{doomed}/step")
    assert "ended unexpectedly" in problem(r, 409)["detail"]
    assert client.post(f"/api/sessions/{other}/step").json()["state"]["steps"] == 1
    assert client.get("/api/health").status_code == 200


def test_a_crash_seen_first_by_a_broken_pipe_says_the_same(client: TestClient) -> None:
    """When the command is sent before the reader has seen the process end, the pipe
    breaks: the answer is the same as when the reader saw it first (it was a race)."""
    world = {"kind": "sim", "scene": "blocks", "seed": 1}
    doomed = start(client, program="blocks_into_box", world=world)["id"]
    session = client.app.state.sessions.get(doomed).session  # type: ignore[attr-defined]

    real = session._conn

    class Broken:  # the pipe as the sender finds it; the reader still reads the real one
        def send(self, message: object) -> None:
            raise BrokenPipeError

        def recv(self) -> object:
            return real.recv()

    session._conn = Broken()
    os.kill(session.pid, signal.SIGKILL)
    r = client.post(f"/api/sessions/{doomed}/step")
    assert "ended unexpectedly (exit code -9)" in problem(r, 409)["detail"]


# -- security -------------------------------------------------------------------------------


def test_token_is_checked_on_http_and_websocket(programs: Path) -> None:
    with serve(programs, token="s3cret") as c:
        problem(c.get("/api/programs"), 401)
        assert c.get("/api/programs", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        problem(c.get("/api/programs", headers={"Authorization": "Bearer wrong"}), 401)
        assert c.get("/api/programs?token=s3cret").status_code == 200
        from starlette.websockets import WebSocketDisconnect

        with pytest.raises(WebSocketDisconnect) as refused, \
                c.websocket_connect("/api/sessions/x/events") as ws:
            ws.receive_json()
        assert refused.value.code == 4401


def test_cors_is_off_unless_configured(client: TestClient, programs: Path) -> None:
    r = client.get("/api/health", headers={"Origin": "http://evil.example"})
    assert "access-control-allow-origin" not in r.headers
    with serve(programs, cors_origins=("http://ok.example",)) as c:
        r = c.get("/api/health", headers={"Origin": "http://ok.example"})
        assert r.headers["access-control-allow-origin"] == "http://ok.example"


def test_every_route_is_in_the_openapi_document(client: TestClient) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    for path in ("/api/programs", "/api/programs/{name}", "/api/validate", "/api/registry",
                 "/api/library/{kind}/{name}", "/api/convert", "/api/sessions",
                 "/api/sessions/{sid}/step", "/api/sessions/{sid}/rewind",
                 "/api/sessions/{sid}/trace", "/api/sessions/{sid}/camera/{view}.png"):
        assert path in paths


def test_teaching_over_the_api(client: TestClient, programs: Path) -> None:
    sid = start(client, world={"kind": "sim", "scene": "blocks", "seed": 1})["id"]
    problem(client.post(f"/api/sessions/{sid}/step"), 409)  # no program to run
    client.post(f"/api/sessions/{sid}/teach/set_recording", json={"on": True})
    looked = client.post(f"/api/sessions/{sid}/teach/look_at_pixel", json={"u": 160, "v": 200})
    assert looked.status_code == 200, looked.text
    assert client.post(f"/api/sessions/{sid}/teach/save_head_pose",
                       json={"name": "low"}).json()["result"]["name"] == "low"
    driven = client.post(f"/api/sessions/{sid}/teach/drive", json={"forward": -1.0}).json()
    assert driven["result"]["x"] < -0.05
    client.post(f"/api/sessions/{sid}/teach/save_location", json={"name": "back"})
    assert (programs / "library" / "head_poses" / "low.json").is_file()
    assert "back" in client.get("/api/registry").json()["library"]["locations"]
    problem(client.post(f"/api/sessions/{sid}/teach/jog_arm", json={"dx": 0.01}), 409)
    problem(client.post(f"/api/sessions/{sid}/teach/explode", json={}), 404)
    problem(client.post(f"/api/sessions/{sid}/teach/drive", json={"speed": 3}), 422)
    made = client.post(f"/api/sessions/{sid}/teach_program", json={"name": "taught"}).json()
    assert [n["id"] for n in made["program"]["graphs"][0]["nodes"]] == ["s1", "s2", "done",
                                                                          "fail"]
    assert client.get("/api/programs/taught").json()["valid"] is True


# -- checking over every outcome (issue 19) --------------------------------------------------

DRAWER = "after Manipulate(open_drawer)=success eventually Manipulate(close_drawer) before end"


def test_verify_checks_a_program_and_its_counterexample_replays_in_a_session(
        client: TestClient) -> None:
    ok = client.post("/api/verify", json={"program": "put_block_in_drawer"})
    assert ok.status_code == 200, ok.text
    report = ok.json()
    assert report["holds"] is True and report["states"] > 10
    assert [v["property"] for v in report["verdicts"] if v["check"] == "property"] == \
        json.loads((PROGRAMS / "put_block_in_drawer.json").read_text())["metadata"]["properties"]
    mutated = json.loads((PROGRAMS / "put_block_in_drawer.json").read_text())
    move = next(n for n in mutated["graphs"][0]["nodes"] if n["id"] == "move")
    move["next"] = ["done", "close_anyway", "close_anyway", "close"]  # skips the close
    bad = client.post("/api/verify", json={"inline": mutated, "properties": [DRAWER],
                                           "checks": False}).json()
    assert bad["holds"] is False
    [v] = bad["violations"]
    assert v["check"] == "property" and v["property"] == DRAWER and v["result"] == "success"
    assert v["path"][-1] == {"graph": "main", "node": "done", "kind": "Success", "outcome": None}
    # the counterexample in a dry session: the same steps, and no close
    s = start(client, inline=mutated, world={"kind": "dry", "outcomes": v["outcomes"]})
    client.post(f"/api/sessions/{s['id']}/continue")
    end = wait_idle(client, s["id"])
    assert end["result"]["result"] == "success"
    trace = client.get(f"/api/sessions/{s['id']}/trace").json()["records"]
    stepped = [(r["graph"], r["node"], r.get("outcome")) for r in trace]
    assert stepped[:len(v["path"])] == [(p["graph"], p["node"], p["outcome"]) for p in v["path"]]
    assert not any(r["graph"] == "drawer_close" for r in trace)
    # bad input: a clear 422 that says what to fix
    assert "is not a property" in problem(client.post("/api/verify", json={
        "program": "put_block_in_drawer", "properties": ["sometimes Manipulate(x)"]}),
        422)["detail"]
    assert "exactly one of" in problem(client.post("/api/verify", json={}), 422)["detail"]
    problem(client.post("/api/verify", json={"program": "nothing"}), 404)
    problem(client.post("/api/verify", json={"program": "put_block_in_drawer",
                                             "max_states": 10**9}), 422)


def test_a_sim_session_follows_outcomes_with_the_robot_performing_each_op(
        client: TestClient) -> None:
    """A counterexample tried on the simulated robot: each Op is performed, then takes
    the script's outcome; the trace says so, and where the robot's own differed."""
    s = start(client, program="blocks_into_box", world={
        "kind": "sim", "scene": "blocks", "seed": 2, "outcomes": {"main.find": ["not_found"]}})
    sid = s["id"]
    client.post(f"/api/sessions/{sid}/step")  # look
    before = client.get(f"/api/sessions/{sid}").json()["state"]["world"]["sim_time"]
    after = client.post(f"/api/sessions/{sid}/step").json()["state"]
    assert after["node"] == "done"  # the script's branch, whatever the robot did
    assert after["world"]["sim_time"] > before + 1.0  # the robot really tried
    find = client.get(f"/api/sessions/{sid}/trace").json()["records"][-1]
    assert find["node"] == "find" and find["outcome"] == "not_found" and find["followed"]
    assert find.get("actual", "not_found") in ("success", "unreachable", "failed")
    assert "names no Op node" in problem(client.post("/api/sessions", json={
        "program": "blocks_into_box", "world": {"kind": "sim", "outcomes": {"main.x": ["y"]}}}),
        422)["detail"]


# -- the 3D view (issue 20) -------------------------------------------------------------------


def test_the_robot_model_and_its_meshes_are_served(client: TestClient) -> None:
    urdf = client.get("/api/robot/pr2.urdf")
    assert urdf.status_code == 200 and "<robot" in urdf.text
    meshes = sorted(set(re.findall(r'filename="(meshes/[^"]+)"', urdf.text)))
    assert len(meshes) >= 10 and not re.search(r'filename="/', urdf.text)
    stl = client.get(f"/api/robot/{meshes[0]}")
    assert stl.status_code == 200 and len(stl.content) > 84  # an STL's header and count
    problem(client.get("/api/robot/meshes/../../../../etc/passwd"), 404)
    problem(client.get("/api/robot/meshes/pr2_description/urdf/pr2.urdf"), 404)


def test_a_sim_session_shows_its_place_previews_and_streams_frames(client: TestClient) -> None:
    s = start(client, program="blocks_into_box", world={"kind": "sim", "scene": "blocks",
                                                        "seed": 1})
    sid = s["id"]
    scene = client.get(f"/api/sessions/{sid}/scene3d").json()
    blocks = [v for v in scene["visuals"] if v["role"] == "object"]
    assert len(blocks) == 3 and all(v["geometry"] == "box" for v in blocks)
    assert len(scene["frame"]["joints"]) == len(scene["joints"]) > 20
    assert {f"{v['body']}:-1" for v in blocks} <= set(scene["moving"])
    look = client.post(f"/api/sessions/{sid}/preview", json={}).json()
    assert (look["node"], look["outcome"], look["step"]) == ("look", "success", 1)
    assert client.get(f"/api/sessions/{sid}").json()["state"]["steps"] == 0
    with client.websocket_connect(f"/api/sessions/{sid}/events") as ws:
        assert ws.receive_json()["type"] == "state"
        client.post(f"/api/sessions/{sid}/step")
        kinds: list[str] = []
        while "pose" not in kinds or "steps" not in kinds:
            kinds.append(ws.receive_json()["type"])
    find = client.post(f"/api/sessions/{sid}/preview", json={"scope": "op"}).json()
    assert find["outcome"] == "success" and find["sim_seconds"] > 1 and len(find["frames"]) > 30
    arm = scene["joints"].index("r_shoulder_pan_joint")
    assert len({f["joints"][arm] for f in find["frames"]}) > 10  # the arm moves in it
    x, y, yaw = find["base_path"][0]  # the base stays where it is for a Manipulate
    assert len(find["base_path"]) <= 3 and abs(x - s["state"]["world"]["base"]["x"]) < 0.01
    problem(client.post(f"/api/sessions/{sid}/preview", json={"scope": "call"}), 409)
    problem(client.post(f"/api/sessions/{sid}/preview", json={"scope": "all"}), 422)
    step = client.post(f"/api/sessions/{sid}/step").json()
    assert step["state"]["steps"] == 2
    record = client.get(f"/api/sessions/{sid}/trace").json()["records"][-1]
    assert record["predicted"] == record["outcome"] == "success"
    dry = start(client, program="blocks_into_box")
    problem(client.post(f"/api/sessions/{dry['id']}/preview", json={}), 409)
    problem(client.get(f"/api/sessions/{dry['id']}/scene3d"), 409)


def test_an_object_put_elsewhere_by_hand_moves_in_the_simulator(client: TestClient) -> None:
    """POST put moves an object as a person would: it falls and rests where the
    simulator has it; what is not a movable object (a fixed one too), or not on
    the floor, is a 422 that names what to do; the robot's perception stays as it
    was."""
    sid = start(client, program="blocks_into_box", world={"kind": "sim", "scene": "blocks",
                                                          "seed": 1})["id"]
    before = client.get(f"/api/sessions/{sid}").json()["state"]
    put = client.post(f"/api/sessions/{sid}/put", json={"object": "block2",
                                                        "position": [0.3, 1.0]})
    assert put.status_code == 200, put.text
    x, y, z = put.json()["position"]
    assert abs(x - 0.3) < 0.02 and abs(y - 1.0) < 0.02 and z < 0.05  # fell to the floor
    scene = client.get(f"/api/sessions/{sid}/scene3d").json()
    body = next(v for v in scene["visuals"] if v["name"] == "block2")
    assert abs(scene["poses"][f"{body['body']}:{body['link']}"][2] - z) < 1e-3
    after = client.get(f"/api/sessions/{sid}").json()["state"]
    assert after["steps"] == before["steps"] and after["world"].get("detections") == \
        before["world"].get("detections")
    assert "the table is fixed in place: move one of block1, block2, block3" in problem(
        client.post(f"/api/sessions/{sid}/put", json={"object": "table", "position": [0, 0]}),
        422)["detail"]
    assert "no object 'cup' here: move one of block1" in problem(client.post(
        f"/api/sessions/{sid}/put", json={"object": "cup", "position": [0, 0]}), 422)["detail"]
    assert "off the floor" in problem(client.post(
        f"/api/sessions/{sid}/put", json={"object": "block1", "position": [5, 0]}), 422)["detail"]
    problem(client.post(f"/api/sessions/{sid}/put", json={"object": "block1",
                                                          "position": [0.5]}), 422)
    assert "between the floor" in problem(client.post(
        f"/api/sessions/{sid}/put", json={"object": "block1", "position": [0.5, 0, -3]}),
        422)["detail"]
    assert "the box is fixed in place: move one of block1, block2, block3" in problem(
        client.post(f"/api/sessions/{sid}/put", json={"object": "box", "position": [0, 0]}),
        422)["detail"]
    dry = start(client, program="blocks_into_box")
    problem(client.post(f"/api/sessions/{dry['id']}/put",
                        json={"object": "block1", "position": [0, 0]}), 409)


def test_the_websocket_streams_frames_at_20_hz_during_a_manipulate(client: TestClient) -> None:
    """The pose messages a watcher of the session's WebSocket gets while a Manipulate
    (find, on blocks) runs: at least 20 a second of its wall time."""
    sid = start(client, program="blocks_into_box", world={"kind": "sim", "scene": "blocks",
                                                          "seed": 1})["id"]
    steps = client.post(f"/api/sessions/{sid}/step").json()["state"]["steps"]  # now at find
    got: list[float] = []
    with client.websocket_connect(f"/api/sessions/{sid}/events") as ws:
        assert ws.receive_json()["type"] == "state"
        took: list[float] = []

        def step() -> None:
            t0 = time.monotonic()
            client.post(f"/api/sessions/{sid}/step")
            took.append(time.monotonic() - t0)

        stepping = threading.Thread(target=step)
        stepping.start()
        while True:  # until the state that says the find was done: the POST's answer
            msg = ws.receive_json()  # may come before or after it
            if msg["type"] == "pose":
                got.append(time.monotonic())
            if msg["type"] == "state" and msg["data"].get("steps", 0) > steps:
                break
        stepping.join(60)
    assert took and took[0] > 0.5
    assert len(got) / took[0] >= 20, (len(got), took[0])
