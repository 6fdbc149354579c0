"""results.mf4 through asammdf: units, header, exact time base, metrics read back, SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from asammdf import MDF
from fmpy import read_model_description

from orchestrator.results.mdf import read_group, read_header
from orchestrator.results.recorders import metrics_from_mdf
from orchestrator.scenario.model import MetricsSpec

from .conftest import copy_nedc_scenario
from .test_integration import read_csv, run


@pytest.fixture(scope="module")
def nedc_30s(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> Path:
    """30 s of the NEDC, recorded as MDF and CSV (one run shared by the tests below)."""
    scenario = copy_nedc_scenario(tmp_path_factory.mktemp("mdf"), fmu_dir)
    out = scenario.parents[1] / "out"
    s = run(
        scenario,
        out,
        "--set",
        "stop_time=30",
        "--set",
        "record.format=[mf4, csv]",
    )
    assert s["status"] == "ok"
    return out


def test_units_and_descriptions_come_from_the_model_descriptions(nedc_30s: Path, fmu_dir: Path):
    md = {v.name: v for v in read_model_description(str(fmu_dir / "RoadLoad.fmu")).modelVariables}
    with MDF(str(nedc_30s / "results.mf4")) as mdf:
        sig = mdf.get("roadload.v_vehicle", group=0)
        assert sig.unit == "m/s" == md["v_vehicle"].unit
        assert sig.comment == md["v_vehicle"].description and sig.comment
        assert mdf.get("powertrain.shaft_torque", group=0).unit == "N.m"
        assert mdf.get("testbed.dyno_speed", group=0).unit == "rad/s"


def test_time_base_is_exact(nedc_30s: Path):
    times, _samples, _units = read_group(nedc_30s / "results.mf4", "recorded")
    # Rows every 10 steps of 1 ms, computed as t0 + n*h from the step count: bit for bit.
    np.testing.assert_array_equal(times, np.arange(3001) * 10 * 0.001)
    full, _s, _u = read_group(nedc_30s / "results.mf4", "metrics")
    np.testing.assert_array_equal(full, np.arange(30001) * 0.001)


def test_metrics_read_back_equal_summary(nedc_30s: Path):
    summary = json.loads((nedc_30s / "summary.json").read_text())
    scenario = json.loads((nedc_30s / "scenario.json").read_text())
    spec = MetricsSpec.model_validate(scenario["metrics"])
    back = metrics_from_mdf(nedc_30s / "results.mf4", spec)
    assert back == summary["metrics"]  # exactly: the same samples, the same definitions


def test_header_holds_scenario_and_every_parameter(nedc_30s: Path, fmu_dir: Path):
    text, props = read_header(nedc_30s / "results.mf4")
    assert text.startswith("NEDC, EV SUV")
    assert props["run"]["scenario"] == "nedc" and float(props["run"]["step_s"]) == 0.001
    road = props["parameters.roadload"]
    assert float(road["mass"]) == 1745.0 and road["penalty"] == "true"  # set by the scenario
    md = read_model_description(str(fmu_dir / "RoadLoad.fmu"))
    defaults = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    assert set(road) == set(defaults)  # every parameter, not just the ones the scenario sets
    assert float(road["air_density"]) == float(defaults["air_density"])
    with MDF(str(nedc_30s / "results.mf4")) as mdf:
        data, name = mdf.extract_attachment(0)[:2]
    assert str(name) == "scenario.json" and json.loads(bytes(data))["name"] == "nedc"


def test_csv_and_mdf_hold_the_same_samples_bit_for_bit(nedc_30s: Path):
    csv = read_csv(nedc_30s / "results.csv")
    times, samples, _u = read_group(nedc_30s / "results.mf4", "recorded")
    assert set(csv) == {"time", *samples} and len(samples) > 10
    # The bit patterns: equal only when every double is the same one (-0.0 is not 0.0).
    np.testing.assert_array_equal(csv["time"].view(np.uint64), times.view(np.uint64))
    for name, values in samples.items():
        if values.dtype == np.float64:
            np.testing.assert_array_equal(
                csv[name].view(np.uint64), values.view(np.uint64), err_msg=name
            )
        else:  # an Integer or Boolean channel: the CSV's integer text, parsed as a double
            np.testing.assert_array_equal(csv[name], values, err_msg=name)


def test_unknown_format_is_a_located_error(nedc_scenario: Path, capsys):
    from orchestrator.cli import main

    code = main([str(nedc_scenario), "--set", "record.format=hdf5"])
    assert code == 2
    assert "record.format" in capsys.readouterr().err


def test_sigkill_leaves_a_readable_checkpoint(nedc_scenario: Path, tmp_path: Path):
    """Kill -9 mid-run: results.mf4 is the last checkpoint, a valid file of whole blocks."""
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "orchestrator",
            str(nedc_scenario),
            "--out",
            str(out),
            "--quiet",
            "--set",
            "record.checkpoint=0.2",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "results.mf4").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # let it get past a second checkpoint
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    times, samples, units = read_group(out / "results.mf4", "recorded")
    assert len(times) > 100 and units["roadload.v_vehicle"] == "m/s"
    np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-9)
    assert round(times[-1] * 1000) % 1000 == 0  # ends on a whole block of 1000 steps
    # A killed run leaves the summary it wrote at the start: status "running".
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
