"""The ``limits:`` section checked against the FMUs before a run (cosim/limits.py enforces it)."""

from __future__ import annotations

from typing import Any

from fmpy.model_description import ModelVariable

from orchestrator.errors import Problem
from orchestrator.scenario.model import Scenario

__all__ = ["check_limits"]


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
