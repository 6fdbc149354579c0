"""``orchestrate export-ssp SCENARIO OUT.ssp``: the scenario as an SSP 1.0 archive."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["add_subparser"]


def add_subparser(sub: Any) -> None:
    p = sub.add_parser(
        "export-ssp", help="write a scenario with its FMUs and parameters as an SSP 1.0 archive"
    )
    p.add_argument("scenario", type=Path, help="scenario YAML file (or an SSP archive)")
    p.add_argument("out", type=Path, help="the .ssp file to write")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from orchestrator.errors import InputError
    from orchestrator.formats.ssp import export_ssp
    from orchestrator.scenario.ssp import load_any

    if args.out.suffix.lower() != ".ssp":
        raise InputError(f"{args.out}: an SSP archive's name ends in .ssp")
    scenario = load_any(args.scenario, args.overrides)
    out = export_ssp(scenario, args.out)
    print(f"wrote {out}: {len(scenario.fmus)} FMUs, {len(scenario.connections)} connections")
    return 0
