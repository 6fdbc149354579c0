"""The hybrid powertrain plant and the HCU rules, without FMI."""

from __future__ import annotations

import pytest

from benchphysics.hcu import BRAKING, ELECTRIC, HYBRID, SPEED_MODE, HcuRules, HybridControlUnit
from benchphysics.hev import LOCKED, OPEN, SLIPPING, HevParams, HevPowertrainModel, bus_motor
from benchphysics.units import RAD_S_PER_RPM as RPM

DT = 1e-3


def plant(**kw) -> HevPowertrainModel:
    return HevPowertrainModel(HevParams(**kw), bus_motor(), DT)


def test_motor_torque_reaches_the_shaft_through_ratio_and_efficiency():
    pt = plant()
    for _ in range(200):  # 20 motor time constants
        tp = pt.step(300.0, 0.0, False, 2, 10.0)
    assert tp == pytest.approx(300.0 * 3.0 * 0.96, rel=1e-6)
    assert pt.motor_speed == pytest.approx(30.0)
    for _ in range(200):
        tp = pt.step(-300.0, 0.0, False, 2, 10.0)
    assert tp == pytest.approx(-300.0 * 3.0 / 0.96, rel=1e-6)  # regeneration: losses reversed


def test_motor_power_limit_applies_at_the_gearbox_input():
    pt = plant()
    for _ in range(200):
        pt.step(600.0, 0.0, False, 2, 100.0)  # input 300 rad/s: 90 kW / 300 = 300 N*m
    assert pt.motor.torque == pytest.approx(300.0, rel=1e-6)


def test_gear_change_interrupts_the_torque_for_ramps_and_neutral():
    pt = plant()
    for _ in range(100):
        pt.step(300.0, 0.0, False, 2, 10.0)
    torques = [pt.step(300.0, 0.0, False, 3, 10.0) for _ in range(400)]
    zero = [t for t in torques if t == 0.0]
    assert len(zero) == pytest.approx(200, abs=2)  # 0.2 s neutral
    assert pt.gear == 3 and not pt.shifting
    assert torques[-1] == pytest.approx(300.0 * 1.9 * 0.96, rel=1e-3)


def test_clutch_slips_then_locks_and_engine_follows_the_input_shaft():
    pt = plant()
    pt.engine_speed = 645 * RPM
    states = []
    for _ in range(1000):
        pt.step(0.0, 0.0, True, 2, 30.0)  # input shaft 90 rad/s, faster than the engine
        states.append(pt.clutch_state)
    assert SLIPPING in states and states[-1] == LOCKED
    assert pt.engine_speed == pytest.approx(90.0)
    for _ in range(100):
        pt.step(0.0, 0.0, False, 2, 30.0)
    assert pt.clutch_state == OPEN


def hcu_step(h: HybridControlUnit, **kw):
    args = dict(
        accel=0.0,
        brake=0.0,
        v_vehicle=0.0,
        shaft_speed=0.0,
        gear_ratio=3.0,
        input_speed=0.0,
        engine_speed=0.0,
        motor_limit=600.0,
        engine_limit=0.0,
        engine_running=False,
        clutch_locked=False,
        shifting=False,
    )
    args.update(kw)
    h.step(**args)


def test_launch_is_electric_and_the_engine_starts_above_its_speed():
    h = HybridControlUnit(HcuRules(), DT)
    hcu_step(h, accel=0.3, v_vehicle=1.0 / 3.6)
    assert h.mode == ELECTRIC and not h.engine_on and h.gear == 2
    assert h.motor_torque_cmd == pytest.approx(0.3 * 4000.0 / 3.0)
    hcu_step(h, accel=0.3, v_vehicle=5.0 / 3.6)
    assert h.engine_on and not h.clutch_closed


def test_clutch_closes_after_speed_sync_above_idle_and_opens_below():
    h = HybridControlUnit(HcuRules(), DT)
    h.engine_on = True
    hcu_step(
        h, v_vehicle=8 / 3.6, input_speed=800 * RPM, engine_speed=645 * RPM, engine_running=True
    )
    assert not h.clutch_closed and h.engine_mode == SPEED_MODE  # sync first
    assert h.speed_request == pytest.approx(800 * RPM)
    hcu_step(
        h, v_vehicle=8 / 3.6, input_speed=800 * RPM, engine_speed=790 * RPM, engine_running=True
    )
    assert h.clutch_closed
    for _ in range(150):
        hcu_step(
            h,
            v_vehicle=5 / 3.6,
            input_speed=600 * RPM,
            engine_speed=600 * RPM,
            engine_running=True,
            clutch_locked=True,
        )
    assert h.clutch_closed  # below idle for less than 0.2 s
    for _ in range(60):
        hcu_step(
            h,
            v_vehicle=5 / 3.6,
            input_speed=600 * RPM,
            engine_speed=600 * RPM,
            engine_running=True,
            clutch_locked=True,
        )
    assert not h.clutch_closed


def test_locked_engine_drives_alone_and_brake_regenerates():
    h = HybridControlUnit(HcuRules(engine_torque_rate=1e9), DT)
    hcu_step(
        h,
        accel=0.3,
        v_vehicle=20 / 3.6,
        engine_limit=700.0,
        clutch_locked=True,
        engine_running=True,
    )
    assert h.mode == HYBRID
    assert h.engine_torque_cmd == pytest.approx(400.0) and h.motor_torque_cmd == 0.0
    hcu_step(
        h,
        accel=1.0,
        v_vehicle=20 / 3.6,
        engine_limit=700.0,
        clutch_locked=True,
        engine_running=True,
    )
    assert h.engine_torque_cmd == 700.0 and h.motor_torque_cmd == pytest.approx(4000 / 3 - 700)
    hcu_step(h, brake=0.5, v_vehicle=20 / 3.6, clutch_locked=True, engine_running=True)
    assert h.mode == BRAKING and h.motor_torque_cmd == -300.0 and h.engine_torque_cmd == 0.0


def test_shift_schedule_rises_with_the_pedal():
    rules = HcuRules(shift_delay=0.0)
    light, full = HybridControlUnit(rules, DT), HybridControlUnit(rules, DT)
    hcu_step(light, accel=0.0, v_vehicle=14 / 3.6)
    hcu_step(full, accel=1.0, v_vehicle=14 / 3.6)
    assert light.gear == 3 and full.gear == 2  # up at 12 km/h released, 20 km/h floored
    h = HybridControlUnit(rules, DT)
    h.gear = 4
    hcu_step(h, v_vehicle=15 / 3.6)
    assert h.gear == 3  # down from 4th below 20 km/h
