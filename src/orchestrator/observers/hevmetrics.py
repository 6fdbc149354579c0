"""The hybrid bench's figures, defined once (docs/metrics.md lists them with the paper's).

Each is a :class:`MetricPart`: an observer with the ``on_block`` interface of
:mod:`orchestrator.cosim.master`, evaluated at every step, that gives its numbers (``result``)
and what is not a number (``extras``), composed by
:class:`orchestrator.observers.metrics.MetricsObserver`:

* :class:`EngineStartStop` (Fig. 20): ``engine_start_time_s`` from the start command (rising
  edge) to the first step within ``band_rpm`` of idle; ``engine_start_overshoot_rpm`` the largest
  speed above idle while the engine runs; ``engine_idle_band_rpm`` the largest |n - n_idle| in
  ``idle_window``; ``engine_idle_mean_rpm`` the mean there; ``engine_stop_time_s`` from the stop
  command (falling edge) to the first step below ``stop_threshold_rpm``.
* :class:`FullLoad` (Fig. 17): ``full_load_share_pct`` of the run's time with the full-load flag
  set, the merged ``full_load_intervals`` (s), and ``velocity_error_max_part_load_kmh``, the
  velocity error outside them.
* :class:`FinalValue`: the end value of an energy counter, ``regen_energy_kWh``.
* :class:`EventLog`: every change of the listed discrete signals (gear, clutch state, engine
  command), with the time and the old and new value.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from benchphysics.units import RPM_PER_RAD_S

__all__ = ["MetricPart", "EngineStartStop", "FullLoad", "FinalValue", "EventLog"]


class MetricPart(Protocol):
    """A part of the run metrics: sees every block, then reports.

    ``result`` gives values by summary.json key (``metrics``) and, for those that are a maximum
    or an event, the time it happened (``metric_times_s``); ``extras`` the top-level summary.json
    keys that are not numbers. A part with nothing of one kind returns it empty.
    """

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None: ...

    def result(self) -> tuple[dict[str, float], dict[str, float]]: ...

    def extras(self) -> dict[str, Any]: ...


class EngineStartStop(MetricPart):
    def __init__(
        self,
        speed_col: int,
        command_col: int,
        idle_rpm: float,
        band_rpm: float,
        window: tuple[float, float] | None,
        stop_threshold_rpm: float,
    ) -> None:
        self.speed_col, self.command_col = speed_col, command_col
        self.idle, self.band, self.window = idle_rpm, band_rpm, window
        self.stop_threshold = stop_threshold_rpm
        self._cmd = 0.0
        self._t_on: float | None = None
        self._t_off: float | None = None
        self.values: dict[str, float] = {}
        self.times: dict[str, float] = {}
        self._idle_sum = 0.0
        self._idle_n = 0

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        n = block[:, self.speed_col] * RPM_PER_RAD_S
        cmd = block[:, self.command_col]
        prev = np.concatenate([[self._cmd], cmd[:-1]])
        for i in np.flatnonzero((prev <= 0.5) & (cmd > 0.5)):
            self._t_on, self._t_off = float(times[i]), None
        for i in np.flatnonzero((prev > 0.5) & (cmd <= 0.5)):
            self._t_off = float(times[i])
        if len(cmd):
            self._cmd = float(cmd[-1])
        on = cmd > 0.5
        self._start(times, n, on)
        self._stop(times, n)
        if on.any():
            over = float(np.max(n[on])) - self.idle
            if over > self.values.get("engine_start_overshoot_rpm", -math.inf):
                self.values["engine_start_overshoot_rpm"] = over
        if self.window is not None:
            sel = (times >= self.window[0]) & (times <= self.window[1])
            if sel.any():
                dev = np.abs(n[sel] - self.idle)
                j = int(np.argmax(dev))
                if float(dev[j]) > self.values.get("engine_idle_band_rpm", -1.0):
                    self.values["engine_idle_band_rpm"] = float(dev[j])
                    self.times["engine_idle_band_rpm"] = float(times[sel][j])
                self._idle_sum += float(np.sum(n[sel]))
                self._idle_n += int(np.count_nonzero(sel))

    def _start(self, times: np.ndarray, n: np.ndarray, on: np.ndarray) -> None:
        if self._t_on is None or "engine_start_time_s" in self.values:
            return
        hit = np.flatnonzero(on & (times >= self._t_on) & (np.abs(n - self.idle) <= self.band))
        if len(hit):
            t = float(times[hit[0]])
            self.values["engine_start_time_s"] = t - self._t_on
            self.times["engine_start_time_s"] = t

    def _stop(self, times: np.ndarray, n: np.ndarray) -> None:
        if self._t_off is None or "engine_stop_time_s" in self.values:
            return
        hit = np.flatnonzero((times >= self._t_off) & (np.abs(n) <= self.stop_threshold))
        if len(hit):
            t = float(times[hit[0]])
            self.values["engine_stop_time_s"] = t - self._t_off
            self.times["engine_stop_time_s"] = t

    def result(self) -> tuple[dict[str, float], dict[str, float]]:
        values = dict(self.values)
        if self._idle_n:
            values["engine_idle_mean_rpm"] = self._idle_sum / self._idle_n
        return values, dict(self.times)

    def extras(self) -> dict[str, Any]:
        return {}


class FullLoad(MetricPart):
    def __init__(self, flag_col: int, v_ref_col: int | None, v_act_col: int | None) -> None:
        self.flag_col, self.ref_col, self.act_col = flag_col, v_ref_col, v_act_col
        self.steps = 0
        self.full_steps = 0
        self.intervals: list[list[float]] = []
        self._open: float | None = None
        self.err_max = 0.0
        self.err_at = 0.0

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        if not len(times):
            return
        full = block[:, self.flag_col] > 0.5
        self.steps += len(times)
        self.full_steps += int(np.count_nonzero(full))
        prev = np.concatenate([[self._open is not None], full[:-1]])
        for i in np.flatnonzero(full != prev):  # in time order: opens and closes alternate
            if full[i]:
                self._open = float(times[i])
            elif self._open is not None:
                self.intervals.append([round(self._open, 3), round(float(times[i]), 3)])
                self._open = None
        if self.ref_col is not None and self.act_col is not None:
            err = np.abs(block[:, self.ref_col] - block[:, self.act_col]) * 3.6
            err[full] = 0.0
            j = int(np.argmax(err))
            if float(err[j]) > self.err_max:
                self.err_max, self.err_at = float(err[j]), float(times[j])
        self._last = float(times[-1])

    def result(self) -> tuple[dict[str, float], dict[str, float]]:
        values = {"full_load_share_pct": 100.0 * self.full_steps / max(self.steps, 1)}
        times = {}
        if self.ref_col is not None:
            values["velocity_error_max_part_load_kmh"] = self.err_max
            times["velocity_error_max_part_load_kmh"] = self.err_at
        return values, times

    def extras(self) -> dict[str, Any]:
        intervals = list(self.intervals)
        if self._open is not None:
            intervals.append([round(self._open, 3), round(self._last, 3)])
        return {"full_load_intervals": intervals}


class FinalValue(MetricPart):
    def __init__(self, key: str, col: int, scale: float) -> None:
        self.key, self.col, self.scale = key, col, scale
        self.value = 0.0

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        if len(times):
            self.value = float(block[-1, self.col])

    def result(self) -> tuple[dict[str, float], dict[str, float]]:
        return {self.key: self.value * self.scale}, {}

    def extras(self) -> dict[str, Any]:
        return {}


class EventLog(MetricPart):
    def __init__(self, names: list[str], cols: list[int], initial: np.ndarray | None) -> None:
        self.names, self.cols = names, np.array(cols, dtype=np.intp)
        self._last = initial[self.cols] if initial is not None else None
        self.events: list[dict[str, Any]] = []

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        if not len(times):
            return
        vals = block[:, self.cols]
        start = self._last if self._last is not None else vals[0]
        prev = np.vstack([start[None, :], vals[:-1]])
        rows, which = np.nonzero(vals != prev)
        for r, k in sorted(zip(rows.tolist(), which.tolist())):
            self.events.append(
                {
                    "time_s": round(float(times[r]), 3),
                    "signal": self.names[k],
                    "from": _num(prev[r, k]),
                    "to": _num(vals[r, k]),
                }
            )
        self._last = vals[-1].copy()

    def result(self) -> tuple[dict[str, float], dict[str, float]]:
        return {}, {}

    def extras(self) -> dict[str, Any]:
        counts = {n: sum(1 for e in self.events if e["signal"] == n) for n in self.names}
        return {"events": self.events, "event_counts": counts}


def _num(x: float) -> float | int:
    return int(x) if float(x).is_integer() else float(x)
