"""Runs blocks of steps of a planned system, in C when the kernel is built, else in Python.

The C kernel (``_stepper.c``) and :class:`PythonStepper` do the same thing in the same order:
per step and unit, gather inputs, one ``fmi2Set*`` per variable type in use, ``fmi2DoStep``,
one ``fmi2Get*`` per type straight into the shared output buffers, then copy those into the
block row. The C version exists because ctypes spends about 0.2 us converting each argument of
each FMI call, a third of a 1 kHz step of pythonfmu FMUs; the Python version is the reference
the tests hold it to and the fallback where no compiler was available at install.

FMI 3.0 units (``Unit.fmi_major`` 3) are stepped by the same loop with the FMI 3 forms of the
calls: a value count after the values (more than the value references for an array output),
fmi3Boolean as one byte (converted through the unit's own byte buffers, preallocated), and
fmi3DoStep's results: terminateSimulation ends the run like FMI 2's Discard + fmi2Terminated,
earlyReturn (not allowed at instantiation) is a fault, eventHandlingNeeded is ignored (no event
mode: docs/fmi3.md).

Units with ``step_multiple`` k are stepped every k-th step over ``k h`` (libcosim's step
multiples); between their steps their outputs hold. An ``fmi2Set*`` whose values are bit for bit
those of the unit's previous set is skipped: an FMU keeps an input until it is set again, and a
bench at a standstill re-sends the same pedal and speed values for minutes.

Inputs fed from tables have slots in the shared buffers (:mod:`.system`); after every step ``n``
both steppers copy row ``n + 1`` of the plan's samples (:mod:`.tables`) into them, one copy per
buffer, so the units gather them in the next step and the block row shows the value from
``t_{n+1}`` on. Nothing is interpolated in the loop.

A unit whose plan has Real input conversions (``real_in_scale``: unit conversion, a connection's
factor and offset) gathers ``scale * source + offset``, a product and a sum each rounded to
double, in C as in Python; one whose contract ports convert outputs scales them the same way
right after ``fmi2GetReal``. Every other unit's loop is the plain copy.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from ctypes import POINTER, Structure, c_double, c_longlong, c_void_p
from dataclasses import dataclass
from typing import Any

import numpy as np
from fmpy.fmi2 import fmi2Discard, fmi2Warning

from orchestrator.cosim.system import Plan, UnitLayout

try:  # built by setup.py; optional so that a machine without a compiler still runs
    from orchestrator.cosim import _stepper  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - exercised only without the extension
    _stepper = None

__all__ = [
    "Stepper",
    "CStepper",
    "PythonStepper",
    "Failure",
    "BlockResult",
    "CALLS",
    "make_stepper",
    "address",
    "CALLS3",
    "EARLY_RETURN",
]

N_KINDS = 3
CALLS = [
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2DoStep",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
]
CALLS3 = [
    "fmi3SetFloat64",
    "fmi3SetInt32",
    "fmi3SetBoolean",
    "fmi3DoStep",
    "fmi3GetFloat64",
    "fmi3GetInt32",
    "fmi3GetBoolean",
]
_CALL_EARLY_RETURN = 7  # the C kernel's fail_call when an FMI 3 doStep returned early
# The Python stepper's status for an FMI 3 doStep that returned early (not an FMI status).
EARLY_RETURN = 100
_EARLY_REASON = (
    "fmi3DoStep returned early (earlyReturn = true), which the orchestrator does not allow "
    "(instantiated with earlyReturnAllowed = false)"
)
_K3 = c_longlong * N_KINDS
_P3 = c_void_p * N_KINDS


class _Unit(Structure):
    _fields_ = [
        ("component", c_void_p),
        ("do_step", c_void_p),
        ("bool_status", c_void_p),
        ("step_every", c_longlong),
        ("set_fn", _P3),
        ("set_vr", _P3),
        ("set_n", _K3),
        ("set_buf", _P3),
        ("set_last", _P3),
        ("set_primed", _K3),
        ("set_src", _P3),
        ("get_fn", _P3),
        ("get_vr", _P3),
        ("get_n", _K3),
        ("get_offset", _K3),
        ("call_seconds", c_double),
        # Issue 14, conversions on connections (at the end, as in _stepper.c): NULL or per Real
        # input slot scale and offset, per Real output scale and offset (system.py plans them).
        ("in_scale", c_void_p),
        ("in_offset", c_void_p),
        ("out_scale", c_void_p),
        ("out_offset", c_void_p),
        # -- FMI 3.0 units (issue 14, engineer A): see unit_t in _stepper.c --
        ("fmi_major", c_longlong),
        ("get_values", _K3),
        ("set_bytes", c_void_p),
        ("get_bytes", c_void_p),
    ]


class _System(Structure):
    _fields_ = [
        ("n_units", c_longlong),
        ("units", POINTER(_Unit)),
        ("real", c_void_p),
        ("ints", c_void_p),
        ("n_real", c_longlong),
        ("n_int", c_longlong),
        ("block", c_void_p),
        ("block_rows", c_longlong),
        ("t0", c_double),
        ("h", c_double),
        ("profile", c_longlong),
        ("fail_unit", c_longlong),
        ("fail_call", c_longlong),
        ("fail_status", c_longlong),
        ("ended_unit", c_longlong),
        ("stop", c_void_p),
        ("stopped", c_longlong),
        # inputs fed from tables (_stepper.c): row n + 1 into the slots after step n
        ("table_real", c_void_p),
        ("table_int", c_void_p),
        ("table_rows", c_longlong),
        ("table_n_real", c_longlong),
        ("table_real_offset", c_longlong),
        ("table_n_int", c_longlong),
        ("table_int_offset", c_longlong),
    ]


@dataclass
class Failure:
    unit: str
    call: str
    status: int
    fmi_major: int = 2  # the unit's FMI version, which names the status
    reason: str | None = None  # instead of the status's name (an FMI 3 early return)


@dataclass
class BlockResult:
    """``done`` steps completed; a ``failure`` stops at the failing step, ``ended_by`` names a
    unit that asked to end the run (fmi2Discard with fmi2Terminated: its step is completed),
    ``stopped``: the stop flag was set (by a signal) during the last step done."""

    done: int
    failure: Failure | None = None
    ended_by: str | None = None
    stopped: bool = False


def _view(a: np.ndarray) -> memoryview:
    return memoryview(a)  # type: ignore[arg-type]  # numpy arrays are buffers


def address(a: np.ndarray, start: int = 0) -> int:
    """The address of ``a[start]``, for a C call that reads or writes the array in place."""
    return int(a.ctypes.data) + start * a.itemsize


def _fn_addr(fn: Any) -> int:
    return ctypes.cast(fn, c_void_p).value or 0


@dataclass
class _UnitIO:
    """One unit's buffers, shared by both steppers."""

    name: str
    layout: UnitLayout
    step_every: int
    in_bufs: list[np.ndarray]  # per kind: gathered input values
    in_last: list[np.ndarray]  # per kind: the values of the last set
    in_src: list[np.ndarray]  # per kind: int64 source indices
    in_vr: list[np.ndarray]
    out_vr: list[np.ndarray]
    out_offset: list[int]
    out_values: list[int]  # per kind: values the get fills (an FMI 3 array has several)
    in_bytes: np.ndarray  # FMI 3: the Boolean inputs as fmi3Boolean (one byte each)
    out_bytes: np.ndarray  # FMI 3: the Boolean outputs as fmi3Boolean
    in_scale: np.ndarray | None = None  # Real inputs: value = scale * source + offset
    in_shift: np.ndarray | None = None
    out_scale: np.ndarray | None = None  # Real outputs: value = scale * FMU's + offset
    out_shift: np.ndarray | None = None

    @property
    def calls(self) -> list[str]:
        return CALLS3 if self.layout.unit.fmi_major == 3 else CALLS


def _f64(a: np.ndarray | None) -> np.ndarray | None:
    return None if a is None else np.ascontiguousarray(a, dtype=np.float64)


def _unit_io(lay: UnitLayout, step_every: int) -> _UnitIO:
    in_vr = [lay.real_in_vr, lay.int_in_vr, lay.bool_in_vr]
    in_src = [
        np.ascontiguousarray(x, dtype=np.int64)
        for x in (lay.real_in_src, lay.int_in_src, lay.bool_in_src)
    ]
    in_bufs: list[np.ndarray] = [
        np.zeros(len(lay.real_in_vr), dtype=np.float64),
        np.zeros(len(lay.int_in_vr), dtype=np.int32),
        np.zeros(len(lay.bool_in_vr), dtype=np.int32),
    ]
    in_last = [b.copy() for b in in_bufs]
    out_vr = [lay.real_out_vr, lay.int_out_vr, lay.bool_out_vr]
    out_offset = [lay.real_out.start, lay.int_out.start, lay.bool_out.start]
    out_values = [sl.stop - sl.start for sl in (lay.real_out, lay.int_out, lay.bool_out)]
    fmi3 = lay.unit.fmi_major == 3
    in_bytes = np.zeros(len(lay.bool_in_vr) if fmi3 else 0, dtype=np.bool_)
    out_bytes = np.zeros(out_values[2] if fmi3 else 0, dtype=np.bool_)
    return _UnitIO(
        lay.unit.name,
        lay,
        step_every,
        in_bufs,
        in_last,
        in_src,
        in_vr,
        out_vr,
        out_offset,
        out_values,
        in_bytes,
        out_bytes,
        _f64(lay.real_in_scale),
        _f64(lay.real_in_offset),
        _f64(lay.real_out_scale),
        _f64(lay.real_out_offset),
    )


class Stepper:
    """Common interface: ``run(first_step, steps, row0) -> BlockResult``.

    ``stop``, a one-element int32 array a signal handler sets, is read after every step: the
    block ends after the step in which it was set, in C as in Python."""

    def __init__(
        self,
        plan: Plan,
        real: np.ndarray,
        ints: np.ndarray,
        block: np.ndarray,
        t0: float,
        h: float,
        step_every: dict[str, int],
        profile: bool = False,
        stop: np.ndarray | None = None,
    ) -> None:
        self.plan = plan
        self.real, self.ints, self.block = real, ints, block
        self.t0, self.h = t0, h
        self.profile = profile
        self.stop = stop if stop is not None else np.zeros(1, dtype=np.int32)
        self.io = [_unit_io(lay, step_every.get(lay.unit.name, 1)) for lay in plan.layouts]
        self.tables = plan.tables

    def _check_table_rows(self, first_step: int, steps: int) -> None:
        tab = self.tables
        if tab is not None and (first_step < 0 or first_step + steps >= tab.rows):
            raise ValueError("run_block: steps beyond the input tables")

    def run(
        self,
        first_step: int,
        steps: int,
        row0: int = 0,
        clamp: Callable[[int, np.ndarray, float], None] | None = None,
    ) -> BlockResult:
        raise NotImplementedError

    def call_seconds(self) -> dict[str, float]:
        return {}


class CStepper(Stepper):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        units = (_Unit * len(self.io))()
        for cu, io in zip(units, self.io):
            u = io.layout.unit
            cu.component = u.component
            cu.do_step = _fn_addr(u.do_step_fn)
            cu.bool_status = _fn_addr(u.bool_status_fn) if u.bool_status_fn else None
            cu.step_every = io.step_every
            setters = [u.set_real_fn, u.set_int_fn, u.set_bool_fn]
            getters = [u.get_real_fn, u.get_int_fn, u.get_bool_fn]
            for k in range(N_KINDS):
                cu.set_fn[k] = _fn_addr(setters[k])
                cu.set_vr[k] = address(io.in_vr[k]) if len(io.in_vr[k]) else None
                cu.set_n[k] = len(io.in_vr[k])
                cu.set_buf[k] = address(io.in_bufs[k]) if len(io.in_bufs[k]) else None
                cu.set_last[k] = address(io.in_last[k]) if len(io.in_last[k]) else None
                cu.set_primed[k] = 0
                cu.set_src[k] = address(io.in_src[k]) if len(io.in_src[k]) else None
                cu.get_fn[k] = _fn_addr(getters[k])
                cu.get_vr[k] = address(io.out_vr[k]) if len(io.out_vr[k]) else None
                cu.get_n[k] = len(io.out_vr[k])
                cu.get_offset[k] = io.out_offset[k]
                cu.get_values[k] = io.out_values[k]
            cu.fmi_major = u.fmi_major
            cu.set_bytes = address(io.in_bytes) if len(io.in_bytes) else None
            cu.get_bytes = address(io.out_bytes) if len(io.out_bytes) else None
            if io.in_scale is not None and io.in_shift is not None and len(io.in_scale):
                cu.in_scale, cu.in_offset = address(io.in_scale), address(io.in_shift)
            if io.out_scale is not None and io.out_shift is not None and len(io.out_scale):
                cu.out_scale, cu.out_offset = address(io.out_scale), address(io.out_shift)
        self._units = units  # the C side holds only pointers: keep everything alive here
        s = _System()
        s.n_units = len(self.io)
        s.units = ctypes.cast(units, POINTER(_Unit))
        s.real = address(self.real) if len(self.real) else None
        s.ints = address(self.ints) if len(self.ints) else None
        s.n_real, s.n_int = len(self.real), len(self.ints)
        s.block = address(self.block)
        s.block_rows = self.block.shape[0]
        s.t0, s.h = self.t0, self.h
        s.profile = 1 if self.profile else 0
        s.stop = address(self.stop)
        tab = self.tables
        if tab is not None:
            s.table_real = address(tab.real) if tab.real.size else None
            s.table_int = address(tab.ints) if tab.ints.size else None
            s.table_rows = tab.rows
            s.table_n_real, s.table_real_offset = tab.real.shape[1], tab.real_offset
            s.table_n_int, s.table_int_offset = tab.ints.shape[1], tab.int_offset
        self._system = s
        self._address = ctypes.addressof(s)

    def run(
        self,
        first_step: int,
        steps: int,
        row0: int = 0,
        clamp: Callable[[int, np.ndarray, float], None] | None = None,
    ) -> BlockResult:
        if clamp is not None:
            raise ValueError("the C kernel cannot change inputs: use the Python stepper")
        done = _stepper.run_block(self._address, first_step, steps, row0)
        s = self._system
        if s.fail_unit >= 0:
            io = self.io[s.fail_unit]
            major = io.layout.unit.fmi_major
            if s.fail_call == _CALL_EARLY_RETURN:
                failure = Failure(io.name, "fmi3DoStep", int(s.fail_status), 3, _EARLY_REASON)
            else:
                failure = Failure(io.name, io.calls[s.fail_call], int(s.fail_status), major)
            return BlockResult(done, failure)
        ended = self.io[s.ended_unit].name if s.ended_unit >= 0 else None
        return BlockResult(done, None, ended, bool(s.stopped))

    def call_seconds(self) -> dict[str, float]:
        if not self.profile:
            return {}
        return {io.name: float(cu.call_seconds) for io, cu in zip(self.io, self._units)}


class PythonStepper(Stepper):
    """The same loop in Python through ctypes function pointers (reference and fallback)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._prepared = []
        real_mv = self._real_mv = _view(self.real)
        # per unit: its Real inputs (the first set, when it has any) are scaled
        self._scaled_in = [io.in_scale is not None and len(io.in_vr[0]) > 0 for io in self.io]
        int_mv = _view(self.ints) if len(self.ints) else None
        for io in self.io:
            u = io.layout.unit
            calls = io.calls
            setters = [u.set_real_fn, u.set_int_fn, u.set_bool_fn]
            getters = [u.get_real_fn, u.get_int_fn, u.get_bool_fn]
            if u.fmi_major == 3:
                setters = [_set3(io, k, setters[k]) for k in range(N_KINDS)]
                getters = [_get3(io, k, getters[k], self.ints) for k in range(N_KINDS)]
            pre = []
            for k in range(N_KINDS):
                if len(io.in_vr[k]):
                    pairs: list[tuple[Any, ...]] = [(j, int(s)) for j, s in enumerate(io.in_src[k])]
                    if k == 0 and io.in_scale is not None and io.in_shift is not None:
                        pairs = [
                            (j, s, float(a), float(b))
                            for (j, s), a, b in zip(pairs, io.in_scale, io.in_shift)
                        ]
                    src_mv = real_mv if k == 0 else int_mv
                    pre.append(
                        [
                            setters[k],
                            address(io.in_vr[k]),
                            len(io.in_vr[k]),
                            address(io.in_bufs[k]),
                            calls[k],
                            _view(io.in_bufs[k]).cast("B"),
                            _view(io.in_last[k]).cast("B"),
                            _view(io.in_bufs[k]),
                            src_mv,
                            pairs,
                        ]
                    )
            primed = [False] * len(pre)
            post = []
            for k in range(N_KINDS):
                if len(io.out_vr[k]):
                    base = self.real if k == 0 else self.ints
                    scaled = None
                    if k == 0 and io.out_scale is not None and io.out_shift is not None:
                        o = io.out_offset[0]
                        scaled = [
                            (o + j, float(a), float(b))
                            for j, (a, b) in enumerate(zip(io.out_scale, io.out_shift))
                        ]
                    post.append(
                        (
                            getters[k],
                            address(io.out_vr[k]),
                            len(io.out_vr[k]),
                            address(base, io.out_offset[k]),
                            calls[4 + k],
                            scaled,
                        )
                    )
            do_step = _do_step3(u) if u.fmi_major == 3 else u.do_step_fn
            self._prepared.append(
                (io.name, u.component, io.step_every, pre, primed, do_step, post, u)
            )
        # after step n: row n + 1 of the samples into the table slots, one memmove per buffer
        self._table_copies: list[tuple[int, int, int]] = []  # (destination, source, row bytes)
        tab = self.tables
        if tab is not None:
            for buf, offset, samples in (
                (self.real, tab.real_offset, tab.real),
                (self.ints, tab.int_offset, tab.ints),
            ):
                if samples.shape[1]:
                    row_bytes = samples.shape[1] * samples.itemsize
                    self._table_copies.append((address(buf, offset), address(samples), row_bytes))

    def run(
        self,
        first_step: int,
        steps: int,
        row0: int = 0,
        clamp: Callable[[int, np.ndarray, float], None] | None = None,
    ) -> BlockResult:
        """Steps ``first_step ..`` into block rows ``row0 ..``. ``clamp(unit index, gathered
        Real inputs, t)`` may change a unit's inputs before they are set (limits)."""
        self._check_table_rows(first_step, steps)
        t0, h = self.t0, self.h
        real, ints, block = self.real, self.ints, self.block
        n_real = len(real)
        has_ints = len(ints) > 0
        copies = self._table_copies
        memmove = ctypes.memmove
        stop = _view(self.stop)  # a memoryview's item is a plain int: nothing allocated
        real_mv = self._real_mv
        scaled_in = self._scaled_in
        ended: str | None = None
        for r in range(steps):
            n = first_step + r
            t = t0 + n * h
            row = row0 + r
            for ui, (name, comp, every, pre, primed, do_step, post, unit) in enumerate(
                self._prepared
            ):
                if every > 1 and n % every:
                    continue
                for i, (fn, vr, cnt, buf, call, new, last, dst, src, pairs) in enumerate(pre):
                    if i == 0 and scaled_in[ui]:
                        for j, s, a, b in pairs:
                            dst[j] = a * src[s] + b
                    else:
                        for j, s in pairs:
                            dst[j] = src[s]
                    if clamp is not None and i == 0 and call in _SET_REAL:
                        clamp(ui, self.io[ui].in_bufs[0], t)
                    if primed[i] and new == last:
                        continue
                    st = fn(comp, vr, cnt, buf)
                    if st > fmi2Warning:
                        return BlockResult(r, self._failure(ui, call, st))
                    last[:] = new
                    primed[i] = True
                st = do_step(comp, t, h * every, 1)
                if st > fmi2Warning:
                    if st != fmi2Discard or not unit.wants_to_terminate():
                        return BlockResult(r, self._failure(ui, self.io[ui].calls[3], st))
                    ended = ended or name  # finish this step for everyone, then stop
                for fn, vr, cnt, buf, call, scaled in post:
                    st = fn(comp, vr, cnt, buf)
                    if st > fmi2Warning:
                        return BlockResult(r, self._failure(ui, call, st))
                    if scaled is not None:
                        for j, a, b in scaled:
                            real_mv[j] = a * real_mv[j] + b  # type: ignore[call-overload]
            for dst, src, row_bytes in copies:  # the table inputs from t_{n+1} on
                memmove(dst, src + (n + 1) * row_bytes, row_bytes)
            block[row, :n_real] = real
            if has_ints:
                block[row, n_real:] = ints
            if ended is not None:
                return BlockResult(r + 1, None, ended)
            if stop[0]:
                return BlockResult(r + 1, stopped=True)
        return BlockResult(steps)

    def _failure(self, ui: int, call: str, status: int) -> Failure:
        io = self.io[ui]
        if status == EARLY_RETURN:
            return Failure(io.name, call, 0, 3, _EARLY_REASON)
        return Failure(io.name, call, status, io.layout.unit.fmi_major)


_SET_REAL = ("fmi2SetReal", "fmi3SetFloat64")


# The Python stepper's FMI 3 calls in the FMI 2 forms its loop makes (function pointers called
# with integer addresses; the closures allocate nothing but their call frames).
def _set3(io: _UnitIO, k: int, fn: Any) -> Any:
    """fmi3SetX(instance, vr, nvr, values, nValues) as set(instance, vr, nvr, values); the
    Booleans converted into the unit's byte buffer first."""
    if k != 2:
        return lambda comp, vr, cnt, buf: fn(comp, vr, cnt, buf, cnt)
    ints, as_bytes = io.in_bufs[2], io.in_bytes
    at = address(as_bytes) if len(as_bytes) else 0

    def set_bool(comp: int, vr: int, cnt: int, buf: int) -> int:
        np.not_equal(ints, 0, out=as_bytes)
        return int(fn(comp, vr, cnt, at, cnt))

    return set_bool


def _get3(io: _UnitIO, k: int, fn: Any, ints: np.ndarray) -> Any:
    """fmi3GetX as get(instance, vr, nvr, values): ``out_values[k]`` values (arrays have more
    than their references); the Booleans through the unit's byte buffer into the int buffer."""
    n = io.out_values[k]
    if k != 2:
        return lambda comp, vr, cnt, buf: fn(comp, vr, cnt, buf, n)
    as_bytes = io.out_bytes
    at = address(as_bytes) if len(as_bytes) else 0
    dst = ints[io.out_offset[2] : io.out_offset[2] + n]  # a view, made once

    def get_bool(comp: int, vr: int, cnt: int, buf: int) -> int:
        st = int(fn(comp, vr, cnt, at, n))
        np.copyto(dst, as_bytes)
        return st

    return get_bool


def _do_step3(unit: Any) -> Any:
    """fmi3DoStep as doStep(instance, t, h, noSetFMUStatePriorToCurrentPoint) -> status, its
    results in ``unit.step_flags`` (eventHandlingNeeded, terminateSimulation, earlyReturn) and
    ``unit.last_successful_time``. terminateSimulation (with OK, Warning or Discard) returns
    fmi2Discard, which the loop then reads as the FMU ending the run (``wants_to_terminate``);
    earlyReturn returns :data:`EARLY_RETURN`; eventHandlingNeeded is ignored (docs/fmi3.md)."""
    fn, flags = unit.do_step_fn, unit.step_flags
    at = address(flags)
    last = address(unit.last_successful_time)
    flag = _view(flags)

    def do_step(comp: int, t: float, h: float, no_prior: int) -> int:
        st = int(fn(comp, t, h, True, at, at + 1, at + 2, last))
        if st <= fmi2Warning and flag[2]:
            return EARLY_RETURN
        if st <= fmi2Discard and flag[1]:
            return fmi2Discard
        flag[1] = False  # Discard without terminateSimulation: a failure, not an end
        return st

    return do_step


def make_stepper(*args: Any, kernel: str = "auto", **kwargs: Any) -> Stepper:
    """``kernel``: ``"c"``, ``"python"`` or ``"auto"`` (C when built)."""
    if kernel == "c" or (kernel == "auto" and _stepper is not None):
        if _stepper is None:
            raise RuntimeError("the C stepping kernel is not built (reinstall with a C compiler)")
        return CStepper(*args, **kwargs)
    return PythonStepper(*args, **kwargs)


def kernel_available() -> bool:
    return _stepper is not None
