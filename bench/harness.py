"""The benchmark run: every runner in its own pinned process, repeats interleaved, one report.

Repeats are interleaved (all runners once, then all again) so that a change in the machine's
load spreads over every runner instead of landing on one. Each child runs under
``taskset -c CPU`` and inherits the harness's niceness (``make bench`` runs it with
``nice -n 10``); its peak RSS, CPU time and exit status come from ``os.wait4``.

Before a number is reported, each runner's samples are compared with the reference of its
stepping scheme (see purepython.py); a runner that disagrees is flagged in the table and in the
JSON (``agrees: false``).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from statistics import median
from typing import Any

from .synthetic import ROOT

__all__ = ["Launcher", "Series", "deviation", "TOLERANCE"]

# Largest deviation, relative to each signal's largest magnitude, at which two runs count as the
# same trajectory: the peers compute time from an integer or accumulated clock (1e-12), while one
# step of coupling delay is about 3e-3.
TOLERANCE = 1e-6


def deviation(a: dict[str, Any], ref: dict[str, Any]) -> float:
    """Largest |a - ref| over all common signals and sample times, relative to ref's scale."""
    if len(a["times"]) != len(ref["times"]) or not ref["times"]:
        return float("inf")
    if any(abs(x - y) > 1e-9 for x, y in zip(a["times"], ref["times"])):
        return float("inf")
    ia = {n: i for i, n in enumerate(a["names"])}
    worst = 0.0
    for j, name in enumerate(ref["names"]):
        if name not in ia:
            return float("inf")
        i = ia[name]
        col = [row[j] for row in ref["values"]]
        scale = max(max(abs(v) for v in col), 1e-9)
        err = max(abs(ra[i] - rr[j]) for ra, rr in zip(a["values"], ref["values"]))
        worst = max(worst, err / scale)
    return worst


@dataclass
class Series:
    """The repeats of one runner on one system."""

    runner: str
    runs: list[dict[str, Any]] = field(default_factory=list)
    unavailable: str | None = None
    failed: str | None = None

    @property
    def ok(self) -> bool:
        return bool(self.runs) and self.unavailable is None and self.failed is None

    def us_per_step(self) -> list[float]:
        return [r["loop_s"] / r["steps"] * 1e6 for r in self.runs]

    def median_us(self) -> float:
        return median(self.us_per_step())

    def median_cpu_us(self) -> float | None:
        cpu = [r.get("loop_cpu_s") for r in self.runs]
        if any(c is None for c in cpu):
            return None
        return median(c / r["steps"] * 1e6 for c, r in zip(cpu, self.runs))

    def median_loop_s(self) -> float:
        return median(r["loop_s"] for r in self.runs)

    def peak_rss_mb(self) -> float:
        return max(r["peak_rss_mb"] for r in self.runs)


class Launcher:
    """Starts children pinned to one core and collects their results."""

    def __init__(self, cpu: int, verbose: bool = True) -> None:
        if shutil.which("taskset") is None:
            raise RuntimeError("taskset (util-linux) is needed to pin the runs to one core")
        self.cpu = cpu
        self.verbose = verbose

    def run(
        self, runner: str, scenario: Path, overrides: list[str], samples: bool = True
    ) -> dict[str, Any]:
        """One child run; raises ``Unavailable`` (exit 3) or ``RuntimeError`` (any other)."""
        with tempfile.TemporaryDirectory(prefix="dynobed-bench-") as tmp:
            work = Path(tmp)
            result = work / "result.json"
            cmd = ["taskset", "-c", str(self.cpu), sys.executable, "-m", "bench.child", runner]
            cmd += ["--scenario", str(scenario), "--work", str(work), "--result", str(result)]
            for o in overrides:
                cmd += ["--set", o]
            if not samples:
                cmd.append("--no-samples")
            with open(work / "log.txt", "w+") as log:
                start = time.perf_counter()
                proc = subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
                _, status, usage = os.wait4(proc.pid, 0)
                proc.returncode = os.waitstatus_to_exitcode(status)
                elapsed = time.perf_counter() - start
                log.seek(0)
                text = log.read().strip()
            if proc.returncode == 3:
                raise Unavailable(text.splitlines()[-1] if text else "unavailable")
            if proc.returncode != 0 or not result.is_file():
                tail = "\n".join(text.splitlines()[-15:])
                raise RuntimeError(f"{runner} exited {proc.returncode}:\n{tail}")
            data: dict[str, Any] = json.loads(result.read_text())
        data["peak_rss_mb"] = usage.ru_maxrss / 1024.0  # Linux: KiB
        data["cpu_s"] = usage.ru_utime + usage.ru_stime
        data["process_s"] = elapsed
        return data

    def series(
        self, series: Series, scenario: Path, overrides: list[str], samples: bool = True
    ) -> None:
        """Add one run to ``series``; a failure is recorded, not raised."""
        if series.unavailable or series.failed:
            return
        try:
            run = self.run(series.runner, scenario, overrides, samples)
        except Unavailable as e:
            series.unavailable = str(e)
            self._say(f"  {series.runner}: unavailable ({e})")
            return
        except RuntimeError as e:
            series.failed = str(e)
            self._say(f"  {series.runner}: FAILED\n{e}")
            return
        series.runs.append(run)
        us = run["loop_s"] / run["steps"] * 1e6
        self._say(
            f"  {series.runner}: {us:8.2f} us/step, {run['loop_s']:7.2f} s, "
            f"peak {run['peak_rss_mb']:.0f} MB"
        )

    def _say(self, text: str) -> None:
        if self.verbose:
            print(text, file=sys.stderr, flush=True)


class Unavailable(Exception):
    """The runner cannot run on this machine (a peer master or a library is missing)."""


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on, including the load, which they depend on."""
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    return {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        "host": platform.node(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "loadavg": [round(x, 2) for x in os.getloadavg()],
        "uptime": uptime,
        "niceness": os.nice(0),
    }
