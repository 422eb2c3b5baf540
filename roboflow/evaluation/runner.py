"""One evaluation run, as a worker process makes it.

``run_job`` is what a backend sends to a worker: it reads and links the
program itself (the program travels as a path, not as objects), applies the
scenario's settings, runs it on the simulated PR2, and returns a plain
:class:`RunRecord` dictionary. Whatever goes wrong in one run, its record says
so (``result: "error"``); a run never takes the evaluation down.
"""

from __future__ import annotations

import contextlib
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, assert_never

from roboflow.lang import JsonLinesTrace, Machine, RunResult, StepEvent, check_file, validate
from roboflow.lang.monitor import PropertyMonitor
from roboflow.lang.properties import read_properties
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library, check_library

from .failures import classify
from .scenarios import Scenario, ScenarioError, apply_settings

RunRecord = dict[str, Any]
"""name, scene, seed, result, goal, steps, sim_time, wall_time, error, coverage
(``graph.node`` -> outcome -> count), reasons (the world's reason for each Op
that did not succeed: step, node, outcome, cause, detail), properties (each
property the program file keeps -> whether the run kept it), expect, met, and
failure (why the run missed: class, node, outcome, detail; see
:mod:`.failures`)."""


@dataclass(frozen=True)
class Job:
    """What a worker needs for one run; plain data, so any backend can ship it."""

    index: int
    program: str  # path of the program file
    library: str  # path of the library directory
    scenario: dict[str, Any]  # Scenario.model_dump()
    perception_noise: str = "default"  # the head camera's sensor model (SensorModel.parse)
    trace: str | None = None  # a path: write the run's trace there (JSON lines)


MAX_REASONS = 200  # kept per run: a loop that fails on and on says the same thing


class Coverage:
    """An observer counting the outcome each Op and Call node took.

    A Call's outcome is known when its callee returns: the stack of pending
    calls is kept to know which Call a Success or Failure returns to."""

    def __init__(self) -> None:
        self.counts: dict[str, dict[str, int]] = {}
        self.reasons: list[dict[str, Any]] = []  # why Ops did not succeed, in order
        self._calls: list[str] = []

    def _count(self, key: str, outcome: str) -> None:
        by = self.counts.setdefault(key, {})
        by[outcome] = by.get(outcome, 0) + 1

    def on_step(self, event: StepEvent) -> None:
        match event.rule:
            case "op":
                assert event.outcome is not None
                self._count(f"{event.graph}.{event.node}", event.outcome)
                if event.detail is not None and len(self.reasons) < MAX_REASONS:
                    self.reasons.append({
                        "step": event.step, "node": f"{event.graph}.{event.node}",
                        "outcome": str(event.outcome),
                        "cause": getattr(event.outcome, "cause", None),
                        "detail": event.detail})
            case "test":
                assert event.outcome is not None
                self._count(f"{event.graph}.{event.node}", event.outcome)
            case "call":
                self._calls.append(f"{event.graph}.{event.node}")
            case "success" | "failure":
                if self._calls:  # returning to a caller
                    self._count(self._calls.pop(), event.rule)
            case "set":
                pass
            case _:
                assert_never(event.rule)

    def on_halt(self, result: RunResult) -> None:
        pass


def met(expect: dict[str, Any], result: str, goal: bool | None) -> bool:
    """Whether a run came to what its scenario expects (a run that ended in an
    error never does)."""
    if result == "error":
        return False
    if expect.get("result") is not None and expect["result"] != result:
        return False
    return expect.get("goal") is None or expect["goal"] == goal


def run_job(job: Job) -> RunRecord:
    """Make one run; the record of how it went."""
    scenario = Scenario.model_validate(job.scenario)
    record: RunRecord = {
        "index": job.index, "name": scenario.name, "scene": scenario.scene,
        "seed": scenario.seed, "result": "error", "goal": None, "steps": 0,
        "sim_time": 0.0, "wall_time": 0.0, "error": None, "coverage": {}, "reasons": [],
        "expect": scenario.expect.model_dump(exclude_none=True), "met": False,
        "failure": None, "properties": {},
    }
    t0 = time.perf_counter()
    try:
        record.update(_run(job, scenario))
    except (ScenarioError, ValueError, OSError) as exc:
        record["error"] = str(exc)
    except Exception as exc:  # noqa: BLE001  (one broken run must not end the others)
        last = traceback.extract_tb(exc.__traceback__)[-1]
        record["error"] = (f"internal error: {type(exc).__name__}: {exc} "
                           f"({Path(last.filename).name}:{last.lineno})")
    record["wall_time"] = round(time.perf_counter() - t0, 3)
    record["met"] = met(record["expect"], record["result"], record["goal"])
    record["failure"] = classify(record)
    return record


def _run(job: Job, scenario: Scenario) -> dict[str, Any]:
    from roboflow.worlds.sim.scene import SceneError, load_scene, vary_scene
    from roboflow.worlds.sim.world import SimWorld

    checked = check_file(Path(job.program), REGISTRY)
    if not checked.valid:
        first = next(p for p in checked.problems if p.is_error)
        raise ScenarioError(f"the program is not valid: {first}")
    program = apply_settings(checked.program, scenario.set)
    errors = [p for p in validate(program, REGISTRY) if p.is_error]
    if errors:
        raise ScenarioError(f"set: {errors[0]}")
    try:
        scene = vary_scene(load_scene(scenario.scene), scenario.vary)
    except SceneError as exc:
        raise ScenarioError(f"scene {exc}") from None
    library = Library.load(Path(job.library))
    coverage = Coverage()
    noise = scenario.perception_noise or job.perception_noise
    with SimWorld(scene, scenario.seed, library, grasp_slip=scenario.grasp_slip,
                  perception_noise=noise) as world, \
            contextlib.ExitStack() as files:
        observers: list[Any] = [coverage]
        if job.trace is not None:
            observers.append(JsonLinesTrace(files.enter_context(open(job.trace, "w"))))
        missing = check_library(program, world.library, job.library)
        if missing:
            raise ScenarioError(str(missing[0]))
        machine = Machine(program, REGISTRY, world, max_steps=scenario.max_steps,
                          observers=observers, final_fields=world.final_fields)
        kept, _ = read_properties(checked.document.metadata, list(REGISTRY))
        monitor = PropertyMonitor(program, kept, machine.frame_values) if kept else None
        if monitor is not None:
            machine.observers.append(monitor)
        result = machine.run()
    return {"result": result.result, "goal": result.extra.get("goal"), "steps": result.steps,
            "sim_time": result.extra.get("sim_time", 0.0), "error": result.error,
            "coverage": coverage.counts, "reasons": coverage.reasons,
            "properties": monitor.verdicts() if monitor is not None else {}}
