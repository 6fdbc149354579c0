"""summary.json's keys and their order, from real runs, against the list docs/results.md gives.

The lists below are written by hand from the docs (not from the code that writes the file):
users' scripts read these keys, so a change here is a change of the file format.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.errors import RunStatus
from orchestrator.run.runner import prepare, run_scenario

from .conftest import ROOT, scenario_copy

AT_START = ["scenario", "status", "steps", "results"]
AT_END = [
    "scenario",
    "status",
    "steps",
    "results",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "setup_time_s",
    "kernel",
    "metrics",
    "metric_times_s",
    "trace_check",
    "fault",
    "realtime",
    "limits",
    "interrupted_by",
    "terminated_by",
    "cycle",
    "order",
    "delayed_connections",
]
METRIC_EXTRAS = ["full_load_intervals", "events", "event_counts"]  # after metric_times_s
RESULTS = ["mf4", "rows", "record_interval_s", "block_steps", "not_recorded"]
CYCLE = ["name", "duration_s", "distance_km", "max_speed_kmh"]
TIMING = ["fmu_calls_s", "master_s"]


def _summary(out: Path) -> dict[str, Any]:
    return json.loads((out / "summary.json").read_text())


def test_the_run_status_is_a_string() -> None:
    assert [s.value for s in RunStatus] == [
        "running", "ok", "fault", "interrupted", "terminated", "error"
    ]  # fmt: skip
    assert RunStatus.OK == "ok" and json.dumps(RunStatus.FAULT) == '"fault"'


def test_the_docs_list_the_keys_in_this_order() -> None:
    text = (ROOT / "docs" / "results.md").read_text()
    section = text.split("## summary.json", 1)[1].split("\n## ", 1)[0]
    listed = re.findall(r"^\| `([a-z_]+)` \|", section, flags=re.M)
    assert listed == AT_END[:11] + METRIC_EXTRAS + AT_END[11:] + ["timing", "error"]


def test_a_finished_run_writes_the_documented_keys_in_order(
    nedc_scenario: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main([str(nedc_scenario), "--out", str(out), "--quiet", "--no-plots", "--json",
                 "--set", "stop_time=2"])  # fmt: skip
    s = _summary(out)
    assert code == 0 and s["status"] == "ok" and s["steps"] == 2000
    assert list(s) == AT_END
    assert list(s["results"]) == RESULTS and s["results"]["rows"] == 201
    assert list(s["cycle"]) == CYCLE
    assert json.loads(capsys.readouterr().out) == s  # --json prints the same


def test_profile_adds_timing_last(nedc_scenario: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    code = main([str(nedc_scenario), "--out", str(out), "--quiet", "--no-plots", "--profile",
                 "--set", "stop_time=1", "--set", "record.format=[mf4, csv]"])  # fmt: skip
    s = _summary(out)
    assert code == 0
    assert list(s) == AT_END + ["timing"]
    assert list(s["timing"]) == TIMING
    assert list(s["results"]) == ["mf4", "csv", *RESULTS[1:]]


def test_the_hybrid_metrics_add_their_keys_after_the_metric_times(
    tmp_path: Path, fmu_dir: Path
) -> None:
    out = tmp_path / "out"
    scenario = scenario_copy(tmp_path, fmu_dir, "bus_city.yaml")
    code = main([str(scenario), "--out", str(out), "--quiet", "--no-plots",
                 "--set", "stop_time=3"])  # fmt: skip
    s = _summary(out)
    assert code == 0
    assert list(s) == AT_END[:11] + METRIC_EXTRAS + AT_END[11:]
    assert "regen_energy_kWh" in s["metrics"] and "full_load_share_pct" in s["metrics"]


class _Peek:
    """Reads summary.json while the run is stepping; raises at a block, if told to."""

    def __init__(self, out: Path, fail: bool = False) -> None:
        self.out, self.fail = out, fail
        self.seen: dict[str, Any] | None = None

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        if self.seen is None:
            self.seen = _summary(self.out)
        if self.fail:
            raise ZeroDivisionError("a bug in an observer")


def test_while_running_and_on_an_error_the_start_keys(nedc_scenario: Path, tmp_path: Path) -> None:
    prep = prepare(nedc_scenario, ["stop_time=2"])
    out = tmp_path / "running"
    peek = _Peek(out)
    run_scenario(prep, out, quiet=True, observers=[peek])
    assert peek.seen is not None
    assert list(peek.seen) == AT_START and peek.seen["status"] == "running"
    assert peek.seen["steps"] == 0 and list(peek.seen["results"]) == RESULTS
    assert peek.seen["results"]["rows"] == 0

    out = tmp_path / "error"
    with pytest.raises(ZeroDivisionError):
        run_scenario(prepare(nedc_scenario, ["stop_time=2"]), out, quiet=True,
                     observers=[_Peek(out, fail=True)])  # fmt: skip
    s = _summary(out)
    assert list(s) == AT_START + ["error"]
    assert s["status"] == "error" and s["error"] == "ZeroDivisionError('a bug in an observer')"
