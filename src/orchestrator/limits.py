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
from fmpy.model_description import ModelVariable

from .errors import Problem, RunFault
from .fmu import FmuLog
from .scenario import Scenario
from .system import Plan

__all__ = ["LimitGuard", "check_limits"]

logger = logging.getLogger(__name__)


def check_limits(
    scenario: Scenario, variables: dict[str, dict[str, ModelVariable]]
) -> list[Problem]:
    """Limit signals must be Real inputs fed by a connection or Real outputs; faults Boolean."""
    src = scenario.source
    fed = {str(c.dst) for c in scenario.connections}
    problems: list[Problem] = []

    def var(sig: Any, key: tuple[Any, ...]) -> ModelVariable | None:
        if sig.unit not in scenario.fmus:
            problems.append(src.problem(key, f"no unit {sig.unit!r}"))
            return None
        v = variables.get(sig.unit, {}).get(sig.var)
        if v is None and sig.unit in variables:
            problems.append(src.problem(key, f"{sig.unit} has no variable {sig.var!r}"))
        return v

    for name, spec in scenario.limits.items():
        for i, sig in enumerate(spec.signals):
            key = ("limits", name, "signals", i)
            v = var(sig, key)
            if v is None:
                continue
            if v.type != "Real" or v.causality not in ("input", "output"):
                problems.append(src.problem(key, f"{sig} must be a Real input or output"))
            elif v.causality == "input" and str(sig) not in fed:
                problems.append(src.problem(key, f"{sig} is an input no connection feeds"))
    for i, sig in enumerate(scenario.limits.faults):
        fkey = ("limits", "faults", i)
        v = var(sig, fkey)
        if v is not None and (v.type != "Boolean" or v.causality != "output"):
            problems.append(src.problem(fkey, f"{sig} must be a Boolean output"))
    return problems


class _Clamp:
    __slots__ = ("name", "signal", "source", "unit", "pos", "max", "count", "first", "peak", "on")

    def __init__(self, name: str, signal: str, source: str, unit: str, pos: int, mx: float):
        self.name, self.signal, self.source, self.unit = name, signal, source, unit
        self.pos, self.max = pos, mx
        self.count = 0
        self.first: float | None = None
        self.peak = 0.0
        self.on = False


class LimitGuard:
    """Clamps limited inputs in the units' input buffers; checks outputs and fault flags."""

    def __init__(self, scenario: Scenario, plan: Plan, log: FmuLog) -> None:
        self.log = log
        self.clamps: list[list[_Clamp]] = [[] for _ in plan.layouts]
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
                vr = lay.unit.variables[sig.var].valueReference
                pos = int(np.flatnonzero(lay.real_in_vr == vr)[0])
                unit = getattr(lay.unit.variables[sig.var], "unit", None) or ""
                self.clamps[i].append(_Clamp(name, s, feeder[s], unit, pos, spec.max))
        self.faults: list[tuple[str, str, int]] = [
            (str(f), f.unit, plan.int_index[str(f)]) for f in scenario.limits.faults
        ]
        self.clamps_t = [tuple(c) for c in self.clamps]

    def clamp(self, cl: tuple[_Clamp, ...], buf: np.ndarray, t: float) -> None:
        """Clamp one unit's gathered Real inputs (called before they are set)."""
        for c in cl:
            v = float(buf[c.pos])
            if -c.max <= v <= c.max:
                c.on = False
                continue
            buf[c.pos] = c.max if v > c.max else -c.max  # NaN too: never send it
            c.count += 1
            if abs(v) > c.peak or v != v:
                c.peak = abs(v)
            if c.first is None:
                c.first = t
            if not c.on:
                logger.warning(
                    "limit: %s -> %s = %.6g %s clamped to %.6g (%s limit %g) at t = %.3f s",
                    c.source,
                    c.signal,
                    v,
                    c.unit,
                    buf[c.pos],
                    c.name,
                    c.max,
                    t,
                )
            c.on = True

    def check(self, real: np.ndarray, ints: np.ndarray, t: float) -> RunFault | None:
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
            for cl in self.clamps
            for c in cl
        }
