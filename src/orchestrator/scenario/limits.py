"""The ``limits:`` section checked against the FMUs before a run (cosim/limits.py enforces it)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fmpy.model_description import ModelVariable

from orchestrator.errors import Problem
from orchestrator.fmi.unit import kind_of
from orchestrator.scenario.model import Scenario, Signal

__all__ = ["check_limits"]


def check_limits(
    scenario: Scenario, lookup: Callable[[Signal, tuple[Any, ...]], ModelVariable | None]
) -> list[Problem]:
    """Limit signals must be Real inputs fed by a connection or Real outputs; faults Boolean.

    ``lookup(signal, key)`` is the scenario check's: the variable, or None when it reported
    there is none (or the unit's FMU did not load)."""
    src = scenario.source
    fed = {str(c.dst) for c in scenario.connections}
    problems: list[Problem] = []
    for name, spec in scenario.limits.items():
        for i, sig in enumerate(spec.signals):
            key = ("limits", name, "signals", i)
            v = lookup(sig, key)
            if v is None:
                continue
            if kind_of(v) != "Real" or v.causality not in ("input", "output"):
                problems.append(src.problem(key, f"{sig} must be a Real input or output"))
            elif v.causality == "input" and str(sig) not in fed:
                problems.append(src.problem(key, f"{sig} is an input no connection feeds"))
    for i, sig in enumerate(scenario.limits.faults):
        fkey = ("limits", "faults", i)
        v = lookup(sig, fkey)
        if v is not None and (kind_of(v) != "Boolean" or v.causality != "output"):
            problems.append(src.problem(fkey, f"{sig} must be a Boolean output"))
    return problems
