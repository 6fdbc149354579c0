"""``python -m bench`` (``make bench``): measure, print the table, write bench/results.json.

Three parts, each selectable with ``--only``:

* ``synthetic``: the five-FMU ring (bench/synthetic.yaml) run by every runner;
* ``nedc``: scenarios/nedc.yaml by the orchestrator and by the raw-FMI floor, plus one profiled
  orchestrator run for the share of FMU calls;
* ``memory``: the orchestrator's peak RSS on a shorter NEDC run, beside that of the full runs.

``--quick`` shortens everything (one repeat, 10 s ring, 60 s NEDC, 30 s vs 60 s memory) to check
the harness while developing; its numbers are not the benchmark.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import sys
from pathlib import Path
from typing import Any

from .harness import TOLERANCE, Launcher, Series, deviation, machine_info
from .orchestrated import supports_profile
from .report import fmu_share, format_report, summarize
from .synthetic import ROOT, SCENARIO, build_fmus

NEDC = ROOT / "scenarios" / "nedc.yaml"
SYNTHETIC_RUNNERS = [
    "floor",
    "orchestrator",
    "orchestrator-py",
    "naive",
    "floor-fmpy",
    "floor-c",
    "ecospy",
    "libcosimpy",
    "python",
    "python-jacobi",
]
NEDC_RUNNERS = ["floor", "orchestrator", "floor-c"]
GS_REFERENCE, JACOBI_REFERENCE = "python", "python-jacobi"
MEMORY_LIMIT_MB = 500.0


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for pkg in ("fmpy", "pythonfmu", "numpy", "ecospy", "libcosimpy"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _system_info(path: Path, overrides: list[str]) -> dict[str, Any]:
    import tempfile

    from .system import load_system

    with tempfile.TemporaryDirectory() as tmp:
        s = load_system(path, Path(tmp), overrides)
    return {
        "scenario": str(path.relative_to(ROOT)),
        "steps": s.n_steps,
        "step_s": s.step,
        "sim_time_s": s.stop_time - s.start_time,
        "fmus": len(s.order),
        "connections": len(s.links),
        "overrides": overrides,
    }


def _interleaved(
    launcher: Launcher, what: str, runners: list[str], scenario: Path, stop: float | None, n: int
) -> tuple[dict[str, Any], dict[str, Series]]:
    """The system's description and ``n`` runs of every runner, all runners once per round."""
    overrides = [f"stop_time={stop}"] if stop else []
    info = _system_info(scenario, overrides)
    series = {name: Series(name) for name in runners}
    for r in range(n):
        print(f"{what}, repeat {r + 1}/{n}", file=sys.stderr)
        for s in series.values():
            launcher.series(s, scenario, overrides)
    return info, series


def run_synthetic(launcher: Launcher, repeats: int, stop: float | None) -> dict[str, Any]:
    info, series = _interleaved(
        launcher, "synthetic ring", SYNTHETIC_RUNNERS, SCENARIO, stop, repeats
    )
    refs = {n: JACOBI_REFERENCE if n in ("ecospy", "libcosimpy") else GS_REFERENCE for n in series}
    refs.pop(GS_REFERENCE)
    refs.pop(JACOBI_REFERENCE)
    info["runners"] = summarize(series, refs, info["sim_time_s"])
    gs, jac = series[GS_REFERENCE], series[JACOBI_REFERENCE]
    if gs.ok and jac.ok:
        info["scheme_difference"] = deviation(jac.runs[0]["samples"], gs.runs[0]["samples"])
    info["tolerance"] = TOLERANCE
    return info


def run_nedc(launcher: Launcher, repeats: int, stop: float | None) -> dict[str, Any]:
    info, series = _interleaved(launcher, "NEDC", NEDC_RUNNERS, NEDC, stop, repeats)
    overrides = info["overrides"]
    refs = {"floor": "orchestrator", "floor-c": "orchestrator"}
    info["runners"] = summarize(series, refs, info["sim_time_s"])
    profiled: dict[str, Any] | None = None
    if supports_profile():
        print("NEDC, profiled orchestrator run", file=sys.stderr)
        prof = Series("orchestrator-profile")
        launcher.series(prof, NEDC, overrides, samples=False)
        profiled = prof.runs[0] if prof.ok else None
    info["share"] = fmu_share(info["runners"], profiled)
    return info


def run_memory(launcher: Launcher, full_sim_s: float, stops: list[float]) -> dict[str, Any]:
    """Peak RSS of orchestrator NEDC runs of increasing length, each run alike: the timed full
    runs also read their samples back for the trajectory check, which is the harness's memory,
    not the orchestrator's, so the full length is run once more without it."""
    runs = []
    for stop in sorted({*stops, full_sim_s}):
        print(f"memory, NEDC to {stop:g} s", file=sys.stderr)
        s = Series("orchestrator")
        launcher.series(s, NEDC, [f"stop_time={stop}"], samples=False)
        if s.ok:
            runs.append({"sim_time_s": stop, "peak_rss_mb": round(s.peak_rss_mb(), 1)})
    if len(runs) < 2:
        return {"runs": runs, "growth_mb": 0.0, "extra_sim_time_s": 0.0, "below_limit": False}
    return {
        "runs": runs,
        "growth_mb": round(runs[-1]["peak_rss_mb"] - runs[0]["peak_rss_mb"], 1),
        "extra_sim_time_s": runs[-1]["sim_time_s"] - runs[0]["sim_time_s"],
        "below_limit": all(r["peak_rss_mb"] < MEMORY_LIMIT_MB for r in runs),
        "limit_mb": MEMORY_LIMIT_MB,
    }


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="runs per runner (median; default 3)")
    p.add_argument("--nedc-repeats", type=int, help="runs of the full NEDC (default: --repeats)")
    p.add_argument("--cpu", type=int, default=0, help="core every run is pinned to (default 0)")
    p.add_argument("--only", action="append", choices=["synthetic", "nedc", "memory"])
    p.add_argument("--synthetic-stop", type=float, help="s simulated on the ring (default 60)")
    p.add_argument("--nedc-stop", type=float, help="s of NEDC (default: the whole 1180 s)")
    p.add_argument(
        "--memory-stop", type=float, action="append", help="shorter NEDC length(s) (default 300)"
    )
    p.add_argument("--quick", action="store_true", help="short runs to check the harness")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results.json")
    p.add_argument("--show", type=Path, metavar="JSON", help="print a stored result and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.show:
        print(format_report(json.loads(args.show.read_text())))
        return 0
    if args.quick:
        args.repeats = args.nedc_repeats = 1
        args.synthetic_stop = args.synthetic_stop or 10.0
        args.nedc_stop = args.nedc_stop or 60.0
        args.memory_stop = args.memory_stop or [30.0]
    parts = args.only or ["synthetic", "nedc", "memory"]
    build_fmus()
    launcher = Launcher(args.cpu)
    results: dict[str, Any] = {"meta": machine_info()}
    nedc_repeats = args.nedc_repeats or args.repeats
    results["meta"].update(
        {
            "cpu": args.cpu,
            "repeats": args.repeats,
            "nedc_repeats": nedc_repeats,
            "versions": _versions(),
        }
    )
    if "synthetic" in parts:
        results["synthetic"] = run_synthetic(launcher, args.repeats, args.synthetic_stop)
    if "nedc" in parts:
        results["nedc"] = run_nedc(launcher, nedc_repeats, args.nedc_stop)
    if "memory" in parts:
        full_sim = args.nedc_stop or _system_info(NEDC, [])["sim_time_s"]
        results["memory"] = run_memory(launcher, full_sim, args.memory_stop or [300.0])
    results["meta"]["uptime_after"] = machine_info()["uptime"]
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(format_report(results))
    print(f"\nwritten: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
