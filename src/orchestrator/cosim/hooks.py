"""What acts on a run between the FMUs' steps besides the stepper: pacing, limits, the stop flag.

The master has one loop (``master.py``); everything else that must happen around a step is a
hook of it, the way libcosim's execution runs manipulators before the algorithm and observers
after it. A hook may act before a step (the pacer waits for the step's wall-clock start), change
a unit's gathered inputs before they are set (the limit guard clamps commands), and look at the
outputs after the step (the limit guard checks measurements and fault flags). Any of these may
end the run with a :class:`RunFault`; the master alone decides what that makes of the run.
"""

from __future__ import annotations

import signal
from typing import Any

import numpy as np

from orchestrator.errors import RunFault

__all__ = ["StepHook", "StopFlag"]


class StepHook:
    """A per-step hook; the base does nothing, so a hook overrides only what it needs.

    A run with any hook steps one step at a time (``per_step``), so that the hooks see every
    step; without hooks the stepper runs whole blocks (in C)."""

    def start(self) -> None:
        """The loop is about to take its first step."""

    def before_step(self, k: int, t: float) -> RunFault | None:
        """Step ``k`` (at time ``t``) is next; a fault ends the run before it."""
        return None

    def clamps(self) -> bool:
        """Whether :meth:`clamp` changes inputs (the C kernel cannot call back for it)."""
        return False

    def clamp(self, unit: int, real_inputs: np.ndarray, t: float) -> None:
        """Change unit ``unit``'s gathered Real inputs in place before they are set."""

    def after_step(self, k: int, t: float, real: np.ndarray, ints: np.ndarray) -> RunFault | None:
        """Step ``k`` ended at time ``t`` with these outputs; a fault ends the run after it."""
        return None

    def end(self, steps: int) -> None:
        """The loop ended after ``steps`` steps."""

    def summary(self) -> dict[str, Any] | None:
        return None


class StopFlag:
    """Set by SIGINT/SIGTERM; the stepper reads it after every step (C and Python alike)."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self.array = np.zeros(1, dtype=np.int32)  # what the stepper reads

    def set(self, signum: int) -> None:
        self.signal = signum
        self.array[0] = 1

    def __call__(self) -> bool:
        return self.signal is not None

    @property
    def name(self) -> str | None:
        return signal.Signals(self.signal).name if self.signal is not None else None
