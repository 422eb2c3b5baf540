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

from conftest import PROGRAMS, ROOT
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


def test_schemathesis_finds_nothing_with_every_check(tmp_path: Path) -> None:
    """schemathesis over /openapi.json against a server that really listens: every
    check (server errors, status codes, content types, schemas, headers, 405s,
    negative and positive data, use after free...), every phase including the
    stateful one that follows the document's links from created sessions and
    saved programs. ROBOFLOW_SCHEMATHESIS_EXAMPLES sets the examples per
    operation (make test-all: 200)."""
    root = tmp_path / "programs"
    shutil.copytree(PROGRAMS, root)
    examples = os.environ.get("ROBOFLOW_SCHEMATHESIS_EXAMPLES", "25")
    with LocalServer(root, "--max-sessions", "4") as url:
        out = subprocess.run(
            [sys.executable, "-m", "schemathesis.cli", "--config-file",
             str(ROOT / "schemathesis.toml"), "run", f"{url}/openapi.json", "--checks", "all",
             "--max-examples", examples, "--seed", "1", "--no-color"],
            capture_output=True, text=True, timeout=1800, cwd=tmp_path)
    summary = out.stdout[-3000:]
    assert out.returncode == 0, summary
    assert " passed" in summary and "failure" not in summary.split("SUMMARY")[-1], summary
