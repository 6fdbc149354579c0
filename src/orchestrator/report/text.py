"""Human-readable output of a run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from orchestrator.observers.tracecheck import format_trace_check

__all__ = ["format_summary"]

_ROWS = [
    ("velocity_error_max_kmh", "velocity error (cycle vs vehicle)", "km/h"),
    ("dyno_speed_error_max_rpm", "dyno speed error (target vs actual)", "r/min"),
    ("speed_error_max_pct", "dyno speed error, relative", "%"),
    ("torque_error_max_Nm", "torque error (T_t vs shaft torque)", "N*m"),
    ("torque_error_max_pct", "torque error, relative", "%"),
    ("distance_km", "distance", "km"),
    ("velocity_error_max_part_load_kmh", "velocity error outside full load", "km/h"),
    ("full_load_share_pct", "time at full load", "%"),
    ("regen_energy_kWh", "regenerated energy", "kWh"),
    ("engine_start_time_s", "engine start: command to idle", "s"),
    ("engine_start_overshoot_rpm", "engine speed above idle, running", "r/min"),
    ("engine_idle_band_rpm", "engine idle: largest deviation", "r/min"),
    ("engine_idle_mean_rpm", "engine idle: mean speed", "r/min"),
    ("engine_stop_time_s", "engine stop: command to standstill", "s"),
]


def format_summary(summary: dict[str, Any], out: Path | None = None) -> str:
    rtf = summary.get("realtime_factor")
    lines = [
        f"scenario {summary['scenario']}: {summary['status']}"
        f"  {summary['steps']} steps, {summary['sim_time_s']:.1f} s simulated in "
        f"{summary['wall_time_s']:.1f} s" + (f" ({rtf}x real time)" if rtf else "")
    ]
    metrics = summary.get("metrics", {})
    at = summary.get("metric_times_s", {})
    for key, label, unit in _ROWS:
        if key in metrics:
            when = f"  at t = {at[key]:.2f} s" if key in at else ""
            lines.append(f"  {label:<38} {metrics[key]:>10.3f} {unit:<5}{when}")
    cycle = summary.get("cycle")
    if cycle and "distance_km" in metrics:
        lines.append(f"  {'cycle distance':<38} {cycle['distance_km']:>10.3f} km")
    counts = summary.get("event_counts")
    if counts:
        lines.append("  events: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if summary.get("trace_check"):
        lines += ["  " + line for line in format_trace_check(summary["trace_check"])]
    rt = summary.get("realtime")
    if rt:
        lines.append(
            f"  real time: {rt['overruns']} overruns, jitter p50/p99/max "
            f"{rt['jitter_p50_us']}/{rt['jitter_p99_us']}/{rt['jitter_max_us']} us, "
            f"compute p99 {rt['compute_p99_us']} us, slipped {rt['slipped_ms']} ms"
        )
    for sig, lim in (summary.get("limits") or {}).items():
        if lim["clamped_steps"]:
            lines.append(
                f"  limit {lim['limit']}: {sig} clamped to +-{lim['max']:g} in "
                f"{lim['clamped_steps']} steps (peak request {lim['peak_requested']:.6g})"
            )
    if summary.get("fault"):
        f = summary["fault"]
        lines.append(f"  fault: {f['unit']} {f['call']} at t = {f['time_s']:.3f} s: {f['reason']}")
    if out is not None:
        lines.append(f"  results in {out}")
    return "\n".join(lines)


def _md_metrics(summary: dict[str, Any]) -> list[str]:
    metrics = summary.get("metrics", {})
    at = summary.get("metric_times_s", {})
    lines = ["| metric | key | value | unit | at t [s] |", "|---|---|---:|---|---:|"]
    for key, label, unit in _ROWS:
        if key in metrics:
            when = f"{at[key]:.3f}" if key in at else ""
            lines.append(f"| {label} | `{key}` | {metrics[key]:.3f} | {unit} | {when} |")
    return lines


def _write(folder: Path, lines: list[str], figures: list[Path]) -> Path:
    """``report.md``: the lines, then the figures (PNG files beside it)."""
    if figures:
        lines = [*lines, "", "## Figures", ""]
        for p in figures:
            lines += [f"![{p.stem}]({p.name})", ""]
    path = folder / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path


def write_run_report(folder: Path, summary: dict[str, Any], figures: list[Path]) -> Path:
    """``report.md``: one page with the run's facts, metric table and figures."""
    s = summary
    lines = [
        f"# Run `{s.get('scenario')}`: {s.get('status')}",
        "",
        f"{s.get('steps')} steps, {s.get('sim_time_s', 0):.1f} s simulated in "
        f"{s.get('wall_time_s', 0):.1f} s ({s.get('realtime_factor')}x real time). "
        "Metrics are evaluated at every step and defined in docs/metrics.md.",
        "",
        *_md_metrics(s),
    ]
    cycle = s.get("cycle")
    if cycle:
        lines += [
            "",
            f"Cycle {cycle['name']}: {cycle['duration_s']:.0f} s, {cycle['distance_km']:.3f} km, "
            f"up to {cycle['max_speed_kmh']:.0f} km/h.",
        ]
    if s.get("fault"):
        f = s["fault"]
        where = f"{f['unit']} {f['call']} at t = {f['time_s']:.3f} s"
        lines += ["", f"**Fault**: {where}: {f['reason']}"]
    return _write(folder, lines, figures)


_SWEEP_COLS = [
    ("dyno_speed_error_max_rpm", "speed diff. [r/min]", "{:.2f}"),
    ("speed_error_max_pct", "speed diff. [%]", "{:.2f}"),
    ("torque_error_max_Nm", "torque diff. [N·m]", "{:.2f}"),
    ("torque_error_max_pct", "torque diff. [%]", "{:.1f}"),
    ("velocity_error_max_kmh", "velocity diff. [km/h]", "{:.2f}"),
]


def _cell(value: Any, fmt: str) -> str:
    return fmt.format(value) if isinstance(value, (int, float)) else "–"


def _yaml_text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def write_sweep_report(folder: Path, sweep: dict[str, Any], figures: list[Path]) -> Path:
    """``report.md`` of a sweep: every variant's metrics, each beside its reference value."""
    refs = {k for row in sweep["variants"] for k in row.get("reference", {})}
    head = ["variant", "overrides"]
    for key, label, _fmt in _SWEEP_COLS:
        head += [label] + (
            ["reference [%]" if key.endswith("_pct") else "reference"] if key in refs else []
        )
    head += ["status", "wall [s]"]
    lines = [
        f"# Sweep `{sweep['scenario']}`",
        "",
        f"{len(sweep['variants'])} variants on {_backend(sweep['backend'])}: "
        f"{sweep['sim_time_s']:.0f} s simulated in {sweep['wall_time_s']:.1f} s of wall time "
        f"({sweep['realtime_factor']}x real time, aggregate). Metrics: docs/metrics.md "
        "(maxima over every step; percentages relative to the reference at that instant, "
        "absolute values beside them).",
        "",
        "| " + " | ".join(head) + " |",
        "|---|---|" + "---:|" * (len(head) - 4) + "---|---:|",
    ]
    for row in sweep["variants"]:
        m, ref = row.get("metrics", {}), row.get("reference", {})
        sets = ", ".join(f"`{k}={_yaml_text(v)}`" for k, v in row["overrides"].items())
        cells = [f"[{row['name']}]({row['results']}/report.md)", sets]
        for key, _label, fmt in _SWEEP_COLS:
            cells.append(_cell(m.get(key), fmt))
            if key in refs:
                cells.append(_cell(ref.get(key), "{:g}"))
        cells += [str(row.get("status")), _cell(row.get("wall_time_s"), "{:.1f}")]
        lines.append("| " + " | ".join(cells) + " |")
    if sweep.get("reference_source"):
        lines += ["", f"Reference values: {sweep['reference_source']}."]
    if sweep.get("notes"):
        lines += ["", str(sweep["notes"]).strip()]
    return _write(folder, lines, figures)


def _backend(b: dict[str, Any]) -> str:
    if b.get("kind") == "dask":
        return f"the Dask cluster at {b.get('scheduler')}"
    return f"{b.get('workers')} worker processes"
