"""Running a scenario: check, instantiate, step, and leave a complete results folder."""

from __future__ import annotations

import gc
import json
import logging
import math
import os
import shutil
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from benchphysics.cycles import CycleError, DriveCycle, builtin, is_cycle_file, load_csv
from orchestrator.cosim.hooks import StepHook, StopFlag
from orchestrator.cosim.limits import LimitGuard
from orchestrator.cosim.master import Master, Observer, StepOutcome
from orchestrator.cosim.realtime import Pacer, set_priority
from orchestrator.cosim.stepper import CStepper
from orchestrator.cosim.system import Plan, plan_system
from orchestrator.errors import InputError, Problem, RunFault, RunStatus, ScenarioError
from orchestrator.fmi.unit import FmuLog, Unit
from orchestrator.observers.metrics import MetricsObserver
from orchestrator.observers.progress import ProgressObserver
from orchestrator.observers.tracecheck import TraceCheckObserver
from orchestrator.results.recorders import Recorder, open_recorders, unrecorded_outputs
from orchestrator.run.summary import CycleInfo, ResultFiles, RunEnd, RunSummary, Timing
from orchestrator.scenario.check import (
    check_scenario,
    load_descriptions,
    stop_time_of,
    table_feeds,
)
from orchestrator.scenario.model import Scenario, load_scenario_partial, sort_problems
from orchestrator.scenario.ports import ports_of
from orchestrator.scenario.tables import read_tables

__all__ = [
    "run_scenario",
    "Prepared",
    "prepare",
    "resolve_cycle",
    "default_out_dir",
    "prepare_out_dir",
]

logger = logging.getLogger(__name__)


def resolve_cycle(scenario: Scenario) -> DriveCycle | None:
    if scenario.cycle is None:
        return None
    name = scenario.cycle
    try:
        if is_cycle_file(name):
            return load_csv(scenario.resolve(name))
        return builtin(name)
    except CycleError as e:
        raise ScenarioError([scenario.source.problem(("cycle",), str(e))]) from None


class Prepared:
    """A checked scenario with its FMU descriptions, ready to instantiate."""

    def __init__(self, scenario: Scenario, problems: Sequence[Problem] = ()) -> None:
        """Raises ScenarioError with ``problems`` (found while loading) and every new one."""
        self.scenario = scenario
        problems = list(problems)
        try:
            self.cycle = resolve_cycle(scenario)
        except ScenarioError as e:
            self.cycle = None
            problems += e.problems
        self.descriptions, load_problems = load_descriptions(scenario)
        problems += load_problems
        tables, table_problems = read_tables(scenario)
        problems += table_problems
        duration = self.cycle.duration if self.cycle else None
        problems += check_scenario(scenario, self.descriptions, duration, tables)
        if problems:
            raise ScenarioError(sort_problems(problems))
        self.feeds = table_feeds(scenario, self.descriptions, tables)  # inputs from tables
        stop = stop_time_of(scenario, duration)
        assert stop is not None
        self.stop_time = stop
        self.ports = {  # each unit's variables by the scenario's names (scenario/ports.py)
            n: ports_of(spec.contract, self.descriptions[n]) for n, spec in scenario.fmus.items()
        }
        self.n_steps = int(round((stop - scenario.start_time) / scenario.step))


def prepare(path: str | Path, overrides: list[str] | None = None) -> Prepared:
    """Load and check a scenario file (YAML, or an SSP archive by its extension): all its
    problems, structural and FMU, in one error."""
    from orchestrator.scenario.ssp import is_ssp, load_ssp

    if is_ssp(Path(path)):
        return Prepared(load_ssp(Path(path), overrides))
    scenario, problems = load_scenario_partial(path, overrides)
    if scenario is None:
        raise ScenarioError(problems)
    return Prepared(scenario, problems)


def default_out_dir(scenario: Scenario) -> Path:
    return Path("results") / scenario.name


def prepare_out_dir(out: Path, overwrite: bool) -> None:
    """Never lose earlier results: refuse a used folder unless --overwrite, and even then delete
    only a folder that a run wrote (it has a summary.json)."""
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {out} is a file")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise InputError(
                f"output folder {out} already holds results; pass --overwrite to replace them "
                "or --out DIR to write elsewhere"
            )
        if not (out / "summary.json").is_file():
            raise InputError(
                f"output folder {out} is not empty and holds no summary.json: it is not a "
                "results folder, and --overwrite deletes only those"
            )
        shutil.rmtree(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create output folder {out} ({e.strerror})") from None


@contextmanager
def _signals_to(flag: StopFlag) -> Iterator[None]:
    def handler(signum: int, _frame: Any) -> None:
        flag.set(signum)

    old = {}
    for s in (signal.SIGINT, signal.SIGTERM):
        try:
            old[s] = signal.signal(s, handler)
        except ValueError:  # not the main thread: leave signals alone
            pass
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _parameters(prep: Prepared, out: Path) -> dict[str, dict[str, Any]]:
    s = prep.scenario
    values = {name: dict(spec.parameters) for name, spec in s.fmus.items()}
    if prep.cycle is not None:
        path = out / "cycle.csv"
        prep.cycle.to_csv(path)
        values[s.cycle_parameter.unit][s.cycle_parameter.var] = str(path.resolve())
    return values


class _Progress:
    """Hands the simulated time reached to a callback after each block (sweep progress)."""

    def __init__(self, report: Callable[[float], None]) -> None:
        self.report = report

    def on_block(self, first_step: int, times: Any, block: Any) -> None:
        if len(times):
            self.report(float(times[-1]))


def run_scenario(
    scenario: Scenario | Prepared,
    out: Path | None = None,
    overwrite: bool = False,
    quiet: bool = False,
    kernel: str = "auto",
    profile: bool = False,
    observers: Sequence[Observer] = (),
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """Run and return the summary (a :class:`RunSummary`'s ``to_json()``), also in
    ``out/summary.json``.

    ``summary.json`` is written first with status ``running`` (what a killed run leaves), and
    at the end with ``ok``, ``fault`` (a setup or step failure; nothing raised),
    ``interrupted`` (SIGINT/SIGTERM, handled from here on) or ``terminated`` (an FMU ended the
    run). ``kernel`` picks the stepper (``auto``: C when built); ``profile`` times each unit's
    FMI calls (``timing``); ``observers`` see every block of full-precision outputs besides the
    recorder and the metrics (tests compare runs with them bit for bit); ``progress``, if given,
    is called after every block with the simulated time reached (sweeps).
    """
    t_setup = time.perf_counter()
    prep = scenario if isinstance(scenario, Prepared) else Prepared(scenario)
    scenario = prep.scenario
    out = out or default_out_dir(scenario)
    prepare_out_dir(out, overwrite)
    summary = RunSummary(scenario.name, RunStatus.RUNNING, _result_files(prep))
    _write_json(out / "scenario.json", scenario.model_dump(mode="json"))
    _write_json(out / "summary.json", summary.to_json())
    flag = StopFlag()
    extra = [*observers, *([_Progress(progress)] if progress is not None else [])]
    run = _Run(prep, out, kernel, profile, extra, quiet)
    try:
        with _signals_to(flag):
            run.execute(flag, t_setup)
    except BaseException as e:  # a bug, not a fault: say so on disk, then let it surface
        summary.status, summary.error = RunStatus.ERROR, repr(e)
        _write_json(out / "summary.json", summary.to_json())
        raise
    summary = run.summary(flag)
    data = summary.to_json()
    _write_json(out / "summary.json", data)
    if run.fault:  # an error: logged even with quiet
        _log_fault(run.fault)
    return data


class _Run:
    """Setup, steps and teardown of one run; any RunFault ends it with the units closed."""

    def __init__(
        self,
        prep: Prepared,
        out: Path,
        kernel: str = "auto",
        profile: bool = False,
        observers: Sequence[Observer] = (),
        quiet: bool = False,
    ) -> None:
        self.prep = prep
        self.out = out
        self.extra_observers = list(observers)
        self.quiet = quiet
        self.kernel = kernel
        self.profile = profile
        self.master: Master | None = None
        self.log = FmuLog()
        self.units: dict[str, Unit] = {}
        self.recorders: list[Recorder] = []
        self.metrics: MetricsObserver | None = None
        self.trace: TraceCheckObserver | None = None
        self.progress: ProgressObserver | None = None
        self.plan: Plan | None = None
        self.pacer: Pacer | None = None
        self.guard: LimitGuard | None = None
        self.outcome: StepOutcome | None = None
        self.fault: RunFault | None = None
        self.setup_time = 0.0

    def execute(self, flag: StopFlag, t_setup: float) -> None:
        try:
            master = self._setup(flag)
            self.setup_time = time.perf_counter() - t_setup
            assert self.metrics is not None and self.progress is not None
            s = self.prep.scenario
            if flag():
                self.outcome = StepOutcome(0, RunStatus.INTERRUPTED, None, 0.0)
            else:
                n = self.prep.n_steps
                observers: list[Observer] = [
                    *self.recorders,
                    self.metrics,
                    *([self.trace] if self.trace else []),
                    self.progress,
                    *self.extra_observers,
                ]
                hooks: list[StepHook] = [h for h in (self.pacer, self.guard) if h is not None]
                rt = s.realtime
                try:
                    self.outcome = master.run(
                        n,
                        observers,
                        hooks,
                        block_steps=rt.block_steps if rt.enabled else None,
                    )
                finally:
                    self.progress.close()
            self.fault = self.outcome.fault
            if self.fault is not None and self.fault.unit in self.units:
                self.units[self.fault.unit].note_failure(self.fault.status or 0)
            if self.outcome.status in (RunStatus.OK, RunStatus.TERMINATED):
                self.fault = self._terminate()
        except RunFault as e:
            self.fault = e
        finally:
            # Units first: terminating them commands the safe state (the CAN bridge sends it)
            # before anything slower (an MDF file's final save) happens.
            try:
                for unit in self.units.values():
                    unit.close()
            finally:
                for rec in self.recorders:
                    rec.close()
        if self.fault is not None and self.fault.unit in self.units:
            self.fault.fmu = str(self.units[self.fault.unit].path)

    def _setup(self, flag: StopFlag) -> Master:
        prep, s = self.prep, self.prep.scenario
        params = _parameters(prep, self.out)
        for name in s.fmus:
            self.units[name] = Unit(name, s.fmu_path(name), prep.descriptions[name])
        self.plan = plan = plan_system(s, self.units, prep.feeds, prep.n_steps)
        table_start = plan.tables.initial_values() if plan.tables else {}
        for name, unit in self.units.items():
            ports = ports_of(s.fmus[name].contract, unit.md)  # start values may name contract ports
            unit.instantiate(self.log, s.start_time)
            unit.set_values(params[name])
            unit.set_values(ports.fmu_values(s.fmus[name].start))
            fed = table_start.get(name)
            unit.initialize(s.start_time, prep.stop_time, ports.fmu_values(fed) if fed else None)
        self.master = master = Master(
            plan,
            self.log,
            s.start_time,
            s.step,
            s.record.block_steps,
            step_every={n: spec.step_multiple for n, spec in s.fmus.items()},
            kernel=self.kernel,
            profile=self.profile,
            stop=flag,
        )
        self.pacer, self.guard = _hooks(s, plan, self.log, prep.n_steps)
        initial = master.read_outputs()
        self.recorders = open_recorders(self.out, s, prep.stop_time, plan, self.units, params)
        for rec in self.recorders:
            rec.write_initial(s.start_time, initial)
        self.metrics = MetricsObserver(plan, s.metrics, initial)
        self.trace = _trace_check(prep, plan)
        self.progress = ProgressObserver(
            prep.stop_time - s.start_time, s.step, enabled=False if self.quiet else None
        )
        return master

    def _terminate(self) -> RunFault | None:
        t_end = self.prep.stop_time
        faults = [u.terminate(t_end) for u in self.units.values()]
        return next((f for f in faults if f is not None), None)

    def summary(self, flag: StopFlag) -> RunSummary:
        s, o = self.prep.scenario, self.outcome
        steps = o.steps if o else 0
        wall = o.wall_time if o else 0.0
        status = RunStatus.FAULT if self.fault or o is None else o.status
        values, at = self.metrics.result() if self.metrics else ({}, {})
        plan = self.plan
        timing = None
        if self.profile and self.master is not None:
            calls = self.master.stepper.call_seconds()
            timing = Timing(
                {k: round(v, 3) for k, v in calls.items()}, round(wall - sum(calls.values()), 3)
            )
        end = RunEnd(
            sim_time_s=steps * s.step,
            wall_time_s=round(wall, 3),
            realtime_factor=round(steps * s.step / wall, 2) if wall > 0 else None,
            setup_time_s=round(self.setup_time, 3),
            kernel=self._kernel_name(),
            metrics=values,
            metric_times_s=at,
            metric_extras=self.metrics.extras() if self.metrics else {},
            trace_check=self.trace.result() if self.trace else None,
            fault=self.fault.as_dict() if self.fault else None,
            realtime=self.pacer.summary() if self.pacer else None,
            limits=self.guard.summary() if self.guard else None,
            interrupted_by=flag.name,
            terminated_by=o.terminated_by if o else None,
            cycle=_cycle_info(self.prep.cycle),
            order=plan.order if plan else None,
            delayed_connections=[str(c) for c in plan.delayed] if plan else [],
            timing=timing,
        )
        rows = self.recorders[0].rows if self.recorders else 0
        return RunSummary(s.name, status, _result_files(self.prep, rows), steps, end)

    def _kernel_name(self) -> str | None:
        if self.master is None:
            return None
        return "c" if isinstance(self.master.stepper, CStepper) else "python"


def _result_files(prep: Prepared, rows: int = 0) -> ResultFiles:
    """``results.mf4`` and/or ``results.csv``, for the formats the scenario records, and the
    outputs none of them holds."""
    s = prep.scenario
    files = {fmt: f"results.{fmt}" for fmt in s.record.formats}
    left_out = unrecorded_outputs(s, prep.descriptions)
    return ResultFiles(files, s.record.interval, s.record.block_steps, rows, left_out)


def _write_json(path: Path, data: Any) -> None:
    """Whole or not at all (a kill while writing leaves the previous version)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(_finite(data), indent=2) + "\n")
    os.replace(tmp, path)


def _finite(data: Any) -> Any:
    """JSON has no NaN or infinity: such a value is written as null."""
    if isinstance(data, float) and not math.isfinite(data):
        return None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data


def _trace_check(prep: Prepared, plan: Plan) -> TraceCheckObserver | None:
    s = prep.scenario
    if prep.cycle is None or s.trace_check is None or s.metrics.velocity is None:
        return None
    actual = str(s.metrics.velocity.actual)
    return TraceCheckObserver(
        prep.cycle,
        actual,
        plan.column(actual),
        s.start_time,
        s.step,
        prep.n_steps,
        s.trace_check.speed_tolerance,
        s.trace_check.time_tolerance,
    )


def _hooks(
    scenario: Scenario, plan: Plan, log: FmuLog, n_steps: int
) -> tuple[Pacer | None, LimitGuard | None]:
    """Real-time pacing and limits, when the scenario asks for them."""
    rt = scenario.realtime
    pacer = None
    if rt.enabled:
        pacer = Pacer(scenario.step, n_steps, rt.overrun, rt.abort_after, rt.spin_us, rt.catch_up)
        gc.collect()
        gc.freeze()  # what exists now is never scanned again: shorter collector pauses
        problem = set_priority(rt.priority)
        if problem:
            logger.warning("warning: %s; running at normal priority", problem)
    guard = LimitGuard(scenario, plan, log) if scenario.limits.active else None
    return pacer, guard


def _cycle_info(cycle: DriveCycle | None) -> CycleInfo | None:
    if cycle is None:
        return None
    st = cycle.stats()
    return CycleInfo(cycle.name, st.duration_s, round(st.distance_km, 4), st.max_speed_kmh)


def _log_fault(fault: RunFault) -> None:
    """One record: the fault and the unit's last log lines under it."""
    lines = [f"fault: {fault}", *(f"  {fault.unit}: {line}" for line in fault.log[-10:])]
    logger.error("%s", "\n".join(lines))
