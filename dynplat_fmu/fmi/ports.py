"""Declarative FMU interface: one `Port` per FMI scalar variable.

A slave class lists its ports once; the same table drives pythonfmu's variable
registration at run time and the enriched modelDescription (units, descriptions, ranges,
dependencies) at build time, so the two cannot disagree.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from pythonfmu.enums import Fmi2Causality, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from ..core.declare import BOOLEAN, INTEGER, REAL, kind

STRING = "String"   # REAL, INTEGER and BOOLEAN are the kinds of core.declare's fields

# SI base-unit exponents (kg, m, s, A) of every unit the product uses; "1" is dimensionless.
UNITS = {
    "1": {}, "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1}, "Hz": {"s": -1}, "kg": {"kg": 1}, "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "A": {"A": 1}, "ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "V.s/rad": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1}, "N.m/A": {"kg": 1, "m": 2, "s": -2, "A": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "rad/m": {"rad": 1, "m": -1},
    "V/m": {"kg": 1, "m": 1, "s": -3, "A": -1}, "V.s/m": {"kg": 1, "m": 1, "s": -2, "A": -1},
    "V/rad": {"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1}, "1/s": {"s": -1}, "1/s2": {"s": -2},
    "m2": {"m": 2}, "rad2": {"rad": 2},
}


@dataclass(frozen=True)
class Port:
    """One FMI 2.0 scalar variable.

    Parameters
    ----------
    name : str
        The variable's name.
    causality : str
        "parameter", "input" or "output".
    description : str
        Its description.
    unit : str
        Its unit, a key of UNITS ("1" for a non-Real).
    start : float, int, bool, str or None
        Its start value (None for an output).
    type : str
        REAL, INTEGER, BOOLEAN or STRING.
    min, max : float or None
        Its declared range (None: unbounded).
    depends_on : tuple of str
        Inputs an output depends on at the same communication point (direct feedthrough),
        listed in ModelStructure/Outputs.
    initial_depends_on : tuple of str
        Inputs an output depends on at initialisation; parameters are added by the builder,
        since every output is computed from them.
    """

    name: str
    causality: str                  # "parameter", "input" or "output"
    description: str
    unit: str = "1"
    start: float | int | bool | str | None = None
    type: str = REAL
    min: float | None = None
    max: float | None = None
    depends_on: tuple[str, ...] = ()
    initial_depends_on: tuple[str, ...] = ()

    @property
    def variability(self) -> str:
        """FMI variability: "fixed" for a parameter, "continuous" for a Real, else "discrete"."""
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == REAL else "discrete"


def pythonfmu_variable(port: Port):
    """The pythonfmu variable a slave registers for `port` (Fmi2Slave.register_variable).

    pythonfmu wants accessors per variable; DynplatSlave overrides the bulk accessors instead,
    so these are never called.

    Parameters
    ----------
    port : Port
        The variable's declaration.
    """
    return _VARIABLE_CLASS[port.type](
        port.name, causality=getattr(Fmi2Causality, port.causality),
        variability=getattr(Fmi2Variability, port.variability), description=port.description,
        getter=_unused, setter=_unused)


_VARIABLE_CLASS = {REAL: Real, INTEGER: Integer, BOOLEAN: Boolean, STRING: String}


def _unused(*_):
    raise AssertionError("per-variable accessors are not used")


def parameter(name, start, unit, description, type=REAL, min=None, max=None) -> Port:
    """A parameter port (variability fixed).

    Parameters
    ----------
    name, description : str
        The variable's name and description.
    start : float, int, bool or str
        Its default.
    unit : str
        Its unit (a non-Real's is "1").
    type : str
        REAL, INTEGER, BOOLEAN or STRING.
    min, max : float or None
        Its range.
    """
    return Port(name, "parameter", description, unit if type == REAL else "1", start, type, min, max)


def parameters_of(declared, suffix: str = "") -> tuple[Port, ...]:
    """The parameter ports of a core dataclass whose fields are declared with core.declare's
    quantity (Real), integer (Integer) or flag (Boolean), in field order: default as start, and
    type, unit, description and min/max from the field's declaration.

    Parameters
    ----------
    declared : type
        The dataclass.
    suffix : str
        Appended to each field's name, e.g. "_hat".
    """
    return tuple(parameter(f"{f.name}{suffix}", f.default, f.metadata["unit"], f.metadata["description"],
                           type=kind(f), min=f.metadata["min"], max=f.metadata["max"]) for f in fields(declared))


def input_(name, unit, description, start=0.0, type=REAL, min=None, max=None) -> Port:
    """An input port.

    Parameters
    ----------
    name, description : str
        The variable's name and description.
    unit : str
        Its unit (a non-Real's is "1").
    start : float, int, bool or str
        Its start value.
    type : str
        REAL, INTEGER, BOOLEAN or STRING.
    min, max : float or None
        Its range.
    """
    return Port(name, "input", description, unit if type == REAL else "1", start, type, min, max)


def output(name, unit, description, type=REAL, depends_on=(), initial_depends_on=()) -> Port:
    """An output port.

    Parameters
    ----------
    name, description : str
        The variable's name and description.
    unit : str
        Its unit (a non-Real's is "1").
    type : str
        REAL, INTEGER, BOOLEAN or STRING.
    depends_on : tuple of str
        Inputs it depends on at the same communication point (direct feedthrough).
    initial_depends_on : tuple of str
        Inputs its initial value depends on.
    """
    return Port(name, "output", description, unit if type == REAL else "1", None, type,
                depends_on=tuple(depends_on), initial_depends_on=tuple(initial_depends_on))


# The base motion (ship deck at the base reference point) as it appears on several FMUs.
BASE_MOTION = (("y", "m", "base heave at the base reference point, up"),
               ("y_dot", "m/s", "base heave velocity"),
               ("y_ddot", "m/s2", "base heave acceleration"),
               ("phi", "rad", "base pitch, positive raises the actuator-2 end"),
               ("phi_dot", "rad/s", "base pitch rate"),
               ("phi_ddot", "rad/s2", "base pitch acceleration"))

