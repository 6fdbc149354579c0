"""The real FMUs, built by pythonfmu, run by the orchestrator on fmpy."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from orchestrator.cli import main

from .conftest import FMU_NAMES


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmpy_validate_passes(fmu_dir: Path, name: str) -> None:
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


def test_model_identifiers_and_modules_are_unique(fmu_dir: Path) -> None:
    import zipfile

    modules = set()
    for name in FMU_NAMES:
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            modules.add(z.read("resources/slavemodule.txt").decode().strip())
            assert f"binaries/linux64/{name}.so" in z.namelist()
    assert len(modules) == len(FMU_NAMES)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def run(scenario: Path, out: Path, *extra: str) -> dict:
    code = main([str(scenario), "--out", str(out), "--quiet", *extra])
    summary = json.loads((out / "summary.json").read_text())
    summary["exit_code"] = code
    return summary


def test_first_minute_of_nedc_closed_loop(nedc_scenario: Path, tmp_path: Path) -> None:
    s = run(nedc_scenario, tmp_path / "out", "--set", "stop_time=60", "--set", "record.format=csv")
    assert s["exit_code"] == 0 and s["status"] == "ok"
    assert s["steps"] == 60_000
    m = s["metrics"]
    # The paper's Figs. 9-11 bounds, which the full cycle must meet as well.
    assert m["velocity_error_max_kmh"] <= 2.0
    assert m["dyno_speed_error_max_rpm"] <= 4.0
    assert m["torque_error_max_Nm"] <= 10.0
    # The trace covers 95.7 m in its first 60 s (summed segment by segment from R83).
    data = read_csv(tmp_path / "out" / "results.csv")
    assert len(data["time"]) == 6001
    np.testing.assert_allclose(data["time"][1:] - data["time"][:-1], 0.01, atol=1e-9)
    assert m["distance_km"] == pytest.approx(0.0957, rel=0.02)
    # Pedals recorded at 100 Hz are never both pressed.
    assert not np.any((data["driver.accel_pedal"] > 0) & (data["driver.brake_pedal"] > 0))


def test_penalty_off_gives_a_larger_dyno_speed_error(nedc_scenario: Path, tmp_path: Path) -> None:
    on = run(nedc_scenario, tmp_path / "on", "--set", "stop_time=60")
    off = run(
        nedc_scenario, tmp_path / "off", "--set", "stop_time=60", "--set", "roadload.penalty=false"
    )
    assert off["status"] == "ok"
    assert off["metrics"]["dyno_speed_error_max_rpm"] > on["metrics"]["dyno_speed_error_max_rpm"]


def test_existing_results_are_not_overwritten(nedc_scenario: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("an earlier run")
    code = main([str(nedc_scenario), "--out", str(out), "--set", "stop_time=1"])
    assert code == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "an earlier run"


def test_json_output_is_the_summary(nedc_scenario: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "j"
    code = main([str(nedc_scenario), "--out", str(out), "--json", "--set", "stop_time=2"])
    printed = json.loads(capsys.readouterr().out)  # stdout holds the JSON and nothing else
    assert code == 0 and printed == json.loads((out / "summary.json").read_text())
    assert printed["results"]["mf4"] == "results.mf4" and printed["trace_check"]["violations"] == 0


def test_cycles_command_lists_the_library(capsys) -> None:
    assert main(["cycles", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(rows) >= {"nedc", "wltc3b", "ftp75", "udds", "hwfet", "us06"}
    assert rows["ftp75"]["duration_s"] == 1874.0


SHIPPED = sorted(p.name for p in (Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml"))


# Scenarios that replay a recording (inputs:) need the run that records it, here a short one.
RECORDED_FIRST = {
    "nedc_replay.yaml": ("nedc.yaml", "results/nedc_every_step", "record.interval=0.001"),
}


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_passes_check(tmp_path: Path, fmu_dir: Path, name: str) -> None:
    from .conftest import scenario_copy

    if name in RECORDED_FIRST:
        first, out, setting = RECORDED_FIRST[name]
        path = str(scenario_copy(tmp_path, fmu_dir, first))
        args = ["--out", str(tmp_path / out), "--set", setting, "--set", "stop_time=0.01"]
        assert main([path, "--quiet", "--no-plots", *args]) == 0
    assert main(["check", str(scenario_copy(tmp_path, fmu_dir, name))]) == 0
