"""Real-time pacing: start step k at ``t_start + k * h`` on the wall clock, and measure it.

The pacer sits outside the algorithm (libcosim's real-time timer): the master calls
:meth:`Pacer.wait` before each step. It sleeps until shortly before the step's start, spins the
last ``spin_us``, and records

* **jitter**: how late the step started against its schedule,
* **compute**: the wall time from the step's start to the next call (the step's work, including
  the block of recording that falls on it),
* **overruns**: steps whose work ended after the next step's scheduled start.

The schedule is absolute (``t_start + k h``, never ``t += h``), so small delays do not drift: the
steps after a late one start at once until the schedule is caught up. A step that starts more
than a whole step late is different: making up for it would run a burst of steps faster than the
bench they talk to (a controller fed stale feedback at ten times its rate), so by default the
schedule *slips* instead: it is moved to start now, and the time lost is added to ``slipped_ms``.
``catch_up=True`` always catches up (the bench emulator: hardware does not stop). The statistics
live in arrays preallocated for ``capacity`` steps (a ring for longer runs): nothing is allocated
per step.

Overrun policy: ``count`` only counts; ``warn`` also logs a warning (at most once a second);
``abort`` also ends the run after ``abort_after`` overruns in a row.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from orchestrator.cosim.hooks import StepHook
from orchestrator.errors import RunFault

__all__ = ["Pacer", "POLICIES", "reduce_timer_slack", "set_priority"]

POLICIES = ("count", "warn", "abort")
_PR_SET_TIMERSLACK = 29

logger = logging.getLogger(__name__)


def reduce_timer_slack(ns: int = 1000) -> bool:
    """Ask Linux to wake sleeping threads within ``ns`` (default slack is 50 us)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def set_priority(priority: int) -> str | None:
    """Run this process under SCHED_FIFO at ``priority`` (1..99); returns why not, or None.

    On a bench PC the real-time loop runs at a real-time priority so that nothing else delays
    it; it needs root or CAP_SYS_NICE. 0 leaves the normal scheduler.
    """
    if priority <= 0:
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as e:
        return f"cannot use SCHED_FIFO priority {priority}: {e}"
    return None


def _log_warning(text: str) -> None:
    logger.warning("%s", text)


class Pacer(StepHook):
    """Paces a fixed-step loop to the wall clock and keeps its timing statistics.

    As a hook of the master's loop it waits before every step and ends the run with a fault
    when the overrun policy says abort."""

    def __init__(
        self,
        step: float,
        capacity: int,
        policy: str = "warn",
        abort_after: int = 10,
        spin_us: float = 100.0,
        catch_up: bool = False,
        warmup: int = 1,
        warn: Callable[[str], None] = _log_warning,
        clock: Callable[[], int] = time.perf_counter_ns,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if policy not in POLICIES:
            raise ValueError(f"overrun policy must be one of {POLICIES}, got {policy!r}")
        self.h_ns = int(round(step * 1e9))
        self.capacity = max(1, capacity)
        self.policy = policy
        self.abort_after = abort_after
        self.spin_ns = int(spin_us * 1000)
        self.catch_up = catch_up
        self.warmup = warmup
        self.slipped_ns = 0
        self._warn = warn
        self._clock = clock
        self._sleep = sleep
        self.jitter_ns = np.zeros(self.capacity, dtype=np.int64)
        self.compute_ns = np.zeros(self.capacity, dtype=np.int64)
        self.t0_ns = 0
        self.steps = 0  # steps whose compute time is recorded
        self.overruns = 0
        self.consecutive = 0
        self.max_consecutive = 0
        self.bursts = 0  # runs of consecutive overruns: one late wake-up can cost several steps
        self._begin = 0
        self._cpu0 = 0.0
        self.cpu_s = 0.0  # CPU time of the process over the loop (all threads)
        self._last_warn = -(10**18)

    def start(self) -> None:
        reduce_timer_slack()
        self._cpu0 = time.process_time()
        self.t0_ns = self._clock()
        self._begin = 0

    def wait(self, k: int) -> str | None:
        """Block until step ``k`` is due; returns why the run must abort, or None."""
        now = self._clock()
        if k <= self.warmup:  # the FMUs build their physics at their first step: not timed
            self.t0_ns = now - k * self.h_ns
            self._begin = now
            return None
        reason = self._end(k - 1, now)
        target = self.t0_ns + k * self.h_ns
        remaining = target - now - self.spin_ns
        if remaining > 0:
            self._sleep(remaining * 1e-9)
        now = self._clock()
        while now < target:
            now = self._clock()
        late = now - target
        self.jitter_ns[k % self.capacity] = late
        if late > self.h_ns and not self.catch_up:
            self.t0_ns += late
            self.slipped_ns += late
        self._begin = now
        return reason

    def before_step(self, k: int, t: float) -> RunFault | None:
        reason = self.wait(k)
        return None if reason is None else RunFault("realtime", "overrun", t, reason, [])

    def end(self, steps: int) -> None:
        self.finish(steps - 1)

    def finish(self, k: int) -> None:
        """Record the end of the last step ``k`` (the loop ends without another wait)."""
        if k >= self.steps and self._begin:  # not when its end was recorded already
            self._end(k, self._clock())
        self.cpu_s = time.process_time() - self._cpu0

    def _end(self, k: int, now: int) -> str | None:
        self.compute_ns[k % self.capacity] = now - self._begin
        self.steps = k + 1
        late = now - (self.t0_ns + (k + 1) * self.h_ns)
        if late <= 0:
            self.consecutive = 0
            return None
        self.overruns += 1
        if self.consecutive == 0:
            self.bursts += 1
        self.consecutive += 1
        if self.consecutive > self.max_consecutive:
            self.max_consecutive = self.consecutive
        if self.policy != "count" and now - self._last_warn > 1_000_000_000:
            self._last_warn = now
            self._warn(
                f"realtime: step {k} overran its {self.h_ns / 1000:.0f} us by {late / 1000:.0f} us"
                f" ({self.overruns} overrun{'s' if self.overruns != 1 else ''} so far)"
            )
        if self.policy == "abort" and self.consecutive >= self.abort_after:
            late_us = late / 1000
            return f"{self.consecutive} overruns in a row (step {k} ended {late_us:.0f} us late)"
        return None

    def summary(self) -> dict[str, Any]:
        n = min(self.steps, self.capacity)
        first = self.warmup if self.steps <= self.capacity else 0
        jit = self.jitter_ns[first + 1 : n] / 1000.0
        comp = self.compute_ns[first:n] / 1000.0

        def pct(a: np.ndarray, q: float) -> float | None:
            return round(float(np.percentile(a, q)), 1) if len(a) else None

        return {
            "overruns": self.overruns,
            "jitter_p50_us": pct(jit, 50),
            "jitter_p99_us": pct(jit, 99),
            "jitter_max_us": round(float(jit.max()), 1) if n else None,
            "compute_p50_us": pct(comp, 50),
            "cpu_per_step_us": round(self.cpu_s / self.steps * 1e6, 1) if self.steps else None,
            "compute_p99_us": pct(comp, 99),
            "compute_max_us": round(float(comp.max()), 1) if n else None,
            "jitter_max_step": int(first + 1 + np.argmax(jit)) if len(jit) else None,
            "compute_max_step": int(first + np.argmax(comp)) if len(comp) else None,
            "overrun_bursts": self.bursts,
            "max_consecutive_overruns": self.max_consecutive,
            "slipped_ms": round(self.slipped_ns / 1e6, 3),
            "steps": self.steps,
            "step_us": self.h_ns / 1000.0,
            "policy": self.policy,
            "statistics_over_steps": len(comp),
            "warmup_steps": self.warmup,
        }
