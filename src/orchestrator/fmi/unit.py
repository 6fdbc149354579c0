"""One FMU instance in the system: names resolved to value references once, raw FMI calls.

fmpy's ``FMU2Slave.getReal``/``setReal`` build ctypes arrays on every call; in a 1 kHz loop that
is most of the cost. A :class:`Unit` keeps preallocated numpy buffers and calls the FMU's own
``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` through function pointers whose arguments are
plain integers (addresses), which ctypes converts cheapest.

FMI 3.0 co-simulation FMUs are units too (docs/fmi3.md): fmpy's ``FMU3Slave`` for the setup
calls, and for the loop the FMU's ``fmi3SetFloat64``/``fmi3GetFloat64``, ``...Int32``,
``...Boolean`` and ``fmi3DoStep``, whose signatures differ from FMI 2's (a value count after the
values; doStep's four results). :func:`kind_of` maps both versions' types onto the loop's three
kinds (Real, Integer, Boolean); :func:`unsupported` says what of FMI 3 the orchestrator does not
do, for the scenario checks to refuse.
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
from ctypes import (
    CFUNCTYPE,
    PYFUNCTYPE,
    c_bool,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_void_p,
)
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, platform, platform_tuple, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2Error,
    fmi2Fatal,
    fmi2Terminated,
    fmi2Warning,
)
from fmpy.fmi3 import FMU3Slave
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
    "kind_of",
    "unsupported",
    "element_names",
    "FMI_VERSIONS",
]

_ARRAY_CALL = PYFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_DO_STEP = PYFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)
_LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
_BOOL_STATUS = PYFUNCTYPE(c_int, c_void_p, c_int, c_void_p)
# FMI 3.0: fmi3Get/SetX(instance, vr[], nvr, values[], nValues); fmi3DoStep(instance, t, h,
# noSetFMUStatePriorToCurrentPoint, &eventHandlingNeeded, &terminateSimulation, &earlyReturn,
# &lastSuccessfulTime).
_ARRAY_CALL3 = PYFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p, c_size_t)
_DO_STEP3 = PYFUNCTYPE(c_int, c_void_p, c_double, c_double, c_bool, c_void_p, c_void_p, c_void_p,
                       c_void_p)  # fmt: skip
# The loop's calls per FMI version: set Real, get Real, set Integer, get Integer, set Boolean,
# get Boolean, doStep (FMI 2 also fmi2GetBooleanStatus, for fmi2Terminated).
_LOOP_CALLS = {
    2: ("fmi2SetReal", "fmi2GetReal", "fmi2SetInteger", "fmi2GetInteger", "fmi2SetBoolean",
        "fmi2GetBoolean", "fmi2DoStep", "fmi2GetBooleanStatus"),
    3: ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3SetInt32", "fmi3GetInt32", "fmi3SetBoolean",
        "fmi3GetBoolean", "fmi3DoStep"),
}  # fmt: skip
# fmi2Status names by value (fmi2OK 0 ... fmi2Pending 5, as fmpy.fmi2 defines them); fmi3Status
# has the same numbers (fmi3OK 0 ... fmi3Fatal 4).
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
FMI_VERSIONS = ("2.0", "3.0")  # what the orchestrator runs

# The loop's kinds of the FMI types it steps: one float64 and one int32 buffer (Integer and
# Boolean). FMI 2 Enumerations are Integers; an FMI 3 Enumeration is an Int64, which the int32
# buffer cannot hold, so it is set at setup only (like the other FMI 3 types below).
_KINDS = {
    "2.0": {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
            "String": "String"},
    "3.0": {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"},
}  # fmt: skip
# FMI 3 types a scenario may set at setup (parameters, start values), but the loop does not step.
_SETUP_ONLY = ("Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64",
               "Enumeration")  # fmt: skip


def load_description(path: Path) -> ModelDescription:
    try:
        return read_model_description(str(path), validate=False)
    except Exception as e:  # fmpy raises plain Exceptions for broken archives and XML
        raise InputError(f"{path}: not a readable FMU ({e})") from None


def missing_binary(path: Path, md: ModelDescription) -> str | None:
    """Why the FMU cannot be loaded on this platform, or None."""
    ident = md.coSimulation.modelIdentifier if md.coSimulation else "?"
    folder = platform_tuple if md.fmiVersion == "3.0" else platform  # x86_64-linux, linux64
    wanted = f"binaries/{folder}/{ident}{sharedLibraryExtension}"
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
    """An FMU's variables by name; an FMI 3 array's elements, ``y[1]`` .. (see
    :func:`element_names`), name the array's variable too."""
    out = {v.name: v for v in md.modelVariables}
    for v in md.modelVariables:
        if v.shape:
            out.update((e, v) for e in element_names(v) if e not in out)
    return out


def element_names(var: ModelVariable) -> list[str]:
    """The names of a variable's values in the loop's buffers: its own name for a scalar, for an
    FMI 3 array one per element in FMI's (row-major) order, 1-based as in FMI's structured
    naming: ``y[1]``, ``y[2]``; ``A[1,1]``, ``A[1,2]``. The shape is fmpy's, from the
    dimensions' start values or the structural parameters' start values."""
    shape = tuple(var.shape or ())
    if not shape:
        return [var.name]
    return [f"{var.name}[{','.join(str(i + 1) for i in index)}]" for index in np.ndindex(*shape)]


def kind_of(var: ModelVariable) -> str:
    """The kind the loop and the checks compare, FMI 2 and 3 alike: ``Real`` (FMI 2 Real, FMI 3
    Float64), ``Integer`` (Integer, Enumeration, Int32), ``Boolean``, ``String``; any other FMI 3
    type by its own name (``Float32``, ``UInt64``, ``Binary``, ``Clock``...)."""
    t = str(var.type)
    return _KINDS["2.0"].get(t) or _KINDS["3.0"].get(t) or t


def unsupported(var: ModelVariable, version: str, use: str) -> str | None:
    """Why ``var`` (of an FMU of FMI ``version``) cannot be used as ``use`` says, or None.

    ``use``: ``"loop"`` (connected, recorded, a metric, a limit: a value of every step),
    ``"value"`` (a parameter or start value set at setup). What FMI 3 has and the orchestrator
    does not do (docs/fmi3.md): clocks, Binary values, structural parameters, arrays as inputs
    or as values set by the scenario, and in the loop every type but Float64, Int32 and Boolean
    (and String, refused in connections and left out of records as for FMI 2)."""
    if version != "3.0":
        return None
    t = str(var.type)
    if t == "Clock" or var.clocks:
        return "clocked (FMI 3 clocks need event mode, which the orchestrator does not use)"
    if var.causality == "structuralParameter":
        return "a structural parameter (the orchestrator does not use configuration mode)"
    if t == "Binary":
        return "a Binary variable (Binary values are not supported)"
    if var.shape and (use == "value" or var.causality == "input"):
        shape = "x".join(str(n) for n in var.shape)
        what = "set by a scenario" if use == "value" else "connected or recorded as inputs"
        return f"an array ({shape}): arrays are held at the FMU's start values, not {what}"
    if use == "loop" and t in _SETUP_ONLY:
        article = "an" if t.startswith(("Int", "Enum")) else "a"
        return (
            f"{article} {t} variable (the orchestrator steps FMI 3 Float64, Int32 and Boolean "
            "variables only; it sets the others at setup)"
        )
    return None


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

    def fmi3_logger(self, instance: str) -> Any:
        """The logMessage callback of FMI 3 instance ``instance`` (FMI 3 passes no instance name:
        each instance gets its own; fmpy wraps it and keeps the reference)."""
        name = instance.encode("utf-8")

        def log_message(env: Any, status: int, category: bytes, message: bytes) -> None:
            self._log(env, name, status, category, message)

        return log_message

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
    """An instantiated FMU with the buffers the master steps it through.

    ``fmi_major`` is 2 or 3. The loop's function pointers (``set_real_fn`` ... ``do_step_fn``)
    are the FMU's own functions of that version: FMI 3's take the value count after the values
    (``_ARRAY_CALL3``) and doStep returns its four results through pointers (``_DO_STEP3``);
    the steppers call each in its own form. For FMI 3 units the last doStep's
    eventHandlingNeeded, terminateSimulation and earlyReturn are in ``step_flags`` (one byte
    each, fmi3Boolean) and lastSuccessfulTime in ``last_successful_time``: written by the
    Python stepper's calls, preallocated so that the loop allocates nothing.
    """

    def __init__(self, name: str, path: Path, description: ModelDescription) -> None:
        self.name = name
        self.path = path
        self.md = description
        self.fmi_major = 3 if description.fmiVersion == "3.0" else 2
        self.variables = variables_of(description)
        self._unzip: str | None = None
        self.fmu: FMU2Slave | FMU3Slave | None = None
        self.component = 0
        self.do_step_fn: Any = None
        self.bool_status_fn: Any = None
        self.set_real_fn: Any = None
        self.get_real_fn: Any = None
        self.set_int_fn: Any = None
        self.get_int_fn: Any = None
        self.set_bool_fn: Any = None
        self.get_bool_fn: Any = None
        self.step_flags = np.zeros(3, dtype=np.bool_)  # FMI 3 doStep's results (see above)
        self.last_successful_time = np.zeros(1, dtype=np.float64)
        self.log: FmuLog | None = None
        self.failed = 0  # worst status a call returned (fmi2OK = 0 .. fmi2Fatal = 4)
        self._t0 = 0.0
        self._terminated = False

    @property
    def identifier(self) -> str:
        cs = self.md.coSimulation
        return cs.modelIdentifier if cs else "?"

    def call(self, name: str) -> str:
        """The FMI function ``name`` (``SetReal``, ``DoStep``...) of this unit's version, as the
        FMU exports it: fmi2SetReal, fmi3SetFloat64 ..."""
        if self.fmi_major == 3:
            name = name.replace("Real", "Float64").replace("Integer", "Int32")
        return f"fmi{self.fmi_major}{name}"

    # -- life cycle ------------------------------------------------------------------------
    # Setup calls go through fmpy, which raises on a status above fmi2Warning; each failure
    # becomes a RunFault naming the unit and the call, with the FMU's log messages.
    def instantiate(self, log: FmuLog, start_time: float = 0.0) -> None:
        self.log = log
        self._t0 = start_time
        with self._setup(self.call("Instantiate")):
            self._unzip = extract(str(self.path))
            kwargs = dict(
                guid=self.md.guid,
                unzipDirectory=self._unzip,
                modelIdentifier=self.identifier,
                instanceName=self.name,
            )
            if self.fmi_major == 3:
                fmu3 = FMU3Slave(**kwargs)
                self.fmu = fmu3
                # Co-simulation without event mode and without early return (docs/fmi3.md).
                fmu3.instantiate(
                    loggingOn=True,
                    eventModeUsed=False,
                    earlyReturnAllowed=False,
                    logMessage=log.fmi3_logger(self.name),
                )
            else:
                fmu2 = FMU2Slave(**kwargs)
                self.fmu = fmu2
                # loggingOn: pythonfmu forwards log messages (and exception texts) only when on.
                fmu2.instantiate(callbacks=log.callbacks, loggingOn=True)
        _note_imported(self.path, self._unzip)
        self.component = ctypes.cast(self.fmu.component, c_void_p).value or 0
        calls = _LOOP_CALLS[self.fmi_major]
        addr = [self._address_of(name) for name in calls]
        array_call = _ARRAY_CALL3 if self.fmi_major == 3 else _ARRAY_CALL
        (
            self.set_real_fn,
            self.get_real_fn,
            self.set_int_fn,
            self.get_int_fn,
            self.set_bool_fn,
            self.get_bool_fn,
        ) = (array_call(a) for a in addr[:6])
        self.do_step_fn = (_DO_STEP3 if self.fmi_major == 3 else _DO_STEP)(addr[6])
        if self.fmi_major == 2 and addr[7]:
            self.bool_status_fn = _BOOL_STATUS(addr[7])

    def _address_of(self, name: str) -> int:
        """The FMU's own C function ``name`` from its library (fmpy's ``dll``; 0 if absent),
        called without fmpy's Python wrapper: the loop passes plain addresses."""
        assert self.fmu is not None
        try:
            return ctypes.cast(getattr(self.fmu.dll, name), c_void_p).value or 0
        except AttributeError:
            return 0

    def wants_to_terminate(self) -> bool:
        """After a doStep returned fmi2Discard: did the FMU ask to end the simulation? (FMI 3:
        its last doStep's terminateSimulation, as the Python stepper's call left it.)"""
        if self.fmi_major == 3:
            return bool(self.step_flags[1])
        if self.bool_status_fn is None:
            return False
        flag = ctypes.c_int(0)
        status = self.bool_status_fn(self.component, fmi2Terminated, ctypes.addressof(flag))
        return status <= fmi2Warning and flag.value != 0

    def get_outputs(self, kind: int, vr: np.ndarray, n_values: int, out: np.ndarray) -> int:
        """One loop get outside the loop (the initial outputs): kind 0 Real, 1 Integer,
        2 Boolean, ``n_values`` values of the value references ``vr`` into ``out`` (float64 or
        int32); FMI 3 Booleans through a byte array. Returns the FMI status."""
        fn = (self.get_real_fn, self.get_int_fn, self.get_bool_fn)[kind]
        vr_addr = int(vr.ctypes.data)
        if self.fmi_major == 2:
            return int(fn(self.component, vr_addr, len(vr), int(out.ctypes.data)))
        target = np.zeros(n_values, dtype=np.bool_) if kind == 2 else out
        status = int(fn(self.component, vr_addr, len(vr), int(target.ctypes.data), n_values))
        if kind == 2:
            out[:] = target
        return status

    def set_values(self, values: dict[str, Any]) -> None:
        """Set parameters or start values by name (setup only; not for the loop)."""
        assert self.fmu is not None
        for name, value in values.items():
            var = self.variables[name]
            vr = [var.valueReference]
            if self.fmi_major == 3:
                self._set3(var.type, vr, value)
                continue
            with self._setup(f"fmi2Set{'Integer' if var.type == 'Enumeration' else var.type}"):
                if var.type == "Real":
                    self.fmu.setReal(vr, [float(value)])
                elif var.type in ("Integer", "Enumeration"):
                    self.fmu.setInteger(vr, [int(value)])
                elif var.type == "Boolean":
                    self.fmu.setBoolean(vr, [bool(value)])
                elif var.type == "String":
                    self.fmu.setString(vr, [str(value)])

    def _set3(self, fmi_type: str, vr: list[int], value: Any) -> None:
        """An FMI 3 scalar by its type's setter: Float32/64, [U]Int8..64, Enumeration (an Int64
        in FMI 3), Boolean, String (check.py refuses the rest)."""
        call = "Int64" if fmi_type == "Enumeration" else fmi_type
        setter = getattr(self.fmu, f"set{call}")
        if call.startswith("Float"):
            converted: Any = float(value)
        elif call == "Boolean":
            converted = bool(value)
        elif call == "String":
            converted = str(value)
        else:
            converted = int(value)
        with self._setup(f"fmi3Set{call}"):
            setter(vr, [converted])

    def initialize(
        self, start_time: float, stop_time: float, inputs: dict[str, Any] | None = None
    ) -> None:
        """``inputs`` (the table inputs' first values) are set in initialization mode, where
        fmpy's simulate_fmu sets its input signals."""
        assert self.fmu is not None
        if isinstance(self.fmu, FMU3Slave):
            # FMI 3 has no fmi3SetupExperiment: start and stop time come with the mode change.
            with self._setup("fmi3EnterInitializationMode"):
                self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
            if inputs:
                self.set_values(inputs)
            with self._setup("fmi3ExitInitializationMode"):
                self.fmu.exitInitializationMode()
            return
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
                self.name, e.function, self._t0, self.status_name(e.status), self._log(), e.status
            ) from e
        except Exception as e:  # fmpy raises plain Exceptions: library not loaded, no instance
            self.note_failure(fmi2Fatal)
            raise RunFault(self.name, call, self._t0, str(e), self._log(), fmi2Fatal) from e

    def status_name(self, status: int) -> str:
        return status_name(status, self.fmi_major)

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
        """fmi2Terminate (fmi3Terminate) at the end of a run; a failure is a fault of the run."""
        if self.fmu is None or self.failed:
            return None
        try:
            self.fmu.terminate()
        except FMICallException as e:
            self.note_failure(e.status)
            return RunFault(self.name, e.function, time, self.status_name(e.status), self._log())
        self._terminated = True
        return None

    def close(self) -> None:
        """Leave the instance in a safe state and free it; never raises (it runs after faults).

        FMI 2.0 allows nothing after fmi2Fatal, only fmi2FreeInstance after fmi2Error, and
        fmi2Terminate before fmi2FreeInstance otherwise; FMI 3.0 the same of its functions.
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


def status_name(status: int, fmi_major: int = 2) -> str:
    """``fmi2Error``, ``fmi3Discard``...: the status by its name in the unit's FMI version."""
    return f"fmi{fmi_major}{STATUS[status]}" if 0 <= status < len(STATUS) else f"status {status}"
