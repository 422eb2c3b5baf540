"""A real `roboflow serve` on loopback, driven over HTTP and WebSocket, and a
schemathesis run over its OpenAPI document."""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import websockets

from conftest import PROGRAMS
from roboflow.server.local import LocalServer


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    root = tmp_path_factory.mktemp("live") / "programs"
    shutil.copytree(PROGRAMS, root)
    with LocalServer(root, token="live-token") as url:
        yield url


AUTH = {"Authorization": "Bearer live-token"}


def test_the_token_is_required(server: str) -> None:
    r = httpx.get(f"{server}/api/programs")
    assert r.status_code == 401 and r.headers["content-type"] == "application/problem+json"
    assert httpx.get(f"{server}/api/programs", headers=AUTH).status_code == 200


def test_a_session_over_http_and_websocket(server: str) -> None:
    with httpx.Client(base_url=server, headers=AUTH, timeout=30) as c:
        sid = c.post("/api/sessions", json={
            "program": "blocks_into_box",
            "world": {"kind": "dry", "outcomes": {"main.find": ["not_found"]}}}).json()["id"]

        async def watch() -> list[dict[str, object]]:
            ws_url = server.replace("http", "ws") + f"/api/sessions/{sid}/events?token=live-token"
            got: list[dict[str, object]] = []
            async with websockets.connect(ws_url) as ws:
                got.append(json.loads(await ws.recv()))
                await asyncio.to_thread(c.post, f"/api/sessions/{sid}/continue")
                while not any(m["type"] == "state" and not m["data"].get("running", True)
                              and m["data"].get("result") for m in got):
                    got.append(json.loads(await asyncio.wait_for(ws.recv(), 10)))
            return got

        messages = asyncio.run(watch())
        steps = [r for m in messages if m["type"] == "steps" for r in m["records"]]  # type: ignore[union-attr]
        assert [r["node"] for r in steps] == ["look", "find", "done"]  # type: ignore[index]
        final = c.get(f"/api/sessions/{sid}").json()["state"]
        assert final["result"] == {"result": "success", "steps": 3}


def test_websocket_without_token_is_refused(server: str) -> None:
    async def attempt() -> None:
        async with websockets.connect(server.replace("http", "ws") + "/api/sessions/x/events") \
                as ws:
            await ws.recv()

    with pytest.raises(websockets.exceptions.WebSocketException):
        asyncio.run(attempt())


def test_other_addresses_need_a_token() -> None:
    env = {k: v for k, v in os.environ.items() if k != "ROBOFLOW_TOKEN"}
    out = subprocess.run([sys.executable, "-m", "roboflow.cli", "serve", "--host", "0.0.0.0"],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 2 and "ROBOFLOW_TOKEN" in out.stderr


def test_no_route_answers_5xx_to_generated_requests(tmp_path: Path) -> None:
    """schemathesis over /openapi.json, in process: generated requests to every route
    get an answer below 500."""
    import schemathesis
    from hypothesis import HealthCheck, given, settings

    from roboflow.server import Settings, create_app

    root = tmp_path / "programs"
    shutil.copytree(PROGRAMS, root)
    app = create_app(Settings(programs=root, wait=2.0))
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    failures: list[str] = []
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) > 20
    for op in operations:

        @given(case=op.as_strategy())
        @settings(max_examples=25, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        def check(case: schemathesis.Case) -> None:
            response = case.call()
            if response.status_code >= 500:
                failures.append(f"{case.method} {case.formatted_path}: {response.status_code} "
                                f"{response.text[:200]}")

        check()
    app.state.sessions.close_all()
    assert failures == []
