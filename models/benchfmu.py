"""What every test-bed FMU shares: pythonfmu plus units, ranges and a complete model structure.

pythonfmu 0.7.0 writes neither units nor ``ModelStructure/InitialUnknowns``; without the latter,
outputs (``initial="calculated"`` by default) make ``fmpy validate`` fail. This module adds both
when the model description is written, and registers one FMI parameter per field of a physics
parameter dataclass, so names, units and limits live only in ``benchphysics``.

The builder instantiates the class to write the model description: constructors only declare
variables. The physics objects are made at the first ``do_step``, when the step size is known
(``setup``); every later step goes straight to ``step``.

pythonfmu's own ``get_real``/``set_real`` look up and type-check every variable on every call. A
master asks for the same value references every step, so the checked attribute names are cached
per call signature and the values move with one ``attrgetter`` call or one ``__dict__`` update.
"""

from __future__ import annotations

import functools
import importlib
import math
import sys
import traceback
from collections.abc import Callable
from operator import attrgetter
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

__all__ = ["BenchSlave", "require"]


def require(modules: tuple[str, ...], pip: str) -> None:
    """Import ``modules``, which the FMU does not bundle but takes from the host's Python.

    The first that fails raises ImportError naming it, this Python and ``pip install PIP``:
    pythonfmu then fails fmi2Instantiate with that message (docs/native-hosts.md). A model
    script calls it before it imports what needs them.
    """
    for name in modules:
        try:
            importlib.import_module(name)
        except Exception as e:  # ImportError, or whatever a broken installation raises
            where = f"Python {sys.version.split()[0]}, prefix {sys.prefix}"
            text = (
                f"{name} is not importable in this Python ({where}; {type(e).__name__}: {e}): "
                f"pip install {pip} (into that Python, or a folder on PYTHONPATH)"
            )
            raise ImportError(text.replace("%", "%%")) from None  # the host formats printf-style


# the physics needs numpy and scipy: checked here, before anything imports them
require(("numpy", "scipy", "scipy.signal"), pip="numpy scipy")

from benchphysics.params import param_info  # noqa: E402  (after the check)

_TYPE_ATTRS = ("unit", "min", "max")
# The units our FMUs declare, defined as FMI defines units (SI base-unit exponents, factor,
# offset) in their <UnitDefinitions>, so that a master converts between them and another FMU's
# units of the same dimension (rpm and rad/s, kN.m and N.m). A unit not listed here is declared
# without a <BaseUnit> (it has a name, and converts to nothing but itself).
_TORQUE = {"kg": 1, "m": 2, "s": -2}
_BASE_UNITS: dict[str, dict[str, float]] = {
    "1": {},
    "%": {"factor": 0.01},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "Hz": {"s": -1},
    "s": {"s": 1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "km/h": {"m": 1, "s": -1, "factor": 1 / 3.6},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s2/m2": {"kg": 1, "m": -1},
    "N.m": _TORQUE,
    "kN.m": {**_TORQUE, "factor": 1000.0},
    "J": _TORQUE,
    "W": {"kg": 1, "m": 2, "s": -3},
    "N.m/s": {"kg": 1, "m": 2, "s": -3},
    "N.m/rad": {**_TORQUE, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "r/min": {"rad": 1, "s": -1, "factor": math.pi / 30},
    "rpm": {"rad": 1, "s": -1, "factor": math.pi / 30},
}
# The calls whose exceptions reach the host with their traceback (pythonfmu itself reports only
# the exception's repr, as fmi2Fatal).
_REPORTED_CALLS = (
    "setup_experiment",
    "enter_initialization_mode",
    "exit_initialization_mode",
    "do_step",
    "step",
    "terminate",
)
_STEP_CALLS = ("do_step", "step")  # an exception here refuses the step instead


class ModelTraceback(Exception):
    """A model's exception, its message the whole traceback (decoded by the orchestrator)."""


def _reports_traceback(method: Callable[..., Any]) -> Callable[..., Any]:
    """An exception in ``do_step`` is logged (fmi2Error) and the step refused (fmi2Discard); in
    the other calls it is re-raised with the traceback as its message (fmi2Fatal).

    Why not let do_step raise: pythonfmu 0.7.0's handling of a Python exception releases the
    instance's Python objects and forwards log messages with the error still set; a process
    that goes on afterwards can crash in a later garbage collection. Returning False takes the
    normal path, and the instance stays usable for fmi2Terminate and fmi2FreeInstance.
    """

    @functools.wraps(method)
    def call(self: Fmi2Slave, *args: Any) -> Any:
        try:
            return method(self, *args)
        except Exception as e:
            tb = traceback.format_exception(type(e), e, e.__traceback__.tb_next)  # not this frame
            text = "".join(tb).rstrip().replace("%", "%%")  # the host formats it printf-style
            if method.__name__ not in _STEP_CALLS:
                raise ModelTraceback(text) from None
            self.log(text, Fmi2Status.error)
            return False

    return call


def _attr(value: float) -> str:
    """An exponent as an integer, a factor as the double's shortest repr."""
    return str(value) if isinstance(value, int) else repr(float(value))


def _with_type_attrs(var: Any, **attrs: Any) -> Any:
    """Attach unit/min/max to a pythonfmu variable; written by ``BenchSlave.to_xml``."""
    var.type_attrs = {k: v for k, v in attrs.items() if v is not None}
    return var


class BenchSlave(Fmi2Slave):
    """Base of the test-bed FMUs: declare variables by unit, build physics at the first step."""

    author = "software test bed"
    license = "MIT"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in _REPORTED_CALLS:
            if name in cls.__dict__:
                setattr(cls, name, _reports_traceback(cls.__dict__[name]))

    # -- declaring variables -------------------------------------------------------------
    def parameters_from(self, cls: type, prefix: str = "") -> None:
        """One FMI parameter per field of the physics dataclass ``cls``, at its default.

        ``prefix`` tells apart two machines of the same kind in one FMU (``motor_torque_max``).
        Text fields (tables) become String parameters.
        """
        for info in param_info(cls):
            name = prefix + info.name
            setattr(self, name, info.default)
            if isinstance(info.default, str):
                self.string_parameter(name, f"{info.description} [{info.unit}]", info.default)
                continue
            if isinstance(info.default, bool):
                var = Boolean(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=info.description,
                )
            else:
                var = _with_type_attrs(
                    Real(
                        name,
                        causality=Fmi2Causality.parameter,
                        variability=Fmi2Variability.fixed,
                        description=info.description,
                    ),
                    unit=info.unit,
                    min=info.lo,
                    max=info.hi,
                )
            self.register_variable(var)

    def make_params(self, cls: type, prefix: str = "") -> Any:
        """The physics dataclass filled with the values the master set."""
        return cls(**{info.name: getattr(self, prefix + info.name) for info in param_info(cls)})

    def real_input(self, name: str, unit: str | None, description: str, start: float = 0.0) -> None:
        setattr(self, name, start)
        self.register_variable(
            _with_type_attrs(
                Real(name, causality=Fmi2Causality.input, description=description), unit=unit
            )
        )

    def real_output(self, name: str, unit: str | None, description: str) -> None:
        setattr(self, name, 0.0)
        self.register_variable(
            _with_type_attrs(
                Real(name, causality=Fmi2Causality.output, description=description), unit=unit
            )
        )

    def bool_input(self, name: str, description: str) -> None:
        setattr(self, name, False)
        self.register_variable(
            Boolean(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.discrete,
                description=description,
            )
        )

    def int_input(self, name: str, description: str, start: int = 0) -> None:
        setattr(self, name, start)
        self.register_variable(
            Integer(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.discrete,
                description=description,
            )
        )

    def bool_output(self, name: str, description: str) -> None:
        setattr(self, name, False)
        self.register_variable(
            Boolean(
                name,
                causality=Fmi2Causality.output,
                variability=Fmi2Variability.discrete,
                description=description,
            )
        )

    def int_output(self, name: str, description: str) -> None:
        setattr(self, name, 0)
        self.register_variable(
            Integer(
                name,
                causality=Fmi2Causality.output,
                variability=Fmi2Variability.discrete,
                description=description,
            )
        )

    def string_parameter(self, name: str, description: str, start: str = "") -> None:
        setattr(self, name, start)
        self.register_variable(
            String(
                name,
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description=description,
            )
        )

    # -- stepping ------------------------------------------------------------------------
    def setup(self, step_size: float) -> None:
        """Build the physics for this fixed step (called once, at the first step)."""
        raise NotImplementedError

    def step(self, current_time: float, step_size: float) -> bool:
        raise NotImplementedError

    @_reports_traceback
    def do_step(self, current_time: float, step_size: float) -> bool:
        """First step only: check the step, build the physics, then route calls to ``step``.

        The models are fixed-step (``canHandleVariableCommunicationStepSize="false"``), so the
        first step size holds for the whole run. ``step`` is wrapped like ``do_step``
        (``__init_subclass__``), so an exception in any step is reported, not raised.
        """
        if not (step_size > 0.0 and math.isfinite(step_size)):
            raise ValueError(f"{self.instance_name}: step size must be > 0, got {step_size}")
        self.setup(step_size)
        self.do_step = self.step  # type: ignore[method-assign]
        return self.step(current_time, step_size)

    # -- fast value access (see module docstring) ------------------------------------------
    # One cache entry per accessor: the value references of the last call, and what to do with
    # them. A different list (another caller) rebuilds the entry after the usual type checks.
    _gr_key: list[int] | None = None
    _gb_key: list[int] | None = None
    _gi_key: list[int] | None = None
    _sr_key: list[int] | None = None
    _sb_key: list[int] | None = None
    _si_key: list[int] | None = None

    def _value_names(self, vrs: list[int], kind: type) -> list[str] | None:
        names = []
        for vr in vrs:
            var = self.vars[vr]
            if not isinstance(var, kind):
                raise TypeError(f"Variable with valueReference={vr} is not of type {kind.__name__}")
            if "." in var.name:
                return None  # nested variable: leave it to pythonfmu
            names.append(var.local_name)
        return names

    def _cache(self, acc: str, vrs: list[int], kind: type) -> bool:
        """Build the cache entry of accessor ``acc``; False where pythonfmu must handle it."""
        names = self._value_names(vrs, kind)
        if not names:
            return False
        setattr(self, f"_{acc}_key", list(vrs))
        if acc[0] == "g":
            if len(names) > 1:
                setattr(self, f"_{acc}", attrgetter(*names))  # returns a tuple
            else:
                one = attrgetter(names[0])
                setattr(self, f"_{acc}", lambda obj: (one(obj),))
        else:
            setattr(self, f"_{acc}", names)
        return True

    def get_real(self, vrs: list[int]) -> list[float]:
        if vrs == self._gr_key or self._cache("gr", vrs, Real):
            return list(self._gr(self))  # type: ignore[attr-defined]
        return super().get_real(vrs)  # type: ignore[no-any-return]

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        if vrs == self._gb_key or self._cache("gb", vrs, Boolean):
            return list(self._gb(self))  # type: ignore[attr-defined]
        return super().get_boolean(vrs)  # type: ignore[no-any-return]

    def get_integer(self, vrs: list[int]) -> list[int]:
        if vrs == self._gi_key or self._cache("gi", vrs, Integer):
            return list(self._gi(self))  # type: ignore[attr-defined]
        return super().get_integer(vrs)  # type: ignore[no-any-return]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs == self._sr_key or self._cache("sr", vrs, Real):
            self.__dict__.update(zip(self._sr, values))  # type: ignore[attr-defined]
        else:
            super().set_real(vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        if vrs == self._sb_key or self._cache("sb", vrs, Boolean):
            self.__dict__.update(zip(self._sb, values))  # type: ignore[attr-defined]
        else:
            super().set_boolean(vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        if vrs == self._si_key or self._cache("si", vrs, Integer):
            self.__dict__.update(zip(self._si, values))  # type: ignore[attr-defined]
        else:
            super().set_integer(vrs, values)

    # -- model description ----------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        root = super().to_xml(model_options or {})
        units = set()
        for var, elem in zip(self.vars.values(), root.find("ModelVariables")):
            attrs = getattr(var, "type_attrs", {})
            type_elem = elem[0]
            for key in _TYPE_ATTRS:
                if key in attrs:
                    value = attrs[key]
                    type_elem.set(key, value if isinstance(value, str) else repr(float(value)))
            if "unit" in attrs:
                units.add(attrs["unit"])
        if units:
            defs = Element("UnitDefinitions")
            for unit in sorted(units):
                elem = SubElement(defs, "Unit", name=unit)
                base = _BASE_UNITS.get(unit)
                if base is not None:
                    SubElement(elem, "BaseUnit", {k: _attr(v) for k, v in base.items()})
            root.insert(list(root).index(root.find("CoSimulation")) + 1, defs)
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None and structure.find("InitialUnknowns") is None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", index=unknown.get("index"))
        return root
