"""Build pythonfmu's FMI wrapper against this machine's libpython and put it into built FMUs.

pythonfmu 0.7.0 ships a prebuilt ``libpythonfmu-export.so`` that does not link libpython: it
works inside a Python process (which already holds the interpreter's symbols) but a C host fails
to load it with ``undefined symbol: _Py_NoneStruct``. This script

1. ``build``: fetches the pythonfmu 0.6.9 source distribution with pip (0.7.0's has no C++
   sources; the two wrappers differ only in how ``setup_experiment`` is called), checks its
   SHA-256, extracts ``pythonfmu-export/src``, makes two changes (0.7.0's ``setup_experiment``
   call; libpython made global before the wrapper starts an interpreter) and builds it with
   ``native/CMakeLists.txt`` against the libpython of the interpreter running this script (the
   project's venv), with that library's folder as RUNPATH;
2. ``relink FMU...``: replaces ``binaries/linux64/<modelIdentifier>.so`` in each FMU with it.

Usage: ``python native/pythonfmu_native.py build BUILD_DIR`` then
``python native/pythonfmu_native.py relink BUILD_DIR/libpythonfmu-export.so fmus/X.fmu``.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import tempfile
import zipfile
from pathlib import Path

SDIST = "pythonfmu-0.6.9.tar.gz"
SDIST_SHA256 = "13eab981d3c86704ab19b35ebcee9347b2dcc378bbe8d0b43c9ae1fe35bc9fa7"
HERE = Path(__file__).resolve().parent

# pythonfmu 0.7.0's Fmi2Slave.setup_experiment(start_time, stop_time, tolerance) takes the stop
# time and tolerance, None when undefined; the 0.6.9 wrapper passes the start time alone.
_OLD_CALL = """        py_safe_run([this, startTime](PyGILState_STATE gilState) {
            auto f = PyObject_CallMethod(pInstance_, "setup_experiment", "(d)", startTime);"""
_NEW_CALL = """        py_safe_run([this, startTime, stop, tolerance](PyGILState_STATE gilState) {
            PyObject* pyStop = stop ? PyFloat_FromDouble(*stop) : Py_NewRef(Py_None);
            PyObject* pyTol = tolerance ? PyFloat_FromDouble(*tolerance) : Py_NewRef(Py_None);
            auto f = PyObject_CallMethod(
                pInstance_, "setup_experiment", "(dOO)", startTime, pyStop, pyTol);
            Py_DECREF(pyStop);
            Py_DECREF(pyTol);"""

# A host that dlopens the FMU with RTLD_LOCAL (as C hosts and fmpy do) gets libpython in a local
# scope, where the extension modules Python imports later (math, numpy) cannot see its symbols.
# Before it starts an interpreter of its own, the wrapper re-opens libpython with RTLD_GLOBAL,
# and with RTLD_NODELETE: the interpreter lives in libpython until the process ends (below), so
# libpython must stay mapped whatever the host dlcloses.
_OLD_INIT = """                if (justInitialized) {
                    Py_Initialize();"""
_NEW_INIT = """                if (justInitialized) {
                    Dl_info info;
                    if (dladdr(reinterpret_cast<void*>(&Py_Initialize), &info) && info.dli_fname) {
                        dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL | RTLD_NODELETE);
                    }
                    Py_Initialize();"""

# Never finalize. pythonfmu's worker thread waits for the library's destructor (which runs at
# dlclose or, since glibc never unloads a library with STB_GNU_UNIQUE symbols as this one has, at
# exit) and then calls Py_Finalize: with numpy, scipy and their OpenBLAS threads loaded that
# crashed in 0-20 % of runs (SIGSEGV in Py_FinalizeEx's garbage collection), and an interpreter
# finalized and started again cannot import numpy again. The interpreter the wrapper started now
# lives until the process ends, its main thread state saved and the GIL released, as in a Python
# host; the worker thread ends right after Py_Initialize.
_OLD_FINALIZE = """                if (nullptr != mainPyThread) {
                    auto lock = std::unique_lock{ mutex_ };
                    conditionalVariable_.wait(lock, [&] { return destroyRequested_; });

                    PyEval_RestoreThread(mainPyThread);
                    Py_Finalize();
                }"""
_NEW_FINALIZE = """                (void)mainPyThread;  // dynobed: never Py_Finalize (native/pythonfmu_native.py)"""

# findClass: PyModule_GetDict returns a borrowed reference, which pythonfmu released once per
# instantiation (the module's dict, short by one reference per instance, was freed early when a
# finalizing interpreter tore the module down); and its compile-error branch finalized the
# interpreter and released a NULL pointer. Now that branch returns with the Python error set,
# which the caller reports.
_OLD_FIND_ERR = """        PyErr_Print(); // Handle compilation error
        Py_Finalize();
        Py_DECREF(pGlobals);
        Py_DECREF(pyModule);
        Py_DECREF(pLocals);
        Py_DECREF(pCode);
        file.close();
        return nullptr;"""
_NEW_FIND_ERR = """        Py_DECREF(pyModule);
        Py_DECREF(pLocals);
        return nullptr;"""
_OLD_FIND_END = """    Py_DECREF(pyModule);
    Py_DECREF(pGlobals);
    file.close();"""
_NEW_FIND_END = """    Py_DECREF(pyModule);
    file.close();"""

# findClass returns NULL without a Python error when resources/<module>.py is not where the host
# said (fmuResourceLocation); pythonfmu then called the NULL class: SIGSEGV in fmi2Instantiate.
_OLD_CTOR = """            pClass_ = findClass(resourceLocation(), moduleName);
            if (pClass_ == nullptr) {"""
_NEW_CTOR = """            pClass_ = findClass(resourceLocation(), moduleName);
            if (pClass_ == nullptr && !PyErr_Occurred()) {
                PyErr_Format(PyExc_FileNotFoundError,
                    "no slave module %s.py in the FMU's resources at %s (fmuResourceLocation)",
                    moduleName.c_str(), resourceLocation().c_str());
            }
            if (pClass_ == nullptr) {"""

# On a Python exception pythonfmu released the instance's Python objects but kept the pointers,
# and forwarded the queued log messages with the exception still set: the next call on the
# instance (a host that ignores fmi2Fatal and steps on) or fmi2FreeInstance used or released
# them again. Now the objects stay until fmi2FreeInstance, and the exception is fetched first.
_OLD_EXC = """        if (err != nullptr) {
            cleanPyObject();

            PyObject *pExcType, *pExcValue, *pExcTraceback;
            PyErr_Fetch(&pExcType, &pExcValue, &pExcTraceback);
"""
_NEW_EXC = """        if (err != nullptr) {
            PyObject *pExcType, *pExcValue, *pExcTraceback;
            PyErr_Fetch(&pExcType, &pExcValue, &pExcTraceback);
            clearLogBuffer();
"""

# The library's destructor function reset the static shared_ptr that holds the PyState; but at
# exit (and at dlclose) the C++ destructor of that very static has run before it (__cxa_finalize
# precedes .fini_array), so it released a freed control block: heap corruption, which glibc
# caught later (free(): corrupted unsorted chunks, SIGABRT) or the finalizing interpreter tripped
# over. The static's own destructor suffices: it joins the worker thread, finalizing nothing.
_OLD_UNLOAD = """__attribute__((destructor)) void onLibraryUnload()
{
    finalizePythonInterpreter();
}"""
_NEW_UNLOAD = """__attribute__((destructor)) void onLibraryUnload()
{
    // dynobed: pyState's own destructor has already run (native/pythonfmu_native.py)
}"""

# fmi2Instantiate's failure (e.g. numpy missing) is the only word a host gets about a NULL
# instance: it goes to the logger even when the host asked for no debug logging.
_OLD_INST = """    } catch (const std::exception& e) {
        logger->log(fmi2Fatal, e.what());
        return nullptr;"""
_NEW_INST = """    } catch (const std::exception& e) {
        logger->setDebugLogging(true);
        logger->log(fmi2Fatal, e.what());
        return nullptr;"""

_PATCHES = {
    "pythonfmu/PySlaveInstance.cpp": [
        (_OLD_CALL, _NEW_CALL),
        (_OLD_FIND_ERR, _NEW_FIND_ERR),
        (_OLD_FIND_END, _NEW_FIND_END),
        (_OLD_CTOR, _NEW_CTOR),
        (_OLD_EXC, _NEW_EXC),
        (_OLD_UNLOAD, _NEW_UNLOAD),
    ],
    "pythonfmu/PyState.hpp": [
        (_OLD_INIT, _NEW_INIT),
        (_OLD_FINALIZE, _NEW_FINALIZE),
        ("#include <Python.h>\n", "#include <Python.h>\n#include <dlfcn.h>\n"),
    ],
    "pythonfmu/fmi2.cpp": [(_OLD_INST, _NEW_INST)],
}


def _fetch(build: Path) -> Path:
    sdist = build / SDIST
    if not sdist.is_file():
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--no-binary",
             ":all:", "--dest", str(build), "pythonfmu==0.6.9"],
            check=True,
        )  # fmt: skip
    digest = hashlib.sha256(sdist.read_bytes()).hexdigest()
    if digest != SDIST_SHA256:
        sdist.unlink()
        sys.exit(f"{sdist}: SHA-256 {digest} is not the expected {SDIST_SHA256}; removed it")
    return sdist


def _extract(sdist: Path, build: Path) -> Path:
    src = build / "pythonfmu-export-src"
    if src.exists():
        shutil.rmtree(src)
    prefix = "pythonfmu-0.6.9/pythonfmu/pythonfmu-export/src/"
    with tarfile.open(sdist) as tar:
        for member in tar.getmembers():
            if member.isfile() and member.name.startswith(prefix):
                target = src / member.name[len(prefix) :]
                target.parent.mkdir(parents=True, exist_ok=True)
                fh = tar.extractfile(member)
                assert fh is not None
                target.write_bytes(fh.read())
    for name, changes in _PATCHES.items():
        path = src / name
        code = path.read_text()
        for old, new in changes:
            if code.count(old) != 1:
                sys.exit(f"{path}: the code to adapt was not found:\n{old}")
            code = code.replace(old, new)
        path.write_text(code)
    return src


def build(build_dir: Path) -> Path:
    build_dir.mkdir(parents=True, exist_ok=True)
    src = _extract(_fetch(build_dir), build_dir)
    cmake_dir = build_dir / "cmake"
    # a fresh configuration: a cache from another checkout (a copied build/) stops CMake
    shutil.rmtree(cmake_dir, ignore_errors=True)
    subprocess.run(
        ["cmake", "-S", str(HERE), "-B", str(cmake_dir), "-DCMAKE_BUILD_TYPE=Release",
         f"-DPYTHONFMU_EXPORT_SRC={src}", f"-DPython3_EXECUTABLE={sys.executable}",
         "-DPython3_FIND_VIRTUALENV=FIRST"],
        check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    subprocess.run(
        ["cmake", "--build", str(cmake_dir), "--parallel", "2"], check=True,
        stdout=subprocess.DEVNULL,
    )  # fmt: skip
    lib = build_dir / "libpythonfmu-export.so"
    shutil.copy2(cmake_dir / "libpythonfmu-export.so", lib)
    print(f"built {lib} against {sysconfig.get_config_var('LDLIBRARY')} "
          f"in {sysconfig.get_config_var('LIBDIR')}")  # fmt: skip
    return lib


def relink(lib: Path, fmu: Path) -> None:
    """Swap the FMU's Linux binary for ``lib``, rewriting the archive beside it and renaming."""
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        binaries = [n for n in names if n.startswith("binaries/linux64/") and n.endswith(".so")]
        if len(binaries) != 1:
            sys.exit(f"{fmu}: expected one binaries/linux64/*.so, found {binaries}")
        with tempfile.NamedTemporaryFile(dir=fmu.parent, suffix=".fmu", delete=False) as tmp:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
                for info in z.infolist():
                    data = lib.read_bytes() if info.filename == binaries[0] else z.read(info)
                    out.writestr(info, data)
    Path(tmp.name).replace(fmu)


def main(argv: list[str]) -> None:
    if len(argv) == 2 and argv[0] == "build":
        build(Path(argv[1]).resolve())
    elif len(argv) >= 3 and argv[0] == "relink":
        for fmu in argv[2:]:
            relink(Path(argv[1]), Path(fmu))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
