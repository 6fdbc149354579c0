"""Results on disk, streamed block by block so that a killed run keeps what it had computed.

The master hands every block of steps (``record.block_steps``, 1000 by default: one second of
simulated time) to the recorder, which formats the rows that fall on the recording interval and
hands them to the operating system in one ``write``: a run killed with SIGKILL leaves a valid
CSV of whole rows up to the last block, a crash of the machine what was synced (at the end).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from orchestrator.cosim.master import every_kth_row

__all__ = ["CsvRecorder"]


class CsvRecorder:
    """``results.csv``: ``time [s]`` then one column per recorded signal, ``name [unit]``."""

    def __init__(
        self,
        path: Path,
        names: list[str],
        units: list[str | None],
        columns: list[int],
        interval_steps: int,
    ) -> None:
        self.path = path
        self._cols = np.array(columns, dtype=np.intp)
        self._k = interval_steps
        self._fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        header = ["time [s]"] + [f"{n} [{u}]" if u else n for n, u in zip(names, units)]
        self._put(",".join(header) + "\n")
        self._fmt = ",".join(["%.9g"] * (len(columns) + 1)) + "\n"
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
        # np.savetxt's format, one ``%`` per row: savetxt's own set-up per call costs 0.15 ms,
        # which in real time (a block every 10 ms, one row in it) is a sixth of a step.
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
