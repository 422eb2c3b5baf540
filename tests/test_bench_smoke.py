"""The benchmark scripts run (with tiny sizes) and print every figure; timings are not
checked here."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT


def bench(script: str, *args: str, timeout: float = 300) -> str:
    """Run bench/<script> and return what it printed; a failing run fails the test with
    the end of its stderr, so that a CI log says why."""
    out = subprocess.run([sys.executable, str(ROOT / "bench" / script), *args],
                         capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"bench/{script} exited {out.returncode}:\n{out.stderr[-3000:]}"
    return out.stdout


def test_interpreter_benchmark_runs() -> None:
    stdout = bench("interpreter.py", "--steps", "2000", "--ticks", "20", "--repeats", "1",
                   timeout=120)
    for row in ("untraced interpreter", "traced (JSON Lines", "py_trees", "parse 1000-node",
                "validate 1000-node"):
        assert row in stdout


def test_sim_benchmark_runs() -> None:
    stdout = bench("sim.py", "--seeds", "1", "--ik", "20", "--repeats", "1")
    for row in ("real-time factor", "wall / bare stepSimulation", "perception pass",
                "IK seeded"):
        assert row in stdout


def test_server_benchmark_runs() -> None:
    stdout = bench("server.py", "--steps", "20", "--clients", "3", "--client-steps", "5",
                   "--frames", "2")
    for row in ("dry step over HTTP p50", "concurrent sessions", "sim session creation",
                "camera frame"):
        assert row in stdout
    [errors] = [line for line in stdout.splitlines() if line.startswith("errors ")]
    assert errors.endswith("ok")


def test_eval_benchmark_runs() -> None:
    stdout = bench("eval.py", "--seeds", "1..2", "--scene", "corridor", "--program",
                   str(ROOT / "programs" / "navigate_with_recovery.json"))
    for row in ("wall time, 1 worker", "wall time, 2 workers", "speed-up 1 -> 2 workers"):
        assert row in stdout


def test_hardening_benchmark_runs() -> None:
    stdout = bench("hardening.py", "--rounds", "3", "--watchers", "3", "--steps", "3000",
                   "--kills", "2")
    for row in ("other sessions, p99 with one hung", "hung worker killed", "3 watchers",
                "/api/health during it", "acknowledged saves lost"):
        assert row in stdout


def test_perception_benchmark_runs() -> None:
    stdout = bench("perception.py", "--seeds", "1", "--scenes", "blocks")
    for row in ("precision", "recall", "median position error", "perception pass"):
        assert row in stdout


def test_verify_benchmark_runs() -> None:
    stdout = bench("verify.py", "--nodes", "12", timeout=120)
    for row in ("states explored per second", "whole space, 4 checks and 4 properties",
                "every sample program, 3 properties each", "put_block_in_drawer"):
        assert row in stdout
