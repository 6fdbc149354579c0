"""The run metrics, defined once (docs/metrics.md says the same in words).

Every metric is evaluated at every step (1 kHz), not on the decimated recording.

* ``velocity_error_max_kmh``: max over the run of |v_cycle - v_vehicle|, in km/h.
* ``dyno_speed_error_max_rpm``: max of |omega_cm - omega_b|, target speed of the vehicle model
  against the actual dyno speed (Fig. 10), in r/min.
* ``torque_error_max_Nm``: max of |T_t - Tp|, the theoretical resistance torque of Eq. 14
  against the powertrain's true shaft torque (Fig. 11), in N*m.
* ``speed_error_max_pct`` / ``torque_error_max_pct``: max over the run of the error relative to
  the reference at that instant, ``100 |e(t)| / max(|ref(t)|, floor)``. The floor (100 r/min,
  20 N*m = 2 % of the torque meter's range) keeps near-zero references from dividing by zero.
* ``distance_km``: the vehicle model's distance at the end of the run.

Each maximum also reports when it happened (``metric_times_s``). The hybrid bench's figures
(engine start/stop, full load, regenerated energy, the event log) are defined in
:mod:`orchestrator.observers.hevmetrics` and composed here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from benchphysics.units import RPM_PER_RAD_S
from orchestrator.cosim.system import Plan
from orchestrator.observers.hevmetrics import (
    EngineStartStop,
    EventLog,
    FinalValue,
    FullLoad,
    MetricPart,
)
from orchestrator.scenario.model import MetricsSpec

__all__ = ["MetricDef", "DEFINITIONS", "MetricPart", "MetricsObserver", "compute_metrics"]


@dataclass(frozen=True)
class MetricDef:
    abs_key: str
    scale: float  # SI -> reported unit
    pct_key: str | None = None
    floor: float = 0.0  # SI: smallest |reference| a percentage divides by


DEFINITIONS: dict[str, MetricDef] = {
    "velocity": MetricDef("velocity_error_max_kmh", 3.6),
    "dyno_speed": MetricDef(
        "dyno_speed_error_max_rpm", RPM_PER_RAD_S, "speed_error_max_pct", 100.0 / RPM_PER_RAD_S
    ),
    "torque": MetricDef("torque_error_max_Nm", 1.0, "torque_error_max_pct", 20.0),
}


class MetricsObserver:
    """Accumulates the metrics block by block."""

    def __init__(self, plan: Plan, spec: MetricsSpec, initial: np.ndarray | None = None) -> None:
        self.pairs: list[tuple[MetricDef, int, int]] = []
        for name, d in DEFINITIONS.items():
            pair = getattr(spec, name)
            if pair is not None:
                self.pairs.append(
                    (d, plan.column(str(pair.reference)), plan.column(str(pair.actual)))
                )
        self.distance_col = plan.column(str(spec.distance)) if spec.distance else None
        self.values: dict[str, float] = {}
        self.times: dict[str, float] = {}
        self.distance_m = 0.0
        self.parts: list[MetricPart] = _hev_parts(plan, spec, initial)

    def _max(self, key: str, value: float, t: float) -> None:
        if key not in self.values or value > self.values[key]:
            self.values[key] = value
            self.times[key] = t

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        if len(times) == 0:
            return
        for d, ref_col, act_col in self.pairs:
            ref = block[:, ref_col]
            err = np.abs(ref - block[:, act_col])
            i = int(np.argmax(err))
            self._max(d.abs_key, float(err[i]) * d.scale, float(times[i]))
            if d.pct_key:
                rel = err / np.maximum(np.abs(ref), d.floor)
                j = int(np.argmax(rel))
                self._max(d.pct_key, 100.0 * float(rel[j]), float(times[j]))
        if self.distance_col is not None:
            self.distance_m = float(block[-1, self.distance_col])
        for part in self.parts:
            part.on_block(first_step, times, block)

    def result(self) -> tuple[dict[str, float], dict[str, float]]:
        out = dict(self.values)
        at = dict(self.times)
        if self.distance_col is not None:
            out["distance_km"] = self.distance_m / 1000.0
        for part in self.parts:
            values, times = part.result()
            out.update(values)
            at.update(times)
        return out, at

    def extras(self) -> dict[str, Any]:
        """What is not a number: full-load intervals, the event log (summary.json keys)."""
        out: dict[str, Any] = {}
        for part in self.parts:
            out.update(part.extras())
        return out


def _hev_parts(plan: Plan, spec: MetricsSpec, initial: np.ndarray | None) -> list[MetricPart]:
    parts: list[MetricPart] = []
    e = spec.engine
    if e is not None:
        parts.append(
            EngineStartStop(
                plan.column(str(e.speed)),
                plan.column(str(e.command)),
                e.idle_speed_rpm,
                e.band_rpm,
                e.idle_window,
                e.stop_threshold_rpm,
            )
        )
    if spec.full_load is not None:
        v = spec.velocity
        parts.append(
            FullLoad(
                plan.column(str(spec.full_load)),
                plan.column(str(v.reference)) if v else None,
                plan.column(str(v.actual)) if v else None,
            )
        )
    if spec.regen_energy is not None:
        parts.append(FinalValue("regen_energy_kWh", plan.column(str(spec.regen_energy)), 1 / 3.6e6))
    if spec.events:
        names = [str(s) for s in spec.events]
        parts.append(EventLog(names, [plan.column(n) for n in names], initial))
    return parts


def compute_metrics(
    times: np.ndarray, columns: dict[str, np.ndarray], spec: MetricsSpec
) -> dict[str, float]:
    """The same metrics from whole recorded arrays (for reading results back)."""
    names = list(columns)
    index = {n: i for i, n in enumerate(names)}

    class _P:  # the minimal Plan interface the observer uses
        @staticmethod
        def column(sig: str) -> int:
            return index[sig]

    obs = MetricsObserver(_P(), spec)  # type: ignore[arg-type]
    obs.on_block(0, times, np.column_stack([columns[n] for n in names]))
    return obs.result()[0]
