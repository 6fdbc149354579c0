"""Library code logs (loggers under "orchestrator") and prints nothing; the CLI shows the records.

``orchestrate`` puts the records on stderr as they were printed before (``limit: ...``,
``fault: ...``); run_scenario or run_sweep called from Python print nothing, and the records
reach whatever handler the caller configures (here pytest's caplog).
"""

from __future__ import annotations

import io
import logging
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from orchestrator.cli import main
from orchestrator.logs import to_stderr
from orchestrator.run.runner import prepare, run_scenario
from orchestrator.sweep.runner import SweepOptions, run_sweep

from .test_faults import with_fixture
from .test_limits import LIMITS, with_limits

CLAMPED = ["start_time=10", "stop_time=11.5"]  # the launch at 11 s asks for more than 20 N*m


def test_the_cli_handler_is_added_once_writes_to_the_stderr_of_the_moment_and_goes(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    log = logging.getLogger("orchestrator.cosim.limits")
    for _ in range(2):  # main() runs many times in one process (the tests)
        with to_stderr(), to_stderr():
            log.warning("limit: %s", "x")
            log.info("a note")
        assert capsys.readouterr().err == "limit: x\na note\n"
    with to_stderr(logging.WARNING):  # --quiet: warnings and errors only
        log.info("a note")
        log.error("fault: y")
    assert capsys.readouterr().err == "fault: y\n"
    with to_stderr():
        swapped = io.StringIO()  # as capsys does between tests
        monkeypatch.setattr(sys, "stderr", swapped)
        log.warning("limit: z")
    assert swapped.getvalue() == "limit: z\n"
    monkeypatch.undo()
    log.warning("limit: after")  # library use again: no handler left behind
    assert capsys.readouterr().err == ""
    assert logging.getLogger("orchestrator").level == logging.NOTSET


def test_a_clamp_in_library_use_is_a_warning_record_and_no_print(
    nedc_scenario: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str], caplog: Any
) -> None:
    assert main(["cycles", "--json"]) == 0  # a CLI call first: its handler must not stay
    capfd.readouterr()
    path = with_limits(nedc_scenario, LIMITS)
    with caplog.at_level(logging.WARNING, logger="orchestrator"):
        s = run_scenario(prepare(path, CLAMPED), tmp_path / "out")
    assert s["status"] == "ok" and s["limits"]["testbed.dyno_torque_cmd"]["clamped_steps"] > 0
    assert capfd.readouterr() == ("", "")
    clamps = [r for r in caplog.records if r.name == "orchestrator.cosim.limits"]
    assert clamps and {r.levelno for r in clamps} == {logging.WARNING}
    first = clamps[0].getMessage()
    assert first.startswith("limit: roadload.dyno_torque_cmd -> testbed.dyno_torque_cmd = ")
    assert " clamped to 20 (dyno_torque limit 20) at t = " in first


def test_a_python_program_running_a_clamped_scenario_prints_nothing(
    nedc_scenario: Path, tmp_path: Path
) -> None:
    """Outside pytest (which handles every record): no lastResort output, thanks to the
    package's NullHandler."""
    path = with_limits(nedc_scenario, LIMITS)
    program = (
        "import sys\n"
        "from pathlib import Path\n"
        "from orchestrator.run.runner import prepare, run_scenario\n"
        f"s = run_scenario(prepare(sys.argv[1], {CLAMPED!r}), Path(sys.argv[2]))\n"
        "assert s['limits']['testbed.dyno_torque_cmd']['clamped_steps'] > 0, s\n"
    )
    cmd = [sys.executable, "-c", program, str(path), str(tmp_path / "out")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (done.stdout, done.stderr) == ("", "")


def test_a_fault_in_library_use_is_one_error_record_and_no_print(
    nedc_scenario: Path,
    fixture_fmus: dict[str, Path],
    tmp_path: Path,
    capfd: pytest.CaptureFixture[str],
    caplog: Any,
) -> None:
    scenario = with_fixture(
        nedc_scenario,
        fixture_fmus["FaultFixture"],
        1.0,
        ("faulty", "raise", 0.5),
        feeds=("driver.accel_pedal -> faulty.u",),
    )
    capfd.readouterr()
    with caplog.at_level(logging.WARNING, logger="orchestrator"):
        s = run_scenario(prepare(scenario), tmp_path / "out", quiet=True)
    assert s["status"] == "fault"
    assert capfd.readouterr() == ("", "")
    (record,) = [r for r in caplog.records if r.name.startswith("orchestrator")]
    assert (record.name, record.levelno) == ("orchestrator.run.runner", logging.ERROR)
    text = record.getMessage()
    assert text.startswith("fault: faulty: fmi2DoStep failed at t = 0.500 s: fmi2Discard\n")
    assert "\n  faulty: [" in text  # the unit's log lines under it, as the CLI showed them
    assert "RuntimeError: FaultFixture: raised at t = 0.500 s" in text


SWEEP = """
sweep:
  variants:
    - name: clamped
      set: {}
    - name: speedfault
      set: {limits.shaft_speed.max: 10.0}
"""


def test_sweep_workers_run_quietly_print_nothing(
    nedc_scenario: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """Both variants clamp and one faults: the workers (spawned, their stderr is ours) say
    nothing; the fault is in sweep.json."""
    path = with_limits(
        nedc_scenario, LIMITS + "  shaft_speed: {signals: testbed.dyno_speed, max: 1.0e6}\n"
    )
    path.write_text(path.read_text() + SWEEP)
    capfd.readouterr()
    opts = SweepOptions(out=tmp_path / "sweep", workers=2, plots=False, quiet=True)
    sweep = run_sweep(path, CLAMPED, opts)
    assert capfd.readouterr() == ("", "")
    rows = {r["name"]: r for r in sweep["variants"]}
    assert rows["clamped"]["status"] == "ok"
    assert rows["speedfault"]["status"] == "fault"
    assert "shaft_speed limit 10" in rows["speedfault"]["error"]
