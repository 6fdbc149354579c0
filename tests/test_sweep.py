"""Sweeps: the sweep: section, the process pool, the Dask backend, sweep.json and report.md."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orchestrator.cli import main
from orchestrator.errors import ScenarioError
from orchestrator.scenario.model import load_scenario
from orchestrator.sweep.runner import SweepOptions, run_sweep
from orchestrator.sweep.variants import SweepProgress, load_variants

ROOT = Path(__file__).resolve().parents[1]

TWO_VARIANTS = """
sweep:
  reference_source: a test
  figure: {file: cmp.png, title: two variants, window: [0.0, 2.0]}
  variants:
    - name: penalty
      set: {roadload.penalty: true}
      reference: {speed_error_max_pct: 2.2}
    - name: nopenalty_J0.1
      set: {roadload.penalty: false, testbed.inertia: 0.1, roadload.bench_inertia: 0.1}
"""


def with_sweep(nedc: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = nedc.parent / name
    path.write_text(nedc.read_text() + text)
    return path


def test_a_grid_expands_to_every_combination_in_key_order(nedc_scenario: Path) -> None:
    path = with_sweep(
        nedc_scenario,
        "\nsweep:\n  grid:\n    roadload.penalty: [true, false]\n"
        "    testbed.meter_sample_rate: [100, 10, 1]\n",
    )
    spec = load_scenario(path).sweep
    assert spec is not None
    variants = spec.expand()
    assert [v.name for v in variants] == [
        "penalty=true_meter_sample_rate=100",
        "penalty=true_meter_sample_rate=10",
        "penalty=true_meter_sample_rate=1",
        "penalty=false_meter_sample_rate=100",
        "penalty=false_meter_sample_rate=10",
        "penalty=false_meter_sample_rate=1",
    ]
    assert variants[4].set == {"roadload.penalty": False, "testbed.meter_sample_rate": 10}


def test_grid_and_variants_together_are_refused_with_the_line(nedc_scenario: Path) -> None:
    n = len(nedc_scenario.read_text().splitlines())
    path = with_sweep(
        nedc_scenario,
        "\nsweep:\n  grid: {roadload.kp: [1, 2]}\n  variants:\n    - {name: a, set: {}}\n",
    )
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    (p,) = e.value.problems
    assert p.line == n + 2 and p.key == "sweep"
    assert "either 'variants' or 'grid'" in p.message


def test_a_bad_override_is_located_at_the_variant(nedc_scenario: Path) -> None:
    """Problems found with the FMUs point at the variant's key, not at the base scenario."""
    n = len(nedc_scenario.read_text().splitlines())
    path = with_sweep(
        nedc_scenario,
        "\nsweep:\n  variants:\n    - name: ok\n      set: {roadload.kp: 50.0}\n"
        "    - name: bad\n      set:\n        testbed.meter_sample_rate: 0.5\n"
        "        roadload.kpp: 3.0\n",
    )
    with pytest.raises(ScenarioError) as e:
        load_variants(path)
    problems = {p.key: p for p in e.value.problems}
    rate = problems["sweep.variants[1].set.testbed.meter_sample_rate"]
    assert rate.line == n + 8 and "1" in rate.message  # below the declared minimum of 1 Hz
    typo = problems["sweep.variants[1].set.roadload.kpp"]
    assert typo.line == n + 9
    assert len(e.value.problems) == 2


def test_a_scenario_without_sweep_is_refused(nedc_scenario: Path, capsys) -> None:
    assert main(["sweep", str(nedc_scenario)]) == 2
    assert "no 'sweep:' section" in capsys.readouterr().err


def _metrics(sweep: dict) -> dict[str, dict[str, float]]:
    return {row["name"]: row["metrics"] for row in sweep["variants"]}


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> tuple[Path, dict]:
    """The two-variant sweep of a 12 s run (first launch at 11 s) through the process pool."""
    base = tmp_path_factory.mktemp("pool")
    (base / "fmus").symlink_to(fmu_dir)
    (base / "scenarios").mkdir()
    path = base / "scenarios" / "two.yaml"
    path.write_text((ROOT / "scenarios" / "nedc.yaml").read_text() + TWO_VARIANTS)
    out = base / "out"
    opts = SweepOptions(out=out, workers=2, quiet=True)
    return path, run_sweep(path, ["stop_time=12"], opts)


def test_the_pool_writes_one_row_and_folder_per_variant(pool_sweep: tuple[Path, dict]) -> None:
    path, sweep = pool_sweep
    out = path.parents[1] / "out"
    assert [r["name"] for r in sweep["variants"]] == ["penalty", "nopenalty_J0.1"]
    assert sweep["backend"] == {"kind": "processes", "workers": 2}
    on, off = sweep["variants"]
    assert on["overrides"] == {"roadload.penalty": True}
    assert off["overrides"]["testbed.inertia"] == 0.1
    assert on["reference"] == {"speed_error_max_pct": 2.2}
    for row in sweep["variants"]:
        assert row["status"] == "ok" and row["sim_time_s"] == pytest.approx(12.0)
        summary = json.loads((out / row["results"] / "summary.json").read_text())
        assert summary["metrics"] == row["metrics"]
        scenario = json.loads((out / row["results"] / "scenario.json").read_text())
        assert scenario["stop_time"] == 12.0
        assert (out / row["results"] / "fig10_dyno_speed.png").is_file()
    written = json.loads((out / "sweep.json").read_text())
    assert written == sweep
    report = (out / "report.md").read_text()
    assert "| [penalty](penalty/report.md) |" in report and "![cmp](cmp.png)" in report
    assert (out / "cmp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The two variants really differ: the inertia and the penalty switch reached the FMUs.
    assert on["metrics"]["dyno_speed_error_max_rpm"] != off["metrics"]["dyno_speed_error_max_rpm"]


def test_a_variant_equals_the_single_run_with_the_same_overrides(
    pool_sweep: tuple[Path, dict], tmp_path: Path
) -> None:
    path, sweep = pool_sweep
    out = tmp_path / "single"
    args = ["--set", "stop_time=12", "--set", "roadload.penalty=false"]
    args += ["--set", "testbed.inertia=0.1", "--set", "roadload.bench_inertia=0.1"]
    assert main([str(path), "--out", str(out), "--quiet", "--no-plots", *args]) == 0
    single = json.loads((out / "summary.json").read_text())["metrics"]
    assert _metrics(sweep)["nopenalty_J0.1"] == single


def test_dask_local_cluster_gives_the_same_metrics_as_the_pool(
    pool_sweep: tuple[Path, dict], tmp_path: Path
) -> None:
    distributed = pytest.importorskip("distributed")
    path, pooled = pool_sweep
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    try:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        opts = SweepOptions(out=tmp_path / "dask", scheduler=cluster.scheduler_address, quiet=True)
        dasked = run_sweep(path, ["stop_time=12"], opts)
    finally:
        cluster.close()
    assert dasked["backend"]["kind"] == "dask"
    assert [r["status"] for r in dasked["variants"]] == ["ok", "ok"]
    assert _metrics(dasked) == _metrics(pooled)
    # The results folders came back from the workers, figures included.
    for row in dasked["variants"]:
        folder = tmp_path / "dask" / row["results"]
        assert (folder / "results.mf4").stat().st_size > 0
        assert (folder / "fig09_velocity.png").is_file()


def test_progress_counts_variants_and_the_aggregate_realtime_factor() -> None:
    import io
    import time

    stream = io.StringIO()
    p = SweepProgress("t", total_variants=3, total_sim_s=300.0, stream=stream)
    p.start = time.perf_counter() - 4.0  # as if started 4 s ago
    p.update("a", 100.0)
    p.update("b", 20.0)
    p.finished("a", "ok")
    # 120 simulated seconds over 4 wall seconds: 30x real time, all variants together.
    assert p.realtime_factor() == pytest.approx(30.0, rel=0.05)
    line = stream.getvalue()
    assert "sweep t: 1/3 variants done, 1 running; 120 of 300 s simulated" in line
    assert "(a: ok)" in line


def test_two_dask_workers_filling_one_file_cache_at_once_do_not_collide(
    nedc_scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two workers on one machine share the FMU cache. Worker B fills it while worker A is
    between writing its part file and renaming it (the race that failed a fresh CI run)."""
    import tempfile

    from orchestrator.sweep import on_dask as dasksweep

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    scenario = load_scenario(nedc_scenario)
    refs, blobs = dasksweep.ship_files(scenario)
    rename = Path.replace
    interleaved: list[bool] = []

    def replace(self: Path, target: Path) -> Path:
        if not interleaved:  # worker A is about to rename: worker B runs first, to the end
            interleaved.append(True)
            dasksweep._localise(scenario, refs, blobs)
        return rename(self, target)

    monkeypatch.setattr(Path, "replace", replace)
    local = dasksweep._localise(scenario, refs, blobs)
    cache = tmp_path / "dynobed-shipped"
    assert interleaved and not list(cache.glob("*.part"))
    for unit, spec in local.fmus.items():
        assert spec.fmu.read_bytes() == scenario.fmu_path(unit).read_bytes()
