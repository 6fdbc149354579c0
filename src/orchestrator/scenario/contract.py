"""Contracts: the variables an FMU must offer to fill a slot of the bench, read from package data.

``contracts/NAME.yaml`` lists each variable with causality, type, unit and meaning, and defines
its units; a scenario unit that declares ``contract: NAME`` (or ``contract: {name: NAME, map:
{...}}``, its own names for the contract's) is checked against it by ``orchestrate check`` and
``orchestrate run`` (every problem at once), and ``docs/contract.md`` is generated from it. A
contract variable may be in another unit of the same dimension, which the FMU defines: the
scenario then sees it in the contract's unit (scenario/ports.py converts).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import yaml
from fmpy.model_description import ModelDescription

from orchestrator.errors import InputError, did_you_mean
from orchestrator.fmi.unit import kind_of, unit_of, unsupported, variables_of
from orchestrator.scenario.conversion import UnitDef, convert, definitions_of, unit_def

__all__ = [
    "Contract",
    "ContractVariable",
    "load_contract",
    "contract_names",
    "check_contract",
    "check_map",
]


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
    units: Mapping[str, UnitDef] = field(default_factory=dict)

    def variable(self, name: str) -> ContractVariable | None:
        return next((v for v in self.variables if v.name == name), None)


def contract_names() -> list[str]:
    folder = resources.files("orchestrator.scenario") / "contracts"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


@functools.cache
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
        units={u: unit_def(u, base or {}) for u, base in (data.get("units") or {}).items()},
    )


def check_map(contract: Contract, md: ModelDescription, mapping: Mapping[str, str]) -> list[
    tuple[str, str]
]:
    """What is wrong with a unit's ``map`` (contract name -> the FMU's name), as (the map's key,
    message): a key that is no contract variable, a name the FMU does not have, one FMU variable
    for two contract variables, a contract name the FMU uses for another variable."""
    variables = variables_of(md)
    out = []
    taken: dict[str, str] = {}
    for cname, fname in mapping.items():
        if contract.variable(cname) is None:
            names = [v.name for v in contract.variables]
            out.append((cname, f"{cname!r} is not a variable of the {contract.name} contract "
                        f"({', '.join(names)}){did_you_mean(cname, names)}"))  # fmt: skip
        elif fname not in variables:
            out.append((cname, f"the FMU has no variable {fname!r}"
                        f"{did_you_mean(fname, variables)}"))  # fmt: skip
        elif fname in taken:
            out.append((cname, f"the FMU's {fname!r} already stands for {taken[fname]!r}"))
        elif cname != fname and cname in variables and cname not in mapping.values():
            out.append((cname, f"the FMU has a variable {cname!r} of its own: the contract's "
                        f"{cname!r} cannot name its {fname!r} (map both, or neither)"))  # fmt: skip
        else:
            taken[fname] = cname
    return out


def check_contract(
    contract: Contract, md: ModelDescription, mapping: Mapping[str, str] | None = None
) -> list[str]:
    """What the FMU lacks or has wrong against the contract, one readable line each; ``mapping``
    names the FMU's variable for a contract variable it calls otherwise (entries that
    :func:`check_map` refuses are left to its messages)."""
    model = md.modelName
    if md.fmiVersion not in contract.fmi_versions:
        return [
            f"{model} is FMI {md.fmiVersion}; the {contract.name} contract needs FMI "
            f"{' or '.join(contract.fmi_versions)}"
        ]
    if contract.interface == "CoSimulation" and md.coSimulation is None:
        return [f"{model} does not support co-simulation; the {contract.name} contract needs it"]
    mapping = mapping or {}
    bad = {k for k, _ in check_map(contract, md, mapping)}
    variables = variables_of(md)
    defs = definitions_of(md)
    out = []
    for cv in contract.variables:
        if cv.name in bad:
            continue
        fname = mapping.get(cv.name, cv.name)
        label = repr(cv.name) if fname == cv.name else f"{cv.name!r} (the FMU's {fname!r})"
        want = f"{cv.causality} {cv.type} [{cv.unit}]: {cv.meaning}"
        var = variables.get(fname)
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
        if unit is None:
            wrong.append(f"unit none declared (needs {cv.unit})")
        elif isinstance(why := convert(unit, defs, cv.unit, contract.units), str):
            if why == "no definition":
                why = f"which {model} does not define in its UnitDefinitions"
            wrong.append(f"unit {unit} (needs {cv.unit} or a unit convertible to it: {why})")
        if wrong:
            out.append(f"{label} has " + ", ".join(wrong))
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
