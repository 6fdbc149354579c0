"""Contracts: the variables an FMU must offer to fill a slot of the bench, read from package data.

``contracts/NAME.yaml`` lists each variable with causality, type, unit and meaning; a scenario
unit that declares ``contract: NAME`` is checked against it by ``orchestrate check`` and
``orchestrate run`` (every problem at once), and ``docs/contract.md`` is generated from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Any

import yaml
from fmpy.model_description import ModelDescription

from orchestrator.errors import InputError
from orchestrator.fmi.unit import kind_of, unit_of, unsupported, variables_of

__all__ = ["Contract", "ContractVariable", "load_contract", "contract_names", "check_contract"]


@dataclass(frozen=True)
class ContractVariable:
    name: str
    causality: str
    type: str
    unit: str
    meaning: str


@dataclass(frozen=True)
class Contract:
    name: str
    description: str
    fmi_versions: tuple[str, ...]  # an FMU of any of these fills the slot
    interface: str
    variables: tuple[ContractVariable, ...]


def contract_names() -> list[str]:
    folder = resources.files("orchestrator.scenario") / "contracts"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_contract(name: str) -> Contract:
    names = contract_names()
    if name not in names:
        raise InputError(f"no contract {name!r} (contracts: {', '.join(names)})")
    text = (resources.files("orchestrator.scenario") / "contracts" / f"{name}.yaml").read_text()
    data: dict[str, Any] = yaml.safe_load(text)
    return Contract(
        name=data["name"],
        description=data["description"],
        fmi_versions=tuple(str(v) for v in data["fmi_versions"]),
        interface=data["interface"],
        variables=tuple(ContractVariable(**v) for v in data["variables"]),
    )


def check_contract(contract: Contract, md: ModelDescription) -> list[str]:
    """What the FMU lacks or has wrong against the contract, one readable line each."""
    model = md.modelName
    if md.fmiVersion not in contract.fmi_versions:
        return [
            f"{model} is FMI {md.fmiVersion}; the {contract.name} contract needs FMI "
            f"{' or '.join(contract.fmi_versions)}"
        ]
    if contract.interface == "CoSimulation" and md.coSimulation is None:
        return [f"{model} does not support co-simulation; the {contract.name} contract needs it"]
    variables = variables_of(md)
    out = []
    for cv in contract.variables:
        want = f"{cv.causality} {cv.type} [{cv.unit}]: {cv.meaning}"
        var = variables.get(cv.name)
        if var is None:
            out.append(f"missing {cv.name!r}, needs {want}")
            continue
        wrong = []
        if var.causality != cv.causality:
            wrong.append(f"causality {var.causality} (needs {cv.causality})")
        if kind_of(var) != cv.type:  # FMI 3 Float64 is a Real, Int32 an Integer
            wrong.append(f"type {var.type} (needs {cv.type})")
        elif problem := unsupported(var, md.fmiVersion, "loop"):
            wrong.append(f"a variable that {problem}")
        unit = unit_of(var)
        if unit != cv.unit:
            wrong.append(f"unit {unit or 'none declared'} (needs {cv.unit})")
        if wrong:
            out.append(f"{cv.name!r} has " + ", ".join(wrong))
    return out


def contract_markdown(contract: Contract) -> str:
    """The contract as the table in docs/contract.md."""
    lines = [
        f"### `{contract.name}`",
        "",
        contract.description,
        "",
        f"FMI {' or '.join(contract.fmi_versions)}, {contract.interface}.",
        "",
        "| name | causality | type | unit | meaning |",
        "|---|---|---|---|---|",
    ]
    for v in contract.variables:
        lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit} | {v.meaning} |")
    return "\n".join(lines) + "\n"
