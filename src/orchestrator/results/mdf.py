"""ASAM MDF 4.10 results (``results.mf4``) through asammdf, streamed block by block.

Layout of the file:

* channel group ``recorded``: every recorded signal at ``record.interval``, each channel with the
  unit and description of its FMU variable (from the model description);
* channel group ``metrics`` (only when ``recorded`` is decimated): the signals the metrics compare,
  at every step, so that the file alone reproduces ``summary.json``'s metrics (they are evaluated
  at every step; a decimated trace would miss the peaks between its rows);
* the header comment: the scenario's description, and as common properties (one level of
  trees: ``run``, ``fmus``, ``parameters.UNIT``) the run settings and every parameter of every
  unit with the value it ran with; the resolved scenario is attached as ``scenario.json``.

The time channel holds ``t0 + n h`` computed from the master's integer step counter, so every
time stamp is the float64 the master used, never an accumulated sum.

Streaming: each block goes to asammdf at once (``MDF.extend`` writes the samples to its
temporary file, kept in the results folder, so memory stays flat). asammdf writes a readable MDF
only in ``save``, so the recorder also saves a checkpoint (``results.mf4``, written to a side file
and renamed, so it is always a complete file) every ``checkpoint_s`` of wall time, at most 5 % of
the time. After a SIGKILL, ``results.mf4`` is the last checkpoint, complete up to its last row;
asammdf's ``tmp*`` file in the folder is the raw data beyond it (not readable as MDF; delete it).
SIGINT and SIGTERM finish the file properly.
"""

from __future__ import annotations

import os
import time
import typing
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from asammdf import MDF, Signal

from orchestrator.cosim.master import every_kth_row

__all__ = ["MdfChannel", "MdfGroup", "MdfRecorder", "header_comment", "read_group", "read_header"]

# The final file uses MDF 4.1's transposed, deflated data blocks (asammdf's compression=2): for
# the NEDC 33 MB instead of 94 MB, for about 3 s at the end of the run. Checkpoints stay plain,
# which asammdf writes ten times faster.
FINAL_COMPRESSION: Literal[2] = 2

_DTYPES = {"Real": np.float64, "Integer": np.int32, "Enumeration": np.int32, "Boolean": np.uint8}


@dataclass(frozen=True)
class MdfChannel:
    name: str  # "unit.variable"
    column: int  # in the master's block
    unit: str
    comment: str  # the FMU variable's description
    fmi_type: str  # Real | Integer | Enumeration | Boolean


@dataclass(frozen=True)
class MdfGroup:
    name: str  # the channel group's acquisition name
    comment: str
    channels: Sequence[MdfChannel]
    interval_steps: int


def header_comment(description: str, properties: Mapping[str, Any]) -> str:
    """MDF4 ``HDcomment`` XML: ``TX`` text plus nested ``common_properties`` (ASAM schema)."""
    root = ET.Element("HDcomment")
    ET.SubElement(root, "TX").text = description

    def fill(node: ET.Element, values: Mapping[str, Any]) -> None:
        for key, value in values.items():
            if isinstance(value, Mapping):
                fill(ET.SubElement(node, "tree", name=str(key)), value)
            else:
                ET.SubElement(node, "e", name=str(key)).text = _text(value)

    fill(ET.SubElement(root, "common_properties"), properties)
    return ET.tostring(root, encoding="unicode")


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


class _Group:
    """One channel group: which block columns and rows it takes, and their MDF types."""

    def __init__(self, spec: MdfGroup) -> None:
        self.spec = spec
        self.cols = np.array([c.column for c in spec.channels], dtype=np.intp)
        self.dtypes = [_DTYPES[c.fmi_type] for c in spec.channels]
        self.k = spec.interval_steps

    def signals(self, t: np.ndarray, rows: np.ndarray) -> list[Signal]:
        return [
            Signal(
                rows[:, i].astype(dt),
                t,
                name=c.name,
                unit=c.unit,
                comment=c.comment,
            )
            for i, (c, dt) in enumerate(zip(self.spec.channels, self.dtypes))
        ]

    def take(self, first_step: int, times: np.ndarray, block: np.ndarray) -> tuple[Any, Any]:
        rows = every_kth_row(first_step, self.k)
        return times[rows], block[rows][:, self.cols]

    def columns(self, rows: np.ndarray) -> list[tuple[np.ndarray, None]]:
        return [(rows[:, i].astype(dt), None) for i, dt in enumerate(self.dtypes)]


class MdfRecorder:
    """``results.mf4`` with the CSV recorder's interface (``write_initial``, ``on_block``)."""

    def __init__(
        self,
        path: Path,
        groups: Sequence[MdfGroup],
        comment: str,
        attachments: Mapping[str, bytes],
        checkpoint_s: float = 10.0,
    ) -> None:
        self.path = path
        self._groups = [_Group(g) for g in groups]
        self._mdf: MDF | None = MDF(version="4.10", temporary_folder=str(path.parent))
        self._mdf.header.comment = comment
        for name, data in attachments.items():
            self._mdf.attach(data, file_name=name, mime="application/json", embedded=True)
        self._checkpoint_s = checkpoint_s
        self._next_save = time.monotonic() + checkpoint_s
        self.rows = 0  # rows of the first group

    def write_initial(self, t0: float, row: np.ndarray) -> None:
        assert self._mdf is not None
        t = np.array([t0])
        for g in self._groups:
            self._mdf.append(
                g.signals(t, row[g.cols][None, :]), acq_name=g.spec.name, comment=g.spec.comment
            )
        self.rows = 1

    def on_block(self, first_step: int, times: np.ndarray, block: np.ndarray) -> None:
        """``block[r]`` holds the values at the end of step ``first_step + r``."""
        assert self._mdf is not None
        for index, g in enumerate(self._groups):
            t, rows = g.take(first_step, times, block)
            if len(t):
                self._mdf.extend(index, [(t, None), *g.columns(rows)])
                if index == 0:
                    self.rows += len(t)
        if time.monotonic() >= self._next_save:
            self._save()

    def _save(self, compression: Literal[0, 2] = 0) -> None:
        """Write the whole file beside the final name and rename it over: never half a file."""
        assert self._mdf is not None
        start = time.monotonic()
        side = self.path.with_name(self.path.stem + ".saving.mf4")
        written = Path(self._mdf.save(side, overwrite=True, compression=compression))
        with open(written, "rb") as f:
            os.fsync(f.fileno())
        os.replace(written, self.path)
        spent = time.monotonic() - start
        self._next_save = time.monotonic() + max(self._checkpoint_s, 20.0 * spent)

    def close(self) -> None:
        if self._mdf is not None:
            try:
                self._save(compression=FINAL_COMPRESSION)
            finally:
                self._mdf.close()
                self._mdf = None


def read_group(path: Path, name: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str]]:
    """Times, samples and units of the channel group whose acquisition name is ``name``."""
    with MDF(str(path)) as mdf:
        for index, group in enumerate(mdf.groups):
            group = typing.cast(Any, group)  # asammdf types its groups as plain objects
            if group.channel_group.acq_name != name:
                continue
            samples: dict[str, np.ndarray] = {}
            units: dict[str, str] = {}
            times = np.empty(0)
            for ch in group.channels[1:]:  # channel 0 is the time master
                sig = mdf.get(ch.name, group=index)
                samples[ch.name] = sig.samples
                units[ch.name] = sig.unit
                times = sig.timestamps
            return times, samples, units
    raise KeyError(f"{path}: no channel group {name!r}")


def read_header(path: Path) -> tuple[str, dict[str, Any]]:
    """The header's description text and its common properties (nested dicts of strings)."""
    with MDF(str(path)) as mdf:
        root = ET.fromstring(mdf.header.comment)
    text = root.findtext("TX") or ""

    def parse(node: ET.Element) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for child in node:
            if child.tag == "e":
                out[child.attrib["name"]] = child.text or ""
            elif child.tag == "tree":
                out[child.attrib["name"]] = parse(child)
        return out

    props = root.find("common_properties")
    return text, parse(props) if props is not None else {}
