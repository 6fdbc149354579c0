"""A unit's variables as the scenario names them, and what a connection does to a value.

A unit in a contract slot is seen through its contract: each contract variable is a **port**
named by the contract and in the contract's unit, whatever the FMU calls it (``contract: {name:
powertrain, map: {shaft_speed: engine_speed}}``) and whichever unit of the same dimension it
declares (rpm for rad/s). Connections, ``start:`` values, metrics, limits and records all use
the port's name and unit, so swapping a powertrain is its ``fmu:`` line and its ``map:``, and the
results of every powertrain read alike (docs/contract.md). The FMU's own name of a mapped
variable is not a name in the scenario. Every other variable is seen as the FMU declares it.

The conversion of a port (contract unit <-> FMU unit) is applied by the stepping kernel: into an
input as part of its connection's map, out of an output right after ``fmi2GetReal``, so that the
output buffer, the recorders and the metrics hold contract units (cosim/system.py plans both).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import attrs
from fmpy.model_description import ModelDescription, ModelVariable

from orchestrator.fmi.unit import unit_of, variables_of
from orchestrator.scenario.contract import check_map, load_contract
from orchestrator.scenario.conversion import IDENTITY, Linear, UnitDef, convert, definitions_of
from orchestrator.scenario.model import Connection, ContractRef

__all__ = [
    "Ports",
    "ports_of",
    "connection_map",
    "ssp_transformation",
    "from_ssp_transformation",
]


@dataclass(frozen=True)
class Ports:
    """One unit's variables by the names the scenario uses."""

    variables: dict[str, ModelVariable]  # scenario name -> variable (a port: a renamed copy)
    units: Mapping[str, UnitDef]  # the definitions the variables' units resolve against
    fmu_names: dict[str, str] = field(default_factory=dict)  # port -> the FMU's name
    to_fmu: dict[str, Linear] = field(default_factory=dict)  # input port: its value -> FMU's
    from_fmu: dict[str, Linear] = field(default_factory=dict)  # output port: FMU's -> its value

    def hidden(self, fmu_name: str) -> str | None:
        """The port that stands for the FMU's variable ``fmu_name`` under another name."""
        return next((p for p, f in self.fmu_names.items() if f == fmu_name and p != f), None)

    def fmu_values(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """``parameters:`` or ``start:`` values by the FMU's own names, in its own units."""
        out = {}
        for name, value in values.items():
            lin = self.to_fmu.get(name)
            out[self.fmu_names.get(name, name)] = value if lin is None else lin(float(value))
        return out


def ports_of(ref: ContractRef | None, md: ModelDescription) -> Ports:
    """The scenario's view of one unit, which honours the contract ``ref`` (a unit's
    ``contract:``, or None). Map entries that the contract check refuses, and contract variables
    the FMU lacks or cannot convert, are left as the FMU has them (their problems are reported
    by check.py)."""
    variables = variables_of(md)
    defs = definitions_of(md)
    if ref is None:
        return Ports(variables, defs)
    try:
        contract = load_contract(ref.name)
    except Exception:  # an unknown contract: reported by the contract check
        return Ports(variables, defs)
    mapping = dict(ref.map)
    for key, _ in check_map(contract, md, mapping):
        mapping.pop(key, None)
    renamed: dict[str, ModelVariable] = {}  # FMU name -> port
    fmu_names: dict[str, str] = {}
    to_fmu: dict[str, Linear] = {}
    from_fmu: dict[str, Linear] = {}
    for cv in contract.variables:
        fname = mapping.get(cv.name, cv.name)
        var = variables.get(fname)
        if var is None:
            continue
        theirs = convert(unit_of(var), defs, cv.unit, contract.units)  # FMU -> contract
        if isinstance(theirs, str):
            continue  # the contract check reports it; the variable stays as it is
        if fname == cv.name and theirs.is_identity:
            continue
        renamed[fname] = _port(var, cv.name, cv.unit, theirs)
        fmu_names[cv.name] = fname
        if theirs.is_identity:
            pass
        elif var.causality == "output":
            from_fmu[cv.name] = theirs
        else:
            ours = convert(cv.unit, contract.units, unit_of(var), defs)  # contract -> FMU
            assert isinstance(ours, Linear)
            to_fmu[cv.name] = ours
    units = {**contract.units, **defs}  # the ports' units are the contract's (or the FMU's own)
    if not renamed:
        return Ports(variables, units)
    view = {}
    for name, var in variables.items():
        port = renamed.get(name)
        if port is not None:
            view[port.name] = port
        elif name not in fmu_names:  # a contract name is not also the FMU's for another one
            view[name] = var
    return Ports(view, units, fmu_names, to_fmu, from_fmu)


def _port(var: ModelVariable, name: str, unit: str, to_contract: Linear) -> ModelVariable:
    """The FMU's variable as the contract's: its name, its unit, start and range converted."""
    lo, hi = (_in(to_contract, b) for b in (var.min, var.max))
    if to_contract.factor < 0:
        lo, hi = hi, lo
    start = _in(to_contract, var.start) if var.type == "Real" else var.start
    return attrs.evolve(
        var, name=name, unit=unit, declaredType=None, displayUnit=None, min=lo, max=hi, start=start
    )


def _in(lin: Linear, value: Any) -> Any:
    if value is None or lin.is_identity:
        return value
    try:
        return repr(lin(float(value)))
    except (TypeError, ValueError):
        return value


def connection_map(conn: Connection, src: Ports, dst: Ports) -> Linear | str:
    """What the connection does to a Real value on its way from the source's output buffer to
    the destination FMU: the unit conversion (source unit -> destination port's unit, unless
    suppressed), the connection's own factor and offset, then the port's conversion into the
    FMU's unit; composed into one map. A string says why the units do not convert."""
    a, b = src.variables[conn.src.var], dst.variables[conn.dst.var]
    units = IDENTITY
    if not conn.suppress_unit_conversion:
        found = convert(unit_of(a), src.units, unit_of(b), dst.units)
        if isinstance(found, str):
            return found
        units = found
    own = Linear(conn.factor, conn.offset)
    return units.then(own).then(dst.to_fmu.get(conn.dst.var, IDENTITY))


def ssp_transformation(conn: Connection, src: Ports, dst: Ports) -> Linear:
    """The connection's factor and offset as an SSP 1.0 ``LinearTransformation`` between the
    FMUs' own variables (SSP applies it after converting the source to the target connector's
    unit, which for a contract port is the FMU's, not the contract's), so that a master that
    does what SSP says computes what :func:`connection_map` does. With
    ``suppress_unit_conversion`` the ports' conversions are folded into it."""
    own = Linear(conn.factor, conn.offset)
    to_d = dst.to_fmu.get(conn.dst.var, IDENTITY)
    if conn.suppress_unit_conversion:
        return src.from_fmu.get(conn.src.var, IDENTITY).then(own).then(to_d)
    if to_d.is_identity:
        return own
    # to_d(f y + o) = f to_d(y) + (to_d.factor o + to_d.offset (1 - f))
    return Linear(own.factor, to_d.factor * own.offset + to_d.offset * (1.0 - own.factor))


def from_ssp_transformation(
    lt: Linear, suppress: bool, src: Ports, src_var: str, dst: Ports, dst_var: str
) -> Linear:
    """:func:`ssp_transformation` undone: the factor and offset of a scenario's connection
    (between ports) from an SSP one (between the FMUs' variables). Exact where no contract port
    converts, otherwise within rounding."""
    to_d = dst.to_fmu.get(dst_var, IDENTITY)
    if suppress:
        return src.from_fmu.get(src_var, IDENTITY).inverse().then(lt).then(to_d.inverse())
    if to_d.is_identity:
        return lt
    return Linear(lt.factor, (lt.offset - to_d.offset * (1.0 - lt.factor)) / to_d.factor)
