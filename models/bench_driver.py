"""Driver FMU: follows the drive cycle in ``cycle_file`` with two pedals (paper Section 3.2).

The cycle has no default: a driver without one is refused at fmi2ExitInitializationMode, when the
parameters are final, with a message that names the built-in cycles (docs/models.md).
"""

from __future__ import annotations

from typing import Any

from benchfmu import BenchSlave
from benchphysics.cycles import BUILTIN, DriveCycle, load
from benchphysics.driver import DriverModel, DriverParams


class Driver(BenchSlave):
    description = "Driver model: velocity PI with feedforward and human pedal rates"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.string_parameter(
            "cycle_file", "drive cycle: CSV with columns time_s,speed_kmh, or a built-in name"
        )
        self.parameters_from(DriverParams)
        self.real_input("v_vehicle", "m/s", "vehicle speed the driver sees")
        self.real_output("accel_pedal", "1", "accelerator pedal, 0..1")
        self.real_output("brake_pedal", "1", "brake pedal, 0..1")
        self.real_output("v_cycle", "m/s", "drive cycle speed at the end of the step")
        self._model: DriverModel | None = None
        self._cycle: DriveCycle | None = None

    def _load_cycle(self) -> DriveCycle:
        if not self.cycle_file:
            raise ValueError(
                f"{self.instance_name}: parameter cycle_file is not set: set it to a built-in "
                f"cycle ({', '.join(BUILTIN)}) or a CSV file with columns time_s,speed_kmh"
            )
        return load(self.cycle_file)  # a name keeps an exported system (SSP) portable

    def exit_initialization_mode(self) -> None:
        self._cycle = self._load_cycle()  # refused here, not at the first step

    def setup(self, step_size: float) -> None:
        # a host that stepped on after a refused initialisation is refused again
        cycle = self._cycle if self._cycle is not None else self._load_cycle()
        self._model = DriverModel(self.make_params(DriverParams), cycle, step_size)

    def step(self, current_time: float, step_size: float) -> bool:
        model = self._model
        model.step(current_time, self.v_vehicle)
        self.accel_pedal = model.accel
        self.brake_pedal = model.brake
        self.v_cycle = model.cycle.speed_at(current_time + step_size)
        return True
