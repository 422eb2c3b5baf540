"""Evaluation: a program run over many scenarios in parallel, and the report
of how it generalizes (goal rate, results, branch coverage, times)."""

from .backends import BackendError
from .evaluate import evaluate
from .report import build_report, print_table, write_html, write_json
from .runner import Coverage, Job, RunRecord, run_job
from .scenarios import (
    Scenario,
    ScenarioError,
    apply_settings,
    load_scenarios,
    seed_range,
    seed_scenarios,
)

__all__ = [
    "BackendError", "Coverage", "Job", "RunRecord", "Scenario", "ScenarioError",
    "apply_settings", "build_report", "evaluate", "load_scenarios", "print_table", "run_job",
    "seed_range",
    "seed_scenarios", "write_html", "write_json",
]
