"""Shared fixtures: the built FMUs and scenario helpers."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMU_NAMES = [
    "Driver",
    "EvPowertrain",
    "RoadLoad",
    "TestBed",
    "EngineEmulator",
    "HevPowertrain",
    "Hcu",
    "CanBridge",
]
MODEL_SCRIPTS = {
    "Driver": "bench_driver.py",
    "EvPowertrain": "bench_ev_powertrain.py",
    "RoadLoad": "bench_roadload.py",
    "TestBed": "bench_testbed.py",
    "EngineEmulator": "bench_engine_emulator.py",
    "HevPowertrain": "bench_hev_powertrain.py",
    "Hcu": "bench_hcu.py",
    "CanBridge": "bench_can_bridge.py",
}
# Project files an FMU bundles beyond the adapter base and the physics (as the Makefile does).
EXTRA_FILES = {"CanBridge": [ROOT / "src" / "canbridge", ROOT / "dbc" / "testbed.dbc"]}


def build_fmu(name: str, dest: Path) -> Path:
    """Build one of the project's FMUs with pythonfmu, as `make fmus` does."""
    return build_script(ROOT / "models" / MODEL_SCRIPTS[name], name, dest, bench=True)


def build_script(script: Path, name: str, dest: Path, bench: bool = False) -> Path:
    """Build the FMU ``name`` from a pythonfmu script; ``bench``: it is a BenchSlave."""
    env_path = f"{ROOT / 'src'}:{ROOT / 'models'}"
    shared = [str(ROOT / "models" / "benchfmu.py"), str(ROOT / "src" / "benchphysics")]
    subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", str(script)]
        + (shared if bench else [])
        + [str(f) for f in EXTRA_FILES.get(name, [])]
        + ["-d", str(dest), "--no-variable-step"],
        check=True,
        capture_output=True,
        env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"},
    )
    fmu = dest / f"{name}.fmu"
    subprocess.run([sys.executable, str(NATIVE_TOOL), "relink", str(native_wrapper()), str(fmu)],
                   check=True)  # fmt: skip
    return fmu


NATIVE_TOOL = ROOT / "native" / "pythonfmu_native.py"


def native_wrapper() -> Path:
    """pythonfmu's wrapper linked against libpython, as `make fmus` builds it (once)."""
    lib = ROOT / "build" / "native" / "libpythonfmu-export.so"
    if not lib.is_file():
        subprocess.run([sys.executable, str(NATIVE_TOOL), "build", str(lib.parent)], check=True)
    return lib


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`make test` builds fmus/ first; without it, build them once into a temp folder."""
    built = ROOT / "fmus"
    if all((built / f"{n}.fmu").is_file() for n in FMU_NAMES):
        return built
    dest = tmp_path_factory.mktemp("fmus")
    for n in FMU_NAMES:
        build_fmu(n, dest)
    return dest


def copy_nedc_scenario(root: Path, fmu_dir: Path) -> Path:
    """scenarios/nedc.yaml copied into ``root`` next to a link to the FMUs in use."""
    return scenario_copy(root, fmu_dir, "nedc.yaml")


def scenario_copy(tmp_path: Path, fmu_dir: Path, name: str) -> Path:
    """scenarios/NAME copied next to a link to the FMUs in use."""
    text = (ROOT / "scenarios" / name).read_text()
    if not (tmp_path / "fmus").exists():
        (tmp_path / "fmus").symlink_to(fmu_dir)
        (tmp_path / "scenarios").mkdir(exist_ok=True)
    path = tmp_path / "scenarios" / name
    path.write_text(text)
    return path


@pytest.fixture()
def nedc_scenario(tmp_path: Path, fmu_dir: Path) -> Path:
    """scenarios/nedc.yaml copied next to a link to the FMUs in use."""
    return scenario_copy(tmp_path, fmu_dir, "nedc.yaml")


FIXTURES = Path(__file__).parent / "fixtures"


def build_c_fmu(source: Path, description: Path, name: str, dest: Path, fmi: int) -> Path:
    """Build an FMU written in C, as the Makefile does CEvPowertrain and CEvPowertrain3: the
    machine's C compiler against the FMI headers fmpy ships (``c/`` on the include path for
    c/fmi3_stubs.h), the binary under binaries/linux64 (FMI 2) or binaries/x86_64-linux
    (FMI 3). Skips the test without a compiler."""
    import fmpy

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler to build the C FMUs")
    headers = Path(fmpy.__file__).parent / "c-code"
    tree = dest / f"build-{name}"
    binaries = tree / "binaries" / ("x86_64-linux" if fmi == 3 else "linux64")
    binaries.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        [cc, "-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wall", "-Wextra",
         "-Werror", f"-I{headers}", f"-I{ROOT / 'c'}", "-o", str(binaries / f"{name}.so"),
         str(source), "-lm"],
        check=True,
    )  # fmt: skip
    fmu = dest / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(description, "modelDescription.xml")
        z.write(binaries / f"{name}.so", f"{binaries.relative_to(tree)}/{name}.so")
        z.write(source, f"sources/{source.name}")
    return fmu


def c_fmu(name: str, dest: Path) -> Path:
    """fmus/NAME.fmu when `make fmus` built it, else NAME built from c/ into ``dest``."""
    built = ROOT / "fmus" / f"{name}.fmu"
    if built.is_file():
        return built
    folder, fmi = {"CEvPowertrain": ("ev_powertrain", 2), "CEvPowertrain3": ("ev_powertrain3", 3)}[
        name
    ]
    src = ROOT / "c" / folder
    return build_c_fmu(src / f"{folder}.c", src / "modelDescription.xml", name, dest, fmi)


@pytest.fixture(scope="session")
def fmi3_fixture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Fmi3Fixture (tests/fixtures/fmi3_fixture), built once per session."""
    src = FIXTURES / "fmi3_fixture"
    dest = tmp_path_factory.mktemp("fmi3_fixture")
    return build_c_fmu(
        src / "fmi3_fixture.c", src / "modelDescription.xml", "Fmi3Fixture", dest, fmi=3
    )


@pytest.fixture(scope="session")
def fixture_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The misbehaving test FMUs of tests/fixtures/, built once per session."""
    dest = tmp_path_factory.mktemp("fixture_fmus")
    return {
        "FaultFixture": build_script(
            FIXTURES / "fault_fixture.py", "FaultFixture", dest, bench=True
        ),
        "PlainRaiser": build_script(FIXTURES / "plain_raiser.py", "PlainRaiser", dest),
        "ClashA": build_script(FIXTURES / "clash_a" / "clash_model.py", "ClashA", dest),
        "ClashB": build_script(FIXTURES / "clash_b" / "clash_model.py", "ClashB", dest),
    }


@pytest.fixture(scope="session")
def unit_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The FMUs in other units of tests/fixtures/ (conversions, contract maps), built once."""
    dest = tmp_path_factory.mktemp("unit_fmus")
    return {
        name: build_script(FIXTURES / script, name, dest, bench=True)
        for name, script in (
            ("UnitsEcho", "units_echo.py"),
            ("SupplierPowertrain", "supplier_powertrain.py"),
        )
    }


@pytest.fixture()
def hil_scenario(tmp_path: Path, fmu_dir: Path) -> Path:
    """scenarios/nedc_hil.yaml copied next to a link to the FMUs in use."""
    return scenario_copy(tmp_path, fmu_dir, "nedc_hil.yaml")


def copy_tree(src: Path, dst: Path) -> None:
    shutil.copytree(src, dst)
