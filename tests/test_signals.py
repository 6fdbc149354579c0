"""Nothing lost: a run killed, interrupted or terminated keeps every block it wrote.

Each test starts ``orchestrate`` in its own process on the NEDC scenario, waits until a few
blocks (1000 steps, 100 rows each) are on disk, signals it, and reads back what it left. The
rows must be exactly those a complete run writes for the same simulated time.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.cli import main

ROWS_PER_BLOCK = 100  # record.block_steps 1000 / (record.interval 0.01 s / step 0.001 s)
STOP = 60  # s simulated: long enough to signal mid-run on a fast machine too


def start(scenario: Path, out: Path, stop_time: float) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "orchestrator", str(scenario), "--out", str(out), "--quiet"]
    cmd += ["--set", f"stop_time={stop_time}", "--set", "record.format=csv"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_rows(proc: subprocess.Popen[str], csv: Path, rows: int) -> None:
    """Poll until ``csv`` has ``rows`` lines of data (or fail if the run ends first)."""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if csv.is_file() and csv.read_bytes().count(b"\n") - 1 >= rows:
            return
        if proc.poll() is not None:
            err = proc.stderr.read() if proc.stderr else ""
            pytest.fail(f"the run ended before {rows} rows: {err}")
        time.sleep(0.02)
    pytest.fail("no rows appeared")


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> list[str]:
    """results.csv lines of a complete 20 s run, to compare what interrupted runs left."""
    root = tmp_path_factory.mktemp("reference")
    (root / "fmus").symlink_to(fmu_dir)
    (root / "scenarios").mkdir()
    scenario = root / "scenarios" / "nedc.yaml"
    scenario.write_text((Path(__file__).parents[1] / "scenarios" / "nedc.yaml").read_text())
    out = root / "out"
    args = ["--set", "stop_time=20", "--set", "record.format=csv"]
    assert main([str(scenario), "--out", str(out), "--quiet", *args]) == 0
    return (out / "results.csv").read_text().splitlines()


def rows_on_disk(out: Path, reference: list[str]) -> int:
    """Rows after t = 0 in out/results.csv, each identical to the complete run's; their count."""
    text = (out / "results.csv").read_text()
    assert text.endswith("\n"), "a partial row at the end"
    lines = text.splitlines()
    n = min(len(lines), len(reference))  # the reference covers the first 20 s
    assert lines[:n] == reference[:n]
    return len(lines) - 2  # header and the initial row at t = 0


def blocks_on_disk(out: Path, reference: list[str]) -> int:
    """Whole blocks in out/results.csv, each row identical to the complete run's; their count."""
    data = rows_on_disk(out, reference)
    assert data % ROWS_PER_BLOCK == 0, f"{data} rows is not a whole number of blocks"
    return data // ROWS_PER_BLOCK


def test_sigkill_halfway_leaves_every_block_written(
    nedc_scenario: Path, tmp_path: Path, reference: list[str]
) -> None:
    out = tmp_path / "out"
    proc = start(nedc_scenario, out, STOP)
    wait_for_rows(proc, out / "results.csv", 8 * ROWS_PER_BLOCK)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=60) == -signal.SIGKILL
    blocks = blocks_on_disk(out, reference)
    assert 8 <= blocks < STOP
    # summary.json is the one written at the start: the run never finished.
    assert json.loads((out / "summary.json").read_text())["status"] == "running"


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_sigint_and_sigterm_flush_everything_and_say_interrupted(
    nedc_scenario: Path, tmp_path: Path, reference: list[str], sig: signal.Signals, code: int
) -> None:
    out = tmp_path / "out"
    proc = start(nedc_scenario, out, STOP)
    wait_for_rows(proc, out / "results.csv", 3 * ROWS_PER_BLOCK)
    proc.send_signal(sig)
    assert proc.wait(timeout=60) == code
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["interrupted_by"] == sig.name
    # It stopped after the step the signal came in (the stepper reads the stop flag after every
    # step, in C too), and every sample of every step it took is on disk.
    assert 3000 <= s["steps"] < STOP * 1000
    assert s["results"]["rows"] == s["steps"] // 10 + 1
    assert rows_on_disk(out, reference) == s["steps"] // 10
    assert "velocity_error_max_kmh" in s["metrics"]  # metrics over the steps taken
