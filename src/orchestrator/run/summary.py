"""summary.json as one typed object (docs/results.md lists its keys).

A run writes :class:`RunSummary` three ways: at the start (status ``running``: scenario,
status, steps, results), at the end (the same four keys, then everything in :class:`RunEnd`),
and, when the orchestrator itself fails, the start's keys with status ``error`` and ``error``.
:meth:`RunSummary.to_json` gives the dict ``summary.json`` holds, keys in that order; the values
are written as they are (run.py's writer turns a NaN or infinity into null).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from orchestrator.errors import RunStatus

__all__ = ["RunSummary", "RunEnd", "ResultFiles", "CycleInfo", "Timing"]


@dataclass
class ResultFiles:
    """``results``: the files recorded, by format, and what was recorded into them."""

    files: dict[str, str]  # format -> file name, in record.format's order: {"mf4": "results.mf4"}
    record_interval_s: float
    block_steps: int
    rows: int = 0
    not_recorded: list[str] = field(default_factory=list)  # String outputs: no format holds them

    def to_json(self) -> dict[str, Any]:
        return {
            **self.files,
            "rows": self.rows,
            "record_interval_s": self.record_interval_s,
            "block_steps": self.block_steps,
            "not_recorded": list(self.not_recorded),
        }


@dataclass
class CycleInfo:
    """``cycle``: the drive cycle the driver followed."""

    name: str
    duration_s: float
    distance_km: float
    max_speed_kmh: float

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "duration_s": self.duration_s,
            "distance_km": self.distance_km,
            "max_speed_kmh": self.max_speed_kmh,
        }


@dataclass
class Timing:
    """``timing`` (``--profile``): seconds inside each unit's FMI calls, and the rest."""

    fmu_calls_s: dict[str, float]
    master_s: float

    def to_json(self) -> dict[str, Any]:
        return {"fmu_calls_s": dict(self.fmu_calls_s), "master_s": self.master_s}


@dataclass
class RunEnd:
    """What the end of a run adds to summary.json (absent while ``running`` and on ``error``).

    The sections that other components report (``trace_check``, ``fault``, ``realtime``,
    ``limits``) stay their own dicts; ``metric_extras`` holds the metric parts' non-numeric
    results (``full_load_intervals``, ``events``, ``event_counts``), each a top-level key.
    """

    sim_time_s: float
    wall_time_s: float
    realtime_factor: float | None
    setup_time_s: float
    kernel: str | None
    metrics: dict[str, float]
    metric_times_s: dict[str, float]
    metric_extras: dict[str, Any] = field(default_factory=dict)
    trace_check: dict[str, Any] | None = None
    fault: dict[str, object] | None = None
    realtime: dict[str, Any] | None = None
    limits: dict[str, Any] | None = None
    interrupted_by: str | None = None
    terminated_by: str | None = None
    cycle: CycleInfo | None = None
    order: list[str] | None = None
    delayed_connections: list[str] = field(default_factory=list)
    timing: Timing | None = None  # only with --profile (the key is then written last)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "realtime_factor": self.realtime_factor,
            "setup_time_s": self.setup_time_s,
            "kernel": self.kernel,
            "metrics": self.metrics,
            "metric_times_s": self.metric_times_s,
            **self.metric_extras,
            "trace_check": self.trace_check,
            "fault": self.fault,
            "realtime": self.realtime,
            "limits": self.limits,
            "interrupted_by": self.interrupted_by,
            "terminated_by": self.terminated_by,
            "cycle": self.cycle.to_json() if self.cycle else None,
            "order": self.order,
            "delayed_connections": self.delayed_connections,
        }
        if self.timing is not None:
            out["timing"] = self.timing.to_json()
        return out


@dataclass
class RunSummary:
    """One run's summary.json."""

    scenario: str
    status: RunStatus
    results: ResultFiles
    steps: int = 0
    end: RunEnd | None = None  # set when the run has ended
    error: str | None = None  # repr of the exception, status ``error`` only

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "status": RunStatus(self.status).value,
            "steps": self.steps,
            "results": self.results.to_json(),
        }
        if self.end is not None:
            out.update(self.end.to_json())
        if self.error is not None:
            out["error"] = self.error
        return out
