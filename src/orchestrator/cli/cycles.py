"""``orchestrate cycles``: the built-in drive cycles with their duration, distance and top speed."""

from __future__ import annotations

import argparse
import json
from typing import Any

from benchphysics.cycles import CATALOGUE

__all__ = ["add_subparser"]


def add_subparser(sub: Any) -> None:
    p = sub.add_parser("cycles", help="list the built-in drive cycles")
    p.add_argument("--json", action="store_true", help="print the list as JSON")
    p.set_defaults(func=_cmd_cycles)


def _rows() -> list[dict[str, Any]]:
    rows = []
    for name, entry in CATALOGUE.items():
        cycle = entry.build()
        st = cycle.stats()
        rows.append(
            {
                "name": name,
                "title": cycle.name,
                "duration_s": st.duration_s,
                "distance_km": round(st.distance_km, 3),
                "max_speed_kmh": round(st.max_speed_kmh, 1),
                "source": entry.source,
            }
        )
    return rows


def _cmd_cycles(args: argparse.Namespace) -> int:
    rows = _rows()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'name':<8} {'cycle':<14} {'duration':>9} {'distance':>9} {'top speed':>10}  source")
    for r in rows:
        print(
            f"{r['name']:<8} {r['title']:<14} {r['duration_s']:>7.0f} s {r['distance_km']:>6.3f} km"
            f" {r['max_speed_kmh']:>5.1f} km/h  {r['source']}"
        )
    print("use one as `cycle: NAME` in a scenario, or give a CSV file with time_s,speed_kmh")
    return 0
