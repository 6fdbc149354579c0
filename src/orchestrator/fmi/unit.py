"""One FMU instance in the system: names resolved to value references once, raw FMI calls.

fmpy's ``FMU2Slave.getReal``/``setReal`` build ctypes arrays on every call; in a 1 kHz loop that
is most of the cost. A :class:`Unit` keeps preallocated numpy buffers and calls the FMU's own
``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` through function pointers whose arguments are
plain integers (addresses), which ctypes converts cheapest.
"""

from __future__ import annotations

import ast
import ctypes
import gc
import hashlib
import re
import shutil
import sys
import zipfile
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from ctypes import CFUNCTYPE, PYFUNCTYPE, c_char_p, c_double, c_int, c_size_t, c_void_p
from pathlib import Path
from typing import Any

from fmpy import extract, platform, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2Error,
    fmi2Fatal,
    fmi2Terminated,
    fmi2Warning,
)
from fmpy.model_description import ModelDescription, ModelVariable

from orchestrator.errors import InputError, RunFault

__all__ = [
    "Unit",
    "FmuLog",
    "load_description",
    "unit_of",
    "variables_of",
    "missing_binary",
    "bundled_modules",
    "host_module",
    "ModuleFiles",
    "status_name",
    "fatal_seen",
]

_ARRAY_CALL = PYFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_DO_STEP = PYFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
_LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
_BOOL_STATUS = PYFUNCTYPE(c_int, c_void_p, c_int, c_void_p)
_LOOP_CALLS = (
    "fmi2SetReal",
    "fmi2GetReal",
    "fmi2SetInteger",
    "fmi2GetInteger",
    "fmi2SetBoolean",
    "fmi2GetBoolean",
    "fmi2DoStep",
    "fmi2GetBooleanStatus",
)
# fmi2Status names by value (fmi2OK 0 ... fmi2Pending 5, as fmpy.fmi2 defines them)
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def load_description(path: Path) -> ModelDescription:
    try:
        return read_model_description(str(path), validate=False)
    except Exception as e:  # fmpy raises plain Exceptions for broken archives and XML
        raise InputError(f"{path}: not a readable FMU ({e})") from None


def missing_binary(path: Path, md: ModelDescription) -> str | None:
    """Why the FMU cannot be loaded on this platform, or None."""
    ident = md.coSimulation.modelIdentifier if md.coSimulation else "?"
    wanted = f"binaries/{platform}/{ident}{sharedLibraryExtension}"
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    if wanted in names:
        return None
    platforms = {n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") > 1}
    have = sorted(platforms)
    return f"FMU has no binary for this platform ({wanted}); it has: {', '.join(have) or 'none'}"


ModuleFiles = dict[str, str]  # path relative to the module root's parent -> sha256 of the file


def bundled_modules(path: Path) -> dict[str, ModuleFiles]:
    """The top-level Python modules and packages a pythonfmu FMU bundles in ``resources/``.

    pythonfmu puts ``resources/`` on the one interpreter's ``sys.path`` and imports the script
    named in ``slavemodule.txt``: a module name already imported (by another FMU or by this
    process) is not imported again, whatever the FMU bundles. Empty for other FMUs.
    """
    out: dict[str, ModuleFiles] = {}
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        if "resources/slavemodule.txt" not in names:
            return out
        for name in names:
            rel = name.removeprefix("resources/")
            if rel == name or not rel.endswith(".py") or "__pycache__" in rel:
                continue
            module = rel.split("/", 1)[0].removesuffix(".py")
            out.setdefault(module, {})[rel] = hashlib.sha256(z.read(name)).hexdigest()
    return out


# Modules this process imported out of an FMU (their files are gone once it is closed).
_FROM_FMUS: dict[str, tuple[Path, ModuleFiles]] = {}


def host_module(name: str) -> tuple[Path, ModuleFiles] | None:
    """Where this process imported module ``name`` from, and its files (None: not imported)."""
    if name in _FROM_FMUS:
        return _FROM_FMUS[name]
    mod = sys.modules.get(name)
    file = getattr(mod, "__file__", None)
    origin = Path(file) if file else None
    if origin is None or not origin.is_file():
        return None
    if origin.name == "__init__.py":
        root = origin.parent
        files = {
            str(p.relative_to(root.parent)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in root.rglob("*.py")
            if "__pycache__" not in p.parts
        }
        return root, files
    if origin.suffix != ".py":
        return None
    return origin, {origin.name: hashlib.sha256(origin.read_bytes()).hexdigest()}


def _note_imported(path: Path, unzipped: str) -> None:
    """Remember which modules the FMU at ``path`` brought into this process."""
    for name, files in bundled_modules(path).items():
        file = getattr(sys.modules.get(name), "__file__", None) or ""
        if name not in _FROM_FMUS and Path(file).is_relative_to(unzipped):
            _FROM_FMUS[name] = (path, files)


def variables_of(md: ModelDescription) -> dict[str, ModelVariable]:
    """An FMU's variables by name."""
    return {v.name: v for v in md.modelVariables}


def unit_of(var: ModelVariable) -> str | None:
    if var.unit:
        return var.unit
    declared = var.declaredType
    return getattr(declared, "unit", None) if declared is not None else None


class FmuLog:
    """Collects the FMUs' log messages (fmpy's logger proxy formats the varargs for us)."""

    def __init__(self, keep: int = 200) -> None:
        self.messages: dict[str, deque[str]] = {}
        self.errors: dict[str, int] = {}  # Error and Fatal messages per instance, ever
        self.error_count = 0  # all instances' Error and Fatal messages, ever
        self.last_error: dict[str, int] = {}  # per instance: error_count after its last one
        self._keep = keep
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _LOGGER(self._log)  # keep a reference: C holds only a pointer
        from fmpy.fmi2 import defaultCallbacks
        from fmpy.logging import addLoggerProxy

        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        name = (instance or b"?").decode("utf-8", "replace")
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        text = _readable((message or b"").decode("utf-8", "replace").rstrip())
        self.messages.setdefault(name, deque(maxlen=self._keep)).append(f"[{label}] {text}")
        if status >= fmi2Error:
            self.errors[name] = self.errors.get(name, 0) + 1
            self.error_count += 1
            self.last_error[name] = self.error_count

    def logged_error_since(self, instance: str, count: int) -> bool:
        """Did ``instance`` log an Error or Fatal message after ``error_count`` was ``count``?"""
        return self.last_error.get(instance, 0) > count

    def of(self, instance: str) -> list[str]:
        return list(self.messages.get(instance, ()))


# pythonfmu's report of an exception in a model: "Fatal py exception encountered: [doStep] ...",
# then the exception's repr (models/benchfmu.py puts the whole traceback into a ModelTraceback).
_PY_EXCEPTION = re.compile(r"Fatal py exception encountered: \[(\w+)\][^\n]*\n(\w+)\((.*)\)", re.S)


def _readable(text: str) -> str:
    """pythonfmu's exception reports with the exception's text decoded from its repr."""
    m = _PY_EXCEPTION.fullmatch(text)
    if not m:
        return text
    call, kind, args = m.groups()
    try:
        message = ast.literal_eval(args)
    except (ValueError, SyntaxError):
        return text
    if not isinstance(message, str):
        return text
    shown = message if kind == "ModelTraceback" else f"{kind}: {message}"
    return f"exception in the model ({call}):\n{shown}"


class Unit:
    """An instantiated FMU with the buffers the master steps it through."""

    def __init__(self, name: str, path: Path, description: ModelDescription) -> None:
        self.name = name
        self.path = path
        self.md = description
        self.variables = variables_of(description)
        self._unzip: str | None = None
        self.fmu: FMU2Slave | None = None
        self.component = 0
        self.do_step_fn: Any = None
        self.bool_status_fn: Any = None
        self.set_real_fn: Any = None
        self.get_real_fn: Any = None
        self.set_int_fn: Any = None
        self.get_int_fn: Any = None
        self.set_bool_fn: Any = None
        self.get_bool_fn: Any = None
        self.log: FmuLog | None = None
        self.failed = 0  # worst status a call returned (fmi2OK = 0 .. fmi2Fatal = 4)
        self._t0 = 0.0
        self._terminated = False

    @property
    def identifier(self) -> str:
        cs = self.md.coSimulation
        return cs.modelIdentifier if cs else "?"

    # -- life cycle ------------------------------------------------------------------------
    # Setup calls go through fmpy, which raises on a status above fmi2Warning; each failure
    # becomes a RunFault naming the unit and the call, with the FMU's log messages.
    def instantiate(self, log: FmuLog, start_time: float = 0.0) -> None:
        self.log = log
        self._t0 = start_time
        with self._setup("fmi2Instantiate"):
            self._unzip = extract(str(self.path))
            self.fmu = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=self._unzip,
                modelIdentifier=self.identifier,
                instanceName=self.name,
            )
            # loggingOn: pythonfmu forwards log messages (and exception texts) only when on.
            self.fmu.instantiate(callbacks=log.callbacks, loggingOn=True)
        _note_imported(self.path, self._unzip)
        self.component = ctypes.cast(self.fmu.component, c_void_p).value or 0
        addr = {name: self._address_of(name) for name in _LOOP_CALLS}
        self.set_real_fn = _ARRAY_CALL(addr["fmi2SetReal"])
        self.get_real_fn = _ARRAY_CALL(addr["fmi2GetReal"])
        self.set_int_fn = _ARRAY_CALL(addr["fmi2SetInteger"])
        self.get_int_fn = _ARRAY_CALL(addr["fmi2GetInteger"])
        self.set_bool_fn = _ARRAY_CALL(addr["fmi2SetBoolean"])
        self.get_bool_fn = _ARRAY_CALL(addr["fmi2GetBoolean"])
        self.do_step_fn = _DO_STEP(addr["fmi2DoStep"])
        if addr.get("fmi2GetBooleanStatus"):
            self.bool_status_fn = _BOOL_STATUS(addr["fmi2GetBooleanStatus"])

    def _address_of(self, name: str) -> int:
        """The FMU's own C function ``name`` from its library (fmpy's ``dll``; 0 if absent),
        called without fmpy's Python wrapper: the loop passes plain addresses."""
        assert self.fmu is not None
        try:
            return ctypes.cast(getattr(self.fmu.dll, name), c_void_p).value or 0
        except AttributeError:
            return 0

    def wants_to_terminate(self) -> bool:
        """After a doStep returned fmi2Discard: did the FMU ask to end the simulation?"""
        if self.bool_status_fn is None:
            return False
        flag = ctypes.c_int(0)
        status = self.bool_status_fn(self.component, fmi2Terminated, ctypes.addressof(flag))
        return status <= fmi2Warning and flag.value != 0

    def set_values(self, values: dict[str, Any]) -> None:
        """Set parameters or start values by name (setup only; not for the loop)."""
        assert self.fmu is not None
        for name, value in values.items():
            var = self.variables[name]
            vr = [var.valueReference]
            with self._setup(f"fmi2Set{'Integer' if var.type == 'Enumeration' else var.type}"):
                if var.type == "Real":
                    self.fmu.setReal(vr, [float(value)])
                elif var.type in ("Integer", "Enumeration"):
                    self.fmu.setInteger(vr, [int(value)])
                elif var.type == "Boolean":
                    self.fmu.setBoolean(vr, [bool(value)])
                elif var.type == "String":
                    self.fmu.setString(vr, [str(value)])

    def initialize(
        self, start_time: float, stop_time: float, inputs: dict[str, Any] | None = None
    ) -> None:
        """``inputs`` (the table inputs' first values) are set in initialization mode, where
        fmpy's simulate_fmu sets its input signals."""
        assert self.fmu is not None
        with self._setup("fmi2SetupExperiment"):
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        with self._setup("fmi2EnterInitializationMode"):
            self.fmu.enterInitializationMode()
        if inputs:
            self.set_values(inputs)
        with self._setup("fmi2ExitInitializationMode"):
            self.fmu.exitInitializationMode()

    @contextmanager
    def _setup(self, call: str) -> Iterator[None]:
        try:
            yield
        except FMICallException as e:
            self.note_failure(e.status)
            raise RunFault(
                self.name, e.function, self._t0, status_name(e.status), self._log(), e.status
            ) from e
        except Exception as e:  # fmpy raises plain Exceptions: library not loaded, no instance
            self.note_failure(fmi2Fatal)
            raise RunFault(self.name, call, self._t0, str(e), self._log(), fmi2Fatal) from e

    def note_failure(self, status: int) -> None:
        """Remember the worst status, which decides what close() may still call.

        After fmi2Fatal nothing in the process is to be trusted: pythonfmu 0.7.0's handling of a
        Python exception leaves released objects behind, which a garbage collection then trips
        over. Automatic collection is switched off for the rest of the process, and the command
        line leaves without the interpreter's clean-up (cli.main).
        """
        self.failed = max(self.failed, status)
        if status >= fmi2Fatal:
            global _fatal_seen
            _fatal_seen = True
            gc.disable()

    def _log(self) -> list[str]:
        return self.log.of(self.name) if self.log is not None else []

    def terminate(self, time: float) -> RunFault | None:
        """fmi2Terminate at the end of a run; a failure is a fault of the run."""
        if self.fmu is None or self.failed:
            return None
        try:
            self.fmu.terminate()
        except FMICallException as e:
            self.note_failure(e.status)
            return RunFault(self.name, e.function, time, status_name(e.status), self._log())
        self._terminated = True
        return None

    def close(self) -> None:
        """Leave the instance in a safe state and free it; never raises (it runs after faults).

        FMI 2.0 allows nothing after fmi2Fatal, only fmi2FreeInstance after fmi2Error, and
        fmi2Terminate before fmi2FreeInstance otherwise.
        """
        if self.fmu is not None and self.failed < fmi2Fatal:
            calls = [] if self.failed >= fmi2Error or self._terminated else [self.fmu.terminate]
            for call in calls + [self.fmu.freeInstance]:
                try:
                    call()
                except Exception:
                    pass
        self.fmu = None
        if self._unzip:
            shutil.rmtree(self._unzip, ignore_errors=True)
            self._unzip = None


_fatal_seen = False


def fatal_seen() -> bool:
    """Whether an FMU of this process returned fmi2Fatal (see :meth:`Unit.note_failure`)."""
    return _fatal_seen


def status_name(status: int) -> str:
    return f"fmi2{STATUS[status]}" if 0 <= status < len(STATUS) else f"status {status}"
