"""The raw-FMI floor and the naive fmpy loop: the two ends a master is measured between.

Floor: per step and FMU exactly one ``fmi2SetReal`` of its inputs, one ``fmi2DoStep`` and one
``fmi2GetReal`` of its Real outputs, through the FMU's own C functions (``fmu.dll.fmi2SetReal``,
the library fmpy loaded) into preallocated ctypes arrays. Moving the connected values is one
element copy per connection; no status checks (the trajectory comparison catches a
failing FMU), no recording, no observers. Nothing a master does can be cheaper, so its time is
what the FMUs cost plus the least Python can add.

``calls="pyfunction"`` (the default) calls the pointers through ``PYFUNCTYPE`` prototypes with
integer arguments: the GIL is kept, which is what pythonfmu FMUs want (each call re-enters the
interpreter). ``calls="fmpy"`` calls fmpy's ``CDLL`` functions as they are (argument conversion
and a GIL release and re-acquire on every call), to show what that costs.

Naive: fmpy's high-level ``FMU2Slave.setReal``/``getReal``/``doStep``: one get on the source and
one set on the destination per connection, as a first script would do.

Both step in the orchestrator's Gauss-Seidel order: a unit reads the outputs its sources have at
the moment it is stepped (this step's for sources already stepped, else the previous step's).
"""

from __future__ import annotations

import ctypes
from ctypes import PYFUNCTYPE, c_double, c_int, c_size_t, c_uint32, c_void_p
from dataclasses import dataclass
from typing import Any

from .system import System, open_fmus, run_blocks

__all__ = ["UnitArrays", "run_floor", "run_naive", "unit_arrays"]

_ARRAY_CALL = PYFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_DO_STEP = PYFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)


def _addr(obj: Any) -> int:
    return ctypes.addressof(obj)


@dataclass
class UnitArrays:
    """One unit's preallocated arrays and raw FMI entry points, in stepping order.

    ``copies[i] = (src_array, j)``: input ``i`` is ``src_array[j]``, an output of another unit.
    """

    fmu: Any  # fmpy FMU2Slave
    component: int
    in_vr: Any
    inp: Any
    out_vr: Any
    out: Any
    copies: tuple[tuple[Any, int], ...]

    def address(self, function: str) -> int:
        return ctypes.cast(getattr(self.fmu.dll, function), c_void_p).value or 0


def unit_arrays(system: System, fmus: dict[str, Any]) -> list[UnitArrays]:
    outs = {}
    for unit in system.order:
        vrs = [v.valueReference for v in system.real_outputs(unit)]
        outs[unit] = ((c_uint32 * len(vrs))(*vrs), (c_double * len(vrs))())
    index = {
        (unit, v.name): i for unit in system.order for i, v in enumerate(system.real_outputs(unit))
    }
    units = []
    for unit in system.order:
        links = system.inputs_of(unit)
        vrs = [system.variable(unit, c.dst.var).valueReference for c in links]
        units.append(
            UnitArrays(
                fmu=fmus[unit],
                component=ctypes.cast(fmus[unit].component, c_void_p).value or 0,
                in_vr=(c_uint32 * len(vrs))(*vrs),
                inp=(c_double * len(vrs))(),
                out_vr=outs[unit][0],
                out=outs[unit][1],
                copies=tuple((outs[c.src.unit][1], index[(c.src.unit, c.src.var)]) for c in links),
            )
        )
    return units


def _call_plan(units: list[UnitArrays], calls: str) -> list[tuple[Any, ...]]:
    """Per unit, the flat tuple the Python floor's loop unpacks (callables and their arguments)."""
    plan = []
    for u in units:
        copies = tuple((i, src, j) for i, (src, j) in enumerate(u.copies))
        n_in, n_out = len(u.inp), len(u.out)
        if calls == "pyfunction":
            set_fn = _ARRAY_CALL(u.address("fmi2SetReal"))
            get_fn = _ARRAY_CALL(u.address("fmi2GetReal"))
            step_fn = _DO_STEP(u.address("fmi2DoStep"))
            c, ivr, ib = u.component, _addr(u.in_vr), _addr(u.inp)
            ovr, ob = _addr(u.out_vr), _addr(u.out)
        elif calls == "fmpy":
            lib = u.fmu.dll  # ctypes keeps one function object per name: fmpy's, its argtypes set
            set_fn, step_fn, get_fn = lib.fmi2SetReal, lib.fmi2DoStep, lib.fmi2GetReal
            c, ivr, ib, ovr, ob = u.fmu.component, u.in_vr, u.inp, u.out_vr, u.out
        else:
            raise ValueError(f"calls must be 'pyfunction' or 'fmpy', got {calls!r}")
        plan.append((copies, u.inp, set_fn, c, ivr, n_in, ib, step_fn, get_fn, ovr, n_out, ob))
    return plan


def run_floor(system: System, every: int, calls: str = "pyfunction") -> dict[str, Any]:
    """Step the whole run; returns the loop's wall and CPU time and the samples."""
    with open_fmus(system) as fmus:
        units = unit_arrays(system, fmus)
        plan = _call_plan(units, calls)
        outputs = [u.out for u in units]
        for _c, _i, _s, comp, _iv, _ni, _ib, _st, get_fn, ovr, n_out, ob in plan:
            get_fn(comp, ovr, n_out, ob)  # initial outputs, read by the delayed connections
        h, t0 = system.step, system.start_time

        def step_block(first: int, end: int) -> None:
            for k in range(first, end):
                t = t0 + k * h
                for copies, inp, set_fn, c, ivr, n_in, ib, step_fn, get_fn, ovr, n_out, ob in plan:
                    for i, src, j in copies:
                        inp[i] = src[j]
                    set_fn(c, ivr, n_in, ib)
                    step_fn(c, t, h, 1)
                    get_fn(c, ovr, n_out, ob)

        return run_blocks(system, every, step_block, lambda: [x for o in outputs for x in o])


def run_naive(system: System, every: int) -> dict[str, Any]:
    """fmpy's FMU2Slave API, one getReal and one setReal per connection per step."""
    with open_fmus(system) as fmus:
        plan = []
        for unit in system.order:
            feeds = tuple(
                (
                    fmus[c.src.unit],
                    [system.variable(c.src.unit, c.src.var).valueReference],
                    [system.variable(unit, c.dst.var).valueReference],
                )
                for c in system.inputs_of(unit)
            )
            plan.append((fmus[unit], feeds))
        reads = [
            (fmus[u], [v.valueReference for v in system.real_outputs(u)]) for u in system.order
        ]
        h, t0 = system.step, system.start_time

        def step_block(first: int, end: int) -> None:
            for k in range(first, end):
                t = t0 + k * h
                for fmu, feeds in plan:
                    for src, src_vr, dst_vr in feeds:
                        fmu.setReal(dst_vr, src.getReal(src_vr))
                    fmu.doStep(t, h)

        return run_blocks(
            system, every, step_block, lambda: [x for f, vrs in reads for x in f.getReal(vrs)]
        )
