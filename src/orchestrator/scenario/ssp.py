"""SSP 1.0 archives as scenario input: ``orchestrate X.ssp`` runs one (formats/ssp.py writes them).

Reading uses fmpy's SSD reader, which validates against the SSP 1.0 schemas. An SSP from another
tool runs too when it is flat (components and connections in the top-level system); the extras
that SSP has no place for come from ``resources/dynobed-scenario.json`` when it is there.

A connection's ``<ssc:LinearTransformation>`` and ``suppressUnitConversion`` are read here (fmpy
0.3.32 looks for the transformation in the wrong namespace); the unit conversion itself follows
from the FMUs' declared units and definitions, as for a YAML scenario (connector units are not
read: ours are the FMU variables'). A unit with a contract (the extras' ``contracts``) gets its
``map:`` back, and its connections and start values the contract's names (ports.py).
"""

from __future__ import annotations

import atexit
import json
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from orchestrator.errors import InputError
from orchestrator.scenario.conversion import IDENTITY, Linear
from orchestrator.scenario.model import (
    ContractRef,
    Scenario,
    apply_overrides,
    load_scenario,
    scenario_from_data,
)
from orchestrator.scenario.ports import Ports, from_ssp_transformation, ports_of
from orchestrator.scenario.yamlsource import Source

__all__ = [
    "load_ssp",
    "load_any",
    "is_ssp",
    "SSD",
    "SSC",
    "SSV",
    "DYNOBED",
    "EXTRAS",
    "CONTRACTS",
    "qname",
]

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
DYNOBED = "urn:dynobed:ssp:1"
EXTRAS = "resources/dynobed-scenario.json"
CONTRACTS = "contracts"  # the extras' key: each unit's ``contract:`` (with its map)

for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("dynobed", DYNOBED)):
    ET.register_namespace(_prefix, _uri)


def qname(ns: str, tag: str) -> str:
    """``{namespace}tag``, as ElementTree names elements."""
    return f"{{{ns}}}{tag}"


def is_ssp(path: Path) -> bool:
    return path.suffix.lower() == ".ssp"


def _value(parameter: Any) -> Any:
    t, v = parameter.type, parameter.value
    if t == "Real":
        return float(v)
    if t in ("Integer", "Enumeration"):
        return int(v)
    if t == "Boolean":
        return v in ("true", "1")
    return v


def _extract(path: Path) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="dynobed-ssp-"))
    atexit.register(shutil.rmtree, folder, True)
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    return folder


def _scenario_data(path: Path, folder: Path) -> dict[str, Any]:
    from fmpy.ssp.ssd import find_components, read_ssd

    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as e:  # fmpy raises plain Exceptions for schema and archive problems
        raise InputError(f"{path}: not a valid SSP 1.0 archive ({e})") from None
    system = ssd.system
    extras_file = folder / EXTRAS
    data: dict[str, Any] = json.loads(extras_file.read_text()) if extras_file.is_file() else {}
    data.setdefault("name", "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in ssd.name))
    data.setdefault("description", system.description or "")
    if "stop_time" not in data or data["stop_time"] is None:
        data["stop_time"] = _stop_time(folder)
    data.setdefault("step", _step(folder))
    contracts = data.pop(CONTRACTS, None) or {}
    data["fmus"] = {c.name: {"fmu": c.source} for c in find_components(system)}
    for name, ref in contracts.items():
        if name in data["fmus"]:
            data["fmus"][name]["contract"] = ref
    for c in system.connections:
        if c.startElement is None or c.endElement is None:
            raise InputError(f"{path}: connections to system connectors are not supported")
    ports = _ports(data, folder)
    data["connections"] = [_connection(c, ports) for c in _connections(folder)]
    _bind_parameters(system, data, folder, ports)
    return data


def _ports(data: dict[str, Any], folder: Path) -> dict[str, Ports]:
    """Each unit's ports (their names and conversions) as the scenario will see them."""
    from orchestrator.fmi.unit import load_description

    out = {}
    for name, spec in data["fmus"].items():
        raw = spec.get("contract")
        try:
            ref = ContractRef.model_validate(raw) if raw is not None else None
        except ValueError:
            ref = None  # the scenario's validation reports it
        out[name] = ports_of(ref, load_description(folder / spec["fmu"]))
    return out


def _connections(folder: Path) -> list[dict[str, Any]]:
    """The top-level system's connections: ends, transformation, suppressUnitConversion."""
    root = ET.parse(folder / "SystemStructure.ssd").getroot()
    out = []
    for c in root.findall(f"{qname(SSD, 'System')}/{qname(SSD, 'Connections')}/*"):
        lt = c.find(qname(SSC, "LinearTransformation"))
        out.append(
            {
                "ends": [c.get(k) for k in ("startElement", "startConnector")]
                + [c.get(k) for k in ("endElement", "endConnector")],
                "lt": None
                if lt is None
                else Linear(float(lt.get("factor", 1.0)), float(lt.get("offset", 0.0))),
                "suppress": c.get("suppressUnitConversion") in ("true", "1"),
            }
        )
    return out


def _connection(c: dict[str, Any], ports: dict[str, Ports]) -> Any:
    """One connection in the scenario's terms: contract names, the factor and offset undone from
    the FMUs' units (ports.from_ssp_transformation)."""
    su, sv, du, dv = c["ends"]
    src, dst = ports.get(su), ports.get(du)
    sv, dv = _port_name(src, sv), _port_name(dst, dv)
    lt: Linear = c["lt"] or IDENTITY
    if src is not None and dst is not None:
        lt = from_ssp_transformation(lt, c["suppress"], src, sv, dst, dv)
    text = f"{su}.{sv} -> {du}.{dv}"
    if lt.is_identity and not c["suppress"]:
        return text
    out: dict[str, Any] = {"connect": text, "factor": lt.factor, "offset": lt.offset}
    if c["suppress"]:
        out["suppress_unit_conversion"] = True
    return out


def _port_name(ports: Ports | None, fmu_name: str) -> str:
    if ports is None:
        return fmu_name
    return ports.hidden(fmu_name) or fmu_name


def _bind_parameters(
    system: Any, data: dict[str, Any], folder: Path, ports: dict[str, Ports]
) -> None:
    """System-level bindings name ``unit.variable``; component-level ones ``variable``. An input
    a contract port stands for gets its start value under the port's name, in its unit."""
    from orchestrator.fmi.unit import load_description

    cycle_param = data.get("cycle_parameter")
    scoped = [("", b) for b in system.parameterBindings]
    scoped += [(f"{c.name}.", b) for c in system.elements for b in c.parameterBindings]
    for prefix, binding in scoped:
        for pset in binding.parameterValues:
            for p in pset.parameters:
                name = prefix + p.name
                unit, _, var = name.partition(".")
                if data.get("cycle") is not None and name == cycle_param:
                    continue  # the orchestrator hands the cycle to the driver itself
                spec = data["fmus"].get(unit)
                if spec is None:
                    continue  # SSP: names that match nothing are ignored
                md = load_description(folder / spec["fmu"])
                causality = next(
                    (v.causality for v in md.modelVariables if v.name == var), "parameter"
                )
                section = "start" if causality == "input" else "parameters"
                value = _value(p)
                port = ports[unit].hidden(var) or var if unit in ports else var
                lin = ports[unit].to_fmu.get(port) if unit in ports else None
                if lin is not None:
                    value = lin.inverse()(float(value))
                spec.setdefault(section, {})[port] = value


def _stop_time(folder: Path) -> float | None:
    root = ET.parse(folder / "SystemStructure.ssd").getroot()
    exp = root.find(qname(SSD, "DefaultExperiment"))
    stop = exp.get("stopTime") if exp is not None else None
    return float(stop) if stop is not None else None


def _step(folder: Path) -> float:
    root = ET.parse(folder / "SystemStructure.ssd").getroot()
    step = root.find(f".//{qname(DYNOBED, 'FixedStep')}")
    return float(step.get("stepSize", 0.001)) if step is not None else 0.001


def load_ssp(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """An SSP archive as a scenario: structure and parameters from the SSD and SSV files."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        folder = _extract(path)
    except zipfile.BadZipFile:
        raise InputError(f"{path}: not a zip archive (an .ssp is one)") from None
    data = _scenario_data(path, folder)
    if overrides:
        apply_overrides(data, overrides)
    return _validated(data, path, folder)


def _validated(data: dict[str, Any], path: Path, folder: Path) -> Scenario:
    return scenario_from_data(data, Source(str(path), data, {}), folder / "SystemStructure.ssd")


def load_any(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """A scenario from YAML or from an SSP archive, by the file's extension."""
    p = Path(path)
    return load_ssp(p, overrides) if is_ssp(p) else load_scenario(p, overrides)
