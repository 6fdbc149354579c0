"""Swap-in proof: FMUs exported by other tools run through the orchestrator.

* Modelica Reference FMUs: the orchestrator's results equal a plain fmpy run's, bit for bit.
* OpenModelica's MassSpringSubSystem1 + 2 coupled by the orchestrator against the monolithic
  MassSpringSystem of the same wheel. Coupling the two halves over the interface delays each
  spring force by one step and holds it over the step: a first-order splitting error. A delay h
  in the coupling force k2 x costs about k2 max|v| h per unit mass, which grows at most linearly
  over the run: |e| <= k2 max|v| h T / m = 1e-3 * 10 * max|v| for m = k = 1, h = 1 ms, T = 10 s,
  with max|v| <= sqrt(2 E / m) = sqrt(3) from the energy E = 1/2 + 1/2 + 1/2 at the start
  (v1 = 1, x1 = 0, x2 = 1: both outer springs and the middle one). The test asserts that
  bound, and that halving h halves the error (it is the coupling's O(h), not a wiring
  mistake, which would not shrink).
* The Reference Feedthrough FMU with its inputs held at the extremes of double and Int32:
  results.csv reads back the held values and equals results.mf4 bit for bit; its String output,
  which neither format records, is named in a warning and in summary.json.
* The C powertrain FMU in scenarios/nedc.yaml's powertrain slot (one line changed) gives the
  metrics of the pythonfmu EvPowertrain: the same equations in the same order in IEEE double,
  so we require agreement to 1e-9 relative (it is exact on this machine).
"""

from __future__ import annotations

import csv
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from fmpy import read_model_description, simulate_fmu

from orchestrator.results.mdf import read_group
from orchestrator.run.runner import run_scenario
from orchestrator.scenario.model import load_scenario

from .test_integration import run
from .thirdparty import REFERENCE_FMUS, mass_spring_fmu, reference_fmu

pytestmark = pytest.mark.thirdparty


class Collect:
    """An observer that keeps every block at full precision."""

    def __init__(self) -> None:
        self.times: list[np.ndarray] = []
        self.blocks: list[np.ndarray] = []

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        self.times.append(times.copy())
        self.blocks.append(block.copy())

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.times), np.vstack(self.blocks)


def orchestrate(
    tmp: Path,
    name: str,
    units: dict[str, Path],
    connections: list[str],
    stop: float,
    step: float,
    start: dict[str, dict[str, Any]] | None = None,
    kernel: str = "auto",
    parameters: dict[str, dict[str, Any]] | None = None,
) -> tuple[dict, np.ndarray, dict[str, np.ndarray]]:
    lines = [f"name: {name}", f"stop_time: {stop}", f"step: {step}"]
    lines += [f"record: {{interval: {step}, format: csv}}", "fmus:"]
    for u, p in units.items():
        spec = {"fmu": str(p)}
        if (start or {}).get(u):
            spec["start"] = start[u]  # type: ignore[index]
        if (parameters or {}).get(u):
            spec["parameters"] = parameters[u]  # type: ignore[index]
        flow = yaml.safe_dump(spec, default_flow_style=True, width=10_000).strip()
        lines.append(f"  {u}: {flow}")  # safe_dump writes doubles that read back the same
    lines += ["connections:"] + [f"  - {c}" for c in connections] if connections else []
    path = tmp / f"{name}.yaml"
    path.write_text("\n".join(lines) + "\n")
    obs = Collect()
    summary = run_scenario(
        load_scenario(path), tmp / name, quiet=True, observers=[obs], kernel=kernel
    )
    times, block = obs.arrays()
    cols = summary_columns(summary, tmp / name)
    return summary, times, {c: block[:, i] for i, c in enumerate(cols)}


def summary_columns(summary: dict, out: Path) -> list[str]:
    header = (out / "results.csv").read_text().splitlines()[0].split(",")[1:]
    return [h.split(" [")[0] for h in header]


@pytest.mark.parametrize("name", REFERENCE_FMUS)
def test_reference_fmu_matches_plain_fmpy_exactly(tmp_path: Path, name: str) -> None:
    fmu = reference_fmu(name)
    md = read_model_description(str(fmu))
    exp = md.defaultExperiment
    step = float(exp.stepSize) if exp and exp.stepSize else 0.01
    stop = float(exp.stopTime) if exp and exp.stopTime else 1.0
    summary, times, got = orchestrate(tmp_path, name.lower(), {"ref": fmu}, [], stop, step)
    # Stair asks to end the simulation (fmi2Discard, fmi2Terminated) when its counter reaches
    # 10, on the step to 9 s: both masters keep that step and stop.
    assert summary["status"] == ("terminated" if name == "Stair" else "ok")
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    ref = simulate_fmu(
        str(fmu),
        fmi_type="CoSimulation",
        stop_time=stop,
        step_size=step,
        output_interval=step,
        output=outputs,
    )
    assert len(ref) == len(times) + 1  # fmpy also records the initial values
    np.testing.assert_array_equal(times, ref["time"][1:])
    for var in outputs:
        np.testing.assert_array_equal(got[f"ref.{var}"], ref[var][1:], err_msg=var)


def _mass_spring(tmp: Path, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Largest |coupled - monolithic| of x1, x2 (and v1, v2) over 10 s."""
    _, _, c = orchestrate(
        tmp,
        f"coupled{int(1e6 * step)}",
        {
            "sub1": mass_spring_fmu("MassSpringSubSystem1"),
            "sub2": mass_spring_fmu("MassSpringSubSystem2"),
        },
        ["sub1.x1 -> sub2.x1", "sub2.x2 -> sub1.x2"],
        10.0,
        step,
        # The subsystems export their masses and springs as inputs: held at the values the
        # monolithic model has (all 1.0, the FMUs' start values).
        start={
            "sub1": {"k1": 1.0, "k2": 1.0, "m1": 1.0},
            "sub2": {"k2": 1.0, "k3": 1.0, "m2": 1.0},
        },
    )
    _, _, m = orchestrate(
        tmp,
        f"mono{int(1e6 * step)}",
        {"sys": mass_spring_fmu("MassSpringSystem")},
        [],
        10.0,
        step,
        start={"sys": {"k1": 1.0, "k2": 1.0, "k3": 1.0, "m1": 1.0, "m2": 1.0}},
    )
    err = np.array(
        [np.max(np.abs(c[f"sub{k[-1]}.{k}"] - m[f"sys.{k}"])) for k in ("x1", "x2", "v1", "v2")]
    )
    return err, np.max(np.abs(m["sys.v1"]))


def test_openmodelica_subsystems_coupled_match_the_monolithic_model(tmp_path: Path) -> None:
    err, vmax = _mass_spring(tmp_path, 1e-3)
    assert vmax <= np.sqrt(3.0) * 1.001  # energy bound of |v|
    assert np.all(err[:2] <= 0.01 * vmax)  # positions, the bound k2 max|v| h T / m
    err_half, _ = _mass_spring(tmp_path, 5e-4)
    ratio = err / err_half
    assert np.all((ratio > 1.8) & (ratio < 2.2)), ratio  # first order in h


# Held inputs of three Feedthrough units (each output is its input): (continuous, discrete, Int32).
FEEDTHROUGH = {
    "ft1": (0.1234567890123456, 1.7976931348623157e308, 2147483647),
    "ft2": (5e-324, -0.0, -2147483648),
    "ft3": (-1.7976931348623157e308, 2.2250738585072014e-308, 0),
}


def _feedthrough_scenario(tmp: Path) -> Path:
    fmu = str(reference_fmu("Feedthrough"))
    fmus = {
        name: {
            "fmu": fmu,
            "start": {
                "Float64_continuous_input": cont,
                "Float64_discrete_input": disc,
                "Int32_input": i32,
                "Boolean_input": i32 > 0,
                "Enumeration_input": 2,
                "String_input": f"held by {name}",
            },
        }
        for name, (cont, disc, i32) in FEEDTHROUGH.items()
    }
    scenario = {
        "name": "feedthrough",
        "stop_time": 1.0,
        "step": 0.1,
        "record": {"interval": 0.1, "format": ["mf4", "csv"]},
        "fmus": fmus,
    }
    path = tmp / "feedthrough.yaml"
    path.write_text(yaml.safe_dump(scenario))  # writes 5e-324 as 5.0e-324, which it reads back
    return path


def test_csv_reads_back_the_extremes_and_equals_the_mdf(tmp_path: Path, caplog) -> None:
    caplog.set_level(logging.WARNING, logger="orchestrator")
    s = run_scenario(load_scenario(_feedthrough_scenario(tmp_path)), tmp_path / "out", quiet=True)
    assert s["status"] == "ok"
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    text = {n: [r[i] for r in rows[1:]] for i, n in enumerate(names)}
    assert len(text["time"]) == 11
    bits = np.uint64  # compare bit patterns: -0.0 is not 0.0
    for name, (cont, disc, i32) in FEEDTHROUGH.items():
        for var, value in (("continuous", cont), ("discrete", disc)):
            got = np.array([float(v) for v in text[f"{name}.Float64_{var}_output"]])
            np.testing.assert_array_equal(got.view(bits), np.full(11, value).view(bits))
        assert text[f"{name}.Int32_output"] == [str(i32)] * 11  # digits, not 2.14748365e+09
        assert text[f"{name}.Boolean_output"] == ["1" if i32 > 0 else "0"] * 11
        assert text[f"{name}.Enumeration_output"] == ["2"] * 11
    times, samples, _units = read_group(tmp_path / "out" / "results.mf4", "recorded")
    assert set(samples) == set(names[1:])
    np.testing.assert_array_equal(np.array(text["time"], dtype=float).view(bits), times.view(bits))
    for name, values in samples.items():
        got = np.array(text[name], dtype=float)
        if values.dtype == np.float64:
            np.testing.assert_array_equal(got.view(bits), values.view(bits), err_msg=name)
        else:
            np.testing.assert_array_equal(got.astype(np.int64), values, err_msg=name)
    strings = [f"{n}.String_output" for n in FEEDTHROUGH]
    assert not set(strings) & set(names)
    assert s["results"]["not_recorded"] == strings
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any(all(n in m for n in strings) for m in warned), warned


def test_reference_fmu_in_the_powertrain_slot_is_refused(tmp_path: Path, capsys) -> None:
    from orchestrator.cli import main

    root = Path(__file__).resolve().parents[1]
    text = (root / "scenarios" / "nedc.yaml").read_text()
    bad = text.replace("../fmus/EvPowertrain.fmu", str(reference_fmu("Dahlquist")))
    path = tmp_path / "nedc_dahlquist.yaml"
    path.write_text(bad)
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    for var in ("accel_pedal", "brake_pedal", "shaft_speed", "shaft_torque"):
        assert f"breaks the powertrain contract: missing '{var}'" in err
    code = main([str(path), "--out", str(tmp_path / "out")])  # run checks first
    assert code == 2 and not (tmp_path / "out" / "summary.json").exists()


def test_c_powertrain_replaces_the_ev_powertrain_by_one_line(
    nedc_scenario: Path, tmp_path: Path
) -> None:
    c_fmu = nedc_scenario.parent.parent / "fmus" / "CEvPowertrain.fmu"
    if not c_fmu.is_file():
        pytest.skip("fmus/CEvPowertrain.fmu not built (run `make fmus`)")
    text = nedc_scenario.read_text()
    swapped = text.replace("fmu: ../fmus/EvPowertrain.fmu", "fmu: ../fmus/CEvPowertrain.fmu")
    diff = [a for a, b in zip(text.splitlines(), swapped.splitlines()) if a != b]
    assert len(diff) == 1
    c_path = nedc_scenario.with_name("nedc_c.yaml")
    c_path.write_text(swapped)
    py = run(nedc_scenario, tmp_path / "py", "--set", "stop_time=30")
    c = run(c_path, tmp_path / "c", "--set", "stop_time=30")
    assert py["status"] == c["status"] == "ok"
    assert c["metrics"].keys() == py["metrics"].keys()
    for key, value in py["metrics"].items():
        assert c["metrics"][key] == pytest.approx(value, rel=1e-9), key
