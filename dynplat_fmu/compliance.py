"""`dynplat validate`: FMI 2.0 / SSP 1.0 compliance checks of FMUs and SSP archives.

Each check yields one CheckResult and catches its own exceptions (a failing check reports
FAIL with the message; the run goes on). FMUs run in this process through fmpy's FMU2Slave
with a logger that records the messages of each instance (told apart by
componentEnvironment, like tests/fmi_host.py).

Checks per FMU: `fmpy validate`, archive (the binary and the resources it reads), units
and descriptions, unit dimensions (derivatives named x/x_dot/x_ddot against each other, SI
names against their definitions, the product's FMUs against their port tables), start
values; then, loading the binary: GUID (the modelDescription's accepted, a wrong one
refused), start values reported (read back in initialization mode), tunable parameters
(settable between steps), dependencies (direct feedthrough observed at one instant ==
ModelStructure/Outputs, and the outputs respond to the inputs, or move on their own within
ALIVE_TIME), state machine (error paths, reset, FMU state, serialization, terminate/free,
double free, 10 instances), variable step size, and `fmutool -check` when
fmu-manipulation-toolbox is installed; the FMU Compliance Checker when given or found
(find_checker), each error it reports a FAIL of its own. Per SSP archive: schema validation
and loading with all FMUs.

The checks of each FMU run in a child process (`python -m dynplat_fmu.compliance --child`):
an FMU that crashes or hangs the process fails the check it was in, and the checks after it
go on in a new child.
"""
from __future__ import annotations

import ctypes
import faulthandler
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import uuid
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

OK, WARNING, DISCARD, ERROR, FATAL = range(5)

# Variable-step check: (relative, absolute) tolerance per FMU on max |out(h) - out(h_ref)|
# over the common times, relative to max |out(h_ref)| of that output (see _variable_step).
# Platform: positions (m) and angles (rad) within 1e-6 absolute, the other outputs 1e-4
# relative (accelerations/forces react to the O(h^4) RK4 error more than positions).
PHYSICS_POSITION_ATOL = 1e-6
VARIABLE_STEPS = (1 / 750, 1 / 1500, 1 / 3000)
VARIABLE_STEP_DURATION = 0.2
VARIABLE_STEP_LONG = 1.0
# Discrete blocks (controllers, VesselAdapter's reconstruction filter): their Butterworth
# filters are re-designed for each rate (bilinear, pre-warped cut-off) and their estimators
# act on events (zero crossings, gates) that fall on the step grid, so the response to the
# same continuous signal differs with the rate: by the filters' discretisation error (up to
# 1.4 % of the range here, DriftCompensation at 6 rad/s and h = 1/750 s; 0.3 % Feedforward)
# and by event times moving one step. The coarse run's value at t must be within 2 % of the
# output's range of the 1/3000 s run's value at t; only next to an event (the reference
# moving by more than that within t -/+ one coarse step) is it compared with the range the
# reference takes over that window. 2 % catches gross rate errors (a filter not re-designed
# for the step, h taken as the default step, an integrator scaled wrong: tens of per cent)
# but not a one-step delay of a smooth signal (omega h = 0.8 % at 6 rad/s, h = 1/750 s).
BLOCK_RTOL = 2e-2
SLOW_RESPONSE_TIME = 1.0   # s, for estimators that need an oscillation
RESPONSE_STEPS = 50   # an input held perturbed this long must move some output
EXACT_RTOL = 1e-9      # memoryless blocks (ControlSum): the same numbers at every rate
# An FMU without inputs must move some output within this time before it is called dead:
# sources that update at a low rate (a vendor's 10 Hz vessel motion) hold their outputs for
# 0.1 s and more; 2 s leaves room for 1 Hz.
ALIVE_TIME = 2.0
START_RTOL = 1e-12     # a start value read back: as written in the XML, to its printed digits
CHECK_TIMEOUT = 600.0  # s one check may take in the child process before it counts as a hang
# The FMU Compliance Checker: --checker PATH, else $DYNPLAT_FMU_CHECKER, else the copy in
# ../shared/importers/ beside the repository (its README). Run over CHECKER_STOP_TIME at the
# FMU's default step (1/1500 s without one), inputs at their start values.
CHECKER_ENV = "DYNPLAT_FMU_CHECKER"
CHECKER_DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "importers" / "bin" / "fmuCheck.linux64"
CHECKER_STOP_TIME = 1.0
CHECKER_TIMEOUT = 600.0
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


@dataclass
class CheckResult:
    target: str
    check: str
    passed: bool
    detail: str


# ----------------------------------------------------------------------------- the host
_recorder = None


class _Recorder:
    def __init__(self):
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        self.records: list[tuple[int, str, int, str]] = []
        self.callback = fmi2CallbackLoggerTYPE(self._log)

    def _log(self, env, instance, status, category, message):
        self.records.append((env, instance.decode(errors="replace") if instance else "", status,
                             message.decode(errors="replace") if message else ""))


def _install_recorder():
    global _recorder
    if _recorder is None:
        _recorder = _Recorder()
    return _recorder


class InstantiationError(RuntimeError):
    """fmi2Instantiate returned NULL; the message carries what the FMU logged."""


class _Instance:
    """One FMU2Slave instance with its own componentEnvironment and recorded messages."""

    _next_env = 50000

    def __init__(self, fmu: "_Fmu", name: str, guid: str | None = None):
        from fmpy.fmi2 import FMU2Slave

        from .fmu.host_callbacks import callback_functions
        _Instance._next_env += 1
        self.env = _Instance._next_env
        self.fmu = fmu
        self.callbacks = callback_functions(_install_recorder().callback, self.env)
        md = fmu.md
        self.slave = FMU2Slave(guid=md.guid if guid is None else guid, unzipDirectory=str(fmu.directory),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        try:
            self.slave.instantiate(callbacks=self.callbacks, loggingOn=False)
        except Exception:
            logged = "; ".join(self.messages(WARNING)) or "nothing logged"
            raise InstantiationError(f"fmi2Instantiate returned NULL ({logged})") from None
        self.freed = False
        self.time = 0.0

    def messages(self, min_status=ERROR) -> list[str]:
        return [m for env, _, s, m in _recorder.records if env == self.env and s >= min_status]

    def status(self, method: str, *args) -> int:
        from fmpy.fmi1 import FMICallException
        try:
            getattr(self.slave, method)(*args)
        except FMICallException as exc:
            return exc.status
        return OK

    def initialize(self, parameters: dict | None = None):
        s = self.slave
        s.setupExperiment(startTime=0.0)
        for name, value in (parameters or {}).items():
            v = self.fmu.variables[name]
            setter = {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean,
                      "String": s.setString}[v.type]
            setter([v.valueReference], [value])
        s.enterInitializationMode()
        s.exitInitializationMode()
        self.time = 0.0

    def set_inputs(self, values: dict):
        if values:
            self.slave.setReal([self.fmu.variables[n].valueReference for n in values], list(values.values()))

    def step(self, h: float, inputs=None):
        """Set the inputs for the step [t, t + h) (signal at t or t + h, by InputSampling) and step."""
        if inputs is not None:
            self.set_inputs(inputs(self.time + h if self.fmu.sampling_end else self.time))
        self.slave.doStep(self.time, h)
        self.time += h

    def outputs(self) -> np.ndarray:
        f, s = self.fmu, self.slave
        values = []
        if f.real_out:
            values += s.getReal(f.real_out)
        if f.int_out:
            values += [float(v) for v in s.getInteger(f.int_out)]
        if f.bool_out:
            values += [float(v) for v in s.getBoolean(f.bool_out)]
        return np.array(values, dtype=float)

    def real_outputs(self) -> np.ndarray:
        return np.array(self.slave.getReal(self.fmu.real_out), dtype=float) if self.fmu.real_out else np.zeros(0)

    def free(self):
        if not self.freed:
            self.freed = True
            self.slave.fmi2FreeInstance(self.slave.component)  # keeps the library loaded


class _Fmu:
    """An extracted FMU with what the checks need from its modelDescription."""

    def __init__(self, path: Path, workdir: Path):
        from fmpy import extract, read_model_description
        from lxml import etree
        self.path = path
        self.md = read_model_description(str(path), validate=False)  # `fmpy validate` reports
        self.directory = Path(extract(str(path), unzipdir=str(workdir / path.stem)))
        self.xml = etree.parse(str(self.directory / "modelDescription.xml"))
        self.variables = {v.name: v for v in self.md.modelVariables}
        mv = self.md.modelVariables
        self.real_in = [v for v in mv if v.causality == "input" and v.type == "Real"]
        outs = [v for v in mv if v.causality == "output"]
        self.real_out_vars = [v for v in outs if v.type == "Real"]
        self.real_out = [v.valueReference for v in self.real_out_vars]
        self.int_out = [v.valueReference for v in outs if v.type in ("Integer", "Enumeration")]
        self.bool_out = [v.valueReference for v in outs if v.type == "Boolean"]
        sampling = self.xml.find("VendorAnnotations/Tool[@name='dynplat-fmu']/InputSampling")
        binaries = self.directory / "binaries" / "linux64"
        self.guarded = (binaries / f"{self.md.coSimulation.modelIdentifier}_pythonfmu.so").is_file()
        self.sampling_end = sampling is not None and sampling.get("at") == "end"
        self.signals = _Signals(self)
        self._instances: list[_Instance] = []

    def instance(self, name: str, guid: str | None = None) -> _Instance:
        inst = _Instance(self, name, guid)
        self._instances.append(inst)
        return inst

    def free_all(self):
        for inst in self._instances:
            try:
                inst.free()
            except Exception:
                pass
        self._instances.clear()

    def start_value(self, v):
        if v.start is None:
            return 0.0
        try:
            return float(v.start)
        except (TypeError, ValueError):
            return 0.0


# Amplitude of test signals and perturbations by unit (start value 0).
_UNIT_SCALE = {"m": 5e-3, "rad": 1e-2, "m/s": 3e-2, "rad/s": 6e-2, "m/s2": 0.2, "rad/s2": 0.4,
               "N": 2.0, "N.m": 0.2, "V": 0.2, "kg": 0.5, "kg.m2": 0.02, "A": 0.2}


def _scale(fmu: _Fmu, v) -> float:
    start = fmu.start_value(v)
    return 0.05 * abs(start) if start else _UNIT_SCALE.get(v.unit or "", 0.01)


class _Signals:
    """Smooth test inputs: a sine per derivative chain (y, y_dot, y_ddot or down, down_rate:
    consistent derivatives, which the plants extrapolate), and for other inputs a sine on top of
    the start value for sampled blocks (InputSampling at="end") or a constant offset for FMUs
    that hold their inputs over the step (a held sine would differ with the rate by design)."""

    OMEGA = 6.0

    def __init__(self, fmu: _Fmu):
        names = [v.name for v in fmu.real_in]
        self.terms = {}
        k = 0
        for v in fmu.real_in:
            n = v.name
            start, amp = fmu.start_value(v), _scale(fmu, v)
            phase = 0.7 * k
            k += 1
            for suffix, order in (("_dot", 1), ("_rate", 1), ("_ddot", 2)):
                if n.endswith(suffix) and n[: -len(suffix)] in names:
                    base = fmu.variables[n[: -len(suffix)]]
                    self.terms[n] = ("chain", 0.0, _scale(fmu, base), order)
                    break
            else:
                chained = any(f"{n}{s}" in names for s in ("_dot", "_rate", "_ddot"))
                if chained:
                    self.terms[n] = ("chain", start, amp, 0)
                elif fmu.sampling_end:
                    self.terms[n] = ("sine", start, amp, phase)
                else:
                    self.terms[n] = ("const", start + amp, 0.0, 0.0)

    def __call__(self, t: float) -> dict:
        w, out = self.OMEGA, {}
        for n, (kind, a, b, c) in self.terms.items():
            if kind == "const":
                out[n] = a
            elif kind == "sine":
                out[n] = a + b * (0.5 + 0.5 * math.sin(w * t + c))
            else:  # chain: a + b sin(w t) and its derivatives
                order = c
                out[n] = (a + b * math.sin(w * t) if order == 0 else
                          b * w * math.cos(w * t) if order == 1 else -b * w * w * math.sin(w * t))
        return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit."""
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _first_diff(fmu: _Fmu, a: np.ndarray, b: np.ndarray) -> str:
    names = ([v.name for v in fmu.real_out_vars] +
             [v.name for v in fmu.md.modelVariables if v.valueReference in fmu.int_out and v.causality == "output"] +
             [v.name for v in fmu.md.modelVariables if v.valueReference in fmu.bool_out and v.causality == "output"])
    for i, (x, y) in enumerate(zip(a, b)):
        if np.array([x]).tobytes() != np.array([y]).tobytes():
            return f"{names[i] if i < len(names) else i}: {x!r} vs {y!r}"
    return "shapes differ"


# ----------------------------------------------------------------------------- FMU checks
def _check(target: str, name: str, fn) -> CheckResult:
    try:
        passed, detail = fn()
    except Exception as e:  # each check reports its own failure
        passed, detail = False, f"{type(e).__name__}: {e}".strip()
    return CheckResult(target, name, bool(passed), detail)


def _fmpy_validate(path: Path):
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(path))
    detail = f"({len(problems)} problems)"
    if problems:
        detail += ": " + "; ".join(str(p) for p in problems[:5])
    return not problems, detail


def _type_units(fmu: _Fmu) -> dict[str, str | None]:
    """TypeDefinitions: Real type name -> its unit."""
    return {t.get("name"): t.find("Real").get("unit") for t in fmu.xml.findall("TypeDefinitions/SimpleType")
            if t.find("Real") is not None}


def _units_descriptions(fmu: _Fmu):
    units = {u.get("name") for u in fmu.xml.findall("UnitDefinitions/Unit")}
    type_units = _type_units(fmu)
    problems, n_real = [], 0
    for sv in fmu.xml.findall("ModelVariables/ScalarVariable"):
        name = sv.get("name")
        if not (sv.get("description") or "").strip():
            problems.append(f"{name} has no description")
        real = sv.find("Real")
        if real is None or sv.get("causality") not in ("input", "output", "parameter", "calculatedParameter"):
            continue
        n_real += 1
        unit = real.get("unit") or type_units.get(real.get("declaredType"))
        if not unit:
            problems.append(f"{name} has no unit")
        elif unit not in units:
            problems.append(f"{name}: unit {unit!r} is not in UnitDefinitions")
    if problems:
        return False, f"{len(problems)} problems: " + "; ".join(problems[:6])
    return True, f"{n_real} Real ports/parameters with defined units, every variable described"


_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")   # FMI 2.0 BaseUnit exponents


def _unit_definitions(fmu: _Fmu) -> dict[str, tuple[tuple[int, ...], float]]:
    """UnitDefinitions with a BaseUnit: name -> (exponents in _BASE_UNITS order, factor)."""
    defs = {}
    for u in fmu.xml.findall("UnitDefinitions/Unit"):
        base = u.find("BaseUnit")
        if base is not None:
            defs[u.get("name")] = (tuple(int(base.get(k, "0")) for k in _BASE_UNITS), float(base.get("factor", "1")))
    return defs


def _dimension_text(exponents: tuple[int, ...], factor: float = 1.0) -> str:
    text = ".".join(f"{b}{e if e != 1 else ''}" for b, e in zip(_BASE_UNITS, exponents) if e) or "1"
    return text if factor == 1.0 else f"{factor:g} {text}"


def _product_ports(fmu: _Fmu):
    """The port table of one of the product's own FMUs (by its dynplat-fmu annotation and model
    name), or None for any other FMU."""
    from .fmi.registry import FMU_CLASSES, slave_class
    from .fmu.model_description import VENDOR_TOOL
    if fmu.xml.find(f"VendorAnnotations/Tool[@name='{VENDOR_TOOL}']") is None or fmu.md.modelName not in FMU_CLASSES:
        return None
    return slave_class(fmu.md.modelName).ports()


def _unit_dimensions(fmu: _Fmu):
    """Declared units against what the behaviour implies: SI unit names defined as what they
    are, a derivative's unit that of its signal per second (x, x_dot/x_rate, x_ddot), and for
    the product's FMUs the unit the code computes in (their port tables)."""
    from .fmi.ports import UNITS
    from .fmi.ports import REAL
    defs, type_units = _unit_definitions(fmu), _type_units(fmu)
    problems = []
    for name, (exponents, factor) in defs.items():
        if name in UNITS:
            si = tuple(UNITS[name].get(b, 0) for b in _BASE_UNITS)
            if (exponents, factor) != (si, 1.0):
                problems.append(f"unit {name!r} is defined as {_dimension_text(exponents, factor)} in UnitDefinitions, "
                                f"but {name!r} is the SI unit {_dimension_text(si)}: a host converting units would "
                                f"scale or label the values wrongly; fix its BaseUnit")
    units = {}
    for sv in fmu.xml.findall("ModelVariables/ScalarVariable"):
        real = sv.find("Real")
        if real is not None:
            units[sv.get("name")] = real.get("unit") or type_units.get(real.get("declaredType"))
    pairs = 0
    for name, unit in units.items():
        for suffix, order in (("_dot", 1), ("_rate", 1), ("_ddot", 2)):
            base = name[: -len(suffix)]
            if not (name.endswith(suffix) and base in units and unit in defs and units[base] in defs):
                continue
            pairs += 1
            (got, got_factor), (of, of_factor) = defs[unit], defs[units[base]]
            want = tuple(e - order if b == "s" else e for b, e in zip(_BASE_UNITS, of))
            if (got, got_factor) != (want, of_factor):
                problems.append(f"{name} is declared in {unit!r} ({_dimension_text(got, got_factor)}), but as the "
                                f"time derivative of {base} ({units[base]!r}) it must be in "
                                f"{_dimension_text(want, of_factor)}: one of the two units is wrong")
    ports = _product_ports(fmu)
    if ports is not None:
        for port in ports:
            declared = units.get(port.name)
            if port.type == REAL and port.name in units and declared != port.unit:
                problems.append(f"{port.name} is declared in {declared!r}, but the {fmu.md.modelName} FMU computes it "
                                f"in {port.unit!r} ({port.description}): the modelDescription.xml was edited or "
                                f"belongs to another version; rebuild the FMU (dynplat build)")
    checked = f"{len(defs)} unit definitions, {pairs} derivative pairs" + (
        f", {sum(p.type == REAL for p in ports)} Real ports against the {fmu.md.modelName} port table" if ports else "")
    if problems:
        return False, f"{len(problems)} problems ({checked}): " + "; ".join(problems[:6])
    return True, f"{checked}: consistent"


def _effective_initial(causality, variability, initial):
    if initial:
        return initial
    if causality in ("parameter",) and variability in ("fixed", "tunable"):
        return "exact"
    if causality == "calculatedParameter":
        return "calculated"
    if causality in ("output", "local"):
        return "exact" if variability == "constant" else "calculated"
    return None


def _start_values(fmu: _Fmu):
    problems, required = [], 0
    for sv in fmu.xml.findall("ModelVariables/ScalarVariable"):
        name, causality = sv.get("name"), sv.get("causality", "local")
        variability = sv.get("variability", "continuous")
        typ = next((c for c in sv if isinstance(c.tag, str)), None)
        if typ is None:
            problems.append(f"{name} has no type element")
            continue
        start = typ.get("start")
        initial = _effective_initial(causality, variability, sv.get("initial"))
        needs = causality == "input" or variability == "constant" or initial in ("exact", "approx")
        if needs:
            required += 1
            if start is None:
                problems.append(f"{name} ({causality}, initial {initial}) has no start value")
            elif typ.tag in ("Real", "Integer"):
                try:
                    value = float(start)
                    lo, hi = typ.get("min"), typ.get("max")
                    if (lo is not None and value < float(lo)) or (hi is not None and value > float(hi)):
                        problems.append(f"{name}: start {start} outside [{lo}, {hi}]")
                except ValueError:
                    problems.append(f"{name}: start {start!r} is not a number")
        elif start is not None and (initial == "calculated" or causality == "independent"):
            problems.append(f"{name} ({causality}, initial {initial}) must not have a start value")
    if problems:
        return False, f"{len(problems)} problems: " + "; ".join(problems[:6])
    return True, f"{required} variables need a start value, all have a valid one"


def _archive(fmu: _Fmu):
    """The binary a linux64 host loads, and the resources a pythonfmu binary reads."""
    ident = fmu.md.coSimulation.modelIdentifier
    binaries = fmu.directory / "binaries" / "linux64"
    binary = binaries / f"{ident}.so"
    if not binary.is_file():
        return False, (f"binaries/linux64/{ident}.so is missing: no Linux 64-bit binary named after the "
                       f"modelIdentifier, so no host on this platform can load the FMU")
    # pythonfmu's binary finds the model's Python module through resources/slavemodule.txt.
    readers = sorted(p.name for p in binaries.glob("*.so") if b"slavemodule.txt" in p.read_bytes())
    if not readers:
        return True, f"binaries/linux64/{ident}.so present"
    slave = fmu.directory / "resources" / "slavemodule.txt"
    if not slave.is_file():
        return False, (f"resources/slavemodule.txt is missing, but {readers[0]} (pythonfmu) reads it to find the "
                       f"model's Python module: no host can instantiate this FMU; rebuild it (dynplat build) or "
                       f"put the module's name in resources/slavemodule.txt")
    module = slave.read_text(errors="replace").strip()
    resources = fmu.directory / "resources"
    if not module or not ((resources / f"{module}.py").is_file() or (resources / module / "__init__.py").is_file()):
        return False, (f"resources/slavemodule.txt names the Python module {module!r}, which is not in resources/: "
                       f"no host can instantiate this FMU; rebuild it (dynplat build)")
    return True, f"binaries/linux64/{ident}.so present; resources/slavemodule.txt names {module}, which is there"


def _guid(fmu: _Fmu):
    """FMI 2.0 passes the modelDescription's guid to fmi2Instantiate so that the FMU can tell
    whether the XML belongs to its binary."""
    try:
        fmu.instance("guid_own").free()
    except InstantiationError as e:
        if "guid" in str(e).lower():
            return False, (f"GUID in modelDescription.xml does not match the binary: fmi2Instantiate refuses "
                           f"{fmu.md.guid!r} ({e}); the XML and the binary come from different builds, so no host "
                           f"can use the FMU: rebuild it or restore its modelDescription.xml")
        return False, f"fmi2Instantiate with the modelDescription's GUID failed: {e}"
    wrong = str(uuid.uuid5(uuid.NAMESPACE_URL, f"dynplat validate: not {fmu.md.guid}"))
    try:
        fmu.instance("guid_wrong", guid=wrong).free()
    except InstantiationError:
        return True, "the modelDescription's GUID is accepted, a wrong GUID refused by fmi2Instantiate"
    if fmu.guarded:
        return False, (f"fmi2Instantiate accepts the wrong GUID {wrong!r}: a modelDescription.xml from another "
                       f"build would go unnoticed; rebuild the FMU with this version of dynplat-fmu")
    return True, ("the modelDescription's GUID is accepted; a wrong GUID is accepted too (this FMU does not check "
                  "it, so a mismatched modelDescription.xml would go unnoticed)")


def _getter(inst: _Instance, typ: str):
    s = inst.slave
    return {"Real": s.getReal, "Integer": s.getInteger, "Enumeration": s.getInteger,
            "Boolean": s.getBoolean, "String": s.getString}[typ]


def _setter_name(typ: str) -> str:
    return {"Real": "setReal", "Integer": "setInteger", "Enumeration": "setInteger",
            "Boolean": "setBoolean", "String": "setString"}[typ]


def _same_start(typ: str, start: str, value) -> bool:
    if typ == "Real":
        x = float(start)
        return (math.isnan(x) and math.isnan(value)) or math.isclose(x, value, rel_tol=START_RTOL, abs_tol=0.0)
    if typ in ("Integer", "Enumeration"):
        return int(start) == value
    if typ == "Boolean":
        return (start.strip().lower() in ("true", "1")) == bool(value)
    return start == (value.decode(errors="replace") if isinstance(value, bytes) else value)


def _start_values_reported(fmu: _Fmu):
    """Each start value a host may show or rely on (initial exact: parameters, constants,
    exact outputs; and the inputs) is what the FMU holds in initialization mode."""
    inst = fmu.instance("starts")
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        checked, wrong = 0, []
        for sv in fmu.xml.findall("ModelVariables/ScalarVariable"):
            name, causality = sv.get("name"), sv.get("causality", "local")
            typ = next((c for c in sv if isinstance(c.tag, str)), None)
            if typ is None or typ.get("start") is None:
                continue
            initial = _effective_initial(causality, sv.get("variability", "continuous"), sv.get("initial"))
            if causality != "input" and initial != "exact":
                continue   # approx: only a guess for the FMU's own iteration
            value = _getter(inst, typ.tag)([int(sv.get("valueReference"))])[0]
            checked += 1
            if not _same_start(typ.tag, typ.get("start"), value):
                wrong.append(f"{name}: modelDescription.xml gives start {typ.get('start')}, the FMU holds {value!r}")
    finally:
        inst.free()
    if wrong:
        return False, (f"{len(wrong)} of {checked} start values are not what the FMU holds in initialization mode, "
                       f"so a host shows (and may set) other values than the model uses: " + "; ".join(wrong[:6])
                       + "; correct the start attributes or rebuild the FMU")
    return True, f"{checked} start values (parameters, constants, exact outputs, inputs) read back as declared"


def _changed(fmu: _Fmu, v):
    """A value of v different from its start and inside [min, max], or None (String)."""
    if v.type == "Boolean":
        return not (str(v.start).strip().lower() in ("true", "1"))
    if v.type in ("Integer", "Enumeration"):
        value = int(v.start or 0) + 1
        return value if v.max is None or value <= int(v.max) else value - 2
    if v.type != "Real":
        return None
    start = fmu.start_value(v)
    value = start + (0.01 * abs(start) if start else _scale(fmu, v))
    if v.max is not None and value > float(v.max):
        value = start - (value - start)
    return value


def _tunable_parameters(fmu: _Fmu):
    """A tunable parameter can be set between steps (FMI 2.0: variability "tunable") and then
    reads back as set; each in a fresh instance after one step."""
    h = 1 / 1500
    tunable = [v for v in fmu.md.modelVariables if v.causality == "parameter" and v.variability == "tunable"]
    if not tunable:
        fixed = sum(v.causality == "parameter" for v in fmu.md.modelVariables)
        return True, f"no tunable parameters declared ({fixed} fixed)"
    wrong, checked = [], 0
    for v in tunable:
        value = _changed(fmu, v)
        if value is None:
            continue
        checked += 1
        inst = fmu.instance(f"tune_{v.name}")
        try:
            inst.initialize()
            inst.step(h)
            st = inst.status(_setter_name(v.type), [v.valueReference], [value])
            if st > WARNING:
                said = "; ".join(inst.messages(WARNING)) or "nothing logged"
                wrong.append(f"{v.name} is declared tunable, but fmi2Set{v.type} between steps returns "
                             f"{STATUS_NAMES[st]} ({said})")
                continue
            got = _getter(inst, v.type)([v.valueReference])[0]
            if got != value:
                wrong.append(f"{v.name} is declared tunable and fmi2Set{v.type}({value!r}) between steps returns "
                             f"{STATUS_NAMES[st]}, but the FMU then holds {got!r}: the change is ignored")
        finally:
            inst.free()
    if wrong:
        return False, (f"{len(wrong)} of {checked} tunable parameters cannot be tuned: " + "; ".join(wrong[:6])
                       + "; declare them variability=\"fixed\" or let the FMU take the change between steps")
    return True, f"{checked} tunable parameters set between steps and read back"


def _declared_dependencies(fmu: _Fmu) -> dict[str, set[str]]:
    """Output name -> declared Real inputs it depends on directly (absent attribute: all knowns)."""
    mv = fmu.md.modelVariables
    real_in = {v.name for v in fmu.real_in}
    declared = {}
    for u in fmu.xml.findall("ModelStructure/Outputs/Unknown"):
        out = mv[int(u.get("index")) - 1]
        deps = u.get("dependencies")
        if deps is None:
            names = real_in
        else:
            names = {mv[int(i) - 1].name for i in deps.split()}
        declared[out.name] = names & real_in
    return declared


def _warm_up(fmu: _Fmu, name: str, steps=5, h=1 / 1500, inputs=None) -> _Instance:
    inst = fmu.instance(name)
    inst.initialize()
    for _ in range(steps):
        inst.step(h, inputs)
    return inst


class _Fork:
    """An instance brought to one point (initialise + warm), to be restored there again: by
    fmi2SetFMUstate when the FMU can, else by a fresh instance replaying the same calls."""

    def __init__(self, fmu: _Fmu, name: str, warm):
        self.fmu, self.name, self.warm = fmu, name, warm
        self.can = bool(fmu.md.coSimulation.canGetAndSetFMUstate)
        self.inst, self.state = self._fresh(), None
        self.t0 = self.inst.time
        if self.can:
            self.state = self.inst.slave.getFMUstate()
        self.used = False

    def _fresh(self) -> _Instance:
        inst = self.fmu.instance(self.name)
        inst.initialize()
        self.warm(inst)
        return inst

    def restore(self) -> _Instance:
        if not self.used:
            self.used = True
        elif self.can:
            self.inst.slave.setFMUstate(self.state)
            self.inst.time = self.t0
        else:
            self.inst.free()
            self.inst = self._fresh()
        return self.inst

    def close(self):
        if self.state is not None:
            self.inst.slave.freeFMUstate(self.state)
        self.inst.free()


def _dependencies(fmu: _Fmu):
    declared = _declared_dependencies(fmu)
    missing = [v.name for v in fmu.real_out_vars if v.name not in declared]
    h = 1 / 1500
    start_inputs = {v.name: fmu.start_value(v) for v in fmu.real_in}
    const = (lambda t: start_inputs) if start_inputs else None
    fork = _Fork(fmu, "deps", lambda inst: [inst.step(h, const) for _ in range(5)])
    try:
        inst = fork.restore()
        base_now = inst.real_outputs()
        observed = {v.name: set() for v in fmu.real_out_vars}
        responds: dict[str, int] = {}     # input -> first step after which an output differs

        def hold(values: dict) -> list[np.ndarray]:
            inst = fork.restore()
            trace = []
            for _ in range(RESPONSE_STEPS):
                inst.set_inputs(values)
                inst.step(h)
                trace.append(inst.real_outputs())
            return trace

        baseline = hold(start_inputs)
        for v in fmu.real_in:
            delta = _scale(fmu, v)
            value = start_inputs[v.name] + delta
            if v.max is not None and value > float(v.max):
                value = start_inputs[v.name] - delta
            inst = fork.restore()
            inst.set_inputs({v.name: value})
            now = inst.real_outputs()
            for out, a, b in zip(fmu.real_out_vars, now, base_now):
                if np.array([a]).tobytes() != np.array([b]).tobytes():
                    observed[out.name].add(v.name)
            trace = hold({**start_inputs, v.name: value})
            first = next((k + 1 for k, (a, b) in enumerate(zip(trace, baseline)) if not np.array_equal(a, b)), None)
            if first is not None:
                responds[v.name] = first
    finally:
        fork.close()
    wrong = [f"{o}: declared {sorted(declared.get(o, set())) or 'none'}, observed {sorted(obs) or 'none'}"
             for o, obs in observed.items() if o in declared and obs != declared[o]]
    n_feed = sum(len(s) for s in observed.values())
    detail = [f"direct feedthrough observed: {n_feed} (input, output) pairs"
              + (f" ({'; '.join(f'{o} <- {sorted(s)}' for o, s in observed.items() if s)})" if n_feed else "")]
    passed = True
    if missing:
        passed = False
        detail.append(f"outputs missing from ModelStructure/Outputs: {', '.join(missing)}")
    if wrong:
        passed = False
        detail.append("mismatch with ModelStructure: " + "; ".join(wrong[:5]))
    if fmu.real_in:
        dead = [v.name for v in fmu.real_in if v.name not in responds]
        if not responds:
            # Estimators gated on oscillation (zero crossings, excitation) ignore held offsets:
            # drive all inputs with the test signals for a while instead, against held starts.
            held = _trace(fmu, "deps_held", SLOW_RESPONSE_TIME, h, const)
            driven = _trace(fmu, "deps_driven", SLOW_RESPONSE_TIME, h, fmu.signals)
            moved = [k for k in range(len(held)) if not np.array_equal(held[k], driven[k])]
            if not moved:
                passed = False
                detail.append(f"no Real output responds to any Real input, held {RESPONSE_STEPS} steps or "
                              f"driven by the test sines for {SLOW_RESPONSE_TIME} s (dead FMU?)")
            else:
                detail.append(f"no output moves within {RESPONSE_STEPS} steps of one input held perturbed; "
                              f"with all inputs driven by the test sines the outputs respond after "
                              f"{(moved[0] + 1) * h:.3f} s")
        else:
            detail.append(f"{len(responds)}/{len(fmu.real_in)} inputs move outputs within {RESPONSE_STEPS} steps "
                          f"(first after {min(responds.values())} step(s))"
                          + (f"; no effect at this operating point: {', '.join(dead)}" if dead else ""))
    else:
        # No inputs: the FMU must move on its own, at whatever rate it updates its outputs.
        alive = _warm_up(fmu, "deps_alive", steps=1, h=h)
        try:
            a, moved = alive.real_outputs(), None
            for k in range(2, round(ALIVE_TIME / h) + 1):
                alive.step(h)
                if not _same(a, alive.real_outputs()):
                    moved = k * h
                    break
        finally:
            alive.free()
        if moved is None:
            passed = False
            detail.append(f"no inputs, and no Real output changes within {ALIVE_TIME:g} s of simulated time "
                          f"(steps of {h:.6g} s): a source whose outputs never move is broken (dead FMU?)")
        else:
            detail.append(f"no Real inputs; outputs move on their own (first change after {moved:.4g} s)")
    return passed, "; ".join(detail)


def _trace(fmu: _Fmu, name, duration, h, inputs) -> np.ndarray:
    """Real outputs after each step t_k = k h over duration, from a fresh instance."""
    inst = fmu.instance(name)
    try:
        inst.initialize()
        out = []
        for k in range(round(duration / h)):
            inst.time = k * h     # t_k = k h, no accumulated rounding
            inst.step(h, inputs)
            out.append(inst.real_outputs())
    finally:
        inst.free()
    return np.array(out)


def _run(fmu: _Fmu, name, steps, h=1 / 1500, parameters=None) -> list[np.ndarray]:
    inst = fmu.instance(name)
    try:
        inst.initialize(parameters)
        trace = [inst.outputs()]
        for _ in range(steps):
            inst.step(h, fmu.signals)
            trace.append(inst.outputs())
    finally:
        inst.free()
    return trace


def _sweep_values(fmu: _Fmu, v) -> list[float]:
    start = fmu.start_value(v)
    if start > 0:
        return [start * (1 + 0.02 * i) for i in range(10)]
    if start == 0 and (v.min is None or float(v.min) <= 0):
        step = 1e-3 if v.unit == "s" else 0.1 * _scale(fmu, v)
        return [step * i for i in range(10)]
    return []


def _sweep_parameter(fmu: _Fmu):
    """A Real fixed parameter whose 10 sweep values (+0..18 %, or from 0 up for a zero start)
    change the outputs within 30 steps: (variable, values) or None. Positive starts first."""
    reference = np.concatenate(_run(fmu, "sweep_ref", 30))
    candidates = [v for v in fmu.md.modelVariables if v.causality == "parameter" and v.type == "Real"]
    candidates.sort(key=lambda v: fmu.start_value(v) <= 0)
    for v in candidates:
        values = _sweep_values(fmu, v)
        if not values:
            continue
        try:
            trace = np.concatenate(_run(fmu, f"sweep_{v.name}", 30, parameters={v.name: values[-1]}))
        except Exception:
            continue
        if not _same(trace, reference):
            return v, values
    return None


def _state_round_trips(fmu: _Fmu, h, sig, notes, fails):
    inst = fmu.instance("sm_state")
    inst.initialize()
    for _ in range(5):
        inst.step(h, sig)
    state = inst.slave.getFMUstate()
    t_state = inst.time

    def trace():
        inst.time = t_state
        out = []
        for _ in range(50):
            inst.step(h, sig)
            out.append(inst.outputs())
        return np.concatenate(out)

    a = trace()
    inst.slave.setFMUstate(state)
    b = trace()
    c = None
    if fmu.md.coSimulation.canSerializeFMUstate:
        data = inst.slave.serializeFMUstate(state)
        restored = inst.slave.deSerializeFMUstate(data)
        inst.slave.setFMUstate(restored)
        c = trace()
        inst.slave.freeFMUstate(restored)
    inst.slave.freeFMUstate(state)
    inst.free()
    if not _same(a, b):
        fails.append("get/setFMUstate: the 50 steps after restoring differ from the first run")
    else:
        notes.append("get/set state 50 steps bit for bit")
    if c is None:
        notes.append("serialization not declared: skipped")
    elif not _same(a, c):
        fails.append("serialize/deserialize: the 50 steps after restoring differ")
    else:
        notes.append(f"serialized state ({len(data)} bytes) bit for bit")



def _double_free(fmu: _Fmu, h, notes, fails):
    inst = fmu.instance("sm_double_free")
    inst.initialize()
    lib = ctypes.CDLL(str(fmu.directory / "binaries" / "linux64" / f"{fmu.md.coSimulation.modelIdentifier}.so"))
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance.restype = None
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    lib.fmi2DoStep.restype = ctypes.c_int
    component = inst.slave.component
    lib.fmi2FreeInstance(component)
    lib.fmi2FreeInstance(component)
    inst.freed = True
    st = lib.fmi2DoStep(component, 0.0, h, 1)
    if st != ERROR:
        fails.append(f"fmi2DoStep on a freed instance gave status {st} (want 3)")
    else:
        notes.append("double free harmless")


def _state_machine(fmu: _Fmu):
    h, notes, fails = 1 / 1500, [], []
    sig = fmu.signals

    # 1. doStep before initialisation
    inst = fmu.instance("sm_early_step")
    st = inst.status("doStep", 0.0, h)
    msgs = inst.messages()
    inst.free()
    if st != ERROR or not msgs:
        fails.append(f"doStep before initialisation gave status {st} with {len(msgs)} error messages (want 3 + message)")
    else:
        notes.append("early doStep -> 3")

    # 2. a fixed parameter after initialisation
    fixed = next((v for v in fmu.md.modelVariables if v.causality == "parameter" and v.variability == "fixed"), None)
    if fixed is not None:
        inst = fmu.instance("sm_fixed")
        inst.initialize()
        getter = {"Real": inst.slave.getReal, "Integer": inst.slave.getInteger,
                  "Boolean": inst.slave.getBoolean, "String": inst.slave.getString}[fixed.type]
        setter = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean", "String": "setString"}[fixed.type]
        value = getter([fixed.valueReference])[0]
        st = inst.status(setter, [fixed.valueReference], [value])
        msgs = inst.messages()
        inst.free()
        if st != ERROR or not msgs:
            fails.append(f"setting fixed parameter {fixed.name} after initialisation gave status {st} (want 3 + message)")
        else:
            notes.append(f"fixed {fixed.name} after init -> 3")

    # 3. reset + re-initialise == fresh instance
    fresh = fmu.instance("sm_fresh")
    fresh.initialize()
    f0 = fresh.outputs()
    fresh.step(h, sig)
    f1 = fresh.outputs()
    fresh.free()
    inst = fmu.instance("sm_reset")
    inst.initialize()
    for _ in range(10):
        inst.step(h, sig)
    inst.slave.reset()
    inst.initialize()
    r0 = inst.outputs()
    inst.step(h, sig)
    r1 = inst.outputs()
    inst.free()
    if not (_same(f0, r0) and _same(f1, r1)):
        fails.append("after fmi2Reset the first outputs differ from a fresh instance's: "
                     + _first_diff(fmu, *( (f0, r0) if not _same(f0, r0) else (f1, r1))))
    else:
        notes.append("reset == fresh")

    # 4./5. get/set state and serialize/deserialize, 50 steps bit for bit
    cs = fmu.md.coSimulation
    if not cs.canGetAndSetFMUstate:
        notes.append("FMU state not declared (canGetAndSetFMUstate false): round trips skipped")
    else:
        _state_round_trips(fmu, h, sig, notes, fails)

    # 6. terminate early, then free
    inst = fmu.instance("sm_terminate")
    inst.initialize()
    inst.step(h, sig)
    st = inst.status("terminate")
    inst.free()
    if st > WARNING:
        fails.append(f"fmi2Terminate after one step gave status {st}")
    else:
        notes.append("terminate + free")

    # 7. fmi2FreeInstance twice on the same pointer, through the raw library. Only behind
    # the product's guard: FMI leaves a second free undefined, and another FMU's library
    # may abort the whole process (a container FMU does).
    if not fmu.guarded:
        notes.append("no dynplat guard library: double free not attempted")
    else:
        _double_free(fmu, h, notes, fails)

    # 8. ten instances at once, one parameter value each
    sweep = _sweep_parameter(fmu)
    param, values = sweep if sweep else (None, [None] * 10)
    many = [fmu.instance(f"sm_many{i}") for i in range(10)]
    try:
        for inst, value in zip(many, values):
            inst.initialize({param.name: value} if param else None)
        traces = [[inst.outputs()] for inst in many]
        for _ in range(30):
            for inst, tr in zip(many, traces):
                inst.step(h, sig)
                tr.append(inst.outputs())
    finally:
        for inst in many:
            inst.free()
    traces = [np.concatenate(tr) for tr in traces]
    distinct = len({tr.tobytes() for tr in traces})
    mismatched = [i for i in (0, 4, 9)
                  if not _same(traces[i], np.concatenate(_run(fmu, f"sm_single{i}", 30,
                                                                 parameters={param.name: values[i]} if param else None)))]
    if param is not None and distinct != 10:
        fails.append(f"10 instances with different {param.name}: only {distinct} distinct results")
    elif mismatched:
        fails.append(f"10 instances: instance(s) {mismatched} differ from a single-instance run")
    elif param is None:
        notes.append("10 instances equal to a single run (no Real parameter changes the outputs: "
                     "compared with identical parameters only)")
    else:
        notes.append(f"10 instances ({param.name} = {values[0]:.4g} .. {values[-1]:.4g}) distinct, "
                     f"equal to single runs")
    if fails:
        return False, "; ".join(fails) + (f" (passed: {', '.join(notes)})" if notes else "")
    return True, ", ".join(notes)


def _variable_step(fmu: _Fmu):
    cs = fmu.md.coSimulation
    if not cs.canHandleVariableCommunicationStepSize:
        return True, "canHandleVariableCommunicationStepSize is false: not applicable"
    duration, note = VARIABLE_STEP_DURATION, ""
    ref = _trace(fmu, "vs_ref", duration, VARIABLE_STEPS[-1], fmu.signals)
    if len(ref) and np.all(ref == ref[0]):
        # Nothing moves yet (an estimator waiting for its first quarter cycle): compare longer.
        duration = VARIABLE_STEP_LONG
        note = f" (outputs constant over {VARIABLE_STEP_DURATION} s, so compared over {duration} s)"
    runs = {h: _trace(fmu, f"vs_{round(1 / h)}", duration, h, fmu.signals) for h in VARIABLE_STEPS}
    h_ref, ref_all = VARIABLE_STEPS[-1], runs[VARIABLE_STEPS[-1]]
    names = [v.name for v in fmu.real_out_vars]
    units = [v.unit for v in fmu.real_out_vars]
    kind, rule, tolerance = _step_tolerance(fmu)
    tube = kind == "discrete filter block"
    worst, info, bad, events = (-1.0, ""), (-1.0, ""), [], 0
    for h in VARIABLE_STEPS[:-1]:
        stride = round(h / h_ref)
        ref = ref_all[stride - 1::stride]   # rows are the outputs at t_(k+1)
        got = runs[h]
        m = min(len(ref), len(got))
        if tube and m:
            # Events (a detected zero crossing, a gate opening) fall on the communication grid,
            # so their time legitimately moves by up to one coarse step. Where the reference
            # jumps by more than the tolerance within t -/+ h, the value at t is judged against
            # the tube of the reference's values over that window; elsewhere at the same time.
            padded = np.pad(ref_all, ((stride, stride), (0, 0)), mode="edge")
            windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * stride + 1, axis=0)
            rows = np.arange(m) * stride + stride - 1          # reference rows at the coarse times
            lo, hi = windows[rows].min(axis=-1), windows[rows].max(axis=-1)
            tube_dist = np.maximum(0.0, np.maximum(got[:m] - hi, lo - got[:m]))
        for j, name in enumerate(names):
            exact = np.abs(got[:m, j] - ref[:m, j])
            span = float(np.max(np.abs(ref[:m, j]))) if m else 0.0
            tol = tolerance(units[j], span)
            if tube and m and tol is not None:
                event = (hi[:, j] - lo[:, j]) > tol
                events += int(np.count_nonzero(event & (exact > tol)))
                exact = np.where(event, tube_dist[:, j], exact)
            d = float(np.max(exact)) if m else 0.0
            where = f"{name} at h=1/{round(1 / h)}"
            if tol is None:   # reported, not judged
                rel = d / span if span > 0 else 0.0
                if rel > info[0]:
                    info = (rel, f"{where}: {d:.3g} ({rel:.2g} of its range)")
                continue
            if not math.isfinite(d) or d > tol:
                bad.append(f"{where}: |d| = {d:.3g} > {tol:.3g}")
            ratio = d / tol if tol > 0 else 0.0
            if ratio > worst[0]:
                worst = (ratio, f"{where}: {d:.3g} ({ratio:.2g} of tol)")
    head = f"{kind}: h = 1/750, 1/1500 vs 1/3000 s over {duration} s{note}, {rule}"
    if all(np.all(r == r[0]) for r in runs.values() if len(r)):
        return False, f"{head}; the outputs never move: the comparison proves nothing"
    extra = f"; not judged, largest: {info[1]}" if info[1] else ""
    if tube:
        extra += f"; {events} sample(s) off by more than tol at the same time but inside the +-1 step tube at an event"
    if bad:
        return False, f"{head}; {len(bad)} exceed: " + "; ".join(bad[:5]) + extra
    return True, f"{head}; worst {worst[1] if worst[0] > 0 else 'exactly equal'}{extra}"


def _step_tolerance(fmu: _Fmu):
    """(kind, rule text, tol(unit, range) -> float or None) for the variable-step check."""
    name = fmu.md.modelName
    if name == "Platform":
        return ("plant", f"positions/angles (unit m, rad) |d| <= {PHYSICS_POSITION_ATOL:g} "
                         f"(velocities, accelerations, forces, currents reported only)",
                lambda unit, span: PHYSICS_POSITION_ATOL if unit in ("m", "rad") else None)
    if name == "ControlSum" or not fmu.real_in:
        what = "memoryless block" if fmu.real_in else "analytic source"
        return (what, f"|d| <= {EXACT_RTOL:g} * range + 1e-12",
                lambda unit, span: EXACT_RTOL * span + 1e-12)
    return ("discrete filter block", f"|d| <= {BLOCK_RTOL:g} * range + 1e-9 (filters/reconstruction "
                                     f"redesigned per rate; at events, against the reference within "
                                     f"+-1 coarse step)",
            lambda unit, span: BLOCK_RTOL * span + 1e-9)


def _fmutool_command() -> list[str] | None:
    exe = Path(sys.executable).parent / "fmutool"
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("fmutool")
    return [found] if found else None


def _fmutool(path: Path):
    command = _fmutool_command()
    if command is None:
        return True, "fmutool not installed"
    proc = subprocess.run(command + ["-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    lines = [l.split("|", 1)[-1].strip() for l in text.splitlines() if l.strip()]
    problems = [l for l in lines if l.startswith(("ERROR", "WARNING", "FATAL")) or "error" in l.lower()
                and not l.startswith("No semantic error")]
    compliant = "seems to be compliant" in text and "No semantic error" in text
    version = next((l for l in lines if "version" in l.lower()), "fmutool")
    if proc.returncode != 0 or not compliant or problems:
        return False, f"{version}: rc {proc.returncode}; " + "; ".join(problems[:5] or lines[-3:])
    return True, f"{version}: compliant with FMI-2.0, no semantic error"


def find_checker() -> Path | None:
    """The FMU Compliance Checker: $DYNPLAT_FMU_CHECKER when set, else
    ../shared/importers/bin/fmuCheck.linux64 beside the repository when it is there."""
    configured = os.environ.get(CHECKER_ENV)
    if configured:
        return Path(configured)
    return CHECKER_DEFAULT if CHECKER_DEFAULT.is_file() else None


_CHECKER_LINE = re.compile(r"^\[(FATAL|ERROR|WARNING)\]\[([^\]]*)\]\s*(.*)$", re.M)


def _compliance_checker(path: Path, checker: Path, workdir: Path) -> list[CheckResult]:
    """One summary result, then each error (or fatal) line of the checker's log as a FAIL
    of its own. Warnings are listed in the summary; they do not fail it."""
    from fmpy import read_model_description

    from .fmu.environment import python_environment
    target, name = path.name, "FMU Compliance Checker"
    if not checker.is_file():
        return [CheckResult(target, name, False, f"{checker}: no such file (give --checker PATH or set {CHECKER_ENV})")]
    try:
        experiment = read_model_description(str(path), validate=False).defaultExperiment
        h = float(experiment.stepSize) if experiment and experiment.stepSize else 1 / 1500
    except Exception:
        h = 1 / 1500
    run = workdir / "checker"
    run.mkdir(parents=True, exist_ok=True)
    log = run / "check.log"
    command = [str(checker), "-k", "cs", "-h", repr(h), "-s", repr(CHECKER_STOP_TIME), "-l", "3",
               "-o", str(run / "out.csv"), "-e", str(log), "-t", str(run), str(path)]
    head = f"{checker.name} -k cs -h {h:.6g} -s {CHECKER_STOP_TIME:g} (inputs at their start values)"
    try:
        proc = subprocess.run(command, env={**os.environ, **python_environment()}, capture_output=True, text=True,
                              timeout=CHECKER_TIMEOUT)
    except subprocess.TimeoutExpired:
        return [CheckResult(target, name, False, f"{head}: no result within {CHECKER_TIMEOUT:g} s (killed): the FMU "
                                                 f"hangs in a C host")]
    text = log.read_text(errors="replace") if log.is_file() else proc.stderr
    lines = _CHECKER_LINE.findall(text)
    errors = [f"[{where}] {message}" for level, where, message in lines if level in ("FATAL", "ERROR")]
    warnings = [f"[{where}] {message}" for level, where, message in lines if level == "WARNING"]
    summary = re.search(r"Checker reported:\s*(\d+) Warning\(s\)\s*(\d+) Error\(s\)", text)
    problems = []
    if proc.returncode < 0:
        problems.append(f"the checker's process was killed by {_exit_text(proc.returncode)} running the FMU: "
                        f"a C host loading it crashes the same way")
    elif proc.returncode:
        problems.append(f"exit code {proc.returncode}")
    if summary is None:
        problems.append("no summary in its log: " + (text.strip().splitlines() or ["(empty)"])[-1][:300])
    elif int(summary.group(2)) and not errors:
        problems.append(f"{summary.group(2)} error(s) counted")
    detail = (f"{head}: {len(errors)} error(s), {len(warnings)} warning(s)"
              + (f" ({'; '.join(warnings[:3])})" if warnings else "") + (f"; {'; '.join(problems)}" if problems else ""))
    results = [CheckResult(target, name, not (errors or problems), detail)]
    results += [CheckResult(target, f"{name} error {i}", False, message) for i, message in enumerate(errors, 1)]
    return results


def _exit_text(code: int) -> str:
    if code < 0:
        try:
            return f"signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


# The checks of one FMU, in order. Those that load the binary are not run when the archive
# check or the GUID shows that it cannot be instantiated (each would fail the same way).
_XML_CHECKS = {"archive": _archive, "units and descriptions": _units_descriptions,
               "unit dimensions": _unit_dimensions, "start values": _start_values}
_LOADING_CHECKS = {"GUID": _guid, "start values reported": _start_values_reported,
                   "tunable parameters": _tunable_parameters, "dependencies": _dependencies,
                   "state machine": _state_machine, "variable step": _variable_step}
FMU_CHECKS = ("fmpy validate", *_XML_CHECKS, *_LOADING_CHECKS, "fmutool -check")


def _run_fmu_checks(path: Path, workdir: Path, names, emit) -> None:
    """The named checks of one FMU in FMU_CHECKS order: emit(name) before each, emit(result) after."""
    target, fmu, unreadable, unloadable = path.name, None, None, None
    try:
        for name in (n for n in FMU_CHECKS if n in names):
            emit(name)
            if name == "fmpy validate":
                result = _check(target, name, lambda: _fmpy_validate(path))
            elif name == "fmutool -check":
                result = _check(target, name, lambda: _fmutool(path))
            else:
                if fmu is None and unreadable is None:
                    try:
                        fmu = _Fmu(path, workdir)
                    except Exception as e:
                        unreadable = f"cannot read/extract the FMU: {type(e).__name__}: {e}"
                if unreadable or (unloadable and name in _LOADING_CHECKS):
                    result = CheckResult(target, name, False, unreadable or unloadable)
                else:
                    result = _check(target, name, lambda: {**_XML_CHECKS, **_LOADING_CHECKS}[name](fmu))
                    if not result.passed and name == "archive":
                        unloadable = "not run: the FMU cannot be instantiated (see the archive check)"
                    elif not result.passed and name == "GUID" and result.detail.startswith("GUID in modelDescription"):
                        unloadable = "not run: fmi2Instantiate refuses the modelDescription's GUID (see the GUID check)"
            emit(result)
    finally:
        if fmu is not None:
            fmu.free_all()


def _read_events(path: Path) -> tuple[list[CheckResult], str | None]:
    """The child's results so far and the check it began last."""
    results, begun = [], None
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                event = json.loads(line)
            except ValueError:
                continue   # a line cut short by the crash
            if "begin" in event:
                begun = event["begin"]
            else:
                results.append(CheckResult(**event["result"]))
    return results, begun


def _fmu_checks(path: Path, workdir: Path, isolate: bool = True, checks=FMU_CHECKS) -> list[CheckResult]:
    """The checks (names in FMU_CHECKS) of one FMU; with isolate, in child processes (see the
    module's docstring)."""
    results: list[CheckResult] = []
    if not isolate:
        _run_fmu_checks(path, workdir, checks, lambda e: results.append(e) if isinstance(e, CheckResult) else None)
        return results
    remaining, attempt = [n for n in FMU_CHECKS if n in checks], 0
    while remaining:
        attempt += 1
        run = workdir / f"child{attempt}"
        run.mkdir(parents=True)
        events = run / "events.jsonl"
        with open(run / "stderr.txt", "w") as stderr:
            proc = subprocess.Popen([sys.executable, "-m", __name__, "--child", str(path.resolve()), str(run),
                                     str(events), *remaining], stdout=subprocess.DEVNULL, stderr=stderr)
            code, hung, current, since = None, False, None, time.monotonic()
            while code is None:
                try:
                    code = proc.wait(timeout=0.5)
                except subprocess.TimeoutExpired:
                    begun = _read_events(events)[1]
                    if begun != current:
                        current, since = begun, time.monotonic()
                    elif time.monotonic() - since > CHECK_TIMEOUT:
                        proc.kill()
                        code, hung = proc.wait(), True
        done, begun = _read_events(events)
        results += done
        finished = {r.check for r in done}
        remaining = [n for n in remaining if n not in finished]
        if code == 0:
            break
        culprit = begun if begun in remaining else (remaining[0] if remaining and not done else None)
        if culprit is None:
            results.append(CheckResult(path.name, "process exit", False,
                                       f"the checking process ended with {_exit_text(code)} after its checks had "
                                       f"finished: the FMU crashes a host when the process exits"))
        elif hung:
            results.append(CheckResult(path.name, culprit, False,
                                       f"no result within {CHECK_TIMEOUT:g} s: the FMU hangs the host in this check "
                                       f"(the process was killed; the checks after it ran in a new one)"))
        else:
            results.append(CheckResult(path.name, culprit, False,
                                       f"the FMU crashed the process ({_exit_text(code)}) in this check: a host "
                                       f"making the same calls crashes too (the checks after it ran in a new process)"))
        if culprit is not None:
            remaining.remove(culprit)
    order = {name: i for i, name in enumerate(FMU_CHECKS)}
    return sorted(results, key=lambda r: order.get(r.check, len(order)))


def _child(argv: list[str]) -> None:
    """`python -m dynplat_fmu.compliance --child FMU WORKDIR EVENTS CHECK...`: run the checks,
    one JSON line per event in EVENTS, flushed, so the parent knows where a crash happened."""
    faulthandler.enable()   # a crash leaves the Python stack in the child's stderr
    path, run, events, names = Path(argv[0]), Path(argv[1]), Path(argv[2]), argv[3:]
    with open(events, "a") as out:
        def emit(event):
            out.write(json.dumps({"begin": event} if isinstance(event, str) else {"result": asdict(event)}) + "\n")
            out.flush()
        _run_fmu_checks(path, run, names, emit)


# ----------------------------------------------------------------------------- SSP checks
def _ssp_checks(path: Path) -> list[CheckResult]:
    from .ssp.reader import read_ssp, validate_ssp
    target = path.name

    def schema():
        problems = validate_ssp(path)
        return not problems, f"({len(problems)} problems)" + (": " + "; ".join(problems[:5]) if problems else "")

    def load():
        with read_ssp(path) as loaded:
            comps = loaded.system.components
            missing = [c.name for c in comps if not loaded.fmu_path(c).is_file()]
            if missing:
                return False, f"FMUs missing for {', '.join(missing)}"
            return True, f"{len(comps)} components, all FMUs present"

    return [_check(target, "SSP 1.0 schemas", schema), _check(target, "read_ssp", load)]


# ----------------------------------------------------------------------------- API
def validate_paths(paths: list[Path], checker: Path | None = None, isolate: bool = True,
                   checks=FMU_CHECKS) -> list[CheckResult]:
    """Every check on each .fmu file and .ssp archive (a folder with SystemStructure.ssd counts
    as SSP); the FMU Compliance Checker on each FMU when checker is given. checks: the FMU
    checks to run (names in FMU_CHECKS); isolate=False runs them in this process (for tests
    that change the module's tolerances)."""
    results: list[CheckResult] = []
    with tempfile.TemporaryDirectory(prefix="dynplat_validate_") as tmp:
        work = Path(tmp)
        try:
            for i, p in enumerate(paths):
                p = Path(p)
                if not p.exists():
                    results.append(CheckResult(p.name, "exists", False, f"{p}: no such file"))
                elif p.suffix.lower() == ".fmu":
                    results += _fmu_checks(p, work / str(i), isolate, checks)
                    if checker is not None:
                        results += _compliance_checker(p, checker, work / str(i))
                elif p.suffix.lower() in (".ssp", ".ssd") or p.is_dir():
                    results += _ssp_checks(p)
                else:
                    results.append(CheckResult(p.name, "type", False, f"{p}: neither an .fmu nor an .ssp"))
        finally:
            from .fmu.host_callbacks import restore_console_logger
            restore_console_logger()
    return results


def _xml_text(text: str) -> str:
    """text without the control characters XML 1.0 cannot carry."""
    return re.sub(r"[\x00-\x08\x0b\x0c\x0e-\x1f]", "?", text)


def write_junit(results: list[CheckResult], path: Path) -> None:
    """JUnit XML as CI servers read it: one testsuite per FMU/SSP, one testcase per check, a
    failure element (message = the detail) for each FAIL, the detail of a PASS in system-out."""
    suites = ET.Element("testsuites", name="dynplat validate", tests=str(len(results)),
                        failures=str(sum(not r.passed for r in results)), errors="0")
    for target in dict.fromkeys(r.target for r in results):
        mine = [r for r in results if r.target == target]
        suite = ET.SubElement(suites, "testsuite", name=target, tests=str(len(mine)),
                              failures=str(sum(not r.passed for r in mine)), errors="0", skipped="0")
        for r in mine:
            case = ET.SubElement(suite, "testcase", classname=f"dynplat validate.{target}", name=r.check)
            if r.passed:
                ET.SubElement(case, "system-out").text = _xml_text(r.detail)
            else:
                failure = ET.SubElement(case, "failure", message=_xml_text(r.detail), type="FAIL")
                failure.text = _xml_text(r.detail)
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    ET.ElementTree(suites).write(partial, encoding="utf-8", xml_declaration=True)
    partial.replace(path)


def main(paths: list[str], as_json: bool, checker: Path | str | None = "auto", junit: Path | None = None) -> int:
    """Print the results (lines or JSON), write JUnit XML to junit when given; 0 when all pass.
    checker: the Compliance Checker's path, "auto" for find_checker(), None not to run it."""
    found = find_checker() if checker == "auto" else Path(checker) if checker is not None else None
    results = validate_paths([Path(p) for p in paths], checker=found)
    if checker == "auto" and found is None and any(Path(p).suffix.lower() == ".fmu" and Path(p).is_file()
                                                   for p in paths):
        results.append(CheckResult("dynplat validate", "FMU Compliance Checker", True,
                                   f"not run: not found (give --checker PATH, set {CHECKER_ENV}, or place it at "
                                   f"{CHECKER_DEFAULT})"))
    if junit is not None:
        write_junit(results, junit)
    if as_json:
        print(json.dumps([asdict(r) for r in results], indent=2))
    else:
        for r in results:
            print(f"{'PASS' if r.passed else 'FAIL'}  {r.target}  {r.check}  {r.detail}")
    return 0 if results and all(r.passed for r in results) else 1


if __name__ == "__main__" and sys.argv[1:2] == ["--child"]:
    _child(sys.argv[2:])
