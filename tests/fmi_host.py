"""The tests' handle on one FMU instance (dynplat_fmu.fmu.host underneath) and its log messages."""
from __future__ import annotations

from fmpy.fmi1 import FMICallException

from dynplat_fmu.fmu import host as fmu_host
from dynplat_fmu.fmu.host import ERROR, FATAL, OK, WARNING, LogRecorder  # noqa: F401 - the tests' names

__all__ = ["ERROR", "FATAL", "OK", "WARNING", "Host", "LogRecorder", "start", "vr"]


class Host:
    """One instance with its own componentEnvironment in `recorder`; collects its messages."""

    def __init__(self, probe, recorder: LogRecorder, name="probe", logging_on=True):
        directory, md = probe[:2]
        self.recorder = recorder
        self.env, self.callbacks = recorder.callbacks()
        self.fmu = fmu_host.open_instance(directory, md, name, self.callbacks, logging_on=logging_on)
        self.freed = False

    @property
    def messages(self) -> list[tuple[int, str | None, str]]:
        return [(s, c, m) for env, _, s, c, m in self.recorder.records if env == self.env]

    def clear(self):
        self.recorder.records[:] = [r for r in self.recorder.records if r[0] != self.env]

    def status(self, method: str, *args) -> int:
        """Call an fmpy method and return the FMI status (OK/warning cannot be told apart)."""
        try:
            getattr(self.fmu, method)(*args)
        except FMICallException as exc:
            return exc.status
        return OK

    def initialize(self):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, *vrs) -> list[float]:
        return self.fmu.getReal(list(vrs))

    def free(self):
        if not self.freed:
            fmu_host.free_instance(self.fmu)
            self.freed = True


def vr(host, *names):
    index = {v.name: v.valueReference for v in host.model_description.modelVariables}
    return [index[n] for n in names]


def start(host, reals=None, integers=None, booleans=None):
    """setupExperiment, parameters, initialisation."""
    host.fmu.setupExperiment(startTime=0.0)
    for setter, values in ((host.fmu.setReal, reals), (host.fmu.setInteger, integers),
                           (host.fmu.setBoolean, booleans)):
        if values:
            setter(vr(host, *values), list(values.values()))
    host.fmu.enterInitializationMode()
    host.fmu.exitInitializationMode()
