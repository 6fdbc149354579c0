"""A system of FMUs as the benchmark runners see it: read from a scenario file, set up with fmpy.

Every runner takes its system from the same scenario YAML the orchestrator runs, so all of them
step the same FMUs with the same parameters, connections, step and stop time. The scenario is
loaded and checked by the orchestrator's own loader (that is setup, not the loop being
measured); the stepping order is the orchestrator's Gauss-Seidel order (``stepping``).

Runners report ``Samples``: all Real outputs of all units every ``every`` steps (not at t0). The
harness compares them between runners: a runner that computes something else is not measured.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription, ModelVariable

from orchestrator.cosim.system import stepping
from orchestrator.fmi.unit import FmuLog, Unit
from orchestrator.run.runner import Prepared
from orchestrator.scenario.model import Connection, Scenario, load_scenario

__all__ = ["System", "Samples", "Stopwatch", "load_system", "open_fmus", "run_blocks"]


class Stopwatch:
    """Wall and CPU time (all threads of the process) of the measured parts only.

    On a shared machine the wall time includes waiting for the core; the CPU time does not, so
    the two together tell a slow runner from a busy machine.
    """

    def __init__(self) -> None:
        self.wall = 0.0
        self.cpu = 0.0
        self._w = self._c = 0.0

    def __enter__(self) -> Stopwatch:
        self._w, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall += time.perf_counter() - self._w
        self.cpu += time.process_time() - self._c

    def result(self, steps: int, samples: Samples) -> dict[str, Any]:
        return {
            "steps": steps,
            "loop_s": self.wall,
            "loop_cpu_s": self.cpu,
            "samples": samples.as_dict(),
        }


@dataclass
class Samples:
    """Values of ``names`` at ``times``: one row per sample, every ``every`` steps."""

    every: int
    names: list[str]
    times: list[float] = field(default_factory=list)
    values: list[list[float]] = field(default_factory=list)

    def add(self, t: float, row: list[float]) -> None:
        self.times.append(t)
        self.values.append([float(v) for v in row])

    def as_dict(self) -> dict[str, Any]:
        return {
            "every": self.every,
            "names": self.names,
            "times": self.times,
            "values": self.values,
        }


@dataclass
class System:
    scenario: Scenario
    order: list[str]  # Gauss-Seidel stepping order, as the orchestrator's
    links: list[Connection]
    descriptions: dict[str, ModelDescription]
    values: dict[str, dict[str, Any]]  # per unit: parameters and start values to set
    start_time: float
    stop_time: float
    n_steps: int

    @property
    def step(self) -> float:
        return self.scenario.step

    def fmu_path(self, unit: str) -> Path:
        return self.scenario.fmu_path(unit)

    def real_outputs(self, unit: str) -> list[ModelVariable]:
        md = self.descriptions[unit]
        return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]

    def variable(self, unit: str, name: str) -> ModelVariable:
        md = self.descriptions[unit]
        return next(v for v in md.modelVariables if v.name == name)

    def inputs_of(self, unit: str) -> list[Connection]:
        return [c for c in self.links if c.dst.unit == unit]

    @property
    def output_names(self) -> list[str]:
        return [f"{u}.{v.name}" for u in self.order for v in self.real_outputs(u)]

    def samples(self, every: int) -> Samples:
        return Samples(every, self.output_names)

    def time_of(self, n: int) -> float:
        """Time at the start of step ``n``: ``t0 + n h``, as the orchestrator computes it."""
        return self.start_time + n * self.step


def load_system(path: Path, work: Path, overrides: list[str] | None = None) -> System:
    """Load and check a scenario; a cycle, if any, is written to ``work`` for the driver FMU."""
    scenario = load_scenario(path, list(overrides or []))
    prep = Prepared(scenario)
    values = {name: {**spec.parameters, **spec.start} for name, spec in scenario.fmus.items()}
    if prep.cycle is not None:
        work.mkdir(parents=True, exist_ok=True)
        cycle = work / "cycle.csv"
        prep.cycle.to_csv(cycle)
        values[scenario.cycle_parameter.unit][scenario.cycle_parameter.var] = str(cycle.resolve())
    return System(
        scenario=scenario,
        order=stepping(scenario)[0],
        links=list(scenario.connections),
        descriptions=prep.descriptions,
        values=values,
        start_time=scenario.start_time,
        stop_time=prep.stop_time,
        n_steps=prep.n_steps,
    )


@contextmanager
def open_fmus(system: System) -> Iterator[dict[str, FMU2Slave]]:
    """Every unit instantiated, set and initialised (the orchestrator's ``Unit`` setup, which is
    not what is measured); yields fmpy's ``FMU2Slave`` per unit, freed on the way out."""
    log = FmuLog()
    units: list[Unit] = []
    try:
        for name in system.order:
            unit = Unit(name, system.fmu_path(name), system.descriptions[name])
            units.append(unit)
            unit.instantiate(log)
            unit.set_values(system.values[name])
            unit.initialize(system.start_time, system.stop_time)
        yield {u.name: u.fmu for u in units if u.fmu is not None}
    finally:
        for unit in units:
            unit.close()


def run_blocks(
    system: System,
    every: int,
    step_block: Callable[[int, int], object],
    read: Callable[[], list[float]],
) -> dict[str, Any]:
    """Step the run in blocks: ``step_block(n, end)`` does steps n..end-1 and is all that is
    timed; ``read()`` gives the outputs after each whole block of ``every`` steps."""
    samples = system.samples(every)
    clock = Stopwatch()
    n = 0
    while n < system.n_steps:
        end = min(n + every, system.n_steps)
        with clock:
            step_block(n, end)
        n = end
        if n % every == 0:
            samples.add(system.time_of(n), read())
    return clock.result(system.n_steps, samples)
