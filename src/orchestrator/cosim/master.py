"""The fixed-step master: one loop for every run, offline, paced, limited or on a bench.

Time is ``t0 + n * h`` with an integer step counter. Per step and unit there is one batched set
and one batched get per variable type in use, into preallocated buffers; the steps run in the
stepper (C when built, see stepper.py), nothing is allocated per step. A run without hooks hands
the stepper whole blocks; with hooks (real-time pacing, limits: :mod:`.hooks`) the same loop
hands it one step at a time and calls the hooks around each. After each block its rows are
checked for non-finite values and handed to the observers (recording, metrics), which work on
whole numpy arrays.

How a run ends is decided here and nowhere else (:meth:`Master._classify`, :func:`end_status`):

* a failed FMI call in step k (or fmi2Discard with fmi2Terminated after the unit logged an
  error: pythonfmu's report of a model that raised) -> ``fault``; steps 0..k-1 are kept, step
  k's partial outputs are checked for NaN only;
* a non-finite output in step k -> ``fault`` (it takes precedence over a call's failure in the
  same step, which may have been caused by it); steps 0..k-1 are kept;
* a hook's fault before step k (an overrun abort) -> ``fault``, steps 0..k-1 kept; after step k
  (a limit, a fault flag) -> ``fault``, step k kept;
* an FMU's request to end (fmi2Discard with fmi2Terminated, no error) in step k ->
  ``terminated``, step k kept;
* the stop flag (SIGINT/SIGTERM) set during step k -> ``interrupted``, step k kept, offline,
  in real time and on a bench alike (an operator's stop is not a fault; the bench gets its safe
  state all the same, when the units are terminated).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from fmpy.fmi2 import fmi2Discard, fmi2Warning

from orchestrator.cosim.hooks import StepHook, StopFlag
from orchestrator.cosim.stepper import (
    BlockResult,
    Failure,
    PythonStepper,
    Stepper,
    make_stepper,
)
from orchestrator.cosim.system import Plan
from orchestrator.errors import RunFault, RunStatus
from orchestrator.fmi.unit import FmuLog, Unit, status_name

__all__ = ["Master", "Observer", "StepOutcome", "end_status", "every_kth_row"]


class Observer(Protocol):
    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        """``block[r]`` holds the values at the end of step ``first_step + r``, at ``times[r]``."""


def every_kth_row(first_step: int, k: int) -> slice:
    """The rows of a block from ``first_step`` on whose step ends on every ``k``-th step
    (``t0 + m k h``): a recording decimated to every k-th step, continued across blocks."""
    return slice((k - (first_step + 1) % k) % k, None, k)


@dataclass
class StepOutcome:
    steps: int  # steps completed
    status: RunStatus
    fault: RunFault | None
    wall_time: float
    terminated_by: str | None = None


@dataclass
class _End:
    """Why the steps of a block stopped early (nothing set: the block ran to its end)."""

    fault: RunFault | None = None
    ended_by: str | None = None
    stopped: bool = False


def end_status(fault: RunFault | None, ended_by: str | None, stopped: bool) -> RunStatus:
    """What a block's end makes of the run: a fault wins over an FMU's end, which wins over a
    stop request."""
    if fault is not None:
        return RunStatus.FAULT
    if ended_by is not None:
        return RunStatus.TERMINATED
    return RunStatus.INTERRUPTED if stopped else RunStatus.OK


class Master:
    def __init__(
        self,
        plan: Plan,
        log: FmuLog,
        t0: float,
        h: float,
        block_steps: int,
        step_every: dict[str, int] | None = None,
        kernel: str = "auto",
        profile: bool = False,
        stop: StopFlag | None = None,
    ) -> None:
        self.plan = plan
        self.log = log
        self.t0 = t0
        self.h = h
        self.block_steps = block_steps
        self.real = np.zeros(len(plan.real_names), dtype=np.float64)
        self.ints = np.zeros(len(plan.int_names), dtype=np.int32)
        self.n_real = len(plan.real_names)
        self.block = np.zeros((block_steps, len(plan.columns)), dtype=np.float64)
        self.times = np.zeros(block_steps, dtype=np.float64)
        self.step_every = step_every or {}
        self.stop = stop or StopFlag()
        tab = plan.tables
        if tab is not None:  # step 0 gathers the table inputs' first row; the stepper the rest
            self.real[tab.real_offset : tab.real_offset + tab.real.shape[1]] = tab.real[0]
            self.ints[tab.int_offset : tab.int_offset + tab.ints.shape[1]] = tab.ints[0]
        self.stepper: Stepper = self._stepper(kernel, profile)

    def _stepper(self, kernel: str, profile: bool = False) -> Stepper:
        return make_stepper(
            self.plan,
            self.real,
            self.ints,
            self.block,
            self.t0,
            self.h,
            self.step_every,
            kernel=kernel,
            profile=profile,
            stop=self.stop.array,
        )

    def read_outputs(self) -> np.ndarray:
        """Fill the buffers from every unit's outputs (after initialisation); the row of the
        start time, with the values initialization set for the table inputs."""
        for lay in self.plan.layouts:
            u = lay.unit
            outputs: tuple[tuple[np.ndarray, slice, np.ndarray, str], ...] = (
                (lay.real_out_vr, lay.real_out, self.real, "GetReal"),
                (lay.int_out_vr, lay.int_out, self.ints, "GetInteger"),
                (lay.bool_out_vr, lay.bool_out, self.ints, "GetBoolean"),
            )
            for kind, (vr, sl, values, call) in enumerate(outputs):
                if len(vr):
                    status = u.get_outputs(kind, vr, sl.stop - sl.start, values[sl])
                    if status > fmi2Warning:
                        raise RunFault(
                            u.name,
                            u.call(call),
                            self.t0,
                            u.status_name(status),
                            self.log.of(u.name),
                        )
            if lay.real_out_scale is not None and lay.real_out_offset is not None:
                y = self.real[lay.real_out]  # contract ports in their units, as the steps do
                np.multiply(y, lay.real_out_scale, out=y)
                np.add(y, lay.real_out_offset, out=y)
        row = np.empty(len(self.plan.columns))
        row[: self.n_real] = self.real
        row[self.n_real :] = self.ints
        tab = self.plan.tables
        if tab is not None:
            r0, i0 = tab.real_offset, self.n_real + tab.int_offset
            row[r0 : r0 + len(tab.initial_real)] = tab.initial_real
            row[i0 : i0 + len(tab.initial_int)] = tab.initial_int
        return row

    def run(
        self,
        n_steps: int,
        observers: Sequence[Observer],
        hooks: Sequence[StepHook] = (),
        block_steps: int | None = None,
    ) -> StepOutcome:
        """Step ``n_steps`` in blocks of ``block_steps`` (at most the recording's), with the
        hooks around every step if there are any."""
        stepper = self.stepper
        clamp = _clamp_of(hooks)
        if clamp is not None and not isinstance(stepper, PythonStepper):
            stepper = self._stepper("python")  # the limits change inputs between gather and set
        block_steps = min(block_steps or self.block_steps, self.block_steps)
        n = 0
        status = RunStatus.OK
        end = _End()
        start = time.perf_counter()
        for hook in hooks:
            hook.start()
        try:
            while n < n_steps:
                count = min(block_steps, n_steps - n)
                done, partial, end = self._steps(stepper, n, count, hooks, clamp)
                done, end.fault = self.finish_block(n, done, partial, end.fault, observers)
                n += done
                status = end_status(end.fault, end.ended_by, end.stopped)
                if status is not RunStatus.OK:
                    break
        finally:
            for hook in hooks:
                hook.end(n)
        return StepOutcome(n, status, end.fault, time.perf_counter() - start, end.ended_by)

    def _steps(
        self,
        stepper: Stepper,
        n: int,
        count: int,
        hooks: Sequence[StepHook],
        clamp: Callable[[int, np.ndarray, float], None] | None,
    ) -> tuple[int, bool, _End]:
        """Steps ``n .. n + count - 1`` into the block's rows: all at once without hooks, one
        at a time with them. Returns the rows done, whether the row after them holds a failed
        step's partial outputs, and why the steps stopped early."""
        before = [hk.before_step for hk in hooks if _overrides(hk, "before_step")]
        after = [hk.after_step for hk in hooks if _overrides(hk, "after_step")]
        stride = 1 if hooks else count
        t0, h = self.t0, self.h
        r = 0
        while r < count:
            k = n + r
            for hook_before in before:
                fault = hook_before(k, t0 + k * h)
                if fault is not None:
                    return r, False, _End(fault)
            errors = self.log.error_count
            res = stepper.run(k, min(stride, count - r), r, clamp)
            ended_by = res.ended_by
            if res.failure is not None or ended_by is not None:
                done, fault, ended_by = self._classify(res, k, r, errors)
                if fault is not None:
                    return r + done, True, _End(fault)
                r += done
            else:
                r += res.done
            for hook_after in after:
                fault = hook_after(n + r - 1, t0 + (n + r) * h, self.real, self.ints)
                if fault is not None:
                    return r, False, _End(fault, ended_by)
            if ended_by is not None or res.stopped:
                return r, False, _End(None, ended_by, res.stopped)
        return r, False, _End()

    def _classify(
        self, res: BlockResult, k: int, row0: int, errors_before: int
    ) -> tuple[int, RunFault | None, str | None]:
        """The stepper's result of steps from ``k`` on, into block rows from ``row0``: (good
        steps, fault, unit that ended)."""
        done, failure = res.done, res.failure
        if res.ended_by is not None and self.log.logged_error_since(res.ended_by, errors_before):
            # Discard with fmi2Terminated, but the unit logged an error on the way: that is a
            # failure (pythonfmu reports a model that refused its step this way), not a stop.
            failure = Failure(res.ended_by, "fmi2DoStep", fmi2Discard)
            if self._unit(res.ended_by).fmi_major == 3:  # terminateSimulation, maybe with OK
                reason = "terminateSimulation after the FMU logged an error"
                failure = Failure(res.ended_by, "fmi3DoStep", fmi2Discard, 3, reason)
            done -= 1  # the step it failed in is not a good one
        if failure is None:
            return done, None, res.ended_by
        self.block[row0 + done, : self.n_real] = self.real  # what the units before it computed
        return done, self.call_fault(failure, k + done), None

    def finish_block(
        self,
        n: int,
        done: int,
        partial: bool,
        fault: RunFault | None,
        observers: Sequence[Observer],
    ) -> tuple[int, RunFault | None]:
        """Check the block's ``done`` rows (and, if ``partial``, the failed step's row after them)
        for non-finite values, then hand the good rows to the observers. A NaN takes precedence
        over a call's failure: the call may have failed on the NaN it was fed. Returns the good
        rows and the fault."""
        checked = done + partial
        self.times[:checked] = self.t0 + (np.arange(n, n + checked) + 1) * self.h
        bad = self._first_non_finite(checked)
        if bad is not None:
            row, col = bad
            fault = self._value_fault(col, float(self.block[row, col]), float(self.times[row]))
            done = row  # the rows before it are the good ones
        for obs in observers:
            obs.on_block(n, self.times[:done], self.block[:done])
        return done, fault

    def call_fault(self, f: Failure, step: int) -> RunFault:
        """A call failed in step ``step``: fmi2DoStep(t) and the sets before it at t = t0 + step
        h, the gets after it at the step's end."""
        t = self.t0 + (step + (1 if f.call[4:].startswith("Get") else 0)) * self.h
        reason = f.reason or status_name(f.status, f.fmi_major)
        return RunFault(f.unit, f.call, t, reason, self.log.of(f.unit), f.status)

    def _value_fault(self, col: int, value: float, t: float) -> RunFault:
        """Output column ``col`` holds the non-finite ``value`` at time ``t``."""
        signal = self.plan.columns[col]
        unit = signal.split(".", 1)[0]
        call = self._unit(unit).call("GetReal")
        return RunFault(unit, call, t, f"{signal} is {value}", self.log.of(unit))

    def _unit(self, name: str) -> Unit:
        return next(lay.unit for lay in self.plan.layouts if lay.unit.name == name)

    def _first_non_finite(self, rows: int) -> tuple[int, int] | None:
        view = self.block[:rows, : self.n_real]
        if rows == 0 or np.isfinite(view).all():
            return None
        bad = np.argwhere(~np.isfinite(view))
        row, col = (int(x) for x in bad[0])
        return row, col


def _overrides(hook: StepHook, method: str) -> bool:
    """Whether ``hook`` does anything in ``method`` (the base's do nothing: not called)."""
    return getattr(type(hook), method) is not getattr(StepHook, method)


def _clamp_of(hooks: Sequence[StepHook]) -> Callable[[int, np.ndarray, float], None] | None:
    clamps = [hk.clamp for hk in hooks if hk.clamps()]
    if not clamps:
        return None
    if len(clamps) == 1:
        return clamps[0]

    def clamp_all(unit: int, buf: np.ndarray, t: float) -> None:
        for c in clamps:
            c(unit, buf, t)

    return clamp_all
