"""Options that ``orchestrate run`` and ``orchestrate sweep`` share."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["add_run_options"]


def add_run_options(p: Any, what: str) -> None:
    """--set, --out, --overwrite, --quiet, --json, --no-plots; ``what``: "run" or "sweep"."""
    every = " for every variant, before its own" if what == "sweep" else ""
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a parameter (UNIT.PARAM=VALUE) or a scenario key (stop_time=60){every};"
        " repeatable",
    )
    p.add_argument("--out", type=Path, help=f"{what} folder (default: results/<scenario name>)")
    p.add_argument("--overwrite", action="store_true", help=f"replace an existing {what} folder")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    summary = "sweep.json" if what == "sweep" else "the summary as JSON"
    p.add_argument("--json", action="store_true", help=f"print {summary}")
    p.add_argument("--no-plots", action="store_true", help="draw no figures")
