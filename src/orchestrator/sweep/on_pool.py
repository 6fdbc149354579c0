"""The local backend of a sweep: a pool of spawned worker processes (one per core by default)."""

from __future__ import annotations

import multiprocessing as mp
import queue
from collections.abc import Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

from orchestrator.sweep.variants import SweepProgress, VariantTask, collect, run_variant

__all__ = ["run_on_pool"]


def _drain_local(q: Any) -> list[Any]:
    items = []
    while True:
        try:
            items.append(q.get_nowait())
        except queue.Empty:
            return items


def run_on_pool(
    tasks: Sequence[VariantTask], workers: int, progress: SweepProgress
) -> dict[str, dict[str, Any]]:
    """Run the tasks in ``workers`` spawned processes (fresh interpreters: no inherited state)."""
    ctx = mp.get_context("spawn")
    results: dict[str, dict[str, Any]] = {}
    with ctx.Manager() as manager, ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        sink = manager.Queue()
        futures: dict[Future[dict[str, Any]], VariantTask] = {
            pool.submit(run_variant, t, sink): t for t in tasks
        }
        collect(futures, lambda: _drain_local(sink), progress, results)
    return results
