"""The server and the CLI under bad input, hung simulators, many watchers and kills.

Each test reproduces one defect of the reliability and security probe (D1-D17
of issue 12) and checks that it is gone: names that would leave the library,
a stopped simulator stalling other sessions, values that cannot be stored,
unbounded teaching commands, WebSocket fan-out, the session limit, deep
recursion, trace memory, racing reads, odd tokens, foreign pages, chunked
bodies, 500s, killed saves, deleted programs' history, and CLI tracebacks.
"""

from __future__ import annotations

import asyncio
import gc
import http.client
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
import tracemalloc
import weakref
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import websockets
from fastapi.testclient import TestClient

from conftest import PROGRAMS, doc, problem, serve, start
from roboflow.debug import Session
from roboflow.lang import parse
from roboflow.names import InvalidName
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library, Location
from roboflow.server.errors import ApiError
from roboflow.server.local import LocalServer
from roboflow.server.sessions import SessionManager
from roboflow.server.settings import hosts_for
from roboflow.server.store import ProgramStore
from roboflow.worlds import DryWorld

LOOP = """
main {
  a -> Op(Navigate(location="start"), [a, s])
  s -> Success
}
"""  # the dry world answers success forever: a run as long as max_steps


@pytest.fixture
def client(programs: Path) -> Iterator[TestClient]:
    with serve(programs) as c:
        yield c


def sim_session(client: TestClient) -> str:
    return str(start(client, world={"kind": "sim", "scene": "blocks"})["id"])


# -- D1, D5: teaching names and bounds --------------------------------------------------

BAD_NAMES = ["../../drawer_open", "/tmp/roboflow_evil", "../actions/evil", "", "nodir/x",
             "a b", "x" * 65, "1st"]


def test_teaching_names_cannot_leave_the_library_and_commands_are_bounded(
        client: TestClient, programs: Path) -> None:
    before = (programs / "drawer_open.json").read_bytes()
    sid = sim_session(client)
    for name in BAD_NAMES:
        for command in ("save_location", "save_head_pose", "save_action", "replay"):
            body = problem(client.post(f"/api/sessions/{sid}/teach/{command}",
                                       json={"name": name}), 422)
            assert "1 to 64 letters, digits and _" in body["detail"], body
    assert (programs / "drawer_open.json").read_bytes() == before
    assert not Path("/tmp/roboflow_evil.json").exists()
    assert not (programs / "library" / "actions" / "evil.json").exists()
    # D5: a drive of a million seconds and a giant image are refused before they start
    assert "seconds" in problem(client.post(f"/api/sessions/{sid}/teach/drive",
                                            json={"seconds": 1e6}), 422)["detail"]
    assert "width" in problem(client.post(f"/api/sessions/{sid}/teach/look_at_pixel",
                                          json={"u": 5, "v": 5, "width": 12000,
                                                "height": 12000}), 422)["detail"]
    problem(client.post(f"/api/sessions/{sid}/teach/gripper", json={"open_": True}), 422)
    # nothing broke: the registry, the library and the session all still answer
    assert client.get("/api/registry").status_code == 200
    assert client.get("/api/library").status_code == 200
    assert "error" not in client.get(f"/api/sessions/{sid}").json()["state"]
    saved = client.post(f"/api/sessions/{sid}/teach/save_location", json={"name": "spot_2"})
    assert saved.status_code == 200, saved.text
    assert (programs / "library" / "locations" / "spot_2.json").is_file()
    problem(client.put("/api/library/locations/..evil", json={"x": 0, "y": 0}), 422)


def test_the_library_itself_refuses_a_name_that_is_not_one(tmp_path: Path) -> None:
    bad = Location.model_construct(name="../escaped", x=0.0, y=0.0, yaw=0.0)
    with pytest.raises(InvalidName, match="letters, digits and _"):
        Library().save(tmp_path / "library", bad)
    assert not (tmp_path / "escaped.json").exists()


def test_deleting_a_session_kills_a_simulator_still_driving(client: TestClient) -> None:
    sid = sim_session(client)
    session = client.app.state.sessions.get(sid).session  # type: ignore[attr-defined]
    pid = session.pid
    driving = threading.Thread(target=lambda: client.post(
        f"/api/sessions/{sid}/teach/drive", json={"forward": 1, "seconds": 5}))
    driving.start()
    time.sleep(0.5)
    assert client.delete(f"/api/sessions/{sid}").status_code == 204
    deadline = time.monotonic() + 5
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(pid), "the simulator process outlived its session"
    driving.join(timeout=10)


def _alive(pid: int | None) -> bool:
    if pid is None:
        return False
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


# -- D2: one hung simulator stalls no one else -------------------------------------------


def _workers(server_pid: int) -> list[int]:
    """The simulator processes a server started (multiprocessing spawn children)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        ppid = int(stat.split(") ")[1].split()[1])
        if ppid == server_pid and "spawn_main" in cmdline and "resource_tracker" not in cmdline:
            out.append(int(entry.name))
    return out


def test_a_stopped_simulator_stalls_no_other_session_and_is_killed(programs: Path) -> None:
    live = LocalServer(programs, "--sim-stall-timeout", "3")
    with live as url, httpx.Client(base_url=url, timeout=30) as c:
        sim = c.post("/api/sessions", json={"world": {"kind": "sim", "scene": "blocks"}})
        assert sim.status_code == 201, sim.text
        sid = sim.json()["id"]
        assert live.pid is not None
        (worker,) = _workers(live.pid)
        os.kill(worker, signal.SIGSTOP)
        try:
            stuck = [threading.Thread(target=lambda: httpx.get(
                f"{url}/api/sessions/{sid}/camera/head.png", timeout=30)) for _ in range(10)]
            for t in stuck:
                t.start()
            times = []
            for _ in range(20):
                t0 = time.perf_counter()
                assert c.get(f"/api/sessions/{sid}").status_code == 200  # from the mirror
                assert c.get("/api/sessions").status_code == 200
                dry = c.post("/api/sessions", json={"program": "blocks_into_box",
                                                    "world": {"kind": "dry"}}).json()["id"]
                assert c.post(f"/api/sessions/{dry}/step").status_code == 200
                assert c.delete(f"/api/sessions/{dry}").status_code == 204
                times.append(time.perf_counter() - t0)
            assert max(times) < 2.0, times  # before: hung past 15 s
            deadline = time.monotonic() + 10
            state: dict[str, Any] = {}
            while time.monotonic() < deadline:
                state = c.get(f"/api/sessions/{sid}").json()["state"]
                if "error" in state:
                    break
                time.sleep(0.2)
            assert "stopped answering" in state.get("error", ""), state
            assert not _alive(worker)
            for t in stuck:
                t.join(timeout=30)
            problem(c.post(f"/api/sessions/{sid}/step"), 409)
        finally:
            if _alive(worker):
                os.kill(worker, signal.SIGKILL)


# -- D3, D4: values that cannot be stored are refused before anything is written ----------


def nested(depth: int) -> Any:
    value: Any = 1
    for _ in range(depth):
        value = {"a": value}
    return value


@pytest.mark.parametrize("depth", [65, 300, 800])
def test_deep_nesting_is_refused_and_nothing_is_written(client: TestClient, programs: Path,
                                                        depth: int) -> None:
    body = doc("main { a -> Op(LookAt(pan=0.0, tilt=0.0), [s]) s -> Success }")
    body["metadata"] = nested(depth)
    text = json.dumps(body)
    r = client.put("/api/programs/deep", content=text,
                   headers={"Content-Type": "application/json"})
    assert "nested more than 64 levels" in problem(r, 422)["detail"]
    problem(client.get("/api/programs/deep"), 404)
    assert not (programs / "deep.json").exists()
    r = client.post("/api/validate", content=json.dumps({"program": body}),
                    headers={"Content-Type": "application/json"})
    problem(r, 422)


@pytest.mark.parametrize("number", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_numbers_json_cannot_hold_are_refused(client: TestClient, programs: Path,
                                              number: str) -> None:
    text = json.dumps(doc("main { a -> Op(LookAt(pan=0.0, tilt=0.0), [s]) s -> Success }"))
    text = text.replace('"pan": 0.0', f'"pan": {number}')
    assert number in text
    json_headers = {"Content-Type": "application/json"}
    problem(client.put("/api/programs/odd", content=text, headers=json_headers), 422)
    assert not (programs / "odd.json").exists()
    problem(client.post("/api/convert", content=f'{{"program": {text}}}',
                        headers=json_headers), 422)
    problem(client.post("/api/sessions", headers=json_headers,
                        content=f'{{"inline": {text}, "world": {{"kind": "dry"}}}}'), 422)


def test_a_program_with_no_graph_is_an_error_not_a_crash(client: TestClient) -> None:
    body = problem(client.post("/api/sessions", json={"inline": {"graphs": []},
                                                      "world": {"kind": "dry"}}), 422)
    assert "graphs" in json.dumps(body)
    from roboflow.lang import Program, validate

    assert [p.code for p in validate(Program(), REGISTRY)] == ["E003"]


# -- D6: many watchers --------------------------------------------------------------------


def test_every_watcher_gets_each_step_or_its_count_as_dropped(programs: Path) -> None:
    steps = 30_000
    with LocalServer(programs) as url, httpx.Client(base_url=url, timeout=60) as c:
        c.put("/api/programs/loop", json=doc(LOOP))
        sid = c.post("/api/sessions", json={"program": "loop", "world": {"kind": "dry"},
                                            "max_steps": steps}).json()["id"]

        async def watch(ready: asyncio.Event, count: list[int]) -> dict[str, int]:
            got = {"records": 0, "dropped": 0}
            ws_url = url.replace("http", "ws") + f"/api/sessions/{sid}/events"
            async with websockets.connect(ws_url, max_size=None) as ws:
                assert json.loads(await ws.recv())["type"] == "state"
                count[0] += 1
                if count[0] == 20:
                    ready.set()
                while True:
                    msg = json.loads(await asyncio.wait_for(ws.recv(), 60))
                    if msg["type"] == "steps":
                        got["records"] += len(msg["records"])
                        got["dropped"] += msg.get("dropped", 0)
                    elif msg["type"] == "state" and msg["data"].get("result"):
                        return got

        async def main() -> list[dict[str, int]]:
            ready, count = asyncio.Event(), [0]
            watchers = [asyncio.create_task(watch(ready, count)) for _ in range(20)]
            await ready.wait()
            await asyncio.to_thread(c.post, f"/api/sessions/{sid}/continue")
            health = []
            while not all(w.done() for w in watchers):
                t0 = time.perf_counter()
                r = await asyncio.to_thread(c.get, "/api/health")
                health.append(time.perf_counter() - t0)
                assert r.status_code == 200
                await asyncio.sleep(0.05)
            assert max(health) < 1.0, max(health)
            return [await w for w in watchers]

        for got in asyncio.run(main()):
            assert got["records"] + got["dropped"] == steps, got
            assert got["records"] > 0
        final = c.get(f"/api/sessions/{sid}").json()["state"]
        assert final["result"]["steps"] == steps


# -- D7: the session limit ----------------------------------------------------------------


def test_the_session_limit_holds_under_concurrent_slow_creates() -> None:
    manager = SessionManager(max_sessions=5, idle_timeout=60, wait=1)

    def slow() -> Session:
        time.sleep(0.3)  # as a simulator takes seconds to start
        return Session(parse(LOOP), REGISTRY, DryWorld)

    async def main() -> list[Any]:
        return await asyncio.gather(*(manager.create(slow, "dry", "loop") for _ in range(12)),
                                    return_exceptions=True)

    results = asyncio.run(main())
    refused = [r for r in results if isinstance(r, ApiError)]
    assert len(manager.list()) == 5 and len(refused) == 7
    assert all(r.status == 429 for r in refused)
    manager.close_all()


# -- D8, D9: deep recursion and long runs in a session --------------------------------------

RECURSE = """
main { c -> Call(r, ok, ko) ok -> Success ko -> Failure }
r { c -> Call(r, ok, ko) ok -> Success ko -> Failure }
"""


def test_deep_recursion_in_a_session_is_not_quadratic() -> None:
    session = Session(parse(RECURSE), REGISTRY, DryWorld, max_depth=10_000, max_steps=20_000)
    t0 = time.perf_counter()
    state = session.continue_()
    elapsed = time.perf_counter() - t0
    assert "max_depth" in state["result"]["error"] and state["steps"] == 9_999
    assert elapsed < 10.0, elapsed  # before: 66 s (the stack was copied at every step)
    assert len(state["stack"]) == 10_000 and session.machine.depth == 10_000


def test_a_long_run_keeps_its_trace_compact_and_gives_the_memory_back() -> None:
    steps = 100_000
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    session = Session(parse(LOOP), REGISTRY, DryWorld, max_steps=steps)
    session.continue_()
    grown = tracemalloc.get_traced_memory()[0] - base
    assert len(session.trace) == steps
    assert session.trace[12_345] == {**session.trace[12_345], "step": 12_346}
    assert session.trace.nbytes() < 40 * steps
    assert grown < 10_000_000, grown  # as dicts: about 30 MB
    ref = weakref.ref(session)
    del session
    gc.collect()
    assert ref() is None
    left = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    assert left < 1_000_000, left


# -- D10, D15, D16: the store --------------------------------------------------------------


def test_a_read_never_pairs_one_version_with_another_s_text(tmp_path: Path) -> None:
    store = ProgramStore(tmp_path)
    body = doc(LOOP)
    store.put("p", {**body, "metadata": {"n": 0}})
    done = threading.Event()
    mismatched: list[tuple[int, int]] = []

    def read() -> None:
        while not done.is_set():
            saved = store.get("p")
            n = saved.data["metadata"]["n"]
            if saved.version != n + 1:
                mismatched.append((saved.version, n))

    reader = threading.Thread(target=read)
    reader.start()
    for n in range(1, 150):
        store.put("p", {**body, "metadata": {"n": n}})
    done.set()
    reader.join()
    assert mismatched == []


def test_an_unchanged_save_makes_no_version_and_leftovers_are_removed(tmp_path: Path) -> None:
    store = ProgramStore(tmp_path)
    body = doc(LOOP)
    store.put("p", body)
    again = store.put("p", body)
    assert again.version == 1 and len(store.history("p")) == 1
    (tmp_path / ".p.json.abc123.tmp").write_text("half a fi")
    (tmp_path / ".history" / "p").mkdir(parents=True, exist_ok=True)
    (tmp_path / ".history" / "p" / ".2.json.x.tmp").write_text("{")
    ProgramStore(tmp_path)
    assert list(tmp_path.rglob("*.tmp")) == []


def test_a_save_killed_after_keeping_the_old_version_leaves_no_twin(tmp_path: Path) -> None:
    """Killed between keeping the old version and writing the new one, the store has
    the current text twice (newest kept and current); reopened, it keeps it once."""
    store = ProgramStore(tmp_path)
    store.put("p", doc(LOOP))
    store.put("p", {**doc(LOOP), "metadata": {"v": 2}})
    current = (tmp_path / "p.json").read_text()
    (tmp_path / ".history" / "p" / "2.json").write_text(current)  # the half-done save
    assert len(store.history("p")) == 3
    reopened = ProgramStore(tmp_path)
    texts = [reopened.version("p", v["version"]).text for v in reopened.history("p")]
    assert len(texts) == 2 and texts[-1] == current and texts[0] != texts[1]
    assert reopened.get("p").version == 2


def test_a_deleted_program_s_history_stays_readable_and_restorable(client: TestClient) -> None:
    client.put("/api/programs/gone", json=doc(LOOP))
    client.put("/api/programs/gone", json={**doc(LOOP), "metadata": {"v": 2}})
    assert client.delete("/api/programs/gone").status_code == 204
    assert "/api/history/gone" in problem(client.get("/api/programs/gone"), 404)["detail"]
    versions = client.get("/api/history/gone").json()
    assert [v["version"] for v in versions] == [1, 2] and not any(v["current"] for v in versions)
    assert client.get("/api/history/gone/2").json()["program"]["metadata"] == {"v": 2}
    back = client.post("/api/history/gone/2/restore")
    assert back.status_code == 200, back.text
    assert client.get("/api/programs/gone").json()["program"]["metadata"] == {"v": 2}
    problem(client.get("/api/history/never_was"), 404)


def test_kill_9_during_saves_loses_no_acknowledged_save(tmp_path: Path) -> None:
    """10 rounds (`make bench`: 20): a server saving as fast as it can is killed with
    SIGKILL, a random time after its first acknowledged save of the round; every save
    it acknowledged is there after (current or in the history), no temporary file is
    left once it restarts, and no two adjacent versions are the same."""
    root = tmp_path / "programs"
    root.mkdir()
    acknowledged: list[int] = []
    rng = random.Random(12)
    n = 0
    for _ in range(10):
        live = LocalServer(root)
        with live as url:
            assert live.pid is not None
            pid = live.pid
            stop = threading.Event()

            def save(url: str = url, stop: threading.Event = stop) -> None:
                nonlocal n
                with httpx.Client(base_url=url, timeout=5) as c:
                    while not stop.is_set():
                        try:
                            r = c.put("/api/programs/p",
                                      json={**doc(LOOP), "metadata": {"n": n + 1}})
                        except httpx.HTTPError:
                            return
                        if r.status_code in (200, 201):
                            n += 1
                            acknowledged.append(n)

            saver = threading.Thread(target=save)
            before = n
            saver.start()
            deadline = time.monotonic() + 30  # kill while saves go on, even on a slow machine
            while n == before and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(rng.uniform(0.1, 0.6))
            os.kill(pid, signal.SIGKILL)
            stop.set()
            saver.join(timeout=10)
    store = ProgramStore(root)  # as a restarted server opens it
    assert list(root.rglob("*.tmp")) == []
    texts = [store.version("p", v["version"]).text for v in store.history("p")]
    kept = {json.loads(t)["metadata"]["n"] for t in texts}
    assert set(acknowledged) <= kept, sorted(set(acknowledged) - kept)[:5]
    assert all(a != b for a, b in zip(texts, texts[1:], strict=False))
    assert len(acknowledged) > 20


# -- D11, D12, D13, D14: the edge -----------------------------------------------------------


def test_a_token_that_is_not_ascii_is_refused_not_a_500(programs: Path) -> None:
    with serve(programs, token="s3cret-s3cret-s3cret") as c:
        r = c.get("/api/programs", headers={"Authorization": "Bearer \u00e9t\u00e9".encode()})
        problem(r, 401)
        with pytest.raises(Exception) as refused, \
                c.websocket_connect("/api/sessions/x/events?token=%C3%A9t%C3%A9"):
            pass
        assert getattr(refused.value, "code", None) == 4401


def test_foreign_hosts_and_pages_are_kept_out(programs: Path) -> None:
    with serve(programs, cors_origins=("http://ok.example",)) as c:
        problem(c.get("/api/programs", headers={"Host": "rebound.example:8000"}), 421)
        c.put("/api/programs/p", json=doc(LOOP))
        c.put("/api/programs/p", json={**doc(LOOP), "metadata": {"v": 2}})
        foreign = {"Origin": "http://evil.example", "Content-Type": "text/plain"}
        problem(c.post("/api/history/p/1/restore", headers=foreign), 403)
        assert c.get("/api/programs/p").json()["version"] == 2  # nothing was restored
        assert c.get("/api/programs", headers=foreign).status_code == 200  # reading is fine
        own = {"Origin": "http://testserver"}
        assert c.post("/api/history/p/1/restore", headers=own).status_code == 200
        assert c.post("/api/history/p/2/restore",
                      headers={"Origin": "http://ok.example"}).status_code == 200
        with pytest.raises(Exception) as refused, c.websocket_connect(
                "/api/sessions/x/events", headers={"Origin": "http://evil.example"}):
            pass
        assert getattr(refused.value, "code", None) == 4403
    assert hosts_for("127.0.0.1") == ("127.0.0.1", "localhost", "::1")
    assert hosts_for("0.0.0.0") is None and hosts_for("10.1.2.3", ("robot",)) == (
        "10.1.2.3", "robot")


def test_a_chunked_body_past_the_limit_is_413(client: TestClient) -> None:
    def chunks() -> Iterator[bytes]:
        for _ in range(40):
            yield b" " * 100_000

    r = client.put("/api/programs/big", content=chunks(),
                   headers={"Content-Type": "application/json"})
    problem(r, 413)


def test_a_500_is_a_problem_document_that_closes_its_connection(
        programs: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import uvicorn

    from roboflow.server import Settings, create_app
    from roboflow.server.local import free_port

    def broken(self: ProgramStore) -> list[str]:
        raise RuntimeError("a planted bug")

    monkeypatch.setattr(ProgramStore, "names", broken)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(Settings(programs=programs)),
                                           host="127.0.0.1", port=port, log_level="critical"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 10
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.05)
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", "/api/programs")
        r = conn.getresponse()
        body = json.loads(r.read())
        assert r.status == 500 and r.getheader("Content-Type") == "application/problem+json"
        assert "RuntimeError" in body["detail"] and r.getheader("Connection") == "close"
        conn.close()
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", "/api/health")
        assert conn.getresponse().status == 200
        conn.close()
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def test_unknown_fields_are_422_not_ignored(client: TestClient) -> None:
    body = problem(client.post("/api/sessions", json={
        "program": "blocks_into_box", "world": {"kind": "dry"}, "max_stpes": 5}), 422)
    assert "max_stpes" in body["detail"] and "unknown field" in body["detail"]
    problem(client.post("/api/sessions", json={
        "program": "blocks_into_box", "world": {"kind": "dry", "outcome": {}}}), 422)
    problem(client.post("/api/validate", json={"rf": "main { }", "strict": True}), 422)


def test_a_405_says_which_methods_the_path_takes(client: TestClient) -> None:
    r = client.patch("/api/programs/blocks_into_box")
    assert problem(r, 405) and r.headers["Allow"] == "DELETE, GET, PUT"
    r = client.get("/api/convert")
    assert problem(r, 405) and r.headers["Allow"] == "POST"


# -- D17 and the rest: the command line ------------------------------------------------------


def rf(*args: str, env: dict[str, str] | None = None, timeout: float = 60
       ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "roboflow.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)


def deep_program(tmp_path: Path, depth: int) -> list[Path]:
    value = "[" * depth + "]" * depth
    text = f"main {{ a -> Op(LookAt(pan={value}, tilt=0.0), [s]) s -> Success }}"
    rf_file = tmp_path / "deep.rf"
    rf_file.write_text(text)
    json_file = tmp_path / "deep.json"
    json_file.write_text(json.dumps(doc("main { a -> Op(LookAt(pan=0.0, tilt=0.0), [s]) "
                                        "s -> Success }")).replace("0.0", value, 1))
    return [rf_file, json_file]


@pytest.mark.parametrize("depth", [490, 985])
def test_check_and_fmt_refuse_deep_parameters_without_a_traceback(tmp_path: Path,
                                                                  depth: int) -> None:
    for path in deep_program(tmp_path, depth):
        for args in (["check", str(path)], ["fmt", str(path), "-"]):
            out = rf(*args)
            assert out.returncode == 2, (args, out.stderr)
            assert "nested more than 64 levels" in out.stdout + out.stderr
            assert "Traceback" not in out.stderr


def test_deep_outcome_scene_and_scenario_files_are_one_line_errors(tmp_path: Path) -> None:
    deep = tmp_path / "deep.json"
    deep.write_text('{"scenarios": ' + "[" * 5000 + "]" * 5000 + "}")
    program = str(PROGRAMS / "blocks_into_box.json")
    for args in (["run", program, "--world", "dry", "--outcomes", str(deep)],
                 ["run", program, "--world", "sim", "--scene", str(deep)],
                 ["eval", program, "--scenarios", str(deep)]):
        out = rf(*args)
        assert out.returncode == 2 and "nested more than 64 levels" in out.stderr, out.stderr
        assert "Traceback" not in out.stderr


def test_a_negative_seed_is_a_usage_error() -> None:
    out = rf("run", str(PROGRAMS / "blocks_into_box.json"), "--world", "sim", "--scene",
             "blocks", "--seed", "-1")
    assert out.returncode == 2 and "--seed must be at least 0" in out.stderr
    assert "Traceback" not in out.stderr


def test_check_on_a_fifo_does_not_hang(tmp_path: Path) -> None:
    fifo = tmp_path / "x.rf"
    os.mkfifo(fifo)
    out = rf("check", str(fifo), timeout=20)
    assert out.returncode == 2 and "not a regular file" in out.stderr


def test_a_public_bind_needs_a_long_token() -> None:
    env = {**os.environ, "ROBOFLOW_TOKEN": "short"}
    out = rf("serve", "--host", "0.0.0.0", env=env, timeout=30)
    assert out.returncode == 2 and "at least 16" in out.stderr
