"""Parameter sets of an SSP: ssd:ParameterBindings, the SSV files and inline ssv:ParameterSets
they bind, and the unit definitions (ssd:Units, ssv:Units) their values refer to.

The subset parse.py's Parser runs: SSV parameter sets referenced by a relative `source` or
inline, with `prefix`, from the SSD (sourceBase="SSD"); no parameter mappings (SSM). An SSV
file's own errors name that file (inside the archive when the SSP is one).
"""
from __future__ import annotations

import math
import urllib.parse
from pathlib import Path

from lxml import etree

from .element_reader import ElementReader, local_name, parse_xml, qname
from .model import BASE_UNITS, REAL, Parameter, Unit
from .vocabulary import SSC, SSD, SSV, TYPES, parse_value


class ParameterSetReader(ElementReader):
    """Reads an element's parameter bindings into Parameters, and the unit definitions into
    `units`.

    A subclass's constructor sets `root` (the folder relative references resolve against),
    `label` (what the messages call the SSD), `file` (ElementReader's) and `units` (unit name ->
    Unit, every file's definitions).
    """

    root: Path
    label: str
    units: dict[str, Unit]

    def bindings_of(self, element):
        """[(binding node, [Parameter, ...]), ...] of an element's ssd:ParameterBindings, each
        parameter's name with the binding's prefix.

        Parameters
        ----------
        element : lxml.etree._Element
            The ssd:System or ssd:Component that holds the bindings.
        """
        out = []
        bindings = self.child(element, SSD, "ParameterBindings")
        for b in (self.children(bindings, SSD, "ParameterBinding") if bindings is not None else []):
            type_ = b.get("type", "application/x-ssp-parameter-set")
            if type_ != "application/x-ssp-parameter-set":
                raise self.error(b, f"type {type_!r} is not supported (SSV parameter sets only)")
            if b.get("sourceBase", "SSD") != "SSD":
                raise self.error(b, "sourceBase='component' is not supported (parameter sets inside FMUs)")
            if self.child(b, SSD, "ParameterMapping") is not None:
                raise self.error(b, "parameter mappings (ssd:ParameterMapping / SSM) are not supported")
            prefix = b.get("prefix", "")
            values = self.child(b, SSD, "ParameterValues")
            inline = self.children(values, SSV, "ParameterSet") if values is not None else []
            src = b.get("source")
            if src is not None and inline:
                raise self.error(b, "has both a source and inline parameter values")
            sets = []
            if src is not None:
                sets.append(self.ssv_file(b, src))
            elif values is not None and not inline:
                raise self.error(values, "holds no ssv:ParameterSet")
            for s in inline:
                sets.append(self.parameter_set(s))
            params = []
            for s in sets:
                for p in s:
                    p.name = prefix + p.name
                    params.append(p)
            out.append((b, params))
        return out

    def ssv_file(self, binding, src: str) -> list[Parameter]:
        """The parameters of the SSV file a binding references; its errors name that file.

        Parameters
        ----------
        binding : lxml.etree._Element
            The ssd:ParameterBinding.
        src : str
            Its `source`: a path relative to the SSP's root (or a file: URI without a host).
        """
        parsed = urllib.parse.urlparse(src)
        if parsed.scheme not in ("", "file") or parsed.netloc:
            raise self.error(binding, f"source {src!r}: only relative paths are supported")
        rel = urllib.parse.unquote(parsed.path)
        path = Path(rel) if Path(rel).is_absolute() else self.root / rel
        if not path.is_file():
            raise self.error(binding, f"the parameter set {src!r} is missing (no {path})")
        outer = self.file
        self.file = self.label.rsplit("!", 1)[0] + f"!{rel}" if "!" in self.label else str(path)
        try:
            doc = parse_xml(path, self.file).getroot()
            if doc.tag != qname(SSV, "ParameterSet"):
                raise self.error(doc, f"is not an SSP 1.0 ssv:ParameterSet (namespace {SSV})")
            return self.parameter_set(doc)
        finally:
            self.file = outer

    def parameter_set(self, node) -> list[Parameter]:
        """The typed parameters of an ssv:ParameterSet, after adding its unit definitions.

        Parameters
        ----------
        node : lxml.etree._Element
            The ssv:ParameterSet, an SSV file's root or inline in an ssd:ParameterValues.
        """
        parameters = self.child(node, SSV, "Parameters")
        if parameters is None:
            raise self.error(node, "has no ssv:Parameters")
        self.unit_definitions(self.child(node, SSV, "Units"))
        out = []
        for p in self.children(parameters, SSV, "Parameter"):
            name = self.attr(p, "name", required=True)
            typed = [c for c in p if isinstance(c.tag, str) and etree.QName(c).namespace == SSV]
            if not typed:
                raise self.error(p, "has no typed value (ssv:Real, ssv:Integer, ssv:Boolean, ssv:String)")
            type_ = local_name(typed[0])
            if type_ not in TYPES:
                raise self.error(typed[0], f"parameter type {type_} is not supported "
                                           f"(supported: {', '.join(TYPES)})")
            text = self.attr(typed[0], "value", required=True)
            try:
                value = parse_value(text, type_)
            except ValueError:
                raise self.error(typed[0], f"value {text!r} is not a valid {type_}") from None
            out.append(Parameter(name, value, type_, typed[0].get("unit") if type_ == REAL else None))
        return out

    def unit_definitions(self, units) -> None:
        """Add the ssc:Unit definitions to self.units; SspError for a unit defined differently twice.

        Parameters
        ----------
        units : lxml.etree._Element or None
            An ssd:Units or ssv:Units element (None: there are none).
        """
        for u in (self.children(units, SSC, "Unit") if units is not None else []):
            name = self.attr(u, "name", required=True)
            base = self.child(u, SSC, "BaseUnit")
            if base is None:
                raise self.error(u, "has no ssc:BaseUnit")
            exponents = []
            for b in BASE_UNITS:
                text = base.get(b, "0")
                try:
                    exponents.append(int(text))
                except ValueError:
                    raise self.error(base, f"exponent {b}={text!r} is not an integer") from None
            factor, offset = self.real(base, "factor", 1.0), self.real(base, "offset", 0.0)
            if not (math.isfinite(factor) and factor != 0 and math.isfinite(offset)):
                raise self.error(base, f"factor {factor!r} and offset {offset!r} must be finite, the factor non-zero")
            unit = Unit(name, tuple(exponents), factor, offset)
            if self.units.setdefault(name, unit) != unit:
                raise self.error(u, f"unit {name!r} is defined differently elsewhere in this SSP "
                                    f"({self.units[name]})")
