"""The pacer's bookkeeping on a simulated clock: schedule, jitter, overruns, policies."""

from __future__ import annotations

import pytest

from orchestrator.cosim.realtime import Pacer

US = 1000  # ns


class FakeClock:
    """Wall time in ns that moves only when the loop works or sleeps."""

    def __init__(self) -> None:
        self.now = 1_000_000_000

    def __call__(self) -> int:
        self.now += 500  # reading the clock takes 0.5 us: spins end
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += int(seconds * 1e9) + 30 * US  # the OS wakes us 30 us late

    def work(self, us: float) -> None:
        self.now += int(us * US)


def run(work_us: list[float], policy: str = "count", **kw: object) -> tuple[Pacer, list[str]]:
    clock = FakeClock()
    warnings: list[str] = []
    pacer = Pacer(
        0.001,
        len(work_us),
        policy,
        spin_us=100.0,
        warn=warnings.append,
        clock=clock,
        sleep=clock.sleep,
        **kw,  # type: ignore[arg-type]
    )
    pacer.start()
    for k, w in enumerate(work_us):
        reason = pacer.wait(k)
        if reason:
            warnings.append("ABORT " + reason)
            break
        clock.work(w)
    pacer.finish(len(work_us) - 1)
    return pacer, warnings


def test_steps_that_fit_start_on_time_and_never_overrun() -> None:
    pacer, warnings = run([300.0] * 100)
    s = pacer.summary()
    # Sleep ends 100 us (spin) before the start and overshoots by 30 us: the spin absorbs it.
    assert s["overruns"] == 0 and warnings == []
    assert s["jitter_max_us"] < 1.0
    assert s["compute_p99_us"] == pytest.approx(300.0, abs=1.0)
    assert s["statistics_over_steps"] == 99  # step 0 is the FMUs' warm-up


def test_an_overrun_is_counted_and_the_schedule_catches_up() -> None:
    work = [300.0] * 50
    work[10] = 1500.0  # ends 500 us after the next step's start
    pacer, _ = run(work)
    s = pacer.summary()
    assert s["overruns"] == 1 and s["max_consecutive_overruns"] == 1
    assert s["jitter_max_us"] == pytest.approx(500.0, abs=2.0)  # step 11 starts late...
    assert s["slipped_ms"] == 0.0  # ...by less than a step: caught up, not slipped
    assert pacer.jitter_ns[12] < 2 * US  # step 12 is on schedule again


def test_a_stall_longer_than_a_step_slips_the_schedule() -> None:
    work = [300.0] * 50
    work[10] = 5300.0  # a 5 ms stall
    pacer, _ = run(work)
    s = pacer.summary()
    assert s["slipped_ms"] == pytest.approx(4.3, abs=0.01)  # 5.3 ms of work in a 1 ms slot
    assert s["overruns"] == 1  # no burst of late steps after it
    caught_up, _ = run(work, catch_up=True)
    # step 10, then the six steps that make up its 4.3 ms at 0.7 ms a step (hand-counted)
    assert caught_up.summary()["overruns"] == 7
    assert caught_up.summary()["overrun_bursts"] == 1  # one stall, one burst
    assert caught_up.summary()["jitter_max_step"] == 11  # the step after the stall
    assert caught_up.summary()["compute_max_step"] == 10


def test_separate_stalls_are_separate_bursts() -> None:
    work = [300.0] * 60
    work[10] = work[11] = 1500.0  # two late steps in a row: one burst
    work[40] = 1500.0
    s = run(work)[0].summary()
    assert s["overruns"] == 3 and s["overrun_bursts"] == 2 and s["max_consecutive_overruns"] == 2


def test_warn_prints_at_most_once_a_second_and_abort_ends_after_n_in_a_row() -> None:
    work = [300.0] * 20 + [1200.0] * 10 + [300.0] * 10
    _, warnings = run(work, "warn")
    assert len(warnings) == 1 and "overran" in warnings[0]
    pacer, warnings = run(work, "abort", abort_after=4)
    assert warnings[-1].startswith("ABORT 4 overruns in a row")
    assert pacer.overruns == 4


def test_an_unknown_policy_is_refused() -> None:
    with pytest.raises(ValueError, match="overrun policy"):
        Pacer(0.001, 10, "ignore")


# -- through the orchestrator, with the offline FMUs -------------------------------------------
def test_realtime_runs_report_their_timing(nedc_scenario, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from .test_integration import run

    s = run(nedc_scenario, tmp_path / "out", "--realtime", "--set", "stop_time=1")
    assert s["status"] == "ok" and s["steps"] == 1000
    rt = s["realtime"]
    assert set(rt) >= {"overruns", "jitter_p50_us", "jitter_p99_us", "jitter_max_us"}
    assert rt["compute_p99_us"] > 0 and rt["statistics_over_steps"] == 999
    assert s["wall_time_s"] >= 0.99 - rt["slipped_ms"] / 1000  # paced: never faster than real


def test_overrun_abort_ends_the_run_as_a_fault(nedc_scenario, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from .test_integration import run

    # A 5 us step: four Python FMUs cannot keep it, every step overruns (a 20 us step no longer
    # does: without limits the C kernel takes the paced steps, about 15 us each here).
    s = run(
        nedc_scenario,
        tmp_path / "out",
        "--realtime",
        "--set",
        "step=0.000005",
        "--set",
        "stop_time=0.005",
        "--set",
        "record.interval=0.00005",
        "--set",
        "realtime.overrun=abort",
        "--set",
        "realtime.abort_after=5",
    )
    assert s["status"] == "fault" and s["exit_code"] == 1
    assert s["fault"]["unit"] == "realtime" and "5 overruns in a row" in s["fault"]["reason"]
    assert s["realtime"]["overruns"] == 5 and s["steps"] < 20
