"""Checks of a scenario against its FMUs' model descriptions, all problems at once."""

from __future__ import annotations

import functools
import math
import zipfile
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from fmpy.model_description import ModelDescription, ModelVariable

from orchestrator.errors import InputError, Problem, did_you_mean
from orchestrator.fmi.unit import (
    FMI_VERSIONS,
    ModuleFiles,
    bundled_modules,
    element_names,
    host_module,
    kind_of,
    load_description,
    missing_binary,
    unit_of,
    unsupported,
)
from orchestrator.scenario.contract import check_contract, check_map, load_contract
from orchestrator.scenario.limits import check_limits
from orchestrator.scenario.model import Connection, ContractRef, Scenario, Signal
from orchestrator.scenario.ports import Ports, connection_map, ports_of
from orchestrator.scenario.tables import Feed, Table, read_tables, value_problem

__all__ = ["check_scenario", "load_descriptions", "stop_time_of", "table_feeds"]


def load_descriptions(
    scenario: Scenario,
) -> tuple[dict[str, ModelDescription], list[Problem]]:
    """Every unit's model description; a problem for each FMU that cannot be used here."""
    descriptions: dict[str, ModelDescription] = {}
    problems: list[Problem] = []
    src = scenario.source
    modules: dict[str, tuple[str, ModuleFiles]] = {}  # module -> (first FMU with it, files)
    for name in scenario.fmus:
        key = ("fmus", name, "fmu")
        if key in scenario.pruned:
            continue  # its problem is already reported
        path = scenario.fmu_path(name)
        message = _unusable(path)
        version = fmi_version(path) if message is None else None
        if version is not None and version not in FMI_VERSIONS:
            message = _NOT_A_VERSION.format(version)
        md = None
        if message is None:
            try:
                md = load_description(path)
            except InputError as e:
                message = str(e)
        if md is not None:
            message = _not_runnable(path, md) or _module_clash(path, modules)
        if message is not None:
            problems.append(src.problem(key, message))
        elif md is not None:
            descriptions[name] = md
    return descriptions, problems


def _unusable(path: Path) -> str | None:
    if path.is_dir():
        return f"{path} is a folder, not an FMU file"
    if not path.is_file():
        hint = " (run `make fmus` to build the project's FMUs)" if "fmus" in path.parts else ""
        return f"FMU file not found: {path}{hint}"
    if not zipfile.is_zipfile(path):
        return f"{path}: not an FMU (an FMU is a zip archive)"
    return None


def fmi_version(path: Path) -> str | None:
    """The fmiVersion attribute of the FMU's model description (read before fmpy parses it)."""
    try:
        with zipfile.ZipFile(path) as z, z.open("modelDescription.xml") as f:
            for _event, root in ElementTree.iterparse(f, events=("start",)):
                return root.get("fmiVersion")
    except (KeyError, OSError, ElementTree.ParseError, zipfile.BadZipFile):
        return None
    return None


_NOT_A_VERSION = "FMI {} FMU; FMI 2.0 or 3.0 is required"


def _not_runnable(path: Path, md: ModelDescription) -> str | None:
    """Why the orchestrator cannot run the FMU at all: its FMI version, no co-simulation, an
    FMI 3 FMU with clocks (they need event mode: docs/fmi3.md), no binary for this platform."""
    if md.fmiVersion not in FMI_VERSIONS:
        return _NOT_A_VERSION.format(md.fmiVersion)
    if md.coSimulation is None:
        other = "scheduled execution" if md.scheduledExecution else "model exchange"
        return f"FMU does not support co-simulation (it is {other} only)"
    clocked = [v.name for v in md.modelVariables if v.type == "Clock" or v.clocks]
    if clocked:
        return (
            f"FMI 3.0 FMU with clocks ({', '.join(clocked[:3])}{' ...' if len(clocked) > 3 else ''}"
            "): clocks need event mode, which the orchestrator does not use"
        )
    return missing_binary(path, md)


def _module_clash(path: Path, seen: dict[str, tuple[str, ModuleFiles]]) -> str | None:
    """Two pythonfmu FMUs (or an FMU and this process) with different code under one name."""
    clashes = []
    for module, files in bundled_modules(path).items():
        if module in seen:
            other, theirs = seen[module]
            if theirs != files and other != str(path) and other != "":
                seen[module] = ("", {})  # one message per module name
                clashes.append(
                    f"Python module {module!r} differs between {other} and {path}: pythonfmu "
                    f"FMUs share one interpreter, so {path.name} would run the code of "
                    f"{Path(other).name}; rename one of them (or rebuild both from the same "
                    "sources)"
                )
            continue
        seen[module] = (str(path), files)
        host = host_module(module)
        if host is not None:
            root, ours = host
            stale = sorted(rel for rel, digest in files.items() if ours.get(rel) != digest)
            if stale:
                seen[module] = ("", {})  # one message per module name
                clashes.append(
                    f"Python module {module!r} bundled in {path} differs from the one this "
                    f"process already runs ({root}; first difference: {stale[0]}): the FMU would "
                    f"run that one; rebuild the FMU (make fmus)"
                )
    return "; ".join(clashes) or None


# The value ranges of the FMI 3 integer types (set at setup only; the loop steps Int32).
_INT_RANGES = {
    "Int8": (-(2**7), 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-(2**15), 2**15 - 1),
    "UInt16": (0, 2**16 - 1), "Int32": (-(2**31), 2**31 - 1), "UInt32": (0, 2**32 - 1),
    "Int64": (-(2**63), 2**63 - 1), "UInt64": (0, 2**64 - 1),
}  # fmt: skip


def _type_ok(var: ModelVariable, value: Any) -> str | None:
    t = kind_of(var)
    if t == "Float32":
        t = "Real"  # any double: fmi3SetFloat32 gets it rounded to single precision
    elif t == "Integer":
        t = "Int32"  # FMI 2 Integer, Enumeration; FMI 3 Int32 (and Enumeration, set as Int64)
    if t in _INT_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            return f"expects an integer, got {value!r}"
        lo, hi = _INT_RANGES[t]
        if not lo <= value <= hi:
            return f"{value} is outside the range of {t} [{lo}, {hi}]"
        return _range_ok(var, float(value))
    if t == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"expects a number (Real), got {value!r}"
        if not math.isfinite(float(value)):
            return f"expects a finite number, got {value!r}"
    elif t == "Boolean":
        if not isinstance(value, bool):
            return f"expects true or false, got {value!r}"
    elif t == "String":
        if not isinstance(value, str):
            return f"expects a string, got {value!r}"
    if t == "Real":
        if var.type == "Float32" and abs(float(value)) > _FLOAT32_MAX:
            return f"{value!r} is outside the range of Float32"
        return _range_ok(var, float(value))
    return None


_FLOAT32_MAX = 3.4028234663852886e38


def _range_ok(var: ModelVariable, value: float) -> str | None:
    lo, hi = _bound(var.min), _bound(var.max)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        shown = f"[{var.min if lo is not None else '-inf'}, {var.max if hi is not None else 'inf'}]"
        return f"{value:g} is outside the declared range {shown}"
    return None


def _bound(b: Any) -> float | None:
    try:
        return None if b is None else float(b)
    except (TypeError, ValueError):
        return None


def stop_time_of(scenario: Scenario, cycle_duration: float | None) -> float | None:
    if scenario.stop_time is not None:
        return scenario.stop_time
    if cycle_duration is not None:
        return scenario.start_time + cycle_duration
    return None


def check_scenario(
    scenario: Scenario,
    descriptions: dict[str, ModelDescription],
    cycle_duration: float | None = None,
    tables: dict[int, Table] | None = None,
) -> list[Problem]:
    """Everything that can be known wrong before a step is taken.

    Parts of the scenario that failed validation (``scenario.pruned``) and units whose FMU could
    not be loaded are left out, so that one mistake gives one message, not a trail of them.
    ``tables`` are the input tables :func:`read_tables` read (read here, with their problems,
    when not given).
    """
    c = _Checker(scenario, descriptions)
    if tables is None:
        tables, problems = read_tables(scenario)
        c.problems += problems
    c.contracts()
    c.values()
    c.tables(tables)
    c.connections()
    c.signals()
    c.timing(cycle_duration)
    if not c.pruned(("limits",)):
        c.problems += check_limits(scenario, functools.partial(c.lookup, brief=True))
    return c.problems


def table_feeds(
    scenario: Scenario, descriptions: dict[str, ModelDescription], tables: dict[int, Table]
) -> list[Feed]:
    """The input tables of a checked scenario as feeds, one per input fed, in listing order."""
    c = _Checker(scenario, descriptions)
    c.tables(tables)
    return c.feeds


class _Checker:
    def __init__(self, scenario: Scenario, descriptions: dict[str, ModelDescription]) -> None:
        self.s = scenario
        self.src = scenario.source
        self.md = descriptions
        self.ports: dict[str, Ports] = {
            name: ports_of(scenario.fmus[name].contract, md) for name, md in descriptions.items()
        }
        self.vars = {name: p.variables for name, p in self.ports.items()}
        self.problems: list[Problem] = []
        self.feeds: list[Feed] = []
        self.table_fed: dict[str, tuple[int, tuple[Any, ...]]] = {}  # input -> (item, key)
        self.unread_units: set[str] = set()  # units of a `unit:` table that did not read

    def add(self, key: tuple[Any, ...], message: str) -> None:
        self.problems.append(self.src.problem(key, message))

    def pruned(self, *keys: tuple[Any, ...]) -> bool:
        return any(k in self.s.pruned for k in keys)

    def lookup(
        self,
        sig: Signal,
        key: tuple[Any, ...],
        causality: str | None = None,
        brief: bool = False,
        loop: bool = True,
    ) -> ModelVariable | None:
        """The variable ``sig`` names; None, with a problem at ``key``, if there is no such unit
        or variable, or (``loop``: a signal of every step, connected, recorded, compared) it is
        one the loop does not step (an FMI 3 type or use: docs/fmi3.md). ``brief``: the
        messages of the limits section (no unit list, no model name, no suggestion)."""
        if sig.unit not in self.s.fmus:
            units = ", ".join(self.s.fmus)
            more = "" if brief else f" (units: {units}){did_you_mean(sig.unit, self.s.fmus)}"
            self.add(key, f"no unit {sig.unit!r}{more}")
            return None
        md = self.md.get(sig.unit)
        label = sig.unit if brief or md is None else f"{sig.unit} ({md.modelName})"
        var = self.variable(sig.unit, sig.var, key, causality, label, hint=not brief)
        if var is not None and md is not None and loop:
            problem = _loop_problem(var, sig.var, md.fmiVersion)
            if problem:
                self.add(key, f"{sig.unit} ({md.modelName}): {problem}")
                return None
        return var

    def variable(
        self,
        unit: str,
        name: str,
        key: tuple[Any, ...],
        causality: str | None = None,
        label: str | None = None,
        hint: bool = True,
    ) -> ModelVariable | None:
        """Variable ``name`` of ``unit``; None, with the problem "LABEL has no variable NAME" at
        ``key`` (and the closest name, of ``causality`` if one is close, as a hint), if it has
        none. None and no problem when the unit's FMU did not load: that one is reported."""
        variables = self.vars.get(unit)
        if variables is None:
            return None
        var = variables.get(name)
        port = self.ports[unit].hidden(name) if var is None else None
        if port is not None:
            self.add(
                key,
                f"{label or unit} has no variable {name!r}: the FMU's {name!r} is the contract's "
                f"{port!r}, and the scenario names it so",
            )
        elif var is None:
            near = ""
            if hint:
                wanted = [n for n, v in variables.items() if causality in (None, v.causality)]
                near = did_you_mean(name, wanted) or did_you_mean(name, variables)
            self.add(key, f"{label or unit} has no variable {name!r}{near}")
        return var

    def contracts(self) -> None:
        """Each unit that declares a contract honours it (contracts/NAME.yaml)."""
        for name, spec in self.s.fmus.items():
            if spec.contract is not None and not self.pruned(("fmus", name, "contract")):
                self.problems += _contract_problems(self.s, name, spec.contract, self.md.get(name))

    def values(self) -> None:
        """``parameters`` and ``start``: existing variables of the right kind, type and range."""
        for name, spec in self.s.fmus.items():
            if name not in self.vars:
                continue
            for section, causality in (("parameters", "parameter"), ("start", "input")):
                for pname, value in getattr(spec, section).items():
                    key: tuple[Any, ...] = ("fmus", name, section, pname)
                    var = self.variable(name, pname, key)
                    if var is None:
                        continue
                    problem = unsupported(var, self.md[name].fmiVersion, "value")
                    if problem:
                        self.add(key, f"{name} ({self.md[name].modelName}): {pname} is {problem}")
                    elif var.causality != causality:
                        self.add(key, f"{pname} is {_a(var.causality)}, not {_a(causality)}")
                    elif msg := _type_ok(var, value):
                        self.add(key, msg)

    def tables(self, tables: dict[int, Table]) -> None:
        """``inputs:``: each column names an input of its unit, fed by nothing else, of a type
        and unit the column can feed (docs/scenarios.md#inputs-from-tables).

        An input a table names is taken as fed even when the table cannot feed it (the file
        does not read, a value is wrong), so that one mistake is one message, not also "input
        not connected"; so are all inputs of a ``unit:`` whose file did not read."""
        if self.pruned(("inputs",)):
            return
        for i, spec in enumerate(self.s.inputs):
            table = tables.get(i)
            shift = self._shift_steps(i, spec.time_shift)
            if spec.unit is not None:
                if table is None:
                    self.unread_units.add(spec.unit)
                    continue  # the file's problem is reported
                targets = self._unit_targets(i, spec.unit, table)
            elif isinstance(spec.to, Signal):  # channel: C, to: UNIT.INPUT
                targets = {spec.channel or "": (spec.to, ("inputs", i, "channel"))}
            else:
                targets = {c: (sig, ("inputs", i, "to", c)) for c, sig in spec.targets().items()}
            for column, (sig, key) in targets.items():
                self._feed(i, table, column, sig, key, shift)

    def _shift_steps(self, i: int, shift: float) -> int:
        k = shift / self.s.step
        if abs(k - round(k)) > 1e-6 * max(1.0, abs(k)):
            self.add(
                ("inputs", i, "time_shift"),
                f"{shift} s is not a whole number of steps of {self.s.step} s",
            )
        return int(round(k))

    def _unit_targets(
        self, i: int, unit: str, table: Table
    ) -> dict[str, tuple[Signal, tuple[Any, ...]]]:
        key: tuple[Any, ...] = ("inputs", i, "unit")
        if unit not in self.s.fmus:
            units = ", ".join(self.s.fmus)
            self.add(key, f"no unit {unit!r} (units: {units}){did_you_mean(unit, self.s.fmus)}")
            return {}
        return {column: (Signal(unit=unit, var=column), key) for column in table.columns}

    def _feed(
        self,
        i: int,
        table: Table | None,
        column: str,
        sig: Signal,
        key: tuple[Any, ...],
        shift: int,
    ) -> None:
        """Column ``column`` of ``table`` (None: the file did not read) into ``sig``; problems
        with the column at ``key``, with the input at ``to`` when the column is a ``channel``."""
        column_key = key
        if key[-1] == "channel":
            key = ("inputs", i, "to")
        var = self.lookup(sig, key, "input")
        if var is None:
            return
        if var.causality != "input":
            self.add(key, f"{sig} is {_a(var.causality)}, not an input")
            return
        signal = str(sig)
        if signal in self.table_fed:
            self.add(key, f"{signal} is already fed by inputs[{self.table_fed[signal][0]}]")
            return
        self.table_fed[signal] = (i, key)
        if table is None:
            return
        col = table.columns.get(column)
        if col is None:
            self.add(column_key, table.unusable.get(column) or _no_column(table, column))
        elif var.type not in ("Real", "Integer", "Enumeration", "Boolean"):
            self.add(key, f"{sig} is a {var.type} input; a table feeds Real, Integer, "
                          "Enumeration and Boolean inputs")  # fmt: skip
        elif col.unit and unit_of(var) and col.unit != unit_of(var):
            self.add(key, f"unit mismatch: {column} in {col.file.name} is in {col.unit}, "
                          f"{sig} in {unit_of(var)}")  # fmt: skip
        elif problem := value_problem(col, var, sig):
            self.add(key, problem)
        else:
            self.feeds.append(Feed(sig, var, col, shift, i))

    def connections(self) -> None:
        fed: dict[str, int] = {}
        for i, conn in enumerate(self.s.connections):
            key: tuple[Any, ...] = ("connections", i)
            a = self.lookup(conn.src, key, "output")
            b = self.lookup(conn.dst, key, "input")
            if a is not None and a.causality != "output":
                self.add(key, f"{conn.src} is {_a(a.causality)}, not an output")
            if b is not None and b.causality != "input":
                self.add(key, f"{conn.dst} is {_a(b.causality)}, not an input")
            if a is not None and b is not None:
                self._compatible(key, conn, a, b)
            dst = str(conn.dst)
            if dst in fed:
                self.add(key, f"{dst} is already fed by connections[{fed[dst]}]")
            else:
                fed[dst] = i
        if not self.pruned(("connections",), ("inputs",)):
            self._inputs(fed)

    def _compatible(
        self, key: tuple[Any, ...], conn: Connection, a: ModelVariable, b: ModelVariable
    ) -> None:
        sa, sb = conn.src, conn.dst
        ta, tb = kind_of(a), kind_of(b)
        if ta != tb:
            self.add(key, f"type mismatch: {sa} is {a.type}, {sb} is {b.type}")
        elif ta == "String":
            self.add(key, "String connections are not supported")
        elif ta != "Real" and (conn.transformed or conn.suppress_unit_conversion):
            self.add(
                key,
                f"{sa} and {sb} are {a.type}: factor, offset and suppress_unit_conversion "
                "apply to Real connections only",
            )
        elif ta == "Real":
            why = connection_map(conn, self.ports[sa.unit], self.ports[sb.unit])
            if isinstance(why, str):
                ua, ub = unit_of(a), unit_of(b)
                more = "" if why == "no definition" else f" ({why})"
                self.add(key, f"unit mismatch: {sa} is in {ua}, {sb} in {ub}{more}")
        else:
            ua, ub = unit_of(a), unit_of(b)
            if ua and ub and ua != ub:
                self.add(key, f"unit mismatch: {sa} is in {ua}, {sb} in {ub}")

    def _inputs(self, fed: dict[str, int]) -> None:
        """Every input is connected or held at a value the scenario states (docs/scenarios.md)."""
        for name, spec in self.s.fmus.items():
            if name not in self.md or self.pruned(("fmus", name, "start")):
                continue
            version = self.md[name].fmiVersion
            for var in self.vars[name].values():
                if var.causality != "input":
                    continue
                if unsupported(var, version, "loop"):
                    continue  # cannot be connected: held at its start value (docs/fmi3.md)
                signal = f"{name}.{var.name}"
                table = self.table_fed.get(signal)
                if table is not None and signal in fed:
                    self.add(
                        table[1],
                        f"{signal} is connected (connections[{fed[signal]}]); an input is fed "
                        "by a connection or by a table, not both",
                    )
                elif table is not None and var.name in spec.start:
                    self.add(
                        ("fmus", name, "start", var.name),
                        f"{signal} is fed from a table (inputs[{table[0]}]); a start value for "
                        "it would be overwritten at every step",
                    )
                elif table is not None or name in self.unread_units:
                    continue
                elif signal in fed and var.name in spec.start:
                    self.add(
                        ("fmus", name, "start", var.name),
                        f"{signal} is connected (connections[{fed[signal]}]); "
                        "a start value for it would be overwritten at every step",
                    )
                elif signal not in fed and var.name not in spec.start:
                    self.add(
                        ("fmus", name),
                        f"input {var.name} is not connected: connect it, or hold it constant "
                        f"with fmus.{name}.start.{var.name} (the FMU's default is {var.start})",
                    )

    def signals(self) -> None:
        """The cycle parameter, the metric signals and the recorded variables."""
        s = self.s
        if s.cycle is not None and not self.pruned(("cycle_parameter",)):
            key: tuple[Any, ...] = ("cycle_parameter",)
            var = self.lookup(s.cycle_parameter, key, loop=False)
            if var is not None and not (var.type == "String" and var.causality == "parameter"):
                self.add(key, f"{s.cycle_parameter} must be a String parameter")
        any_type = ("Real", "Integer", "Enumeration", "Boolean")
        for path, sig in s.metrics.signals():
            real_only = path[0] in ("velocity", "dyno_speed", "torque", "distance")
            self._output(sig, ("metrics", *path), ("Real",) if real_only else any_type)
        if isinstance(s.record.variables, list):
            for i, text in enumerate(s.record.variables):
                key = ("record", "variables", i)
                try:
                    sig = Signal.parse(text)
                except ValueError as e:
                    self.add(key, str(e))
                    continue
                self._output(sig, key, ("Real", "Integer", "Enumeration", "Boolean"))

    def _output(self, sig: Signal, key: tuple[Any, ...], types: tuple[str, ...]) -> None:
        """An output, or an input fed from a table (its replayed values are a column of the
        results too)."""
        var = self.lookup(sig, key, "output")
        if var is None:
            return
        if var.causality != "output" and str(sig) not in self.table_fed:
            self.add(
                key,
                f"{sig} is {_a(var.causality)}; only outputs and inputs fed from tables are "
                "recorded and compared",
            )
        elif kind_of(var) not in types:
            self.add(key, f"{sig} is a {var.type} output; expected {' or '.join(types)}")

    def timing(self, cycle_duration: float | None) -> None:
        s = self.s
        if self.pruned(("step",), ("start_time",), ("stop_time",), ("cycle",)):
            return
        if s.cycle is not None and cycle_duration is None and s.stop_time is None:
            return  # the cycle did not load: its problem is already reported
        stop = stop_time_of(s, cycle_duration)
        if stop is None:
            self.add(("stop_time",), "required when no cycle is given")
            return
        if stop <= s.start_time:
            self.add(("stop_time",), f"{stop} is not after start_time {s.start_time}")
            return
        n = (stop - s.start_time) / s.step
        if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
            self.add(
                ("step",),
                f"step {s.step} s does not divide the run {s.start_time}..{stop} s "
                "into whole steps",
            )
        for name, spec in s.fmus.items():
            if spec.step_multiple > 1 and round(n) % spec.step_multiple:
                self.add(
                    ("fmus", name, "step_multiple"),
                    f"{spec.step_multiple} does not divide the run's {round(n)} steps",
                )
        if self.pruned(("record",), ("record", "interval")):
            return
        k = s.record.interval / s.step
        if abs(k - round(k)) > 1e-6 * max(1.0, k) or round(k) < 1:
            self.add(
                ("record", "interval"),
                f"{s.record.interval} s is not a whole number of steps of {s.step} s",
            )


def _no_column(table: Table, column: str) -> str:
    if table.kind == "csv":
        shown = ", ".join(table.names)
        near = did_you_mean(column, table.names[1:])
        return f"{table.file} has no column {column!r} (columns: {shown}){near}"
    return f"{table.file} has no channel {column!r}{did_you_mean(column, table.names)}"


def _loop_problem(var: ModelVariable, name: str, version: str) -> str | None:
    """Why the value ``name`` (a variable, or an element of an FMI 3 array) is not one the loop
    steps, or None."""
    problem = unsupported(var, version, "loop")
    if problem:
        return f"{var.name} is {problem}"
    if var.shape and name == var.name:
        names = element_names(var)
        return (
            f"{var.name} is an array of {len(names)} values: name one of its elements, "
            f"{names[0]} .. {names[-1]}"
        )
    return None


def _a(word: str) -> str:
    return f"an {word}" if word[:1] in "aeiou" else f"a {word}"


def _contract_problems(
    scenario: Scenario, unit: str, ref: ContractRef, md: ModelDescription | None
) -> list[Problem]:
    key = ("fmus", unit, "contract")
    try:
        contract = load_contract(ref.name)
    except InputError as e:
        return [scenario.source.problem(key, str(e))]
    if md is None:
        return []  # the FMU did not load; that problem is reported already
    src = scenario.source
    head = f"{unit} ({md.modelName})"
    mapping = check_map(contract, md, ref.map)
    problems = [src.problem((*key, "map", k), f"{head}: {msg}") for k, msg in mapping]
    return problems + [
        src.problem(key, f"{head} breaks the {ref.name} contract: {msg}")
        for msg in check_contract(contract, md, ref.map)
    ]
