"""The progress bar: drawn on a terminal, absent from pipes and logs."""

from __future__ import annotations

import fcntl
import io
import os
import select
import struct
import sys
import termios
from pathlib import Path

import numpy as np

from orchestrator.observers.progress import ProgressObserver


def _feed(obs: ProgressObserver, blocks: int) -> None:
    for b in range(blocks):
        times = (np.arange(b * 1000, b * 1000 + 1000) + 1) * 0.001
        obs.on_block(b * 1000, times, np.zeros((1000, 1)))


def _terminal() -> tuple[int, int]:
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    return master, slave


def _read_all(fd: int) -> str:
    out = b""
    while select.select([fd], [], [], 0.5)[0]:
        out += os.read(fd, 65536)
    return out.decode()


def test_drawn_on_a_terminal_with_sim_time_rate_and_eta():
    master, slave = _terminal()
    with os.fdopen(slave, "w") as tty:
        obs = ProgressObserver(10.0, 0.001, stream=tty, delay=0.0, mininterval=0.0)
        assert obs.visible
        _feed(obs, 5)
        tty.flush()
        text = _read_all(master)
        obs.close()
    os.close(master)
    assert "50%" in text and "5/10 s simulated" in text
    assert "x real time" in text and "<00:0" in text  # elapsed<remaining: the ETA


def test_absent_when_not_a_terminal_or_quiet():
    log = io.StringIO()
    obs = ProgressObserver(10.0, 0.001, stream=log, delay=0.0, mininterval=0.0)
    assert not obs.visible
    _feed(obs, 5)
    obs.close()
    assert log.getvalue() == ""
    master, slave = _terminal()
    with os.fdopen(slave, "w") as tty:
        quiet = ProgressObserver(10.0, 0.001, stream=tty, delay=0.0, enabled=False)
        _feed(quiet, 5)
        quiet.close()
        assert not quiet.visible
        tty.flush()
        assert _read_all(master) == ""
    os.close(master)


def _run_with_stderr(scenario: Path, out: Path, stream, monkeypatch) -> int:
    """``orchestrate`` in-process, stderr on ``stream``, the bar's delay taken away."""
    from orchestrator.cli import main
    from orchestrator.observers import progress

    monkeypatch.setattr(progress, "DELAY_S", 0.0)
    monkeypatch.setattr(sys, "stderr", stream)
    return main([str(scenario), "--out", str(out), "--set", "stop_time=3"])


def test_a_terminal_run_shows_the_bar(nedc_scenario: Path, tmp_path: Path, monkeypatch, capsys):
    master, slave = _terminal()
    with os.fdopen(slave, "w") as tty:
        assert _run_with_stderr(nedc_scenario, tmp_path / "tty", tty, monkeypatch) == 0
        tty.flush()
        text = _read_all(master)
    os.close(master)
    assert "/3 s simulated [" in text  # the bar, drawn on the terminal
    assert "scenario nedc: ok" in capsys.readouterr().out


def test_a_logged_run_has_no_bar(nedc_scenario: Path, tmp_path: Path, monkeypatch, capsys):
    """As in CI: stderr is a file, so even with no delay no bar is drawn."""
    log = io.StringIO()
    assert _run_with_stderr(nedc_scenario, tmp_path / "log", log, monkeypatch) == 0
    assert log.getvalue() == ""
    assert "scenario nedc: ok" in capsys.readouterr().out
