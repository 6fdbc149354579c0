"""Unit conversion, a connection's factor and offset, and contract maps (issue 14, items 2-5).

The references are independent of the code under test: a value converted from rpm to rad/s must
equal ``value * (math.pi / 30)`` computed here, bit for bit; a sign flip ``-value``; the
supplier powertrain (EvPowertrain's physics in %, rpm and kN.m, tests/fixtures) in the powertrain
slot must give EvPowertrain's metrics; an exported .ssp must give the YAML's results.
"""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from orchestrator.cli import main
from orchestrator.cosim.stepper import kernel_available
from orchestrator.run.runner import Prepared, prepare
from orchestrator.scenario.conversion import IDENTITY, Linear, convert, definitions_of, unit_def
from orchestrator.scenario.model import Connection, load_scenario
from orchestrator.scenario.ssp import load_ssp

KERNELS = ["python"] + (["c"] if kernel_available() else [])
SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"

ECHO = """\
name: echo
step: 0.001
stop_time: 1.0
fmus:
  src:
    fmu: UnitsEcho.fmu
    start: {w_in: 0.0, n_in: 0.0, x_in: 0.0, flag_in: false}
  dst:
    fmu: UnitsEcho.fmu
connections:
  - src.n_out -> dst.w_in                            # rpm -> rad/s: pi/30
  - {connect: src.n_out -> dst.n_in, factor: -1.0}   # a sign flip
  - src.p_out -> dst.x_in                            # % -> 1: 0.01
  - src.flag_out -> dst.flag_in
record: {interval: 0.001, format: csv}
"""

SUPPLIER_MAP = (
    "    contract: {name: powertrain, map: {accel_pedal: throttle, shaft_speed: engine_speed, "
    "shaft_torque: output_torque}}"
)


def results(out: Path) -> dict[str, np.ndarray]:
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)  # %.17g: the doubles the master held, exactly
    return {n: data[:, i] for i, n in enumerate(names)}


def header(out: Path) -> list[str]:
    with open(out / "results.csv") as f:
        return next(csv.reader(f))


@pytest.fixture()
def echo(tmp_path: Path, unit_fmus: dict[str, Path]) -> Path:
    (tmp_path / "UnitsEcho.fmu").symlink_to(unit_fmus["UnitsEcho"])
    path = tmp_path / "echo.yaml"
    path.write_text(ECHO)
    return path


@pytest.fixture()
def supplier(nedc_scenario: Path, unit_fmus: dict[str, Path]) -> Path:
    """scenarios/nedc.yaml with the supplier's powertrain swapped in: its fmu: line and a map."""
    (nedc_scenario.parent / "SupplierPowertrain.fmu").symlink_to(unit_fmus["SupplierPowertrain"])
    text = nedc_scenario.read_text()
    text = text.replace("fmu: ../fmus/EvPowertrain.fmu", "fmu: SupplierPowertrain.fmu")
    text = text.replace("    contract: powertrain", SUPPLIER_MAP)
    path = nedc_scenario.with_name("supplier.yaml")
    path.write_text(text)
    return path


def check_error(path: Path, capsys, *extra: str) -> str:
    assert main(["check", str(path), *extra]) == 2
    return capsys.readouterr().err


# -- the unit definitions -------------------------------------------------------------------
def test_units_convert_by_their_fmi_definitions(unit_fmus: dict[str, Path], tmp_path) -> None:
    """FMI 2.0 definitions (as benchfmu writes them) and FMI 3.0 ones (fmpy reads both)."""
    fmi2 = definitions_of(read_model_description(str(unit_fmus["UnitsEcho"])))
    md3 = tmp_path / "modelDescription.xml"
    md3.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<fmiModelDescription fmiVersion="3.0" modelName="U3" instantiationToken="{1}">'
        '<CoSimulation modelIdentifier="U3"/><UnitDefinitions>'
        '<Unit name="rpm"><BaseUnit s="-1" rad="1" factor="0.10471975511965977"/></Unit>'
        '<Unit name="kN.m"><BaseUnit kg="1" m="2" s="-2" factor="1000"/></Unit>'
        '<Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>'
        '<Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>'
        '<Unit name="undefined"/></UnitDefinitions><ModelVariables>'
        '<Float64 name="time" valueReference="0" causality="independent"/></ModelVariables>'
        "<ModelStructure/></fmiModelDescription>"
    )
    fmi3 = definitions_of(read_model_description(str(md3), validate=False))
    assert fmi2["rpm"] == fmi3["rpm"]
    assert convert("rpm", fmi3, "rad/s", fmi2) == Linear(math.pi / 30, 0.0)
    assert convert("kN.m", fmi3, "N.m", fmi3) == Linear(1000.0, 0.0)
    assert convert("N.m", fmi3, "kN.m", fmi3) == Linear(1 / 1000, 0.0)
    assert convert("%", fmi2, "1", fmi2) == Linear(0.01, 0.0)
    assert convert("1", fmi2, "%", fmi2) == Linear(100.0, 0.0)
    kelvin = {"K": unit_def("K", {"K": 1})}
    assert convert("degC", fmi3, "K", kelvin) == Linear(1.0, 273.15)
    assert convert("rad/s", fmi2, "rad/s", {}) is IDENTITY  # the same name: no conversion
    assert convert("undefined", fmi3, "rad/s", fmi2) == "no definition"
    assert convert("rpm", fmi2, "N.m", fmi3) == (
        "different dimensions: rpm is rad.s-1, N.m is kg.m2.s-2"
    )
    # one map for conversion, factor and offset: after(before(x))
    assert Linear(2.0, 1.0).then(Linear(-1.0, 0.5)) == Linear(-2.0, -0.5)


def test_connection_syntax_keeps_the_string_form_and_dumps_back() -> None:
    plain = Connection.parse("a.y -> b.u")
    assert plain.plain and plain.model_dump() == "a.y -> b.u"
    flip = Connection.parse({"connect": "a.y -> b.u", "factor": -1})
    assert (flip.factor, flip.offset, str(flip)) == (-1.0, 0.0, "a.y -> b.u")
    assert Connection.parse(flip.model_dump()) == flip


# -- conversions in the stepping loop -------------------------------------------------------
@pytest.mark.parametrize("kernel", KERNELS)
def test_a_connection_converts_and_transforms_bit_for_bit(echo: Path, kernel: str) -> None:
    out = echo.parent / f"out-{kernel}"
    assert main([str(echo), "--out", str(out), "--quiet", "--no-plots", "--kernel", kernel]) == 0
    assert json.loads((out / "summary.json").read_text())["kernel"] == kernel
    r = results(out)
    n, p = r["src.n_out"], r["src.p_out"]
    assert len(n) == 1001 and np.ptp(n) > 1000.0  # a value that moves, with a full mantissa
    np.testing.assert_array_equal(r["dst.w_echo"], n * (math.pi / 30))  # rpm -> rad/s
    np.testing.assert_array_equal(r["dst.n_echo"], -n)  # factor -1
    np.testing.assert_array_equal(r["dst.x_echo"], p * 0.01)  # % -> 1
    np.testing.assert_array_equal(r["dst.flag_echo"], r["src.flag_out"])
    assert "dst.w_echo [rad/s]" in header(out) and "src.n_out [rpm]" in header(out)


def test_an_offset_and_a_suppressed_conversion(echo: Path, capsys) -> None:
    """factor * (converted value) + offset; with suppress_unit_conversion the factor alone."""
    text = echo.read_text()
    text = text.replace(
        "- src.n_out -> dst.w_in ",
        "- {connect: src.n_out -> dst.w_in, factor: 2.0, offset: -3.5}",
    )
    text = text.replace(
        "- src.p_out -> dst.x_in ",
        "- {connect: src.p_out -> dst.x_in, factor: 0.5, suppress_unit_conversion: true}",
    )
    echo.write_text(text)
    out = echo.parent / "out"
    assert main([str(echo), "--out", str(out), "--quiet", "--no-plots"]) == 0
    r = results(out)
    n, p = r["src.n_out"], r["src.p_out"]
    np.testing.assert_array_equal(r["dst.w_echo"][1:], 2.0 * (math.pi / 30) * n[1:] + -3.5)
    np.testing.assert_array_equal(r["dst.x_echo"], 0.5 * p)


def test_units_without_conversions_keep_the_plain_copy(nedc_scenario: Path, echo: Path) -> None:
    """The NEDC has nothing to convert: no unit gets scale arrays (the kernel's plain loop)."""
    from orchestrator.cosim.system import plan_system
    from orchestrator.fmi.unit import Unit

    for path, converted in ((nedc_scenario, set()), (echo, {"dst"})):
        prep = prepare(path)
        s = prep.scenario
        units = {n: Unit(n, s.fmu_path(n), prep.descriptions[n]) for n in s.fmus}
        plan = plan_system(s, units)
        assert {lay.unit.name for lay in plan.layouts if lay.real_in_scale is not None} == converted
        assert all(lay.real_out_scale is None for lay in plan.layouts)


# -- what is refused --------------------------------------------------------------------------
def test_different_dimensions_are_refused(echo: Path, capsys) -> None:
    echo.write_text(echo.read_text().replace("- src.p_out -> dst.x_in", "- src.n_out -> dst.x_in"))
    err = check_error(echo, capsys)
    assert (
        "connections[2]: unit mismatch: src.n_out is in rpm, dst.x_in in 1 (different "
        "dimensions: rpm is rad.s-1, 1 is 1)"
    ) in err


def test_units_without_definitions_are_refused_as_before(echo: Path, fmu_dir: Path, capsys) -> None:
    """CEvPowertrain declares W without a <BaseUnit>: W into rad/s cannot be converted."""
    text = echo.read_text().replace("- src.n_out -> dst.w_in", "- cev.power_electric -> dst.w_in")
    text = text.replace(
        "  dst:\n",
        f"  cev:\n    fmu: {fmu_dir / 'CEvPowertrain.fmu'}\n"
        "    start: {accel_pedal: 0.0, brake_pedal: 0.0, shaft_speed: 0.0}\n  dst:\n",
    )
    echo.write_text(text)
    err = check_error(echo, capsys)
    assert "connections[0]: unit mismatch: cev.power_electric is in W, dst.w_in in rad/s\n" in err


@pytest.mark.parametrize(
    "edit",
    [
        "- {connect: src.flag_out -> dst.flag_in, factor: 2.0}",
        "- {connect: src.flag_out -> dst.flag_in, suppress_unit_conversion: true}",
    ],
)
def test_a_transformation_on_a_boolean_connection_is_refused(echo: Path, capsys, edit) -> None:
    echo.write_text(echo.read_text().replace("- src.flag_out -> dst.flag_in", edit))
    err = check_error(echo, capsys)
    assert (
        "connections[3]: src.flag_out and dst.flag_in are Boolean: factor, offset and "
        "suppress_unit_conversion apply to Real connections only"
    ) in err


def test_a_bad_transformation_key_is_located(echo: Path, capsys) -> None:
    echo.write_text(
        echo.read_text().replace(
            "- {connect: src.n_out -> dst.n_in, factor: -1.0}",
            "- connect: src.n_out -> dst.n_in\n    factr: -1.0",
        )
    )
    err = check_error(echo, capsys)
    assert "echo.yaml:13: connections[1].factr: unknown key (did you mean 'factor'?)" in err


# -- a powertrain in its own names and units in the contract slot -----------------------------
def test_a_supplier_powertrain_swaps_in_by_its_fmu_line_and_a_map(
    supplier: Path, nedc_scenario: Path
) -> None:
    """EvPowertrain's physics behind throttle %, engine_speed rpm and output_torque kN.m: the
    scenario is written in the contract's names, the results read alike, the metrics agree to
    1e-9 (each conversion there and back rounds once)."""
    runs = {}
    for path in (supplier, nedc_scenario):
        out = path.parent / f"out-{path.stem}"
        argv = [str(path), "--out", str(out), "--quiet", "--no-plots", "--set", "stop_time=60"]
        assert main([*argv, "--set", "record.format=csv"]) == 0
        runs[path.stem] = (json.loads((out / "summary.json").read_text()), results(out), out)
    (s_sum, s_res, s_out), (e_sum, e_res, _) = runs["supplier"], runs["nedc"]
    for name, value in e_sum["metrics"].items():
        assert s_sum["metrics"][name] == pytest.approx(value, rel=1e-9, abs=1e-12), name
    assert "powertrain.shaft_torque [N.m]" in header(s_out)  # the contract's name and unit
    assert not any(h.startswith("powertrain.output_torque") for h in header(s_out))
    assert np.max(np.abs(e_res["powertrain.shaft_torque"])) > 100.0  # the launch is in it
    np.testing.assert_allclose(
        s_res["powertrain.shaft_torque"], e_res["powertrain.shaft_torque"], rtol=1e-9, atol=1e-9
    )


def test_start_values_of_a_mapped_port_are_in_the_contracts_units(
    tmp_path: Path, unit_fmus: dict[str, Path], fmu_dir: Path
) -> None:
    """accel_pedal 0.6 and shaft_speed 50 rad/s reach the FMU as 60 % and 477.46 rpm: the same
    torque as EvPowertrain's with the same start values."""
    torques = []
    for fmu, contract in (
        (unit_fmus["SupplierPowertrain"], SUPPLIER_MAP),
        (fmu_dir / "EvPowertrain.fmu", "    contract: powertrain"),
    ):
        path = tmp_path / f"{fmu.stem}.yaml"
        path.write_text(
            f"name: alone\nstop_time: 0.5\nfmus:\n  powertrain:\n    fmu: {fmu}\n{contract}\n"
            "    start: {accel_pedal: 0.6, brake_pedal: 0.0, shaft_speed: 50.0}\n"
            "record: {format: csv}\n"
        )
        out = tmp_path / f"out-{fmu.stem}"
        assert main([str(path), "--out", str(out), "--quiet", "--no-plots"]) == 0
        torques.append(results(out)["powertrain.shaft_torque"])
    assert torques[1][-1] > 100.0
    np.testing.assert_allclose(torques[0], torques[1], rtol=1e-12)


def test_the_fmus_own_name_of_a_mapped_variable_is_not_a_scenario_name(
    supplier: Path, capsys
) -> None:
    supplier.write_text(
        supplier.read_text().replace(
            "- powertrain.shaft_torque -> testbed", "- powertrain.output_torque -> testbed"
        )
    )
    err = check_error(supplier, capsys)
    assert (
        "connections[3]: powertrain (SupplierPowertrain) has no variable 'output_torque': the "
        "FMU's 'output_torque' is the contract's 'shaft_torque', and the scenario names it so"
    ) in err


def test_a_contract_variable_in_an_unconvertible_unit_breaks_the_contract(
    supplier: Path, capsys
) -> None:
    text = supplier.read_text()
    supplier.write_text(text.replace("shaft_speed: engine_speed", "shaft_speed: throttle"))
    err = check_error(supplier, capsys)
    assert (
        "fmus.powertrain.contract.map.shaft_speed: powertrain (SupplierPowertrain): the FMU's "
        "'throttle' already stands for 'accel_pedal'"
    ) in err
    supplier.write_text(
        supplier.read_text()
        .replace("shaft_speed: throttle, ", "")
        .replace("accel_pedal: throttle", "accel_pedal: engine_speed")
    )
    err = check_error(supplier, capsys)
    assert (
        "breaks the powertrain contract: 'accel_pedal' (the FMU's 'engine_speed') has unit rpm "
        "(needs 1 or a unit convertible to it: different dimensions: rpm is rad.s-1, 1 is 1)"
    ) in err


def test_limits_on_a_mapped_port_are_in_the_contracts_units(
    supplier: Path, nedc_scenario: Path
) -> None:
    """A shaft-speed limit on powertrain.shaft_speed clamps the same steps whichever unit the
    powertrain takes its speed in."""
    clamps = []
    for path in (supplier, nedc_scenario):
        out = path.parent / f"lim-{path.stem}"
        argv = [str(path), "--out", str(out), "--quiet", "--no-plots", "--set", "stop_time=30"]
        argv += ["--set", "limits.shaft_speed={signals: [powertrain.shaft_speed], max: 20.0}"]
        assert main(argv) in (0, 1)
        clamps.append(json.loads((out / "summary.json").read_text())["limits"])
    sup, ev = (c["powertrain.shaft_speed"] for c in clamps)
    assert ev["clamped_steps"] > 0
    assert sup["clamped_steps"] == ev["clamped_steps"]
    assert sup["first_clamp_s"] == ev["first_clamp_s"]
    assert sup["peak_requested"] == pytest.approx(ev["peak_requested"], rel=1e-9)


# -- SSP ------------------------------------------------------------------------------------------
def test_conversions_and_transformations_survive_export_ssp(echo: Path) -> None:
    """The archive states units (connectors, <ssd:Units>) and the sign flip
    (<ssc:LinearTransformation>), validates against the SSP 1.0 schemas, and runs to the same
    values bit for bit."""
    text = echo.read_text().replace(
        "- src.p_out -> dst.x_in ",
        "- {connect: src.p_out -> dst.x_in, factor: 3.0, offset: 0.25}",
    )
    echo.write_text(text)
    ssp = echo.with_suffix(".ssp")
    assert main(["export-ssp", str(echo), str(ssp)]) == 0
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    units = {u.get("name"): u.find(f"{SSC}BaseUnit").attrib for u in root.iter(f"{SSC}Unit")}
    assert units["rpm"] == {"rad": "1", "s": "-1", "factor": repr(math.pi / 30)}
    assert units["%"] == {"factor": "0.01"}
    lts = {
        (c.get("startConnector"), c.get("endConnector")): c.find(f"{SSC}LinearTransformation")
        for c in root.iter(f"{SSD}Connection")
    }
    assert lts[("n_out", "w_in")] is None  # the unit conversion is the units' business
    assert lts[("n_out", "n_in")].attrib == {"factor": "-1.0", "offset": "0.0"}
    assert lts[("p_out", "x_in")].attrib == {"factor": "3.0", "offset": "0.25"}
    runs = []
    for path in (echo, ssp):
        out = echo.parent / f"out-{path.suffix[1:]}"
        assert main([str(path), "--out", str(out), "--quiet", "--no-plots"]) == 0
        runs.append(results(out))
    assert runs[0].keys() == runs[1].keys()
    for name in runs[0]:
        np.testing.assert_array_equal(runs[1][name], runs[0][name], err_msg=name)
    # one factor and offset, composed at planning: (3.0 * 0.01) * p + 0.25
    x, p = runs[0]["dst.x_echo"], runs[0]["src.p_out"]
    np.testing.assert_array_equal(x[1:], (3.0 * 0.01) * p[1:] + 0.25)


def test_a_mapped_powertrain_survives_export_ssp(supplier: Path) -> None:
    """The SSD speaks the FMU's names (throttle, engine_speed, output_torque) and units; the
    archive keeps the map, and runs to the YAML's metrics bit for bit."""
    ssp = supplier.with_suffix(".ssp")
    assert main(["export-ssp", str(supplier), str(ssp)]) == 0
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    ends = {c.get("endConnector") for c in root.iter(f"{SSD}Connection")}
    starts = {c.get("startConnector") for c in root.iter(f"{SSD}Connection")}
    assert {"throttle", "engine_speed"} <= ends and "output_torque" in starts
    restored = Prepared(load_ssp(ssp)).scenario
    assert (
        restored.fmus["powertrain"].contract == load_scenario(supplier).fmus["powertrain"].contract
    )
    assert restored.connections == load_scenario(supplier).connections
    metrics = []
    for path in (supplier, ssp):
        out = supplier.parent / f"ssp-{path.suffix[1:]}"
        argv = [str(path), "--out", str(out), "--quiet", "--no-plots", "--set", "stop_time=20"]
        assert main(argv) == 0
        metrics.append(json.loads((out / "summary.json").read_text())["metrics"])
    assert metrics[0] == metrics[1]


def test_check_prints_the_ports_and_what_each_connection_does(supplier: Path, capsys) -> None:
    assert main(["check", str(supplier)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "  port: powertrain.accel_pedal -> the FMU's throttle [1 -> %]: 100.0 * value" in out
    assert (
        "  port: powertrain.shaft_torque <- the FMU's output_torque [N.m <- kN.m]: 1000.0 * value"
    ) in out
    assert (
        f"  converted: testbed.dyno_speed -> powertrain.shaft_speed: {30 / math.pi!r} * value"
        in (out)
    )
