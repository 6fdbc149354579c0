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
  recording, trace check), so that ``orchestrate X.ssp`` reproduces the run.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ModelVariable

from benchphysics.cycles import is_cycle_file
from orchestrator.fmi.unit import element_names, kind_of, unsupported
from orchestrator.run.runner import Prepared
from orchestrator.scenario.model import Scenario
from orchestrator.scenario.ssp import DYNOBED, EXTRAS, SSC, SSD, SSV, qname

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


def _connector(parent: ET.Element, name: str, kind: str, v: ModelVariable) -> None:
    c = ET.SubElement(parent, qname(SSD, "Connector"), name=name, kind=kind)
    ssp_type = _ssp_type(v)
    if ssp_type == "Enumeration":  # SSP requires the enumeration's name
        declared = v.declaredType.name if v.declaredType is not None else None
        ET.SubElement(c, qname(SSC, ssp_type), name=declared or v.name)
    else:
        ET.SubElement(c, qname(SSC, ssp_type))


def _component(parent: ET.Element, unit: str, source: str, md: ModelDescription, fed: set) -> None:
    comp = ET.SubElement(parent, qname(SSD, "Component"), name=unit, type=FMU_TYPE, source=source)
    conns = ET.SubElement(comp, qname(SSD, "Connectors"))
    for v in md.modelVariables:
        if kind_of(v) == "String" or unsupported(v, md.fmiVersion, "loop"):
            continue  # not connectable (FMI 3: a type the loop does not step, docs/fmi3.md)
        if v.causality == "output" or (v.causality == "input" and v.name in fed):
            for name in element_names(v):  # an FMI 3 array output: a connector per element
                _connector(conns, name, v.causality, v)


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


def _parameter_set(prep: Prepared, cycle_value: str | None) -> bytes:
    s = prep.scenario
    root = ET.Element(qname(SSV, "ParameterSet"), version="1.0", name="parameters")
    params = ET.SubElement(root, qname(SSV, "Parameters"))
    values: dict[str, Any] = {}
    for unit, spec in s.fmus.items():
        values.update({f"{unit}.{k}": v for k, v in spec.parameters.items()})
        values.update({f"{unit}.{k}": v for k, v in spec.start.items()})
    if cycle_value is not None:
        values[str(s.cycle_parameter)] = cycle_value
    for name, value in values.items():
        unit, var = name.split(".", 1)
        mv = next(v for v in prep.descriptions[unit].modelVariables if v.name == var)
        _ssv_value(ET.SubElement(params, qname(SSV, "Parameter"), name=name), value, _ssp_type(mv))
    return ET.tostring(root, xml_declaration=True, encoding="UTF-8")


def _ssd(prep: Prepared, fmus: dict[str, str]) -> bytes:
    s = prep.scenario
    root = ET.Element(qname(SSD, "SystemStructureDescription"), version="1.0", name=s.name)
    system = ET.SubElement(root, qname(SSD, "System"), name=s.name, description=s.description)
    bindings = ET.SubElement(system, qname(SSD, "ParameterBindings"))
    ET.SubElement(bindings, qname(SSD, "ParameterBinding"), source=PARAMETERS)
    elements = ET.SubElement(system, qname(SSD, "Elements"))
    for unit in s.fmus:
        fed = {c.dst.var for c in s.connections if c.dst.unit == unit}
        _component(elements, unit, fmus[unit], prep.descriptions[unit], fed)
    conns = ET.SubElement(system, qname(SSD, "Connections"))
    for c in s.connections:
        ET.SubElement(
            conns,
            qname(SSD, "Connection"),
            startElement=c.src.unit,
            startConnector=c.src.var,
            endElement=c.dst.unit,
            endConnector=c.dst.var,
        )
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


def _extras(s: Scenario, cycle: str | None) -> bytes:
    data = s.model_dump(mode="json")
    data = {k: v for k, v in data.items() if k not in ("fmus", "connections")}
    data["cycle"] = cycle
    return (json.dumps(data, indent=2) + "\n").encode()


def export_ssp(scenario: Scenario, out: Path) -> Path:
    """Check the scenario and write it with its FMUs and parameter values as an SSP archive."""
    prep = Prepared(scenario)
    fmus = _fmu_names(scenario)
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
        z.writestr("SystemStructure.ssd", _ssd(prep, fmus))
        z.writestr(PARAMETERS, _parameter_set(prep, cycle_value))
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


