"""Swap a system's BaseMotion for a vendor's vessel FMU behind the VesselAdapter (`dynplat vessel`),
or replay the vendor's vessel Froude-scaled through BaseMotion (`--froude`, froude.py).

`swap_vessel` reads an SSP, checks the vendor FMU's modelDescription against the adapter's
inputs (each mapped variable an FMI 2.0 co-simulation Real output of the adapter's unit, or of
a unit the FMU defines as the same quantity), replaces the BaseMotion component by the vendor
FMU and the VesselAdapter, makes every connection BaseMotion started start at the adapter, keeps
every other component, parameter, connection, event and the experiment, and packs the archive.

Sign conventions and the length scale are linear maps of the vendor's signals: the adapter's
own parameter where it has one (orientation, lever arms), an ssc:LinearTransformation on the
vendor -> adapter connection where it has none (z up, bow-down pitch, 1/lambda on positions).
With --froude the same unit factors, signs, lever arms and orientation convert a recording of the
vendor's vessel, which BaseMotion then replays in its CSV mode.
"""
from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from fmpy import read_model_description

from ..core.vessel_adapter import VesselAdapter
from ..fmi.ports import UNITS
from ..fmi.registry import slave_class
from ..fmu import unzip
from ..fmu.instance import declared_unit
from ..fmu.package import build_fmu
from ..ssp.consistency import check_component_name
from ..ssp.model import BASE_UNITS, REAL, Component, Connection, Connector, LinearTransformation, System, Unit, conversion
from ..ssp.reader import read_ssp
from ..ssp.vocabulary import SspError
from ..ssp.writer import component_from_ports, connectors_from_ports, pack_ssp, parameters_from_ports
from . import froude

REPLACED, ADAPTER = "BaseMotion", "VesselAdapter"
ADAPTER_PORTS = slave_class(ADAPTER).ports()
ADAPTER_INPUTS = {p.name: p.unit for p in ADAPTER_PORTS if p.causality == "input"}
POSITIONS, RATES = ("down", "pitch"), ("down_rate", "pitch_rate")
# The adapter settings docs/vendor_vessel.md "Which setting to use" recommends: a simulator's
# clean doubles take the better prediction (noise gain 451x); a measured signal (an MRU) the
# defaults (84x).
SIGNALS = {"clean": {"history": 4, "base_point": True}, "measured": {}}
ORIENTATIONS = {"bow": 1, "stern": -1}           # where the platform's actuator 2 points
HEAVE_SIGNS = {"down": 1.0, "up": -1.0}          # the vendor's vertical axis against NED down
PITCH_SIGNS = {"bow-up": 1.0, "bow-down": -1.0}  # the vendor's pitch against the adapter's bow up
LENGTH_INPUTS = ("down", "down_rate")            # what a length scale divides (angles stay)
CSV_MODE, TABLE = 3, "csv_table"                 # BaseMotion's recorded-motion mode and its table parameter


@dataclass
class SwapOptions:
    """How the vendor's vessel is wired (the `dynplat vessel` options).

    mapping: adapter input (down, pitch, down_rate, pitch_rate) -> the vendor's output name;
        the rates are optional, both or neither.
    lever_x, lever_z: the base point forward of and above the vessel's CG, m (full scale).
    orientation: "bow" or "stern", where the platform's actuator 2 points.
    heave: the vendor's vertical axis, "down" (NED, the adapter's) or "up".
    pitch: the vendor's pitch sign, "bow-up" (the adapter's) or "bow-down".
    scale: length scale lambda >= 1 of the vendor's vessel to the platform (1: none).
    signal: "clean" (a simulator) or "measured" (an MRU): the adapter's reconstruction settings.
    name: the vendor component's instance name.
    froude: Froude scale lambda >= 1 of the vendor's vessel to the platform: the vessel is recorded
        alone and BaseMotion replays it scaled, in place of the swap (None: the swap).
    """
    mapping: dict[str, str]
    lever_x: float = 0.0
    lever_z: float = 0.0
    orientation: str = "bow"
    heave: str = "down"
    pitch: str = "bow-up"
    scale: float = 1.0
    signal: str = "clean"
    name: str = "Vessel"
    froude: float | None = None


@dataclass
class VendorOutput:
    """A vendor variable checked against the adapter input it feeds."""
    name: str                         # the vendor's output
    unit: str | None                  # as the FMU declares it
    factor: float = 1.0               # the FMU's unit in the adapter input's unit (deg -> rad: pi/180)


@dataclass
class Swap:
    """The swapped system and what the command prints."""
    system: System                                   # the system with the vendor's vessel
    lines: list[str] = field(default_factory=list)   # what the command prints


def parse_mapping(text: str) -> dict[str, str]:
    """'down=eta_down,pitch=eta_pitch,...' -> {adapter input: vendor output}; SspError when malformed.

    Parameters
    ----------
    text : str
        The --map text.
    """
    mapping = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not key or not value:
            raise SspError(f"--map takes adapter_input=vendor_output pairs separated by commas, not {item!r}")
        if key not in ADAPTER_INPUTS:
            raise SspError(f"--map: {key!r} is not a VesselAdapter input (inputs: {', '.join(ADAPTER_INPUTS)})")
        if key in mapping:
            raise SspError(f"--map: {key!r} is mapped twice")
        mapping[key] = value
    missing = [k for k in POSITIONS if k not in mapping]
    if missing:
        raise SspError(f"--map: {missing[0]!r} must be mapped (down and pitch are required, the rates optional)")
    if sum(k in mapping for k in RATES) == 1:
        raise SspError("--map: map both down_rate and pitch_rate or neither (the adapter uses both or none)")
    return mapping


def check_vendor_fmu(fmu: Path, mapping: dict[str, str]) -> dict[str, VendorOutput]:
    """{adapter input: VendorOutput} for an FMI 2.0 co-simulation FMU; SspError naming the first
    variable that does not exist, is not an output, is not Real or has an incompatible unit.

    Parameters
    ----------
    fmu : Path
        The vendor's FMU.
    mapping : dict
        Adapter input -> the vendor's output name (parse_mapping).
    """
    try:
        unzip.check_file(fmu)   # before fmpy reads its modelDescription.xml
        md = read_model_description(str(fmu))
    except unzip.UnzipError as e:
        raise SspError(str(e)) from None
    except Exception as e:  # fmpy raises whatever its parser meets: a missing file, bad XML, a bad zip
        raise SspError(f"{fmu}: not a readable FMU ({e})") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise SspError(f"{fmu}: an FMI 2.0 co-simulation FMU is needed (this one is FMI {md.fmiVersion}"
                       f"{'' if md.coSimulation else ', model exchange only'})")
    variables = {v.name: v for v in md.modelVariables}
    definitions = {u.name: u for u in md.unitDefinitions}
    checked = {}
    for key, name in mapping.items():
        where = f"{fmu.name}: {name!r} (mapped to {key})"
        v = variables.get(name)
        if v is None:
            outputs = [n for n, w in variables.items() if w.causality == "output"]
            raise SspError(f"{where} is not a variable of the FMU (outputs: {', '.join(outputs) or 'none'})")
        if v.causality != "output":
            raise SspError(f"{where} is {'an' if v.causality[0] in 'aeiou' else 'a'} {v.causality}, not an output")
        if v.type != REAL:
            raise SspError(f"{where} is {'an' if v.type[0] in 'AEIOU' else 'a'} {v.type}, not a Real")
        unit = declared_unit(v)
        checked[key] = VendorOutput(name, unit, _factor(unit, definitions.get(unit), ADAPTER_INPUTS[key], where))
    return checked


def _factor(unit: str | None, definition, target: str, where: str) -> float:
    """The vendor unit's value in `target` units (1 without a unit: taken as the adapter's)."""
    if unit is None or unit == target:
        return 1.0
    want = Unit(target, tuple(UNITS[target].get(b, 0) for b in BASE_UNITS))
    if definition is None or definition.baseUnit is None:
        raise SspError(f"{where} has unit {unit!r}, which the FMU defines by no BaseUnit: it cannot be checked "
                       f"against {target!r}")
    b = definition.baseUnit
    have = Unit(unit, tuple(getattr(b, n) for n in BASE_UNITS), b.factor, b.offset)
    try:
        factor, offset = conversion(have, want)
    except ValueError:
        raise SspError(f"{where} has unit {unit!r} ({have.dimension()}), not {target!r} ({want.dimension()})") \
            from None
    if offset:
        raise SspError(f"{where} has unit {unit!r} with an offset; the adapter input needs {target!r}")
    return factor


def _check_options(options: SwapOptions, system: System) -> None:
    for what, value, allowed in (("--orientation", options.orientation, ORIENTATIONS),
                                 ("--heave", options.heave, HEAVE_SIGNS), ("--pitch", options.pitch, PITCH_SIGNS),
                                 ("--signal", options.signal, SIGNALS)):
        if value not in allowed:
            raise SspError(f"{what} {value!r}: one of {', '.join(allowed)}")
    scales = (("--scale", options.scale),) + ((("--froude", options.froude),) if options.froude is not None else ())
    for what, value in (("--lever-x", options.lever_x), ("--lever-z", options.lever_z)) + scales:
        if not math.isfinite(value):
            raise SspError(f"{what} {value!r} is not a finite number")
    for what, value in scales:
        if value < 1.0:
            raise SspError(f"{what} {value!r}: the length scale lambda of the vessel to the platform is >= 1")
    if options.froude is not None and options.scale != 1.0:
        raise SspError("--froude scales lengths and time; it takes no --scale")
    names = {c.name for c in system.components}
    if REPLACED not in names:
        raise SspError(f"system {system.name!r} has no {REPLACED} component to replace "
                       f"(components: {', '.join(sorted(names))})")
    taken = names & {options.name, ADAPTER} if options.froude is None else set()
    if taken:
        raise SspError(f"system {system.name!r} already has a component {sorted(taken)[0]!r}")
    if any(n.end_element == REPLACED for n in system.connections):
        raise SspError(f"system {system.name!r}: {REPLACED} has connected inputs; the swap handles a source only")
    if any(e.variable.partition(".")[0] == REPLACED for e in system.events):
        raise SspError(f"system {system.name!r} has events on {REPLACED}, which the vendor's vessel cannot take")


def swap_system(system: System, checked: dict[str, VendorOutput], options: SwapOptions) -> Swap:
    """`system` with the vendor's vessel and the VesselAdapter in place of BaseMotion, and the printout.

    Parameters
    ----------
    system : System
        The product's system, with BaseMotion.
    checked : dict
        Adapter input -> VendorOutput (check_vendor_fmu).
    options : SwapOptions
        How the vessel is wired.
    """
    _check_options(options, system)
    use_rates = all(k in checked for k in RATES)
    values = {"lever_x": options.lever_x / options.scale, "lever_z": options.lever_z / options.scale,
              "orientation": ORIENTATIONS[options.orientation], "use_rates": use_rates, **SIGNALS[options.signal]}
    connectors = [k for k in connectors_from_ports(ADAPTER_PORTS, inputs=checked)
                  if k.kind != "parameter" or k.name in values]
    adapter = Component(ADAPTER, f"resources/{ADAPTER}.fmu", connectors, parameters_from_ports(ADAPTER_PORTS, values))
    vessel = Component(options.name, f"resources/{options.name}.fmu",
                       [Connector(v.name, "output", REAL, ADAPTER_INPUTS[k]) for k, v in checked.items()])
    out = Swap(System(system.name, system.description, [], [], system.start_time, system.stop_time,
                      system.step_size, list(system.events)))
    for c in system.components:
        out.system.components += [vessel, adapter] if c.name == REPLACED else [c]
    lines = out.lines
    lines.append(f"component {vessel.name} ({vessel.source}) in place of {REPLACED}")
    lines.append(f"component {ADAPTER} ({adapter.source}): "
                 + ", ".join(f"{p.name} = {_show(p.value)}{' ' + p.unit if p.unit else ''}"
                             for p in adapter.parameters)
                 + f"  ({options.signal} signal; actuator 2 to the {options.orientation})")
    transformed = []
    for key, v in checked.items():
        factor = _sign(key, options) / (options.scale if key in LENGTH_INPUTS else 1.0)
        n = Connection(vessel.name, v.name, ADAPTER, key, None if factor == 1.0 else LinearTransformation(factor))
        out.system.connections.append(n)
        why = [f"{v.unit} converted to {ADAPTER_INPUTS[key]} by the FMU's unit definition: x {v.factor:.6g}"
               if v.factor != 1.0 else f"unit {v.unit or 'none declared, taken as ' + ADAPTER_INPUTS[key]}"]
        if _sign(key, options) < 0:
            why.append(f"x -1: the vendor's {'heave is up' if key in LENGTH_INPUTS else 'pitch is bow-down'}")
        if key in LENGTH_INPUTS and options.scale != 1.0:
            why.append(f"x 1/{options.scale:g}: length scale")
        lines.append(f"connection {vessel.name}.{v.name} -> {ADAPTER}.{key}"
                     + (f"  (x {factor:g})" if n.transformation else "") + f"  [{'; '.join(why)}]")
        if n.transformation or v.factor != 1.0:
            transformed.append(key)
    kept = 0
    for n in system.connections:
        if n.start_element == REPLACED:
            n = Connection(ADAPTER, n.start_connector, n.end_element, n.end_connector, n.transformation,
                           n.suppress_unit_conversion)
            lines.append(f"connection {ADAPTER}.{n.start_connector} -> {n.end_element}.{n.end_connector}"
                         f"  (was from {REPLACED})")
        else:
            kept += 1
        out.system.connections.append(n)
    others = [c for c in system.components if c.name != REPLACED]
    lines.append(f"kept {len(others)} components with their {sum(len(c.parameters) for c in others)} parameters, "
                 f"{kept} connections, {len(system.events)} events, experiment {system.start_time:g} .. "
                 f"{system.stop_time:g} s, step {system.step_size!r} s")
    if not use_rates:
        lines.append("note: no rates mapped, so use_rates = false; at rig-scale frequencies a position-only "
                     "reconstruction is poor (docs/vendor_vessel.md, 'Update rate')")
    if options.scale != 1.0:
        lines.append(f"note: --scale {options.scale:g} scales lengths only; the vendor's time axis cannot be "
                     f"compressed in a co-simulation, so periods stay full scale (a Froude scale would shorten "
                     f"them by sqrt({options.scale:g}) = {math.sqrt(options.scale):.3g}: --froude {options.scale:g} "
                     f"replays your vessel so scaled through BaseMotion, docs/vendor_vessel.md 'Scale')")
    if transformed:
        lines.append(f"note: {', '.join(transformed)} pass a linear transformation or a unit conversion: run the "
                     f"archive with the product's master (dynplat simulate) or libcosim; fmpy's simulate_ssp "
                     f"ignores both")
    return out


def _sign(key: str, options: SwapOptions) -> float:
    return HEAVE_SIGNS[options.heave] if key in LENGTH_INPUTS else PITCH_SIGNS[options.pitch]


def _show(value) -> str:
    return str(value).lower() if isinstance(value, bool) else repr(value)


def swap_vessel(ssp: Path, vendor_fmu: Path, output: Path, options: SwapOptions,
                fmu_dir: Path | None = None) -> list[str]:
    """Write `output` (.ssp): the system of `ssp` with `vendor_fmu` behind the VesselAdapter in place
    of BaseMotion. The adapter's FMU is fmu_dir/VesselAdapter.fmu, else built from this package.
    Returns the printout (one line per new connection, the adapter's parameters, notes).

    Parameters
    ----------
    ssp : Path
        The product's SSP archive or folder.
    vendor_fmu : Path
        The vendor's FMI 2.0 co-simulation FMU.
    output : Path
        The .ssp to write.
    options : SwapOptions
        How the vessel is wired.
    fmu_dir : Path or None
        Where VesselAdapter.fmu is (None: built from this package).
    """
    ssp, vendor_fmu, output = Path(ssp), Path(vendor_fmu), Path(output)
    check_component_name(options.name, "--name")   # before any file is written: it names the FMU's copy
    checked = check_vendor_fmu(vendor_fmu, options.mapping)
    if options.froude is not None:
        return _froude_vessel(ssp, vendor_fmu, output, options, checked, fmu_dir)
    with read_ssp(ssp, fmu_dir=fmu_dir) as loaded, tempfile.TemporaryDirectory(prefix="dynplat_vessel_") as tmp:
        swap = swap_system(loaded.system, checked, options)
        folder = Path(tmp)
        for c in loaded.system.components:
            if c.name != REPLACED:
                shutil.copy(loaded.fmu_path(c), folder / PurePosixPath(c.source).name)
        shutil.copy(vendor_fmu, folder / f"{options.name}.fmu")
        adapter = Path(fmu_dir or "") / f"{ADAPTER}.fmu"
        if fmu_dir is not None and adapter.is_file():
            shutil.copy(adapter, folder / adapter.name)
            origin = str(adapter)
        else:
            build_fmu(ADAPTER, folder)
            origin = "built from this dynplat-fmu"
        pack_ssp(swap.system, folder, output)
    vendor = ", ".join(f"{v.name} [{v.unit or '-'}] -> {k}" for k, v in checked.items())
    return ([f"read {ssp}: system {swap.system.name}", f"vendor {vendor_fmu} (FMI 2.0 co-simulation): {vendor}",
             f"adapter FMU: {origin}"] + swap.lines + [f"wrote {output}"])


def _froude_vessel(ssp: Path, vendor_fmu: Path, output: Path, options: SwapOptions,
                   checked: dict[str, VendorOutput], fmu_dir: Path | None) -> list[str]:
    """Write `output`: the system of `ssp` with BaseMotion replaying `vendor_fmu`'s motion Froude-scaled
    by options.froude in its CSV mode (froude.py). BaseMotion's FMU is the system's if it has the
    csv_table parameter, else built from this package. Returns the printout."""
    with read_ssp(ssp, fmu_dir=fmu_dir) as loaded, tempfile.TemporaryDirectory(prefix="dynplat_vessel_") as tmp:
        system = loaded.system
        _check_options(options, system)
        adapter = VesselAdapter(lever_x=options.lever_x, lever_z=options.lever_z,
                                orientation=ORIENTATIONS[options.orientation])
        outputs = {k: (checked[k].name, checked[k].factor * _sign(k, options)) for k in POSITIONS}
        replay = froude.replay(vendor_fmu, options.name, outputs, adapter, options.froude, system.start_time,
                               system.stop_time, system.step_size)
        base = component_from_ports(REPLACED, f"resources/{REPLACED}.fmu", slave_class(REPLACED).ports(),
                                    {"mode": CSV_MODE, TABLE: replay.table})
        folder = Path(tmp)
        for c in system.components:
            if c.name != REPLACED:
                shutil.copy(loaded.fmu_path(c), folder / PurePosixPath(c.source).name)
        shipped = loaded.fmu_path(REPLACED)
        if TABLE in {v.name for v in read_model_description(str(shipped)).modelVariables}:
            shutil.copy(shipped, folder / f"{REPLACED}.fmu")
            origin = f"the system's {shipped.name}"
        else:
            build_fmu(REPLACED, folder)
            origin = f"built from this dynplat-fmu ({shipped.name} in {ssp} has no {TABLE} parameter)"
        replayed = System(system.name, system.description, [base if c.name == REPLACED else c
                                                             for c in system.components],
                          list(system.connections), system.start_time, system.stop_time, system.step_size,
                          list(system.events))
        pack_ssp(replayed, folder, output)
    rows = replay.table.count("\n") - 1
    vendor = ", ".join(f"{checked[k].name} [{checked[k].unit or '-'}] -> {k}" for k in POSITIONS)
    rates = [checked[k].name for k in RATES if k in checked]
    return ([f"read {ssp}: system {system.name}", f"vendor {vendor_fmu} (FMI 2.0 co-simulation): {vendor}"
             + (f" (rates {', '.join(rates)} not needed: the replay's spline differentiates the positions)"
                if rates else ""),
             f"conversion as behind the VesselAdapter: heave {options.heave}, pitch {options.pitch}, lever arm "
             f"{options.lever_x:g} m forward, {options.lever_z:g} m up (full scale), actuator 2 to the "
             f"{options.orientation}"]
            + replay.lines
            + [f"component {REPLACED} ({base.source}, {origin}): mode = {CSV_MODE} (CSV replay), {TABLE} = "
               f"{rows} rows (time, y, phi at rig scale), in resources/{REPLACED}.ssv",
               f"kept {len(system.components) - 1} components, {len(system.connections)} connections, "
               f"{len(system.events)} events, experiment {system.start_time:g} .. {system.stop_time:g} s, "
               f"step {system.step_size!r} s",
               f"wrote {output}"])
