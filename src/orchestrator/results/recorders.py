"""What a run writes: the recorders ``record.format`` asks for, fed from the model descriptions.

Names, units and descriptions of the recorded signals come from the FMUs' model descriptions, the
one place they are defined; the MDF header also carries every parameter each unit ran with.

String outputs are not recorded: the master's block holds numbers only (reading strings would
take an ``fmi2GetString`` per unit per recorded row in the stepping loop). Nor are the outputs
of FMI 3 types the loop does not step (Float32, Int8 .. UInt64, Enumeration, Binary, Clock:
docs/fmi3.md). A run that records ``outputs`` names the ones it leaves out in a warning at its
start and in ``summary.json`` (``results.not_recorded``); listing one in ``record.variables`` is
a scenario error.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from fmpy.model_description import ModelDescription

from orchestrator.cosim.system import Plan
from orchestrator.fmi.unit import Unit, kind_of, unit_of, unsupported
from orchestrator.observers.metrics import compute_metrics
from orchestrator.results.csvfile import CsvRecorder
from orchestrator.results.mdf import (
    MdfChannel,
    MdfGroup,
    MdfRecorder,
    header_comment,
    read_group,
    read_header,
)
from orchestrator.scenario.model import MetricsSpec, Scenario, Signal

__all__ = [
    "Recorder",
    "open_recorders",
    "metric_signals",
    "metrics_from_mdf",
    "unrecorded_outputs",
    "MDF_NAME",
]

logger = logging.getLogger(__name__)

MDF_NAME = "results.mf4"
CSV_NAME = "results.csv"


class Recorder(Protocol):
    path: Path
    rows: int

    def write_initial(self, t0: float, row: np.ndarray) -> None: ...
    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None: ...
    def close(self) -> None: ...


def metric_signals(spec: MetricsSpec) -> list[str]:
    """The signals the metrics read, each once, in definition order."""
    names: list[str] = []
    for key in ("velocity", "dyno_speed", "torque"):
        pair = getattr(spec, key)
        if pair is not None:
            names += [str(pair.reference), str(pair.actual)]
    if spec.distance is not None:
        names.append(str(spec.distance))
    return list(dict.fromkeys(names))


def _channels(names: list[str], plan: Plan) -> list[MdfChannel]:
    out = []
    for n in names:
        var = plan.variable(n)  # by the scenario's name (a contract port: the contract's unit)
        out.append(
            MdfChannel(n, plan.column(n), unit_of(var) or "", var.description or "", kind_of(var))
        )
    return out


def _parameter_values(units: dict[str, Unit], params: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Every parameter of every unit: the value set by the scenario, else the FMU's start."""
    table: dict[str, Any] = {}
    for name, unit in units.items():
        given = params.get(name, {})
        table[name] = {
            v.name: given.get(v.name, v.start)
            for v in unit.md.modelVariables
            if v.causality == "parameter"
        }
    return table


def _header(
    scenario: Scenario, stop_time: float, units: dict[str, Unit], params: dict[str, dict[str, Any]]
) -> str:
    props: dict[str, Any] = {
        "run": {
            "scenario": scenario.name,
            "start_time_s": scenario.start_time,
            "stop_time_s": stop_time,
            "step_s": scenario.step,
            "record_interval_s": scenario.record.interval,
            "cycle": scenario.cycle or "",
        },
        "fmus": {
            name: f"{u.path} (model {u.md.modelName}, guid {u.md.guid})"
            for name, u in units.items()
        },
    }
    # One level of trees: asammdf flattens deeper ones when it reads a header back.
    for unit, values in _parameter_values(units, params).items():
        props[f"parameters.{unit}"] = values
    return header_comment(scenario.description or scenario.name, props)


def _record_columns(scenario: Scenario, plan: Plan) -> list[str]:
    if scenario.record.variables == "outputs":
        return plan.columns
    return [str(Signal.parse(v)) for v in scenario.record.variables]


def unrecorded_outputs(
    scenario: Scenario, descriptions: Mapping[str, ModelDescription]
) -> list[str]:
    """The outputs ``record.variables: outputs`` leaves out, ``unit.var``: every String output
    and every FMI 3 output of a type the loop does not step."""
    if scenario.record.variables != "outputs":
        return []  # an explicit list holds numeric outputs only (check.py refuses the others)
    return [
        f"{name}.{v.name}"
        for name, md in descriptions.items()
        for v in md.modelVariables
        if v.causality == "output"
        and (kind_of(v) == "String" or unsupported(v, md.fmiVersion, "loop") is not None)
    ]


def open_recorders(
    out: Path,
    scenario: Scenario,
    stop_time: float,
    plan: Plan,
    units: dict[str, Unit],
    params: dict[str, dict[str, Any]],
) -> list[Recorder]:
    cols = _record_columns(scenario, plan)
    left_out = unrecorded_outputs(scenario, {n: u.md for n, u in units.items()})
    if left_out:
        logger.warning(
            "not recorded (String outputs, FMI 3 outputs of types the loop does not step; the "
            "results hold numbers only): %s",
            ", ".join(left_out),
        )
    k = int(round(scenario.record.interval / scenario.step))
    recorders: list[Recorder] = []
    if "mf4" in scenario.record.formats:
        groups = [
            MdfGroup(
                "recorded", f"every {scenario.record.interval} s", _channels(cols, plan), k
            )
        ]
        needed = metric_signals(scenario.metrics)
        if scenario.record.full_rate_metrics and needed and (k > 1 or not set(needed) <= set(cols)):
            groups.append(
                MdfGroup(
                    "metrics",
                    f"the metric signals at every step of {scenario.step} s",
                    _channels(needed, plan),
                    1,
                )
            )
        scenario_json = json.dumps(scenario.model_dump(mode="json"), indent=2).encode()
        recorders.append(
            MdfRecorder(
                out / MDF_NAME,
                groups,
                _header(scenario, stop_time, units, params),
                {"scenario.json": scenario_json},
                scenario.record.checkpoint,
            )
        )
    if "csv" in scenario.record.formats:
        variables = [plan.variable(c) for c in cols]
        col_units = [unit_of(v) for v in variables]
        types = [kind_of(v) for v in variables]
        recorders.append(
            CsvRecorder(out / CSV_NAME, cols, col_units, [plan.column(c) for c in cols], types, k)
        )
    return recorders


def metrics_from_mdf(path: Path, spec: MetricsSpec) -> dict[str, float]:
    """Recompute the metrics from ``results.mf4``: its full-rate group, without the t0 row.

    The run evaluates the metrics at the end of every step, never at the initial state, so the
    first row (t0) is left out. With only a decimated recording the result is a lower bound.
    """
    _text, props = read_header(path)
    try:
        times, samples, _units = read_group(path, "metrics")
    except KeyError:
        times, samples, _units = read_group(path, "recorded")
    t0 = float(props["run"]["start_time_s"])
    keep = times > t0
    return compute_metrics(
        times[keep], {n: np.asarray(v, dtype=float)[keep] for n, v in samples.items()}, spec
    )
