"""Acme's vessel: a stand-in vendor's FMU written with plain pythonfmu (no product code) in a
convention other than the VesselAdapter's: CG heave z up in m, pitch bow-down in degrees (a unit the
FMU defines with a BaseUnit), their rates, output names of its own, updated every step. Its CG moves
so that the deck point `deck_x` forward of and `deck_z` above the CG heaves by deck_heave sin(omega t)
while the vessel pitches bow up by pitch_deg sin(omega t) (tests/interop/test_vessel_swap.py,
test_vessel_froude.py).
"""
import math
import shutil
import textwrap
import zipfile
from pathlib import Path

from lxml import etree


def acme_script(deck_heave: float, pitch_deg: float, omega: float, deck_x: float, deck_z: float) -> str:
    """The FMU's pythonfmu source: deck_heave m, pitch_deg deg, omega rad/s, deck_x and deck_z m."""
    return textwrap.dedent(f'''
        """Acme's vessel: CG heave z up (m), pitch bow-down (deg), their rates; updated every step."""
        import math

        from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


        class AcmeShip(Fmi2Slave):
            author = "Acme"
            description = "vessel CG motion, z up, bow-down pitch in degrees"

            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.deck_heave = {deck_heave!r}   # m, heave amplitude of the customer's deck point
                self.pitch_amplitude = {pitch_deg!r}   # deg, bow up
                self.omega = {omega!r}         # rad/s
                self.deck_x, self.deck_z = {deck_x!r}, {deck_z!r}   # m, the deck point from the CG
                self.eta_heave = self.eta_pitch = self.eta_heave_rate = self.eta_pitch_rate = 0.0
                self.wave_heading = 0.0
                self.status = 0
                for name in ("deck_heave", "pitch_amplitude", "omega", "deck_x", "deck_z"):
                    self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                                variability=Fmi2Variability.fixed))
                for name in ("eta_heave", "eta_pitch", "eta_heave_rate", "eta_pitch_rate"):
                    self.register_variable(Real(name, causality=Fmi2Causality.output))
                self.register_variable(Real("wave_heading", causality=Fmi2Causality.input))
                self.register_variable(Integer("status", causality=Fmi2Causality.output,
                                               variability=Fmi2Variability.discrete))
                self._evaluate(0.0)

            def _evaluate(self, t):
                w, s, c = self.omega, math.sin(self.omega * t), math.cos(self.omega * t)
                p = math.radians(self.pitch_amplitude) * s          # bow up, rad
                p_dot = math.radians(self.pitch_amplitude) * w * c
                # the CG moves so that the deck point rises by deck_heave sin(wt)
                self.eta_heave = self.deck_heave * s - self.deck_x * math.sin(p) - self.deck_z * (math.cos(p) - 1.0)
                self.eta_heave_rate = (self.deck_heave * w * c - self.deck_x * math.cos(p) * p_dot
                                       + self.deck_z * math.sin(p) * p_dot)
                self.eta_pitch = -math.degrees(p)
                self.eta_pitch_rate = -math.degrees(p_dot)

            def exit_initialization_mode(self):
                self._evaluate(0.0)

            def do_step(self, current_time, step_size):
                self._evaluate(current_time + step_size)
                return True
    ''')


# pythonfmu 0.7 writes no units: the vendor's modelDescription gets them here (FMI 2.0 UnitDefinitions).
UNIT_DEFINITIONS = {"m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"},
                    "deg": {"rad": "1", "factor": repr(math.pi / 180)},
                    "deg/s": {"rad": "1", "s": "-1", "factor": repr(math.pi / 180)}}
VENDOR_UNITS = {"eta_heave": "m", "eta_heave_rate": "m/s", "eta_pitch": "deg", "eta_pitch_rate": "deg/s"}


def _with_units(fmu: Path) -> None:
    with zipfile.ZipFile(fmu) as z:
        members = {name: z.read(name) for name in z.namelist()}
    root = etree.fromstring(members["modelDescription.xml"])
    units = etree.Element("UnitDefinitions")
    for name, base in UNIT_DEFINITIONS.items():
        etree.SubElement(etree.SubElement(units, "Unit", name=name), "BaseUnit", base)
    root.find("CoSimulation").addnext(units)
    for v in root.iter("ScalarVariable"):
        if v.get("name") in VENDOR_UNITS:
            v.find("Real").set("unit", VENDOR_UNITS[v.get("name")])
    members["modelDescription.xml"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)


def build_acme_ship(folder: Path, module: str, **motion) -> Path:
    """folder/AcmeShip.fmu with the motion `acme_script` takes; `module` is the script's module name,
    unique per FMU since pythonfmu FMUs share sys.modules."""
    from pythonfmu.builder import FmuBuilder
    script = folder / f"{module}.py"
    script.write_text(acme_script(**motion))
    vendor = folder / "AcmeShip.fmu"
    shutil.move(FmuBuilder.build_FMU(script, dest=folder / "build"), vendor)
    _with_units(vendor)
    return vendor
