"""Hardware in the loop: orchestrator + CAN bridge FMU + bench emulator process, over
python-can-remote on 127.0.0.1 (this machine has no vcan). Every test starts and stops its own
server and emulator.

Tolerances of the 60 s comparison with the offline run, from the latency CAN adds
(docs/hil.md derives them):

* the speed loop: a command frame waits up to 1 ms for the emulator's next step and the
  feedback up to 1 ms for the bridge's, plus two loopback hops (< 0.5 ms each): d <= 3 ms more
  loop delay than offline; the pedals are sent every 10 ms (12 ms more delay at worst) and the
  torque meter's 100 Hz samples are taken at a phase of up to 10 ms against the controller's.
  So the torque that drives the vehicle model is, at worst, 25 ms late against the offline run.
* velocity: a torque T late by tau moves the vehicle model's speed by (i0 / (r m)) tau T =
  0.00616 (m/s)/(N*m*s) * 0.025 s * 190 N*m (the launch) = 0.029 m/s = 0.105 km/h; we allow
  0.2 km/h (the driver's PI only reduces it; 2x for pedal resolution and slips).
* dyno speed: the vehicle speed difference times i0/r (0.31 rad/s) plus the shaft acceleration
  times d (11.2 rad/s2 * 3 ms = 0.034 rad/s) plus the compensation's late torque over Kp
  (450 N*m/s * 3 ms / 40 = 0.034 rad/s): 0.38 rad/s = 3.6 r/min; we allow 4 r/min.
  That assumes the loop keeps real time. A run that overran had a longer loop delay: d is then
  3 ms plus the latest a step started (``jitter_max_us``), and the same terms give the tolerance
  (``dyno_tolerance_rpm``); both are in results/hil_acceptance.json.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from benchphysics.units import RPM_PER_RAD_S
from canbridge import load_network

from .hil import (
    BIN,
    ROOT,
    Listener,
    MachineLatency,
    can_server,
    emulator,
    machine_latency,
)
from .test_integration import read_csv, run

pytestmark = pytest.mark.hil

NET = load_network(ROOT / "dbc" / "testbed.dbc")
CMD = NET.messages["TBC_DynoCommand"]
PEDALS = NET.messages["TBC_Pedals"]
FEEDBACK = NET.messages["DYNO_Feedback"]
RX_TIMEOUT = FEEDBACK.timeout_s  # 50 ms


def cpu_steal() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs, from /proc/stat: what a hypervisor took."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    return fields[7] if len(fields) > 7 else 0, sum(fields)


def cpu_steal_pct(before: tuple[int, int], after: tuple[int, int]) -> float:
    total = after[1] - before[1]
    return round(100.0 * (after[0] - before[0]) / total, 1) if total > 0 else 0.0


def orchestrate(scenario: Path, channel: str, out: Path, *sets: str) -> subprocess.Popen:
    args = [str(BIN / "orchestrate"), str(scenario), "--set", f"bridge.channel={channel}"]
    for s in sets:
        args += ["--set", s]
    return subprocess.Popen(
        args + ["--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_frames(listener: Listener, frame_id: int, proc: subprocess.Popen) -> float:
    """Wall time (monotonic) of the bridge's first frame: the run has started stepping."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        frames = listener.of(frame_id)
        if frames:
            return frames[0][0]
        if proc.poll() is not None:
            raise AssertionError("orchestrate ended before it ran: " + proc.communicate()[1])
        time.sleep(0.01)
    raise AssertionError("the bridge sent nothing")


def decode(msg_spec, frame) -> dict:  # type: ignore[no-untyped-def]
    return msg_spec.message.decode(frame.data, decode_choices=False)


def finish(proc: subprocess.Popen, out: Path, timeout: float = 120.0) -> tuple[int, dict]:
    _, err = proc.communicate(timeout=timeout)
    summary = json.loads((out / "summary.json").read_text())
    summary["stderr"] = err
    return proc.returncode, summary


def wait_for_load(listener: Listener, proc: subprocess.Popen, torque: float = 5.0) -> None:
    """Until the dyno command exceeds ``torque``: the launch is under way (the run's pace
    depends on the machine's load, so wait for the event, not for a time)."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        frames = listener.of(CMD.frame_id)[-20:]
        if any(abs(decode(CMD, m)["DynoTorqueCmd"]) > torque for _, m in frames):
            time.sleep(0.3)
            return
        if proc.poll() is not None:
            raise AssertionError("orchestrate ended early: " + proc.communicate()[1])
        time.sleep(0.05)
    raise AssertionError("the dyno was never loaded")


def assert_safe_stop(listener: Listener, t_event: float, loaded: bool = True) -> float:
    """The bridge's last frames are the safe state, sent within 3 RX timeouts of the event."""
    cmds = listener.of(CMD.frame_id)
    t_last, last = cmds[-1]
    values = decode(CMD, last)
    assert values["DynoTorqueCmd"] == 0.0 and values["DynoMode"] == 1
    assert decode(PEDALS, listener.of(PEDALS.frame_id)[-1][1])["AccelPedal"] == 0.0
    if loaded:  # the dyno was loaded before: the safe state changed the command
        before = [decode(CMD, m)["DynoTorqueCmd"] for t, m in cmds if t < t_event]
        assert max(abs(v) for v in before) > 1.0
    stop = t_last - t_event
    assert stop <= 3 * RX_TIMEOUT, f"safe state {stop * 1000:.0f} ms after the event"
    return stop


def assert_samples_up_to(out: Path, t_fault: float) -> None:
    data = read_csv(out / "results.csv")
    np.testing.assert_allclose(np.diff(data["time"]), 0.01, atol=1e-9)  # no gap
    assert t_fault - 0.0101 < data["time"][-1] <= t_fault + 1e-9


def dyno_tolerance_rpm(rt: dict) -> float:
    """The module docstring's dyno-speed bound for the loop delay this run had."""
    late = rt["jitter_max_us"] * 1e-6 if rt["overruns"] else 0.0
    d = 0.003 + late
    bound = 0.31 + (11.2 + 450.0 / 40.0) * d  # rad/s
    return max(4.0, bound * RPM_PER_RAD_S)


# -- acceptance: 60 s of NEDC against the offline run ------------------------------------------
def real_time_run(
    scenario: Path, tmp_path: Path, attempts: int = 3
) -> tuple[int, dict, MachineLatency, list[dict]]:
    """The 60 s HIL run beside cyclictest. A run that ended because the feedback timed out (no
    frame for 50 ms) is run again, up to ``attempts`` in all: on this VM that happens now and
    then (a vCPU stalled, up to 105 ms seen; once the frames stopped for 51 ms while cyclictest
    saw 8 ms at most, which points at the loopback's network work, done by kernel threads at
    normal priority, waiting while both cores ran the real-time loops). The bridge going to the
    safe state is the right answer to it and has its own tests below; comparing traces needs a
    run that went through. Every lost run is reported."""
    lost: list[dict] = []
    for attempt in range(attempts):
        work = tmp_path / f"attempt{attempt}"
        work.mkdir()
        with machine_latency(work / "cyclictest.log") as machine:
            with can_server(work / "server.log") as channel, emulator(channel, work):
                proc = orchestrate(scenario, channel, work / "hil", "stop_time=60")
                code, s = finish(proc, work / "hil", timeout=600)
        fault = s.get("fault") or {}
        timed_out = any("timed out" in line for line in fault.get("log", []))
        if s["status"] == "fault" and timed_out and attempt < attempts - 1:
            lost.append(
                {
                    "fault_at_s": fault.get("time_s"),
                    "log": fault.get("log"),
                    "machine_latency_max_us": machine.max_us(),
                }
            )
            continue
        for name in ("hil", "emulator.json"):
            (tmp_path / name).symlink_to(work / name)
        return code, s, machine, lost
    raise AssertionError("unreachable")


@pytest.mark.slow
def test_first_60_s_of_nedc_in_real_time_agree_with_the_offline_run(
    hil_scenario: Path, nedc_scenario: Path, tmp_path: Path
) -> None:
    offline = run(
        nedc_scenario, tmp_path / "offline", "--set", "stop_time=60", "--set", "record.format=csv"
    )
    assert offline["status"] == "ok"
    load_before = os.getloadavg()[0]
    steal_before = cpu_steal()
    code, s, machine, lost_runs = real_time_run(hil_scenario, tmp_path)
    assert code == 0 and s["status"] == "ok", (s["stderr"], machine.max_us())
    rt = s["realtime"]
    a = read_csv(tmp_path / "offline" / "results.csv")
    b = read_csv(tmp_path / "hil" / "results.csv")
    assert len(a["time"]) == len(b["time"]) == 6001
    dv = np.abs(a["roadload.v_vehicle"] - b["roadload.v_vehicle"]).max() * 3.6
    dw = np.abs(a["testbed.dyno_speed"] - b["bridge.shaft_speed"]).max() * RPM_PER_RAD_S
    emu = json.loads((tmp_path / "emulator.json").read_text())
    report = {
        "velocity_diff_max_kmh": round(dv, 4),
        "dyno_speed_diff_max_rpm": round(dw, 3),
        "realtime": rt,
        "emulator_realtime": emu["realtime"],
        "metrics": s["metrics"],
        "offline_metrics": offline["metrics"],
        "machine_stalls": machine.stalls(1000.0 - rt["compute_p99_us"]),
        "machine_stalls_per_cpu": machine.stalls_per_cpu(1000.0 - rt["compute_p99_us"]),
        "machine_latency_max_us": machine.max_us(),
        "runs_lost_to_rx_timeouts": lost_runs,
        "load_before": load_before,
        "cpu_steal_pct": cpu_steal_pct(steal_before, cpu_steal()),
        "load_after": os.getloadavg()[0],
    }
    (ROOT / "results").mkdir(exist_ok=True)
    (ROOT / "results" / "hil_acceptance.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    assert dv <= 0.2, report
    tol = dyno_tolerance_rpm(rt)
    report["dyno_tolerance_rpm"] = round(tol, 2)
    (ROOT / "results" / "hil_acceptance.json").write_text(json.dumps(report, indent=2) + "\n")
    assert dw <= tol, report
    # Fig. 10's error (omega_cm vs omega_b) may grow by as much as the traces may differ
    hil_err = s["metrics"]["dyno_speed_error_max_rpm"]
    assert hil_err <= offline["metrics"]["dyno_speed_error_max_rpm"] + tol, report
    # Overruns: 0 where the machine keeps real time. Where it does not (this VM: a C loop at
    # SCHED_FIFO 95 on an idle machine wakes over 1 ms late 20-50 times a minute, up to 105 ms,
    # docs/hil.md), every burst of overruns must be one the machine can account for: no more
    # bursts (a run of late steps is one) than the stalls cyclictest saw in the same minute
    # (a run of late wake-ups is one; on either CPU, as the scheduler moves the orchestrator
    # between them) longer than the slack a slow step leaves, 1 ms - compute_p99. Without
    # cyclictest only an idle machine is held to 0.
    if lost_runs:
        warnings.warn(f"runs ended by an RX timeout, run again: {lost_runs}", stacklevel=1)
    stalls = report["machine_stalls"]
    if stalls is not None:
        assert rt["overrun_bursts"] <= stalls, report
    elif load_before < 0.5:
        assert rt["overruns"] == 0, report
    if rt["overruns"]:
        warnings.warn(
            f"{rt['overruns']} overruns ({stalls} machine stalls over the step's slack seen by "
            f"cyclictest, max {report['machine_latency_max_us']} us; load {load_before:.1f}, "
            f"{report['cpu_steal_pct']} % CPU steal), {rt['slipped_ms'] / 1000:.1f} s slipped, "
            f"jitter p50/p99/max {rt['jitter_p50_us']}/{rt['jitter_p99_us']}/"
            f"{rt['jitter_max_us']} us (results/hil_acceptance.json)",
            stacklevel=1,
        )


# -- faults ------------------------------------------------------------------------------------
RUN = ("start_time=10", "stop_time=30", "record.interval=0.01")  # the launch at 11 s


def test_killing_the_emulator_stops_the_run_in_the_safe_state(
    hil_scenario: Path, tmp_path: Path
) -> None:
    with can_server(tmp_path / "server.log") as channel:
        listener = Listener(channel)
        try:
            with emulator(channel, tmp_path) as emu:
                proc = orchestrate(hil_scenario, channel, tmp_path / "out", *RUN)
                wait_for_load(listener, proc)
                t_kill = time.monotonic()
                emu.kill()
                code, s = finish(proc, tmp_path / "out")
        finally:
            listener.close()
    stop = assert_safe_stop(listener, t_kill)
    assert code == 1 and s["status"] == "fault"
    f = s["fault"]
    assert f["unit"] == "bridge" and f["reason"] == "bridge.fault turned true"
    assert any("DYNO_Feedback timed out" in line for line in f["log"]), f["log"]
    assert_samples_up_to(tmp_path / "out", f["time_s"])
    print(f"emulator killed: safe state on the bus {stop * 1000:.0f} ms later")


def test_a_unit_raising_in_a_hil_run_is_a_fault_with_the_safe_state_sent(
    hil_scenario: Path, tmp_path: Path, fixture_fmus: dict[str, Path]
) -> None:
    """The same failure as offline (tests/test_fault_matrix.py): fault, exit 1, safe state."""
    data = yaml.safe_load(hil_scenario.read_text())
    data["fmus"]["faulty"] = {
        "fmu": str(fixture_fmus["FaultFixture"]),
        "parameters": {"mode": "raise", "fault_time": 12.0},
        "start": {"u": 0.0},
    }
    hil_scenario.write_text(yaml.safe_dump(data, sort_keys=False))
    with can_server(tmp_path / "server.log") as channel:
        listener = Listener(channel)
        try:
            with emulator(channel, tmp_path):
                proc = orchestrate(hil_scenario, channel, tmp_path / "out", *RUN)
                code, s = finish(proc, tmp_path / "out")
        finally:
            listener.close()
    assert code == 1 and s["status"] == "fault", s["stderr"]
    f = s["fault"]
    assert (f["unit"], f["call"], f["time_s"]) == ("faulty", "fmi2DoStep", 12.0)
    assert s["steps"] == 2000  # 10 s .. 12 s: the failed step is not a good one
    loaded = [t for t, m in listener.of(CMD.frame_id) if abs(decode(CMD, m)["DynoTorqueCmd"]) > 0]
    assert_safe_stop(listener, loaded[-1])
    assert_samples_up_to(tmp_path / "out", f["time_s"])


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_run_in_the_safe_state(
    hil_scenario: Path, tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    with can_server(tmp_path / "server.log") as channel:
        listener = Listener(channel)
        try:
            with emulator(channel, tmp_path):
                proc = orchestrate(hil_scenario, channel, tmp_path / "out", *RUN)
                wait_for_load(listener, proc)
                t_sig = time.monotonic()
                proc.send_signal(sig)
                exit_code, s = finish(proc, tmp_path / "out")
        finally:
            listener.close()
    stop = assert_safe_stop(listener, t_sig)
    # An operator's stop: interrupted, as offline (tests/test_fault_matrix.py), safe state sent.
    assert exit_code == code and s["status"] == "interrupted" and s["fault"] is None
    assert s["interrupted_by"] == sig.name
    assert_samples_up_to(tmp_path / "out", 10.0 + s["sim_time_s"])  # RUN starts at 10 s
    print(f"{sig.name}: safe state on the bus {stop * 1000:.0f} ms later")


def test_corrupted_frames_are_counted_and_dropped(hil_scenario: Path, tmp_path: Path) -> None:
    """A faulty node sends frames with a bad checksum, a wrong DLC and an unknown ID."""
    import can

    from canbridge import TxMessage

    bogus = TxMessage(FEEDBACK)
    bogus.set("ShaftSpeed", 900.0)  # would make the road-load controller brake hard
    n = 30
    with can_server(tmp_path / "server.log") as channel:
        listener = Listener(channel)
        try:
            with emulator(channel, tmp_path):
                proc = orchestrate(
                    hil_scenario, channel, tmp_path / "out", "start_time=10", "stop_time=14"
                )
                wait_for_frames(listener, CMD.frame_id, proc)
                for _ in range(n):
                    good = bogus.encode()
                    for data, fid in (
                        (bytes([good[0] ^ 0x5A]) + good[1:], FEEDBACK.frame_id),  # checksum
                        (good[:5], FEEDBACK.frame_id),  # DLC 5 instead of 8
                        (good, 0x555),  # an ID nobody sends
                    ):
                        listener.send(
                            can.Message(arbitration_id=fid, data=data, is_extended_id=False)
                        )
                    time.sleep(0.02)
                code, s = finish(proc, tmp_path / "out")
        finally:
            listener.close()
    assert code == 0 and s["status"] == "ok", (s["fault"], s["stderr"][-2000:])
    data = read_csv(tmp_path / "out" / "results.csv")
    assert data["bridge.rx_bad_checksum"][-1] == n
    assert data["bridge.rx_bad_length"][-1] == n
    assert data["bridge.rx_unknown_id"][-1] == n
    assert data["bridge.rx_stale_counter"][-1] == 0
    assert data["bridge.shaft_speed"].max() < 100.0  # the bogus 900 rad/s never got through
    assert data["bridge.rx_accepted"][-1] > 4000  # the emulator's frames all did


def test_a_frozen_alive_counter_is_dropped_until_the_message_times_out(
    hil_scenario: Path, tmp_path: Path
) -> None:
    with can_server(tmp_path / "server.log") as channel:
        listener = Listener(channel)
        try:
            with emulator(channel, tmp_path, "--freeze-counter", "DYNO_Feedback@2.5"):
                proc = orchestrate(
                    hil_scenario, channel, tmp_path / "out", *RUN, "record.interval=0.001"
                )
                code, s = finish(proc, tmp_path / "out")
        finally:
            listener.close()
    assert code == 1 and s["status"] == "fault"
    assert any("DYNO_Feedback timed out" in line for line in s["fault"]["log"])
    data = read_csv(tmp_path / "out" / "results.csv")
    stale = data["bridge.rx_stale_counter"]
    # ~50 frozen frames in the 50 ms before the timeout, each dropped (not one accepted)
    assert stale[-1] >= 10
    frozen_from = np.flatnonzero(stale > 0)[0]
    accepted = data["bridge.rx_accepted"]
    assert accepted[-1] - accepted[frozen_from] <= 11  # DYNO_Status frames still arrive
    t_stop = data["time"][-1] - data["time"][frozen_from]
    assert t_stop <= 3 * RX_TIMEOUT
    assert_safe_stop(listener, listener.of(CMD.frame_id)[-1][0] - t_stop, loaded=False)


def test_a_dyno_command_beyond_the_limit_is_clamped_logged_and_never_sent(
    hil_scenario: Path, tmp_path: Path
) -> None:
    with can_server(tmp_path / "server.log") as channel:
        listener = Listener(channel)
        try:
            with emulator(channel, tmp_path):
                proc = orchestrate(
                    hil_scenario,
                    channel,
                    tmp_path / "out",
                    "start_time=10",
                    "stop_time=13",
                    "limits.dyno_torque.max=20",
                )
                code, s = finish(proc, tmp_path / "out")
        finally:
            listener.close()
    data = read_csv(tmp_path / "out" / "results.csv")
    assert data["roadload.dyno_torque_cmd"].max() > 100.0  # the launch asked for far more
    sent = [decode(CMD, m)["DynoTorqueCmd"] for _, m in listener.of(CMD.frame_id)]
    assert len(sent) > 1000 and max(abs(v) for v in sent) <= 20.0  # and the bus never saw it
    assert max(sent) == 20.0
    # With 20 N*m against the motor's ~190 N*m the shaft runs away: the next limit, the shaft
    # speed's 450 rad/s, ends the run in the safe state -- the limits working together.
    assert code == 1 and s["status"] == "fault"
    assert (
        "bridge.shaft_speed" in s["fault"]["reason"]
        and "shaft_speed limit 450" in (s["fault"]["reason"])
    )
    assert decode(CMD, listener.of(CMD.frame_id)[-1][1])["DynoTorqueCmd"] == 0.0
    lim = s["limits"]["bridge.dyno_torque_cmd"]
    assert lim["clamped_steps"] > 0 and lim["peak_requested"] > 100.0
    assert "limit: roadload.dyno_torque_cmd -> bridge.dyno_torque_cmd" in s["stderr"]
    assert "clamped to 20" in s["stderr"]
