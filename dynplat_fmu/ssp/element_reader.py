"""Reading SSP XML elements with the error context every SspError names: file, line, element.

The parser's classes (parse.py, parameter_sets.py) share this context: each reads its elements
through ElementReader's helpers, so that every refusal says where it is.
"""
from __future__ import annotations

from pathlib import Path

from lxml import etree

from .vocabulary import DP, OMS, OSP, SSC, SSD, SSV, SspError, parse_real


def qname(ns, tag):
    """The Clark notation {ns}tag of an XML name.

    Parameters
    ----------
    ns : str
        The namespace URI.
    tag : str
        The local name.
    """
    return f"{{{ns}}}{tag}"


def parse_xml(path: Path, label: str) -> etree._ElementTree:
    """The XML document in path, without comments or entity resolution; SspError if it cannot be read.

    Parameters
    ----------
    path : Path
        The file.
    label : str
        What the messages call it.
    """
    try:
        return etree.parse(str(path), etree.XMLParser(remove_comments=True, resolve_entities=False))
    except etree.XMLSyntaxError as e:
        raise SspError(f"{label}: not well-formed XML: {e}") from None
    except OSError as e:
        raise SspError(f"{label}: cannot read: {e}") from None


def local_name(node) -> str:
    """An element's name without its namespace.

    Parameters
    ----------
    node : lxml.etree._Element
        The element (a comment or processing instruction gives its tag).
    """
    return etree.QName(node).localname if isinstance(node.tag, str) else str(node.tag)


def _pretty(node) -> str:
    q = etree.QName(node)
    prefix = {SSD: "ssd", SSC: "ssc", SSV: "ssv", OMS: "oms", OSP: "osp", DP: "dp"}.get(q.namespace)
    return f"{prefix}:{q.localname}" if prefix else (f"{{{q.namespace}}}{q.localname}" if q.namespace else q.localname)


class ElementReader:
    """Element access that refuses with an SspError naming the file, line and element.

    A subclass's constructor sets `file`, the file the current element is in (an SSV file's
    while it is read, else the SSD's label).
    """

    file: str

    def error(self, node, message: str) -> SspError:
        """The SspError for `node`: "file:line: <element name=...> message".

        Parameters
        ----------
        node : lxml.etree._Element or None
            The element refused (None: the file as a whole).
        message : str
            What is wrong with it.
        """
        where = f"{self.file}:{node.sourceline}" if node is not None and node.sourceline else self.file
        element = f" <{_pretty(node)}{self._ident(node)}>" if node is not None else ""
        return SspError(f"{where}:{element} {message}")

    @staticmethod
    def _ident(node) -> str:
        for key in ("name", "startElement", "variable", "type"):
            if node.get(key) is not None:
                extra = f" {key}={node.get(key)!r}"
                if key == "startElement":
                    extra += (f" startConnector={node.get('startConnector')!r} endElement="
                              f"{node.get('endElement')!r} endConnector={node.get('endConnector')!r}")
                return extra
        return ""

    def attr(self, node, name: str, default=None, required: bool = False):
        """An attribute's text; `default` when it is absent, an SspError when it is required.

        Parameters
        ----------
        node : lxml.etree._Element
            The element.
        name : str
            The attribute.
        default : str, optional
            The value of an absent attribute.
        required : bool
            Whether an absent attribute is an error.
        """
        value = node.get(name)
        if value is None:
            if required:
                raise self.error(node, f"has no {name!r} attribute")
            return default
        return value

    def real(self, node, name: str, default=None, required: bool = False):
        """An attribute as an xs:double (vocabulary.parse_real); SspError when it is not one.

        Parameters
        ----------
        node : lxml.etree._Element
            The element.
        name : str
            The attribute.
        default : float, optional
            The value of an absent attribute.
        required : bool
            Whether an absent attribute is an error.
        """
        text = self.attr(node, name, None, required)
        if text is None:
            return default
        try:
            return parse_real(text)
        except ValueError:
            raise self.error(node, f"{name}={text!r} is not a number") from None

    def children(self, node, ns: str, tag: str):
        """The child elements of node named {ns}tag, in document order.

        Parameters
        ----------
        node : lxml.etree._Element
            The parent.
        ns : str
            The children's namespace URI.
        tag : str
            Their local name.
        """
        return [c for c in node if isinstance(c.tag, str) and c.tag == qname(ns, tag)]

    def child(self, node, ns: str, tag: str):
        """The first child element of node named {ns}tag, or None.

        Parameters
        ----------
        node : lxml.etree._Element
            The parent.
        ns : str
            The child's namespace URI.
        tag : str
            Its local name.
        """
        found = self.children(node, ns, tag)
        return found[0] if found else None

    def unsupported_children(self, node, allowed: set[str]):
        """SspError for the first child element of node that is not an SSD element in `allowed`.

        Parameters
        ----------
        node : lxml.etree._Element
            The parent.
        allowed : set of str
            The local names of the ssd: children it may have.
        """
        for child in node:
            if isinstance(child.tag, str) and (etree.QName(child).namespace != SSD or local_name(child) not in allowed):
                raise self.error(child, f"is not supported inside <{_pretty(node)}>")

    def annotations(self, node, type_: str):
        """The ssc:Annotation elements of type `type_` in node's ssd:Annotations.

        Parameters
        ----------
        node : lxml.etree._Element or None
            The annotated element (None: there are none).
        type_ : str
            The annotation type, e.g. vocabulary.EVENTS_ANNOTATION.
        """
        holder = self.child(node, SSD, "Annotations") if node is not None else None
        if holder is None:
            return []
        return [a for a in self.children(holder, SSC, "Annotation") if a.get("type") == type_]
