"""Every way a run can end, in every kind of run: one loop decides, so every cell agrees.

FaultFixture alone (tests/fixtures/fault_fixture.py) misbehaves at t = 0.5 s in a run of 1 s,
1 ms steps, a row every 10 ms. The same misbehaviour must end a plain run, a run with
``limits:`` (never reached) and a run paced to the wall clock the same way: status, exit code,
steps and the rows on disk. The expected values are derived by hand from the fault's step:

* ``raise`` in step 500 (t = 0.5 s): the step is not a good one -> 500 steps, rows 0..0.50 s;
* ``nan``: step 499 ends at 0.5 s with y = NaN -> 499 steps, rows 0..0.49 s;
* ``discard`` (fmi2Discard + fmi2Terminated: the FMU ends the run) in step 500: completed ->
  501 steps, rows 0..0.50 s (0.501 s falls between rows), status ``terminated``, exit 0;
* ``raise_terminate``: all 1000 steps, then fmi2Terminate fails -> ``fault``, exit 1;
* ``sigint`` / ``sigterm`` sent by the model to its own process in step 500: that step is
  completed -> 501 steps, ``interrupted``, exit 130 / 143.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from orchestrator.cli import main

from .test_integration import read_csv

KINDS = {
    "plain": {},
    "limits": {"limits": {"shaft_speed": {"signals": ["faulty.y"], "max": 1.0e9}}},
    "realtime": {"realtime": {"enabled": True, "overrun": "count"}},
}
# mode -> (status, exit code, steps, last row's time)
EXPECTED = {
    "raise": ("fault", 1, 500, 0.50),
    "nan": ("fault", 1, 499, 0.49),
    "discard": ("terminated", 0, 501, 0.50),
    "raise_terminate": ("fault", 1, 1000, 1.00),
    "sigint": ("interrupted", 130, 501, 0.50),
    "sigterm": ("interrupted", 143, 501, 0.50),
}


def scenario(tmp_path: Path, fmu: Path, mode: str, kind: str) -> Path:
    data: dict[str, Any] = {
        "name": f"matrix_{mode}_{kind}",
        "step": 0.001,
        "stop_time": 1.0,
        "fmus": {
            "faulty": {
                "fmu": str(fmu),
                "parameters": {"mode": mode, "fault_time": 0.5},
                "start": {"u": 0.25},
            }
        },
        "connections": [],
        "record": {"format": "csv"},
        **KINDS[kind],
    }
    path = tmp_path / f"{mode}_{kind}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("mode", list(EXPECTED))
def test_every_end_is_the_same_in_every_kind_of_run(
    fixture_fmus: dict[str, Path], tmp_path: Path, capsys: Any, mode: str, kind: str
) -> None:
    out = tmp_path / "out"
    code = main([str(scenario(tmp_path, fixture_fmus["FaultFixture"], mode, kind)),
                 "--out", str(out), "--quiet", "--no-plots"])  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    status, exit_code, steps, last_row = EXPECTED[mode]
    assert (s["status"], code, s["steps"]) == (status, exit_code, steps)
    data = read_csv(out / "results.csv")
    rows = int(round(last_row / 0.01)) + 1
    assert s["results"]["rows"] == rows
    np.testing.assert_allclose(data["time"], np.arange(rows) * 0.01, atol=1e-12)
    # Every row on disk is a good one: y is the step's end time, echo the held input.
    np.testing.assert_allclose(data["faulty.y"], data["time"], atol=1e-12)
    assert (data["faulty.echo"][1:] == 0.25).all()
    if status == "fault":
        assert s["fault"]["unit"] == "faulty"
    if status == "interrupted":
        assert s["interrupted_by"] == mode.upper()
    capsys.readouterr()


@pytest.mark.parametrize("kind", list(KINDS))
def test_a_nan_wins_over_the_failure_it_causes_in_the_same_step(
    fixture_fmus: dict[str, Path], tmp_path: Path, capsys: Any, kind: str
) -> None:
    """``faulty`` turns NaN at the end of step 499 (t = 0.5 s); ``strict``, stepped after it in
    the same step, raises on that NaN input. The NaN is the cause and is reported: the failed
    step's partial outputs are checked, in every kind of run."""
    path = scenario(tmp_path, fixture_fmus["FaultFixture"], "nan", kind)
    data = yaml.safe_load(path.read_text())
    data["fmus"]["strict"] = {
        "fmu": str(fixture_fmus["FaultFixture"]),
        "parameters": {"mode": "strict", "fault_time": 0.0},
    }
    data["connections"] = ["faulty.echo -> strict.u"]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet", "--no-plots"]) == 1
    s = json.loads((out / "summary.json").read_text())
    f = s["fault"]
    assert (s["status"], s["steps"]) == ("fault", 499)
    assert (f["unit"], f["call"], f["time_s"], f["reason"]) == (
        "faulty",
        "fmi2GetReal",
        0.5,
        "faulty.y is nan",
    )
    capsys.readouterr()
