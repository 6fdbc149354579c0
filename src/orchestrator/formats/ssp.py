"""SSP 1.0 (System Structure and Parameterization): export a scenario (scenario/ssp.py reads one).

An exported archive holds

* ``SystemStructure.ssd``: one component per unit (``resources/<FMU file>``), its connected
  inputs and all its outputs as connectors, the scenario's connections, the start and stop time
  (``DefaultExperiment``; the fixed step in an annotation, SSP 1.0 has no field for it);
* ``resources/parameters.ssv``: a parameter set bound at system level, names ``unit.variable``:
  every parameter the scenario sets, the start values of unconnected inputs, and the driver's
  ``cycle_file`` (the built-in cycle's name, or ``resources/<cycle>.csv`` shipped in the archive:
  a path relative to the archive's root, which ``orchestrate`` resolves; another master needs
  to run from the extracted archive for that case);
* the FMUs, and ``resources/dynobed-scenario.json``: what SSP has no place for (metrics,
  recording, trace check, each unit's ``contract:`` with its ``map:``), so that ``orchestrate
  X.ssp`` reproduces the run.

Units and transformations (docs/ssp.md): each Real connector names its FMU variable's unit, and
the SSD's ``<ssd:Units>`` defines every such unit the FMU defines (base-unit exponents, factor,
offset), so that an SSP master converts between units as SSP 1.0 says it does; a connection's own
factor and offset are its ``<ssc:LinearTransformation>``, applied after that conversion, and
``suppress_unit_conversion`` is ``suppressUnitConversion``. Everything in the SSD is in the FMUs'
own names and units: a contract port's connections name the FMU's variable, and a transformation
into a port whose unit the FMU converts is restated in the FMU's unit (ports.ssp_transformation).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ModelVariable

from benchphysics.cycles import is_cycle_file
from orchestrator.errors import InputError
from orchestrator.fmi.unit import element_names, kind_of, unit_of, unsupported
from orchestrator.run.runner import Prepared
from orchestrator.scenario.conversion import BASE_UNITS, UnitDef, definitions_of
from orchestrator.scenario.model import Scenario
from orchestrator.scenario.ports import Ports, ports_of, ssp_transformation
from orchestrator.scenario.ssp import CONTRACTS, DYNOBED, EXTRAS, SSC, SSD, SSV, qname

__all__ = ["export_ssp"]

PARAMETERS = "resources/parameters.ssv"
FMU_TYPE = "application/x-fmu-sharedlibrary"


def _fmu_names(scenario: Scenario) -> dict[str, str]:
    """Archive path of each unit's FMU: one copy per FMU file, names kept where unique."""
    by_path: dict[Path, str] = {}
    names: dict[str, str] = {}
    for unit in scenario.fmus:
        path = scenario.fmu_path(unit)
        if path not in by_path:
            base = path.name if path.name not in by_path.values() else f"{unit}_{path.name}"
            by_path[path] = base
        names[unit] = f"resources/{by_path[path]}"
    return names


def _connector(
    parent: ET.Element, name: str, kind: str, v: ModelVariable, units: dict[str, UnitDef]
) -> None:
    c = ET.SubElement(parent, qname(SSD, "Connector"), name=name, kind=kind)
    ssp_type = _ssp_type(v)
    if ssp_type == "Enumeration":  # SSP requires the enumeration's name
        declared = v.declaredType.name if v.declaredType is not None else None
        ET.SubElement(c, qname(SSC, ssp_type), name=declared or v.name)
        return
    unit = unit_of(v) if ssp_type == "Real" else None
    attrs = {"unit": unit} if unit is not None and unit in units else {}
    ET.SubElement(c, qname(SSC, ssp_type), attrs)


def _component(
    parent: ET.Element, unit: str, source: str, md: ModelDescription, fed: set, units: dict
) -> None:
    comp = ET.SubElement(parent, qname(SSD, "Component"), name=unit, type=FMU_TYPE, source=source)
    conns = ET.SubElement(comp, qname(SSD, "Connectors"))
    for v in md.modelVariables:
        if kind_of(v) == "String" or unsupported(v, md.fmiVersion, "loop"):
            continue  # not connectable (FMI 3: a type the loop does not step, docs/fmi3.md)
        if v.causality == "output" or (v.causality == "input" and v.name in fed):
            for name in element_names(v):  # an FMI 3 array output: a connector per element
                _connector(conns, name, v.causality, v, units)


def _units(parent: ET.Element, used: dict[str, UnitDef]) -> None:
    """``<ssd:Units>``: the definitions the Real connectors' units refer to."""
    if not used:
        return
    units = ET.SubElement(parent, qname(SSD, "Units"))
    for name, d in used.items():
        attrs = {b: str(e) for b, e in zip(BASE_UNITS, d.exponents) if e}
        if d.factor != 1.0:
            attrs["factor"] = repr(d.factor)
        if d.offset != 0.0:
            attrs["offset"] = repr(d.offset)
        u = ET.SubElement(units, qname(SSC, "Unit"), name=name)
        ET.SubElement(u, qname(SSC, "BaseUnit"), attrs)


def _ssp_type(v: ModelVariable) -> str:
    """SSP 1.0's type of a variable (Real, Integer, Boolean, String, Enumeration): an FMI 3
    Float32/64 is a Real, an FMI 3 integer type an Integer (docs/fmi3.md)."""
    if v.type == "Enumeration":
        return "Enumeration"
    kind = kind_of(v)
    if kind.startswith("Float"):
        return "Real"
    return "Integer" if "Int" in kind else kind


def _ssv_value(param: ET.Element, value: Any, fmi_type: str) -> None:
    if fmi_type == "Boolean":
        text = "true" if value else "false"
    elif fmi_type == "Real":
        text = repr(float(value))
    else:
        text = str(value)
    tag = qname(SSV, "Integer" if fmi_type == "Enumeration" else fmi_type)
    ET.SubElement(param, tag, value=text)


def _parameter_set(prep: Prepared, ports: dict[str, Ports], cycle_value: str | None) -> bytes:
    s = prep.scenario
    root = ET.Element(qname(SSV, "ParameterSet"), version="1.0", name="parameters")
    params = ET.SubElement(root, qname(SSV, "Parameters"))
    values: dict[str, Any] = {}
    for unit, spec in s.fmus.items():
        values.update({f"{unit}.{k}": v for k, v in spec.parameters.items()})
        start = ports[unit].fmu_values(spec.start)  # the FMU's names and units
        values.update({f"{unit}.{k}": v for k, v in start.items()})
    if cycle_value is not None:
        values[str(s.cycle_parameter)] = cycle_value
    for name, value in values.items():
        unit, var = name.split(".", 1)
        mv = next(v for v in prep.descriptions[unit].modelVariables if v.name == var)
        _ssv_value(ET.SubElement(params, qname(SSV, "Parameter"), name=name), value, _ssp_type(mv))
    return ET.tostring(root, xml_declaration=True, encoding="UTF-8")


def _ssd(prep: Prepared, ports: dict[str, Ports], fmus: dict[str, str]) -> bytes:
    s = prep.scenario
    root = ET.Element(qname(SSD, "SystemStructureDescription"), version="1.0", name=s.name)
    system = ET.SubElement(root, qname(SSD, "System"), name=s.name, description=s.description)
    bindings = ET.SubElement(system, qname(SSD, "ParameterBindings"))
    ET.SubElement(bindings, qname(SSD, "ParameterBinding"), source=PARAMETERS)
    elements = ET.SubElement(system, qname(SSD, "Elements"))
    used: dict[str, UnitDef] = {}  # unit -> definition, for <ssd:Units>
    for unit in s.fmus:
        md = prep.descriptions[unit]
        defs = definitions_of(md)
        for v in md.modelVariables:
            u = unit_of(v) if v.type == "Real" else None
            if u is not None and u in defs:
                used.setdefault(u, defs[u])
        fed = {fmu_name(ports[unit], c.dst.var) for c in s.connections if c.dst.unit == unit}
        _component(elements, unit, fmus[unit], md, fed, used)
    conns = ET.SubElement(system, qname(SSD, "Connections"))
    for c in s.connections:
        src, dst = ports[c.src.unit], ports[c.dst.unit]
        attrs = {
            "startElement": c.src.unit,
            "startConnector": fmu_name(src, c.src.var),
            "endElement": c.dst.unit,
            "endConnector": fmu_name(dst, c.dst.var),
        }
        if c.suppress_unit_conversion:
            attrs["suppressUnitConversion"] = "true"
        conn = ET.SubElement(conns, qname(SSD, "Connection"), attrs)
        lt = ssp_transformation(c, src, dst)
        if c.suppress_unit_conversion or not lt.is_identity:
            ET.SubElement(
                conn,
                qname(SSC, "LinearTransformation"),
                factor=repr(lt.factor),
                offset=repr(lt.offset),
            )
    _units(root, used)
    exp = ET.SubElement(
        root,
        qname(SSD, "DefaultExperiment"),
        startTime=repr(s.start_time),
        stopTime=repr(prep.stop_time),
    )
    notes = ET.SubElement(exp, qname(SSD, "Annotations"))
    note = ET.SubElement(notes, qname(SSC, "Annotation"), type="org.dynobed.fixedstep")
    ET.SubElement(note, qname(DYNOBED, "FixedStep"), stepSize=repr(s.step))
    return ET.tostring(root, xml_declaration=True, encoding="UTF-8")


def fmu_name(ports: Ports, name: str) -> str:
    """The FMU's own name of the scenario's variable ``name``."""
    return ports.fmu_names.get(name, name)


def _extras(s: Scenario, cycle: str | None) -> bytes:
    data = s.model_dump(mode="json")
    data = {k: v for k, v in data.items() if k not in ("fmus", "connections")}
    data["cycle"] = cycle
    data[CONTRACTS] = {
        unit: spec.contract.model_dump(mode="json")
        for unit, spec in s.fmus.items()
        if spec.contract is not None
    }
    return (json.dumps(data, indent=2) + "\n").encode()


def export_ssp(scenario: Scenario, out: Path) -> Path:
    """Check the scenario and write it with its FMUs and parameter values as an SSP archive.

    Raises InputError for a scenario with input tables (``inputs:``), which SSP 1.0 has no
    element for; exported as extras, their files would be left behind."""
    prep = Prepared(scenario)
    if scenario.inputs:
        raise InputError(
            "inputs: (inputs fed from tables) cannot be exported to SSP: SSP 1.0 has no element "
            "for them; export the scenario without them"
        )
    fmus = _fmu_names(scenario)
    ports = {u: ports_of(spec.contract, prep.descriptions[u]) for u, spec in scenario.fmus.items()}
    cycle_value: str | None = None
    cycle_csv: tuple[str, str] | None = None
    if scenario.cycle is not None:
        if is_cycle_file(scenario.cycle):
            name = f"resources/{Path(scenario.cycle).name}"
            cycle_csv = (name, scenario.resolve(scenario.cycle).read_text())
            cycle_value = name
        else:
            cycle_value = scenario.cycle
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(prep, ports, fmus))
        z.writestr(PARAMETERS, _parameter_set(prep, ports, cycle_value))
        z.writestr(EXTRAS, _extras(scenario, cycle_value))
        if cycle_csv:
            z.writestr(*cycle_csv)
        written: set[str] = set()
        for unit, arcname in fmus.items():
            if arcname not in written:
                z.write(scenario.fmu_path(unit), arcname)
                written.add(arcname)
    tmp.replace(out)
    return out


