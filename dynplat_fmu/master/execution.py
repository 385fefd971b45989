"""The execution: FMU instances of a system, their initialisation and the time loop.

Borrowed from libcosim: an *execution* owns the instances and the clock, an *algorithm*
(algorithm.py) decides how one communication step is taken, *observers* (observers.py) see
every step, *manipulators* (manipulators.py) change variables at given times.

Signals flow through one flat list, `values`: every instance writes its connected and
recorded Real outputs into a contiguous slice of it after each doStep, and builds its
inputs from it (with the connection's unit conversion and linear transformation), as its
Wiring (wiring.py) says. The instances are fmu/instance.py's; the FMI calls of a step go
straight to the FMU's C functions with preallocated ctypes arrays (fmu/step_calls.py),
one path for every FMU.

Units (SSP 1.0): a parameter value is converted from its SSV unit to the FMU variable's unit,
and a connection from the start connector's unit to the end connector's before its linear
transformation (none with suppressUnitConversion). A unit must be defined in the SSP file
that uses it; a name without a definition is accepted only where it is the FMU variable's
own unit. A connection between different quantities (m to rad) is refused unless it has a
linear transformation, which is then the whole map (a gain, e.g. V per m), or suppresses
unit conversion; a connector whose unit is another quantity than its FMU variable's, and
names that cannot be compared, are refused.

An FMU is extracted once per process (by content) and its folder reused by later runs
(extraction.py); values and units are checked and converted by values.py.
"""
from __future__ import annotations

import ctypes
import operator
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import fmi2True

from ..fmu import host, unzip
from ..fmu import input_sampling as sampling
from ..fmu.instance import Instance, declared_unit
from ..fmu.step_calls import prebuilt_get
from ..ssp.model import REAL, STRING, System, Unit
from ..ssp.vocabulary import SspError
from .extraction import extracted, input_sampling
from .messages import Messages, SimulationError
from .values import UserInputError, checked_value, compose, convert, fmu_units
from .wiring import Wiring


class Execution:
    """Instantiates the components of a loaded system and advances them on t_k = t0 + k h.

    Parameters
    ----------
    loaded : reader.LoadedSystem
        The System and where its FMUs are.
    overrides : dict or None
        {"Instance.variable": value} applied after the SSV bindings.
    record : list of str or None
        "Instance.variable" names to record (None: every output).
    lowest_shown : int
        The lowest FMI status of the FMU messages printed (1: warnings, 0: all; errors are
        never printed: they are raised as SimulationError with the FMU's message).
    fmi_logging : bool
        Instantiate with loggingOn and every log category enabled.
    """

    def __init__(self, loaded, overrides: dict | None = None, record: list[str] | None = None, lowest_shown=1,
                 fmi_logging=False):
        self.system: System = loaded.system
        self.units = loaded.units
        self.messages = Messages(lowest_shown)
        self.fmi_logging = fmi_logging
        self.time = self.system.start_time
        self.step_index = 0
        self._c_time, self._c_step = ctypes.c_double(), ctypes.c_double()  # advance_all()'s t and h
        self.instances: dict[str, Instance] = {}
        self.wiring: dict[str, Wiring] = {}
        self._fmu_units: dict[str, dict] = {}   # instance -> its FMU's unit definitions (fmu_units)
        try:
            for component in self.system.components:
                self._load(component, loaded.fmu_path(component))
                self._check_connector_units(component)
            self._plan_signals(record)
            parameters = {f"{c.name}.{p.name}": self._parameter_value(c, p) for c in self.system.components
                          for p in c.parameters}
            # A file the SSP names is one of its own (never the user's files); the FMU gets its full
            # path, the result records the SSP's value. A file given in `overrides` is the user's.
            try:
                self.files = {name: str(loaded.resource(value, name))
                              for name, value in loaded.file_parameters().items() if name not in (overrides or {})}
            except SspError as e:
                raise UserInputError(str(e)) from None
            parameters.update(overrides or {})
            self.start_values = {name: self._check_value(name, value) for name, value in parameters.items()}
        except BaseException:
            self.close()
            raise

    # -- set-up ---------------------------------------------------------------------------
    def _load(self, component, path: Path):
        what = f"component {component.name}: {component.source}"   # as the SSD names it
        try:
            unzip.check_file(path, what)   # before fmpy reads its modelDescription.xml
            md = read_model_description(str(path))
            directory = extracted(path)
        except zipfile.BadZipFile:
            raise UserInputError(f"{what} is not an FMU (not a zip archive)") from None
        except unzip.UnzipError as e:
            raise UserInputError(str(e)) from None
        except OSError:
            raise  # a full disk: the caller's one line
        except Exception as e:  # noqa: BLE001 - fmpy's errors for a broken modelDescription
            raise UserInputError(f"{what} is not a valid FMU: {' '.join(str(e).split())}") from None
        if md.coSimulation is None:
            raise UserInputError(f"{what} is not a co-simulation FMU")
        end_sampled = input_sampling(path) == sampling.END
        try:
            inst = Instance(directory, md, component.name, end_sampled=end_sampled)
        except Exception as e:  # noqa: BLE001 - fmpy raises a bare Exception for a missing or bad library
            raise UserInputError(f"{what}: {' '.join(str(e).split())}") from None
        self.instances[component.name], self.wiring[component.name] = inst, Wiring(inst)
        self._fmu_units[component.name] = fmu_units(md)

    def _fmu_unit(self, inst: Instance, name: str):
        """The unit of inst's variable `name`: its Unit, its unit's name when the FMU does not
        define it, or None when it declares none."""
        declared = declared_unit(inst.variables[name])
        return self._fmu_units[inst.name].get(declared, declared) if declared else None

    def _check_connector_units(self, component):
        """Every connector unit is defined and the same quantity as its FMU variable's."""
        inst = self.instances[component.name]
        for k in component.connectors:
            if k.unit is not None and k.name in inst.variables:
                where = f"connector {component.name}.{k.name}"
                fmu_unit = self._fmu_unit(inst, k.name)
                convert(self._ssp_unit(k.unit, fmu_unit, where), fmu_unit, f"{where} against its FMU variable")

    def _ssp_unit(self, name: str | None, fmu_unit, where: str):
        """The SSP's unit `name` (None: the FMU variable's own unit `fmu_unit`)."""
        if name is None:
            return fmu_unit
        if name in self.units:
            return self.units[name]
        if name == (fmu_unit.name if isinstance(fmu_unit, Unit) else fmu_unit):
            return fmu_unit
        raise UserInputError(f"{where}: unit {name!r} has no definition in the SSP (SSP 1.0: a unit must "
                             "reference an ssc:Unit in the Units of the file that uses it)")

    def _parameter_value(self, component, p):
        """p's value in the FMU variable's unit."""
        qualified = f"{component.name}.{p.name}"
        inst, _ = self.variable(qualified)
        if p.unit is None or p.type != REAL or isinstance(p.value, (bool, str)):
            return p.value
        fmu_unit = self._fmu_unit(inst, p.name)
        factor, offset = convert(self._ssp_unit(p.unit, fmu_unit, f"parameter {qualified}"), fmu_unit,
                                  f"parameter {qualified}")
        return p.value if (factor, offset) == (1.0, 0.0) else factor * p.value + offset

    def _connection_map(self, c) -> tuple[float, float]:
        """(factor, offset) from the start FMU's value to the end FMU's: unit conversions and the
        linear transformation (SSP 1.0: converted to the end connector's unit first)."""
        where = f"connection {c.start_element}.{c.start_connector} -> {c.end_element}.{c.end_connector}"
        t = c.transformation
        transformation = (t.factor, t.offset) if t else (1.0, 0.0)
        if c.suppress_unit_conversion:
            return transformation
        ends = []
        for element, name in ((c.start_element, c.start_connector), (c.end_element, c.end_connector)):
            fmu_unit = self._fmu_unit(self.instances[element], name)
            connector = next((k for k in self.system.component(element).connectors if k.name == name), None)
            ends.append((fmu_unit, self._ssp_unit(connector.unit if connector else None, fmu_unit,
                                                  f"{where}: connector {element}.{name}")))
        (start_fmu, start), (end_fmu, end) = ends
        out = convert(start_fmu, start, f"{where}: start connector against its FMU variable")
        if not (t and isinstance(start, Unit) and isinstance(end, Unit) and start.exponents != end.exponents):
            out = compose(out, convert(start, end, where))
        out = compose(out, transformation)
        return compose(out, convert(end, end_fmu, f"{where}: end connector against its FMU variable"))

    def variable(self, qualified: str):
        """The instance and fmpy ModelVariable of "Instance.variable" (UserInputError if unknown).

        Parameters
        ----------
        qualified : str
            "Instance.variable".
        """
        instance, _, name = qualified.partition(".")
        if instance not in self.instances:
            raise UserInputError(f"unknown instance {instance!r} in {qualified!r}; "
                                 f"instances: {', '.join(self.instances)}")
        variables = self.instances[instance].variables
        if name not in variables:
            raise UserInputError(f"{instance} has no variable {name!r}")
        return self.instances[instance], variables[name]

    def _check_value(self, qualified, value):
        _, v = self.variable(qualified)
        if v.causality == "output":
            raise UserInputError(f"{qualified} is an output and cannot be set")
        return checked_value(qualified, v.type, value)

    def _plan_signals(self, record):
        """Connected and recorded Real outputs get a slot in `values` (pulled every step, with
        the step's own fmi2GetReal); the other recorded variables are read only when a row is
        recorded. A recorded output read with the step costs a copied double per step, read for
        its row one fmi2GetReal call through ctypes per instance and row (about 3 us each)."""
        connected = {}
        for c in self.system.connections:
            for element, connector in ((c.start_element, c.start_connector), (c.end_element, c.end_connector)):
                self.variable(f"{element}.{connector}")
            if (c.end_element, c.end_connector) in connected:
                raise UserInputError(f"{c.end_element}.{c.end_connector} is connected twice")
            connected[(c.end_element, c.end_connector)] = c
        sources = {f"{c.start_element}.{c.start_connector}" for c in self.system.connections}
        if record is None:  # every output, as fmpy records them
            record = [f"{i.name}.{n}" for i in self.instances.values() for n, v in i.variables.items()
                      if v.causality == "output"]
        for name in record:
            self.variable(name)
        pulled = sources | {name for name in record if self.variable(name)[1].causality == "output"
                            and self.variable(name)[1].type == REAL}
        slot = 0
        for name, wiring in self.wiring.items():
            wiring.outputs = [n for n in wiring.instance.variables if f"{name}.{n}" in pulled]
            wiring.slot = slot
            slot += len(wiring.outputs)
        self.values = [0.0] * slot
        self.slots = {f"{name}.{n}": wiring.slot + i for name, wiring in self.wiring.items()
                      for i, n in enumerate(wiring.outputs)}
        for (element, connector), c in connected.items():
            v = self.instances[element].variables[connector]
            source = self.instances[c.start_element].variables[c.start_connector]
            if v.type != REAL or source.type != REAL:
                raise UserInputError(f"connection {c.start_element}.{c.start_connector} -> {element}.{connector}: "
                                     "only Real connections are supported")
            factor, offset = self._connection_map(c)
            self.wiring[element].inputs.append((v.valueReference, self.slots[f"{c.start_element}.{c.start_connector}"],
                                                factor, offset))
        for wiring in self.wiring.values():
            wiring.inputs.sort()  # by value reference: consecutive inputs reach the FMU as one run
        self.recorded = list(dict.fromkeys(record))
        self._row_plan = self._plan_rows()
        none = len(self.values)  # the index of the None that row() appends to the store
        self._row_gather = operator.itemgetter(*[self.slots.get(n, none) for n in self.recorded], none)
        self._row_arguments = []  # per _row_plan entry, the fmi2GetReal arguments for Reals (initialize)

    def _plan_rows(self):
        """Per instance and type, the value references read for a row, and where each lands."""
        plan = {}
        for column, name in enumerate(self.recorded):
            if name in self.slots:
                continue
            inst, v = self.variable(name)
            plan.setdefault((inst.name, v.type), ([], []))
            plan[(inst.name, v.type)][0].append(v.valueReference)
            plan[(inst.name, v.type)][1].append(column)
        return [(self.instances[i], t, vrs, columns) for (i, t), (vrs, columns) in plan.items()]

    # -- run --------------------------------------------------------------------------------
    def check(self, inst: Instance, status: int, what: str, variable: str | None = None):
        """SimulationError for a status above warning.

        Parameters
        ----------
        inst : Instance
            The instance called.
        status : int
            The fmi2Status it returned.
        what : str
            The call, for the message.
        variable : str, optional
            The variable it concerned.
        """
        if status > 1:
            raise SimulationError(inst.name, self.time, f"{what} returned {host.STATUS[status]}",
                                  self.messages.take(inst.name), variable)

    def initialize(self, order: list[str]):
        """Instantiate, set up, set the start values and initialise every instance, the inputs
        from the outputs known so far in stepping order.

        Parameters
        ----------
        order : list of str
            The instances in stepping order (algorithm.stepping_order).
        """
        try:
            self._initialize(order)
        except SimulationError as e:
            e.in_setup = True
            raise

    def _initialize(self, order: list[str]):
        t0, stop = self.system.start_time, self.system.stop_time
        for inst in self.instances.values():
            try:
                inst.instantiate(self.messages, self.fmi_logging)
            except host.InstantiationError:
                raise SimulationError(inst.name, t0, "fmi2Instantiate failed", self.messages.take(inst.name)) from None
            if self.fmi_logging:  # no categories: all of them (FMI 2.0, fmi2SetDebugLogging)
                self.check(inst, inst.fmu.dll.fmi2SetDebugLogging(inst.fmu.component, fmi2True, 0, None),
                           "fmi2SetDebugLogging")
            self.wiring[inst.name].prepare(self._c_time, self._c_step)
            inst.fmu.fmi2SetupExperiment(inst.fmu.component, 0, 0.0, t0, fmi2True, stop)
        self._row_arguments = [None if type_ == STRING else prebuilt_get(inst.fmu, type_, vrs)
                               for inst, type_, vrs, _ in self._row_plan]
        for qualified, value in self.start_values.items():
            self.set_value(qualified, self.files.get(qualified, value))
        for inst in self.instances.values():
            status = inst.fmu.dll.fmi2EnterInitializationMode(inst.fmu.component)
            self.check(inst, status, "fmi2EnterInitializationMode")
        # Inputs start from the connected outputs as far as they are known, in stepping order.
        for name in order:
            inst, wiring = self.instances[name], self.wiring[name]
            if wiring.fill is not None:
                wiring.fill(*wiring.gather(self.values))
            self.check(inst, wiring.calls.set_inputs(), "fmi2SetReal")
            self.check(inst, inst.fmu.dll.fmi2ExitInitializationMode(inst.fmu.component), "fmi2ExitInitializationMode")
            self.check(inst, wiring.calls.get_outputs(), "fmi2GetReal")
            if wiring.read is not None:
                self.values[wiring.out_slice] = wiring.read()
        self.time, self.step_index = t0, 0

    def advance_all(self, plan: list, at_t: list, t: float, h: float):
        """Step each (wiring, end_sampled) of plan in turn over [t, t + h): its inputs from the
        signal store as the earlier ones left it if end_sampled, else from at_t; its outputs
        into the signal store. One loop for every FMU, with t and h set once.

        Parameters
        ----------
        plan : list
            (Wiring, bool) in stepping order.
        at_t : list
            The signal store as it was at t.
        t, h : float
            The step's start and size, s.
        """
        self._c_time.value = t
        if h != self._c_step.value:
            self._c_step.value = h
        values = self.values
        for wiring, end_sampled in plan:
            step, arguments, fill, gather, read, out_slice, failed_call = wiring.step
            if fill is not None:
                fill(*gather(values if end_sampled else at_t))
            status = step(*arguments)
            if status > 1:
                what = ("fmi2SetReal", f"fmi2DoStep({t:.6g}, {h:.6g})", "fmi2GetReal")[failed_call.value]
                self.check(wiring.instance, status, what)
            if read is not None:
                values[out_slice] = read()

    def set_value(self, qualified: str, value):
        """Set a parameter or input now (start values, manipulators).

        Parameters
        ----------
        qualified : str
            "Instance.variable".
        value : float, int, bool or str
            Its value, of the variable's type.
        """
        inst, v = self.variable(qualified)
        try:
            inst.set(v.name, value)
        except Exception:
            raise SimulationError(inst.name, self.time, f"setting {value!r} refused", self.messages.take(inst.name),
                                  v.name) from None

    def row(self) -> list:
        """The recorded variables now, in `recorded` order."""
        # One C gather over the store with a None appended, which the columns read by FMI calls take.
        row = list(self._row_gather(self.values + [None]))
        row.pop()  # the gather's extra None (it keeps itemgetter's result a tuple for one column too)
        for (inst, type_, vrs, columns), arguments in zip(self._row_plan, self._row_arguments):
            if arguments:  # through the C functions the step uses, with prebuilt arguments
                getter, name, *arguments = arguments
                status = getter(*arguments)
                if status > 1:
                    self.check(inst, status, name)
                got = arguments[3][:]  # floats, or ints as fmpy gives Integer and Boolean values
            else:
                got = inst.fmu.getString(vrs)
            for column, value in zip(columns, got):
                row[column] = value
        return row

    def close(self):
        """Terminate and free every instance and unload its library (also those never
        instantiated); safe to call twice."""
        for inst in self.instances.values():
            inst.close()
        host.restore_console_logger()  # this master's logger goes away with it
