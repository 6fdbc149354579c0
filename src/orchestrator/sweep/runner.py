"""Sweeps: the variants of one scenario, run in parallel and summed up in ``sweep.json``.

Every variant is checked (against its FMUs) before anything runs, so a typo in the last variant
does not cost the first ones' run time. Variants then run on one of two backends that call the
same :func:`~orchestrator.sweep.variants.run_variant` (and so
:func:`orchestrator.run.runner.run_scenario`):

* a local pool of worker processes (default: one per core), writing straight into the sweep's
  results folder (:mod:`orchestrator.sweep.on_pool`);
* a Dask distributed cluster (``--scheduler tcp://HOST:PORT``, :mod:`orchestrator.sweep.on_dask`),
  whose workers get the FMUs and any cycle file shipped with the tasks and send each variant's
  results folder back, so they need no shared file system.

Workers report the simulated time they have reached through a queue; the sweep shows variants
done and the aggregate real-time factor (simulated seconds of all variants per wall second).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from orchestrator.report.text import write_sweep_report
from orchestrator.run.runner import default_out_dir, prepare_out_dir
from orchestrator.scenario.model import Variant
from orchestrator.sweep.on_pool import run_on_pool
from orchestrator.sweep.variants import (
    SweepProgress,
    VariantTask,
    default_workers,
    load_variants,
)

__all__ = ["SweepOptions", "run_sweep"]


def _row(task: VariantTask, variant: Variant, summary: dict[str, Any], out: Path) -> dict[str, Any]:
    return {
        "name": task.name,
        "overrides": dict(task.overrides),
        "status": summary.get("status"),
        "metrics": summary.get("metrics", {}),
        "metric_times_s": summary.get("metric_times_s", {}),
        "reference": dict(variant.reference),
        "sim_time_s": summary.get("sim_time_s"),
        "wall_time_s": summary.get("wall_time_s"),
        "realtime_factor": summary.get("realtime_factor"),
        "results": os.path.relpath(task.out, out),
        "error": summary.get("error") or (summary.get("fault") or {}).get("reason"),
    }


@dataclass(frozen=True)
class SweepOptions:
    out: Path | None = None
    overwrite: bool = False
    workers: int | None = None
    scheduler: str | None = None
    plots: bool = True
    quiet: bool = False


def run_sweep(
    path: Path, overrides: list[str] | None = None, options: SweepOptions | None = None
) -> dict[str, Any]:
    """Check every variant, run them all, write ``sweep.json``, ``report.md`` and figures."""
    opts = options or SweepOptions()
    base, variants = load_variants(path, overrides)
    assert base.sweep is not None
    out = opts.out or default_out_dir(base)
    prepare_out_dir(out, opts.overwrite)
    tasks = [
        VariantTask(
            v.name,
            dict(v.set),
            prep.scenario,
            out / v.name,
            prep.stop_time - prep.scenario.start_time,
            opts.plots,
        )
        for v, prep in variants
    ]
    workers = opts.workers or default_workers()
    progress = SweepProgress(
        base.name, len(tasks), sum(t.sim_time_s for t in tasks), quiet=opts.quiet
    )
    if opts.scheduler:
        from orchestrator.sweep.on_dask import run_on_dask

        results = run_on_dask(tasks, opts.scheduler, progress)
        backend: dict[str, Any] = {"kind": "dask", "scheduler": opts.scheduler}
    else:
        results = run_on_pool(tasks, min(workers, len(tasks)), progress)
        backend = {"kind": "processes", "workers": min(workers, len(tasks))}
    wall = time.perf_counter() - progress.start
    sweep = {
        "scenario": base.name,
        "source": str(path),
        "backend": backend,
        "wall_time_s": round(wall, 3),
        "sim_time_s": round(progress.simulated, 3),
        "realtime_factor": round(progress.simulated / wall, 2) if wall > 0 else None,
        "reference_source": base.sweep.reference_source,
        "notes": base.sweep.notes,
        "figure": base.sweep.figure.model_dump(mode="json") if base.sweep.figure else None,
        "variants": [
            _row(t, v, results.get(t.name, {"status": "missing"}), out)
            for t, (v, _p) in zip(tasks, variants)
        ],
    }
    (out / "sweep.json").write_text(json.dumps(sweep, indent=2) + "\n")
    figures: list[Path] = []
    if opts.plots:
        from orchestrator.report.plots import plot_sweep

        figures = plot_sweep(out)
    write_sweep_report(out, sweep, figures)
    return sweep
