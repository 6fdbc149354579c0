"""Unit conversion and linear transformations of Real values, planned once before a run.

FMI (2.0 and 3.0 alike) defines a unit by its exponents of the SI base units kg, m, s, A, K,
mol, cd and rad, a ``factor`` and an ``offset`` (``<UnitDefinitions><Unit name="rpm"><BaseUnit
rad="1" s="-1" factor="0.10471975511965977"/>``): a value ``v`` in the unit is ``factor * v +
offset`` in the base units. A value goes from unit A to unit B as

    v_B = (factor_A * v_A + offset_A - offset_B) / factor_B

which is one :class:`Linear` map ``v_B = f * v_A + o`` with ``f = factor_A / factor_B`` and
``o = (offset_A - offset_B) / factor_B``. Two units convert only if their exponents are equal (the
same dimension); a unit declared without a ``<BaseUnit>`` has no definition, and converts to
nothing but itself (same name). Everything a connection does to a value — the unit conversion,
a connection's own factor and offset, a contract port's conversion — composes into one
:class:`Linear`, computed here at planning and applied by the stepping kernel as
``f * v + o`` (docs/scenarios.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Linear", "UnitDef", "IDENTITY", "BASE_UNITS", "definitions_of", "unit_def", "convert"]

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class Linear:
    """``y = factor * x + offset``."""

    factor: float = 1.0
    offset: float = 0.0

    @property
    def is_identity(self) -> bool:
        return self.factor == 1.0 and self.offset == 0.0

    def __call__(self, x: float) -> float:
        return self.factor * x + self.offset

    def then(self, after: Linear) -> Linear:
        """This map followed by ``after``: ``after(self(x))`` as one map. An identity on either
        side leaves the other's factor and offset exactly as they are."""
        if self.is_identity:
            return after
        if after.is_identity:
            return self
        return Linear(after.factor * self.factor, after.factor * self.offset + after.offset)

    def inverse(self) -> Linear:
        """``x`` from ``y`` (exact for the identity; otherwise within rounding)."""
        if self.is_identity:
            return self
        return Linear(1.0 / self.factor, -self.offset / self.factor)


IDENTITY = Linear()


@dataclass(frozen=True)
class UnitDef:
    """One unit's definition: base-unit exponents (in the order of BASE_UNITS), factor, offset."""

    name: str
    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0

    @property
    def dimension(self) -> str:
        """The exponents as text, positive ones first: ``rad.s-1``, ``kg.m2.s-2``, ``1``."""
        pairs = list(zip(BASE_UNITS, self.exponents))
        ups = [f"{b}{'' if e == 1 else e}" for b, e in pairs if e > 0]
        return ".".join(ups + [f"{b}{e}" for b, e in pairs if e < 0]) or "1"


def unit_def(name: str, base: Mapping[str, Any] | Any) -> UnitDef:
    """A definition from a mapping (a contract's YAML) or an object with the attributes
    (fmpy's ``BaseUnit``)."""

    def get(key: str, default: float) -> Any:
        if isinstance(base, Mapping):
            return base.get(key, default)
        return getattr(base, key, default)

    exps = tuple(int(get(b, 0)) for b in BASE_UNITS)
    return UnitDef(name, exps, float(get("factor", 1.0)), float(get("offset", 0.0)))


def definitions_of(md: Any) -> dict[str, UnitDef]:
    """The units an FMU defines with a ``<BaseUnit>`` (FMI 2.0 and 3.0: fmpy reads both into
    ``unitDefinitions``); a unit listed without one is left out: it has no definition."""
    return {
        u.name: unit_def(u.name, u.baseUnit)
        for u in getattr(md, "unitDefinitions", None) or []
        if u.name and u.baseUnit is not None
    }


def convert(
    a: str | None, defs_a: Mapping[str, UnitDef], b: str | None, defs_b: Mapping[str, UnitDef]
) -> Linear | str:
    """The map from unit ``a`` (defined in ``defs_a``) to unit ``b`` (in ``defs_b``), or why
    there is none. No unit on either side, or the same name on both: no conversion (the
    identity), as before units were converted."""
    if not a or not b or a == b:
        return IDENTITY
    da, db = defs_a.get(a), defs_b.get(b)
    if da is None or db is None:
        return "no definition"
    if da.exponents != db.exponents:
        return f"different dimensions: {a} is {da.dimension}, {b} is {db.dimension}"
    if da.factor == db.factor and da.offset == db.offset:
        return IDENTITY
    return Linear(da.factor / db.factor, (da.offset - db.offset) / db.factor)
