"""results.csv: the rows on the recording interval, each value written so it reads back exactly.

The expected texts are written out by hand (Python's shortest round-trip repr of each double, the
decimal digits of each Int32), not produced by the code under test.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from orchestrator.results.csvfile import CsvRecorder

# (value, its text in results.csv): doubles that %.9g (the old format) did not keep.
REALS = [
    (0.1234567890123456, "0.1234567890123456"),
    (0.1, "0.1"),
    (5e-324, "5e-324"),  # the smallest subnormal
    (2.2250738585072014e-308, "2.2250738585072014e-308"),  # the smallest normal
    (1.7976931348623157e308, "1.7976931348623157e+308"),  # the largest double
    (-0.0, "-0.0"),
    (1.0 + 2.0**-52, "1.0000000000000002"),  # one ulp above 1
    (123456789.00000001, "123456789.00000001"),
    (-2.5e-17, "-2.5e-17"),
    (float("inf"), "inf"),
]
INT32 = [(2147483647, "2147483647"), (-2147483648, "-2147483648"), (0, "0"), (-1, "-1")]


def bits(values: np.ndarray) -> np.ndarray:
    """The float64s' bit patterns: equal only when bit for bit equal (-0.0 is not 0.0)."""
    return np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)


def read_rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_reals_and_int32_extremes_are_written_exactly(tmp_path: Path) -> None:
    n = len(REALS)
    block = np.zeros((n, 4))
    block[:, 0] = [v for v, _ in REALS]  # a Real column
    block[:, 1] = [v for v, _ in INT32] * 2 + [7] * (n - 2 * len(INT32))  # an Integer column
    block[:, 2] = [1, 0] * (n // 2)  # a Boolean column
    block[:, 3] = 99.0  # not recorded
    times = np.array([0.001, 0.002, 0.003, 1.7976931348623157e308] + [0.1 * i for i in range(6)])
    rec = CsvRecorder(
        tmp_path / "r.csv",
        ["u.x", "u.n", "u.b"],
        ["m", None, None],
        [0, 1, 2],
        ["Real", "Integer", "Boolean"],
        interval_steps=1,
    )
    rec.on_block(0, times, block)
    rec.close()
    rows = read_rows(tmp_path / "r.csv")
    assert rows[0] == ["time [s]", "u.x [m]", "u.n", "u.b"]
    assert [r[1] for r in rows[1:]] == [text for _, text in REALS]
    assert [r[2] for r in rows[1:9]] == [text for _, text in INT32] * 2
    assert [r[3] for r in rows[1:]] == ["1", "0"] * (n // 2)
    assert [r[0] for r in rows[1:5]] == ["0.001", "0.002", "0.003", "1.7976931348623157e+308"]
    back = np.array([float(r[1]) for r in rows[1:]])
    np.testing.assert_array_equal(bits(back), bits(np.array([v for v, _ in REALS])))
    assert rec.rows == n


def test_the_initial_row_is_written_the_same_way(tmp_path: Path) -> None:
    rec = CsvRecorder(
        tmp_path / "r.csv", ["a", "i"], [None, None], [1, 0], ["Real", "Enumeration"], 1
    )
    rec.write_initial(0.0, np.array([-2147483648.0, 0.1234567890123456]))
    rec.close()
    assert (tmp_path / "r.csv").read_text() == "time [s],a,i\n0.0,0.1234567890123456,-2147483648\n"


def test_rows_on_the_interval_read_back_bit_for_bit(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    block = rng.normal(size=(40, 4)) * 10.0 ** rng.integers(-300, 300, size=(40, 4))
    block[3] = [0.0, -0.0, 1e-320, 1.5e300]
    block[5] = [5e-324, -1.7976931348623157e308, 0.1234567890123456, -5e-324]
    rec = CsvRecorder(
        tmp_path / "r.csv", ["a", "c"], ["m", None], [0, 2], ["Real", "Real"], interval_steps=3
    )
    times = (np.arange(40) + 1) * 0.001
    rec.on_block(0, times[:17], block[:17])  # blocks that do not line up with the interval
    rec.on_block(17, times[17:], block[17:])
    rec.close()
    rows = np.arange(2, 40, 3)  # steps 3, 6, 9, ... end on the interval
    text = read_rows(tmp_path / "r.csv")
    assert text[0] == ["time [s]", "a [m]", "c"]
    back = np.array([[float(v) for v in r] for r in text[1:]])
    np.testing.assert_array_equal(bits(back[:, 0]), bits(times[rows]))
    np.testing.assert_array_equal(bits(back[:, 1:]), bits(block[rows][:, [0, 2]]))
    assert rec.rows == len(rows)


def test_a_type_for_every_column(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="2 columns but 1 types"):
        CsvRecorder(tmp_path / "r.csv", ["a", "b"], [None, None], [0, 1], ["Real"], 1)
