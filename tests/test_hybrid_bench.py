"""The hybrid bench through the orchestrator: Fig. 20's engine start/stop, the bus cycle, the
contract and its documentation."""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.scenario.contract import contract_markdown, contract_names, load_contract

from .conftest import ROOT, scenario_copy
from .test_integration import run


def test_engine_start_idle_stop_meets_fig_20(tmp_path: Path, fmu_dir: Path) -> None:
    s = run(scenario_copy(tmp_path, fmu_dir, "engine_start_stop.yaml"), tmp_path / "out")
    assert s["exit_code"] == 0 and s["status"] == "ok"
    m = s["metrics"]
    assert m["engine_start_time_s"] <= 1.5  # idle within 10 r/min, 1.5 s after the command
    assert m["engine_idle_band_rpm"] <= 10.0  # 12..23 s within +-10 r/min of 645
    assert 2.0 <= m["engine_stop_time_s"] <= 3.0  # 2.5 s +- 0.5 s, friction alone


def test_bus_city_first_segment(tmp_path: Path, fmu_dir: Path) -> None:
    # The first CBD segment (40 s): launch on the motor, engine start, clutch, 2-3-4, braking.
    s = run(
        scenario_copy(tmp_path, fmu_dir, "bus_city.yaml"), tmp_path / "out", "--set", "stop_time=42"
    )
    assert s["status"] == "ok"
    m = s["metrics"]
    assert m["velocity_error_max_part_load_kmh"] <= 2.0
    assert m["regen_energy_kWh"] > 0.0
    # The trace's first segment: 7 s idle, 10 s to 32.19 km/h along V(1-(1-t/10)^2), 15 s
    # cruise, 8 s down to 0: (10 * 2/3 + 15 + 4) * 8.941 m/s = 229.5 m.
    assert m["distance_km"] == pytest.approx(0.2295, rel=0.02)
    gears = [e["to"] for e in s["events"] if e["signal"] == "powertrain.gear"]
    # The first event is the first step's 2nd gear (outputs read 0 before any step).
    assert gears[:3] == [2, 3, 4] and gears[-1] == 2  # 2nd at the start and at the stop
    clutch = [e["to"] for e in s["events"] if e["signal"] == "powertrain.clutch_state"]
    assert 2 in clutch and clutch[-1] == 0  # locked while driving, open at the stop
    engine = [e for e in s["events"] if e["signal"] == "hcu.engine_on"]
    assert len(engine) == 1 and 7.0 < engine[0]["time_s"] < 9.0  # started during the launch


@pytest.mark.parametrize("name", contract_names())
def test_docs_publish_the_contract_data(name: str) -> None:
    doc = (ROOT / "docs" / "contract.md").read_text()
    assert contract_markdown(load_contract(name)) in doc


def test_ev_powertrain_honours_the_contract(nedc_scenario: Path, capsys) -> None:
    from orchestrator.cli import main

    assert main(["check", str(nedc_scenario)]) == 0
    assert "ok" in capsys.readouterr().out
