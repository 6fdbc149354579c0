"""Engine emulation on the engine motor (paper Sections 4.3 and 5.3, Figs. 14, 15 and 20).

A PMSM on the engine's flange stands in for the engine. Its torque command is

* stopped: the friction torque alone (pumping and accessory losses, a table over speed), so the
  motor runs down as the engine would;
* cranking (after the start command): a start torque against the friction, until the speed
  reaches ``start_handover`` of the idle speed;
* running, torque mode: idle-control torque (Eq. 16: PI on n_idle - n while the idle switch is
  on and n < n_idle, else 0) + friction + the combustion torque that delivers the HCU's (net)
  torque request (limited to the full-load curve; a request <= 0 is fuel cut). With
  inertia simulation on, that engine torque drives a virtual engine inertia (Eq. 17,
  ``n_tar = int (T_eng_sim - T_mot_act) / J_eng dt``) and a PI makes the motor track n_tar;
* running, speed mode: a PI from the HCU's target speed.
"""

from __future__ import annotations

from dataclasses import dataclass

from .control import PIController
from .params import check_ranges, param
from .tables import Table1D
from .units import RAD_S_PER_RPM

__all__ = [
    "EngineParams",
    "EngineEmulator",
    "OFF",
    "CRANKING",
    "RUNNING",
    "TORQUE_MODE",
    "SPEED_MODE",
]

OFF, CRANKING, RUNNING = 0, 1, 2
TORQUE_MODE, SPEED_MODE = 0, 1


@dataclass(frozen=True)
class EngineParams:
    """A 6.5 l city-bus diesel as the paper's bench might emulate it (the paper gives no data)."""

    friction_table: str = param(
        "0:30, 200:32, 645:38, 1000:48, 1500:62, 2000:80, 2500:100",
        "r/min:N.m",
        "friction torque (pumping and accessory losses) over engine speed",
    )
    full_load_table: str = param(
        "0:0, 600:450, 1000:800, 1700:800, 2300:660, 2500:0",
        "r/min:N.m",
        "largest combustion torque over engine speed (limits the HCU's torque command)",
    )
    idle_kp: float = param(8.0, "N.m.s/rad", "idle PI proportional gain (Eq. 16)", 0.0)
    idle_ki: float = param(60.0, "N.m/rad", "idle PI integral gain (Eq. 16)", 0.0)
    idle_torque_max: float = param(150.0, "N.m", "limit of the idle-control torque", 0.0)
    start_torque: float = param(110.0, "N.m", "cranking torque after the start command", 0.0)
    start_handover: float = param(
        0.9, "1", "share of the idle speed at which cranking hands over to idle control", 0.1, 1.0
    )
    inertia_simulation: bool = param(False, None, "simulate the engine inertia (Eq. 17)")
    engine_inertia: float = param(
        1.2, "kg.m2", "J_eng: inertia of the simulated engine (Eq. 17)", 0.0, lo_open=True
    )
    speed_kp: float = param(40.0, "N.m.s/rad", "speed PI proportional gain", 0.0)
    speed_ki: float = param(400.0, "N.m/rad", "speed PI integral gain", 0.0)
    motor_torque_max: float = param(
        1000.0, "N.m", "limit of the engine motor torque command", 0.0, lo_open=True
    )
    friction_fade_speed: float = param(
        1.0,
        "rad/s",
        "below this speed friction fades out, so the stopped motor does not reverse",
        0.0,
        lo_open=True,
    )

    def __post_init__(self) -> None:
        check_ranges(self)
        Table1D.parse(self.friction_table)
        Table1D.parse(self.full_load_table)


class EngineEmulator:
    """Engine commands from the HCU plus the measured motor speed -> engine motor torque command."""

    __slots__ = (
        "p",
        "state",
        "torque_cmd",
        "engine_torque",
        "idle_torque",
        "friction_torque",
        "speed_target",
        "_friction",
        "_full_load",
        "_idle_pi",
        "_speed_pi",
        "_dt",
    )

    def __init__(self, params: EngineParams, dt: float) -> None:
        self.p = params
        self._dt = dt
        self._friction = Table1D.parse(params.friction_table)
        self._full_load = Table1D.parse(params.full_load_table)
        self._idle_pi = PIController(
            params.idle_kp, params.idle_ki, dt, 0.0, params.idle_torque_max
        )
        lim = params.motor_torque_max
        self._speed_pi = PIController(params.speed_kp, params.speed_ki, dt, -lim, lim)
        self.state = OFF
        self.torque_cmd = 0.0
        self.engine_torque = 0.0  # T_eng_sim: the emulated engine's net flange torque
        self.idle_torque = 0.0
        self.friction_torque = 0.0
        self.speed_target = 0.0

    def friction(self, omega: float) -> float:
        """Friction torque on the flange at ``omega`` (opposes the motion; fades at standstill)."""
        w = abs(omega)
        f = self._friction(w / RAD_S_PER_RPM)
        fade = self.p.friction_fade_speed
        if w < fade:
            f *= w / fade
        return -f if omega > 0.0 else f if omega < 0.0 else 0.0

    def torque_limit(self, omega: float) -> float:
        """What the running engine can put on the flange at ``omega``: full load less friction."""
        if self.state != RUNNING:
            return 0.0
        return max(0.0, self._full_load(abs(omega) / RAD_S_PER_RPM) + self.friction(omega))

    def step(
        self,
        engine_on: bool,
        idle_switch: bool,
        mode: int,
        torque_request: float,
        speed_request: float,
        idle_speed: float,
        omega: float,
        flange_torque: float,
    ) -> float:
        """One control period; returns the engine motor torque command (N*m)."""
        p = self.p
        self._advance_state(engine_on, idle_speed, omega)
        t_fric = self.friction(omega)
        self.friction_torque = t_fric
        self.idle_torque = 0.0
        if self.state == OFF:
            cmd = t_fric
            self.engine_torque = t_fric
        elif self.state == CRANKING:
            cmd = p.start_torque + t_fric
            self.engine_torque = cmd
        elif mode == SPEED_MODE:
            cmd = self._speed_pi.update(speed_request - omega)
            self.engine_torque = cmd
        else:
            cmd = self._torque_mode(
                idle_switch, torque_request, idle_speed, omega, t_fric, flange_torque
            )
        lim = p.motor_torque_max
        self.torque_cmd = lim if cmd > lim else -lim if cmd < -lim else cmd
        return self.torque_cmd

    def _advance_state(self, engine_on: bool, idle_speed: float, omega: float) -> None:
        if not engine_on:
            self.state = OFF
        elif self.state == OFF:
            self.state = CRANKING
            self._idle_pi.reset()
        if self.state == CRANKING and omega >= self.p.start_handover * idle_speed:
            self.state = RUNNING
            self.speed_target = omega
            self._speed_pi.reset()

    def _torque_mode(
        self,
        idle_switch: bool,
        request: float,
        idle_speed: float,
        omega: float,
        t_fric: float,
        flange_torque: float,
    ) -> float:
        p = self.p
        if idle_switch and omega < idle_speed:  # Eq. 16
            self.idle_torque = self._idle_pi.update(idle_speed - omega)
        # The HCU asks for net flange torque, as of an engine ECU: the combustion torque adds
        # the friction to it (up to full load). No request is fuel cut: friction alone remains.
        full = self._full_load(abs(omega) / RAD_S_PER_RPM)
        t_comb = 0.0 if request <= 0.0 else request - t_fric
        t_comb = full if t_comb > full else t_comb
        t_eng = self.idle_torque + t_fric + t_comb
        self.engine_torque = t_eng
        if not p.inertia_simulation:
            return t_eng
        # Eq. 17: the virtual engine inertia accelerates under engine torque less the load the
        # motor actually carries; the motor tracks it (load fed forward, PI for the rest).
        self.speed_target += (t_eng - flange_torque) / p.engine_inertia * self._dt
        return flange_torque + self._speed_pi.update(self.speed_target - omega)
