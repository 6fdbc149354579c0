"""The speed-trace tolerance band and the violation bookkeeping, against hand-derived cases."""

from __future__ import annotations

import numpy as np
import pytest

from benchphysics.cycles import DriveCycle
from orchestrator.observers.tracecheck import TraceCheckObserver, format_trace_check, tolerance_band

KMH = 1 / 3.6


def test_band_takes_the_extremes_within_one_second():
    # 0 km/h until 10 s, a ramp to 36 km/h (10 m/s) at 20 s, then constant.
    c = DriveCycle("ramp", [0, 10, 20, 40], [0, 0, 36, 36])
    h = 0.001
    t = (np.arange(40_000) + 1) * h
    lo, hi = tolerance_band(c, t, h, 2 * KMH, 1.0)
    at = {x: int(round(x / h)) - 1 for x in (5.0, 10.0, 15.0, 19.5, 30.0)}
    assert hi[at[5.0]] == pytest.approx(2 * KMH) and lo[at[5.0]] == pytest.approx(-2 * KMH)
    # On the ramp (1 m/s^2) the window [t-1, t+1] spans 2 m/s of trace.
    assert hi[at[15.0]] == pytest.approx(6.0 + 2 * KMH)
    assert lo[at[15.0]] == pytest.approx(4.0 - 2 * KMH)
    assert hi[at[10.0]] == pytest.approx(1.0 + 2 * KMH) and lo[at[10.0]] == pytest.approx(-2 * KMH)
    assert hi[at[19.5]] == pytest.approx(10.0 + 2 * KMH)  # the top of the ramp is within 1 s
    assert lo[at[19.5]] == pytest.approx(8.5 - 2 * KMH)
    assert lo[at[30.0]] == pytest.approx(10.0 - 2 * KMH)


def _run(observer: TraceCheckObserver, v: np.ndarray, block: int) -> None:
    h = observer.h
    for first in range(0, len(v), block):
        rows = v[first : first + block, None]
        observer.on_block(first, (np.arange(first, first + len(rows)) + 1) * h, rows)


@pytest.mark.parametrize("block", [1000, 1999, 137, 10, 1])
def test_violations_are_counted_and_located_across_blocks(block):
    c = DriveCycle("flat", [0, 100], [36, 36])  # 10 m/s
    h = 0.01
    n = 10_000
    v = np.full(n, 10.0)
    v[999:1499] = 10.0 + 3 * KMH  # 3 km/h too fast from t = 10.00 s to 14.99 s
    v[4999:5000] = 10.0 - 2.5 * KMH  # one sample too slow at t = 50 s
    v[8000:8100] = 10.0 + 1.9 * KMH  # inside the band
    obs = TraceCheckObserver(c, "x.v", 0, 0.0, h, n)
    _run(obs, v, block)
    r = obs.result()
    assert r["violations"] == 2
    assert r["violation_intervals_s"] == [
        [pytest.approx(10.0), pytest.approx(14.99)],
        [pytest.approx(50.0), pytest.approx(50.0)],
    ]
    assert r["time_outside_s"] == pytest.approx(5.01)
    assert r["share_outside_pct"] == pytest.approx(100 * 501 / n)
    assert "2 violations" in format_trace_check(r)[0]


def test_a_violation_running_to_the_end_is_closed():
    c = DriveCycle("flat", [0, 100], [36, 36])
    obs = TraceCheckObserver(c, "x.v", 0, 0.0, 0.1, 100)
    v = np.full(100, 10.0)
    v[90:] = 0.0
    _run(obs, v, 7)
    assert obs.result()["violation_intervals_s"] == [[pytest.approx(9.1), pytest.approx(10.0)]]
