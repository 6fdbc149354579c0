"""The scenario model: one typed description of a run, loaded and validated in one place.

Structural checks (keys, types, connection syntax) happen here against the YAML; checks that need
the FMUs (variables, causality, units) happen in :mod:`orchestrator.scenario.check`. Both report
every problem of a file at once, each with its file, line and key path.
"""

from __future__ import annotations

import itertools
import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_serializer,
    model_validator,
)

from orchestrator.errors import Problem, ScenarioError, closest, did_you_mean
from orchestrator.scenario.yamlsource import KeyPath, Source, load_yaml

__all__ = [
    "Scenario",
    "UnitSpec",
    "Connection",
    "ContractRef",
    "Signal",
    "TableInputSpec",
    "RealtimeSpec",
    "LimitSpec",
    "LimitsSpec",
    "SweepSpec",
    "Variant",
    "load_scenario",
    "load_scenario_partial",
    "apply_overrides",
]


def _scalar(v: Any) -> Any:
    if isinstance(v, (bool, int, float, str)):
        return v
    raise ValueError(f"expected a number, true/false or a string (got {_shown(v)})")


def _number(v: Any) -> Any:
    """A YAML number: no strings, no booleans, finite."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"expected a number (got {_shown(v)})")
    if not math.isfinite(v):
        raise ValueError(f"expected a finite number (got {v!r})")
    return float(v)


def _shown(v: Any) -> str:
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    return repr(v)


Scalar = Annotated[Any, BeforeValidator(_scalar)]
Number = Annotated[float, BeforeValidator(_number)]
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_SIGNAL_RE = re.compile(rf"^({_NAME})\.([A-Za-z_][A-Za-z0-9_.\[\]]*)$")


class Signal(BaseModel):
    """``unit.variable``: a variable of one FMU instance."""

    model_config = ConfigDict(frozen=True)
    unit: str
    var: str

    @classmethod
    def parse(cls, text: str) -> Signal:
        m = _SIGNAL_RE.match(text.strip()) if isinstance(text, str) else None
        if not m:
            raise ValueError(f"expected UNIT.VARIABLE (got {_shown(text)})")
        return cls(unit=m.group(1), var=m.group(2))

    def __str__(self) -> str:
        return f"{self.unit}.{self.var}"

    @model_serializer
    def _dump(self) -> str:  # scenario.json reads as the YAML did, and loads back
        return str(self)


def _signal(value: Any) -> Signal:
    return value if isinstance(value, Signal) else Signal.parse(value)


class Connection(BaseModel):
    """``source -> destination``: an output of one unit feeds an input of another.

    In YAML either the string ``UNIT.OUTPUT -> UNIT.INPUT`` or a mapping ``{connect: UNIT.OUTPUT
    -> UNIT.INPUT, factor: F, offset: O, suppress_unit_conversion: false}``: the destination gets
    ``F * (source converted to the destination's unit) + O`` (SSP 1.0's LinearTransformation,
    applied after the unit conversion, which ``suppress_unit_conversion`` turns off; Real
    connections only: docs/scenarios.md)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    src: Signal
    dst: Signal
    factor: Number = 1.0
    offset: Number = 0.0
    suppress_unit_conversion: StrictBool = False

    # The keys of the mapping form, for "did you mean" (src and dst are written as `connect`).
    yaml_keys: ClassVar[tuple[str, ...]] = (
        "connect",
        "factor",
        "offset",
        "suppress_unit_conversion",
    )

    @model_validator(mode="before")
    @classmethod
    def _text(cls, v: Any) -> Any:
        if isinstance(v, (str, Connection)) or not isinstance(v, dict):
            return _ends(v) if not isinstance(v, Connection) else v
        if "src" in v or "dst" in v or "connect" not in v:
            raise ValueError(
                "expected a mapping with 'connect: UNIT.OUTPUT -> UNIT.INPUT' and optionally "
                f"factor, offset, suppress_unit_conversion (got keys {', '.join(map(str, v))})"
            )
        rest = {k: x for k, x in v.items() if k != "connect"}
        return {**_ends(v["connect"]), **rest}

    @classmethod
    def parse(cls, text: Any) -> Connection:
        return cls.model_validate(text)

    @property
    def transformed(self) -> bool:
        """A factor or an offset of its own (a linear transformation)."""
        return self.factor != 1.0 or self.offset != 0.0

    @property
    def plain(self) -> bool:
        """Nothing but ``source -> destination`` (the string form says it all)."""
        return not self.transformed and not self.suppress_unit_conversion

    def __str__(self) -> str:
        return f"{self.src} -> {self.dst}"

    @model_serializer
    def _dump(self) -> str | dict[str, Any]:
        if self.plain:
            return str(self)
        out: dict[str, Any] = {"connect": str(self)}
        if self.transformed:
            out.update(factor=self.factor, offset=self.offset)
        if self.suppress_unit_conversion:
            out["suppress_unit_conversion"] = True
        return out


def _ends(text: Any) -> dict[str, Signal]:
    if not isinstance(text, str) or text.count("->") != 1:
        raise ValueError(f"expected 'UNIT.OUTPUT -> UNIT.INPUT' (got {_shown(text)})")
    left, right = text.split("->")
    return {"src": Signal.parse(left), "dst": Signal.parse(right)}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ContractRef(_Strict):
    """``contract: NAME`` or ``contract: {name: NAME, map: {CONTRACT_NAME: FMU_NAME, ...}}``: the
    contract a unit honours, and which of the FMU's variables stands for each contract variable
    whose name it does not share (docs/contract.md)."""

    name: StrictStr
    map: dict[StrictStr, StrictStr] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _name_only(cls, v: Any) -> Any:
        return {"name": v} if isinstance(v, str) else v

    def fmu_name(self, contract_name: str) -> str:
        """The FMU's variable that stands for the contract's ``contract_name``."""
        return self.map.get(contract_name, contract_name)

    @model_serializer
    def _dump(self) -> str | dict[str, Any]:  # scenario.json reads as the YAML did
        return {"name": self.name, "map": dict(self.map)} if self.map else self.name


class UnitSpec(_Strict):
    fmu: Path = Field(description="FMU file, relative to the scenario file")
    parameters: dict[StrictStr, Scalar] = Field(default_factory=dict)
    start: dict[StrictStr, Scalar] = Field(
        default_factory=dict, description="values of inputs left unconnected"
    )
    step_multiple: StrictInt = Field(
        1, ge=1, description="step this unit every k-th step, over k steps"
    )
    contract: ContractRef | None = Field(None, description="the contract the FMU must honour")

    @field_validator("fmu", mode="before")
    @classmethod
    def _path(cls, v: Any) -> Any:
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"expected the path of an FMU file (got {_shown(v)})")
        return v


def _targets(v: Any) -> Any:
    """``to:`` of an input table: ``UNIT.INPUT`` (with ``channel``) or ``{COLUMN: UNIT.INPUT}``."""
    if v is None or isinstance(v, Signal):
        return v
    if isinstance(v, dict):
        if not v:
            raise ValueError("expected at least one COLUMN: UNIT.INPUT")
        out = {}
        for column, target in v.items():
            if not isinstance(column, str):
                raise ValueError(f"a column is named by a string (got {_shown(column)})")
            try:
                out[column] = _signal(target)
            except ValueError as e:
                raise ValueError(f"{column}: {e}") from None
        return out
    return _signal(v)


class TableInputSpec(_Strict):
    """One item of ``inputs:``: columns of a CSV file or channels of an MDF file that feed
    unconnected inputs (docs/scenarios.md#inputs-from-tables)."""

    file: StrictStr = Field(description="CSV or MDF file, relative to the scenario file")
    to: Annotated[Signal | dict[str, Signal] | None, BeforeValidator(_targets)] = Field(
        None, description="UNIT.INPUT (with channel), or {COLUMN: UNIT.INPUT}"
    )
    unit: StrictStr | None = Field(None, description="every CSV column by name to this unit")
    channel: StrictStr | None = Field(None, description="the column or channel that to: takes")
    group: StrictInt | StrictStr | None = Field(
        None, description="MDF channel group (index or acquisition name) of the channels"
    )
    time_shift: Number = Field(0.0, description="s added to the table's times (whole steps)")

    @model_validator(mode="after")
    def _one_kind(self) -> TableInputSpec:
        if (self.to is None) == (self.unit is None):
            raise ValueError(
                "give either to: (COLUMN: UNIT.INPUT, or a channel: and its UNIT.INPUT) or "
                "unit: (the columns by name to that unit's inputs)"
            )
        if isinstance(self.to, Signal) and self.channel is None:
            raise ValueError(f"to: {self.to} takes one column: name it with channel:")
        if self.channel is not None and not isinstance(self.to, Signal):
            raise ValueError("channel: goes with to: UNIT.INPUT (one column to one input)")
        return self

    def targets(self) -> dict[str, Signal]:
        """Column -> input, as given by ``to:`` (``unit:`` is resolved against the file)."""
        if isinstance(self.to, Signal):
            assert self.channel is not None
            return {self.channel: self.to}
        return dict(self.to or {})


class MetricPair(_Strict):
    reference: Signal
    actual: Signal

    @field_validator("reference", "actual", mode="before")
    @classmethod
    def _sig(cls, v: Any) -> Signal:
        return _signal(v)


class EngineMetricSpec(_Strict):
    """The engine start/idle/stop figures of Fig. 20 (defined in hevmetrics.py)."""

    speed: Signal
    command: Signal
    idle_speed_rpm: float = Field(645.0, gt=0.0)
    band_rpm: float = Field(10.0, gt=0.0)
    idle_window: tuple[float, float] | None = None
    stop_threshold_rpm: float = Field(1.0, gt=0.0)

    @field_validator("speed", "command", mode="before")
    @classmethod
    def _sig(cls, v: Any) -> Signal:
        return _signal(v)


class MetricsSpec(_Strict):
    """Which signals the metrics compare; the metrics themselves are defined in metrics.py."""

    velocity: MetricPair | None = None
    dyno_speed: MetricPair | None = None
    torque: MetricPair | None = None
    distance: Signal | None = None
    engine: EngineMetricSpec | None = None
    full_load: Signal | None = None
    regen_energy: Signal | None = None
    events: list[Signal] = Field(default_factory=list)

    @field_validator("distance", "full_load", "regen_energy", mode="before")
    @classmethod
    def _sig(cls, v: Any) -> Signal | None:
        return None if v is None else _signal(v)

    @field_validator("events", mode="before")
    @classmethod
    def _sigs(cls, v: Any) -> Any:
        return [_signal(x) for x in v] if isinstance(v, list) else v

    def signals(self) -> list[tuple[tuple[Any, ...], Signal]]:
        """Every signal named here, with its key path (for the checks)."""
        out: list[tuple[tuple[Any, ...], Signal]] = []
        for name in ("velocity", "dyno_speed", "torque"):
            pair = getattr(self, name)
            if pair is not None:
                out += [((name, "reference"), pair.reference), ((name, "actual"), pair.actual)]
        for name in ("distance", "full_load", "regen_energy"):
            if getattr(self, name) is not None:
                out.append(((name,), getattr(self, name)))
        if self.engine is not None:
            out += [(("engine", "speed"), self.engine.speed)]
            out += [(("engine", "command"), self.engine.command)]
        out += [(("events", i), s) for i, s in enumerate(self.events)]
        return out


def _variables(v: Any) -> Any:
    if v == "outputs" or (isinstance(v, list) and all(isinstance(x, str) for x in v)):
        return v
    raise ValueError(f"expected 'outputs' or a list of UNIT.VARIABLE (got {_shown(v)})")


class TraceCheckSpec(_Strict):
    """The regulatory speed-trace check of metrics.velocity.actual against the cycle."""

    speed_tolerance: float = Field(2.0, gt=0.0, description="km/h above and below the trace")
    time_tolerance: float = Field(1.0, ge=0.0, description="s before and after")


RecordFormat = Literal["mf4", "csv"]


class RecordSpec(_Strict):
    interval: Number = Field(0.01, gt=0.0, description="s between recorded rows")
    variables: Annotated[Literal["outputs"] | list[str], BeforeValidator(_variables)] = "outputs"
    block_steps: StrictInt = Field(1000, ge=1, le=1_000_000, description="steps per block on disk")
    format: RecordFormat | list[RecordFormat] = Field(
        "mf4", description="results.mf4 (ASAM MDF 4.10), results.csv, or both"
    )
    full_rate_metrics: StrictBool = Field(
        True, description="also store the metric signals at every step in results.mf4"
    )
    checkpoint: Number = Field(10.0, gt=0.0, description="s of wall time between MDF checkpoints")

    @field_validator("format")
    @classmethod
    def _formats(cls, v: Any) -> Any:
        if isinstance(v, list) and (not v or len(set(v)) != len(v)):
            raise ValueError("give each format once, at least one (mf4, csv)")
        return v

    @property
    def formats(self) -> list[str]:
        return [self.format] if isinstance(self.format, str) else list(self.format)


class RealtimeSpec(_Strict):
    """Pacing to the wall clock (``--realtime`` sets ``enabled``); see orchestrator/realtime.py."""

    enabled: StrictBool = False
    overrun: Literal["count", "warn", "abort"] = "warn"
    abort_after: int = Field(10, ge=1, description="overruns in a row that end the run (abort)")
    block_steps: int = Field(10, ge=1, le=1000, description="steps per block to the observers")
    spin_us: float = Field(100.0, ge=0.0, le=1000.0, description="busy wait before each step")
    catch_up: StrictBool = Field(False, description="make up steps started > 1 step late")
    priority: int = Field(0, ge=0, le=99, description="SCHED_FIFO priority; 0: normal")


def _signals(v: Any) -> Any:
    if isinstance(v, (str, Signal)):
        v = [v]
    return [_signal(x) for x in v] if isinstance(v, list) else v


class LimitSpec(_Strict):
    """|value| <= max: an input (a command) is clamped, an output (a measurement) faults."""

    signals: list[Signal]
    max: float = Field(gt=0.0)

    @field_validator("signals", mode="before")
    @classmethod
    def _sigs(cls, v: Any) -> Any:
        return _signals(v)


class LimitsSpec(_Strict):
    """Safety limits, enforced by the master before any command reaches a unit."""

    dyno_torque: LimitSpec | None = None
    shaft_speed: LimitSpec | None = None
    torque_meter: LimitSpec | None = None
    faults: list[Signal] = Field(default_factory=list, description="Boolean outputs: true = fault")

    @field_validator("faults", mode="before")
    @classmethod
    def _sigs(cls, v: Any) -> Any:
        return _signals(v)

    def items(self) -> list[tuple[str, LimitSpec]]:
        names = ("dyno_torque", "shaft_speed", "torque_meter")
        return [(k, v) for k in names if (v := getattr(self, k)) is not None]

    @property
    def active(self) -> bool:
        return bool(self.items() or self.faults)


_VARIANT_NAME = r"^[A-Za-z0-9_.=+-]+$"


class Variant(_Strict):
    """One run of a sweep: a name (its results folder) and the keys it overrides."""

    name: str = Field(pattern=_VARIANT_NAME)
    set: dict[str, Scalar] = Field(
        default_factory=dict, description="overrides, as --set: UNIT.PARAM or a scenario key"
    )
    reference: dict[str, float] = Field(
        default_factory=dict, description="published values of metrics, for the report"
    )


class SweepFigure(_Strict):
    """The comparison figure of all variants (the paper's Figs. 12 and 13)."""

    file: str = Field("comparison.png", pattern=r"^[A-Za-z0-9_.-]+\.png$")
    title: str = ""
    window: tuple[float, float] | None = Field(None, description="time span shown, s")


class SweepSpec(_Strict):
    """A grid (every combination of the listed values) or a list of named variants."""

    variants: list[Variant] = Field(default_factory=list)
    grid: dict[str, list[Scalar]] = Field(default_factory=dict)
    reference_source: str = Field("", description="where the reference values come from")
    notes: str = Field("", description="text for the sweep's report.md")
    figure: SweepFigure | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> SweepSpec:
        if bool(self.variants) == bool(self.grid):
            raise ValueError("give either 'variants' or 'grid' (not both, not neither)")
        names = [v.name for v in self.variants]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"variant names must be unique: {', '.join(dupes)}")
        if any(not values for values in self.grid.values()):
            raise ValueError("every grid key needs at least one value")
        return self

    def expand(self) -> list[Variant]:
        """The variants to run, a grid expanded in the order its keys are listed."""
        if self.variants:
            return list(self.variants)
        keys = list(self.grid)
        out = []
        for combo in itertools.product(*(self.grid[k] for k in keys)):
            name = "_".join(f"{k.rsplit('.', 1)[-1]}={_text(v)}" for k, v in zip(keys, combo))
            out.append(Variant(name=name, set=dict(zip(keys, combo))))
        return out


def _text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


class Scenario(_Strict):
    name: StrictStr
    description: StrictStr = ""
    cycle: StrictStr | None = None
    cycle_parameter: Signal = Signal(unit="driver", var="cycle_file")
    step: Number = Field(0.001, gt=0.0)
    start_time: Number = 0.0
    stop_time: Number | None = None
    fmus: dict[str, UnitSpec]
    connections: list[Connection] = Field(default_factory=list)
    record: RecordSpec = Field(default_factory=RecordSpec)
    metrics: MetricsSpec = Field(default_factory=MetricsSpec)
    trace_check: TraceCheckSpec | None = Field(default_factory=TraceCheckSpec)
    realtime: RealtimeSpec = Field(default_factory=RealtimeSpec)
    limits: LimitsSpec = Field(default_factory=LimitsSpec)
    inputs: list[TableInputSpec] = Field(
        default_factory=list, description="inputs fed from CSV or MDF tables"
    )
    sweep: SweepSpec | None = None
    # Where the scenario came from, to resolve relative paths and locate problems.
    source_file: Path | None = Field(default=None, exclude=True)
    _source: Source | None = PrivateAttr(default=None)
    _pruned: set[KeyPath] = PrivateAttr(default_factory=set)

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", v) or v in (".", ".."):
            raise ValueError(
                f"{v!r} names the results folder: use letters, digits, '_', '.' and '-' only"
            )
        return v

    @field_validator("cycle_parameter", mode="before")
    @classmethod
    def _cp(cls, v: Any) -> Signal:
        return _signal(v)

    @field_validator("fmus")
    @classmethod
    def _names(cls, v: dict[str, UnitSpec]) -> dict[str, UnitSpec]:
        for name in v:
            if not re.fullmatch(_NAME, name):
                raise ValueError(f"unit name {name!r} must be an identifier")
        if not v:
            raise ValueError("at least one FMU is needed")
        return v

    @property
    def base_dir(self) -> Path:
        return self.source_file.parent if self.source_file else Path.cwd()

    def fmu_path(self, unit: str) -> Path:
        return self.resolve(self.fmus[unit].fmu)

    def resolve(self, path: str | Path) -> Path:
        """Absolute, normalised, symbolic links kept (as the user wrote it)."""
        p = Path(path).expanduser()
        return Path(os.path.abspath(p if p.is_absolute() else self.base_dir / p))

    @property
    def source(self) -> Source:
        """The YAML it was loaded from, to locate problems found after loading."""
        if self._source is None:
            return Source(str(self.source_file or "<scenario>"), {}, {})
        return self._source

    @property
    def pruned(self) -> set[KeyPath]:
        """Key paths removed because they failed validation (see load_scenario_partial)."""
        return self._pruned


def _allowed_keys(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """Field names of the model at ``loc`` (for 'did you mean')."""
    current: Any = model
    for part in loc[:-1]:
        if isinstance(part, int) or current is None:
            continue
        fields = getattr(current, "model_fields", {})
        if part in fields:
            ann = fields[part].annotation
            current = _model_of(ann)
        # a dict value (unit name): the model stays the dict's value type
    if current is None:
        return []
    return list(getattr(current, "yaml_keys", None) or getattr(current, "model_fields", {}))


def _model_of(ann: Any) -> Any:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for arg in getattr(ann, "__args__", ()) or ():
        m = _model_of(arg)
        if m is not None:
            return m
    return None


_MESSAGES = {
    "dict_type": "expected a mapping of keys",
    "model_type": "expected a mapping of keys",
    "model_attributes_type": "expected a mapping of keys",
    "list_type": "expected a list",
    "string_type": "expected a string",
    "int_type": "expected an integer",
    "bool_type": "expected true or false",
}


def _data_path(data: Any, loc: tuple[Any, ...]) -> KeyPath:
    """``loc`` without pydantic's tags (union members, validators): the path in the YAML data.

    A part is kept when the data has it; the last part is kept anyway (a missing key).
    """
    out: list[Any] = []
    node = data
    for i, part in enumerate(loc):
        if isinstance(node, dict) and part in node:
            out.append(part)
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            out.append(part)
            node = node[part]
        elif i == len(loc) - 1 and isinstance(node, dict) and isinstance(part, str):
            out.append(part)
    return tuple(out)


def _message(e: Any, path: KeyPath) -> str:
    kind = e["type"]
    if kind == "extra_forbidden":
        return "unknown key" + did_you_mean(str(path[-1]), _allowed_keys(Scenario, path))
    if kind == "missing":
        return "required key is missing"
    if kind.startswith("value_error"):
        return str(e["msg"]).removeprefix("Value error, ")
    msg = _MESSAGES.get(kind) or str(e["msg"]).replace("Input should be", "must be")
    return f"{msg} (got {_shown(e.get('input'))})"


def _problems(err: ValidationError, src: Source) -> tuple[list[Problem], list[tuple[str, KeyPath]]]:
    """One problem per location (the first pydantic gives), and each error's kind and path."""
    problems: dict[KeyPath, Problem] = {}
    located: list[tuple[str, KeyPath]] = []
    errors = err.errors()
    misspelt = {  # a missing key that an unknown key beside it is a misspelling of
        path[:-1] + (near,)
        for e in errors
        if e["type"] == "extra_forbidden"
        and (path := _data_path(src.data, tuple(e["loc"])))
        and (near := closest(str(path[-1]), _allowed_keys(Scenario, path))) is not None
    }
    for e in errors:
        path = _data_path(src.data, tuple(e["loc"]))
        located.append((e["type"], path))
        if path not in problems and not (e["type"] == "missing" and path in misspelt):
            problems[path] = src.problem(path, _message(e, path))
    return list(problems.values()), located


def sort_problems(problems: list[Problem]) -> list[Problem]:
    """File order; ``--set`` problems (no line) first. Exact repeats are dropped."""
    unique = {(p.file, p.line, p.key, p.message): p for p in problems}
    return sorted(unique.values(), key=lambda p: (p.line or 0, p.file, p.key))


def parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise ScenarioError([Problem(f"--set {text}", None, "", "expected KEY=VALUE")])
    key, _, raw = text.partition("=")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    parts = key_parts(key.strip())
    if not parts:
        raise ScenarioError([Problem(f"--set {text}", None, "", "empty key")])
    return parts, value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[KeyPath, str]:
    """``UNIT.PARAM=VALUE`` sets a parameter of a unit; any other ``a.b=VALUE`` a scenario key.

    Returns the key path each override set, so that problems with it name the ``--set``.
    """
    where: dict[KeyPath, str] = {}
    for text in overrides:
        parts, value = parse_override(text)
        where[_set(data, parts, value)] = text
    return where


def _prune(data: dict[str, Any], located: list[tuple[str, KeyPath]]) -> set[KeyPath] | None:
    """Remove what failed validation; the paths removed, or None if nothing sensible is left.

    A bad list item removes the whole list (later indices would otherwise shift); a unit whose
    ``fmu`` is bad keeps a placeholder path, which the FMU checks skip.
    """
    pruned: set[KeyPath] = set()
    for kind, path in located:
        cut = next((i for i, p in enumerate(path) if isinstance(p, int)), len(path))
        path = path[:cut]
        if kind == "missing" and path[-1:] not in (("name",), ("fmu",)):
            path = path[:-1]
        if path in ((), ("fmus",)):
            return None
        if path == ("name",):
            data["name"] = "scenario"
        elif path[0] == "fmus" and path[2:3] in ((), ("fmu",)):
            unit = data["fmus"].get(path[1])
            if not isinstance(unit, dict):
                unit = data["fmus"][path[1]] = {}
            unit["fmu"] = "<invalid>"
            path = ("fmus", path[1], "fmu")
        else:
            parent: Any = data
            for part in path[:-1]:
                parent = parent.get(part) if isinstance(parent, dict) else None
            if isinstance(parent, dict):
                parent.pop(path[-1], None)
        pruned.add(path)
    return pruned


def key_parts(key: str) -> list[str]:
    """An override's key (``UNIT.PARAM`` or a scenario key path) split at the dots."""
    return [p for p in key.split(".") if p]


def override_path(data: dict[str, Any], parts: list[str]) -> tuple[str, ...]:
    """The key path in the scenario that the override ``parts`` (split at the dots) sets:
    ``UNIT.PARAM`` a parameter of a unit (one given as a mapping), anything else a scenario key.
    """
    fmus = data.get("fmus")
    if len(parts) == 2 and isinstance(fmus, dict) and isinstance(fmus.get(parts[0]), dict):
        return ("fmus", parts[0], "parameters", parts[1])
    return tuple(parts)


def _set(data: dict[str, Any], parts: list[str], value: Any) -> tuple[str, ...]:
    """Set the override ``parts`` to ``value``, making the mappings on the way; the path set."""
    path = override_path(data, parts)
    node = data
    for p in path[:-1]:
        nxt = node.get(p)
        if not isinstance(nxt, dict):
            nxt = node[p] = {}
        node = nxt
    node[path[-1]] = value
    return path


def set_key(data: dict[str, Any], key: str, value: Any) -> tuple[str, ...]:
    """Apply one typed override (``UNIT.PARAM`` or a scenario key path); the path it set."""
    return _set(data, key_parts(key), value)


def load_scenario_partial(
    path: str | Path,
    overrides: list[str] | None = None,
    values: dict[str, Any] | None = None,
) -> tuple[Scenario | None, list[Problem]]:
    """The scenario and its structural problems.

    ``overrides`` are ``--set`` texts; ``values`` are already typed overrides (a sweep variant's
    ``set``), applied after them. With problems, the scenario returned (if any) is what is left
    after removing the parts that failed, so that the FMU checks can still report on the rest;
    its ``pruned`` names them.
    """
    src = load_yaml(path)
    data = src.data
    if not isinstance(data, dict):
        return None, [src.problem((), "a scenario must be a mapping of keys")]
    if overrides:
        src.overrides = apply_overrides(data, overrides)
    for key, value in (values or {}).items():
        set_key(data, key, value)
    problems = list(src.problems)
    pruned: set[KeyPath] = set()
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as e:
        found, located = _problems(e, src)
        problems += found
        kept = _prune(data, located)
        if kept is None:
            return None, sort_problems(problems)
        pruned = kept
        try:
            scenario = Scenario.model_validate(data)
        except ValidationError:
            return None, sort_problems(problems)
    scenario = scenario.model_copy(update={"source_file": Path(path)})
    scenario._source = src
    scenario._pruned = pruned
    return scenario, sort_problems(problems)


def scenario_from_data(data: dict[str, Any], src: Source, source_file: Path) -> Scenario:
    """A scenario from data another reader made (an SSP archive); raises ScenarioError with
    every problem, located in ``src``."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as e:
        raise ScenarioError(_problems(e, src)[0]) from None
    scenario = scenario.model_copy(update={"source_file": source_file})
    scenario._source = src
    return scenario


def load_scenario(
    path: str | Path, overrides: list[str] | None = None, values: dict[str, Any] | None = None
) -> Scenario:
    """Read and structurally validate a scenario; raises ScenarioError with every problem."""
    scenario, problems = load_scenario_partial(path, overrides, values)
    if problems or scenario is None:
        raise ScenarioError(problems)
    return scenario

