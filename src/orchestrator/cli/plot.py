"""``orchestrate plot RESULTS_DIR``: draw the figures of a run or a sweep (PNG, matplotlib)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["add_subparser"]


def add_subparser(sub: Any) -> None:
    p = sub.add_parser("plot", help="draw the figures of a run's or a sweep's results folder")
    p.add_argument("results", type=Path, help="results folder of a run or of a sweep")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args: argparse.Namespace) -> int:
    from orchestrator.report.plots import plot_results

    paths = plot_results(args.results)
    if not args.quiet:
        for p in paths:
            print(p)
    return 0
