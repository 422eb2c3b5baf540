"""Evaluating a program over scenarios, in parallel, with progress as runs end."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Literal

from roboflow.lang import check_file
from roboflow.procedures import REGISTRY

from .backends import run_local, run_ray
from .report import build_report
from .runner import Job, RunRecord
from .scenarios import Scenario, ScenarioError, check_scenarios

Progress = Callable[[int, int, RunRecord], None]


def evaluate(program: Path, scenarios: Sequence[Scenario], library: Path, *,
             workers: int = 1, backend: Literal["local", "ray"] = "local",
             address: str | None = None, progress: Progress | None = None,
             perception_noise: str = "default") -> dict[str, Any]:
    """Run ``program`` once per scenario and return the report (see
    :func:`roboflow.evaluation.report.build_report`). ``progress`` is called with
    (runs done, runs in all, the record) as each run ends; ``perception_noise`` is
    the head camera's sensor model (``default``, ``none`` or a factor)."""
    checked = check_file(program, REGISTRY)
    if not checked.valid:
        first = next(p for p in checked.problems if p.is_error)
        raise ScenarioError(f"{program} is not valid: {first} (see 'roboflow check {program}')")
    if not library.is_dir():
        raise ScenarioError(f"library {library}: no such directory")
    check_scenarios(checked.program, list(scenarios))
    jobs = [Job(i, str(program.resolve()), str(library.resolve()), s.model_dump(),
                perception_noise) for i, s in enumerate(scenarios)]
    t0 = time.perf_counter()
    stream = (run_local(jobs, workers) if backend == "local"
              else run_ray(jobs, workers, address))
    records: list[RunRecord] = []
    for record in stream:
        records.append(record)
        if progress is not None:
            progress(len(records), len(jobs), record)
    return build_report(checked.document.name or program.stem, checked.program, REGISTRY,
                        records, backend=backend, workers=workers,
                        wall_time=time.perf_counter() - t0)
