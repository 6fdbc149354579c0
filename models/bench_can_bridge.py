"""CanBridge FMU: the bench's hardware on CAN, in the plant's place (hardware in the loop).

Its variables come from the bench DBC (``dbc/testbed.dbc``, bundled in the FMU's resources):
every signal the test-bed controller (node TBC) sends is an input, every signal it receives an
output with ``<name>_fresh`` and ``<name>_age``. Each step it sends the due TX messages with the
inputs (clamped to the DBC ranges), then decodes every waiting frame (:mod:`canbridge` counts
and drops bad ones). A required RX message older than its DBC timeout raises ``fault``: the
bridge then sends only the safe state (the DBC start values: dyno torque 0, engine motor off,
pedals released), and it sends it once more when it is terminated or freed. The bus is opened at
the end of initialisation, when the parameters are final, and shut down in terminate/free.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer
from pythonfmu.enums import Fmi2Status

from benchfmu import BenchSlave, require

require(("can", "cantools"), pip="python-can cantools")

from canbridge import CanNode, DbcError, Network, load_network, open_bus  # noqa: E402
from canbridge.codec import Rejection  # noqa: E402

NODE = "TBC"
DBC_NAME = "testbed.dbc"
FAULT_RX_TIMEOUT = 1
FAULT_BUS = 2
COUNTERS = ["accepted", "lost"] + [r.value for r in Rejection]


def _typed(v: float, kind: str) -> Any:
    return v if kind == "real" else bool(v) if kind == "bool" else int(v)


def _signals(net: Network) -> set[tuple[str, str, str]]:
    return {(m.name, s.name, s.kind) for m in net.messages.values() for s in m.signals}


def _bundled_dbc(resources: str | None) -> Path:
    """The DBC in the FMU's resources, or the repository's one while pythonfmu builds."""
    if resources:
        return Path(resources) / DBC_NAME
    return Path(__file__).resolve().parents[1] / "dbc" / DBC_NAME


class CanBridge(BenchSlave):
    description = "CAN bridge: inputs as the bench DBC's TX frames, received frames as outputs"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.string_parameter("interface", "python-can interface: socketcan, remote", "socketcan")
        self.string_parameter("channel", "python-can channel: can0, ws://127.0.0.1:PORT/", "can0")
        self.bitrate = 1_000_000
        self.register_variable(
            Integer(
                "bitrate",
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description="bit/s; 0 leaves it to the interface",
            )
        )
        self.string_parameter("dbc_file", "bench DBC; empty: the testbed.dbc in the resources")
        self.string_parameter(
            "required_messages",
            "RX messages whose timeout is a fault, comma-separated",
            "DYNO_Feedback,DYNO_Status",
        )
        self.string_parameter(
            "tx_messages",
            "TX messages to send, comma-separated; empty: all the DBC gives node TBC",
            "",
        )
        self._network = load_network(_bundled_dbc(self.resources))
        self._tx_vars: list[tuple[str, str, str, str]] = []  # (attr, message, signal, kind)
        for msg in self._network.sent_by(NODE):
            for s in msg.signals:
                self._declare_input(s.var, s.kind, s.unit, s.initial, s.description)
                self._tx_vars.append((s.var, msg.name, s.name, s.kind))
        self._rx_vars: list[tuple[str, str, str, str]] = []
        for msg in self._network.not_sent_by(NODE):
            for s in msg.signals:
                self._declare_output(s.var, s.kind, s.unit, s.description)
                self.bool_output(f"{s.var}_fresh", f"{s.name}: a valid frame within the timeout")
                self.real_output(f"{s.var}_age", "s", f"{s.name}: time since its last valid frame")
                self._rx_vars.append((s.var, msg.name, s.name, s.kind))
        self.bool_output("fault", "a required message timed out or the bus failed: safe state")
        self.int_output("fault_code", "1 RX timeout, 2 bus error (bits)")
        for c in COUNTERS:
            self.int_output(f"rx_{c}", f"received frames: {c.replace('_', ' ')}")
        self.int_output("tx_frames", "frames sent")
        self.int_output("tx_clamped", "TX values clamped to their DBC range")
        self.int_output("bus_errors", "failed sends and receives")
        self._bus: Any = None
        self._node: CanNode | None = None
        self._required: list[Any] = []
        self._n = 0
        self._t_start = 0.0

    # -- declaring -----------------------------------------------------------------------------
    def _declare_input(
        self, name: str, kind: str, unit: str | None, start: float, description: str
    ) -> None:
        if kind == "real":
            self.real_input(name, unit, description, start)
            return
        setattr(self, name, bool(start) if kind == "bool" else int(start))
        var_cls = Boolean if kind == "bool" else Integer
        self.register_variable(
            var_cls(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.discrete,
                description=description,
            )
        )

    def _declare_output(self, name: str, kind: str, unit: str | None, description: str) -> None:
        if kind == "real":
            self.real_output(name, unit, description)
        elif kind == "bool":
            self.bool_output(name, description)
        else:
            self.int_output(name, description)

    # -- life cycle ----------------------------------------------------------------------------
    def _network_in_use(self) -> Network:
        if not self.dbc_file:
            return self._network
        net = load_network(self.dbc_file)
        missing = sorted(f"{m}.{s} ({k})" for m, s, k in _signals(self._network) - _signals(net))
        if missing:
            raise DbcError(f"{self.dbc_file}: lacks signals this FMU was built with: {missing}")
        return net

    def exit_initialization_mode(self) -> None:
        self._network = self._network_in_use()
        self._required_names = self._names("required_messages", self._network.not_sent_by(NODE))
        self._tx_names = self._names("tx_messages", self._network.sent_by(NODE))
        self._bus = open_bus(self.interface, self.channel, int(self.bitrate))

    def _names(self, parameter: str, allowed: list[Any]) -> list[str]:
        names = [n.strip() for n in str(getattr(self, parameter)).split(",") if n.strip()]
        known = [m.name for m in allowed]
        bad = [n for n in names if n not in known]
        if bad:
            raise DbcError(f"{parameter}: {bad} are not among {known}")
        return names

    def _start(self, step_size: float) -> None:
        net = self._network
        tx = net.get(self._tx_names) if self._tx_names else net.sent_by(NODE)
        node = CanNode(tx, net.not_sent_by(NODE), step_size)
        self._node = node
        self._tx_bind = [
            (a, node.tx_by_name[m], s, k) for a, m, s, k in self._tx_vars if m in node.tx_by_name
        ]
        # per RX message: its signals as (value attr, fresh attr, age attr, signal, kind)
        groups: dict[str, list[tuple[str, str, str, str, str]]] = {}
        for a, m, s, k in self._rx_vars:
            groups.setdefault(m, []).append((a, f"{a}_fresh", f"{a}_age", s, k))
        self._rx_bind = [(node.rx.by_name[m], tuple(sigs), [None]) for m, sigs in groups.items()]
        self._required = [node.rx.by_name[n] for n in self._required_names]
        node.drain(self._bus)
        self._t_start = time.monotonic()

    def setup(self, step_size: float) -> None:
        self._start(step_size)

    def step(self, current_time: float, step_size: float) -> bool:
        node = self._node
        assert node is not None
        if not self.fault:
            for attr, msg, sig, _kind in self._tx_bind:
                msg.set(sig, float(getattr(self, attr)))
        node.send_due(self._bus, self._n)
        self._n += 1
        now = time.monotonic()
        node.receive(self._bus, now)
        since = self._t_start
        for rx, sigs, seen in self._rx_bind:
            is_fresh, age_s = rx.fresh(now), rx.age(now, since)
            new = rx.last_rx != seen[0]
            seen[0] = rx.last_rx
            for attr, fresh, age, sig, kind in sigs:
                if new:
                    setattr(self, attr, _typed(rx.values[sig], kind))
                setattr(self, fresh, is_fresh)
                setattr(self, age, age_s)
        self._update_counters(node)
        if not self.fault:
            self._check_faults(node, now)
        return True

    def _update_counters(self, node: CanNode) -> None:
        stats = node.rx.stats
        for c in COUNTERS:
            setattr(self, f"rx_{c}", getattr(stats, c))
        self.tx_frames = node.tx_frames
        self.tx_clamped = sum(m.clamped for m in node.tx)
        self.bus_errors = node.bus_errors

    def _check_faults(self, node: CanNode, now: float) -> None:
        code = 0
        for rx in self._required:
            age = rx.age(now, self._t_start)
            if age > rx.spec.timeout_s:
                code |= FAULT_RX_TIMEOUT
                self.log(
                    f"{rx.spec.name} timed out: no valid frame for {age * 1000:.1f} ms "
                    f"(timeout {rx.spec.timeout_s * 1000:.0f} ms)",
                    Fmi2Status.warning,
                )
        if node.bus_errors:
            code |= FAULT_BUS
            self.log(f"bus error: {node.last_error}", Fmi2Status.warning)
        if code:
            self.fault = True
            self.fault_code = code
            self.log("safe state sent: dyno torque 0, engine motor off", Fmi2Status.warning)
            node.safe()
            node.send_all(self._bus)

    def _shutdown(self) -> None:
        bus, self._bus = self._bus, None
        if bus is None:
            return
        try:
            if self._node is not None:
                self._node.safe()
                self._node.send_all(bus)
        finally:
            bus.shutdown()

    def terminate(self) -> None:
        self._shutdown()

    def __del__(self) -> None:
        try:
            self._shutdown()
        except Exception:
            pass
