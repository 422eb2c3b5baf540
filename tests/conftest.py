"""Shared test helpers: parse a program from text, run it in the dry world."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from roboflow.lang import Machine, Program, RunResult, TraceRecorder, parse, validate
from roboflow.procedures import REGISTRY
from roboflow.worlds import DryWorld

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"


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
