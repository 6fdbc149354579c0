"""Safety limits of a scenario, enforced by the master at every step.

``limits:`` names, for the dyno torque, the shaft speed and the torque meter, the signals a limit
applies to and ``max``. On a unit's **input** (a command on its way to the bench) the limit
clamps the value into [-max, max] before the unit is set, so a command out of range never
reaches the CAN bridge and is never sent; each clamp is counted and the first of every episode is
logged (a warning of ``orchestrator.limits``: the CLI shows it on stderr). On an **output** (a
measurement) reaching ``max`` is a fault. ``faults`` lists Boolean outputs (``bridge.fault``) that
end the run when they turn true. Either fault ends the run with status ``fault`` and the bridge,
terminated, commands the safe state.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from orchestrator.cosim.hooks import StepHook
from orchestrator.cosim.system import Plan
from orchestrator.errors import RunFault
from orchestrator.fmi.unit import FmuLog
from orchestrator.scenario.conversion import IDENTITY, Linear
from orchestrator.scenario.model import Scenario

__all__ = ["LimitGuard"]

logger = logging.getLogger(__name__)


class _Clamp:
    """One limited input. ``lo``, ``hi``: ±max in the FMU's unit, which its gathered value is in
    (a contract port in other units converts; ``port`` takes a value there back to the
    scenario's unit for the log)."""

    __slots__ = (
        "name", "signal", "source", "unit", "pos", "max", "lo", "hi", "port", "count", "first",
        "peak", "on",
    )  # fmt: skip

    def __init__(
        self, name: str, signal: str, source: str, unit: str, pos: int, mx: float, port: Linear
    ):
        self.name, self.signal, self.source, self.unit = name, signal, source, unit
        self.pos, self.max, self.port = pos, mx, port
        self.lo, self.hi = sorted((port(-mx), port(mx)))
        self.count = 0
        self.first: float | None = None
        self.peak = 0.0
        self.on = False


class LimitGuard(StepHook):
    """Clamps limited inputs in the units' input buffers; checks outputs and fault flags.

    A hook of the master's loop: :meth:`clamp` between a unit's gather and its set,
    :meth:`after_step` after every step."""

    def __init__(self, scenario: Scenario, plan: Plan, log: FmuLog) -> None:
        self.log = log
        self.unit_clamps: list[list[_Clamp]] = [[] for _ in plan.layouts]
        self.measured: list[tuple[str, str, int, float]] = []
        feeder = {str(c.dst): str(c.src) for c in scenario.connections}
        layout_of = {lay.unit.name: i for i, lay in enumerate(plan.layouts)}
        for name, spec in scenario.limits.items():
            for sig in spec.signals:
                s = str(sig)
                if s in plan.real_index:  # an output: a measurement
                    self.measured.append((name, s, plan.real_index[s], spec.max))
                    continue
                i = layout_of[sig.unit]
                lay = plan.layouts[i]
                var = plan.variable(s)
                pos = int(np.flatnonzero(lay.real_in_vr == var.valueReference)[0])
                unit = getattr(var, "unit", None) or ""
                port = lay.ports.to_fmu.get(sig.var, IDENTITY) if lay.ports else IDENTITY
                self.unit_clamps[i].append(_Clamp(name, s, feeder[s], unit, pos, spec.max, port))
        self.faults: list[tuple[str, str, int]] = [
            (str(f), f.unit, plan.int_index[str(f)]) for f in scenario.limits.faults
        ]
        self.clamps_t = [tuple(c) for c in self.unit_clamps]

    def clamps(self) -> bool:
        return any(self.clamps_t)

    def clamp(self, unit: int, real_inputs: np.ndarray, t: float) -> None:
        """Clamp one unit's gathered Real inputs (called before they are set)."""
        buf = real_inputs
        for c in self.clamps_t[unit]:
            v = float(buf[c.pos])
            if c.lo <= v <= c.hi:
                c.on = False
                continue
            buf[c.pos] = c.hi if v > c.hi else c.lo  # NaN too: never send it
            c.count += 1
            shown = v if c.port.is_identity else (v - c.port.offset) / c.port.factor
            if abs(shown) > c.peak or v != v:
                c.peak = abs(shown)
            if c.first is None:
                c.first = t
            if not c.on:
                logger.warning(
                    "limit: %s -> %s = %.6g %s clamped to %.6g (%s limit %g) at t = %.3f s",
                    c.source,
                    c.signal,
                    shown,
                    c.unit,
                    c.max if shown > 0 else -c.max,
                    c.name,
                    c.max,
                    t,
                )
            c.on = True

    def after_step(self, k: int, t: float, real: np.ndarray, ints: np.ndarray) -> RunFault | None:
        """A measurement at or beyond its limit, or a fault flag set: the run must stop."""
        for name, sig, idx, mx in self.measured:
            v = float(real[idx])
            if not -mx < v < mx:
                unit = sig.split(".", 1)[0]
                return RunFault(
                    unit, "limit", t, f"{sig} = {v:.6g} reached the {name} limit {mx:g}", []
                )
        for sig, unit, idx in self.faults:
            if ints[idx]:
                return RunFault(unit, "fault", t, f"{sig} turned true", self.log.of(unit))
        return None

    def summary(self) -> dict[str, Any]:
        return {
            c.signal: {
                "limit": c.name,
                "max": c.max,
                "clamped_steps": c.count,
                "first_clamp_s": c.first,
                "peak_requested": c.peak if c.count else None,
                "source": c.source,
            }
            for cl in self.unit_clamps
            for c in cl
        }
