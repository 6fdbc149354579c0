"""The engine emulator against hand-derived references (paper Eqs. 16, 17, Fig. 20)."""

from __future__ import annotations

import math

import pytest
from scipy.integrate import quad

from benchphysics.engine import CRANKING, OFF, RUNNING, EngineEmulator, EngineParams
from benchphysics.tables import Table1D, TableError
from benchphysics.units import RAD_S_PER_RPM as RPM

DT = 1e-3
IDLE = 645.0 * RPM


def free_flange(
    p: EngineParams,
    seconds: float,
    on: tuple[float, float],
    j: float = 1.2,
    torque_request: float = 0.0,
):
    """The emulator driving an ideal motor (no lag) on a free inertia j (clutch open)."""
    emu = EngineEmulator(p, DT)
    w, trace = 0.0, []
    for n in range(int(round(seconds / DT))):
        t = n * DT
        engine_on = on[0] <= t < on[1]
        cmd = emu.step(engine_on, engine_on, 0, torque_request, 0.0, IDLE, w, 0.0)
        w += cmd / j * DT
        trace.append((t + DT, w, emu.state))
    return emu, trace


def test_table_interpolates_and_holds_its_ends():
    t = Table1D.parse("0:30, 645:38, 1000:48")
    assert t(322.5) == pytest.approx(34.0)
    assert t(-5) == 30.0 and t(5000) == 48.0
    with pytest.raises(TableError, match="x:y"):
        Table1D.parse("0:30, 645")


def test_stop_time_is_the_friction_tables_integral():
    # J dw/dt = -f(w) from idle: t_stop = J * integral_0^idle dw / f(w), f the friction table
    # (plus the fade below 1 rad/s, which adds J * 1 rad/s / f(0) * ln(w_end) for the tail).
    p = EngineParams()
    j = 1.2
    fric = Table1D.parse(p.friction_table)
    expected, _ = quad(lambda w: j / fric(w / RPM), p.friction_fade_speed, IDLE, limit=200)
    emu = EngineEmulator(p, DT)
    emu.state = RUNNING
    w, t = IDLE, 0.0
    while w > p.friction_fade_speed:
        w += emu.step(False, False, 0, 0.0, 0.0, IDLE, w, 0.0) / j * DT
        t += DT
    assert emu.state == OFF
    assert t == pytest.approx(expected, abs=2 * DT)


def test_start_cranks_then_idles_within_the_band():
    _, trace = free_flange(EngineParams(), 14.0, (1.0, 20.0))
    reached = next(t for t, w, _ in trace if abs(w - IDLE) <= 10 * RPM)
    assert 1.0 < reached <= 2.5  # within 1.5 s of the command
    states = [s for t, _, s in trace if t > 1.0]
    assert states[0] == CRANKING and states[-1] == RUNNING
    idle = [w for t, w, _ in trace if t > 3.0]
    assert max(abs(w - IDLE) for w in idle) < 10 * RPM
    # Eq. 16: no idle torque above idle, so the speed never settles far above it.
    assert max(idle) < IDLE + 1 * RPM


def test_idle_torque_balances_friction_at_idle():
    # At idle the speed stays put, so on average the idle torque equals the friction there
    # (Eq. 16 switches it off above idle: it is a limit cycle, so we average over 1 s).
    p = EngineParams()
    emu = EngineEmulator(p, DT)
    w, idle_torques = 0.0, []
    for n in range(10000):
        w += emu.step(True, True, 0, 0.0, 0.0, IDLE, w, 0.0) / 1.2 * DT
        if n >= 9000:
            idle_torques.append(emu.idle_torque)
    fric_at_idle = Table1D.parse(p.friction_table)(645.0)
    assert sum(idle_torques) / len(idle_torques) == pytest.approx(fric_at_idle, rel=0.02)


def test_inertia_simulation_accelerates_like_the_engine_inertia():
    # Eq. 17 with the clutch open (no load): the motor (rotor inertia 0.3) must accelerate as
    # the simulated engine (1.2 kg m2) would under the same torque: alpha = T_eng / J_eng.
    p = EngineParams(inertia_simulation=True, engine_inertia=1.2)
    emu = EngineEmulator(p, DT)
    emu.state = RUNNING
    j_rotor, w = 0.3, 1000.0 * RPM
    emu.speed_target = w
    speeds = []
    for _ in range(500):
        cmd = emu.step(True, False, 0, 200.0, 0.0, IDLE, w, 0.0)
        w += cmd / j_rotor * DT
        speeds.append(w)
    alpha = (speeds[-1] - speeds[-101]) / (100 * DT)
    t_eng = emu.engine_torque
    assert alpha == pytest.approx(t_eng / 1.2, rel=0.02)


def test_speed_mode_tracks_the_target():
    p = EngineParams()
    emu = EngineEmulator(p, DT)
    emu.state = RUNNING
    w = IDLE
    for _ in range(3000):
        cmd = emu.step(True, True, 1, 0.0, 1200.0 * RPM, IDLE, w, 0.0)
        w += (cmd + emu.friction(w)) / 1.2 * DT
    assert w == pytest.approx(1200.0 * RPM, abs=1 * RPM)


def test_hcu_torque_is_net_and_limited_by_full_load():
    p = EngineParams()
    emu = EngineEmulator(p, DT)
    emu.state = RUNNING
    w = 1200.0 * RPM
    emu.step(True, True, 0, 300.0, 0.0, IDLE, w, 0.0)
    assert emu.engine_torque == pytest.approx(300.0)  # the friction is made up by combustion
    emu.step(True, True, 0, 5000.0, 0.0, IDLE, w, 0.0)
    full = Table1D.parse(p.full_load_table)(1200.0)
    assert emu.engine_torque == pytest.approx(full + emu.friction(w))
    assert emu.torque_limit(w) == pytest.approx(full + emu.friction(w))
    emu.step(True, True, 0, 0.0, 0.0, IDLE, w, 0.0)
    assert emu.engine_torque == pytest.approx(emu.friction(w))  # fuel cut: friction alone
    assert math.isclose(emu.friction(0.0), 0.0)
