"""Parse SSP 1.0 XML (ours or another tool's) into the `System` of model.py.

One parser class over two parts: its methods, one per SSD element, read through
element_reader.py's ElementReader, whose error context (file, line, element) every SspError
names; the parameter bindings, SSV files and unit definitions are parameter_sets.py's.

The subset this product runs: one flat ssd:System of FMU components with typed connectors,
parameter bindings (SSV files referenced by `source`, inline ssv:ParameterSets, component- or
system-level, with `prefix`), connections with ssc:LinearTransformation and
suppressUnitConversion, the unit definitions (ssd:Units, ssv:Units), the default experiment and
the step size and events of our annotations (writer.py). Anything else gives an SspError naming
the file, the line and the element. Where a component's FMU is, and the types of connectors that
leave theirs to the FMU, the loader (reader.py) answers.

Step size, first found of: our com.dynplat-fmu.experiment annotation, OMSimulator's
oms:FixedStepMaster, libcosim's osp:FixedStepAlgorithm, then 1/1500 s. A missing stopTime
reads as the model's default (System.stop_time).
"""
from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import fields
from pathlib import Path

from lxml import etree

from .consistency import check_system
from .element_reader import local_name, parse_xml, qname
from .model import (BOOLEAN, INTEGER, REAL, Component, Connection, Connector, Event, LinearTransformation, Parameter,
                    System, Unit)
from .parameter_sets import ParameterSetReader
from .vocabulary import (DP, EVENTS_ANNOTATION, EXPERIMENT_ANNOTATION, FMU_TYPE, KINDS, OMS, OMS_ANNOTATION, OSP,
                         OSP_ANNOTATION, SSC, SSD, TYPES, guess_type, parse_value)

DEFAULT_STEP = 1.0 / 1500.0
DEFAULT_STOP = next(f.default for f in fields(System) if f.name == "stop_time")
_VERSION = re.compile(r"^1[.][0-9]+(-.*)?$")


class Parser(ParameterSetReader, ABC):
    """One SSD (and the SSV files it references) -> (System, {component: FMU file}).
    `fmu` and `types_from_fmu` are the loader's: they look at files outside the XML.

    Parameters
    ----------
    ssd : Path
        The SystemStructure.ssd.
    root : Path
        The folder its relative references resolve against.
    label : str
        What the messages call the file.
    """

    def __init__(self, ssd: Path, root: Path, label: str):
        self.ssd, self.root, self.label = ssd, root, label
        self.file = label                          # the file the current element is in
        self.units: dict[str, Unit] = {}           # every file's unit definitions, by name

    # the document
    def read(self):
        """(System, {component name: FMU file}) of the SSD, checked (consistency.check_system)."""
        doc = parse_xml(self.ssd, self.label).getroot()
        if doc.tag != qname(SSD, "SystemStructureDescription"):
            raise self.error(doc, f"is not an SSP 1.0 ssd:SystemStructureDescription "
                                  f"(expected the namespace {SSD})")
        version = doc.get("version", "")
        if not _VERSION.match(version):
            raise self.error(doc, f"version {version!r} is not supported (SSP 1.x only)")
        systems = self.children(doc, SSD, "System")
        if len(systems) != 1:
            raise self.error(doc, f"must hold exactly one ssd:System, has {len(systems)}")
        sys_node = systems[0]
        self.unit_definitions(self.child(doc, SSD, "Units"))

        system = System(name=doc.get("name") or self.attr(sys_node, "name", required=True),
                        description=sys_node.get("description") or doc.get("description") or "")
        self.unsupported_children(sys_node, {"Connectors", "ElementGeometry", "ParameterBindings",
                                             "Elements", "Connections", "SystemGeometry",
                                             "SignalDictionaries", "GraphicalElements", "Annotations"})
        connectors = self.child(sys_node, SSD, "Connectors")
        if connectors is not None and len(self.children(connectors, SSD, "Connector")):
            raise self.error(connectors, "system-level connectors are not supported "
                                         "(connect the components to each other directly)")
        for dictionaries in self.children(sys_node, SSD, "SignalDictionaries"):
            raise self.error(dictionaries, "signal dictionaries are not supported")

        fmus = {}
        elements = self.child(sys_node, SSD, "Elements")
        for node in (elements if elements is not None else []):
            if not isinstance(node.tag, str):
                continue
            kind = local_name(node) if etree.QName(node).namespace == SSD else None
            if kind == "System":
                raise self.error(node, "nested systems are not supported (one flat system only)")
            if kind != "Component":
                raise self.error(node, "is not supported in ssd:Elements (FMU components only)")
            component, fmu = self.component(node)
            if any(c.name == component.name for c in system.components):
                raise self.error(node, f"a second component named {component.name!r}")
            system.components.append(component)
            if fmu is not None:
                fmus[component.name] = fmu

        by_name = {c.name: c for c in system.components}
        for binding in self.bindings_of(sys_node):
            node, params = binding
            for p in params:
                instance, dot, variable = p.name.partition(".")
                if not dot or not variable:
                    raise self.error(node, f"system-level parameter {p.name!r} must read "
                                           f"Component.variable (or use a prefix)")
                if instance not in by_name:
                    raise self.error(node, f"binds parameter {p.name!r} to an unknown component "
                                           f"{instance!r} (components: {', '.join(by_name) or 'none'})")
                _bind(by_name[instance], Parameter(variable, p.value, p.type, p.unit))

        connections = self.child(sys_node, SSD, "Connections")
        for node in (self.children(connections, SSD, "Connection") if connections is not None else []):
            system.connections.append(self.connection(node, by_name))

        self.experiment(doc, sys_node, system)
        system.events = self.events(sys_node, by_name)
        check_system(system, where=self.label, archive_sources=False)
        return system, fmus

    # components
    def component(self, node):
        """(Component, its FMU file or None) of an ssd:Component: its connectors, typed from the FMU
        where they leave the type to it, and its parameter bindings.

        Parameters
        ----------
        node : lxml.etree._Element
            The ssd:Component.
        """
        name = self.attr(node, "name", required=True)
        type_ = node.get("type", FMU_TYPE)
        if type_ != FMU_TYPE:
            raise self.error(node, f"type {type_!r} is not supported (FMUs only: {FMU_TYPE})")
        if node.get("implementation", "any") == "ModelExchange":
            raise self.error(node, "implementation='ModelExchange' is not supported (co-simulation only)")
        src = self.attr(node, "source", required=True)
        fmu = self.fmu(node, src)
        component = Component(name=name, source=src)

        connectors = self.child(node, SSD, "Connectors")
        untyped = []
        for k in (self.children(connectors, SSD, "Connector") if connectors is not None else []):
            connector = self.connector(k, name)
            if any(c.name == connector.name for c in component.connectors):
                raise self.error(k, f"connector {connector.name!r} is declared twice on {name!r}")
            if connector.type is None:
                untyped.append(connector)
            component.connectors.append(connector)
        if untyped:
            self.types_from_fmu(node, fmu, untyped)

        for _, params in self.bindings_of(node):
            for p in params:
                _bind(component, p)
        return component, fmu

    @abstractmethod
    def fmu(self, node, src: str) -> Path | None:
        """The FMU file of the component `node` whose source is `src`; None if absent and allowed.

        Parameters
        ----------
        node : lxml.etree._Element
            The ssd:Component (for the messages).
        src : str
            Its `source` attribute.
        """

    @abstractmethod
    def types_from_fmu(self, node, fmu: Path | None, untyped: list[Connector]) -> None:
        """Fill in the type (and unit) of connectors that leave theirs to the FMU.

        Parameters
        ----------
        node : lxml.etree._Element
            The ssd:Component (for the messages).
        fmu : Path or None
            Its FMU file (None: it is absent, and the connectors are taken as Real).
        untyped : list of Connector
            The connectors without a type, changed in place.
        """

    def connector(self, node, component: str) -> Connector:
        """The Connector an ssd:Connector declares; its type None when it leaves it to the FMU.

        Parameters
        ----------
        node : lxml.etree._Element
            The ssd:Connector.
        component : str
            The component's name.
        """
        name = self.attr(node, "name", required=True)
        kind = self.attr(node, "kind", required=True)
        if kind not in KINDS:
            raise self.error(node, f"kind {kind!r} is not supported (supported: {', '.join(KINDS)})")
        typed = [c for c in node if isinstance(c.tag, str) and etree.QName(c).namespace == SSC]
        if not typed:
            return Connector(name, kind, None, None)      # type filled in from the FMU
        type_ = local_name(typed[0])
        if type_ not in TYPES:
            raise self.error(typed[0], f"connector type {type_} is not supported "
                                       f"(supported: {', '.join(TYPES)})")
        unit = typed[0].get("unit") if type_ == REAL else None
        return Connector(name, kind, type_, unit)

    # parameter bindings
    # units
    # connections
    def connection(self, node, components: dict[str, Component]) -> Connection:
        """The Connection an ssd:Connection declares, output -> input (written either way round).

        Parameters
        ----------
        node : lxml.etree._Element
            The ssd:Connection.
        components : dict of str to Component
            The system's components by name, whose connectors its ends must name.
        """
        ends = []
        for side in ("start", "end"):
            element = node.get(f"{side}Element")
            name = self.attr(node, f"{side}Connector", required=True)
            if element is None:
                raise self.error(node, f"connections to the system's own connectors are not supported "
                                       f"(no {side}Element)")
            component = components.get(element)
            if component is None:
                raise self.error(node, f"{side}Element {element!r} is not a component "
                                       f"(components: {', '.join(components) or 'none'})")
            connector = next((k for k in component.connectors if k.name == name), None)
            if connector is None:
                raise self.error(node, f"unknown connector {element}.{name}: component {element!r} "
                                       f"declares no connector {name!r}")
            ends.append((element, name, connector.kind))
        (se, sc, sk), (ee, ec, ek) = ends
        if sk == "input" and ek == "output":       # written end-first: SSP connections are undirected
            (se, sc, sk), (ee, ec, ek) = (ee, ec, ek), (se, sc, sk)
        if sk != "output" or ek != "input":
            raise self.error(node, f"connects a {sk} to a {ek}; only output -> input is supported")
        transformation = None
        for t in node:
            if not isinstance(t.tag, str) or etree.QName(t).namespace != SSC:
                continue
            if local_name(t) != "LinearTransformation":
                raise self.error(t, "is not supported (ssc:LinearTransformation only)")
            transformation = LinearTransformation(self.real(t, "factor", 1.0), self.real(t, "offset", 0.0))
        suppress = node.get("suppressUnitConversion", "false")
        if suppress not in ("true", "false", "1", "0"):
            raise self.error(node, f"suppressUnitConversion={suppress!r} is not a boolean")
        return Connection(se, sc, ee, ec, transformation, suppress in ("true", "1"))

    # experiment and annotations
    def experiment(self, doc, sys_node, system: System) -> None:
        """Set the system's start and stop times (s) from ssd:DefaultExperiment and its step size
        (s) from the first annotation that gives one (the module docstring's order).

        Parameters
        ----------
        doc : lxml.etree._Element
            The ssd:SystemStructureDescription.
        sys_node : lxml.etree._Element
            Its ssd:System.
        system : System
            The system being read, changed in place.
        """
        experiment = self.child(doc, SSD, "DefaultExperiment")
        if experiment is not None:
            system.start_time = self.real(experiment, "startTime", 0.0)
            system.stop_time = self.real(experiment, "stopTime", DEFAULT_STOP)
        step = None
        for a in self.annotations(experiment, EXPERIMENT_ANNOTATION):
            for e in self.children(a, DP, "Experiment"):
                step = self.real(e, "stepSize", required=True)
        if step is None:
            for holder in (sys_node, experiment):
                for a in self.annotations(holder, OMS_ANNOTATION):
                    for m in a.iter(qname(OMS, "FixedStepMaster")):
                        step = self.real(m, "stepSize", required=True)
                        break
                if step is not None:
                    break
        if step is None:
            for a in self.annotations(experiment, OSP_ANNOTATION):
                for m in a.iter(qname(OSP, "FixedStepAlgorithm")):
                    step = self.real(m, "baseStepSize", required=True)
        system.step_size = DEFAULT_STEP if step is None else step

    def events(self, sys_node, components: dict[str, Component]) -> list[Event]:
        """The events of our annotation (vocabulary.EVENTS_ANNOTATION) on the system, in document order.

        Parameters
        ----------
        sys_node : lxml.etree._Element
            The ssd:System.
        components : dict of str to Component
            The system's components by name, which each event's variable must name.
        """
        out = []
        for a in self.annotations(sys_node, EVENTS_ANNOTATION):
            for holder in self.children(a, DP, "Events"):
                for e in self.children(holder, DP, "Event"):
                    time = self.real(e, "time", required=True)
                    variable = self.attr(e, "variable", required=True)
                    text = self.attr(e, "value", required=True)
                    type_ = e.get("type") or guess_type(text)
                    if type_ not in (REAL, INTEGER, BOOLEAN):
                        raise self.error(e, f"type {type_!r} is not supported (Real, Integer or Boolean)")
                    try:
                        value = parse_value(text, type_)
                    except ValueError:
                        raise self.error(e, f"value {text!r} is not a valid {type_}") from None
                    instance = variable.partition(".")[0]
                    if "." not in variable or instance not in components:
                        raise self.error(e, f"variable {variable!r} must read Instance.variable with a "
                                            f"known instance (components: {', '.join(components) or 'none'})")
                    out.append(Event(time, variable, value))
        return out


def _bind(component: Component, p: Parameter) -> None:
    """Bind p; a later binding of the same name overrides an earlier one (SSP 1.0)."""
    for i, old in enumerate(component.parameters):
        if old.name == p.name:
            component.parameters[i] = p
            return
    component.parameters.append(p)
