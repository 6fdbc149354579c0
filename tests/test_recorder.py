"""results.csv: the rows on the recording interval, formatted exactly as numpy's savetxt."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from orchestrator.results.csvfile import CsvRecorder


def test_rows_on_the_interval_are_written_as_savetxt_writes_them(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    block = rng.normal(size=(40, 4)) * 10.0 ** rng.integers(-12, 12, size=(40, 4))
    block[3] = [0.0, -0.0, 1e-320, 1.5e300]
    rec = CsvRecorder(tmp_path / "r.csv", ["a", "c"], ["m", None], [0, 2], interval_steps=3)
    times = (np.arange(40) + 1) * 0.001
    rec.on_block(0, times[:17], block[:17])  # blocks that do not line up with the interval
    rec.on_block(17, times[17:], block[17:])
    rec.close()
    rows = np.arange(2, 40, 3)  # steps 3, 6, 9, ... end on the interval
    expected = io.StringIO()
    data = np.column_stack([times[rows], block[rows][:, [0, 2]]])
    np.savetxt(expected, data, delimiter=",", fmt="%.9g")
    text = (tmp_path / "r.csv").read_text()
    assert text == "time [s],a [m],c\n" + expected.getvalue()
    assert rec.rows == len(rows)
