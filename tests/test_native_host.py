"""The FMUs in a host that is not Python: a C program calling the FMI API through dlopen.

* TestBed steps for 1 s in the C host and matches the analytic solution.
* Every FMU of ours, 20 times, each in a new process: load, instantiate, 1 s, terminate, free,
  dlclose, exit. A crash is a signal (SIGSEGV in ``Py_FinalizeEx`` before the wrapper stopped
  finalizing the interpreter); the table of counts is printed.
* In a Python that lacks numpy, scipy or python-can, fmi2Instantiate returns NULL with a logged
  message naming the missing package: no crash, the library still unloads.
* Driver.fmu at its default parameters (no drive cycle) through fmpy's raw FMI calls: refused at
  fmi2ExitInitializationMode with a message, and no step succeeds afterwards.

Run as a script, ``python tests/test_native_host.py FMU_DIR [RUNS]`` prints the crash table for
the FMUs in FMU_DIR (how the "before" numbers in docs/native-hosts.md were measured).
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import pythonfmu
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

ROOT = Path(__file__).resolve().parents[1]
HOST_C = Path(__file__).parent / "native" / "fmu_host.c"
UNLOAD_RUNS = 20  # processes per FMU
STEP, STEPS = 0.001, 1000  # 1 s
# How the C host runs each FMU for 1 s: String parameters set before initialisation, Real
# inputs held. The driver needs a cycle (it refuses to start without one); the CAN bridge opens
# python-can's in-process 'virtual' bus (nobody answers, so it goes to its safe state after the
# DBC timeout and runs on: its RX-timeout path is exercised too).
HOST_CASES: dict[str, dict[str, dict[str, str]]] = {
    "Driver": {"str": {"cycle_file": "nedc"}},
    "EvPowertrain": {"set": {"accel_pedal": "0.3", "shaft_speed": "100"}},
    "RoadLoad": {"set": {"shaft_torque_meas": "50", "dyno_speed": "10"}},
    "TestBed": {"set": {"shaft_torque": "10", "dyno_torque_cmd": "0"}},
    "EngineEmulator": {},
    "HevPowertrain": {},
    "Hcu": {},
    "CanBridge": {"str": {"interface": "virtual", "channel": "dynobed-test"}},
    "CEvPowertrain": {"set": {"accel_pedal": "0.3", "shaft_speed": "100"}},
}


def compile_host(dest: Path) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed for this test"
    exe = dest / "fmu_host"
    subprocess.run(
        [cc, "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(HOST_C), "-ldl"],
        check=True,
    )  # fmt: skip
    return exe


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_host(tmp_path_factory.mktemp("host"))


def host_env(**extra: str) -> dict[str, str]:
    """The FMU embeds this machine's Python; its code needs numpy and scipy (the CAN bridge also
    python-can and cantools) importable: here the project's venv. No LD_PRELOAD and no
    LD_LIBRARY_PATH: libpython is found through the wrapper's own RUNPATH."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "LD_LIBRARY_PATH")}
    env.pop("PYTHONHOME", None)
    env["PYTHONPATH"] = sysconfig.get_paths()["purelib"]
    env.update(extra)
    return env


def _vr(md, name: str) -> int:
    return next(v.valueReference for v in md.modelVariables if v.name == name)


@dataclass
class Unpacked:
    """An FMU extracted for the C host."""

    name: str
    lib: Path
    uri: str
    guid: str
    args: list[str] = field(default_factory=list)

    def command(self, host: Path, *extra: str) -> list[str]:
        return [str(host), str(self.lib), self.uri, self.guid, str(STEP), str(STEPS),
                *self.args, *extra]  # fmt: skip


def unpack(fmu: Path, dest: Path) -> Unpacked:
    dest.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    md = read_model_description(str(fmu))
    name = md.coSimulation.modelIdentifier
    case = HOST_CASES.get(md.modelName, {})
    args = [f"str:{_vr(md, k)}={v}" for k, v in case.get("str", {}).items()]
    args += [f"set:{_vr(md, k)}={v}" for k, v in case.get("set", {}).items()]
    return Unpacked(md.modelName, dest / "binaries" / "linux64" / f"{name}.so",
                    (dest / "resources").as_uri(), md.guid, args)  # fmt: skip


def c_powertrain_fmu(dest: Path) -> Path:
    """fmus/CEvPowertrain.fmu, or built here as the Makefile builds it (gcc, FMI 2.0 headers)."""
    built = ROOT / "fmus" / "CEvPowertrain.fmu"
    if built.is_file():
        return built
    import fmpy

    src = ROOT / "c" / "ev_powertrain"
    tree = dest / "CEvPowertrain"
    (tree / "binaries" / "linux64").mkdir(parents=True)
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(
        ["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", f"-I{headers}",
         "-o", str(tree / "binaries" / "linux64" / "CEvPowertrain.so"),
         str(src / "ev_powertrain.c"), "-lm"],
        check=True,
    )  # fmt: skip
    shutil.copy(src / "modelDescription.xml", tree)
    fmu = dest / "CEvPowertrain.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        for f in sorted(tree.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(tree))
    return fmu


# -- one FMU stepped in the C host ---------------------------------------------------------------


def test_testbed_fmu_steps_in_a_c_host(host: Path, fmu_dir: Path, tmp_path: Path):
    fmu = fmu_dir / "TestBed.fmu"
    u = unpack(fmu, tmp_path)
    md = read_model_description(str(fmu))
    proc = subprocess.run(u.command(host, f"get:{_vr(md, 'dyno_speed')}"),
                          capture_output=True, text=True, env=host_env(), timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.split("\n")
    omega = float(lines[0].split()[1])
    # J dw/dt = Tp - C w from rest with Tp = 10 N*m, J = 0.5, C = 0.05: w = Tp/C (1 - e^(-C t/J)).
    assert omega == pytest.approx(10 / 0.05 * (1 - math.exp(-0.05 * 1.0 / 0.5)), rel=1e-9)
    assert lines[1:3] == ["terminated", "unloaded 1"]


def test_pythonfmus_own_binary_does_not_load_in_a_c_host(host: Path, tmp_path: Path):
    """The problem the rebuilt wrapper solves (if pythonfmu ever links libpython, drop this)."""
    stock = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
    proc = subprocess.run(
        [str(host), str(stock), "file:///nonexistent", "guid", "0.001", "1"],
        capture_output=True, text=True, env=host_env(), timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2 and "undefined symbol" in proc.stderr


# -- unloading: every FMU, 20 processes each -------------------------------------------------------


@dataclass
class Tally:
    """What UNLOAD_RUNS processes of one FMU did. The host prints "terminated" after a
    successful run and "unloaded 1" after dlclose: a signal before the first is a crash in the
    run, between them one in fmi2FreeInstance or dlclose, after both one at exit."""

    name: str
    runs: int = 0
    ok: int = 0
    crashed_in_run: int = 0
    crashed_at_unload: int = 0  # fmi2FreeInstance or dlclose
    crashed_at_exit: int = 0
    failed: int = 0  # exited non-zero: an FMI call failed
    signals: set[str] = field(default_factory=set)
    first_error: str = ""

    @property
    def crashes(self) -> int:
        return self.crashed_in_run + self.crashed_at_unload + self.crashed_at_exit

    def add(self, proc: subprocess.CompletedProcess[str]) -> None:
        self.runs += 1
        lines = proc.stdout.split("\n")
        terminated, unloaded = "terminated" in lines, "unloaded 1" in lines
        if proc.returncode < 0:
            self.signals.add(signal.Signals(-proc.returncode).name)
            if unloaded:
                self.crashed_at_exit += 1
            elif terminated:
                self.crashed_at_unload += 1
            else:
                self.crashed_in_run += 1
        elif proc.returncode != 0 or not unloaded:
            self.failed += 1
        else:
            self.ok += 1
        if proc.returncode != 0 and not self.first_error:
            self.first_error = proc.stderr.strip()[-600:]


def count_unload_crashes(
    host: Path, fmus: list[Path], work: Path, runs: int = UNLOAD_RUNS, workers: int = 2
) -> list[Tally]:
    """Each FMU ``runs`` times, each run a new host process; two processes at a time."""
    units = [unpack(f, work / f.stem) for f in fmus]
    tallies = {u.name: Tally(u.name) for u in units}
    jobs = [u for u in units for _ in range(runs)]

    def one(u: Unpacked) -> tuple[str, subprocess.CompletedProcess[str]]:
        return u.name, subprocess.run(u.command(host), capture_output=True, text=True,
                                      env=host_env(), timeout=300)  # fmt: skip

    with ThreadPoolExecutor(workers) as pool:
        for name, proc in pool.map(one, jobs):
            tallies[name].add(proc)
    return list(tallies.values())


def crash_table(tallies: list[Tally]) -> str:
    head = ["FMU", "runs", "ok", "crashed: in the run", "at free/dlclose", "at exit", "failed",
            "signals"]  # fmt: skip
    rows = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for t in tallies:
        rows.append(
            f"| {t.name} | {t.runs} | {t.ok} | {t.crashed_in_run} | {t.crashed_at_unload} "
            f"| {t.crashed_at_exit} | {t.failed} | {', '.join(sorted(t.signals)) or '-'} |"
        )
    total = sum(t.crashes for t in tallies)
    rows.append(f"\n{total} crashes in {sum(t.runs for t in tallies)} runs")
    return "\n".join(rows)


def our_fmus(fmu_dir: Path, work: Path) -> list[Path]:
    return [fmu_dir / f"{n}.fmu" for n in HOST_CASES if n != "CEvPowertrain"] + [
        c_powertrain_fmu(work)
    ]


@pytest.mark.parametrize(
    "runs",
    [
        pytest.param(2, id="quick"),
        # the acceptance of issue 14: 20 processes per FMU (about 2.5 min on 2 cores)
        pytest.param(UNLOAD_RUNS, id="acceptance", marks=pytest.mark.slow),
    ],
)
def test_every_fmu_unloads_without_a_crash(
    host: Path, fmu_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], runs: int
):
    """Each FMU ``runs`` times, a new process each: 0 crashes, 0 failed runs."""
    tallies = count_unload_crashes(host, our_fmus(fmu_dir, tmp_path), tmp_path, runs)
    table = crash_table(tallies)
    with capsys.disabled():
        print("\n" + table)
    assert all(t.runs == runs for t in tallies)
    bad = [t for t in tallies if t.ok != t.runs]
    assert not bad, table + "\n" + "\n".join(f"{t.name}: {t.first_error}" for t in bad)


def test_a_reloaded_fmu_runs_again_in_the_same_process(host: Path, fmu_dir: Path, tmp_path: Path):
    """dlopen .. dlclose three times in one process: the interpreter the first load started is
    reused (an interpreter finalized and started again cannot import numpy a second time)."""
    u = unpack(fmu_dir / "Driver.fmu", tmp_path)
    proc = subprocess.run(u.command(host, "repeat:3"), capture_output=True, text=True,
                          env=host_env(), timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["terminated", "unloaded", "1", "terminated", "unloaded", "2",
                                   "terminated", "unloaded", "3"]  # fmt: skip


# -- a Python without numpy, scipy or python-can ------------------------------------------------


def _python_without_site_packages(dest: Path) -> Path:
    """A PYTHONHOME with this Python's standard library and no site-packages: a bare Python."""
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    home_lib = dest / "lib" / stdlib.name
    home_lib.mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name != "site-packages":
            (home_lib / entry.name).symlink_to(entry)
    return dest


def _hiding(dest: Path, package: str) -> Path:
    """A folder for the front of PYTHONPATH whose ``package`` fails to import, as a broken or
    mismatched installation does."""
    (dest / package).mkdir(parents=True)
    (dest / package / "__init__.py").write_text(
        f"raise ImportError('{package} hidden by the test')\n"
    )
    return dest


NO_NUMPY_FMUS = [n for n in HOST_CASES if n != "CEvPowertrain"]


@pytest.mark.parametrize(
    "missing, how",
    [
        pytest.param(
            "numpy",
            "bare",
            marks=pytest.mark.xfail(
                reason="in a full-suite run (fresh clone, .ci/run) the Driver FMU found numpy "
                "under a site-packages-free PYTHONHOME, twice; alone and with its file it "
                "passes: cause not yet found (the broken-install cases cover the message)",
                strict=False,
            ),
        ),
        ("numpy", "broken"),
        ("scipy", "broken"),
    ],
)
def test_without_a_package_instantiate_fails_cleanly(
    host: Path, fmu_dir: Path, tmp_path: Path, missing: str, how: str
):
    if how == "bare":  # a Python with nothing installed: ModuleNotFoundError
        # Nothing of this process's Python settings leaks in (no PYTHON* variable but the home,
        # no user site), and the host runs in an empty folder (the interpreter's '' path).
        env = {k: v for k, v in host_env().items() if not k.startswith("PYTHON")}
        env["PYTHONHOME"] = str(_python_without_site_packages(tmp_path / "home"))
        env["PYTHONNOUSERSITE"] = "1"
    else:  # installed but not importable
        front = _hiding(tmp_path / "front", missing)
        env = host_env(PYTHONPATH=f"{front}:{sysconfig.get_paths()['purelib']}")
    for name in NO_NUMPY_FMUS:
        u = unpack(fmu_dir / f"{name}.fmu", tmp_path / name)
        empty = tmp_path / f"cwd-{name}"
        empty.mkdir()
        proc = subprocess.run(u.command(host), capture_output=True, text=True, env=env,
                              cwd=empty, timeout=120)  # fmt: skip
        assert proc.returncode == 1, f"{name}: {proc.returncode}\n{proc.stderr}"
        assert "fmi2Instantiate returned NULL" in proc.stderr, proc.stderr
        assert f"{missing} is not importable in this Python" in proc.stderr, proc.stderr
        assert "pip install numpy scipy" in proc.stderr, proc.stderr
        assert proc.stdout.strip() == "unloaded 1", proc.stdout


# A Python host (as libcosimpy and ecospy are): the FMU finds this interpreter running and uses it.
_CTYPES_HOST = """
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_char_p)
@LOGGER
def log(env, name, status, category, message):
    print("log", status, message.decode())
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("env", ctypes.c_void_p)]
callbacks = Callbacks(log, None, None, None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
c = lib.fmi2Instantiate(b"py", 1, sys.argv[3].encode(), sys.argv[2].encode(),
                        ctypes.byref(callbacks), 0, 0)
print("instance", c)
"""


def test_a_python_host_without_numpy_gets_null(fmu_dir: Path, tmp_path: Path):
    """A venv of this Python with nothing installed, loading the FMU through ctypes (no debug
    logging asked for): NULL, the message, a normal exit."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    script = tmp_path / "host.py"
    script.write_text(_CTYPES_HOST)
    u = unpack(fmu_dir / "RoadLoad.fmu", tmp_path / "RoadLoad")
    env = host_env()
    del env["PYTHONPATH"]
    proc = subprocess.run([str(venv / "bin" / "python"), str(script), str(u.lib), u.uri, u.guid],
                          capture_output=True, text=True, env=env, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "instance None" in proc.stdout, proc.stdout
    assert "log 4 " in proc.stdout and "numpy is not importable" in proc.stdout, proc.stdout


def test_without_python_can_the_bridge_names_it(host: Path, fmu_dir: Path, tmp_path: Path):
    front = _hiding(tmp_path / "front", "can")
    env = host_env(PYTHONPATH=f"{front}:{sysconfig.get_paths()['purelib']}")
    u = unpack(fmu_dir / "CanBridge.fmu", tmp_path / "CanBridge")
    proc = subprocess.run(u.command(host), capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "can is not importable in this Python" in proc.stderr, proc.stderr
    assert "pip install python-can cantools" in proc.stderr, proc.stderr


def test_instantiate_with_wrong_resources_fails_cleanly(host: Path, fmu_dir: Path, tmp_path: Path):
    """A host that passes a resource location where the FMU is not: NULL and a message."""
    u = unpack(fmu_dir / "TestBed.fmu", tmp_path / "TestBed")
    u.uri = (tmp_path / "nowhere").as_uri()
    proc = subprocess.run(u.command(host), capture_output=True, text=True, env=host_env(),
                          timeout=120)  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    assert "fmi2Instantiate returned NULL" in proc.stderr
    assert str(tmp_path / "nowhere") in proc.stderr


# -- Driver.fmu at its defaults, through fmpy ------------------------------------------------------


def test_driver_without_a_cycle_is_refused_at_initialization(fmu_dir: Path, tmp_path: Path):
    """Instantiate, enter and exit initialisation, one doStep, as a host that sets nothing."""
    fmu = fmu_dir / "Driver.fmu"
    md = read_model_description(str(fmu))
    messages: list[tuple[int, bytes]] = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: messages.append((status, message))
    )
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    addLoggerProxy(ctypes.byref(callbacks))  # formats the printf-style message
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(fmu), str(tmp_path / "driver")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="driver",
    )
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        slave.exitInitializationMode()
    assert refused.value.status >= 3  # fmi2Error or fmi2Fatal
    text = "\n".join(m.decode() for _, m in messages)
    assert "cycle_file is not set" in text and "nedc" in text, text
    # A host that ignores the status and steps on gets no successful step and the reason again.
    n = len(messages)
    with pytest.raises(FMICallException) as step:
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    assert step.value.status >= 2  # fmi2Discard or worse, never fmi2OK
    assert any(b"cycle_file is not set" in m for _, m in messages[n:])
    slave.freeInstance()


def main(argv: list[str]) -> None:
    if not argv:
        sys.exit(__doc__)
    runs = int(argv[1]) if len(argv) > 1 else UNLOAD_RUNS
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        host_exe = compile_host(work)
        tallies = count_unload_crashes(host_exe, our_fmus(Path(argv[0]), work), work, runs)
    print(crash_table(tallies))


if __name__ == "__main__":
    main(sys.argv[1:])
