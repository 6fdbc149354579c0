"""The hybrid bench's metrics on hand-made signals (no FMU): each figure is known in advance."""

from __future__ import annotations

import numpy as np
import pytest

from benchphysics.units import RAD_S_PER_RPM as RPM
from orchestrator.observers.hevmetrics import EngineStartStop, EventLog, FinalValue, FullLoad

DT = 1e-3


def blocks(times: np.ndarray, data: np.ndarray, size: int = 700):
    """Feed in blocks of ``size`` steps, as the master does (a block edge falls mid-event)."""
    for i in range(0, len(times), size):
        yield i, times[i : i + size], data[i : i + size]


def test_engine_figures_from_a_trapezoid_speed_trace():
    # Command on at 1 s, off at 5 s; speed ramps 0 -> 645 r/min over 1 s from 1 s, holds with a
    # 4 r/min bump at 3 s, ramps down to 0 over 2 s from 5 s.
    t = (np.arange(8000) + 1) * DT
    cmd = ((t >= 1.0) & (t < 5.0)).astype(float)
    n = np.clip((t - 1.0) / 1.0, 0, 1) * 645.0
    n = np.where(t >= 5.0, np.clip(645.0 * (1 - (t - 5.0) / 2.0), 0, None), n)
    n = n + np.where(np.abs(t - 3.0) < 0.01, 4.0, 0.0)
    obs = EngineStartStop(0, 1, 645.0, 10.0, (2.0, 4.5), 1.0)
    for args in blocks(t, np.column_stack([n * RPM, cmd])):
        obs.on_block(*args)
    values, _ = obs.result()
    assert values["engine_start_time_s"] == pytest.approx(1.0 - 10.0 / 645.0, abs=DT)
    assert values["engine_idle_band_rpm"] == pytest.approx(4.0)
    assert values["engine_start_overshoot_rpm"] == pytest.approx(4.0)
    assert values["engine_stop_time_s"] == pytest.approx(2.0 * (1 - 1.0 / 645.0), abs=DT)


def test_full_load_share_intervals_and_part_load_error():
    t = (np.arange(10000) + 1) * DT
    flag = (((t > 2.0) & (t <= 3.0)) | (t > 9.5)).astype(float)
    ref = np.full_like(t, 10.0)
    act = ref - np.where(flag > 0, 5.0, 0.2)  # 18 km/h behind at full load, 0.72 otherwise
    obs = FullLoad(0, 1, 2)
    for args in blocks(t, np.column_stack([flag, ref, act])):
        obs.on_block(*args)
    values, _ = obs.result()
    assert values["full_load_share_pct"] == pytest.approx(15.0)
    assert values["velocity_error_max_part_load_kmh"] == pytest.approx(0.72)
    assert obs.extras()["full_load_intervals"] == [[2.001, 3.001], [9.501, 10.0]]
    one_block = FullLoad(0, None, None)  # several intervals inside one block
    one_block.on_block(0, t, np.column_stack([flag]))
    assert one_block.extras()["full_load_intervals"] == [[2.001, 3.001], [9.501, 10.0]]


def test_event_log_and_final_value():
    t = (np.arange(3000) + 1) * DT
    gear = np.where(t < 1.0, 2, np.where(t < 2.0, 3, 2)).astype(float)
    energy = t * 3.6e6
    log = EventLog(["pt.gear"], [0], np.array([2.0, 0.0]))
    final = FinalValue("regen_energy_kWh", 1, 1 / 3.6e6)
    for args in blocks(t, np.column_stack([gear, energy])):
        log.on_block(*args)
        final.on_block(*args)
    events = log.extras()["events"]
    assert [(e["time_s"], e["from"], e["to"]) for e in events] == [(1.0, 2, 3), (2.0, 3, 2)]
    assert final.result()[0]["regen_energy_kWh"] == pytest.approx(3.0)
