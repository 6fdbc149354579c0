"""The master's steppers against an independent loop written with fmpy's own FMU2Slave API."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestrator.cli import main
from orchestrator.cosim.stepper import kernel_available
from orchestrator.cosim.system import stepping
from orchestrator.scenario.model import load_scenario

STOP = 2.0  # s: the launch of the NEDC's first ECE-15 is inside the first 12 s; start at 10 s
START_AT = 10.0


def results(out: Path) -> dict[str, np.ndarray]:
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def naive_run(scenario_path: Path, cycle_csv: Path, stop: float, multiples: dict[str, int]):
    """Gauss-Seidel in the orchestrator's order with fmpy's getReal/setReal, step by step."""
    sc = load_scenario(scenario_path)
    order, _ = stepping(sc)
    fmus, mds, dirs = {}, {}, []
    for name in order:
        path = sc.fmu_path(name)
        md = read_model_description(str(path))
        d = extract(str(path))
        dirs.append(d)
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=d,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        fmu.instantiate()
        vars_ = {v.name: v for v in md.modelVariables}
        params = dict(sc.fmus[name].parameters)
        if name == sc.cycle_parameter.unit:
            params[sc.cycle_parameter.var] = str(cycle_csv)
        for k, v in params.items():
            var = vars_[k]
            if var.type == "Real":
                fmu.setReal([var.valueReference], [float(v)])
            elif var.type == "Boolean":
                fmu.setBoolean([var.valueReference], [bool(v)])
            elif var.type == "String":
                fmu.setString([var.valueReference], [v])
        fmu.setupExperiment(startTime=0.0, stopTime=stop)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmus[name], mds[name] = fmu, vars_
    outputs = {
        f"{n}.{v.name}": 0.0
        for n in order
        for v in mds[n].values()
        if v.causality == "output" and v.type == "Real"
    }
    for n in order:
        reals = [v for v in mds[n].values() if v.causality == "output" and v.type == "Real"]
        for v, x in zip(reals, fmus[n].getReal([v.valueReference for v in reals])):
            outputs[f"{n}.{v.name}"] = x
    h = sc.step
    trace = []
    for step in range(int(round(stop / h))):
        t = step * h
        for n in order:
            k = multiples.get(n, 1)
            if step % k:
                continue
            for c in sc.connections:
                if c.dst.unit == n:
                    vr = mds[n][c.dst.var].valueReference
                    fmus[n].setReal([vr], [outputs[str(c.src)]])
            fmus[n].doStep(currentCommunicationPoint=t, communicationStepSize=h * k)
            reals = [v for v in mds[n].values() if v.causality == "output" and v.type == "Real"]
            for v, x in zip(reals, fmus[n].getReal([v.valueReference for v in reals])):
                outputs[f"{n}.{v.name}"] = x
        trace.append(dict(outputs))
    for f in fmus.values():
        f.terminate()
        f.freeInstance()
    for d in dirs:
        shutil.rmtree(d, ignore_errors=True)
    return trace


@pytest.fixture()
def launch_scenario(nedc_scenario: Path) -> tuple[Path, Path]:
    """The NEDC from 10 s before the launch, recorded at every step."""
    from benchphysics.cycles import DriveCycle, nedc

    full = nedc()
    times = [t - START_AT for t in full.times if t >= START_AT]
    speeds = [v * 3.6 for t, v in zip(full.times, full.speeds) if t >= START_AT]
    cycle = nedc_scenario.parent / "launch.csv"
    DriveCycle("launch", [0.0] + times, [0.0] + speeds).to_csv(cycle)
    return nedc_scenario, cycle


def run_orchestrator(scenario: Path, cycle: Path, out: Path, kernel: str, *extra: str) -> dict:
    code = main(
        [
            str(scenario),
            "--out",
            str(out),
            "--quiet",
            "--kernel",
            kernel,
            "--set",
            f"cycle={cycle}",
            "--set",
            f"stop_time={STOP}",
            "--set",
            "record.interval=0.001",
            "--set",
            "record.format=csv",
            *extra,
        ]
    )
    assert code == 0
    return json.loads((out / "summary.json").read_text())


KERNELS = ["python"] + (["c"] if kernel_available() else [])


@pytest.mark.parametrize("kernel", KERNELS)
def test_steppers_match_a_naive_fmpy_loop(launch_scenario, tmp_path: Path, kernel: str) -> None:
    scenario, cycle = launch_scenario
    s = run_orchestrator(scenario, cycle, tmp_path / kernel, kernel)
    assert s["kernel"] == kernel
    got = results(tmp_path / kernel)
    ref = naive_run(scenario, cycle, STOP, {})
    assert len(got["time"]) == len(ref) + 1
    for name in (
        "driver.accel_pedal",
        "roadload.omega_cm",
        "testbed.dyno_speed",
        "powertrain.shaft_torque",
        "roadload.dyno_torque_cmd",
    ):
        # results.csv reads back the doubles the master held: equal to the last bit
        np.testing.assert_array_equal(got[name][1:], [row[name] for row in ref], err_msg=name)


@pytest.mark.parametrize("kernel", KERNELS)
def test_step_multiple_steps_a_unit_every_kth_step(launch_scenario, tmp_path: Path, kernel) -> None:
    scenario, cycle = launch_scenario
    run_orchestrator(
        scenario, cycle, tmp_path / kernel, kernel, "--set", "fmus.driver.step_multiple=10"
    )
    got = results(tmp_path / kernel)
    ref = naive_run(scenario, cycle, STOP, {"driver": 10})
    np.testing.assert_array_equal(
        got["roadload.omega_cm"][1:], [r["roadload.omega_cm"] for r in ref]
    )
    pedal = got["driver.accel_pedal"]
    changes = np.nonzero(np.diff(pedal))[0] + 1  # rows where the pedal took a new value
    assert len(changes) > 10  # the driver is launching the vehicle
    # A new pedal value appears only at the end of a driver step: rows 1, 11, 21, ...
    assert set((changes - 1) % 10) == {0}


def test_step_multiple_must_divide_the_run(nedc_scenario: Path, capsys) -> None:
    code = main(
        [str(nedc_scenario), "--set", "stop_time=1.005", "--set", "fmus.driver.step_multiple=10"]
    )
    assert code == 2
    assert "step_multiple" in capsys.readouterr().err
