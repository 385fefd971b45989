"""Tests of the C guard library placed in front of pythonfmu's binary.

A tiny probe FMU is built with pythonfmu, its binary is replaced by the guard
(pythonfmu's library moves beside it as Probe_pythonfmu.so), and it is driven
with fmpy through the real FMI C API.
"""

from __future__ import annotations

import ctypes
import gc
import math
import re
import shutil
import subprocess
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from dynplat_fmu.fmu import guard_build
from dynplat_fmu.fmu.guard_build import PYTHONFMU_BINARY, compile_guard, find_c_compiler

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler to build the guard library")

from fmi_host import ERROR, FATAL, OK, WARNING, Instance, instance_of
VR_U, VR_Y, VR_GAIN = 0, 1, 2

PROBE = textwrap.dedent(
    '''
    import math

    from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
    from pythonfmu.fmi2slave import Fmi2Slave
    from pythonfmu.variables import Real


    class Probe(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self._u = 1.0
            self.y = 0.0
            self.gain = 2.0
            self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=1.0, getter=lambda: self._u, setter=self._set_u))
            self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))
            self.register_variable(Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
            self.log(f"constructed {self.instance_name}")
            if self.instance_name == "bad_constructor":
                self.log("instance name bad_constructor is not allowed", Fmi2Status.error)

        def _set_u(self, value):
            if not math.isfinite(value):
                # Rejects without raising: the guard turns the logged error into fmi2Error.
                self.log(f"u = {value} rejected: input must be finite", Fmi2Status.error)
                return
            self._u = value

        def exit_initialization_mode(self):
            if not self.gain > 0:
                self.log(f"gain = {self.gain} is impossible: must be > 0", Fmi2Status.error)

        def do_step(self, current_time, step_size):
            self.log(f"step at t = {current_time}")
            if self._u > 100:
                self.log(f"u = {self._u} exceeds 100, giving up", Fmi2Status.error)
                raise ValueError("u > 100")
            if self._u < -100:
                raise RuntimeError("genuine crash")  # nothing logged first
            if self._u == 42:
                # printf conversions must reach the host verbatim, not be interpreted
                self.log("load = 100% of %s %d %n", Fmi2Status.warning)
            self.y = self.gain * self._u
            return True
    '''
)


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    """The probe FMU with the guard installed, extracted; yields (directory, model description)."""
    root = tmp_path_factory.mktemp("guard")
    script = root / "probe.py"
    script.write_text(PROBE)
    from pythonfmu.builder import FmuBuilder

    fmu = Path(FmuBuilder.build_FMU(script, dest=root, canGetAndSetFMUstate=True, canSerializeFMUstate=True))
    guard_so = compile_guard(root / "Probe.so", "Probe_pythonfmu.so", read_model_description(fmu).guid)

    guarded = root / "ProbeGuarded.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(guarded, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if item.filename == "binaries/linux64/Probe.so":
                # PYTHONFMU_BINARY must be exactly what pythonfmu puts into its FMUs.
                assert src.read(item) == PYTHONFMU_BINARY.read_bytes()
                continue
            dst.writestr(item, src.read(item))
        dst.write(guard_so, "binaries/linux64/Probe.so")
        dst.write(PYTHONFMU_BINARY, "binaries/linux64/Probe_pythonfmu.so")

    directory = Path(extract(guarded, unzipdir=root / "unzipped"))
    return directory, read_model_description(guarded)


@pytest.fixture
def host(probe, recorder):
    hosts = []

    def make(**kwargs) -> Instance:
        hosts.append(instance_of(probe, recorder, **kwargs))
        return hosts[-1]

    yield make
    for h in hosts:
        h.free()
    gc.collect()  # a use-after-free in pythonfmu would show up here


def raw_library(probe) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(probe[0] / "binaries" / "linux64" / "Probe.so"))
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance.restype = None
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    lib.fmi2DoStep.restype = ctypes.c_int
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                                ctypes.POINTER(ctypes.c_double)]
    lib.fmi2GetReal.restype = ctypes.c_int
    return lib


# --------------------------------------------------------------------------- the library itself


def test_exports_exactly_the_fmi2_api(probe):
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) not available")
    library = probe[0] / "binaries" / "linux64" / "Probe.so"
    out = subprocess.run([nm, "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True)
    exported = {line.split()[-1] for line in out.stdout.splitlines() if line.strip()}
    expected = {
        "fmi2" + name
        for name in (
            "GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment "
            "EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean "
            "GetString SetReal SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate "
            "SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate GetDirectionalDerivative "
            "SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus GetRealStatus "
            "GetIntegerStatus GetBooleanStatus GetStringStatus"
        ).split()
    }
    # plus the product's own calls: a slave shares its Real store, a master steps in one call
    # (its arguments one by one, or in one struct)
    assert exported == expected | {"dynplat_guard_share", "dynplat_guard_step", "dynplat_guard_step_packed"}


def test_compile_guard_reports_compiler_failure(tmp_path, monkeypatch):
    (tmp_path / "broken.c").write_text("this is not C;\n")
    monkeypatch.setattr(guard_build, "GUARD_SOURCE", tmp_path)
    with pytest.raises(RuntimeError) as info:
        compile_guard(tmp_path / "x.so", "X_pythonfmu.so", "x")
    compiler = Path(find_c_compiler()[0]).name
    assert compiler in str(info.value) and "error" in str(info.value)


def test_compile_guard_without_compiler(tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(RuntimeError, match="no C compiler"):
        compile_guard(tmp_path / "x.so", "X_pythonfmu.so", "x")


def test_compile_guard_rejects_path_as_inner_name(tmp_path):
    with pytest.raises(ValueError):
        compile_guard(tmp_path / "x.so", "../evil.so", "x")


# --------------------------------------------------------------------------- behaviour


def test_nan_input_gives_error_and_keeps_previous_value(host):
    h = host()
    h.initialize()
    h.fmu.setReal([VR_U], [3.0])
    h.clear()

    for bad in (math.nan, math.inf):
        assert h.status("setReal", [VR_U], [bad]) == ERROR
        errors = [m for s, _, m in h.messages if s == ERROR]
        assert errors and errors[-1].startswith("u = ") and "rejected" in errors[-1]
        assert h.get(VR_U) == [3.0]

    assert h.status("setReal", [VR_U], [4.0]) == OK
    assert h.status("doStep", 0.0, 0.1) == OK
    assert h.get(VR_U, VR_Y) == [4.0, 8.0]


def test_impossible_parameter_fails_initialisation(host):
    h = host()
    h.fmu.setupExperiment(startTime=0.0)
    h.fmu.enterInitializationMode()
    h.fmu.setReal([VR_GAIN], [-1.0])
    assert h.status("exitInitializationMode") == ERROR
    assert (ERROR, "logStatusError", "gain = -1.0 is impossible: must be > 0") in h.messages


def test_error_logged_in_constructor_fails_instantiate(probe, recorder):
    with pytest.raises(Exception, match="fmi2Instantiate returned NULL"):
        instance_of(probe, recorder, name="bad_constructor")
    assert any(
        status == ERROR and "bad_constructor is not allowed" in message
        for _, name, status, _, message in recorder.records
        if name == "bad_constructor"
    )


def test_raise_after_logged_error_is_error_and_recoverable(host):
    h = host()
    h.initialize()
    h.fmu.setReal([VR_U], [5.0])
    state = h.fmu.getFMUstate()
    h.fmu.setReal([VR_U], [200.0])
    h.clear()

    assert h.status("doStep", 0.0, 0.1) == ERROR
    assert (ERROR, "logStatusError", "u = 200.0 exceeds 100, giving up") in h.messages
    assert not any("unknown error" in m or "Fatal py exception" in m for _, _, m in h.messages)
    assert all(s < FATAL for s, _, _ in h.messages)

    # pythonfmu has torn the Python object down; the guard refuses instead of touching it ...
    assert h.status("getReal", [VR_U]) == ERROR
    assert "unusable" in h.messages[-1][2]
    # ... and the FMI 2.0 recovery path after fmi2Error works.
    assert h.status("setFMUstate", state) == OK
    assert h.get(VR_U) == [5.0]
    assert h.status("doStep", 0.1, 0.1) == OK
    assert h.get(VR_Y) == [10.0]
    h.fmu.freeFMUstate(state)


def test_genuine_exception_stays_fatal(host):
    h = host()
    h.initialize()
    h.fmu.setReal([VR_U], [-200.0])
    h.clear()
    assert h.status("doStep", 0.0, 0.1) == FATAL
    assert any(s == FATAL and "Fatal py exception" in m for s, _, m in h.messages)
    # Freeing this instance in pythonfmu itself would be a use-after-free (segfault);
    # the fixture frees it and runs the garbage collector.


def test_reset_after_error_gives_a_fresh_instance(host):
    h = host()
    h.initialize()
    h.fmu.setReal([VR_U], [200.0])
    assert h.status("doStep", 0.0, 0.1) == ERROR
    assert h.status("reset") == OK
    h.fmu.setupExperiment(startTime=0.0)
    h.fmu.enterInitializationMode()  # FMI 2.0 allows no get in Instantiated
    assert h.get(VR_U, VR_Y) == [1.0, 0.0]
    h.fmu.exitInitializationMode()
    assert h.status("doStep", 0.0, 0.1) == OK


def test_logging_off_forwards_only_non_ok_messages(host):
    h = host(logging_on=False)
    h.initialize()
    assert h.status("doStep", 0.0, 0.1) == OK
    assert h.status("setReal", [VR_U], [math.nan]) == ERROR
    assert [s for s, _, _ in h.messages] == [ERROR]

    h.fmu.setDebugLogging(True, [])
    h.fmu.doStep(0.1, 0.1)
    assert (OK, "logAll", "step at t = 0.1") in h.messages

    h.fmu.setDebugLogging(True, ["logStatusError"])  # category filter applies to OK messages
    h.fmu.doStep(0.2, 0.1)
    assert not any("t = 0.2" in m for _, _, m in h.messages)

    h.fmu.setDebugLogging(False, [])
    h.clear()
    h.fmu.doStep(0.3, 0.1)
    assert h.messages == []


def test_constructor_messages_arrive_during_instantiate(probe, recorder):
    h = instance_of(probe, recorder, name="early", logging_on=True)
    try:
        assert h.messages == [(OK, "logAll", "constructed early")]
    finally:
        h.free()


def test_printf_conversions_in_messages_reach_host_verbatim(host):
    h = host()
    h.initialize()
    h.fmu.setReal([VR_U], [42.0])
    h.clear()
    assert h.status("doStep", 0.0, 0.1) == OK
    assert (WARNING, "logStatusWarning", "load = 100% of %s %d %n") in h.messages


def test_free_instance_twice_and_unknown_pointers(probe, host):
    h = host()
    h.initialize()
    lib = raw_library(probe)
    component = h.fmu.component
    lib.fmi2FreeInstance(component)
    lib.fmi2FreeInstance(component)
    h.freed = True
    assert lib.fmi2DoStep(component, 0.0, 0.1, 1) == ERROR
    lib.fmi2FreeInstance(None)
    lib.fmi2FreeInstance(0x1234)
    value = ctypes.c_double()
    assert lib.fmi2GetReal(0x1234, (ctypes.c_uint * 1)(0), 1, ctypes.byref(value)) == ERROR


def test_fmpy_free_instance_twice(probe, recorder):
    h = instance_of(probe, recorder)
    h.fmu.freeInstance()  # fmi2FreeInstance + dlclose
    h.fmu.freeInstance()  # again, through the now stale function pointer


def test_fmu_state_get_set_serialize_roundtrip(host):
    h = host()
    h.initialize()
    h.fmu.setReal([VR_U], [3.0])
    h.fmu.doStep(0.0, 0.1)
    state = h.fmu.getFMUstate()
    h.fmu.setReal([VR_U], [5.0])
    h.fmu.doStep(0.1, 0.1)
    assert h.get(VR_U, VR_Y) == [5.0, 10.0]

    h.fmu.setFMUstate(state)
    assert h.get(VR_U, VR_Y) == [3.0, 6.0]

    serialized = h.fmu.serializeFMUstate(state)
    assert b'"u": 3.0' in bytes(serialized)
    restored = h.fmu.deSerializeFMUstate(serialized)
    h.fmu.setReal([VR_U], [7.0])
    h.fmu.setFMUstate(restored)
    assert h.get(VR_U, VR_Y) == [3.0, 6.0]
    h.fmu.freeFMUstate(state)
    h.fmu.freeFMUstate(restored)


def test_five_instances_are_independent(host):
    hosts = [host(name=f"probe{i}") for i in range(5)]
    for i, h in enumerate(hosts):
        h.initialize()
        h.fmu.setReal([VR_U], [float(i)])
    assert hosts[2].status("setReal", [VR_U], [math.nan]) == ERROR
    for h in hosts:
        assert h.status("doStep", 0.0, 0.1) == OK
    for i, h in enumerate(hosts):
        assert h.get(VR_U, VR_Y) == [float(i), 2.0 * i]
        names = {name for env, name, *_ in h.log.records if env == h.env}
        assert names == {f"probe{i}"}
        assert any(s == ERROR for s, _, _ in h.messages) == (i == 2)


@pytest.mark.parametrize("path", ["packed", "three calls"])
def test_the_fused_step_makes_the_three_calls_and_names_the_failed_one(host, path):
    """The master's one step call (step_calls.StepCalls.fused_step): set u, doStep(t, h) with
    the t and h the caller's doubles hold at the call, get y; a refused set, a refused step and
    a fresh value each report which of the three calls failed. "packed" is the guard's one C
    call with one pointer (dynplat_guard_step_packed), "three calls" StepCalls' own three calls
    for an FMU without the guard (here made into the guard's fmi2SetReal, fmi2DoStep and
    fmi2GetReal): the same contract, guard/step.c's."""
    from dynplat_fmu.fmu.step_calls import StepCalls

    h = host()
    h.initialize()
    t, step = ctypes.c_double(), ctypes.c_double(0.1)
    calls = StepCalls(h.fmu, [VR_U], [VR_Y], t, step)
    assert len(calls.fused_args) == 1   # the packed call, not the eleven arguments or three calls
    fused_step, arguments = ((calls.fused_step, calls.fused_args) if path == "packed" else (calls.three_calls, ()))
    for k, u in enumerate((3.0, -1.5, 7.25)):
        calls.in_values[0], t.value = u, 0.1 * k
        assert fused_step(*arguments) == OK and calls.failed_call.value == -1
        assert calls.out_view.tolist() == [2.0 * u]    # gain 2
    assert [m for _, _, m in h.messages if m.startswith("step at")][-1] == "step at t = 0.2"
    calls.in_values[0] = math.nan
    assert fused_step(*arguments) == ERROR and calls.failed_call.value == 0
    calls.in_values[0], t.value = 101.0, 0.3          # the probe gives up above 100
    assert fused_step(*arguments) == ERROR and calls.failed_call.value == 1


def _guard_units_in_header_order() -> list[str]:
    """The guard's C units as guard.h lists them, callers first."""
    header = (guard_build.GUARD_SOURCE / "guard.h").read_text()
    return re.findall(r"^ \*   (\w+\.c) ", header, re.MULTILINE)


def test_the_guards_c_units_call_one_way(tmp_path):
    """Each unit of the guard, compiled alone, refers only to symbols defined by units that
    guard.h lists below it (nm's undefined against defined symbols): no circle between them,
    and the header's list is every unit."""
    units = _guard_units_in_header_order()
    assert sorted(units) == sorted(p.name for p in guard_build.GUARD_SOURCE.glob("*.c"))
    compiler = guard_build.find_c_compiler()
    defined, undefined = {}, {}
    for unit in units:
        obj = tmp_path / (unit + ".o")
        subprocess.run([*compiler, *guard_build._FLAGS, "-c", '-DGUARD_INNER_LIBRARY="x.so"', '-DGUARD_MODEL_GUID="g"',
                        f"-I{guard_build.FMI2_HEADERS}", f"-I{guard_build.GUARD_SOURCE}", f"-I{guard_build.PYTHON_HEADERS}",
                        "-o", str(obj), str(guard_build.GUARD_SOURCE / unit)], check=True, capture_output=True)
        symbols = subprocess.run(["nm", str(obj)], check=True, capture_output=True, text=True).stdout.split("\n")
        rows = [line.split() for line in symbols if line.strip()]
        defined[unit] = {r[-1] for r in rows if len(r) == 3 and r[1] in "TDBRV"}
        undefined[unit] = {r[-1] for r in rows if len(r) == 2 and r[0] == "U"}
    for i, unit in enumerate(units):
        for other in units[:i + 1]:   # itself and the units above it
            if other != unit:
                upward = undefined[unit] & defined[other]
                assert not upward, f"{unit} calls {sorted(upward)} of {other}, which guard.h lists above it"
