"""``orchestrate sweep SCENARIO``: run a scenario's ``sweep:`` variants in parallel."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from orchestrator.cli.args import add_run_options

__all__ = ["add_subparser"]


def add_subparser(sub: Any) -> None:
    p = sub.add_parser("sweep", help="run the variants of a scenario's sweep: section in parallel")
    p.add_argument("scenario", type=Path, help="scenario YAML file with a sweep: section")
    add_run_options(p, "sweep")
    p.add_argument(
        "--workers", type=int, metavar="N", help="worker processes (default: one per core)"
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the variants on this Dask distributed scheduler (needs the [dask] extra)",
    )
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from orchestrator.errors import InputError
    from orchestrator.sweep.runner import SweepOptions, run_sweep

    if args.workers is not None and args.workers < 1:
        raise InputError("--workers must be at least 1")
    opts = SweepOptions(
        out=args.out,
        overwrite=args.overwrite,
        workers=args.workers,
        scheduler=args.scheduler,
        plots=not args.no_plots,
        quiet=args.quiet,
    )
    sweep = run_sweep(args.scenario, args.overrides, opts)
    if args.json:
        print(json.dumps(sweep, indent=2))
    elif not args.quiet:
        print(_table(sweep, args.out or Path("results") / sweep["scenario"]))
    statuses = {row["status"] for row in sweep["variants"]}
    return 0 if statuses == {"ok"} else 1


def _table(sweep: dict[str, Any], out: Path) -> str:
    lines = [
        f"sweep {sweep['scenario']}: {len(sweep['variants'])} variants in "
        f"{sweep['wall_time_s']:.1f} s ({sweep['realtime_factor']}x real time, aggregate)",
        f"  {'variant':<28} {'speed r/min':>11} {'speed %':>8} {'torque N*m':>10} "
        f"{'torque %':>8}  status",
    ]
    for row in sweep["variants"]:
        m = row["metrics"]

        def g(key: str, m: dict[str, Any] = m) -> float:
            return float(m.get(key, float("nan")))

        lines.append(
            f"  {row['name']:<28} {g('dyno_speed_error_max_rpm'):>11.3f} "
            f"{g('speed_error_max_pct'):>8.2f} {g('torque_error_max_Nm'):>10.3f} "
            f"{g('torque_error_max_pct'):>8.1f}  {row['status']}"
        )
    lines.append(f"  results in {out} (sweep.json, report.md)")
    return "\n".join(lines)
