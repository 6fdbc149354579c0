"""Input tables (``inputs:``): reading the CSV and MDF files, and what a column may feed.

A table is a time series per column: a CSV in the FMI cross-check layout (``<Model>_in.csv``: a
header, the time in the first column, one column per input, ``name`` or ``name [unit]``) or
channels of an MDF file (asammdf; each channel with its own time stamps and unit). Every file is
read once, when the scenario is checked (:func:`read_tables`); what is wrong with it (it does not
read, a time goes back, a value is not a number) is a problem of the scenario, located at the
``inputs`` item that names the file, with the file's own line (CSV) or sample (MDF) in the
message. Which column feeds which input is checked in :mod:`orchestrator.scenario.check`; how a
table is sampled at the step times, in :mod:`orchestrator.cosim.tables`.
"""

from __future__ import annotations

import csv
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.model_description import ModelVariable

from orchestrator.errors import InputError, Problem
from orchestrator.scenario.model import Scenario, Signal

__all__ = [
    "Column",
    "Feed",
    "Table",
    "read_table",
    "read_tables",
    "value_problem",
    "interpolated",
    "CSV_SUFFIXES",
    "MDF_SUFFIXES",
]

CSV_SUFFIXES = (".csv",)
MDF_SUFFIXES = (".mf4", ".mdf")
_NAME_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]$")
INT32 = (-(2**31), 2**31 - 1)


@dataclass(frozen=True)
class Column:
    """One column of a table: ``values[i]`` holds from ``times[i]`` (float64 both; a CSV's
    columns share one ``times`` array)."""

    name: str
    unit: str | None
    times: np.ndarray
    values: np.ndarray
    file: Path
    kind: str  # "csv" or "mdf"

    def where(self, row: int) -> str:
        """``FILE:LINE`` of a CSV row, ``FILE: channel NAME, sample ROW (t = T s)`` in an MDF."""
        if self.kind == "csv":
            return f"{self.file}:{_csv_line(self.file, row)}"
        return (
            f"{self.file}: channel {self.name!r}, sample {row} (t = {float(self.times[row])!r} s)"
        )


@dataclass
class Table:
    """What was read of one file: the columns asked for (a CSV: all of them), every name the
    file has (for 'did you mean'), and a message per column that was found but cannot be used
    (an MDF channel in several groups, or one that holds no numbers)."""

    file: Path
    kind: str
    columns: dict[str, Column]
    names: list[str]
    unusable: dict[str, str] = field(default_factory=dict)

    @property
    def time_name(self) -> str:
        return self.names[0] if self.kind == "csv" else "time"


@dataclass(frozen=True)
class Feed:
    """A checked table input: ``column`` feeds ``signal`` (``var`` of its unit), sampled at
    the step times shifted by ``shift_steps`` steps (``inputs[index].time_shift``)."""

    signal: Signal
    var: ModelVariable
    column: Column
    shift_steps: int
    index: int

    @property
    def interpolated(self) -> bool:
        return interpolated(self.var)


def interpolated(var: ModelVariable) -> bool:
    """fmpy's rule (``simulation.Input``): a Real input that is neither discrete nor tunable is
    interpolated linearly between the rows; everything else is held from its row on."""
    return var.type in ("Real", "Float32", "Float64") and var.variability not in (
        "discrete",
        "tunable",
    )


def kind_of(path: Path) -> str | None:
    suffix = path.suffix.lower()
    if suffix in CSV_SUFFIXES:
        return "csv"
    if suffix in MDF_SUFFIXES:
        return "mdf"
    return None


def read_table(
    path: Path, channels: list[str] | None = None, group: int | str | None = None
) -> Table:
    """The table in ``path``: every column of a CSV, the ``channels`` of an MDF file (from
    channel ``group``, an index or an acquisition name, if given). Raises InputError (its
    message names the file) for a file that cannot be used at all."""
    kind = kind_of(path)
    if kind is None:
        raise InputError(
            f"{path}: an input table is a CSV file ({', '.join(CSV_SUFFIXES)}) or an MDF file "
            f"({', '.join(MDF_SUFFIXES)})"
        )
    if path.is_dir():
        raise InputError(f"{path} is a folder, not an input table")
    if not path.is_file():
        raise InputError(f"{path}: cannot read input table (No such file or directory)")
    if kind == "csv":
        return _read_csv(path)
    return _read_mdf(path, channels or [], group)


def read_tables(scenario: Scenario) -> tuple[dict[int, Table], list[Problem]]:
    """Every table of ``inputs:`` (by item index), each file read once (an MDF file once per
    channel group given, with the channels of all items that name it), and a problem, at the
    item's ``file`` (or ``unit``, ``group``), for each that cannot be used."""
    tables: dict[int, Table] = {}
    problems: list[Problem] = []
    if ("inputs",) in scenario.pruned:
        return tables, problems
    src = scenario.source
    wanted: dict[tuple[Path, int | str | None], list[str]] = {}  # file, group -> channels
    items: dict[int, tuple[Path, int | str | None]] = {}
    for i, spec in enumerate(scenario.inputs):
        path = scenario.resolve(spec.file)
        kind = kind_of(path)
        if kind == "csv" and spec.group is not None:
            problems.append(
                src.problem(("inputs", i, "group"), "group: selects a channel group of an MDF "
                            f"file; {path.name} is a CSV file")
            )  # fmt: skip
        elif kind == "mdf" and spec.unit is not None:
            problems.append(
                src.problem(("inputs", i, "unit"), "unit: matches the columns of a CSV file by "
                            f"name; name the channels of the MDF file {path.name} with to:")
            )  # fmt: skip
        else:
            items[i] = key = (path, spec.group)
            wanted.setdefault(key, []).extend(spec.targets() if kind == "mdf" else [])
    read: dict[tuple[Path, int | str | None], Table | InputError] = {}
    for key, channels in wanted.items():
        try:
            read[key] = read_table(key[0], list(dict.fromkeys(channels)), key[1])
        except InputError as e:
            read[key] = e
    for i, key in items.items():
        got = read[key]
        if isinstance(got, InputError):
            problems.append(src.problem(("inputs", i, "file"), str(got)))
        else:
            tables[i] = got
    return tables, problems


def value_problem(column: Column, var: ModelVariable, signal: Signal) -> str | None:
    """Why ``column`` cannot feed ``var`` (a value that is not finite, not whole for an Integer,
    not 0 or 1 for a Boolean), at the first row that shows it; None if it can."""
    v = column.values
    lo, hi = INT32
    checks = [(~np.isfinite(v), "a table holds finite numbers")]
    if var.type in ("Integer", "Enumeration"):
        what = f"{signal} is an {var.type} input: give whole numbers (32 bits)"
        checks.append(((v != np.round(v)) | (v < lo) | (v > hi), what))
    elif var.type == "Boolean":
        checks.append(((v != 0.0) & (v != 1.0), f"{signal} is a Boolean input: give 0 or 1"))
    for wrong, what in checks:
        bad = np.flatnonzero(wrong)
        if len(bad):
            row = int(bad[0])
            return f"{column.where(row)}: {column.name} is {float(v[row])!r}; {what}"
    return None


# -- CSV ---------------------------------------------------------------------------------------


def _split_header(cell: str) -> tuple[str, str | None]:
    """``name [unit]`` -> (name, unit); ``name`` -> (name, None)."""
    cell = cell.strip()
    m = _NAME_UNIT.match(cell)
    if m:
        return m.group(1).strip(), m.group(2).strip() or None
    return cell, None


def _read_csv(path: Path) -> Table:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            header = next(csv.reader(f), None)
    except OSError as e:
        raise InputError(f"{path}: cannot read input table ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not a UTF-8 text file (byte {e.start}: {e.reason})") from None
    except csv.Error as e:
        raise InputError(f"{path}:1: not a CSV header ({e})") from None
    if not header or len(header) < 2:
        raise InputError(
            f"{path}:1: expected a header: the time, then one column per input (got "
            f"{len(header or [])} column{'' if len(header or []) == 1 else 's'})"
        )
    named = [_split_header(h) for h in header]
    names = [n for n, _ in named]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise InputError(f"{path}:1: column {dupes[0]!r} is named twice")
    if any(not n for n in names):
        raise InputError(f"{path}:1: column {names.index('') + 1} has no name")
    time_unit = named[0][1]
    if time_unit not in (None, "s"):
        raise InputError(f"{path}:1: the time column {names[0]!r} is in {time_unit}; give s")
    data = _csv_numbers(path, len(names))
    times = np.ascontiguousarray(data[:, 0])
    back = np.flatnonzero(np.diff(times) < 0)
    bad = np.flatnonzero(~np.isfinite(times))
    if len(bad):
        row = int(bad[0])
        raise InputError(f"{path}:{_csv_line(path, row)}: time is {float(times[row])!r}")
    if len(back):
        row = int(back[0]) + 1
        raise InputError(
            f"{path}:{_csv_line(path, row)}: time goes back from {float(times[row - 1])!r} to "
            f"{float(times[row])!r} s (times must not decrease; a repeated time is an event)"
        )
    columns = {
        n: Column(n, u, times, np.ascontiguousarray(data[:, j]), path, "csv")
        for j, (n, u) in enumerate(named)
        if j > 0
    }
    return Table(path, "csv", columns, names)


def _csv_numbers(path: Path, width: int) -> np.ndarray:
    """The rows after the header as float64 (Python's float() of each field: numpy's reader,
    then, to say where it failed, a line-by-line pass)."""
    try:
        data = np.loadtxt(
            path,
            delimiter=",",
            skiprows=1,
            comments=None,
            quotechar='"',
            ndmin=2,
            dtype=np.float64,
            encoding="utf-8",
        )
    except (ValueError, UnicodeDecodeError):
        data = None
    if data is not None and data.shape[1] == width:
        if data.shape[0] == 0:
            raise InputError(f"{path}: no rows after the header")
        return data
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        reader = csv.reader(f)
        next(reader, None)
        rows = 0
        for fields in reader:
            if not fields:
                continue
            rows += 1
            line = reader.line_num
            if len(fields) != width:
                raise InputError(
                    f"{path}:{line}: {len(fields)} field{'s' if len(fields) != 1 else ''}; "
                    f"the header has {width}"
                )
            for cell in fields:
                try:
                    float(cell)
                except ValueError:
                    raise InputError(f"{path}:{line}: {cell.strip()!r} is not a number") from None
    if rows == 0:
        raise InputError(f"{path}: no rows after the header")
    raise InputError(f"{path}: not a table of numbers")  # pragma: no cover - numpy and we differ


def _csv_line(path: Path, row: int) -> int:
    """The line number of data row ``row`` (0: the first after the header; blank lines skipped,
    as numpy's reader skips them)."""
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        reader = csv.reader(f)
        next(reader, None)
        seen = -1
        for fields in reader:
            if fields:
                seen += 1
                if seen == row:
                    return reader.line_num
    return 0  # pragma: no cover - the row came from this file


# -- MDF ---------------------------------------------------------------------------------------


def _read_mdf(path: Path, channels: list[str], group: int | str | None) -> Table:
    from asammdf import MDF  # imported when an MDF table is used: it takes a while

    try:
        mdf = MDF(str(path))
    except Exception as e:  # asammdf raises many kinds for a file that is not MDF
        raise InputError(f"{path}: not a readable MDF file ({e})") from None
    with mdf:
        groups = _groups(mdf, path, group)
        masters: Mapping[int, int] = mdf.masters_db
        db: Mapping[str, Any] = mdf.channels_db
        names = sorted(n for n, where in db.items() if any(masters.get(g) != c for g, c in where))
        columns: dict[str, Column] = {}
        unusable: dict[str, str] = {}
        for name in channels:
            found = [(g, c) for g, c in db.get(name, ()) if g in groups]
            if len(found) > 1:
                shown = ", ".join(f"{g} ({_acq_name(mdf, g)})" for g, _ in found)
                unusable[name] = (
                    f"{path} has channel {name!r} in groups {shown}: choose one with group:"
                )
                continue
            if not found:
                continue
            g, c = found[0]
            sig = mdf.get(name, group=g, index=c)
            samples = np.asarray(sig.samples)
            if samples.ndim != 1 or samples.dtype.kind not in "biuf":
                unusable[name] = f"{path}: channel {name!r} holds no numbers ({samples.dtype})"
                continue
            times = np.ascontiguousarray(sig.timestamps, dtype=np.float64)
            values = np.ascontiguousarray(samples, dtype=np.float64)
            column = Column(name, sig.unit or None, times, values, path, "mdf")
            message = _time_problem(column)
            if message:
                unusable[name] = message
            elif len(times) == 0:
                unusable[name] = f"{path}: channel {name!r} has no samples"
            else:
                columns[name] = column
    return Table(path, "mdf", columns, names, unusable)


def _groups(mdf: Any, path: Path, group: int | str | None) -> set[int]:
    count = len(mdf.groups)
    if group is None:
        return set(range(count))
    if isinstance(group, int):
        if not 0 <= group < count:
            raise InputError(f"{path} has no channel group {group} (it has 0 to {count - 1})")
        return {group}
    found = {g for g in range(count) if _acq_name(mdf, g) == group}
    if not found:
        have = ", ".join(repr(_acq_name(mdf, g)) for g in range(count))
        raise InputError(f"{path} has no channel group named {group!r} (it has {have})")
    return found


def _acq_name(mdf: Any, g: int) -> str:
    cg = typing.cast(Any, mdf.groups[g]).channel_group
    return str(getattr(cg, "acq_name", "") or "")


def _time_problem(column: Column) -> str | None:
    t = column.times
    bad = np.flatnonzero(~np.isfinite(t))
    if len(bad):
        return f"{column.where(int(bad[0]))}: time is {float(t[int(bad[0])])!r}"
    back = np.flatnonzero(np.diff(t) < 0)
    if len(back):
        row = int(back[0]) + 1
        before, after = float(t[row - 1]), float(t[row])
        return (
            f"{column.where(row)}: time goes back from {before!r} to {after!r} s (times must not "
            "decrease; a repeated time is an event)"
        )
    return None
