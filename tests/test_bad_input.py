"""Every kind of bad input tried, each with the exact message it gives (docs/bad-input.md).

Each case edits a copy of scenarios/nedc.yaml (next to the real FMUs) or the command line and
runs ``orchestrate check`` (``run`` for output-folder cases): exit code 2, no traceback, and
the message line below, with the test's folder shown as ``<dir>``. ``python -m
tests.test_bad_input`` prints the table for the docs; a test keeps the two equal.
"""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "bad-input.md"

Setup = Callable[[Path], list[str]]  # scenario path -> extra command-line arguments


@dataclass(frozen=True)
class Case:
    id: str
    what: str  # the bad input, in words
    setup: Setup
    message: str  # the line the user sees (after "error: N problems in scenario:")
    command: str = "check"
    apart: bool = False  # run in a fresh process (what it imported matters)


def edit(old: str, new: str, *extra: str) -> Setup:
    """Replace ``old`` (exactly once) by ``new`` in the scenario."""

    def setup(scenario: Path) -> list[str]:
        text = scenario.read_text()
        assert text.count(old) == 1, old
        scenario.write_text(text.replace(old, new))
        return list(extra)

    return setup


def args(*extra: str) -> Setup:
    return lambda _scenario: list(extra)


def write(text: str | bytes) -> Setup:
    def setup(scenario: Path) -> list[str]:
        if isinstance(text, bytes):
            scenario.write_bytes(text)
        else:
            scenario.write_text(text)
        return []

    return setup


def fmu_variant(unit_fmu: str, change: Callable[[str, bytes], bytes | None]) -> Setup:
    """Point ``driver`` at a copy of its FMU with each member passed through ``change``."""

    def setup(scenario: Path) -> list[str]:
        src = scenario.parent.parent / "fmus" / unit_fmu
        dst = scenario.parent / "Variant.fmu"
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
            for name in zin.namelist():
                data = change(name, zin.read(name))
                if data is not None:
                    zout.writestr(name, data)
        edit("fmu: ../fmus/Driver.fmu", "fmu: Variant.fmu")(scenario)
        return []

    return setup


def xml_edit(old: str, new: str) -> Callable[[str, bytes], bytes | None]:
    def change(name: str, data: bytes) -> bytes | None:
        if name == "modelDescription.xml":
            text = data.decode()
            text = re.sub(old, new, text, count=1, flags=re.S)
            return text.encode()
        return data

    return change


def other_module_content(scenario: Path) -> list[str]:
    """Driver.fmu rebuilt from a changed benchfmu.py: same module name, other code."""
    change = fmu_variant("Driver.fmu", _touch_benchfmu)
    return change(scenario)


def _touch_benchfmu(name: str, data: bytes) -> bytes | None:
    return data + b"\n# changed\n" if name == "resources/benchfmu.py" else data


def cycle_csv(text: str) -> Setup:
    def setup(scenario: Path) -> list[str]:
        (scenario.parent / "trace.csv").write_text(text)
        return edit("cycle: nedc", "cycle: trace.csv")(scenario)

    return setup


def out_dir(kind: str) -> Setup:
    def setup(scenario: Path) -> list[str]:
        out = scenario.parent / "out"
        if kind == "file":
            out.write_text("not a folder")
            return ["--out", str(out), "--set", "stop_time=1"]
        out.mkdir()
        (out / "notes.txt").write_text("an earlier run")
        extra = ["--overwrite"] if kind == "not-results" else []
        return ["--out", str(out), "--set", "stop_time=1", *extra]

    return setup


PEDAL_CSV = "time,accel_pedal\n0,0\n1,0.5\n"
UNPLUG_ACCEL = "  - driver.accel_pedal -> powertrain.accel_pedal\n"


def table_input(items: list[str], files: dict[str, str], unplug: str | None = None) -> Setup:
    """Append ``inputs:`` with ``items`` (one line each) to the scenario, write ``files`` beside
    it (``*.mf4``: the CSV text as an MDF file's channels) and remove the connection ``unplug``
    (the table takes over its input)."""

    def setup(scenario: Path) -> list[str]:
        for name, text in files.items():
            if name.endswith(".mf4"):
                _mdf_from_csv(scenario.parent / name, text)
            else:
                (scenario.parent / name).write_text(text)
        if unplug is not None:
            edit(unplug, "")(scenario)
        with open(scenario, "a") as f:
            f.write("inputs:\n" + "".join(f"  - {item}\n" for item in items))
        return []

    return setup


def _mdf_from_csv(path: Path, text: str) -> None:
    from asammdf import MDF, Signal

    rows = [line.split(",") for line in text.strip().splitlines()]
    data = np.array(rows[1:], dtype=float)
    mdf = MDF(version="4.10")
    mdf.append([Signal(data[:, j], data[:, 0], name=n) for j, n in enumerate(rows[0]) if j])
    mdf.save(path, overwrite=True)
    mdf.close()


Y = "nedc.yaml"
CASES = [
    # -- the file and its YAML --
    Case("file-missing", "the scenario file does not exist",
         lambda s: (s.unlink(), [])[1],
         f"{Y}: cannot read file (No such file or directory)"),
    Case("not-utf8", "the file is not text", write(b"name: \xff\xfe\n"),
         f"{Y}: not a UTF-8 text file (byte 6: invalid start byte)"),
    Case("yaml-syntax", "a YAML syntax error (unclosed bracket)",
         edit("step: 0.001", "step: [0.001"),
         f"{Y}:26: not valid YAML: expected ',' or ']', but got ':'"),
    Case("not-a-mapping", "the file is a list, not a mapping", write("- a\n- b\n"),
         f"{Y}:1: a scenario must be a mapping of keys"),
    Case("duplicate-key", "a key given twice", edit("step: 0.001", "step: 0.001\nstep: 0.002"),
         f"{Y}:25: step: duplicate key (first on line 24)"),
    Case("alias-loop", "a YAML alias that contains itself",
         edit("description: NEDC", "loop: &a [*a]\ndescription: NEDC"),
         f"{Y}:22: loop[0]: YAML aliases expand too far"),
    # -- keys and types --
    Case("misspelt-top-key", "a misspelt top-level key", edit("step: 0.001", "stpe: 0.001"),
         f"{Y}:24: stpe: unknown key (did you mean 'step'?)"),
    Case("misspelt-unit-key", "a misspelt key of a unit",
         edit("    fmu: ../fmus/TestBed.fmu\n    parameters:",
              "    fmu: ../fmus/TestBed.fmu\n    paramters:"),
         f"{Y}:71: fmus.testbed.paramters: unknown key (did you mean 'parameters'?)"),
    Case("misspelt-metric-key", "a misspelt key in metrics",
         edit("{reference: driver.v_cycle,", "{refrence: driver.v_cycle,"),
         f"{Y}:93: metrics.velocity.refrence: unknown key (did you mean 'reference'?)"),
    Case("missing-name", "the required key name is missing", edit("name: nedc\n", ""),
         f"{Y}:21: name: required key is missing"),
    Case("missing-fmu", "a unit without fmu", edit("    fmu: ../fmus/TestBed.fmu\n", ""),
         f"{Y}:69: fmus.testbed.fmu: required key is missing"),
    Case("step-not-a-number", "a word where a number belongs", edit("step: 0.001", "step: fast"),
         f"{Y}:24: step: expected a number (got 'fast')"),
    Case("step-negative", "a negative step", edit("step: 0.001", "step: -0.001"),
         f"{Y}:24: step: must be greater than 0 (got -0.001)"),
    Case("stop-time-infinite", "an infinite stop time", args("--set", "stop_time=.inf"),
         "--set stop_time=.inf: stop_time: expected a finite number (got inf)"),
    Case("bool-for-number", "true where a number belongs", args("--set", "start_time=true"),
         "--set start_time=true: start_time: expected a number (got True)"),
    Case("parameter-list", "a list as a parameter value", edit("kp: 40.0", "kp: [40, 1]"),
         f"{Y}:61: fmus.roadload.parameters.kp: expected a number, true/false or a string "
         "(got a list)"),
    Case("connection-syntax", "a connection not written UNIT.OUTPUT -> UNIT.INPUT",
         edit("- driver.accel_pedal -> powertrain.accel_pedal",
              "- driver.accel_pedal => powertrain.accel_pedal"),
         f"{Y}:79: connections[0]: expected 'UNIT.OUTPUT -> UNIT.INPUT' "
         "(got 'driver.accel_pedal => powertrain.accel_pedal')"),
    Case("connection-key", "a misspelt key of a connection with a factor",
         edit("- driver.accel_pedal -> powertrain.accel_pedal",
              "- {connect: driver.accel_pedal -> powertrain.accel_pedal, factr: 2}"),
         f"{Y}:79: connections[0].factr: unknown key (did you mean 'factor'?)"),
    Case("connection-factor", "a factor that is not a number",
         edit("- driver.accel_pedal -> powertrain.accel_pedal",
              "- connect: driver.accel_pedal -> powertrain.accel_pedal\n    factor: fast"),
         f"{Y}:80: connections[0].factor: expected a number (got 'fast')"),
    Case("connection-no-connect", "a connection mapping without connect",
         edit("- driver.accel_pedal -> powertrain.accel_pedal", "- {factor: 2}"),
         f"{Y}:79: connections[0]: expected a mapping with 'connect: UNIT.OUTPUT -> UNIT.INPUT' "
         "and optionally factor, offset, suppress_unit_conversion (got keys factor)"),
    Case("bad-name", "a scenario name that cannot name a folder",
         edit("name: nedc", "name: my run"),
         f"{Y}:21: name: 'my run' names the results folder: use letters, digits, '_', '.' and "
         "'-' only"),
    Case("bad-unit-name", "a unit name that is not an identifier",
         edit("  testbed:\n", "  test-bed:\n"),
         f"{Y}:26: fmus: unit name 'test-bed' must be an identifier"),
    Case("block-steps-zero", "record.block_steps of 0", args("--set", "record.block_steps=0"),
         "--set record.block_steps=0: record.block_steps: must be greater than or equal to 1 "
         "(got 0)"),
    Case("record-variables-type", "record.variables neither 'outputs' nor a list",
         args("--set", "record.variables=5"),
         "--set record.variables=5: record.variables: expected 'outputs' or a list of "
         "UNIT.VARIABLE (got 5)"),
    Case("set-unknown-key", "--set of a misspelt key", args("--set", "stop_tme=60"),
         "--set stop_tme=60: stop_tme: unknown key (did you mean 'stop_time'?)"),
    Case("set-no-value", "--set without =", args("--set", "stop_time"),
         "--set stop_time: expected KEY=VALUE"),
    # -- files --
    Case("fmu-missing", "an FMU file that does not exist",
         edit("../fmus/TestBed.fmu", "../fmus/TestBench.fmu"),
         f"{Y}:70: fmus.testbed.fmu: FMU file not found: <dir>/fmus/TestBench.fmu (run `make "
         "fmus` to build the project's FMUs)"),
    Case("fmu-is-folder", "a folder where the FMU file belongs",
         edit("../fmus/TestBed.fmu", "../fmus"),
         f"{Y}:70: fmus.testbed.fmu: <dir>/fmus is a folder, not an FMU file"),
    Case("fmu-not-zip", "a file that is not an FMU",
         lambda s: ((s.parent / "x.fmu").write_text("hello"),
                    edit("../fmus/TestBed.fmu", "x.fmu")(s))[1],
         f"{Y}:70: fmus.testbed.fmu: <dir>/scenarios/x.fmu: not an FMU (an FMU is a zip "
         "archive)"),
    Case("fmu-fmi1", "an FMU that is neither FMI 2.0 nor 3.0",
         fmu_variant("Driver.fmu", xml_edit(r'fmiVersion="2.0"', 'fmiVersion="1.0"')),
         f"{Y}:28: fmus.driver.fmu: FMI 1.0 FMU; FMI 2.0 or 3.0 is required"),
    Case("fmu-model-exchange", "an FMU without co-simulation (model exchange only)",
         fmu_variant("Driver.fmu", xml_edit(r"<CoSimulation\b", "<ModelExchange")),
         f"{Y}:28: fmus.driver.fmu: FMU does not support co-simulation (it is model exchange "
         "only)"),
    Case("fmu-no-binary", "an FMU without a binary for this platform",
         fmu_variant("Driver.fmu", lambda n, d: None if n.startswith("binaries/linux64") else d),
         f"{Y}:28: fmus.driver.fmu: FMU has no binary for this platform "
         "(binaries/linux64/Driver.so); it has: win64"),
    Case("module-clash", "two pythonfmu FMUs bundling one module name with other code",
         other_module_content,
         f"{Y}:40: fmus.powertrain.fmu: Python module 'benchfmu' differs between "
         "<dir>/scenarios/Variant.fmu and <dir>/fmus/EvPowertrain.fmu: pythonfmu FMUs share "
         "one interpreter, so EvPowertrain.fmu would run the code of Variant.fmu; rename one "
         "of them (or rebuild both from the same sources)", apart=True),
    Case("cycle-unknown", "an unknown built-in cycle", edit("cycle: nedc", "cycle: nedcc"),
         f"{Y}:23: cycle: unknown cycle 'nedcc'; built-in cycles are nedc, ece15, eudc, wltc3b, "
         "udds, ftp75, hwfet, us06, cbd, or give a CSV file with columns time_s,speed_kmh"),
    Case("cycle-file-missing", "a cycle CSV that does not exist",
         edit("cycle: nedc", "cycle: trace.csv"),
         f"{Y}:23: cycle: <dir>/scenarios/trace.csv: cannot read cycle file (No such file or "
         "directory)"),
    # -- variables and connections --
    Case("unknown-parameter", "a misspelt parameter", edit("kp: 40.0", "kpp: 40.0"),
         f"{Y}:61: fmus.roadload.parameters.kpp: roadload has no variable 'kpp' (did you mean "
         "'kp'?)"),
    Case("set-unknown-parameter", "--set of a misspelt parameter", args("--set", "roadload.kpp=3"),
         "--set roadload.kpp=3: fmus.roadload.parameters.kpp: roadload has no variable 'kpp' "
         "(did you mean 'kp'?)"),
    Case("parameter-is-output", "an output set as a parameter",
         edit("      kp: 40.0", "      kp: 40.0\n      v_vehicle: 1.0"),
         f"{Y}:62: fmus.roadload.parameters.v_vehicle: v_vehicle is an output, not a parameter"),
    Case("start-for-parameter", "a parameter given as a start value",
         edit("      grade: 0.0", "      grade: 0.0\n      kp: 1.0"),
         f"{Y}:69: fmus.roadload.start.kp: kp is a parameter, not an input"),
    Case("parameter-type", "a number for a Boolean parameter",
         edit("penalty: true", "penalty: 1"),
         f"{Y}:65: fmus.roadload.parameters.penalty: expects true or false, got 1"),
    Case("parameter-below-min", "a parameter below its declared minimum",
         edit("kp: 40.0", "kp: -40.0"),
         f"{Y}:61: fmus.roadload.parameters.kp: -40 is outside the declared range [0.0, inf]"),
    Case("parameter-above-max", "a parameter above its declared maximum",
         edit("rolling_coeff: 0.012", "rolling_coeff: 1.2"),
         f"{Y}:54: fmus.roadload.parameters.rolling_coeff: 1.2 is outside the declared range "
         "[0.0, 1.0]"),
    Case("map-not-in-contract", "a map key that is no contract variable",
         edit("    contract: powertrain",
              "    contract: {name: powertrain, map: {acel_pedal: accel_pedal}}"),
         f"{Y}:41: fmus.powertrain.contract.map.acel_pedal: powertrain (EvPowertrain): "
         "'acel_pedal' is not a variable of the powertrain contract (accel_pedal, brake_pedal, "
         "shaft_speed, shaft_torque) (did you mean 'accel_pedal'?)"),
    Case("map-unknown-variable", "a map naming a variable the FMU does not have",
         edit("    contract: powertrain",
              "    contract: {name: powertrain, map: {accel_pedal: throttle}}"),
         f"{Y}:41: fmus.powertrain.contract.map.accel_pedal: powertrain (EvPowertrain): the "
         "FMU has no variable 'throttle'"),
    Case("map-hides-a-variable", "a map giving a contract name the FMU uses for another",
         edit("    contract: powertrain",
              "    contract: {name: powertrain, map: {shaft_torque: torque_demand}}"),
         f"{Y}:41: fmus.powertrain.contract.map.shaft_torque: powertrain (EvPowertrain): the "
         "FMU has a variable 'shaft_torque' of its own: the contract's 'shaft_torque' cannot "
         "name its 'torque_demand' (map both, or neither)"),
    Case("unknown-unit", "a connection from a misspelt unit",
         edit("- driver.accel_pedal -> powertrain.accel_pedal",
              "- drivr.accel_pedal -> powertrain.accel_pedal"),
         f"{Y}:79: connections[0]: no unit 'drivr' (units: driver, powertrain, roadload, testbed)"
         " (did you mean 'driver'?)"),
    Case("unknown-variable", "a connection from a misspelt variable",
         edit("- driver.accel_pedal -> powertrain.accel_pedal",
              "- driver.accel -> powertrain.accel_pedal"),
         f"{Y}:79: connections[0]: driver (Driver) has no variable 'accel' (did you mean "
         "'accel_pedal'?)"),
    Case("output-to-output", "a connection from an output to an output",
         edit("  - roadload.v_vehicle -> driver.v_vehicle",
              "  - roadload.v_vehicle -> driver.v_vehicle\n"
              "  - roadload.v_vehicle -> driver.v_cycle"),
         f"{Y}:88: connections[9]: driver.v_cycle is an output, not an input"),
    Case("input-to-input", "a connection from an input to an input",
         edit("- driver.brake_pedal -> roadload.brake_pedal",
              "- powertrain.brake_pedal -> roadload.brake_pedal"),
         f"{Y}:81: connections[2]: powertrain.brake_pedal is an input, not an output"),
    Case("fed-twice", "an input fed by two connections",
         edit("  - roadload.v_vehicle -> driver.v_vehicle",
              "  - roadload.v_vehicle -> driver.v_vehicle\n  - driver.v_cycle -> driver.v_vehicle"),
         f"{Y}:88: connections[9]: driver.v_vehicle is already fed by connections[8]"),
    Case("unit-mismatch", "a connection between different units (m/s into rad/s)",
         edit("- testbed.dyno_speed -> roadload.dyno_speed",
              "- roadload.v_vehicle -> roadload.dyno_speed"),
         f"{Y}:85: connections[6]: unit mismatch: roadload.v_vehicle is in m/s, "
         "roadload.dyno_speed in rad/s (different dimensions: m/s is m.s-1, rad/s is rad.s-1)"),
    Case("type-mismatch", "a Boolean output into a Real input",
         edit("- driver.brake_pedal -> roadload.brake_pedal",
              "- testbed.meter_overrange -> roadload.brake_pedal"),
         f"{Y}:81: connections[2]: type mismatch: testbed.meter_overrange is Boolean, "
         "roadload.brake_pedal is Real"),
    Case("unconnected-input", "a required input left unconnected (no start value)",
         edit("  - testbed.dyno_speed -> roadload.dyno_speed\n", ""),
         f"{Y}:49: fmus.roadload: input dyno_speed is not connected: connect it, or hold it "
         "constant with fmus.roadload.start.dyno_speed (the FMU's default is 0)"),
    Case("start-for-connected-input", "a start value for an input that is connected",
         edit("      grade: 0.0", "      grade: 0.0\n      dyno_speed: 0.0"),
         f"{Y}:69: fmus.roadload.start.dyno_speed: roadload.dyno_speed is connected "
         "(connections[6]); a start value for it would be overwritten at every step"),
    Case("record-input", "recording an input", args("--set", "record.variables=[roadload.grade]"),
         "--set record.variables=[roadload.grade]: record.variables[0]: roadload.grade is an "
         "input; only outputs and inputs fed from tables are recorded and compared"),
    Case("metric-unknown", "a metric comparing an unknown variable",
         edit("distance: roadload.distance", "distance: roadload.distanse"),
         f"{Y}:96: metrics.distance: roadload (RoadLoad) has no variable 'distanse' (did you "
         "mean 'distance'?)"),
    Case("cycle-parameter", "a cycle handed to a parameter that is not a String",
         args("--set", "cycle_parameter=driver.kp"),
         "--set cycle_parameter=driver.kp: cycle_parameter: driver.kp must be a String "
         "parameter"),
    # -- inputs from tables --
    Case("input-file-missing", "an input table that does not exist",
         table_input(["{file: pedal.csv, channel: accel_pedal, to: powertrain.accel_pedal}"], {},
                     UNPLUG_ACCEL),
         f"{Y}:97: inputs[0].file: <dir>/scenarios/pedal.csv: cannot read input table (No "
         "such file or directory)"),
    Case("input-column-missing", "an input table without the column named",
         table_input(["{file: pedal.csv, to: {accel: powertrain.accel_pedal}}"],
                     {"pedal.csv": PEDAL_CSV}, UNPLUG_ACCEL),
         f"{Y}:97: inputs[0].to.accel: <dir>/scenarios/pedal.csv has no column 'accel' "
         "(columns: time, accel_pedal) (did you mean 'accel_pedal'?)"),
    Case("input-channel-missing", "an MDF file without the channel named",
         table_input(["{file: run.mf4, channel: driver.accel, to: powertrain.accel_pedal}"],
                     {"run.mf4": "t,driver.accel_pedal\n0,0\n1,0.5\n"}, UNPLUG_ACCEL),
         f"{Y}:97: inputs[0].channel: <dir>/scenarios/run.mf4 has no channel "
         "'driver.accel' (did you mean 'driver.accel_pedal'?)"),
    Case("input-time-back", "an input table whose time goes back",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.accel_pedal}}"],
                     {"pedal.csv": "time,accel_pedal\n0,0\n2,0.5\n1.5,0.2\n"}, UNPLUG_ACCEL),
         f"{Y}:97: inputs[0].file: <dir>/scenarios/pedal.csv:4: time goes back from 2.0 "
         "to 1.5 s (times must not decrease; a repeated time is an event)"),
    Case("input-not-a-number", "a word in an input table",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.accel_pedal}}"],
                     {"pedal.csv": "time,accel_pedal\n0,0\n1,full\n"}, UNPLUG_ACCEL),
         f"{Y}:97: inputs[0].file: <dir>/scenarios/pedal.csv:3: 'full' is not a number"),
    Case("input-connected", "a table for an input that is connected",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.accel_pedal}}"],
                     {"pedal.csv": PEDAL_CSV}),
         f"{Y}:98: inputs[0].to.accel_pedal: powertrain.accel_pedal is connected "
         "(connections[0]); an input is fed by a connection or by a table, not both"),
    Case("input-and-start", "a table for an input held under start",
         table_input(["{file: grade.csv, unit: roadload}"],
                     {"grade.csv": "time,grade [%]\n0,0\n100,2\n"}),
         f"{Y}:68: fmus.roadload.start.grade: roadload.grade is fed from a table "
         "(inputs[0]); a start value for it would be overwritten at every step"),
    Case("input-fed-twice", "two tables for one input",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.accel_pedal}}",
                      "{file: pedal.csv, channel: accel_pedal, to: powertrain.accel_pedal}"],
                     {"pedal.csv": PEDAL_CSV}, UNPLUG_ACCEL),
         f"{Y}:98: inputs[1].to: powertrain.accel_pedal is already fed by inputs[0]"),
    Case("input-unknown-unit", "a table for an input of a misspelt unit",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrian.accel_pedal}}"],
                     {"pedal.csv": PEDAL_CSV}),
         f"{Y}:98: inputs[0].to.accel_pedal: no unit 'powertrian' (units: driver, "
         "powertrain, roadload, testbed) (did you mean 'powertrain'?)"),
    Case("input-unknown-variable", "a table for a misspelt input",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.accel}}"],
                     {"pedal.csv": PEDAL_CSV}),
         f"{Y}:98: inputs[0].to.accel_pedal: powertrain (EvPowertrain) has no variable "
         "'accel' (did you mean 'accel_pedal'?)"),
    Case("input-is-output", "a table for an output",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.shaft_torque}}"],
                     {"pedal.csv": PEDAL_CSV}),
         f"{Y}:98: inputs[0].to.accel_pedal: powertrain.shaft_torque is an output, not an "
         "input"),
    Case("input-unit-mismatch", "a column in rpm for an input in rad/s",
         table_input(["{file: speed.csv, to: {speed: powertrain.shaft_speed}}"],
                     {"speed.csv": "time,speed [rpm]\n0,0\n1,3000\n"},
                     "  - testbed.dyno_speed -> powertrain.shaft_speed\n"),
         f"{Y}:97: inputs[0].to.speed: unit mismatch: speed in speed.csv is in rpm, "
         "powertrain.shaft_speed in rad/s"),
    Case("input-to-and-unit", "an input table given both to: and unit:",
         table_input(["{file: pedal.csv, unit: powertrain, to: {accel_pedal: "
                      "powertrain.accel_pedal}}"], {"pedal.csv": PEDAL_CSV}),
         f"{Y}:98: inputs[0]: give either to: (COLUMN: UNIT.INPUT, or a channel: and its "
         "UNIT.INPUT) or unit: (the columns by name to that unit's inputs)"),
    Case("input-shift", "a time shift that is not whole steps",
         table_input(["{file: pedal.csv, to: {accel_pedal: powertrain.accel_pedal}, "
                      "time_shift: 0.0005}"], {"pedal.csv": PEDAL_CSV}, UNPLUG_ACCEL),
         f"{Y}:97: inputs[0].time_shift: 0.0005 s is not a whole number of steps of 0.001 "
         "s"),
    # -- time --
    Case("step-does-not-divide", "a step that does not divide the run",
         args("--set", "step=0.0025", "--set", "stop_time=1.001"),
         "--set step=0.0025: step: step 0.0025 s does not divide the run 0.0..1.001 s into "
         "whole steps"),
    Case("interval-not-whole-steps", "a recording interval that is not whole steps",
         args("--set", "record.interval=0.0015"),
         "--set record.interval=0.0015: record.interval: 0.0015 s is not a whole number of "
         "steps of 0.001 s"),
    Case("stop-before-start", "stop_time before start_time",
         args("--set", "start_time=10", "--set", "stop_time=5"),
         "--set stop_time=5: stop_time: 5.0 is not after start_time 10.0"),
    # -- the results folder --
    Case("out-exists", "an output folder that holds results", out_dir("exists"),
         "output folder <dir>/scenarios/out already holds results; pass --overwrite to replace "
         "them or --out DIR to write elsewhere", command="run"),
    Case("out-not-results", "--overwrite of a folder no run wrote", out_dir("not-results"),
         "output folder <dir>/scenarios/out is not empty and holds no summary.json: it is not "
         "a results folder, and --overwrite deletes only those", command="run"),
    Case("out-is-file", "--out naming a file", out_dir("file"),
         "output folder <dir>/scenarios/out is a file", command="run"),
]  # fmt: skip


def run_case(case: Case, scenario: Path, monkeypatch: Any, capsys: Any) -> tuple[int, str]:
    """Run a case from the scenario's folder; stderr with the test folder as <dir>."""
    monkeypatch.chdir(scenario.parent)
    extra = case.setup(scenario)
    argv = [case.command, scenario.name, *extra]
    if case.apart:
        cmd = [sys.executable, "-m", "orchestrator", *argv]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        code, err = done.returncode, done.stderr
    else:
        code = main(argv)
        err = capsys.readouterr().err
    return code, err.replace(str(scenario.parent.parent), "<dir>")


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, nedc_scenario: Path, monkeypatch: Any, capsys: Any) -> None:
    code, err = run_case(case, nedc_scenario, monkeypatch, capsys)
    assert code == 2, err
    assert "Traceback" not in err
    lines = [line.strip() for line in err.splitlines()]
    assert case.message in lines or f"error: {case.message}" in lines, err
    if lines[0].startswith("error: ") and "problem" in lines[0]:
        assert lines[0] == "error: 1 problem in scenario:", err  # one mistake, one message


def test_debug_shows_the_traceback(nedc_scenario: Path, capsys: Any) -> None:
    bad = nedc_scenario.with_name("bad.yaml")
    bad.write_text(nedc_scenario.read_text().replace("step: 0.001", "stpe: 0.001"))
    assert main(["check", str(bad)]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert main(["--debug", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ScenarioError" in err


def test_all_problems_of_a_file_are_reported_at_once(
    nedc_scenario: Path, monkeypatch: Any, capsys: Any
) -> None:
    """A structural mistake does not hide the FMU-level ones, and each gives one message."""
    for old, new in [
        ("step: 0.001", "stpe: 0.001"),
        ("kp: 40.0", "kpp: 40.0"),
        ("rolling_coeff: 0.012", "rolling_coeff: 1.2"),
        ("- driver.accel_pedal ->", "- driver.accel ->"),
        ("../fmus/TestBed.fmu", "../fmus/TestBench.fmu"),
        ("record:\n", "record:\n  block_steps: many\n"),
    ]:
        edit(old, new)(nedc_scenario)
    monkeypatch.chdir(nedc_scenario.parent)
    assert main(["check", nedc_scenario.name]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: 6 problems in scenario:\n"), err
    keys = [line.split(": ")[1] for line in err.splitlines()[1:]]
    assert keys == [
        "stpe",
        "fmus.roadload.parameters.rolling_coeff",
        "fmus.roadload.parameters.kpp",
        "fmus.testbed.fmu",
        "connections[0]",
        "record.block_steps",
    ]


def markdown_rows() -> list[str]:
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    return [f"| `{c.id}` | {cell(c.what)} | `{cell(c.message)}` |" for c in CASES]


def test_the_docs_table_lists_every_case_with_its_message() -> None:
    lines = DOC.read_text().splitlines()
    start = lines.index("| test id | bad input | message |") + 2
    end = lines.index("", start)
    assert lines[start:end] == markdown_rows()


def test_overwrite_replaces_a_results_folder(nedc_scenario: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    base = [str(nedc_scenario), "--out", str(out), "--quiet", "--set", "stop_time=0.5"]
    assert main(base) == 0
    (out / "extra.txt").write_text("left by hand")
    assert main(base) == 2
    assert main([*base, "--overwrite"]) == 0
    assert not (out / "extra.txt").exists() and (out / "summary.json").is_file()


if __name__ == "__main__":
    print("\n".join(markdown_rows()))
