"""Where evaluation runs are made: worker processes of this machine, or Ray.

Both backends take the same jobs and yield the same records as runs finish,
so the report cannot tell them apart. Worker processes are spawned, not
forked: each owns its physics client from a clean start.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from .runner import Job, RunRecord, run_job


class BackendError(RuntimeError):
    """The backend cannot run here; the message says what to install or start."""


def run_local(jobs: Sequence[Job], workers: int) -> Iterator[RunRecord]:
    """Run ``jobs`` on ``workers`` processes of this machine, yielding records as
    runs finish."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, min(workers, len(jobs))),
                             mp_context=context) as pool:
        pending: set[Future[RunRecord]] = {pool.submit(run_job, job) for job in jobs}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()


def run_ray(jobs: Sequence[Job], workers: int, address: str | None) -> Iterator[RunRecord]:
    """Run ``jobs`` as Ray tasks: on the cluster at ``address``, or on a local Ray
    started for this evaluation with ``workers`` CPUs."""
    try:
        import ray
    except ImportError:
        raise BackendError("the ray backend needs Ray: pip install 'ray>=2.9' "
                           "(or pip install 'roboflow[ray]')") from None
    started = not ray.is_initialized()
    if started:
        options: dict[str, Any] = {"address": address, "include_dashboard": False,
                                   "log_to_driver": False, "configure_logging": False}
        if address is None:
            options["num_cpus"] = max(1, workers)
        try:
            ray.init(**options)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = f"at {address}" if address else "locally"
            raise BackendError(f"cannot start or reach Ray {where}: {exc}") from None
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_job)
        pending = [task.remote(job) for job in jobs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
    finally:
        if started:
            ray.shutdown()
