"""A progress bar on the terminal: simulated time, real-time factor, ETA (tqdm).

It appears only on a terminal (tqdm leaves a non-TTY stream alone, so CI logs stay clean), never
with ``--quiet``, and only once a run has taken longer than ``DELAY_S`` seconds, so short runs
print nothing. It is an observer like the recorders: the master loop does not know it.
"""

from __future__ import annotations

import sys
import time
from typing import IO

import numpy as np
from tqdm import tqdm

__all__ = ["ProgressObserver", "DELAY_S"]

DELAY_S = 3.0  # runs shorter than this (wall time) show no bar at all

_FORMAT = (
    "{percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}<{remaining}{postfix}]"
)


class ProgressObserver:
    def __init__(
        self,
        sim_time: float,
        h: float,
        stream: IO[str] | None = None,
        delay: float | None = None,
        enabled: bool | None = None,
        mininterval: float = 0.5,
    ) -> None:
        """``enabled``: None shows the bar on a terminal only, False never, True always."""
        self.h = h
        self._start = time.perf_counter()
        out = stream or sys.stderr
        self._bar = tqdm(
            total=sim_time,
            file=out,
            delay=DELAY_S if delay is None else delay,
            disable=None if enabled is None else not enabled,  # None: off unless a terminal
            bar_format=_FORMAT,
            dynamic_ncols=True,
            leave=False,
            mininterval=mininterval,
        )
        self.visible = not self._bar.disable

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        if self._bar.disable or len(times) == 0:
            return
        wall = time.perf_counter() - self._start
        done = (first_step + len(times)) * self.h
        if wall > 0:
            self._bar.set_postfix_str(f"{done / wall:.1f}x real time", refresh=False)
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        self._bar.close()
