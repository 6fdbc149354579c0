"""Test harness for hardware in the loop: a python-can-remote server on 127.0.0.1, the bench
emulator as a separate process, and a bus listener, each started and stopped by the test."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import can
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The emulator and the bus server stand in for hardware, which runs on its own processors and is
# never late: they run at a real-time priority (where permitted) so that the other users of a
# shared machine cannot starve them past the 50 ms RX timeout. The orchestrator, the system under
# test, runs at normal priority: its jitter and overruns are measured as they are.
HARDWARE_PRIORITY = 10


def _hardware_priority() -> None:
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(HARDWARE_PRIORITY))


BIN = Path(sys.executable).parent
LOOPBACK = "127.0.0.1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return int(s.getsockname()[1])


def _wait_for_port(port: int, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"can_remote server exited with {proc.returncode}")
        with contextlib.suppress(OSError), socket.create_connection((LOOPBACK, port), 0.2):
            return
        time.sleep(0.05)
    raise RuntimeError(f"can_remote server did not listen on {LOOPBACK}:{port}")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def can_server(log: Path) -> Iterator[str]:
    """``python -m can_remote`` on a virtual bus, bound to loopback only; yields the channel."""
    port = free_port()
    with open(log, "w") as fh:
        proc = subprocess.Popen(
            [sys.executable, "-m", "can_remote", "-i", "virtual", "-c", "bench"]
            + ["-H", LOOPBACK, "-p", str(port)],
            stdout=fh,
            stderr=subprocess.STDOUT,
            preexec_fn=_hardware_priority,
        )
    try:
        _wait_for_port(port, proc)
        yield f"ws://{LOOPBACK}:{port}/"
    finally:
        _stop(proc)


@contextlib.contextmanager
def emulator(channel: str, workdir: Path, *extra: str) -> Iterator[subprocess.Popen]:
    """``bench-emulator`` with nedc.yaml's plant, running until the block ends."""
    out = open(workdir / "emulator.log", "w")
    proc = subprocess.Popen(
        [str(BIN / "bench-emulator"), "--interface", "remote", "--channel", channel]
        + ["--scenario", str(ROOT / "scenarios" / "nedc.yaml")]
        + ["--stats", str(workdir / "emulator.json")]
        + ["--priority", str(HARDWARE_PRIORITY), *extra],
        stdout=out,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while "running" not in (workdir / "emulator.log").read_text():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(
                    "bench-emulator did not start: " + (workdir / "emulator.log").read_text()
                )
            time.sleep(0.05)
        yield proc
    finally:
        _stop(proc)
        out.close()


class Listener:
    """A third node on the bus that records every frame with its arrival time (monotonic)."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="remote", channel=channel)
        self.frames: list[tuple[float, can.Message]] = []
        self._run = True
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while self._run:
            msg = self.bus.recv(0.05)
            if msg is not None:
                self.frames.append((time.monotonic(), msg))

    def send(self, msg: can.Message) -> None:
        self.bus.send(msg)

    def close(self) -> None:
        self._run = False
        self._thread.join(2)
        self.bus.shutdown()

    def of(self, frame_id: int) -> list[tuple[float, can.Message]]:
        return [(t, m) for t, m in self.frames if m.arbitration_id == frame_id]


class MachineLatency:
    """The wake-up latency this machine gives any 1 kHz loop, measured while a test runs.

    ``cyclictest`` (Debian's rt-tests, the standard probe of a real-time Linux) runs one thread
    per CPU at SCHED_FIFO 95, above the test bed, each waking every 1 ms and reporting how late
    it woke. Its misses are the machine's (hypervisor, kernel): no user program avoids them.
    Absent cyclictest, or without the right to a real-time priority, ``latencies`` stays empty.
    """

    def __init__(self) -> None:
        self.latencies: list[np.ndarray] = []  # per CPU, us, one per 1 ms cycle

    def stalls(self, budget_us: float) -> int | None:
        """Stalls over ``budget_us`` on either CPU (a process may be moved between them)."""
        return sum(self.stalls_per_cpu(budget_us)) if self.latencies else None

    def stalls_per_cpu(self, budget_us: float) -> list[int]:
        """Per CPU, runs of consecutive cycles that woke over ``budget_us`` late (a 20 ms stall
        is one stall, though the cycles after it wake late as they catch up)."""
        counts = []
        for lat in self.latencies:
            late = lat > budget_us
            counts.append(int(np.count_nonzero(late[1:] & ~late[:-1]) + late[0]))
        return counts

    def max_us(self) -> int | None:
        return max(int(lat.max()) for lat in self.latencies) if self.latencies else None

    def parse(self, text: str) -> None:
        per_cpu: dict[int, list[int]] = {}
        for line in text.splitlines():
            parts = line.split(":")
            if len(parts) == 3 and all(x.strip().isdigit() for x in parts):
                per_cpu.setdefault(int(parts[0]), []).append(int(parts[2]))
        self.latencies = [np.array(v, dtype=np.int64) for _, v in sorted(per_cpu.items())]


@contextlib.contextmanager
def machine_latency(log: Path) -> Iterator[MachineLatency]:
    probe = MachineLatency()
    exe = shutil.which("cyclictest")
    if exe is None:
        yield probe
        return
    with open(log, "w") as fh:
        proc = subprocess.Popen(
            [exe, "-S", "-d", "0", "-m", "-p", "95", "-i", "1000", "-v"],
            stdout=fh,
            stderr=subprocess.STDOUT,
        )
    try:
        yield probe
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if proc.returncode == 0:
            probe.parse(log.read_text())
