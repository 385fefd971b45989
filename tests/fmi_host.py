"""The tests' handle on one FMU instance (dynplat_fmu.fmu.instance) and its log messages."""
from __future__ import annotations

from dynplat_fmu.fmu.host import ERROR, FATAL, OK, WARNING, LogRecorder  # noqa: F401 - the tests' names
from dynplat_fmu.fmu.instance import Instance

__all__ = ["ERROR", "FATAL", "OK", "WARNING", "Instance", "LogRecorder", "instance_of", "start", "vr"]


def instance_of(probe, recorder: LogRecorder, name="probe", logging_on=True) -> Instance:
    """The product's one instance class (fmu/instance.py) on the extracted FMU `probe`
    (directory, model description, ...), with its own componentEnvironment in `recorder`."""
    directory, md = probe[:2]
    return Instance.opened(directory, md, name, recorder, logging_on=logging_on)


def vr(host, *names):
    index = {v.name: v.valueReference for v in host.md.modelVariables}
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
