"""Issue 14's swap: an FMI 3.0 powertrain in C whose names and units are a supplier's, not the
contract's (c/ev_powertrain3: throttle and brake in %, engine_speed in rpm, output_torque in
kN.m), stands in scenarios/nedc.yaml's powertrain slot by its ``fmu:`` line and a ``map:``.
The whole NEDC gives EvPowertrain's metrics within 1e-9 relative: the same equations, each
value converted on its way in and out (one rounding each)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orchestrator.cli import main

from .conftest import c_fmu

MAP = (
    "    contract:\n"
    "      name: powertrain\n"
    "      map: {accel_pedal: throttle, brake_pedal: brake, shaft_speed: engine_speed,\n"
    "            shaft_torque: output_torque}\n"
)


def run(path: Path, out: Path) -> dict:
    assert main([str(path), "--out", str(out), "--quiet", "--no-plots"]) == 0
    return json.loads((out / "summary.json").read_text())


@pytest.mark.slow
def test_the_fmi3_supplier_powertrain_drives_the_nedc_as_evpowertrain_does(
    nedc_scenario: Path, tmp_path: Path
) -> None:
    fmu = c_fmu("CEvPowertrain3", tmp_path)
    text = nedc_scenario.read_text()
    assert "fmu: ../fmus/EvPowertrain.fmu\n    contract: powertrain\n" in text
    swapped = text.replace(
        "fmu: ../fmus/EvPowertrain.fmu\n    contract: powertrain\n", f"fmu: {fmu}\n{MAP}"
    )
    path = nedc_scenario.with_name("nedc_fmi3.yaml")
    path.write_text(swapped)
    ev = run(nedc_scenario, tmp_path / "ev")
    fmi3 = run(path, tmp_path / "fmi3")
    assert ev["status"] == fmi3["status"] == "ok"
    assert ev["steps"] == fmi3["steps"] == 1_180_000
    assert set(ev["metrics"]) == set(fmi3["metrics"])
    for name, value in ev["metrics"].items():
        assert fmi3["metrics"][name] == pytest.approx(value, rel=1e-9, abs=1e-12), name
    # The contract's names and units in the results, whatever the FMU calls them.
    assert fmi3["metrics"]["torque_error_max_Nm"] == pytest.approx(4.5, rel=1e-3)
