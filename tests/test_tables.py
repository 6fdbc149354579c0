"""Inputs fed from tables (``inputs:``, docs/scenarios.md#inputs-from-tables).

* The sampling (cosim/tables.py) against fmpy's own ``Input.interpolate``, the code that
  ``simulate_fmu(input=...)`` runs before every step: random tables with repeated and nearly
  repeated time stamps, sampled on, just before, just after, between, before and after their
  rows, interpolated and held, before and after events: the same bits.
* The Modelica Reference Feedthrough FMU (each output is its input) fed from a CSV in the
  cross-check layout gives the outputs of ``simulate_fmu`` with the same input array and step,
  bit for bit, for its continuous and discrete Real, Int32, Boolean and Enumeration inputs,
  with both kernels; the table starts after the start time and ends before the stop (held
  there), and has an event (a repeated time stamp) and discrete changes on the step grid.
* A recorded signal replayed from an MDF file: a short NEDC recorded at every step, then
  scenarios/nedc_replay.yaml (the bench without the driver, its pedals from that
  results.mf4, one step earlier) gives every output of the powertrain, road load and test bed
  of the first run, bit for bit.
* What the checks refuse beyond docs/bad-input.md's table: values an Integer or Boolean input
  cannot take, a channel in two MDF groups, and several problems of one file at once.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from fmpy import read_model_description, simulate_fmu
from fmpy.simulation import Input
from fmpy.util import read_csv

from orchestrator.cli import main
from orchestrator.cosim.tables import isclose, sample
from orchestrator.results.mdf import read_group
from orchestrator.run.runner import run_scenario
from orchestrator.scenario.model import load_scenario

from .conftest import scenario_copy
from .thirdparty import reference_fmu

BITS = np.uint64


def fmpy_values(times, t, v, discrete: bool, after_event: bool) -> np.ndarray:
    """fmpy's Input.interpolate of one column at each time, one call per time (with one row
    it returns the whole table)."""
    return np.array(
        [
            np.ravel(
                Input.interpolate(
                    time=float(x), t=t, table=v[None, :], discrete=discrete, after_event=after_event
                )[0]
            )[0]
            for x in times
        ]
    )


def test_isclose_is_math_isclose() -> None:
    rng = np.random.default_rng(0)
    a = rng.standard_normal(2000) * 10.0 ** rng.integers(-5, 5, 2000)
    b = a * (1 + rng.choice([0.0, 1e-9, -1e-9, 2e-9, 5e-10, 1e-16], 2000))
    b[::7] = -b[::7]
    expected = [math.isclose(x, y) for x, y in zip(a.tolist(), b.tolist())]
    assert isclose(a, b).tolist() == expected


@pytest.mark.parametrize("discrete", [False, True], ids=["interpolated", "held"])
@pytest.mark.parametrize("after_event", [False, True], ids=["initialization", "step"])
def test_sampling_is_fmpys_input_bit_for_bit(discrete: bool, after_event: bool) -> None:
    rng = np.random.default_rng(1 + 2 * discrete + after_event)
    cases = [
        (np.array([0.5]), np.array([3.0])),  # one row: held everywhere
        (np.array([0.0, 1.0, 1.0, 2.0]), np.array([0.0, 1.0, -1.0, 4.0])),  # an event
        (np.array([0.0, 0.0, 0.0, 1.0]), np.array([1.0, 2.0, 3.0, 4.0])),  # events at the start
        (np.array([0.0, 1.0, 2.0, 2.0]), np.array([1.0, 2.0, 3.0, 4.0])),  # and at the end
        (np.array([0.1, 0.1 * (1 + 1e-12), 0.3]), np.array([1.0, 2.0, 3.0])),  # within isclose
    ]
    for _ in range(200):
        n = int(rng.integers(2, 12))
        t = np.sort(np.round(rng.uniform(-1.0, 3.0, n), int(rng.integers(0, 4))))  # repeats
        if rng.random() < 0.5:
            k = int(rng.integers(0, n - 1))
            t[k + 1] = t[k] * (1 + rng.choice([1e-12, -1e-12, 1e-8]))
            t = np.sort(t)
        cases.append((t, rng.standard_normal(n) * 10.0 ** rng.integers(-3, 3)))
    for t, v in cases:
        span = np.linspace(t[0] - 0.5, t[-1] + 0.5, 41)
        times = np.concatenate([t, t * (1 + 1e-10), t * (1 - 1e-10), t + 1e-12, t - 1e-12, span])
        got = sample(times, t, v, discrete, after_event)
        expected = fmpy_values(times, t, v, discrete, after_event)
        np.testing.assert_array_equal(got.view(BITS), expected.view(BITS), err_msg=f"{t} {v}")


# -- the Reference Feedthrough FMU against simulate_fmu ---------------------------------------

STEP, STOP = 0.05, 2.0
INPUTS = ["Float64_continuous_input", "Float64_discrete_input", "Int32_input", "Boolean_input",
          "Enumeration_input"]  # fmt: skip


def feedthrough_signals() -> np.ndarray:
    """A table from 0.1 s to 1.5 s (held before and after) with an event at 0.5 s (a repeated
    time stamp) and discrete changes at 0.3, 0.5, 0.75 and 1.5 s: times on the 50 ms grid (a
    step time within isclose of them), values with all 53 bits of mantissa."""
    times = [0.1, 0.3, 0.5, 0.5, 0.75, 1.2, 1.5]
    rng = np.random.default_rng(7)
    cont = rng.standard_normal(len(times)) * 1e3
    disc = rng.standard_normal(len(times))
    ints = [3, -7, 2147483647, -2147483648, 11, 11, 0]
    bools = [False, True, True, False, True, True, False]
    enums = [1, 1, 2, 1, 2, 2, 1]
    dtype = [("time", np.float64), (INPUTS[0], np.float64), (INPUTS[1], np.float64),
             (INPUTS[2], np.int32), (INPUTS[3], np.bool_), (INPUTS[4], np.int32)]  # fmt: skip
    return np.array(list(zip(times, cont, disc, ints, bools, enums)), dtype=dtype)


def write_cross_check_csv(path: Path, signals: np.ndarray) -> None:
    """``Feedthrough_in.csv`` as the FMI cross-check rules have it: quoted names, shortest
    round-trip floats, Booleans as 0 and 1."""
    with open(path, "w", newline="") as f:
        out = csv.writer(f, quoting=csv.QUOTE_NONNUMERIC)
        out.writerow(list(signals.dtype.names))
        for row in signals.tolist():
            f.write(",".join(repr(float(x)) if isinstance(x, float) else str(int(x)) for x in row))
            f.write("\n")


class Collect:
    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = []
        self.times: list[np.ndarray] = []

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        self.times.append(times.copy())
        self.blocks.append(block.copy())


def csv_columns(out: Path) -> tuple[list[str], list[list[str]]]:
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    return [h.split(" [")[0] for h in rows[0]][1:], rows[1:]


@pytest.mark.thirdparty
@pytest.mark.parametrize("kernel", ["c", "python"])
def test_feedthrough_fed_from_a_csv_equals_simulate_fmu(tmp_path: Path, kernel: str) -> None:
    fmu = reference_fmu("Feedthrough")
    signals = feedthrough_signals()
    write_cross_check_csv(tmp_path / "Feedthrough_in.csv", signals)
    held = {"String_input": "held"}
    scenario = {
        "name": "feedthrough_table",
        "stop_time": STOP,
        "step": STEP,
        "record": {"interval": STEP, "format": "csv"},
        "fmus": {  # the cross-check file by column names, and the same file mapped by to:
            "ft": {"fmu": str(fmu), "start": held},
            "mapped": {"fmu": str(fmu), "start": held},
        },
        "inputs": [
            {"file": "Feedthrough_in.csv", "unit": "ft"},
            {"file": "Feedthrough_in.csv", "to": {n: f"mapped.{n}" for n in INPUTS}},
        ],
    }
    path = tmp_path / "feedthrough.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    obs = Collect()
    out = tmp_path / "out"
    summary = run_scenario(load_scenario(path), out, quiet=True, kernel=kernel, observers=[obs])
    assert summary["status"] == "ok" and summary["kernel"] == kernel
    names, rows = csv_columns(out)
    block = np.vstack(obs.blocks)
    times = np.concatenate(obs.times)
    assert block.shape[1] == len(names)
    got = {n: block[:, i] for i, n in enumerate(names)}
    initial = {n: float(x) for n, x in zip(names, rows[0][1:])}

    # The reference: simulate_fmu with the table read by fmpy's own cross-check reader, and
    # with the typed array itself (Int32 and Boolean columns as numpy has them).
    md = read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type != "String"]
    for table in (read_csv(tmp_path / "Feedthrough_in.csv"), signals):
        ref = simulate_fmu(
            str(fmu),
            fmi_type="CoSimulation",
            stop_time=STOP,
            step_size=STEP,
            output_interval=STEP,
            input=table,
            start_values=held,
            output=outputs,
        )
        assert len(ref) == len(times) + 1  # fmpy records the initial values too
        np.testing.assert_array_equal(times.view(BITS), ref["time"][1:].view(BITS))
        for unit in ("ft", "mapped"):
            for var in outputs:
                expected = np.asarray(ref[var], dtype=np.float64)
                np.testing.assert_array_equal(
                    got[f"{unit}.{var}"].view(BITS), expected[1:].view(BITS), err_msg=var
                )
                assert initial[f"{unit}.{var}"] == expected[0], var
    # The replayed inputs are columns of the results: at each row's time the value the input
    # has from then on (the output of the Feedthrough shows it one step later).
    t, v = signals["time"], signals[INPUTS[0]].astype(np.float64)
    step_value = fmpy_values(times, t, v, discrete=False, after_event=True)
    np.testing.assert_array_equal(got[f"ft.{INPUTS[0]}"].view(BITS), step_value.view(BITS))
    init_value = fmpy_values([0.0], t, v, discrete=False, after_event=False)[0]
    assert initial[f"ft.{INPUTS[0]}"] == init_value
    assert got["ft.Int32_input"].tolist()[-1] == 0.0  # held after the table's end
    assert np.array_equal(got["ft.Int32_output"][1:], got["ft.Int32_input"][:-1])


# -- replaying a recorded run from its results.mf4 --------------------------------------------

REPLAY_STOP = "14"  # the NEDC's first launch starts at 11 s: pedals and speeds move from ~10.5 s


def test_a_recorded_nedc_replayed_from_its_mf4_gives_the_same_bench(
    tmp_path: Path, fmu_dir: Path, capsys
) -> None:
    nedc = scenario_copy(tmp_path, fmu_dir, "nedc.yaml")
    replay = scenario_copy(tmp_path, fmu_dir, "nedc_replay.yaml")
    first = tmp_path / "results" / "nedc_every_step"
    common = ["--quiet", "--no-plots", "--set", f"stop_time={REPLAY_STOP}"]
    common += ["--set", "record.interval=0.001"]  # every step: the replay needs every sample
    assert main([str(nedc), "--out", str(first), *common]) == 0
    capsys.readouterr()
    assert main(["check", str(replay)]) == 0
    assert capsys.readouterr().out.splitlines()[-3:] == [
        f"  from a table: results.mf4:driver.{pedal}_pedal -> {unit}.{pedal}_pedal "
        "(interpolated, time_shift -1 step)"
        for unit, pedal in (("powertrain", "accel"), ("powertrain", "brake"), ("roadload", "brake"))
    ]
    second = tmp_path / "replayed"
    assert main([str(replay), "--out", str(second), *common]) == 0
    t1, a, _ = read_group(first / "results.mf4", "recorded")
    t2, b, _ = read_group(second / "results.mf4", "recorded")
    np.testing.assert_array_equal(t1.view(BITS), t2.view(BITS))
    bench = [n for n in a if n.split(".")[0] in ("powertrain", "roadload", "testbed")]
    assert len(bench) >= 15 and set(bench) <= set(b)
    for name in bench:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert np.array_equal(x, y), name  # every output of the bench, every step
        if x.dtype == np.float64:
            assert np.array_equal(x.view(BITS), y.view(BITS)), name
    pedal = np.asarray(a["driver.accel_pedal"])
    assert pedal.max() > 0.1  # the replay had something to replay
    # The replayed pedals are in the results as the powertrain's inputs, at the time they hold
    # from: the driver's output at t_{n+1}, which the powertrain used over [t_n, t_{n+1}].
    for src, dst in (("driver.accel_pedal", "powertrain.accel_pedal"),
                     ("driver.brake_pedal", "powertrain.brake_pedal"),
                     ("driver.brake_pedal", "roadload.brake_pedal")):  # fmt: skip
        x, y = np.asarray(a[src]), np.asarray(b[dst])
        np.testing.assert_array_equal(y[:-1], x[1:], err_msg=dst)
    s1 = json.loads((first / "summary.json").read_text())["metrics"]
    s2 = json.loads((second / "summary.json").read_text())["metrics"]
    for key in ("dyno_speed_error_max_rpm", "torque_error_max_Nm", "distance_km"):
        assert s2[key] == s1[key], key


# -- bad input beyond docs/bad-input.md --------------------------------------------------------


@pytest.mark.thirdparty
def test_values_an_integer_or_boolean_input_cannot_take_are_refused(tmp_path: Path, capsys) -> None:
    fmu = reference_fmu("Feedthrough")
    (tmp_path / "in.csv").write_text(
        "time,Int32_input,Boolean_input,Float64_discrete_input,Enumeration_input\n"
        "0,1,0,0,1\n"
        "1,2.5,1,nan,2\n"
        "2,3,2,0,3000000000\n"
    )
    path = tmp_path / "bad.yaml"
    path.write_text(
        f"name: bad\nstop_time: 1\nfmus:\n  ft: {{fmu: {fmu}, start: {{String_input: x, "
        "Float64_continuous_input: 0}}\ninputs:\n  - {file: in.csv, unit: ft}\n"
    )
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.replace(str(tmp_path), "<dir>")
    lines = err.splitlines()
    assert lines[0] == "error: 4 problems in scenario:", err
    where = "<dir>/bad.yaml:6: inputs[0].unit: <dir>/in.csv"
    assert sorted(lines[1:]) == sorted([
        f"  {where}:3: Int32_input is 2.5; ft.Int32_input is an Integer input: give whole "
        "numbers (32 bits)",
        f"  {where}:4: Boolean_input is 2.0; ft.Boolean_input is a Boolean input: give 0 or 1",
        f"  {where}:3: Float64_discrete_input is nan; a table holds finite numbers",
        f"  {where}:4: Enumeration_input is 3000000000.0; ft.Enumeration_input is an "
        "Enumeration input: give whole numbers (32 bits)",
    ]), err  # fmt: skip


def test_problems_of_input_tables_are_reported_at_once(nedc_scenario: Path, capsys) -> None:
    """Each table problem once, with the rest of the scenario's: a channel in two groups of
    an MDF file, a misspelt column, a String of a cross-check file that is not a number."""
    from asammdf import MDF, Signal

    folder = nedc_scenario.parent
    mdf = MDF(version="4.10")
    t = np.arange(3) * 0.5
    for acq in ("recorded", "metrics"):
        mdf.append([Signal(np.zeros(3), t, name="driver.brake_pedal")], acq_name=acq)
    mdf.save(folder / "run.mf4", overwrite=True)
    mdf.close()
    (folder / "pedal.csv").write_text('"time","accel_pedal [1]"\n0,0\n1,0.5\n')
    text = nedc_scenario.read_text()
    for conn in ("driver.accel_pedal -> powertrain.accel_pedal",
                 "driver.brake_pedal -> powertrain.brake_pedal",
                 "driver.brake_pedal -> roadload.brake_pedal"):  # fmt: skip
        text = text.replace(f"  - {conn}\n", "")
    text = text.replace("kp: 40.0", "kpp: 40.0")
    text += (
        "inputs:\n"
        "  - {file: pedal.csv, to: {accel_pedl: powertrain.accel_pedal}}\n"
        "  - {file: run.mf4, channel: driver.brake_pedal, to: powertrain.brake_pedal}\n"
        "  - {file: run.mf4, channel: driver.brake_pedal, to: roadload.brake_pedal, group: 7}\n"
    )
    nedc_scenario.write_text(text)
    assert main(["check", str(nedc_scenario)]) == 2
    err = capsys.readouterr().err.replace(f"{folder}/", "")
    lines = err.splitlines()
    assert lines[0] == "error: 4 problems in scenario:", err
    assert lines[1:] == [
        "  nedc.yaml:61: fmus.roadload.parameters.kpp: roadload has no variable 'kpp' (did you "
        "mean 'kp'?)",
        "  nedc.yaml:95: inputs[0].to.accel_pedl: pedal.csv has no column 'accel_pedl' "
        "(columns: time, accel_pedal) (did you mean 'accel_pedal'?)",
        "  nedc.yaml:96: inputs[1].channel: run.mf4 has channel 'driver.brake_pedal' in "
        "groups 0 (recorded), 1 (metrics): choose one with group:",
        "  nedc.yaml:97: inputs[2].file: run.mf4 has no channel group 7 (it has 0 to 1)",
    ], err


def test_export_ssp_refuses_input_tables(nedc_scenario: Path, tmp_path: Path, capsys) -> None:
    (nedc_scenario.parent / "pedal.csv").write_text("time,accel_pedal\n0,0\n1,0.5\n")
    text = nedc_scenario.read_text().replace(
        "  - driver.accel_pedal -> powertrain.accel_pedal\n", ""
    )
    nedc_scenario.write_text(text + "inputs:\n  - {file: pedal.csv, unit: powertrain}\n")
    assert main(["check", str(nedc_scenario)]) == 0
    assert main(["export-ssp", str(nedc_scenario), str(tmp_path / "x.ssp")]) == 2
    err = capsys.readouterr().err
    assert "error: inputs: (inputs fed from tables) cannot be exported to SSP" in err, err
    assert not (tmp_path / "x.ssp").exists()
