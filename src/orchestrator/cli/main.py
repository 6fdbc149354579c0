"""``orchestrate``: run, check and inspect test-bed scenarios.

``orchestrate SCENARIO`` is short for ``orchestrate run SCENARIO``. Bad input prints
``error: ...`` and exits 2; a fault during a run exits 1; an interrupted run exits 130 (SIGINT)
or 143 (SIGTERM), also when a real-time run records the signal as its fault. ``--debug`` shows
the traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from orchestrator.cli import cycles as cmd_cycles
from orchestrator.cli import plot as cli_plot
from orchestrator.cli import ssp as cmd_ssp
from orchestrator.cli import sweep as cli_sweep
from orchestrator.cli.args import add_run_options
from orchestrator.errors import OrchestratorError
from orchestrator.logs import to_stderr

__all__ = ["main"]

_EXIT_INTERRUPTED = {"SIGINT": 130, "SIGTERM": 143}


def _add_run(sub: Any) -> None:
    p = sub.add_parser("run", help="run a scenario (the default command)")
    p.add_argument("scenario", type=Path, help="scenario YAML file or SSP archive (.ssp)")
    add_run_options(p, "run")
    p.add_argument(
        "--kernel",
        choices=["auto", "c", "python"],
        default="auto",
        help="stepping loop: the C kernel (auto: when built) or the Python one",
    )
    p.add_argument(
        "--profile", action="store_true", help="time each unit's FMI calls (summary: timing)"
    )
    p.add_argument("--realtime", action="store_true", help="pace the steps to the wall clock (HIL)")
    p.set_defaults(func=_cmd_run)


def _add_check(sub: Any) -> None:
    p = sub.add_parser("check", help="check a scenario against its FMUs without running it")
    p.add_argument("scenario", type=Path)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(func=_cmd_check)


def _cmd_run(args: argparse.Namespace) -> int:
    from orchestrator.report.text import format_summary
    from orchestrator.run.runner import default_out_dir, prepare, run_scenario

    overrides = args.overrides + (["realtime.enabled=true"] if args.realtime else [])
    prep = prepare(args.scenario, overrides)
    out = args.out or default_out_dir(prep.scenario)
    summary = run_scenario(
        prep,
        out,
        overwrite=args.overwrite,
        quiet=args.quiet,
        kernel=args.kernel,
        profile=args.profile,
    )
    if not args.no_plots and summary.get("steps"):
        from orchestrator.report.plots import plot_run

        plot_run(out)  # after the run, outside the master loop
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        print(format_summary(summary, out))
    by = summary.get("interrupted_by") or ""
    if summary["status"] == "fault":
        return _EXIT_INTERRUPTED.get(by, 1)
    if summary["status"] == "interrupted":
        return _EXIT_INTERRUPTED.get(by, 130)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from orchestrator.cosim.system import stepping
    from orchestrator.run.runner import prepare

    prep = prepare(args.scenario, args.overrides)
    scenario = prep.scenario
    order, delayed = stepping(scenario)
    print(
        f"{args.scenario}: ok, {len(scenario.fmus)} FMUs, {len(scenario.connections)} connections"
    )
    print(f"  steps: {prep.n_steps} of {scenario.step} s")
    print(f"  order: {' -> '.join(order)}")
    for c in delayed:
        print(f"  one step delayed: {c}")
    for f in prep.feeds:
        how = "interpolated" if f.interpolated else "held"
        k = f.shift_steps
        shift = f", time_shift {k} step{'' if abs(k) == 1 else 's'}" if k else ""
        col = f.column
        print(f"  from a table: {col.file.name}:{col.name} -> {f.signal} ({how}{shift})")
    for line in _conversions(prep):
        print(f"  {line}")
    return 0


def _conversions(prep: Any) -> list[str]:
    """The contract ports under other names or units, and what each connection does to a value
    on its way (``scale * value + offset``, planned once: docs/scenarios.md)."""
    from orchestrator.fmi.unit import unit_of
    from orchestrator.scenario.ports import connection_map

    lines = []
    for unit, ports in prep.ports.items():
        own = {v.name: v for v in prep.descriptions[unit].modelVariables}
        for port, fmu_name in ports.fmu_names.items():
            var, theirs = ports.variables[port], own[fmu_name]
            lin = ports.to_fmu.get(port) or ports.from_fmu.get(port)
            arrow = "<-" if var.causality == "output" else "->"
            how = f" [{unit_of(var)} {arrow} {unit_of(theirs)}]: {_linear(lin)}" if lin else ""
            print_name = f"{unit}.{port} {arrow} the FMU's {fmu_name}{how}"
            lines.append(f"port: {print_name}")
    for c in prep.scenario.connections:
        lin = connection_map(c, prep.ports[c.src.unit], prep.ports[c.dst.unit])
        if not isinstance(lin, str) and not lin.is_identity:
            lines.append(f"converted: {c}: {_linear(lin)}")
    return lines


def _linear(lin: Any) -> str:
    text = f"{lin.factor!r} * value"
    return text + (f" + {lin.offset!r}" if lin.offset else "")


# One entry per subcommand: name -> function that adds its subparser (cantools' pattern). A new
# command lives in its own module with an ``add_subparser(subparsers)`` and is listed here.
COMMANDS: dict[str, Callable[[Any], None]] = {
    "run": _add_run,
    "check": _add_check,
    "cycles": cmd_cycles.add_subparser,
    "export-ssp": cmd_ssp.add_subparser,
    "sweep": cli_sweep.add_subparser,
    "plot": cli_plot.add_subparser,
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="orchestrate", description="Software dynamometer test bed: FMI co-simulation master."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in COMMANDS.values():
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    code = _main(list(sys.argv[1:] if argv is None else argv))
    from orchestrator.fmi.unit import fatal_seen

    if argv is None and fatal_seen():
        # After fmi2Fatal the interpreter may be corrupted (pythonfmu); everything is on disk:
        # leave without the interpreter's clean-up, which could crash and hide the exit code.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _main(argv: list[str]) -> int:
    debug = "--debug" in argv
    args_wo_debug = [a for a in argv if a != "--debug"]
    if args_wo_debug and args_wo_debug[0] not in COMMANDS and not args_wo_debug[0].startswith("-"):
        args_wo_debug.insert(0, "run")
    parser = build_parser()
    args = parser.parse_args(args_wo_debug)
    args.debug = debug
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    # The library's log records (faults, limit clamps, warnings) on stderr, even with --quiet,
    # which hides info notes only.
    level = logging.WARNING if getattr(args, "quiet", False) else logging.INFO
    try:
        with to_stderr(level):
            return int(args.func(args))
    except OrchestratorError as e:
        if debug:
            traceback.print_exc()
        print(f"error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
