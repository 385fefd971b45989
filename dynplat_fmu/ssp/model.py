"""The system description as plain data: what an SSD (plus its SSV parameter sets) says.

The writer turns a `System` into SSP 1.0 XML, the reader turns SSP 1.0 XML (ours or
anyone's) back into a `System`, and the master runs a `System`. Names are the SSP ones.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..fmi.ports import BOOLEAN, INTEGER, REAL, STRING  # noqa: F401  (the SSP types are FMI's)

# The exponents of an ssc:BaseUnit (and of FMI 2.0's BaseUnit), in this order.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# fmi2Integer is a C int (FMI 2.0 fmi2TypesPlatform.h) and ssv:Integer an xs:int: 32 bits. A
# wider value passed through ctypes would wrap (2**32 + 1 runs as 1).
INTEGER_RANGE = (-2 ** 31, 2 ** 31 - 1)


def integer(value) -> int:
    """`value` (an int, a whole float or the text of an integer) as an Integer's value;
    ValueError for a fraction, a non-number or a value outside INTEGER_RANGE, never rounded.

    Parameters
    ----------
    value : int, float or str
        The value.
    """
    if isinstance(value, bool):
        raise ValueError(f"{value!r} is a Boolean, not an integer")
    if isinstance(value, str):
        number = int(value.strip())
    elif isinstance(value, float):
        if not value.is_integer():
            raise ValueError(f"{value!r} is not a whole number")
        number = int(value)
    else:
        number = int(value)   # numpy's integers too; TypeError for other objects
    low, high = INTEGER_RANGE
    if not low <= number <= high:
        raise ValueError(f"{number} is outside the 32-bit Integer range {low} .. {high}")
    return number


@dataclass
class Parameter:
    """A parameter value bound to a component (SSV ssv:Parameter)."""
    name: str                       # the FMU variable name, e.g. "M_P"
    value: float | int | bool | str  # in `unit`
    type: str = REAL                # REAL, INTEGER, BOOLEAN or STRING
    unit: str | None = None         # an ssc:Unit name; None: the FMU variable's unit


@dataclass(frozen=True)
class Unit:
    """An ssc:Unit (or an FMI 2.0 Unit): a value v in this unit is factor v + offset in the SI
    base units raised to `exponents` (BASE_UNITS order)."""
    name: str                       # e.g. "mm"
    exponents: tuple[int, ...] = (0,) * len(BASE_UNITS)   # in BASE_UNITS order
    factor: float = 1.0             # of v, to the SI value
    offset: float = 0.0             # added after the factor, in the SI unit

    def dimension(self) -> str:
        """The exponents in words, e.g. 'kg m s-2' ('1' when dimensionless)."""
        return " ".join(b + (str(e) if e != 1 else "") for b, e in zip(BASE_UNITS, self.exponents) if e) or "1"


def conversion(source: Unit, target: Unit) -> tuple[float, float]:
    """(factor, offset) such that the value in `target` is factor * (value in `source`) + offset:
    exactly (1.0, 0.0) for equal definitions. ValueError when the dimensions differ.

    Parameters
    ----------
    source, target : Unit
        The units converted from and to.
    """
    if source.exponents != target.exponents:
        raise ValueError(f"{source.name!r} ({source.dimension()}) and {target.name!r} ({target.dimension()}) "
                         "are different quantities")
    return source.factor / target.factor, (source.offset - target.offset) / target.factor


@dataclass
class Connector:
    """A component connector (ssd:Connector)."""
    name: str                       # the FMU variable name
    kind: str                       # "input", "output" or "parameter"
    type: str = REAL                # REAL, INTEGER, BOOLEAN or STRING
    unit: str | None = None         # an ssc:Unit name; None: dimensionless or not given


@dataclass
class Component:
    """An FMU instance (ssd:Component). Its name is the instance name used in result columns."""
    name: str                       # the instance name
    source: str                     # path inside the archive, e.g. "resources/Platform.fmu"
    connectors: list[Connector] = field(default_factory=list)   # its ssd:Connectors
    parameters: list[Parameter] = field(default_factory=list)   # its SSV parameter set


@dataclass
class LinearTransformation:
    """ssc:LinearTransformation: end = factor * start + offset."""
    factor: float = 1.0             # end per start, in their units
    offset: float = 0.0             # in the end's unit


@dataclass
class Connection:
    """ssd:Connection from an output to an input, with an optional linear transformation.

    The master converts the start connector's unit to the end connector's and then applies
    the transformation; with suppress_unit_conversion it applies the transformation only.
    """
    start_element: str              # the component with the output
    start_connector: str            # that output
    end_element: str                # the component with the input
    end_connector: str              # that input
    transformation: LinearTransformation | None = None   # applied after the unit conversion
    suppress_unit_conversion: bool = False               # apply the transformation only


@dataclass
class Event:
    """A scenario event, set `variable` (Instance.variable) to `value` at `time` (s).

    SSP 1.0 has no events; they travel in a vendor annotation that only this product's
    master reads (other tools ignore it).
    """
    time: float                     # s
    variable: str                   # "Instance.variable"
    value: float | int | bool       # in the variable's unit


@dataclass
class System:
    """A whole co-simulation: components, connections, experiment and scenario events."""
    name: str                       # the ssd:System name
    description: str = ""           # what the system shows, in prose
    components: list[Component] = field(default_factory=list)     # the FMU instances
    connections: list[Connection] = field(default_factory=list)   # output -> input links
    start_time: float = 0.0         # s
    stop_time: float = 20.0         # s
    step_size: float = 1.0 / 1500.0  # s, the communication step
    events: list[Event] = field(default_factory=list)   # the scenario events

    def component(self, name: str) -> Component:
        """The component called `name`; KeyError if there is none.

        Parameters
        ----------
        name : str
            The component's name.
        """
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"no component {name!r} in system {self.name!r}")
