"""Figures of a run (the paper's Figs. 9-11) and of a sweep (Figs. 12 and 13), as PNG files.

Drawn with matplotlib's object API (``Figure``, no pyplot state, Agg canvas), after the run,
from the files in its results folder: ``results.mf4`` (or ``results.csv``) for the signals and
``scenario.json`` for which signals play which role (its ``metrics:`` section), so a swapped-in
powertrain is plotted the same way. Speeds are shown in km/h (vehicle) and r/min (shaft), torques
in N*m.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from benchphysics.units import RPM_PER_RAD_S
from orchestrator.errors import InputError

__all__ = ["plot_run", "plot_sweep", "plot_results", "RunData", "load_run"]

_SCALE = {"m/s": (3.6, "km/h"), "rad/s": (RPM_PER_RAD_S, "r/min")}
_DPI = 120
_REF_STYLE: dict[str, Any] = {"color": "tab:blue", "lw": 1.2}
_ACT_STYLE: dict[str, Any] = {"color": "tab:orange", "lw": 1.0, "ls": "--"}
_ERR_STYLE: dict[str, Any] = {"color": "tab:red", "lw": 0.7, "alpha": 0.8}


@dataclass
class RunData:
    """A results folder read back: time and named columns in display units."""

    folder: Path
    summary: dict[str, Any]
    scenario: dict[str, Any]
    time: np.ndarray
    columns: dict[str, np.ndarray]
    units: dict[str, str]

    def signal(self, role: str, which: str) -> str | None:
        """Column of the metrics role (``velocity``, ``dyno_speed``, ``torque``) if recorded."""
        spec = (self.scenario.get("metrics") or {}).get(role) or {}
        sig = spec.get(which)
        if isinstance(sig, dict):  # scenario.json of older runs: {"unit": ..., "var": ...}
            sig = f"{sig['unit']}.{sig['var']}"
        return sig if sig in self.columns else None

    def window(self, start: float, stop: float) -> RunData:
        keep = (self.time >= start) & (self.time <= stop)
        cols = {k: v[keep] for k, v in self.columns.items()}
        return RunData(self.folder, self.summary, self.scenario, self.time[keep], cols, self.units)


def has_results(folder: Path) -> bool:
    return (folder / "results.mf4").is_file() or (folder / "results.csv").is_file()


def _signals(folder: Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str]]:
    """Times, samples and units of the recorded signals: results.mf4, else results.csv."""
    if (folder / "results.mf4").is_file():
        from orchestrator.results.mdf import read_group

        return read_group(folder / "results.mf4", "recorded")
    with open(folder / "results.csv") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(folder / "results.csv", delimiter=",", skiprows=1, ndmin=2)
    samples, units = {}, {}
    for i, head in enumerate(header[1:], start=1):
        name, _, unit = head.partition(" [")
        samples[name], units[name] = data[:, i], unit.rstrip("]")
    return data[:, 0], samples, units


def load_run(folder: Path) -> RunData:
    """Read a run's results folder (summary.json, scenario.json, results.mf4 or .csv)."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        scenario = json.loads((folder / "scenario.json").read_text())
        time, samples, raw_units = _signals(folder)
    except (OSError, ValueError, KeyError) as e:
        raise InputError(f"{folder}: not a complete results folder ({e})") from None
    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, values in samples.items():
        scale, shown = _SCALE.get(raw_units[name], (1.0, raw_units[name]))
        columns[name] = np.asarray(values, dtype=float) * scale
        units[name] = shown.replace("N.m", "N·m")
    return RunData(folder, summary, scenario, np.asarray(time, dtype=float), columns, units)


_MAX_POINTS = 4000  # per line: about two per pixel column at 120 dpi


def _envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most _MAX_POINTS points that keep every bin's minimum and maximum (peaks stay drawn)."""
    n = len(y)
    if n <= _MAX_POINTS:
        return t, y
    per = -(-n // (_MAX_POINTS // 2))
    m = n // per * per
    rows = y[:m].reshape(-1, per)
    base = np.arange(0, m, per)
    lo, hi = base + rows.argmin(axis=1), base + rows.argmax(axis=1)
    idx = np.sort(np.concatenate([lo, hi, np.arange(m, n)]))
    return t[idx], y[idx]


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, **style: Any) -> Any:
    return ax.plot(*_envelope(t, y), **style)[0]


def _new(rows: int, height: float = 3.0, width: float = 10.0) -> Figure:
    return Figure(figsize=(width, height * rows), dpi=_DPI, layout="constrained")


def _pair(ax: Axes, run: RunData, role: str, labels: tuple[str, str], err_axis: bool) -> None:
    """Reference and actual of a metrics role on ``ax``; their difference on a second axis."""
    ref, act = run.signal(role, "reference"), run.signal(role, "actual")
    if ref is None or act is None:
        ax.text(0.5, 0.5, f"{role}: signals not recorded", ha="center", transform=ax.transAxes)
        return
    unit = run.units[ref]
    _line(ax, run.time, run.columns[ref], label=labels[0], **_REF_STYLE)
    _line(ax, run.time, run.columns[act], label=labels[1], **_ACT_STYLE)
    ax.set_ylabel(f"{_quantity(role)} [{unit}]")
    ax.grid(True, alpha=0.3)
    handles, names = ax.get_legend_handles_labels()
    if err_axis:
        twin = ax.twinx()
        err = run.columns[ref] - run.columns[act]
        line = _line(twin, run.time, err, label="difference (target − actual)", **_ERR_STYLE)
        twin.set_ylabel(f"difference [{unit}]", color=_ERR_STYLE["color"])
        twin.tick_params(axis="y", labelcolor=_ERR_STYLE["color"])
        lim = max(float(np.max(np.abs(err))) if len(err) else 0.0, 1e-9) * 1.15
        twin.set_ylim(-lim, lim)
        handles.append(line)
        names.append(line.get_label())
    ax.legend(handles, names, loc="upper left", fontsize=8)


def _quantity(role: str) -> str:
    return {"velocity": "velocity", "dyno_speed": "dyno speed", "torque": "torque"}[role]


def _max_note(run: RunData, key: str, unit: str) -> str:
    m, at = run.summary.get("metrics", {}), run.summary.get("metric_times_s", {})
    if key not in m:
        return ""
    when = f" at t = {at[key]:.2f} s" if key in at else ""
    return f" (max |difference| {m[key]:.2f} {unit}{when})"


def _pedals(ax: Axes, run: RunData) -> None:
    ref = run.signal("velocity", "reference")
    driver = ref.split(".", 1)[0] if ref else "driver"
    drawn = False
    for var, color in (("accel_pedal", "tab:green"), ("brake_pedal", "tab:purple")):
        name = f"{driver}.{var}"
        if name in run.columns:
            label = var.replace("_", " ")
            _line(ax, run.time, run.columns[name], color=color, lw=0.9, label=label)
            drawn = True
    ax.set_ylabel("pedal position [0..1]")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(True, alpha=0.3)
    if drawn:  # a run that records no pedals gets an empty, labelled axis
        ax.legend(loc="upper left", fontsize=8)


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path)
    return path


def fig9(run: RunData) -> Figure:
    fig = _new(2, height=2.8)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    _pair(top, run, "velocity", ("cycle velocity", "actual velocity"), err_axis=True)
    note = _max_note(run, "velocity_error_max_kmh", "km/h")
    top.set_title("Fig. 9: cycle vs actual velocity" + note)
    _pedals(bottom, run)
    bottom.set_xlabel("time [s]")
    return fig


def fig10(run: RunData) -> Figure:
    fig = _new(1, height=4.0)
    ax = fig.subplots()
    _pair(ax, run, "dyno_speed", ("target speed ω_cm", "actual dyno speed ω_b"), err_axis=True)
    ax.set_title(
        "Fig. 10: target vs actual dyno speed" + _max_note(run, "dyno_speed_error_max_rpm", "r/min")
    )
    ax.set_xlabel("time [s]")
    return fig


def fig11(run: RunData) -> Figure:
    fig = _new(1, height=4.0)
    ax = fig.subplots()
    _pair(ax, run, "torque", ("theoretical resistance torque T_t", "drive torque T_p"), True)
    ax.set_title(
        "Fig. 11: theoretical resistance torque vs drive torque"
        + _max_note(run, "torque_error_max_Nm", "N·m")
    )
    ax.set_xlabel("time [s]")
    return fig


RUN_FIGURES = {
    "fig09_velocity.png": fig9,
    "fig10_dyno_speed.png": fig10,
    "fig11_torque.png": fig11,
}


def plot_run(folder: Path) -> list[Path]:
    """Draw Figs. 9-11 of a run into its folder and write its report.md; the files written."""
    from orchestrator.report.text import write_run_report

    run = load_run(folder)
    paths = [_save(draw(run), folder / name) for name, draw in RUN_FIGURES.items()]
    write_run_report(folder, run.summary, paths)
    return paths


def _variant_label(row: dict[str, Any]) -> str:
    sets = ", ".join(f"{k.rsplit('.', 1)[-1]} = {_fmt(v)}" for k, v in row["overrides"].items())
    return f"{row['name']}: {sets}" if sets else row["name"]


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "on" if value else "off"
    return f"{value:g}" if isinstance(value, float) else str(value)


def comparison(runs: Sequence[tuple[dict[str, Any], RunData]], title: str) -> Figure:
    """One row per variant: dyno speed (target, actual, difference) and torque (T_t, T_p)."""
    fig = _new(len(runs), height=3.0, width=13.0)
    axes = fig.subplots(len(runs), 2, sharex=True, squeeze=False)
    for i, (row, run) in enumerate(runs):
        left, right = axes[i]
        _pair(left, run, "dyno_speed", ("target ω_cm", "actual ω_b"), err_axis=True)
        _pair(right, run, "torque", ("T_t", "T_p"), err_axis=True)
        m = row.get("metrics", {})
        label = f"({chr(ord('a') + i)}) {_variant_label(row)}"
        nan = float("nan")
        left.set_title(
            f"{label}\nmax speed difference {m.get('dyno_speed_error_max_rpm', nan):.2f} r/min,"
            f" {m.get('speed_error_max_pct', nan):.2f} % (whole run)",
            fontsize=9,
        )
        right.set_title(
            f"({chr(ord('a') + i)}) {row['name']}\nmax torque difference "
            f"{m.get('torque_error_max_Nm', nan):.2f} N·m, "
            f"{m.get('torque_error_max_pct', nan):.1f} % (whole run)",
            fontsize=9,
        )
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fig


def plot_sweep(folder: Path) -> list[Path]:
    """The sweep's comparison figure (all variants side by side) from sweep.json."""
    try:
        sweep = json.loads((folder / "sweep.json").read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{folder}: no readable sweep.json ({e})") from None
    spec = sweep.get("figure") or {}
    window = spec.get("window")
    runs = []
    for row in sweep["variants"]:
        sub = folder / row["results"]
        if row.get("status") in ("ok", "interrupted", "fault") and has_results(sub):
            run = load_run(sub)
            runs.append((row, run.window(*window) if window else run))
    if not runs:
        return []
    name = spec.get("file") or "comparison.png"
    title = spec.get("title") or f"sweep {sweep['scenario']}"
    return [_save(comparison(runs, title), folder / name)]


def plot_results(folder: Path) -> list[Path]:
    """``orchestrate plot DIR``: a sweep folder (sweep.json) or a run folder (summary.json)."""
    if (folder / "sweep.json").is_file():
        sweep = json.loads((folder / "sweep.json").read_text())
        paths: list[Path] = []
        for row in sweep["variants"]:
            sub = folder / row["results"]
            if has_results(sub):
                paths += plot_run(sub)
        figures = plot_sweep(folder)
        from orchestrator.report.text import write_sweep_report

        write_sweep_report(folder, sweep, figures)
        return paths + figures
    if (folder / "summary.json").is_file():
        return plot_run(folder)
    raise InputError(f"{folder}: neither a run's results folder nor a sweep's (no summary.json)")
