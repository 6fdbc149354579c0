"""Running a sweep's variants on a Dask distributed cluster (``pip install .[dask]``).

Workers need no shared file system and no copy of the project's FMUs: the FMU files (and a
cycle CSV, if the scenario names one) are scattered to every worker once, by content hash; each
task writes them into a per-worker cache, runs :func:`orchestrator.sweep.variants.run_variant` in a
temporary folder and sends that results folder back as a zip archive, which the client unpacks
into the sweep's folder. The workers do need this package (and fmpy) installed, in the same
version as the client: it is the code that runs the FMUs.

Workers report progress as Dask events (``log_event`` on the worker, ``get_events`` polled by
the client): a ``distributed.Queue`` fed by the workers hung the client here (distributed
2026.11).
"""

from __future__ import annotations

import hashlib
import io
import shutil
import tempfile
import time
import uuid
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from benchphysics.cycles import is_cycle_file
from orchestrator.errors import InputError
from orchestrator.scenario.model import Scenario
from orchestrator.sweep.variants import SweepProgress, VariantTask, collect, run_variant

__all__ = ["run_on_dask", "ship_files", "run_shipped"]

_CACHE = "dynobed-shipped"


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:32]


def ship_files(scenario: Scenario) -> tuple[dict[str, str], dict[str, bytes]]:
    """The files a scenario needs: ``{key: digest}`` (key: unit name or ``cycle``) and contents."""
    needed = {unit: scenario.fmu_path(unit) for unit in scenario.fmus}
    if scenario.cycle and is_cycle_file(scenario.cycle):
        needed["cycle"] = scenario.resolve(scenario.cycle)
    refs, blobs = {}, {}
    for key, path in needed.items():
        data = path.read_bytes()
        refs[key] = _digest(data)
        blobs[refs[key]] = data
    return refs, blobs


def _localise(scenario: Scenario, refs: dict[str, str], blobs: dict[str, bytes]) -> Scenario:
    """The scenario with its FMU and cycle paths pointing into this worker's file cache."""
    cache = Path(tempfile.gettempdir()) / _CACHE
    cache.mkdir(exist_ok=True)
    paths = {}
    for key, digest in refs.items():
        suffix = ".csv" if key == "cycle" else ".fmu"
        path = cache / f"{digest}{suffix}"
        if not path.exists():
            # Workers on one machine share the cache: each writes its own part file, and the
            # atomic rename makes whichever lands last the (identical) cached file.
            tmp = path.with_name(f"{path.name}.{uuid.uuid4().hex}.part")
            tmp.write_bytes(blobs[digest])
            tmp.replace(path)
        paths[key] = path
    fmus = {
        unit: spec.model_copy(update={"fmu": paths[unit]}) for unit, spec in scenario.fmus.items()
    }
    update: dict[str, Any] = {"fmus": fmus}
    if "cycle" in paths:
        update["cycle"] = str(paths["cycle"])
    return scenario.model_copy(update=update)


def run_shipped(
    task: VariantTask, refs: dict[str, str], blobs: dict[str, bytes], sink: Any
) -> tuple[dict[str, Any], bytes]:
    """On a worker: run the variant with shipped files; return its summary and zipped folder."""
    work = Path(tempfile.mkdtemp(prefix="dynobed-"))
    try:
        local = replace(task, scenario=_localise(task.scenario, refs, blobs), out=work / "out")
        summary = run_variant(local, sink)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(local.out.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(local.out))
        return summary, buf.getvalue()
    finally:
        shutil.rmtree(work, ignore_errors=True)


class EventSink:
    """Progress from a task on a Dask worker: one scheduler event per report."""

    def __init__(self, topic: str) -> None:
        self.topic = topic

    def put(self, item: Any) -> None:
        from distributed import get_worker

        get_worker().log_event(self.topic, list(item))


class _Unpacked:
    """A Dask future whose result is unpacked into the variant's folder on the client."""

    def __init__(self, future: Any, task: VariantTask) -> None:
        self.future = future
        self.task = task

    def result(self) -> dict[str, Any]:
        summary, archive = self.future.result()
        self.task.out.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(io.BytesIO(archive)) as z:
            z.extractall(self.task.out)
        # The scenario as the client sees it (the worker's copy names its own cache paths).
        scen = self.task.scenario.model_dump_json(indent=2)
        (self.task.out / "scenario.json").write_text(scen + "\n")
        return dict(summary)


def run_on_dask(
    tasks: list[VariantTask], scheduler: str, progress: SweepProgress
) -> dict[str, dict[str, Any]]:
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            "--scheduler needs Dask: pip install 'dynobed[dask]' (dask and distributed)"
        ) from None
    try:
        client = Client(scheduler, timeout="10s")
    except OSError as e:
        raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    results: dict[str, dict[str, Any]] = {}
    with client:
        refs: dict[str, dict[str, str]] = {}
        blobs: dict[str, bytes] = {}
        for t in tasks:
            refs[t.name], b = ship_files(t.scenario)
            blobs.update(b)
        shipped = client.scatter(blobs, broadcast=True)  # one future per file, on every worker
        sink = EventSink(f"dynobed-progress-{uuid.uuid4().hex}")
        seen = [0]

        def drain() -> list[Any]:
            events = client.get_events(sink.topic)
            new = [tuple(msg) for _stamp, msg in events[seen[0] :]]
            seen[0] = len(events)
            return new

        futures = {}
        for t in tasks:
            mine = {d: shipped[d] for d in refs[t.name].values()}
            fut = client.submit(run_shipped, t, refs[t.name], mine, sink, pure=False)
            futures[_Unpacked(fut, t)] = t

        def waiter(pending: Any, timeout: float) -> tuple[Any, Any]:
            # Polling: a timed-out distributed.wait() leaves later calls of this client hanging.
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and not any(w.future.done() for w in pending):
                time.sleep(0.05)
            done = {w for w in pending if w.future.done()}
            return done, set(pending) - done

        collect(futures, drain, progress, results, waiter)
    return results
