"""The FMU under test: extracted once, instances hosted in this process (fmu/instance.py) with a
log recorder that tells each instance's messages apart, and the runs the checks share."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy import read_model_description
from lxml import etree

from ..fmu import host, unzip
from ..fmu import input_sampling as sampling
from ..fmu.instance import Instance
from .signals import Signals

RECORDER = host.LogRecorder()   # every instance's messages, by componentEnvironment


class Fmu:
    """An extracted FMU with what the checks need from its modelDescription.

    Parameters
    ----------
    path : Path
        The FMU file.
    workdir : Path
        Where it is extracted.
    """

    def __init__(self, path: Path, workdir: Path):
        self.path = path
        unzip.check_file(path)   # the "zip" check reports it; nothing is read from a refused archive
        self.md = read_model_description(str(path), validate=False)  # `fmpy validate` reports
        self.directory = Path(unzip.extract(path, workdir / path.stem))
        self.xml = etree.parse(str(self.directory / "modelDescription.xml"))
        self.variables = {v.name: v for v in self.md.modelVariables}
        mv = self.md.modelVariables
        self.real_in = [v for v in mv if v.causality == "input" and v.type == "Real"]
        outs = [v for v in mv if v.causality == "output"]
        self.real_out_vars = [v for v in outs if v.type == "Real"]
        self.real_out = [v.valueReference for v in self.real_out_vars]
        self.int_out = [v.valueReference for v in outs if v.type in ("Integer", "Enumeration")]
        self.bool_out = [v.valueReference for v in outs if v.type == "Boolean"]
        binaries = self.directory / "binaries" / "linux64"
        self.guarded = (binaries / f"{self.md.coSimulation.modelIdentifier}_pythonfmu.so").is_file()
        self.sampling_end = sampling.read(self.xml) == sampling.END
        self.signals = Signals(self.real_in, self.sampling_end)
        self._instances: list[Instance] = []

    def instance(self, name: str, guid: str | None = None) -> Instance:
        """A new instance, its messages in RECORDER; free_all frees it.

        Parameters
        ----------
        name : str
            The instance name.
        guid : str, optional
            The GUID passed to fmi2Instantiate (default: the model description's).
        """
        inst = Instance.opened(self.directory, self.md, name, RECORDER, guid=guid, end_sampled=self.sampling_end)
        self._instances.append(inst)
        return inst

    def free_all(self):
        """Free every instance `instance` made, also after a check that failed half-way."""
        for inst in self._instances:
            try:
                inst.free()
            except Exception:
                pass
        self._instances.clear()

    def type_units(self) -> dict[str, str | None]:
        """TypeDefinitions: Real type name -> its unit."""
        return {t.get("name"): t.find("Real").get("unit") for t in self.xml.findall("TypeDefinitions/SimpleType")
                if t.find("Real") is not None}


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit.

    Parameters
    ----------
    a, b : np.ndarray
        The arrays.
    """
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def trace(fmu: Fmu, name, duration, h, inputs) -> np.ndarray:
    """Real outputs after each step t_k = k h over duration (s), from a fresh instance.

    Parameters
    ----------
    fmu : Fmu
        The FMU.
    name : str
        The instance name.
    duration : float
        The span, s.
    h : float
        The step, s.
    inputs : callable or None
        The inputs for each step (Instance.step).
    """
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
