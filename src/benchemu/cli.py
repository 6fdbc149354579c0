"""``bench-emulator``: the test bed's hardware as a process on a CAN bus.

    bench-emulator --interface remote --channel ws://127.0.0.1:54701/ --scenario scenarios/nedc.yaml

runs the EV bench (TestBed + EV drive motor) at 1 kHz of wall time until SIGINT/SIGTERM or
``--duration``. ``--scenario`` takes the physics parameters of an offline scenario's ``testbed``
and ``powertrain`` units, so the emulated bench is the one the offline run simulates. It prints
one line ``bench-emulator: running ...`` when it is on the bus, and ``--stats FILE`` writes its
timing and frame counts as JSON when it stops.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from canbridge import CanBridgeError, load_network, open_bus
from orchestrator.cosim.realtime import set_priority
from orchestrator.logs import to_stderr

from .emulator import BenchEmulator
from .plant import PLANTS

__all__ = ["main", "default_dbc"]

UNITS = ("testbed", "powertrain", "dyno")


def default_dbc() -> Path:
    return Path(__file__).resolve().parents[2] / "dbc" / "testbed.dbc"


def _scenario_params(path: Path | None, overrides: list[str]) -> dict[str, dict[str, Any]]:
    params: dict[str, dict[str, Any]] = {u: {} for u in UNITS}
    if path is not None:
        data = yaml.safe_load(path.read_text()) or {}
        for unit in UNITS:
            spec = (data.get("fmus") or {}).get(unit) or {}
            params[unit].update(spec.get("parameters") or {})
    for text in overrides:
        key, sep, raw = text.partition("=")
        unit, dot, name = key.partition(".")
        if not sep or not dot or unit not in UNITS:
            raise ValueError(f"--set {text!r}: expected UNIT.PARAM=VALUE with UNIT in {UNITS}")
        params[unit][name] = yaml.safe_load(raw)
    return params


def _freeze(items: list[str]) -> dict[str, float]:
    out = {}
    for text in items:
        name, sep, t = text.partition("@")
        if not sep:
            raise ValueError(f"--freeze-counter {text!r}: expected MESSAGE@SECONDS")
        out[name] = float(t)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="bench-emulator", description=__doc__.split("\n\n")[0])
    p.add_argument("--interface", default="socketcan", help="python-can interface")
    p.add_argument("--channel", default="can0", help="python-can channel")
    p.add_argument("--bitrate", type=int, default=1_000_000, help="bit/s (0: the interface's)")
    p.add_argument("--dbc", type=Path, default=None, help="bench DBC (default dbc/testbed.dbc)")
    p.add_argument("--plant", choices=sorted(PLANTS), default="ev")
    p.add_argument("--scenario", type=Path, help="take testbed/powertrain parameters from it")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="UNIT.P=V")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument("--step", type=float, default=0.001, help="s (1 kHz)")
    p.add_argument("--stats", type=Path, help="write timing and frame counts here at the end")
    p.add_argument(
        "--priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority 1..99 (hardware is never late; needs root); 0: normal",
    )
    p.add_argument(
        "--freeze-counter",
        action="append",
        default=[],
        metavar="MESSAGE@SECONDS",
        help="fault injection: the message's alive counter stops moving that many seconds "
        "after the controller's first frame",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    with to_stderr():  # the orchestrator's log records (its real-time pacer) on stderr
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    try:
        params = _scenario_params(args.scenario, args.overrides)
        network = load_network(args.dbc or default_dbc())
        plant = PLANTS[args.plant](params, args.step)
        freeze = _freeze(args.freeze_counter)
        bus = open_bus(args.interface, args.channel, args.bitrate)
    except (CanBridgeError, ValueError, OSError, TypeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    problem = set_priority(args.priority)
    if problem:
        print(f"warning: {problem}; running at normal priority", file=sys.stderr)
    stop = {"signal": 0}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["signal"] = signum

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, on_signal)
    try:
        emulator = BenchEmulator(network, plant, bus, args.step, freeze)
        n = None if args.duration is None else int(round(args.duration / args.step))
        print(
            f"bench-emulator: running the {args.plant} bench on {args.interface} {args.channel}",
            flush=True,
        )
        emulator.run(n, lambda: stop["signal"] != 0)
    except CanBridgeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    finally:
        bus.shutdown()
    stats = emulator.stats()
    if args.stats:
        args.stats.write_text(json.dumps(stats, indent=2) + "\n")
    rt = stats["realtime"]
    print(
        f"bench-emulator: stopped after {stats['steps']} steps; overruns {rt['overruns']}, "
        f"jitter p99 {rt['jitter_p99_us']} us",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
