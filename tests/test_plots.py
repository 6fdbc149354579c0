"""Figures and the one-page report of a run, drawn from its results folder."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.report.plots import RUN_FIGURES, fig9, fig10, fig11, load_run


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> Path:
    """The first 12 s of the NEDC (the first launch is at 11 s), figures drawn by the run."""
    base = tmp_path_factory.mktemp("plots")
    (base / "fmus").symlink_to(fmu_dir)
    (base / "scenarios").mkdir()
    root = Path(__file__).resolve().parents[1]
    scenario = base / "scenarios" / "nedc.yaml"
    scenario.write_text((root / "scenarios" / "nedc.yaml").read_text())
    out = base / "out"
    assert main([str(scenario), "--out", str(out), "--quiet", "--set", "stop_time=12"]) == 0
    return out


def test_a_run_draws_figs_9_to_11_and_its_report(short_run: Path) -> None:
    for name in RUN_FIGURES:
        width, height = png_size(short_run / name)
        assert width >= 1000 and height >= 400
    report = (short_run / "report.md").read_text()
    for name in RUN_FIGURES:
        assert f"]({name})" in report
    assert "`dyno_speed_error_max_rpm`" in report and "r/min" in report


def test_axes_are_labelled_with_units(short_run: Path) -> None:
    run = load_run(short_run)
    labels = set()
    for draw in (fig9, fig10, fig11):
        for ax in draw(run).axes:
            labels.add(ax.get_ylabel())
            if ax.get_xlabel():
                labels.add(ax.get_xlabel())
    assert {"velocity [km/h]", "pedal position [0..1]", "dyno speed [r/min]"} <= labels
    assert {"torque [N·m]", "difference [r/min]", "time [s]"} <= labels


def test_speeds_are_converted_to_the_units_shown(short_run: Path) -> None:
    """results.csv holds SI units; the figures show km/h and r/min (the trace: 3 km/h at 11.8 s)."""
    run = load_run(short_run)
    i = int(np.argmin(np.abs(run.time - 11.8)))
    assert run.columns["driver.v_cycle"][i] == pytest.approx(3.0, abs=0.01)
    assert run.units["testbed.dyno_speed"] == "r/min"
    ratio = run.columns["roadload.omega_cm"][i] / run.columns["roadload.v_vehicle"][i]
    # omega [r/min] / v [km/h] = i0 / r * 60 / (2 pi) / 3.6
    assert ratio == pytest.approx(4.35 / 0.4046 * 60 / (2 * np.pi) / 3.6, rel=1e-9)


def test_plot_redraws_a_results_folder(short_run: Path, capsys) -> None:
    (short_run / "fig11_torque.png").unlink()
    assert main(["plot", str(short_run)]) == 0
    assert "fig11_torque.png" in capsys.readouterr().out
    assert png_size(short_run / "fig11_torque.png")[0] >= 1000


def test_plot_refuses_a_folder_without_results(tmp_path: Path, capsys) -> None:
    assert main(["plot", str(tmp_path)]) == 2
    assert "no summary.json" in capsys.readouterr().err
