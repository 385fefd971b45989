"""A whole system as one FMU: fmpy's container FMU over the product's FMUs.

`fmpy simulate fmus/DynamicPlatformSystem.fmu` then runs the closed loop. The container
steps its components in parallel on the values of the previous step (Jacobi) at a fixed
internal step of 1/1500 s; every parameter the scenario binds is a container parameter
(named Instance.variable, start = the scenario's value), every Real output of every
component a container output.

Differences from the product's master in Jacobi mode, measured on fig10: the container
does not propagate initial values, so over the first step every input is 0 (the Platform
misses the base's initial velocity: a constant offset of y_dot(0) h = 4e-5 m and
(a/R) phi_dot(0) h = 1.7e-4 rad); otherwise the two agree (tests/interop/test_container.py).

fmpy 0.3.32 writes the connections' type as "Real" where its runtime expects "Float64";
`_fix_connection_types` rewrites the written container.json (the variables already use
"Float64"). Value reference 0 is the independent variable and value reference k + 1 is
variable mapping k. With the parameters listed before the outputs the runtime read the
outputs shifted (measured); with the outputs first both read back right, which the test
checks by reading parameters and outputs back.
"""
from __future__ import annotations

import json
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

from ..ssp.model import System

CONTAINER_NAME = "DynamicPlatformSystem"


def _start_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def build_container(system: System, fmu_dir: Path, dest: Path) -> Path:
    """Write the container FMU of `system` (FMUs taken from fmu_dir) to `dest`."""
    components, variables = {}, {}
    for c in system.components:
        path = Path(fmu_dir) / Path(c.source).name
        md = read_model_description(str(path))
        components[c.name] = Component(name=c.name, filename=path, modelDescription=md)
        variables[c.name] = {v.name: v for v in md.modelVariables}
    connections = []
    for c in system.connections:
        if c.transformation is not None:
            raise ValueError(f"the container FMU cannot apply the transformation on {c.end_element}.{c.end_connector}")
        connections.append(Connection(components[c.start_element], [variables[c.start_element][c.start_connector]],
                                      components[c.end_element], [variables[c.end_element][c.end_connector]]))
    mappings = {}
    for c in system.components:
        for name, v in variables[c.name].items():
            if v.causality == "output" and v.type == "Real":
                container_variable = ModelVariable(type="Real", variability="continuous", causality="output",
                                                   initial="calculated", name=f"{c.name}.{name}",
                                                   description=v.description, unit=v.unit)
                mappings[container_variable] = [(components[c.name], v)]
    for c in system.components:
        for p in c.parameters:
            v = variables[c.name][p.name]
            if v.type == "String":
                continue  # the container runtime maps numbers and Booleans only
            container_variable = ModelVariable(type=v.type, variability="fixed", causality="parameter",
                                               name=f"{c.name}.{p.name}", start=_start_text(p.value),
                                               description=v.description, unit=v.unit)
            mappings[container_variable] = [(components[c.name], v)]
    units = {u.name: u for c in components.values() for u in c.modelDescription.unitDefinitions}
    # The container runtime maps value reference k + 1 to variable mapping k: value
    # reference 0 is the independent variable, as in fmpy's own container examples.
    time = ModelVariable(type="Real", variability="continuous", causality="independent", name="time",
                         description="simulation time", unit="s")
    outputs = [v for v in mappings if v.causality == "output"]
    md = ModelDescription(fmiVersion="2.0", modelName=CONTAINER_NAME, instantiationToken="",
                          description=system.description, unitDefinitions=list(units.values()),
                          defaultExperiment=DefaultExperiment(startTime=repr(system.start_time),
                                                              stopTime=repr(system.stop_time),
                                                              stepSize=repr(system.step_size)),
                          coSimulation=CoSimulation(fixedInternalStepSize=system.step_size),
                          modelVariables=[time, *mappings],
                          outputs=[Unknown(variable=v) for v in outputs],
                          initialUnknowns=[Unknown(variable=v) for v in outputs])
    configuration = Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                                  connections=connections, variableMappings=mappings)
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="dynplat_container_") as tmp:
        create_container_fmu(configuration, Path(tmp), dest)
    _fix_connection_types(dest)
    return dest


def _fix_connection_types(fmu: Path) -> None:
    with zipfile.ZipFile(fmu) as z:
        items = {i.filename: z.read(i.filename) for i in z.infolist()}
    config = json.loads(items["resources/container.json"])
    for connection in config["connections"]:
        connection["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(connection["variableType"],
                                                                                connection["variableType"])
    items["resources/container.json"] = json.dumps(config, indent=4).encode()
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in items.items():
            z.writestr(name, data)
