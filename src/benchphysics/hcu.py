"""The hybrid control unit of the bus (paper Section 5.2, Figs. 18 and 21): rules, not optimisation.

* Pedal to demand torque at the output shaft, ``T_dem = a min(T_max, P_max / w_out)``, as a
  vehicle HCU maps the pedal to wheel torque: the same pedal asks the same of every gear. It is
  divided by the gear ratio for the gearbox input; what the engine and the motor cannot give
  there is the full load.
* Launch on the motor alone. The engine starts when the vehicle speed or the demand calls for it
  and idles while the clutch is open.
* The clutch closes when the gearbox input shaft turns faster than idle (plus a margin) and
  opens again when it has been below idle for ``clutch_open_delay``. Before it closes, the
  engine is put in speed mode to meet the input shaft's speed, so that it engages with little
  slip; then back to torque mode.
* Clutch locked: the engine delivers the demand alone (its torque request ramps in after the
  clutch locks); the motor adds only what the engine cannot give.
* Brake pedal: the motor regenerates, the engine gets no torque request (fuel cut).
* Starts in 2nd gear; shifts up by vehicle speed at a threshold that rises with the pedal, and
  down by vehicle speed; one change at a time, none while the gearbox is shifting.

Every threshold is a field of :class:`HcuRules`, so a scenario changes the rules as parameters;
the shift schedule is a table per gear (``"2:12, 3:24"``: up from 2nd at 12 km/h ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .control import RateLimiter
from .params import check_ranges, param
from .tables import Table1D
from .units import RAD_S_PER_RPM

__all__ = [
    "HcuRules",
    "HybridControlUnit",
    "STANDSTILL",
    "ELECTRIC",
    "HYBRID",
    "BRAKING",
    "TORQUE_MODE",
    "SPEED_MODE",
]

KMH = 1.0 / 3.6
STANDSTILL, ELECTRIC, HYBRID, BRAKING = 0, 1, 2, 3
TORQUE_MODE, SPEED_MODE = 0, 1


@dataclass(frozen=True)
class HcuRules:
    idle_speed: float = param(645.0, "r/min", "engine idle speed sent to the engine emulator", 0.0)
    demand_torque_max: float = param(
        4000.0, "N.m", "output shaft torque asked for at full pedal", 0.0, lo_open=True
    )
    demand_power_max: float = param(
        250e3, "W", "output shaft power asked for at full pedal", 0.0, lo_open=True
    )
    engine_torque_rate: float = param(
        3000.0,
        "N.m/s",
        "how fast the engine torque request rises once the clutch is locked",
        0.0,
        lo_open=True,
    )
    engine_start_speed: float = param(
        4.0, "km/h", "the engine starts when the vehicle is faster than this", 0.0
    )
    engine_start_demand: float = param(
        0.9, "1", "... or when the demand exceeds this share of the motor's torque limit", 0.0
    )
    engine_stop_delay: float = param(
        0.0, "s", "stop the engine after this long at a standstill (0: keep idling)", 0.0
    )
    clutch_close_margin: float = param(
        100.0, "r/min", "the clutch closes when the gearbox input exceeds idle by this", 0.0
    )
    clutch_open_delay: float = param(
        0.2, "s", "the input shaft must stay below idle this long before the clutch opens", 0.0
    )
    sync_tolerance: float = param(
        30.0, "r/min", "engine and input shaft speeds must agree this well to close", 0.0
    )
    regen_torque_full_brake: float = param(
        600.0, "N.m", "motor braking torque asked for at full brake pedal", 0.0
    )
    start_gear: float = param(2.0, "1", "gear at standstill and at launch", 1.0)
    top_gear: float = param(5.0, "1", "highest gear", 1.0)
    upshift_light: str = param(
        "2:12, 3:24, 4:36", "gear:km/h", "shift up from GEAR above this speed, pedal released"
    )
    upshift_full: str = param(
        "2:20, 3:34, 4:48", "gear:km/h", "shift up from GEAR above this speed, pedal floored"
    )
    downshift: str = param("3:6, 4:20, 5:31", "gear:km/h", "shift down from GEAR below this speed")
    shift_delay: float = param(1.0, "s", "least time between two gear changes", 0.0)
    test_engine_start: float = param(
        -1.0, "s", "bench engine test: start command at this time (< 0: drive by the rules)"
    )
    test_engine_stop: float = param(-1.0, "s", "bench engine test: stop command at this time")
    standstill_speed: float = param(0.5, "km/h", "below this the vehicle is at a standstill", 0.0)

    def __post_init__(self) -> None:
        check_ranges(self)
        for name in ("upshift_light", "upshift_full", "downshift"):
            Table1D.parse(getattr(self, name))


class HybridControlUnit:
    __slots__ = (
        "p",
        "mode",
        "engine_on",
        "clutch_closed",
        "gear",
        "torque_demand",
        "motor_torque_cmd",
        "engine_torque_cmd",
        "full_load",
        "_up_lo",
        "_up_hi",
        "_down",
        "_since_shift",
        "_standstill_time",
        "_engine_ramp",
        "_dt",
        "_t",
        "_below_idle",
        "engine_mode",
        "speed_request",
    )

    def __init__(self, rules: HcuRules, dt: float) -> None:
        self.p = rules
        self._up_lo = Table1D.parse(rules.upshift_light)
        self._up_hi = Table1D.parse(rules.upshift_full)
        self._down = Table1D.parse(rules.downshift)
        self._dt = dt
        self._t = 0.0
        self._below_idle = 0.0
        self.engine_mode = TORQUE_MODE
        self.speed_request = 0.0
        self._engine_ramp = RateLimiter(rules.engine_torque_rate, 1e6, dt)
        self._since_shift = math.inf
        self._standstill_time = 0.0
        self.mode = STANDSTILL
        self.engine_on = False
        self.clutch_closed = False
        self.gear = int(rules.start_gear)
        self.torque_demand = 0.0
        self.motor_torque_cmd = 0.0
        self.engine_torque_cmd = 0.0
        self.full_load = False

    @property
    def idle_omega(self) -> float:
        return self.p.idle_speed * RAD_S_PER_RPM

    def step(
        self,
        accel: float,
        brake: float,
        v_vehicle: float,
        shaft_speed: float,
        gear_ratio: float,
        input_speed: float,
        engine_speed: float,
        motor_limit: float,
        engine_limit: float,
        engine_running: bool,
        clutch_locked: bool,
        shifting: bool,
    ) -> None:
        """Decide the commands for the coming step from the pedals and the powertrain's state."""
        p = self.p
        a = 0.0 if accel < 0.0 else 1.0 if accel > 1.0 else accel
        b = 0.0 if brake < 0.0 else 1.0 if brake > 1.0 else brake
        v_kmh = v_vehicle / KMH
        w_out = abs(shaft_speed)
        t_full = p.demand_torque_max
        if w_out * t_full > p.demand_power_max:
            t_full = p.demand_power_max / w_out
        self.torque_demand = a * t_full
        i_g = gear_ratio if gear_ratio > 0.0 else 1.0
        demand = self.torque_demand / i_g  # at the gearbox input
        self._engine_rule(v_kmh, demand, motor_limit)
        self._clutch_rule(input_speed, engine_speed, engine_running)
        self._gear_rule(v_kmh, a, shifting)
        if b > 0.0:
            self.mode = BRAKING
            self.motor_torque_cmd = -b * p.regen_torque_full_brake
            self.engine_torque_cmd = self._engine_ramp.step(0.0)
            self.full_load = False
            return
        if clutch_locked:
            self.mode = HYBRID
            t_e = self._engine_ramp.step(demand if demand < engine_limit else engine_limit)
            self.engine_torque_cmd = t_e
            self.motor_torque_cmd = demand - t_e
        else:
            self.mode = ELECTRIC if v_kmh >= p.standstill_speed or demand > 0.0 else STANDSTILL
            self.engine_torque_cmd = self._engine_ramp.step(0.0)
            self.motor_torque_cmd = demand
        avail = motor_limit + (engine_limit if clutch_locked else 0.0)
        self.full_load = demand > 0.0 and demand > 0.99 * avail

    def _clutch_rule(self, input_speed: float, engine_speed: float, running: bool) -> None:
        p = self.p
        idle = self.idle_omega
        self.engine_mode = TORQUE_MODE
        if not (self.engine_on and running):
            self.clutch_closed = False
            return
        if input_speed < idle:
            self._below_idle += self._dt
            if self._below_idle >= p.clutch_open_delay:
                self.clutch_closed = False
            return
        self._below_idle = 0.0
        if self.clutch_closed or input_speed <= idle + p.clutch_close_margin * RAD_S_PER_RPM:
            return
        # Engage: first bring the engine to the input shaft's speed (speed mode), then close.
        if abs(engine_speed - input_speed) <= p.sync_tolerance * RAD_S_PER_RPM:
            self.clutch_closed = True
        else:
            self.engine_mode = SPEED_MODE
            self.speed_request = input_speed

    def _engine_rule(self, v_kmh: float, demand: float, motor_limit: float) -> None:
        p = self.p
        t = self._t
        self._t = t + self._dt
        if p.test_engine_start >= 0.0:  # the bench's engine start/stop test (Fig. 20)
            self.engine_on = p.test_engine_start <= t and not (0.0 <= p.test_engine_stop <= t)
            return
        if v_kmh < p.standstill_speed:
            self._standstill_time += self._dt
        else:
            self._standstill_time = 0.0
        if not self.engine_on:
            if v_kmh > p.engine_start_speed or demand > p.engine_start_demand * motor_limit:
                self.engine_on = True
        elif p.engine_stop_delay > 0.0 and self._standstill_time >= p.engine_stop_delay:
            self.engine_on = False

    def _gear_rule(self, v_kmh: float, a: float, shifting: bool) -> None:
        p = self.p
        self._since_shift += self._dt
        if shifting or self._since_shift < p.shift_delay:
            return
        g = self.gear
        if v_kmh < p.standstill_speed:
            target = int(p.start_gear)
        else:
            target = g
            up = _at(self._up_lo, g)
            if up is not None and g < p.top_gear:
                up_hi = _at(self._up_hi, g)
                threshold = up + a * ((up_hi if up_hi is not None else up) - up)
                if v_kmh > threshold:
                    target = g + 1
            down = _at(self._down, g)
            if target == g and down is not None and v_kmh < down:
                target = g - 1
        if target != g:
            self.gear = target
            self._since_shift = 0.0


def _at(table: Table1D, gear: int) -> float | None:
    return table.lookup(float(gear))
