"""The orchestrator's exceptions.

::

    OrchestratorError
     +-- InputError        bad input found before any step: exit code 2
     |    +-- ScenarioError  problems of a scenario file, each with file, line and key
     +-- RunFault          an FMU failed during the run: exit code 1

The CLI prints ``error: ...`` for these and a traceback only with ``--debug``. How a run
ended is a :class:`RunStatus`.
"""

from __future__ import annotations

import difflib
import enum
from collections.abc import Iterable
from dataclasses import dataclass

__all__ = [
    "OrchestratorError",
    "InputError",
    "ScenarioError",
    "Problem",
    "RunFault",
    "RunStatus",
    "closest",
    "did_you_mean",
]


class RunStatus(str, enum.Enum):
    """A run's status, as summary.json writes it (str-valued: equal to its string)."""

    RUNNING = "running"
    OK = "ok"
    FAULT = "fault"
    INTERRUPTED = "interrupted"
    TERMINATED = "terminated"
    ERROR = "error"


class OrchestratorError(Exception):
    exit_code = 1


class InputError(OrchestratorError):
    exit_code = 2


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario, located as precisely as the input allows."""

    file: str
    line: int | None
    key: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else self.file
        return f"{where}: {self.key}: {self.message}" if self.key else f"{where}: {self.message}"


def closest(name: str, names: Iterable[str]) -> str | None:
    """The one of ``names`` that ``name`` is most likely a misspelling of, if any is close."""
    near = difflib.get_close_matches(str(name), list(names), n=1, cutoff=0.6)
    return near[0] if near else None


def did_you_mean(name: str, names: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``names``, or nothing: the end of a message."""
    near = closest(name, names)
    return f" (did you mean {near!r}?)" if near is not None else ""


class ScenarioError(InputError):
    """All problems of one scenario at once."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        n = len(problems)
        head = f"{n} problem{'s' if n != 1 else ''} in scenario"
        super().__init__(head + ":\n" + "\n".join(f"  {p}" for p in problems))


class RunFault(OrchestratorError):
    """An FMU call failed, or an output went non-finite, at simulated time ``time``."""

    def __init__(
        self,
        unit: str,
        call: str,
        time: float,
        reason: str,
        log: list[str],
        status: int | None = None,
    ) -> None:
        self.unit = unit
        self.call = call
        self.time = time
        self.reason = reason
        self.log = log
        self.status = status  # the FMI status returned, None for a non-finite output
        self.fmu: str | None = None  # the FMU file, filled in by the run
        super().__init__(f"{unit}: {call} failed at t = {time:.3f} s: {reason}")

    def as_dict(self) -> dict[str, object]:
        return {
            "unit": self.unit,
            "fmu": self.fmu,
            "call": self.call,
            "time_s": self.time,
            "reason": self.reason,
            "log": self.log[-20:],
        }
