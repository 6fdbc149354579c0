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
gathered from those buffers by index. FMI 3 units fill the same kinds (Float64 the Real one,
Int32 and Boolean the int one; an array output one slot per element, ``y[1]`` ..); their other
types are not stepped (fmi/unit.py ``unsupported``, docs/fmi3.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from fmpy.model_description import ModelVariable

from orchestrator.fmi.unit import Unit, element_names, kind_of, unsupported
from orchestrator.scenario.model import Connection, Scenario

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

    @property
    def columns(self) -> list[str]:
        return self.real_names + self.int_names

    def column(self, signal: str) -> int:
        if signal in self.real_index:
            return self.real_index[signal]
        return len(self.real_names) + self.int_index[signal]


def _u32(values: list[int]) -> np.ndarray:
    return np.array(values, dtype=np.uint32)


def _i64(values: list[int]) -> np.ndarray:
    return np.array(values, dtype=np.intp)


def stepped_outputs(unit: Unit, kind: str) -> list[ModelVariable]:
    """The unit's outputs of ``kind`` (Real, Integer, Boolean) the loop reads, in model order:
    every one but those of FMI 3 types it does not step."""
    version = unit.md.fmiVersion
    return [
        v
        for v in unit.md.modelVariables
        if v.causality == "output"
        and kind_of(v) == kind
        and unsupported(v, version, "loop") is None
    ]


def plan_system(scenario: Scenario, units: dict[str, Unit]) -> Plan:
    """Lay out buffers for checked scenario and units (check.py guarantees names are valid)."""
    order, delayed = stepping(scenario)

    real_names: list[str] = []
    int_names: list[str] = []
    outs: dict[str, tuple[list[int], slice, list[int], slice, list[int], slice]] = {}
    for name in order:
        u = units[name]
        reals, ints, bools = (stepped_outputs(u, kind) for kind in ("Real", "Integer", "Boolean"))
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
    real_index = {n: i for i, n in enumerate(real_names)}
    int_index = {n: i for i, n in enumerate(int_names)}

    layouts = []
    for name in order:
        u = units[name]
        inputs: dict[str, list[tuple[int, int]]] = {"Real": [], "Integer": [], "Boolean": []}
        for c in scenario.connections:
            if c.dst.unit != name:
                continue
            var = u.variables[c.dst.var]
            kind = kind_of(var)
            src = str(c.src)
            idx = real_index[src] if kind == "Real" else int_index[src]
            inputs[kind].append((var.valueReference, idx))
        rvr, rsl, ivr, isl, bvr, bsl = outs[name]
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
            )
        )
    return Plan(order, layouts, real_names, int_names, real_index, int_index, delayed)
