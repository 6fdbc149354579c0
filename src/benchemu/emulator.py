"""The emulator's loop: receive, step the plant, send, once per millisecond of wall time."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import can

from canbridge import CanNode, Network
from orchestrator.cosim.realtime import Pacer

from .plant import BenchPlant

__all__ = ["BenchEmulator"]


class BenchEmulator:
    """Plays ``plant`` on ``bus`` in real time; ``freeze`` maps a message to the time (s after the
    controller's first valid frame) from which its alive counter stops moving (fault injection
    for tests and demos)."""

    def __init__(
        self,
        network: Network,
        plant: BenchPlant,
        bus: can.BusABC,
        step: float = 0.001,
        freeze: dict[str, float] | None = None,
    ) -> None:
        self.plant = plant
        self.bus = bus
        self.step = step
        self.node = CanNode(network.get(list(plant.sends)), network.get(list(plant.receives)), step)
        self.freeze = {self.node.tx_by_name[m]: t for m, t in (freeze or {}).items()}
        self.steps = 0
        # The hardware does not stop when the process is late: catch up, never slip.
        self.pacer = Pacer(step, capacity=600_000, policy="count", catch_up=True)

    def run(self, n_steps: int | None, stop: Callable[[], bool]) -> None:
        node, plant, bus, h = self.node, self.plant, self.bus, self.step
        tx = node.tx_by_name
        frozen: dict[Any, int] = {}
        t_first: float | None = None  # when the controller was first heard
        node.drain(bus)
        pacer = self.pacer
        pacer.start()
        k = 0
        while not stop() and (n_steps is None or k < n_steps):
            pacer.wait(k)
            now = time.monotonic()
            node.receive(bus, now)
            t_end = (k + 1) * h
            for name, values in plant.step(t_end, node.rx, now).items():
                msg = tx[name]
                for sig, v in values.items():
                    msg.set(sig, v)
            if t_first is None and node.rx.stats.accepted:
                t_first = t_end
            for msg, t_freeze in self.freeze.items():
                if t_first is not None and t_end - t_first > t_freeze:
                    msg.counter = frozen.setdefault(msg, msg.counter)
            node.send_due(bus, k)
            k += 1
        pacer.finish(k - 1)
        self.steps = k

    def stats(self) -> dict[str, Any]:
        return {
            "steps": self.steps,
            "realtime": self.pacer.summary(),
            "rx": self.node.rx.stats.as_dict(),
            "tx_frames": self.node.tx_frames,
            "bus_errors": self.node.bus_errors,
        }
