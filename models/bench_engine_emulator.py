"""EngineEmulator FMU: the HCU's engine commands to the engine motor's torque command (4.3)."""

from __future__ import annotations

from typing import Any

from benchfmu import BenchSlave
from benchphysics.engine import EngineEmulator as Emulator
from benchphysics.engine import EngineParams


class EngineEmulator(BenchSlave):
    description = (
        "Engine emulation on the engine motor: start/stop, idle PI, friction, torque/speed"
    )

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameters_from(EngineParams)
        self.bool_input("engine_on", "start (true) or stop (false) command from the HCU")
        self.bool_input("idle_switch", "idle control enabled")
        self.int_input("engine_mode", "0: torque mode, 1: speed mode")
        self.real_input("torque_request", "N.m", "HCU engine torque request (net, at the flange)")
        self.real_input("speed_request", "rad/s", "HCU engine speed target (speed mode)")
        self.real_input("idle_speed", "rad/s", "idle speed target", 67.54424205218055)
        self.real_input("engine_speed", "rad/s", "measured speed of the engine motor")
        self.real_input("flange_torque", "N.m", "measured torque the engine motor delivers")
        self.real_output("motor_torque_cmd", "N.m", "torque command to the engine motor")
        self.real_output("engine_torque", "N.m", "simulated engine torque T_eng_sim")
        self.real_output("idle_torque", "N.m", "idle-control torque (Eq. 16)")
        self.real_output("friction_torque", "N.m", "friction torque from the table")
        self.real_output("torque_limit", "N.m", "net torque the running engine can give now")
        self.real_output("engine_speed_rpm", "r/min", "measured engine speed in r/min")
        self.int_output("engine_state", "0: off, 1: cranking, 2: running")
        self._emu: Emulator | None = None

    def setup(self, step_size: float) -> None:
        self._emu = Emulator(self.make_params(EngineParams), step_size)

    def step(self, current_time: float, step_size: float) -> bool:
        emu = self._emu
        w = self.engine_speed
        self.motor_torque_cmd = emu.step(
            bool(self.engine_on),
            bool(self.idle_switch),
            int(self.engine_mode),
            self.torque_request,
            self.speed_request,
            self.idle_speed,
            w,
            self.flange_torque,
        )
        self.engine_torque = emu.engine_torque
        self.idle_torque = emu.idle_torque
        self.friction_torque = emu.friction_torque
        self.torque_limit = emu.torque_limit(w)
        # Not w * RPM_PER_RAD_S (benchphysics.units): that rounds differently in the last bit.
        self.engine_speed_rpm = w * 30.0 / 3.141592653589793
        self.engine_state = emu.state
        return True
