"""Fuzzing the scenario loader: whatever the file or the command line holds, loading and checking
it either succeeds or raises ScenarioError (the documented InputError for bad input).

Example counts are bounded so that the suite stays fast in CI; hypothesis keeps the failing
examples it finds in .hypothesis/ and tries them first next time.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.errors import ScenarioError
from orchestrator.run.runner import Prepared, prepare

ROOT = Path(__file__).resolve().parents[1]
NEDC = yaml.safe_load((ROOT / "scenarios" / "nedc.yaml").read_text())

KEYS = sorted(
    {"name", "description", "cycle", "cycle_parameter", "step", "start_time", "stop_time"}
    | {"fmus", "connections", "record", "metrics", "fmu", "parameters", "start", "interval"}
    | {"variables", "block_steps", "velocity", "reference", "actual", "distance", "kp", "grade"}
    | set(NEDC["fmus"])
)
FMUS = ["../fmus/Driver.fmu", "../fmus/RoadLoad.fmu", "../fmus/TestBed.fmu", "../fmus/Nope.fmu"]

scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**12), 10**12)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
    | st.sampled_from(FMUS + ["nedc", "outputs", "driver.v_cycle", "a.b -> c.d", "1e-3", ""])
    | st.sampled_from([c for c in NEDC["connections"]])
)
keys = st.sampled_from(KEYS) | st.text(max_size=8)
structures = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=5),
    max_leaves=25,
)
FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture()
def scenario_file(nedc_scenario: Path) -> Path:
    """A file next to the NEDC scenario (so ../fmus/ resolves), rewritten by each example."""
    return nedc_scenario.with_name("fuzz.yaml")


def load(path: Path, overrides: list[str] | None = None) -> Prepared | None:
    """Load and check; only ScenarioError may come out, and it must carry problems."""
    try:
        return prepare(path, overrides)
    except ScenarioError as e:
        assert e.problems and all(p.message for p in e.problems)
        return None


def paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path and list index of ``data``."""
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += paths(v, prefix + (i,))
    return out


NEDC_PATHS = paths(NEDC)


def test_the_nedc_scenario_itself_loads(nedc_scenario: Path) -> None:
    assert load(nedc_scenario) is not None


@FUZZ
@given(data=st.dictionaries(keys, structures, max_size=8))
def test_random_structures(scenario_file: Path, data: dict[Any, Any]) -> None:
    scenario_file.write_text(yaml.safe_dump(data))
    load(scenario_file)


@FUZZ
@given(
    where=st.sampled_from(NEDC_PATHS),
    action=st.sampled_from(["replace", "delete", "add"]),
    value=structures,
    key=keys,
)
def test_one_change_to_the_nedc_scenario(
    scenario_file: Path, where: tuple[Any, ...], action: str, value: Any, key: Any
) -> None:
    data = copy.deepcopy(NEDC)
    parent = data
    for part in where[:-1]:
        parent = parent[part]
    last = where[-1]
    if action == "replace":
        parent[last] = value
    elif action == "delete":
        del parent[last]
    elif isinstance(parent[last], dict):
        parent[last][key] = value
    elif isinstance(parent[last], list):
        parent[last].append(value)
    else:
        parent[last] = {key: value}
    scenario_file.write_text(yaml.safe_dump(data))
    load(scenario_file)


@FUZZ
@given(
    key=st.sampled_from([".".join(map(str, p)) for p in NEDC_PATHS] + ["roadload.kp"]) | keys,
    value=st.text(max_size=30) | st.sampled_from(["[1, 2]", "{a: 1}", ".nan", "-1", "true", ""]),
)
def test_random_command_line_overrides(nedc_scenario: Path, key: str, value: str) -> None:
    load(nedc_scenario, [f"{key}={value}"])


@settings(max_examples=100, deadline=None)
@given(text=st.text(max_size=300) | st.binary(max_size=300))
def test_random_text(tmp_path_factory: pytest.TempPathFactory, text: str | bytes) -> None:
    path = tmp_path_factory.mktemp("text", numbered=True) / "random.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
    load(path)
