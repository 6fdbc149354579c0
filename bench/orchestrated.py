"""The orchestrator as a user runs it: ``run_scenario`` on the scenario file, results on disk.

The loop time is the summary's ``wall_time_s`` (the master's stepping, observers included; setup
is reported apart). The samples are read back from ``results.csv`` (every double exactly), at
the rows that fall on the sample interval, streaming so that reading does not add to the
process's peak memory.

``kernel="python"`` asks an orchestrator that has a compiled stepping kernel for its Python one
(the ``orchestrator-py`` runner), to show what the kernel brings.

``profile=True`` asks ``run_scenario`` for the share of FMU calls; it puts ``"timing":
{"fmu_calls_s": {unit: s}, "master_s": s}`` in the summary. An orchestrator without that keyword
is run without it, and the result says ``"profile": "unsupported"``.

The loop's CPU time is taken around ``Master.run`` (wrapped for the run, behaviour unchanged);
if the orchestrator has no such method it is not reported.
"""

from __future__ import annotations

import csv
import inspect
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

import orchestrator.run.runner
from orchestrator.run.runner import run_scenario
from orchestrator.scenario.model import load_scenario

from .system import Samples, Stopwatch, System

__all__ = ["run_orchestrator", "supports_profile", "read_samples"]


def supports_profile() -> bool:
    return "profile" in inspect.signature(run_scenario).parameters


def supports_kernel() -> bool:
    """Whether ``run_scenario`` lets the stepping kernel be chosen (``kernel="python"``)."""
    return "kernel" in inspect.signature(run_scenario).parameters


def _recorded(folder: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Times and columns of a run's recording: results.csv, else results.mf4."""
    csv_path = folder / "results.csv"
    if csv_path.is_file():
        with open(csv_path, newline="") as f:
            header = [h.split(" [")[0] for h in next(csv.reader(f))]
        data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
        return data[:, 0], {n: data[:, i] for i, n in enumerate(header)}
    from orchestrator.results.mdf import read_group

    times, samples, _units = read_group(folder / "results.mf4", "recorded")
    return np.asarray(times), samples


def read_samples(folder: Path, system: System, every: int) -> Samples:
    """The recorded rows at t0 + k * every * h (k >= 1), for the system's Real outputs."""
    samples = system.samples(every)
    period = every * system.step
    times, columns = _recorded(folder)
    k = np.round((times - system.start_time) / period)
    on_grid = np.abs(times - (system.start_time + k * every * system.step)) < 0.25 * system.step
    for i in np.flatnonzero((k >= 1) & on_grid):  # only the check points become Python floats
        samples.add(float(times[i]), [float(columns[name][i]) for name in samples.names])
    return samples


@contextmanager
def _timed_master(clock: Stopwatch) -> Iterator[bool]:
    """Time every ``Master.run`` call with ``clock`` while in the block."""
    cls = getattr(orchestrator.run.runner, "Master", None)
    original = getattr(cls, "run", None)
    if cls is None or original is None:
        yield False
        return

    def timed(self: Any, *args: Any, **kwargs: Any) -> Any:
        with clock:
            return original(self, *args, **kwargs)

    cls.run = timed
    try:
        yield True
    finally:
        cls.run = original


def run_orchestrator(
    scenario_path: Path,
    system: System,
    out: Path,
    every: int,
    overrides: list[str] | None = None,
    profile: bool = False,
    samples: bool = True,
    kernel: str | None = None,
) -> dict[str, Any]:
    scenario = load_scenario(scenario_path, list(overrides or []))
    extra: dict[str, Any] = {}
    result: dict[str, Any] = {}
    if kernel is not None:
        extra["kernel"] = kernel
    if profile:
        if supports_profile():
            extra["profile"] = True
        else:
            result["profile"] = "unsupported"
    clock = Stopwatch()
    with _timed_master(clock) as timed:
        summary = run_scenario(scenario, out, overwrite=True, quiet=True, **extra)
    if summary.get("status") != "ok":
        raise RuntimeError(
            f"orchestrator run ended {summary.get('status')}: {summary.get('fault')}"
        )
    result.update(
        {
            "steps": summary["steps"],
            "loop_s": summary["wall_time_s"],
            "loop_cpu_s": clock.cpu if timed else None,
            "setup_s": summary.get("setup_time_s"),
            "metrics": summary.get("metrics"),
            "timing": summary.get("timing"),
            "kernel": summary.get("kernel"),
        }
    )
    if samples:
        result["samples"] = read_samples(out, system, every).as_dict()
    return result
