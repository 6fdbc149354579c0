"""The benchmark harness cannot rot: its FMUs build and validate, its runners agree.

No timing is asserted (speed is measured by ``make bench``, not tested); what is tested is that
every runner computes the same trajectory of the synthetic ring on a short run, that the check
would notice a runner that does not, and that the ring node's physics is what its docstring says.
"""

from __future__ import annotations

import importlib.util
import math
import shutil
import zipfile
from pathlib import Path
from typing import Any

import pytest
from bench.floor import run_floor, run_naive
from bench.harness import TOLERANCE, Launcher, Series, deviation
from bench.orchestrated import run_orchestrator
from bench.purepython import run_pure_python
from bench.report import format_report, summarize
from bench.ringmodel import N_NODES, RingNodeModel, node_constants
from bench.synthetic import SCENARIO, build_fmus, identifier
from bench.system import System, load_system
from fmpy.validation import validate_fmu

from orchestrator.scenario.model import load_scenario

EVERY = 100  # sample every 0.1 s


@pytest.fixture(scope="module")
def ring_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of bench/synthetic.yaml whose FMUs are built afresh beside it."""
    root = tmp_path_factory.mktemp("ring")
    (root / "bench").mkdir()
    shutil.copy(SCENARIO, root / "bench" / "synthetic.yaml")
    build_fmus(root / "build" / "bench" / "fmus", force=True)
    return root


@pytest.fixture(scope="module")
def scenario(ring_dir: Path) -> Path:
    return ring_dir / "bench" / "synthetic.yaml"


@pytest.fixture(scope="module")
def one_second(scenario: Path, tmp_path_factory: pytest.TempPathFactory) -> System:
    return load_system(scenario, tmp_path_factory.mktemp("work"), ["stop_time=1.0"])


@pytest.fixture(scope="module")
def reference(one_second: System) -> dict[str, Any]:
    return run_pure_python(one_second, EVERY)


def test_ring_fmus_build_validate_and_are_distinct(ring_dir: Path) -> None:
    fmus = sorted((ring_dir / "build" / "bench" / "fmus").glob("*.fmu"))
    assert [f.stem for f in fmus] == [identifier(k) for k in range(1, N_NODES + 1)]
    modules = set()
    for fmu in fmus:
        assert validate_fmu(str(fmu)) == []
        with zipfile.ZipFile(fmu) as z:
            modules.add(z.read("resources/slavemodule.txt").decode().strip())
            assert f"binaries/linux64/{fmu.stem}.so" in z.namelist()
    assert len(modules) == N_NODES


def test_the_system_is_the_one_described(one_second: System) -> None:
    assert one_second.order == [f"ring{k}" for k in range(1, 6)]
    assert len(one_second.links) == 10
    assert one_second.n_steps == 1000 and one_second.step == 0.001


def test_the_benchmark_scenario_is_five_fmus_ten_connections_a_minute_at_1_ms() -> None:
    s = load_scenario(SCENARIO, [])
    assert (len(s.fmus), len(s.connections), s.step, s.stop_time) == (5, 10, 0.001, 60.0)


def test_floor_naive_and_orchestrator_agree_with_pure_python(
    one_second: System, reference: dict[str, Any], scenario: Path, tmp_path: Path
) -> None:
    runs = {
        "floor": run_floor(one_second, EVERY),
        "floor-fmpy": run_floor(one_second, EVERY, "fmpy"),
        "naive": run_naive(one_second, EVERY),
        "orchestrator": run_orchestrator(
            scenario, one_second, tmp_path / "out", EVERY, ["stop_time=1.0", "record.interval=0.1"]
        ),
    }
    ref = reference["samples"]
    assert len(ref["times"]) == 10 and ref["times"][-1] == pytest.approx(1.0)
    for name, run in runs.items():
        assert run["steps"] == 1000, name
        assert deviation(run["samples"], ref) <= TOLERANCE, name
    # The floor and the naive loop call the same physics with the same floats: bit for bit.
    assert runs["floor"]["samples"]["values"] == ref["values"]
    assert runs["naive"]["samples"]["values"] == ref["values"]


def test_the_c_floor_computes_the_same_floats(
    one_second: System, reference: dict[str, Any]
) -> None:
    from bench.cfloor import build_library, run_cfloor

    try:
        build_library()
    except OSError as e:
        pytest.skip(f"no C compiler: {e}")
    run = run_cfloor(one_second, EVERY)
    assert run["steps"] == 1000
    assert run["samples"]["values"] == reference["samples"]["values"]


def test_the_agreement_check_tells_the_coupling_schemes_apart(
    one_second: System, reference: dict[str, Any]
) -> None:
    jacobi = run_pure_python(one_second, EVERY, "jacobi")
    assert deviation(jacobi["samples"], reference["samples"]) > 100 * TOLERANCE


def test_deviation_is_relative_to_each_signal_and_strict_about_times() -> None:
    ref = {"names": ["a.x", "a.y"], "times": [0.1, 0.2], "values": [[1.0, 10.0], [-2.0, 20.0]]}
    off = {"names": ["a.y", "a.x"], "times": [0.1, 0.2], "values": [[10.0, 1.0], [20.5, -2.0]]}
    assert deviation(off, ref) == pytest.approx(0.5 / 20.0)
    shifted = {**off, "times": [0.1, 0.3]}
    assert deviation(shifted, ref) == math.inf


def test_a_ring_node_follows_its_transfer_functions() -> None:
    """Hand-derived: with u1 = u2 = 1 held, y2 -> km (u1 + u2) = 0.8, and y1 oscillates about
    kf - kb = 0.2 with the amplitude |G1(j w)| = 1 / sqrt((1 - r^2)^2 + (2 zeta r)^2)."""
    c = node_constants(1)
    dt = 0.001
    model = RingNodeModel(1, dt)
    period = 1.0 / c.excitation_hz
    n_settle, n_cycle = 20_000, round(period / dt)
    y1s = []
    y2 = 0.0
    for k in range(n_settle + n_cycle):
        y1, y2 = model.step(k * dt, 1.0, 1.0)
        if k >= n_settle:
            y1s.append(y1)
    r = c.excitation_hz / c.natural_hz
    gain = 1.0 / math.sqrt((1.0 - r * r) ** 2 + (2.0 * c.damping * r) ** 2)
    assert y2 == pytest.approx(c.k_mix * 2.0, rel=1e-9)
    assert (max(y1s) + min(y1s)) / 2 == pytest.approx(c.k_forward - c.k_back, abs=2e-3)
    assert (max(y1s) - min(y1s)) / 2 == pytest.approx(gain, rel=2e-3)


def test_a_child_run_reports_time_memory_and_samples(scenario: Path) -> None:
    run = Launcher(cpu=0, verbose=False).run("floor", scenario, ["stop_time=0.2"])
    assert run["steps"] == 200 and run["loop_s"] > 0
    assert 10 < run["peak_rss_mb"] < 2000
    assert len(run["samples"]["times"]) == 0  # sampled every 1000 steps: none in 200


def test_the_report_names_every_runner_and_its_agreement(
    one_second: System, reference: dict[str, Any]
) -> None:
    floor = Series("floor", [{**run_floor(one_second, EVERY), "peak_rss_mb": 100.0}])
    ref = Series("python", [{**reference, "peak_rss_mb": 90.0}])
    rows = summarize({"floor": floor, "python": ref}, {"floor": "python"}, 1.0)
    assert rows["floor"]["agrees"] is True and rows["floor"]["ratio_to_floor"] == 1.0
    meta = {"date": "d", "host": "h", "cpus": 2, "cpu": 0, "niceness": 10, "repeats": 1}
    meta["uptime"] = "load average: 1.0"
    syn = {"scenario": "s", "fmus": 5, "connections": 10, "steps": 1000, "step_s": 0.001}
    syn.update({"sim_time_s": 1.0, "runners": rows, "tolerance": TOLERANCE})
    text = format_report({"meta": meta, "synthetic": syn})
    assert "raw-FMI floor" in text and "pure Python, no FMI" in text and "yes (" in text


@pytest.mark.parametrize("peer", ["ecospy", "libcosimpy"])
def test_peer_masters_agree_with_the_jacobi_reference(peer: str, one_second: System) -> None:
    if importlib.util.find_spec(peer) is None:
        pytest.skip(f"{peer} is not installed (pip install -e '.[bench]')")
    try:
        __import__(peer)
    except OSError as e:  # ecospy without Debian's libtbb12
        pytest.skip(f"{peer} cannot load: {e}")
    from bench.peers import PEERS

    run = PEERS[peer](one_second, EVERY)
    jacobi = run_pure_python(one_second, EVERY, "jacobi")
    assert deviation(run["samples"], jacobi["samples"]) <= TOLERANCE
