"""A sweep's variants: loading and checking them, running one, following the backends' progress.

Every back end (``on_pool``, ``on_dask``) runs :func:`run_variant` and waits through
:func:`collect`; ``runner.run_sweep`` picks the back end and writes ``sweep.json``.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from orchestrator.errors import InputError, Problem, ScenarioError
from orchestrator.run.runner import Prepared, run_scenario
from orchestrator.scenario.model import (
    Scenario,
    Variant,
    key_parts,
    load_scenario,
    override_path,
)

__all__ = [
    "VariantTask",
    "Sink",
    "SweepProgress",
    "load_variants",
    "run_variant",
    "collect",
    "default_workers",
]

_REPORT_EVERY_S = 0.5  # wall seconds between progress reports of one worker


class Sink(Protocol):
    """Where workers put ``(variant, simulated time reached)``: a queue of either backend."""

    def put(self, item: Any) -> Any: ...


@dataclass(frozen=True)
class VariantTask:
    """One variant, ready to run: its scenario (overrides applied) and its results folder."""

    name: str
    overrides: dict[str, Any]
    scenario: Scenario
    out: Path
    sim_time_s: float
    plots: bool = True


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _relocate(problems: Iterable[Problem], base: Scenario, index: int, v: Variant) -> list[Problem]:
    """Point problems caused by a variant's overrides at the override in the sweep section."""
    src = base.source
    assert base.sweep is not None
    targets: dict[str, tuple[Any, ...]] = {}
    for key in v.set:
        target = ".".join(override_path(src.data, key_parts(key)))
        if base.sweep.variants:
            targets[target] = ("sweep", "variants", index, "set", key)
        else:
            targets[target] = ("sweep", "grid", key)
    out = []
    for p in problems:
        where = targets.get(p.key)
        if where is not None:
            located = src.problem(where, p.message)
            out.append(Problem(located.file, located.line, located.key, p.message))
        else:
            out.append(Problem(p.file, p.line, p.key, f"{p.message} (in variant {v.name!r})"))
    return out


def load_variants(
    path: Path, overrides: list[str] | None = None
) -> tuple[Scenario, list[tuple[Variant, Prepared]]]:
    """The scenario and each variant checked against its FMUs; every problem at once."""
    base = load_scenario(path, overrides)
    if base.sweep is None:
        raise InputError(f"{path}: no 'sweep:' section (run a single scenario with 'orchestrate')")
    out: list[tuple[Variant, Prepared]] = []
    problems: list[Problem] = []
    for i, variant in enumerate(base.sweep.expand()):
        try:
            scenario = load_scenario(path, overrides, variant.set)
            # Absolute, so that workers in another folder find the FMUs.
            update = {"sweep": None, "source_file": Path(path).resolve()}
            out.append((variant, Prepared(scenario.model_copy(update=update))))
        except ScenarioError as e:
            problems += _relocate(e.problems, base, i, variant)
    if problems:
        unique = {(p.line, p.key, p.message): p for p in problems}
        raise ScenarioError(sorted(unique.values(), key=lambda p: (p.line or 0, p.key)))
    return base, out


def run_variant(task: VariantTask, sink: Sink | None = None) -> dict[str, Any]:
    """Run one variant into ``task.out`` (and draw its figures); in a worker process."""
    last = [0.0]

    def report(t: float) -> None:
        now = time.monotonic()
        if sink is not None and now - last[0] >= _REPORT_EVERY_S:
            last[0] = now
            sink.put((task.name, t))

    summary = run_scenario(task.scenario, task.out, overwrite=True, quiet=True, progress=report)
    if sink is not None:
        sink.put((task.name, summary.get("sim_time_s", 0.0)))
    if task.plots:
        from orchestrator.report.plots import plot_run

        plot_run(task.out)
    return summary


@dataclass
class SweepProgress:
    """The live line: variants done, running, and the aggregate real-time factor."""

    name: str
    total_variants: int
    total_sim_s: float
    stream: Any = None
    quiet: bool = False
    reached: dict[str, float] = field(default_factory=dict)
    ended: set[str] = field(default_factory=set)
    start: float = field(default_factory=time.perf_counter)
    _last_len: int = 0

    def __post_init__(self) -> None:
        self.stream = self.stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    @property
    def simulated(self) -> float:
        return sum(self.reached.values())

    def realtime_factor(self) -> float:
        wall = time.perf_counter() - self.start
        return self.simulated / wall if wall > 0 else 0.0

    def update(self, variant: str, t: float) -> None:
        self.reached[variant] = max(t, self.reached.get(variant, 0.0))
        if self.tty:
            self._show()

    @property
    def done(self) -> int:
        return len(self.ended)

    def finished(self, variant: str, status: str) -> None:
        self.ended.add(variant)
        if self.quiet:
            return
        if self.tty:
            self._show(end="\n" if self.done == self.total_variants else "")
        else:
            print(f"{self.line()}  ({variant}: {status})", file=self.stream, flush=True)

    def line(self) -> str:
        wall = time.perf_counter() - self.start
        running = sum(1 for n, t in self.reached.items() if t > 0 and n not in self.ended)
        return (
            f"sweep {self.name}: {self.done}/{self.total_variants} variants done, "
            f"{running} running; {self.simulated:.0f} of {self.total_sim_s:.0f} s "
            f"simulated in {wall:.0f} s, {self.realtime_factor():.1f}x real time (aggregate)"
        )

    def _show(self, end: str = "") -> None:
        if self.quiet:
            return
        text = self.line()
        pad = " " * max(self._last_len - len(text), 0)
        self._last_len = len(text)
        print(f"\r{text}{pad}", end=end, file=self.stream, flush=True)


def collect(
    futures: dict[Any, VariantTask],
    drain: Callable[[], list[Any]],
    progress: SweepProgress,
    results: dict[str, dict[str, Any]],
    waiter: Callable[[Any, float], tuple[Any, Any]] | None = None,
) -> None:
    """Wait for the backend's futures, showing progress, and put each summary in ``results``
    (a worker that died is an ``error`` summary: the other variants go on)."""
    pending = set(futures)
    wait_some = waiter or (lambda fs, t: wait(fs, timeout=t, return_when=FIRST_COMPLETED))
    while pending:
        done, pending = wait_some(pending, _REPORT_EVERY_S)
        pending = set(pending)
        for name, t in drain():
            progress.update(name, t)
        for fut in done:
            task = futures[fut]
            try:
                summary = fut.result()
            except Exception as e:  # a worker that died: the other variants go on
                summary = {"scenario": task.scenario.name, "status": "error", "error": str(e)}
            results[task.name] = summary
            progress.update(task.name, summary.get("sim_time_s", 0.0) or 0.0)
            progress.finished(task.name, summary.get("status", "?"))


