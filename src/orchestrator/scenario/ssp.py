"""SSP 1.0 archives as scenario input: ``orchestrate X.ssp`` runs one (formats/ssp.py writes them).

Reading uses fmpy's SSD reader, which validates against the SSP 1.0 schemas. An SSP from another
tool runs too when it is flat (components and connections in the top-level system); the extras
that SSP has no place for come from ``resources/dynobed-scenario.json`` when it is there.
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
from orchestrator.scenario.model import (
    Scenario,
    apply_overrides,
    load_scenario,
    scenario_from_data,
)
from orchestrator.scenario.yamlsource import Source

__all__ = ["load_ssp", "load_any", "is_ssp", "SSD", "SSC", "SSV", "DYNOBED", "EXTRAS", "qname"]

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
DYNOBED = "urn:dynobed:ssp:1"
EXTRAS = "resources/dynobed-scenario.json"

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
    data["fmus"] = {c.name: {"fmu": c.source} for c in find_components(system)}
    for c in system.connections:
        if c.startElement is None or c.endElement is None:
            raise InputError(f"{path}: connections to system connectors are not supported")
    data["connections"] = [
        f"{c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        for c in system.connections
    ]
    _bind_parameters(system, data, folder)
    return data


def _bind_parameters(system: Any, data: dict[str, Any], folder: Path) -> None:
    """System-level bindings name ``unit.variable``; component-level ones ``variable``."""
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
                spec.setdefault(section, {})[var] = _value(p)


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
