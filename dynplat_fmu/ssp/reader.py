"""Load SSP 1.0 (ours or another tool's) into a `System`; validate against the SSP schemas.

`read_ssp` takes a .ssp archive (extracted into a temporary folder that the returned
`LoadedSystem` owns), an unpacked folder holding SystemStructure.ssd, or an .ssd file; it finds
each component's FMU and leaves the XML to parse.py. The schemas are those fmpy ships (fmpy.ssp).
"""
from __future__ import annotations

import tempfile
import urllib.parse
import zipfile
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path, PurePosixPath, PureWindowsPath

import fmpy.ssp
from fmpy import read_model_description
from lxml import etree

from ..fmi.base_motion import FILE_PARAMETERS
from ..fmu import unzip
from ..fmu.instance import declared_unit
from .model import REAL, Component, Connector, System, Unit
from .element_reader import qname
from .parse import Parser
from .vocabulary import SSD, SSD_NAME, SSV, TYPES, SspError

__all__ = ["SspError", "LoadedSystem", "read_ssp", "validate_ssd", "validate_ssv", "validate_ssp"]


# --- the result ---------------------------------------------------------------------------
@dataclass
class LoadedSystem:
    """A System read from disk, with where its FMUs are. Close it (or use `with`) to
    remove the folder an archive was extracted into."""
    system: System                  # what the SSD and its SSVs say
    root: Path                      # the folder holding SystemStructure.ssd
    ssd_path: Path                  # that SystemStructure.ssd
    source: Path                    # what was given to read_ssp
    fmus: dict[str, Path] = field(default_factory=dict)   # component name -> FMU file
    units: dict[str, Unit] = field(default_factory=dict)  # the ssd:Units and ssv:Units definitions
    _tmp: tempfile.TemporaryDirectory | None = field(default=None, repr=False, compare=False)

    def fmu_path(self, component: str | Component) -> Path:
        """The FMU file of a component; SspError if there is none.

        Parameters
        ----------
        component : str or Component
            The component or its name.
        """
        name = component.name if isinstance(component, Component) else component
        try:
            return self.fmus[name]
        except KeyError:
            raise SspError(f"{self.ssd_path}: no FMU for component {name!r} "
                           f"(components: {', '.join(self.fmus) or 'none'})") from None

    def resource(self, value: str, where: str) -> Path:
        """The file `value` inside the SSP: relative to its root (the archive's, or the SSD's folder).
        SspError when it is absolute or leaves the SSP ('..', a symbolic link): an archive must not
        read the user's files.

        Parameters
        ----------
        value : str
            The path the SSP binds.
        where : str
            The parameter it is bound to (for the message).
        """
        hint = (f"a path bound in an SSP is relative to its root, e.g. resources/motion.csv; give a file "
                f"elsewhere on the command line (--set {where}=PATH)")
        if PureWindowsPath(value).anchor:   # /x, C:x, a drive or a share: absolute somewhere
            raise SspError(f"{self.source}: {where} = {value!r} is an absolute path, outside the SSP: {hint}")
        root = self.root.resolve()
        path = (root / value).resolve()
        if not path.is_relative_to(root):
            raise SspError(f"{self.source}: {where} = {value!r} points outside the SSP: {hint}")
        return path

    def file_parameters(self) -> dict[str, str]:
        """{"Instance.parameter": value} of the non-empty file parameters (fmi FILE_PARAMETERS) the
        SSP binds, for the components whose FMU is of the model that declares them."""
        names = {n for ns in FILE_PARAMETERS.values() for n in ns}
        found = {}
        for c in self.system.components:
            bound = {p.name: p.value for p in c.parameters if p.name in names and isinstance(p.value, str) and p.value}
            if bound and c.name in self.fmus:
                model = read_model_description(str(self.fmus[c.name]), validate=False).modelName
                found.update({f"{c.name}.{n}": v for n, v in bound.items() if n in FILE_PARAMETERS.get(model, ())})
        return found

    def close(self) -> None:
        """Remove the folder an archive was extracted to (nothing for an SSP folder)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> "LoadedSystem":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --- entry point --------------------------------------------------------------------------
def read_ssp(path, *, fmu_dir=None, require_fmus: bool = True, validate: bool = False) -> LoadedSystem:
    """Read a .ssp archive, a folder with SystemStructure.ssd, or an .ssd file.

    Parameters
    ----------
    path : str or Path
        The archive, folder or file.
    fmu_dir : str, Path or None
        Where to look for an FMU that is not at its source path (e.g. fmus/ for the source
        folders ssp/<scenario>/, which hold no FMUs): fmu_dir/<source file name>.
    require_fmus : bool
        False reads the structure only (fmu_path then raises for missing FMUs).
    validate : bool
        Also check the SSD and SSV files against the SSP 1.0 schemas.
    """
    source = Path(path)
    tmp = None
    if source.is_dir():
        root, ssd = source, source / SSD_NAME
        if not ssd.is_file():
            raise SspError(f"{source}: no {SSD_NAME} in this folder")
    elif source.is_file() and source.suffix.lower() == ".ssd":
        root, ssd = source.parent, source
    elif source.is_file():
        if not zipfile.is_zipfile(source):
            raise SspError(f"{source}: neither an SSP archive (zip), an .ssd file nor a folder")
        tmp = tempfile.TemporaryDirectory(prefix="dynplat_ssp_")
        try:
            with zipfile.ZipFile(source) as z:
                unzip.check(z, str(source))
                if SSD_NAME not in z.namelist():
                    raise SspError(f"{source}: the archive has no {SSD_NAME} at its root")
                z.extractall(tmp.name)
        except unzip.UnzipError as e:
            tmp.cleanup()
            raise SspError(str(e)) from None
        except (zipfile.BadZipFile, OSError) as e:
            tmp.cleanup()
            raise SspError(f"{source}: cannot extract the archive: {e}") from None
        except SspError:
            tmp.cleanup()
            raise
        root = Path(tmp.name)
        ssd = root / SSD_NAME
    else:
        raise SspError(f"{source}: no such file or folder")

    try:
        if validate:
            problems = validate_ssp(ssd)
            if problems:
                raise SspError(f"{source}: not valid against the SSP 1.0 schemas:\n  " + "\n  ".join(problems))
        parser = _Reader(ssd, root, label=_label(source, ssd, tmp is not None),
                         fmu_dir=Path(fmu_dir) if fmu_dir else None, require_fmus=require_fmus)
        system, fmus = parser.read()
    except BaseException:
        if tmp is not None:
            tmp.cleanup()
        raise
    return LoadedSystem(system, root, ssd, source, fmus, parser.units, tmp)


def _label(source: Path, ssd: Path, archive: bool) -> str:
    return f"{source}!{SSD_NAME}" if archive else str(ssd)


class _Reader(Parser):
    """The parser with this loader's answers to where an FMU is and what its variables' types are."""

    def __init__(self, ssd: Path, root: Path, label: str, fmu_dir: Path | None, require_fmus: bool):
        super().__init__(ssd, root, label)
        self.fmu_dir, self.require_fmus = fmu_dir, require_fmus

    def fmu(self, node, src: str) -> Path | None:
        parsed = urllib.parse.urlparse(src)
        if parsed.scheme in ("", "file") and not parsed.netloc:
            rel = urllib.parse.unquote(parsed.path)
        else:
            raise self.error(node, f"source {src!r}: only relative paths and file: URIs are supported")
        path = Path(rel) if Path(rel).is_absolute() else self.root / rel
        if path.is_file():
            return self._checked(node, path, src)
        candidates = [path]
        if self.fmu_dir is not None:
            alt = self.fmu_dir / PurePosixPath(rel).name
            if alt.is_file():
                return self._checked(node, alt, src)
            candidates.append(alt)
        if self.require_fmus:
            raise self.error(node, f"the FMU {src!r} is missing (looked for "
                                   f"{' and '.join(str(c) for c in candidates)})")
        return None

    def _checked(self, node, fmu: Path, src: str) -> Path:
        """`fmu` once its zip directory passes unzip.check (a file that is no zip is left to the
        FMU's readers, which say so)."""
        try:
            unzip.check_file(fmu, f"the FMU {src}")
        except zipfile.BadZipFile:
            pass
        except unzip.UnzipError as e:
            raise self.error(node, str(e)) from None
        return fmu

    def types_from_fmu(self, node, fmu: Path | None, untyped: list[Connector]) -> None:
        """SSP lets a connector leave its type to the FMU: take it from modelDescription.xml."""
        if fmu is None:
            for k in untyped:
                k.type = REAL
            return
        try:
            variables = {v.name: v for v in read_model_description(str(fmu), validate=False).modelVariables}
        except Exception as e:  # noqa: BLE001 - any failure to read the FMU is the file's fault
            raise self.error(node, f"connector types are missing and {fmu} cannot be read: {e}") from None
        for k in untyped:
            v = variables.get(k.name)
            if v is None:
                raise self.error(node, f"connector {k.name!r} has no type and the FMU has no variable of that name")
            if v.type not in TYPES:
                raise self.error(node, f"connector {k.name!r} is of the unsupported type {v.type}")
            k.type = v.type
            if v.type == REAL:
                k.unit = declared_unit(v)


# --- schema validation --------------------------------------------------------------------
def _schema_dir() -> Path:
    return Path(fmpy.ssp.__file__).parent / "schema"


@lru_cache(maxsize=None)
def _schema(name: str) -> etree.XMLSchema | None:
    path = _schema_dir() / name
    if not path.is_file():
        return None
    return etree.XMLSchema(etree.parse(str(path)))


def _load(path_or_bytes, default_name: str):
    if isinstance(path_or_bytes, (bytes, bytearray)):
        label, data = "<bytes>", bytes(path_or_bytes)
    else:
        path = Path(path_or_bytes)
        if path.is_dir():
            path = path / default_name
        label = str(path)
        try:
            data = path.read_bytes()
        except OSError as e:
            return label, None, [f"{label}: cannot read: {e}"]
    try:
        return label, etree.fromstring(data, etree.XMLParser(resolve_entities=False)), []
    except etree.XMLSyntaxError as e:
        return label, None, [f"{label}: not well-formed XML: {e}"]


def _errors(schema: etree.XMLSchema, tree, label: str) -> list[str]:
    if schema.validate(tree):
        return []
    return [f"{label}:{e.line}: {e.message}" for e in schema.error_log]


def validate_ssd(path_or_bytes) -> list[str]:
    """Errors of an SSD against SSP 1.0's SystemStructureDescription.xsd (as shipped with fmpy);
    inline ssv:ParameterSets are checked against the SSV schema too. [] means valid.

    Parameters
    ----------
    path_or_bytes : str, Path or bytes
        The SSD's file path or its bytes.
    """
    label, tree, problems = _load(path_or_bytes, SSD_NAME)
    if tree is None:
        return problems
    problems = _errors(_schema("SystemStructureDescription.xsd"), tree, label)
    ssv = _schema("SystemStructureParameterValues.xsd")
    if ssv is not None:
        for inline in tree.iter(qname(SSV, "ParameterSet")):
            detached = etree.fromstring(etree.tostring(inline))
            problems += _errors(ssv, detached, f"{label} (inline, line {inline.sourceline})")
    return problems


def validate_ssv(path_or_bytes) -> list[str]:
    """Errors of an SSV file against SSP 1.0's SystemStructureParameterValues.xsd. [] = valid.

    Parameters
    ----------
    path_or_bytes : str, Path or bytes
        The SSV's file path or its bytes.
    """
    label, tree, problems = _load(path_or_bytes, "")
    if tree is None:
        return problems
    schema = _schema("SystemStructureParameterValues.xsd")
    if schema is None:
        return []
    return _errors(schema, tree, label)


def validate_ssp(path) -> list[str]:
    """validate_ssd + validate_ssv of every SSV the SSD references.

    Parameters
    ----------
    path : str or Path
        The archive or folder.
    """
    path = Path(path)
    if path.is_file() and zipfile.is_zipfile(path):
        problems = []
        with zipfile.ZipFile(path) as z:
            refused = unzip.problems(z, str(path))
            if refused:
                return refused
            names = z.namelist()
            if SSD_NAME not in names:
                return [f"{path}: no {SSD_NAME} at the archive root"]
            ssd = z.read(SSD_NAME)
            problems += [p.replace("<bytes>", f"{path}!{SSD_NAME}", 1) for p in validate_ssd(ssd)]
            for ref in _ssv_references(ssd):
                if ref not in names:
                    problems.append(f"{path}: {SSD_NAME} references {ref}, which the archive lacks")
                else:
                    problems += [p.replace("<bytes>", f"{path}!{ref}", 1) for p in validate_ssv(z.read(ref))]
        return problems
    folder = path if path.is_dir() else path.parent
    ssd_path = path / SSD_NAME if path.is_dir() else path
    problems = validate_ssd(ssd_path)
    try:
        refs = _ssv_references(ssd_path.read_bytes())
    except OSError:
        return problems
    for ref in refs:
        ssv_file = folder / ref
        if not ssv_file.is_file():
            problems.append(f"{ssd_path}: references {ref}, which does not exist")
        else:
            problems += validate_ssv(ssv_file)
    return problems


def _ssv_references(ssd: bytes) -> list[str]:
    try:
        tree = etree.fromstring(ssd, etree.XMLParser(resolve_entities=False))
    except etree.XMLSyntaxError:
        return []
    refs = []
    for b in tree.iter(qname(SSD, "ParameterBinding")):
        src = b.get("source")
        if src and b.get("sourceBase", "SSD") == "SSD":
            refs.append(urllib.parse.unquote(urllib.parse.urlparse(src).path))
    return refs
