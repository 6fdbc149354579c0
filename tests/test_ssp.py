"""SSP export: fmpy's SSP master runs the archive; the orchestrator runs it too, as input."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from benchphysics.units import RPM_PER_RAD_S
from orchestrator.cli import main
from orchestrator.results.mdf import read_group

from .conftest import copy_nedc_scenario
from .test_integration import run

STOP = 15.0  # covers the NEDC's first launch (11-15 s) and its 1.04 m/s2 ramp


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> Path:
    yaml = copy_nedc_scenario(tmp_path_factory.mktemp("ssp"), fmu_dir)
    out = yaml.parents[1] / "nedc.ssp"
    assert main(["export-ssp", str(yaml), str(out)]) == 0
    return out


def test_archive_layout_and_parameters(exported: Path):
    from fmpy.ssp.ssd import read_ssd

    with zipfile.ZipFile(exported) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/parameters.ssv"} <= names
    assert {
        f"resources/{n}.fmu" for n in ("Driver", "EvPowertrain", "RoadLoad", "TestBed")
    } <= names
    ssd = read_ssd(str(exported), validate=True)  # against the SSP 1.0 schemas shipped by fmpy
    assert [c.name for c in ssd.system.elements] == ["driver", "powertrain", "roadload", "testbed"]
    assert len(ssd.system.connections) == 9
    params = {p.name: p for p in ssd.system.parameterBindings[0].parameterValues[0].parameters}
    assert params["roadload.mass"].type == "Real" and float(params["roadload.mass"].value) == 1745
    assert params["roadload.penalty"].value == "true"
    assert params["driver.cycle_file"].value == "nedc"  # a built-in name: portable


def _fmpy_run(exported: Path, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    """fmpy.ssp.simulation.simulate_ssp with the archive's parameter set.

    fmpy 0.3.32's SSP master passes SSV values on as strings and sets no String variables;
    ``false`` would become True. Its ``set_value`` is wrapped for those two types only.
    """
    import fmpy.ssp.simulation as sim
    from fmpy.ssp.ssd import read_ssd

    original = sim.set_value

    def set_value(component, name, value):
        var = component.variables[name]
        if var.type == "String":
            component.fmu.setString([var.valueReference], [str(value)])
        elif var.type == "Boolean" and isinstance(value, str):
            original(component, name, 1.0 if value in ("true", "1") else 0.0)
        else:
            original(component, name, value)

    monkeypatch.setattr(sim, "set_value", set_value)
    pset = read_ssd(str(exported)).system.parameterBindings[0].parameterValues[0]
    # It advances time by adding the step, so 15 s is reached after 14.999999... s: half a step
    # less as the stop time gives exactly STOP / h steps.
    stop = STOP - 0.0005
    return sim.simulate_ssp(str(exported), stop_time=stop, step_size=0.001, parameter_set=pset)


def test_fmpy_ssp_runs_it_and_agrees_within_jacobi_delays(
    exported: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    theirs = _fmpy_run(exported, monkeypatch)
    s = run(exported, tmp_path / "ours", "--set", f"stop_time={STOP}",
            "--set", "record.interval=0.001")  # fmt: skip
    assert s["status"] == "ok"
    times, ours, _units = read_group(tmp_path / "ours" / "results.mf4", "recorded")
    n = len(theirs)
    assert n == round(STOP / 0.001)
    # fmpy's row k holds the outputs after its step k, at t = (k + 1) h: our row k + 1.
    ours = {k: v[1 : n + 1] for k, v in ours.items()}
    np.testing.assert_allclose(times[1 : n + 1], (np.arange(n) + 1) * 0.001, rtol=0, atol=1e-12)
    # Jacobi stepping delays every connection by one step, where Gauss-Seidel passes the pedals,
    # the shaft torque and the dyno command on within the step. The pedal reaches the motor 1 ms
    # later: the torque differs by at most the pedal rate limit times full torque times 1 ms,
    # 1.5/s * 300 N*m * 1 ms = 0.45 N*m. The shaft then lags by up to 2 ms (pedal, then torque):
    # speeds differ by at most 2 ms of the largest acceleration, 3225 N / 1745 kg = 1.85 m/s2,
    # i.e. 0.013 km/h at the wheel and 1.85 * 4.35 / 0.4046 * 0.002 rad/s = 0.38 r/min at the dyno.
    dv = np.abs(theirs["roadload.v_vehicle"] - ours["roadload.v_vehicle"]).max() * 3.6
    dw = np.abs(theirs["testbed.dyno_speed"] - ours["testbed.dyno_speed"]).max() * RPM_PER_RAD_S
    dt = np.abs(theirs["powertrain.shaft_torque"] - ours["powertrain.shaft_torque"]).max()
    assert dt <= 1.5 * 300.0 * 0.001 + 1e-9
    assert dv <= 0.013
    assert dw <= 0.4
    # Both followed the same trace: the distance after 15 s (8.5 m of the first launch).
    d_ours, d_theirs = ours["roadload.distance"][-1], theirs["roadload.distance"][-1]
    assert d_theirs == pytest.approx(d_ours, abs=0.002)


def test_orchestrating_the_ssp_equals_the_yaml_run(exported: Path, tmp_path: Path):
    yaml = exported.parent / "scenarios" / "nedc.yaml"
    a = run(yaml, tmp_path / "yaml", "--set", "stop_time=5")
    b = run(exported, tmp_path / "ssp", "--set", "stop_time=5")
    assert b["status"] == "ok" and b["metrics"] == a["metrics"]  # the same system, bit for bit
    scenario = json.loads((tmp_path / "ssp" / "scenario.json").read_text())
    assert (
        scenario["cycle"] == "nedc" and scenario["fmus"]["roadload"]["parameters"]["mass"] == 1745
    )


def test_a_broken_archive_is_a_clear_error(tmp_path: Path, capsys):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    assert main([str(bad)]) == 2
    assert "bad.ssp" in capsys.readouterr().err
