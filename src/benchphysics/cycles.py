"""Drive cycles: speed traces as piecewise-linear tables.

The NEDC (and its ECE-15 and EUDC parts) is built from its definition in UNECE R83; WLTC class
3b, UDDS, HWFET and US06 are shipped as data (``data/cycles/``, from fastsim, Apache-2.0; see the
README there); FTP-75 is the UDDS followed by its first 505 s.
"""

from __future__ import annotations

import bisect
import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = [
    "DriveCycle",
    "CycleError",
    "nedc",
    "ece15",
    "eudc",
    "cbd",
    "ftp75",
    "shipped",
    "load",
    "load_csv",
    "is_cycle_file",
    "builtin",
    "BUILTIN",
    "CATALOGUE",
]

KMH = 1.0 / 3.6


class CycleError(ValueError):
    """A cycle table that cannot be used (bad header, non-monotonic time, negative speed)."""


@dataclass(frozen=True)
class CycleStats:
    duration_s: float
    distance_km: float
    max_speed_kmh: float


class DriveCycle:
    """A speed trace ``v(t)`` interpolated linearly between its points; 0 outside them.

    ``speed_at`` keeps the index of the last lookup, so marching forward in time (as a driver
    does, 1000 times a second) costs O(1) instead of a bisection.
    """

    def __init__(self, name: str, times_s: Sequence[float], speeds_kmh: Sequence[float]) -> None:
        if len(times_s) != len(speeds_kmh) or len(times_s) < 2:
            raise CycleError(f"cycle {name!r}: need at least two (time, speed) points")
        for i in range(1, len(times_s)):
            if not times_s[i] > times_s[i - 1]:
                raise CycleError(
                    f"cycle {name!r}: time must increase, but row {i + 1} has "
                    f"{times_s[i]} after {times_s[i - 1]}"
                )
        for i, v in enumerate(speeds_kmh):
            if not (v >= 0.0 and math.isfinite(v)):
                raise CycleError(f"cycle {name!r}: speed {v} at row {i + 1} is not a finite >= 0")
        self.name = name
        self.times = [float(t) for t in times_s]
        self.speeds = [float(v) * KMH for v in speeds_kmh]  # m/s
        self._slopes = [
            (self.speeds[i + 1] - self.speeds[i]) / (self.times[i + 1] - self.times[i])
            for i in range(len(self.times) - 1)
        ]
        self._i = 0

    @property
    def duration(self) -> float:
        return self.times[-1] - self.times[0]

    def speed_at(self, t: float) -> float:
        """Speed in m/s at time ``t`` (s)."""
        i = self._i
        times = self.times
        if times[i] <= t < times[i + 1]:  # where the last lookup was: nearly every call
            return self.speeds[i] + self._slopes[i] * (t - times[i])
        if t <= times[0]:
            return self.speeds[0]
        if t >= times[-1]:
            return self.speeds[-1]
        i = bisect.bisect_right(times, t) - 1
        self._i = i
        return self.speeds[i] + self._slopes[i] * (t - times[i])

    def stats(self) -> CycleStats:
        dist = 0.0
        for i in range(1, len(self.times)):
            dist += (
                0.5 * (self.speeds[i] + self.speeds[i - 1]) * (self.times[i] - self.times[i - 1])
            )
        return CycleStats(self.duration, dist / 1000.0, max(self.speeds) / KMH)

    def to_csv(self, path: Path) -> None:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time_s", "speed_kmh"])
            for t, v in zip(self.times, self.speeds):
                w.writerow([repr(t), repr(v / KMH)])


def _from_segments(name: str, segments: Sequence[tuple[float, float]]) -> DriveCycle:
    """Build a trace from ``(duration_s, end_speed_kmh)`` segments starting at rest at t = 0."""
    times = [0.0]
    speeds = [0.0]
    for duration, v_end in segments:
        times.append(times[-1] + duration)
        speeds.append(v_end)
    return DriveCycle(name, times, speeds)


# UNECE Regulation No. 83, Annex 4a, Table A4a/1: the elementary urban cycle (ECE-15), as
# (duration s, speed at the end km/h). Gear changes hold the speed, except the change at
# operation 22, which the regulation places in the deceleration from 35 to 32 km/h.
_ECE15 = [
    (11, 0),  # 1 idle
    (4, 15),  # 2 accel 1.04 m/s2
    (8, 15),  # 3 steady
    (2, 10),  # 4 decel -0.69
    (3, 0),  # 5 decel, clutch disengaged -0.92
    (21, 0),  # 6 idle
    (5, 15),  # 7 accel 0.83
    (2, 15),  # 8 gear change
    (5, 32),  # 9 accel 0.94
    (24, 32),  # 10 steady
    (8, 10),  # 11 decel -0.75
    (3, 0),  # 12 decel, clutch disengaged -0.92
    (21, 0),  # 13 idle
    (5, 15),  # 14 accel 0.83
    (2, 15),  # 15 gear change
    (9, 35),  # 16 accel 0.62
    (2, 35),  # 17 gear change
    (8, 50),  # 18 accel 0.52
    (12, 50),  # 19 steady
    (8, 35),  # 20 decel -0.52
    (13, 35),  # 21 steady
    (2, 32),  # 22 gear change
    (7, 10),  # 23 decel -0.86
    (3, 0),  # 24 decel, clutch disengaged -0.92
    (7, 0),  # 25 idle
]

# Same regulation, Table A4a/2: the extra-urban cycle (EUDC).
_EUDC = [
    (20, 0),  # 1 idle
    (5, 15),  # 2 accel 0.83
    (2, 15),  # 3 gear change
    (9, 35),  # 4 accel 0.62
    (2, 35),  # 5 gear change
    (8, 50),  # 6 accel 0.52
    (2, 50),  # 7 gear change
    (13, 70),  # 8 accel 0.43
    (50, 70),  # 9 steady
    (8, 50),  # 10 decel -0.69
    (69, 50),  # 11 steady
    (13, 70),  # 12 accel 0.43
    (50, 70),  # 13 steady
    (35, 100),  # 14 accel 0.24
    (30, 100),  # 15 steady
    (20, 120),  # 16 accel 0.28
    (10, 120),  # 17 steady
    (16, 80),  # 18 decel -0.69
    (8, 50),  # 19 decel -1.04
    (10, 0),  # 20 decel, clutch disengaged -1.39
    (20, 0),  # 21 idle
]


def ece15() -> DriveCycle:
    return _from_segments("ECE-15", _ECE15)


def eudc() -> DriveCycle:
    return _from_segments("EUDC", _EUDC)


def nedc() -> DriveCycle:
    """NEDC: four ECE-15 urban cycles followed by the EUDC (1180 s)."""
    return _from_segments("NEDC", _ECE15 * 4 + _EUDC)


# SAE J1376 Central Business District (CBD) bus cycle: 14 repetitions of a 40 s "sawtooth" of
# idle, acceleration to 20 mph, cruise and deceleration. The published characteristics (US
# heavy-duty CBD cycle, SAE J1376): 560 s, maximum 32.18 km/h (20 mph), 3.22 km, average
# acceleration 0.89 m/s2, maximum 1.79 m/s2. We build it from those: 7 s idle; 10 s acceleration
# along v = V (1 - (1 - t/10)^2), which starts at 2V/10 = 1.79 m/s2 and averages V/10 = 0.89;
# 15 s cruise; 8 s deceleration at 2.5 mph/s (1.12 m/s2). It is sampled every 0.5 s. The SAE
# time-speed table itself is not public; tests/test_cycles.py checks these characteristics, and
# docs/hev.md says how to point `cycle:` at your own table (the CCBC, for instance).
_CBD_V = 20.0 * 1.609344  # km/h


def _cbd_segment(t0: float) -> list[tuple[float, float]]:
    pts = [(t0, 0.0), (t0 + 7.0, 0.0)]
    for k in range(1, 21):
        u = k * 0.5 / 10.0
        pts.append((t0 + 7.0 + 10.0 * u, _CBD_V * (1.0 - (1.0 - u) ** 2)))
    pts.append((t0 + 32.0, _CBD_V))
    pts.append((t0 + 40.0, 0.0))
    return pts


def cbd() -> DriveCycle:
    """SAE J1376 CBD bus cycle as built from its published characteristics (560 s)."""
    pts = [(0.0, 0.0)]
    for i in range(14):
        pts += _cbd_segment(40.0 * i)[1:]
    return DriveCycle("CBD", [t for t, _ in pts], [v for _, v in pts])


def _fastsim_table(file: str) -> tuple[list[float], list[float]]:
    """Times (s) and speeds (km/h) of a fastsim cycle file (cycSecs, cycMps, ...)."""
    text = resources.files("benchphysics").joinpath(f"data/cycles/{file}").read_text("utf-8-sig")
    rows = list(csv.DictReader(io.StringIO(text)))
    return [float(r["cycSecs"]) for r in rows], [float(r["cycMps"]) / KMH for r in rows]


_SHIPPED = {
    "wltc3b": ("WLTC class 3b", "wltc_3b.csv"),
    "udds": ("UDDS", "udds.csv"),
    "hwfet": ("HWFET", "hwfet.csv"),
    "us06": ("US06", "us06.csv"),
}


def shipped(name: str) -> DriveCycle:
    """One of the cycles shipped as data (``data/cycles/``)."""
    title, file = _SHIPPED[name]
    times, speeds = _fastsim_table(file)
    return DriveCycle(title, times, speeds)


FTP75_HOT_START_S = 505.0  # the UDDS's first phase, driven again after the 10-minute soak


def ftp75() -> DriveCycle:
    """FTP-75: the UDDS (cold start and stabilised phases) then its first 505 s (hot start)."""
    times, speeds = _fastsim_table("udds.csv")
    end = times[-1]
    hot = [(t, v) for t, v in zip(times, speeds) if 0.0 < t <= FTP75_HOT_START_S]
    return DriveCycle("FTP-75", times + [end + t for t, _ in hot], speeds + [v for _, v in hot])


@dataclass(frozen=True)
class CycleEntry:
    build: Callable[[], DriveCycle]
    source: str


CATALOGUE: dict[str, CycleEntry] = {
    "nedc": CycleEntry(nedc, "UNECE R83 Annex 4a, built from its definition"),
    "ece15": CycleEntry(ece15, "UNECE R83 Annex 4a (urban part of the NEDC)"),
    "eudc": CycleEntry(eudc, "UNECE R83 Annex 4a (extra-urban part of the NEDC)"),
    "wltc3b": CycleEntry(lambda: shipped("wltc3b"), "UNECE GTR 15; data: fastsim (Apache-2.0)"),
    "udds": CycleEntry(lambda: shipped("udds"), "US EPA 40 CFR 86; data: fastsim (Apache-2.0)"),
    "ftp75": CycleEntry(ftp75, "US EPA 40 CFR 86: UDDS + its first 505 s"),
    "hwfet": CycleEntry(lambda: shipped("hwfet"), "US EPA 40 CFR 600; data: fastsim (Apache-2.0)"),
    "us06": CycleEntry(lambda: shipped("us06"), "US EPA 40 CFR 86; data: fastsim (Apache-2.0)"),
    "cbd": CycleEntry(cbd, "SAE J1376 CBD bus cycle, built from its published characteristics"),
}
BUILTIN = {name: entry.build for name, entry in CATALOGUE.items()}


def _key(name: str) -> str:
    return "".join(ch for ch in name.lower() if ch.isalnum())


def builtin(name: str) -> DriveCycle:
    """A built-in cycle by name; case, spaces, ``-`` and ``_`` are ignored (``WLTC-3b``)."""
    try:
        return BUILTIN[_key(name)]()
    except KeyError:
        raise CycleError(
            f"unknown cycle {name!r}; built-in cycles are {', '.join(BUILTIN)}, "
            "or give a CSV file with columns time_s,speed_kmh"
        ) from None


def is_cycle_file(spec: str | Path) -> bool:
    """Whether a cycle ``spec`` names a CSV file (it ends in .csv or names a folder), not a
    built-in cycle. The one rule for the driver FMU and the orchestrator alike."""
    text = str(spec)
    return text.lower().endswith(".csv") or "/" in text or "\\" in text


def load(spec: str | Path) -> DriveCycle:
    """A built-in cycle by name, or a CSV file when ``spec`` ends in .csv or names a folder."""
    return load_csv(spec) if is_cycle_file(spec) else builtin(str(spec))


def load_csv(path: str | Path) -> DriveCycle:
    """Read a ``time_s,speed_kmh`` CSV (header required; extra columns ignored)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise CycleError(f"{path}: cannot read cycle file ({e.strerror})") from None
    rows = list(csv.reader(line for line in text.splitlines() if line.strip()))
    if not rows:
        raise CycleError(f"{path}: empty cycle file")
    header = [h.strip() for h in rows[0]]
    if "time_s" not in header or "speed_kmh" not in header:
        raise CycleError(f"{path}: header must name columns time_s and speed_kmh, got {header}")
    it, iv = header.index("time_s"), header.index("speed_kmh")
    times, speeds = [], []
    for n, row in enumerate(rows[1:], start=2):
        try:
            times.append(float(row[it]))
            speeds.append(float(row[iv]))
        except (ValueError, IndexError):
            raise CycleError(f"{path}:{n}: expected two numbers, got {row}") from None
    return DriveCycle(path.stem, times, speeds)
