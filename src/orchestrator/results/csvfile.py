"""Results on disk, streamed block by block so that a killed run keeps what it had computed.

The master hands every block of steps (``record.block_steps``, 1000 by default: one second of
simulated time) to the recorder, which formats the rows that fall on the recording interval and
hands them to the operating system in one ``write``: a run killed with SIGKILL leaves a valid
CSV of whole rows up to the last block, a crash of the machine what was synced (at the end).

Every value reads back as the one the master held, so ``results.csv`` equals ``results.mf4``:
time and Reals are written as Python's ``repr`` of the float64 (the shortest text that parses
back to the same double: ``0.1``, ``5e-324``, ``-0.0``, ``inf``), Integers, Enumerations and
Booleans as integers (the block holds them as float64, exactly, from the master's int32 buffer).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from orchestrator.cosim.master import every_kth_row

__all__ = ["CsvRecorder"]


def _row_format(fmi_types: Sequence[str]) -> str:
    """One ``%`` format for a whole row: ``%r`` for time and each Real, ``%d`` for the others.

    ``%.9g`` (savetxt's habit) keeps 9 of a double's 17 significant digits and writes an Int32
    2147483647 as 2.14748365e+09. ``%r`` is the shortest text that reads back as the same double,
    at about twice the cost of ``%.9g`` (measured in docs/results.md); ``%.17g`` is as exact and
    a little cheaper, but writes 0.1 as 0.10000000000000001.
    """
    return ",".join(["%r"] + ["%r" if t == "Real" else "%d" for t in fmi_types]) + "\n"


class CsvRecorder:
    """``results.csv``: ``time [s]`` then one column per recorded signal, ``name [unit]``."""

    def __init__(
        self,
        path: Path,
        names: list[str],
        units: list[str | None],
        columns: list[int],
        fmi_types: Sequence[str],
        interval_steps: int,
    ) -> None:
        """``fmi_types[i]`` (Real, Integer, Enumeration, Boolean) says how column i is written."""
        if len(fmi_types) != len(columns):
            raise ValueError(f"{len(columns)} columns but {len(fmi_types)} types")
        self.path = path
        self._cols = np.array(columns, dtype=np.intp)
        self._k = interval_steps
        self._fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        header = ["time [s]"] + [f"{n} [{u}]" if u else n for n, u in zip(names, units)]
        self._put(",".join(header) + "\n")
        self._fmt = _row_format(fmi_types)
        self.rows = 0

    def write_initial(self, t0: float, row: np.ndarray) -> None:
        self._write(np.array([t0]), row[self._cols][None, :])

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        """``block[r]`` holds the values at the end of step ``first_step + r``."""
        rows = every_kth_row(first_step, self._k)
        if rows.start >= len(times):
            return
        self._write(times[rows], block[rows][:, self._cols])

    def _write(self, times: np.ndarray, rows: np.ndarray) -> None:
        # One ``%`` per row on Python floats (tolist): np.savetxt's own set-up per call costs
        # 0.15 ms, which in real time (a block every 10 ms, one row in it) is a sixth of a step.
        fmt = self._fmt
        lines = [fmt % (t, *r) for t, r in zip(times.tolist(), rows.tolist())]
        self._put("".join(lines))
        self.rows += len(times)

    def _put(self, text: str) -> None:
        """One write of whole lines, so that a kill never leaves half a row."""
        assert self._fd is not None
        data = memoryview(text.encode())
        while data:
            data = data[os.write(self._fd, data) :]

    def close(self) -> None:
        if self._fd is not None:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = None
