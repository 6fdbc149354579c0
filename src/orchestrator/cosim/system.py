"""The connected system: stepping order and every connection resolved to a buffer index.

Stepping order (Gauss-Seidel): units are stepped in topological order of the connection graph,
so a unit reads the outputs its sources produced in this same step. A loop (a strongly connected
set of units) is broken by the order in which the scenario lists its units: inside a loop units
are stepped in listing order, and a connection that points back to a unit already stepped reads
the value its source produced in the previous step (one step of delay). ``orchestrate check``
prints the order and those delayed connections.

All numeric outputs of all units live in two flat buffers, one float64 (Real) and one int32
(Integer and Boolean; String outputs are not stepped: docs/results.md); each unit's outputs are
a contiguous slice of them, which is where ``fmi2GetReal`` writes directly. A unit's inputs are
gathered from those buffers by index. An input fed from a table (``inputs:``) has a slot of its
own after all outputs, named as the input (``unit.input``), which the steppers fill from the
table's samples (:mod:`.tables`): the unit gathers it like any output.

Names are the scenario's (scenario/ports.py: a unit in a contract slot is seen through its
contract). What a Real connection does to a value — unit conversion, its own factor and offset,
a contract port's conversion — is one ``scale * value + offset`` per input slot, planned here
(``real_in_scale``, ``real_in_offset``); a contract port's output conversion is one per output
slot (``real_out_scale``, ``real_out_offset``), applied right after ``fmi2GetReal``. A unit
with nothing to convert has ``None`` there, and the stepper copies its values exactly as it did
before conversions existed. FMI 3 units fill the same kinds (Float64 the Real one,
Int32 and Boolean the int one; an array output one slot per element, ``y[1]`` ..); their other
types are not stepped (fmi/unit.py ``unsupported``, docs/fmi3.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from fmpy.model_description import ModelVariable

from orchestrator.cosim.tables import TableSlots, sample_feeds
from orchestrator.fmi.unit import Unit, element_names, kind_of, unsupported
from orchestrator.scenario.conversion import Linear
from orchestrator.scenario.model import Connection, Scenario, Signal
from orchestrator.scenario.ports import Ports, connection_map, ports_of
from orchestrator.scenario.tables import Feed

__all__ = ["Plan", "UnitLayout", "plan_system", "step_order", "stepping", "stepped_outputs"]


def step_order(names: list[str], edges: list[tuple[str, str]]) -> list[str]:
    """Topological order of the condensation (Tarjan), listing order inside each loop."""
    index = {n: i for i, n in enumerate(names)}
    succ: dict[str, list[str]] = {n: [] for n in names}
    for a, b in edges:
        if a != b and b not in succ[a]:
            succ[a].append(b)
    counter = [0]
    low: dict[str, int] = {}
    num: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:  # recursion depth is the number of units: small
        num[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in succ[v]:
            if w not in num:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], num[w])
        if low[v] == num[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            components.append(sorted(comp, key=index.__getitem__))

    for n in names:
        if n not in num:
            visit(n)
    # Tarjan emits components in reverse topological order; among independent components keep
    # the listing order as far as the dependencies allow.
    components.reverse()
    comp_of = {n: i for i, c in enumerate(components) for n in c}
    deps: dict[int, set[int]] = {i: set() for i in range(len(components))}
    for a, b in edges:
        if comp_of[a] != comp_of[b]:
            deps[comp_of[b]].add(comp_of[a])
    done: list[int] = []
    remaining = set(range(len(components)))
    while remaining:
        ready = [i for i in remaining if deps[i] <= set(done)]
        nxt = min(ready, key=lambda i: min(index[n] for n in components[i]))
        done.append(nxt)
        remaining.discard(nxt)
    return [n for i in done for n in components[i]]


@dataclass
class UnitLayout:
    """Where one unit's outputs land and where its inputs come from."""

    unit: Unit
    real_out_vr: np.ndarray
    real_out: slice
    int_out_vr: np.ndarray
    int_out: slice
    bool_out_vr: np.ndarray
    bool_out: slice
    real_in_vr: np.ndarray
    real_in_src: np.ndarray  # indices into the Real buffer
    int_in_vr: np.ndarray
    int_in_src: np.ndarray  # indices into the int buffer
    bool_in_vr: np.ndarray
    bool_in_src: np.ndarray
    ports: Ports | None = None  # the unit's variables by the scenario's names
    real_in_scale: np.ndarray | None = None  # per Real input: value = scale * source + offset
    real_in_offset: np.ndarray | None = None
    real_out_scale: np.ndarray | None = None  # per Real output: value = scale * FMU's + offset
    real_out_offset: np.ndarray | None = None


def stepping(scenario: Scenario) -> tuple[list[str], list[Connection]]:
    """The scenario's stepping order and its delayed connections: those whose source is stepped
    after (or is) their destination, which read the value of the previous step."""
    edges = [(c.src.unit, c.dst.unit) for c in scenario.connections]
    order = step_order(list(scenario.fmus), edges)
    position = {n: i for i, n in enumerate(order)}
    delayed = [c for c in scenario.connections if position[c.src.unit] >= position[c.dst.unit]]
    return order, delayed


@dataclass
class Plan:
    order: list[str]
    layouts: list[UnitLayout]
    real_names: list[str]  # "unit.var" for each Real buffer slot
    int_names: list[str]
    real_index: dict[str, int]
    int_index: dict[str, int]
    delayed: list[Connection] = field(default_factory=list)
    tables: TableSlots | None = None  # inputs fed from tables: their slots and samples

    @property
    def columns(self) -> list[str]:
        return self.real_names + self.int_names

    def layout(self, unit: str) -> UnitLayout:
        return next(lay for lay in self.layouts if lay.unit.name == unit)

    def variable(self, signal: str) -> ModelVariable:
        """The variable a scenario's ``unit.name`` names (a contract port: the contract's name
        and unit)."""
        unit, _, name = signal.partition(".")
        lay = self.layout(unit)
        return lay.ports.variables[name] if lay.ports else lay.unit.variables[name]

    def column(self, signal: str) -> int:
        if signal in self.real_index:
            return self.real_index[signal]
        return len(self.real_names) + self.int_index[signal]


def _u32(values: list[int]) -> np.ndarray:
    return np.array(values, dtype=np.uint32)


def _i64(values: list[int]) -> np.ndarray:
    return np.array(values, dtype=np.intp)


def _maps(maps: list[Linear]) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Scale and offset arrays, or (None, None) when every map is the identity.

    A zero offset is stored as -0.0: ``x + -0.0`` is ``x`` for every double, signed zeros
    included (``+0.0`` would turn a product of -0.0 into +0.0), so ``scale * x + offset`` is
    exactly the rounded product ``scale * x``, and 1.0 and -0.0 leave a value as it was."""
    if all(m.is_identity for m in maps):
        return None, None
    return (
        np.array([m.factor for m in maps], dtype=np.float64),
        np.array([m.offset if m.offset != 0.0 else -0.0 for m in maps], dtype=np.float64),
    )


def stepped_outputs(unit: Unit, ports: Ports, kind: str) -> list[ModelVariable]:
    """The unit's outputs of ``kind`` (Real, Integer, Boolean) the loop reads, in model order and
    the scenario's names (``ports``): every one but those of FMI 3 types it does not step."""
    version = unit.md.fmiVersion
    return [
        v
        for v in ports.variables.values()
        if v.causality == "output"
        and kind_of(v) == kind
        and unsupported(v, version, "loop") is None
    ]


def plan_system(
    scenario: Scenario, units: dict[str, Unit], feeds: Sequence[Feed] = (), n_steps: int = 0
) -> Plan:
    """Lay out buffers for checked scenario and units (check.py guarantees names are valid),
    with a slot for each table input, sampled at the ``n_steps`` steps of the run."""
    order, delayed = stepping(scenario)
    ports = {name: ports_of(scenario.fmus[name].contract, u.md) for name, u in units.items()}

    real_names: list[str] = []
    int_names: list[str] = []
    outs: dict[str, tuple[list[int], slice, list[int], slice, list[int], slice]] = {}
    out_maps: dict[str, list[Linear]] = {}
    for name in order:
        u = units[name]
        reals, ints, bools = (
            stepped_outputs(u, ports[name], kind) for kind in ("Real", "Integer", "Boolean")
        )
        r0 = len(real_names)
        real_names += [f"{name}.{e}" for v in reals for e in element_names(v)]
        i0 = len(int_names)
        int_names += [f"{name}.{e}" for v in ints for e in element_names(v)]
        b0 = len(int_names)
        int_names += [f"{name}.{e}" for v in bools for e in element_names(v)]
        outs[name] = (
            [v.valueReference for v in reals],
            slice(r0, len(real_names)),
            [v.valueReference for v in ints],
            slice(i0, b0),
            [v.valueReference for v in bools],
            slice(b0, len(int_names)),
        )
        out_maps[name] = [ports[name].from_fmu.get(v.name, Linear()) for v in reals]
    tables = None
    if feeds:
        tables = sample_feeds(
            feeds, scenario.start_time, scenario.step, n_steps, len(real_names), len(int_names)
        )
        real_names += tables.real_names
        int_names += tables.int_names
    real_index = {n: i for i, n in enumerate(real_names)}
    int_index = {n: i for i, n in enumerate(int_names)}
    # (source slot, destination, the connection or None: a table input gathers its own slot)
    sources: list[tuple[str, Signal, Connection | None]] = [
        (str(c.src), c.dst, c) for c in scenario.connections
    ]
    sources += [(str(f.signal), f.signal, None) for f in feeds]

    layouts = []
    for name in order:
        u = units[name]
        inputs: dict[str, list[tuple[int, int]]] = {"Real": [], "Integer": [], "Boolean": []}
        in_maps: list[Linear] = []
        for src, dst, conn in sources:
            if dst.unit != name:
                continue
            var = ports[name].variables[dst.var]
            kind = kind_of(var)
            idx = real_index[src] if kind == "Real" else int_index[src]
            inputs[kind].append((var.valueReference, idx))
            if kind == "Real":
                # A table input is in the scenario's names and units: only a port converts it.
                m = (
                    connection_map(conn, ports[conn.src.unit], ports[name])
                    if conn is not None
                    else ports[name].to_fmu.get(dst.var, Linear())
                )
                assert isinstance(m, Linear), m  # check.py refuses units that do not convert
                in_maps.append(m)
        rvr, rsl, ivr, isl, bvr, bsl = outs[name]
        in_scale, in_offset = _maps(in_maps)
        out_scale, out_offset = _maps(out_maps[name])
        layouts.append(
            UnitLayout(
                unit=u,
                real_out_vr=_u32(rvr),
                real_out=rsl,
                int_out_vr=_u32(ivr),
                int_out=isl,
                bool_out_vr=_u32(bvr),
                bool_out=bsl,
                real_in_vr=_u32([vr for vr, _ in inputs["Real"]]),
                real_in_src=_i64([i for _, i in inputs["Real"]]),
                int_in_vr=_u32([vr for vr, _ in inputs["Integer"]]),
                int_in_src=_i64([i for _, i in inputs["Integer"]]),
                bool_in_vr=_u32([vr for vr, _ in inputs["Boolean"]]),
                bool_in_src=_i64([i for _, i in inputs["Boolean"]]),
                ports=ports[name],
                real_in_scale=in_scale,
                real_in_offset=in_offset,
                real_out_scale=out_scale,
                real_out_offset=out_offset,
            )
        )
    return Plan(order, layouts, real_names, int_names, real_index, int_index, delayed, tables)
