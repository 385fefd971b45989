"""A host for FMUs through fmpy's FMI 2.0 C API that records log messages per instance."""
from __future__ import annotations

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackLoggerTYPE

from dynplat_fmu.fmu.host_callbacks import callback_functions

OK, WARNING, DISCARD, ERROR, FATAL = range(5)


class LogRecorder:
    """One ctypes logger for all instances, told apart by componentEnvironment.

    fmpy's C proxy (which printf-formats the message like a real host) keeps a
    single global Python logger, so per-instance loggers are not possible.
    """

    def __init__(self):
        self.records: list[tuple[int | None, str, int, str | None, str]] = []
        self.callback = fmi2CallbackLoggerTYPE(self._log)

    def _log(self, env, instance, status, category, message):
        self.records.append(
            (env, instance.decode(), status, category.decode() if category else None, message.decode())
        )


class Host:
    """One fmpy instance with its own componentEnvironment; collects its messages."""

    _next_env = 1000

    def __init__(self, probe, recorder, name="probe", logging_on=True):
        directory, md = probe[:2]
        model_identifier = md.coSimulation.modelIdentifier
        Host._next_env += 1
        self.env = Host._next_env
        self.recorder = recorder
        self.callbacks = callback_functions(recorder.callback, self.env)
        self.library = directory / "binaries" / "linux64" / f"{model_identifier}.so"
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(directory), modelIdentifier=model_identifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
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
            self.fmu.fmi2FreeInstance(self.fmu.component)  # keeps the library loaded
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
