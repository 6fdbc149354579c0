"""The regulatory speed-trace check: time outside the +-2 km/h, +-1 s tolerance band.

The band is the one of UNECE R83 / GTR 15 and EPA 40 CFR 86.115: at time t the upper limit is
the highest point of the cycle trace within [t - 1 s, t + 1 s] plus 2 km/h, the lower limit the
lowest point in that window minus 2 km/h. The vehicle speed is checked at the end of every step,
as the metrics are. The trace is sampled on the step grid to find the window extremes; for cycles
whose points lie on whole milliseconds (all built-in ones) that is exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from benchphysics.cycles import KMH, DriveCycle

__all__ = ["tolerance_band", "TraceCheckObserver", "format_trace_check", "MAX_LISTED"]

MAX_LISTED = 1000  # violation intervals listed in summary.json; the count covers all
CHUNK_STEPS = 1000  # steps checked at once (blocks smaller than this are gathered first)


def tolerance_band(
    cycle: DriveCycle, times: np.ndarray, h: float, speed_tol: float, time_tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits (m/s) at ``times`` (equally spaced by ``h``)."""
    w = int(round(time_tol / h))
    grid = times[0] + np.arange(-w, len(times) + w) * h
    v = np.interp(grid, np.asarray(cycle.times), np.asarray(cycle.speeds))
    size = 2 * w + 1
    upper = maximum_filter1d(v, size, mode="nearest")[w : w + len(times)] + speed_tol
    lower = minimum_filter1d(v, size, mode="nearest")[w : w + len(times)] - speed_tol
    return lower, upper


@dataclass
class _Interval:
    start: float
    end: float


class TraceCheckObserver:
    """Counts the steps whose vehicle speed leaves the band and collects the intervals."""

    def __init__(
        self,
        cycle: DriveCycle,
        signal: str,
        column: int,
        t0: float,
        h: float,
        n_steps: int,
        speed_tol_kmh: float = 2.0,
        time_tol_s: float = 1.0,
    ) -> None:
        self.signal = signal
        self.column = column
        self.h = h
        self.speed_tol_kmh = speed_tol_kmh
        self.time_tol_s = time_tol_s
        # The band is computed chunk by chunk (over the chunk's steps and 1 s either side), so
        # that memory does not grow with the length of the run. Small blocks (10 steps in real
        # time) are gathered into chunks of CHUNK_STEPS first: the band's cost is mostly its
        # 2 s of margin, which per 10 ms block would be a fifth of a real-time step.
        self.cycle = cycle
        self.steps = 0
        self.outside = 0
        self.intervals: list[_Interval] = []
        self.count = 0
        self._open = False  # the last step seen was outside
        self._t = np.empty(2 * CHUNK_STEPS)
        self._v = np.empty(2 * CHUNK_STEPS)
        self._filled = 0

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        n = len(times)
        if n == 0:
            return
        v = block[:, self.column]
        if self._filled + n > len(self._t):
            self._flush()
        if self._filled == 0 and n >= CHUNK_STEPS:
            self._check(times, v)
            return
        f = self._filled
        self._t[f : f + n] = times
        self._v[f : f + n] = v
        self._filled = f + n
        if self._filled >= CHUNK_STEPS:
            self._flush()

    def _flush(self) -> None:
        if self._filled:
            self._check(self._t[: self._filled], self._v[: self._filled])
            self._filled = 0

    def _check(self, times: np.ndarray, v: np.ndarray) -> None:
        """Steps at ``times`` (consecutive, from where the last check ended) with speeds ``v``."""
        n = len(times)
        lower, upper = tolerance_band(
            self.cycle, times, self.h, self.speed_tol_kmh * KMH, self.time_tol_s
        )
        out = (v < lower) | (v > upper)
        self.steps += n
        self.outside += int(np.count_nonzero(out))
        edges = np.diff(np.concatenate(([self._open], out, [False])).astype(np.int8))
        starts = np.flatnonzero(edges == 1)
        ends = np.flatnonzero(edges == -1) - 1  # index of the last outside step of each run
        if self._open:  # the run open at the end of the last block ends first
            e0, ends = ends[0], ends[1:]
            if e0 >= 0 and self.count <= MAX_LISTED:
                self.intervals[-1].end = float(times[e0])
        for s, e in zip(starts, ends):
            self.count += 1
            if len(self.intervals) < MAX_LISTED:
                self.intervals.append(_Interval(float(times[s]), float(times[e])))
        self._open = bool(out[-1])

    def result(self) -> dict[str, Any]:
        self._flush()
        return {
            "signal": self.signal,
            "speed_tolerance_kmh": self.speed_tol_kmh,
            "time_tolerance_s": self.time_tol_s,
            "steps_checked": self.steps,
            "time_outside_s": round(self.outside * self.h, 6),
            "share_outside_pct": 100.0 * self.outside / self.steps if self.steps else 0.0,
            "violations": self.count,
            "violation_intervals_s": [[i.start, i.end] for i in self.intervals],
        }


def format_trace_check(tc: dict[str, Any], listed: int = 5) -> list[str]:
    """Report lines: the share outside the band and the first violations."""
    head = (
        f"trace check (+-{tc['speed_tolerance_kmh']:g} km/h, +-{tc['time_tolerance_s']:g} s):"
        f" {tc['share_outside_pct']:.3f} % of the time outside ({tc['time_outside_s']:.3f} s,"
        f" {tc['violations']} violation{'s' if tc['violations'] != 1 else ''})"
    )
    lines = [head]
    for start, end in tc["violation_intervals_s"][:listed]:
        lines.append(f"  outside from {start:.3f} s to {end:.3f} s")
    if tc["violations"] > listed:
        lines.append(f"  ... {tc['violations'] - listed} more in summary.json")
    return lines
