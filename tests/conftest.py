"""Shared test helpers: parse a program from text, run it in the dry world."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from roboflow.lang import (
    Document,
    Machine,
    Program,
    RunResult,
    TraceRecorder,
    dump_document,
    parse,
    validate,
)
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"

pytest_plugins = ["editor_browser"]  # the browser tests' fixtures: server, browser, page


HOSTS = ("127.0.0.1", "localhost", "testserver")  # the test client says it is testserver


def serve(programs: Path, **settings: Any) -> TestClient:
    """A test client of an app over ``programs`` with the given settings."""
    from roboflow.server import Settings, create_app

    return TestClient(create_app(Settings(programs=programs, allowed_hosts=HOSTS, **settings)))


def doc(text: str, name: str = "") -> dict[str, Any]:
    """A program file document of a program given as .rf text."""
    return dump_document(Document(parse(text), name=name))


def problem(response: Any, status: int) -> dict[str, Any]:
    """The problem document of an error answer, checked to be one."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body = response.json()
    assert body["status"] == status and body["detail"]
    return dict(body)


def start(client: TestClient, **body: Any) -> dict[str, Any]:
    """Start a session (dry unless ``world`` says otherwise)."""
    body.setdefault("world", {"kind": "dry"})
    r = client.post("/api/sessions", json=body)
    assert r.status_code == 201, r.text
    return dict(r.json())


@pytest.fixture
def programs(tmp_path: Path) -> Path:
    """A copy of the shipped programs and library, to change at will."""
    root = tmp_path / "programs"
    shutil.copytree(PROGRAMS, root)
    return root


def codes(text: str) -> list[str]:
    """The problem codes of a program given as .rf text, in report order."""
    return [p.code for p in validate(parse(text), REGISTRY)]


def run_dry(
    program: Program | str, script: dict[str, list[str]] | None = None, **limits: int
) -> tuple[RunResult, list[dict[str, object]]]:
    """Run in the dry world; return the result and the trace records (without the final one)."""
    if isinstance(program, str):
        program = parse(program)
    recorder = TraceRecorder()
    machine = Machine(program, REGISTRY, DryWorld(script), observers=[recorder], **limits)
    result = machine.run()
    return result, [e.to_json() for e in recorder.events]


@pytest.fixture
def roboflow_cmd() -> list[str]:
    """The command line that runs the CLI in a fresh process."""
    return [sys.executable, "-m", "roboflow.cli"]


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--all-scenarios", action="store_true",
                     help="also run the sample programs over sweeps of seeds (make test-all)")
