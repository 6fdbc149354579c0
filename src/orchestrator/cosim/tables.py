"""Inputs fed from tables: every value a table input takes in a run, sampled before the first step.

The stepping loop never interpolates: at planning, each table input is sampled at every step
time of the run into one preallocated array (float64 for Real inputs, int32 for Integer,
Enumeration and Boolean ones), and the steppers copy a row of it into the input's slot of the
shared buffers after every step (:mod:`.stepper`), where the unit gathers it like the output
of another unit. What a row holds is what fmpy's ``simulate_fmu(input=...)`` sets before the
step at that time (``fmpy.simulation.Input``, FMI 2 co-simulation), reproduced operation for
operation so that the values are the same bits:

* before the first step, at the start time: ``Input.apply(t0)`` (``after_event=False``), set
  in initialization mode;
* before ``fmi2DoStep(t_n)``: ``Input.apply(t_n, after_event=True)``;
* a Real input that is neither discrete nor tunable is interpolated linearly between the two
  rows around ``t`` (``w0 = (t1 - t) / (t1 - t0)``, ``w1 = 1 - w0``, ``w0 v0 + w1 v1``); at a
  repeated time stamp (an event: two rows with ``isclose`` times) the value after the event is
  the last row of the repeat, before it (initialization) the first;
* every other input is held: the value of the last row whose time is before ``t``, or, after
  an event (every step), the last row whose time is before or ``isclose`` to ``t``;
* up to and at the first time stamp the first row is held, after the last the last row.

``isclose`` is Python's ``math.isclose`` (relative 1e-9), done the same way on arrays here. One
difference stays, and it is the fixed step's: fmpy shortens a step to land on an input event
between two communication points when the FMU can vary its step; a fixed-step master sets the
new value at the next step time (events on the step grid are reproduced exactly).

``time_shift`` (whole steps ``k``) samples at ``t0 + (n - k) h`` instead of ``t0 + n h``: the
table as if its time stamps were ``k h`` later, with the sample times still computed from the
step counter, so a table recorded by a run on the same grid is hit exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from orchestrator.scenario.tables import Feed

__all__ = ["TableSlots", "sample", "sample_feeds", "isclose"]

REL_TOL = 1e-9  # math.isclose's default, which fmpy uses


def isclose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``math.isclose(a, b)`` element-wise, as CPython computes it (finite arguments)."""
    diff = np.abs(b - a)
    return (a == b) | (diff <= np.abs(REL_TOL * b)) | (diff <= np.abs(REL_TOL * a))


def sample(
    times: np.ndarray, t: np.ndarray, v: np.ndarray, discrete: bool, after_event: bool
) -> np.ndarray:
    """``fmpy.simulation.Input.interpolate`` of one column (``t``, ``v``) at every one of
    ``times``: the same comparisons and the same arithmetic, on arrays."""
    times = np.asarray(times, dtype=np.float64)
    out = np.empty(len(times), dtype=np.float64)
    n = len(t)
    if n < 2:
        out[:] = v[0]  # only one sample
        return out
    i0 = np.searchsorted(t, times)
    first = i0 == 0
    last = i0 == n
    out[first] = v[0]  # hold the first value
    out[last] = v[-1]  # hold the last value
    mid = ~(first | last)
    tm, i = times[mid], i0[mid]
    if discrete:
        i = i - 1
        if after_event:
            # while i + 1 < n and (t[i + 1] < time or isclose(time, t[i + 1])): i += 1
            active = np.ones(len(i), dtype=bool)
            while True:
                nxt = np.minimum(i + 1, n - 1)
                active &= (i + 1 < n) & ((t[nxt] < tm) | isclose(tm, t[nxt]))
                if not active.any():
                    break
                i = i + active
        out[mid] = v[i]
        return out
    nxt = np.minimum(i + 1, n - 1)
    event = isclose(tm, t[i]) & (i < n - 1) & isclose(t[i], t[nxt])
    j = i.copy()
    if after_event:  # take the value after the event: the last of the repeated rows
        j[event] = _run_end(t)[i[event]]
    values = np.empty(len(tm), dtype=np.float64)
    values[event] = v[j[event]]
    k = ~event
    i0k = i[k] - 1  # interpolate
    t0, t1 = t[i0k], t[i0k + 1]
    w0 = (t1 - tm[k]) / (t1 - t0)
    w1 = 1 - w0
    values[k] = w0 * v[i0k] + w1 * v[i0k + 1]
    out[mid] = values
    return out


def _run_end(t: np.ndarray) -> np.ndarray:
    """For each row ``i``: fmpy's ``while i < n - 1 and isclose(t[i], t[i + 1]): i += 1``."""
    n = len(t)
    stops = np.flatnonzero(~isclose(t[:-1], t[1:]))  # rows whose next is not a repeat
    stops = np.append(stops, n - 1)
    return stops[np.searchsorted(stops, np.arange(n))]


def sample_feed(
    feed: Feed, t0: float, h: float, steps: np.ndarray, after_event: bool
) -> np.ndarray:
    """``feed``'s values at steps ``steps`` (``t0 + (n - shift) h``), in its buffer's dtype."""
    times = t0 + (steps - feed.shift_steps) * h
    col = feed.column
    values = sample(times, col.times, col.values, not feed.interpolated, after_event)
    return values if feed.var.type == "Real" else values.astype(np.int32)


@dataclass
class TableSlots:
    """The table inputs of a plan: their slots in the shared buffers and every value they take.

    ``real[n]`` (``n_steps + 1`` rows) holds the Real table inputs' values from step ``n`` on,
    ``ints[n]`` the Integer, Enumeration and Boolean ones'; they go to ``real_offset ..`` and
    ``int_offset ..`` of the shared buffers. ``initial_*`` are the values set in
    initialization mode."""

    real_names: list[str]
    int_names: list[str]
    real_offset: int
    int_offset: int
    real: np.ndarray
    ints: np.ndarray
    initial_real: np.ndarray
    initial_int: np.ndarray

    @property
    def rows(self) -> int:
        return self.real.shape[0]

    def initial_values(self) -> dict[str, dict[str, float | int]]:
        """Unit -> input -> the value initialization sets (Unit.initialize's ``inputs``)."""
        out: dict[str, dict[str, float | int]] = {}
        named = [*zip(self.real_names, self.initial_real.tolist()),
                 *zip(self.int_names, self.initial_int.tolist())]  # fmt: skip
        for signal, value in named:
            unit, var = signal.split(".", 1)
            out.setdefault(unit, {})[var] = value
        return out


def sample_feeds(
    feeds: Sequence[Feed], t0: float, h: float, n_steps: int, real_offset: int, int_offset: int
) -> TableSlots:
    """Every table input at every step ``0 .. n_steps`` (the row after the last step is what
    the results show at the stop time), and at initialization."""
    steps = np.arange(n_steps + 1, dtype=np.int64)
    zero = np.zeros(1, dtype=np.int64)
    reals = [f for f in feeds if f.var.type == "Real"]
    ints = [f for f in feeds if f.var.type != "Real"]
    real = np.empty((n_steps + 1, len(reals)), dtype=np.float64)
    integer = np.empty((n_steps + 1, len(ints)), dtype=np.int32)
    for j, f in enumerate(reals):
        real[:, j] = sample_feed(f, t0, h, steps, after_event=True)
    for j, f in enumerate(ints):
        integer[:, j] = sample_feed(f, t0, h, steps, after_event=True)
    init_real = np.array(
        [sample_feed(f, t0, h, zero, after_event=False)[0] for f in reals], dtype=np.float64
    )
    init_int = np.array(
        [sample_feed(f, t0, h, zero, after_event=False)[0] for f in ints], dtype=np.int32
    )
    return TableSlots(
        [str(f.signal) for f in reals],
        [str(f.signal) for f in ints],
        real_offset,
        int_offset,
        real,
        integer,
        init_real,
        init_int,
    )
