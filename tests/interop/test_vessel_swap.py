"""`dynplat vessel`: one command puts a vendor's vessel FMU behind the VesselAdapter in place of BaseMotion.

The vendor FMU is written here with plain pythonfmu (no product code) in a convention other than
the adapter's: CG heave z up in m, pitch bow-down in degrees (a unit the FMU defines with a
BaseUnit), full scale 20:1 to the rig, output names of its own. The swap of fig16 is run through
the CLI with --heave up --pitch bow-down --scale 20 and the lever arms; the swapped archive is
simulated with `dynplat simulate`, and the base motion the Platform gets (the VesselAdapter's y
and phi) is compared with the base-point motion computed here from the vendor's sinusoids by
docs/vendor_vessel.md's formula; the platform must isolate itself from it.
"""
import contextlib
import io
import math
import shutil
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from dynplat_fmu.cli import main
from dynplat_fmu.metrics import load
from dynplat_fmu.scenarios import scenarios
from dynplat_fmu.ssp.reader import read_ssp, validate_ssp
from dynplat_fmu.ssp.writer import pack_ssp

SCALE = 20.0                         # the vendor's vessel to the rig (lengths)
LEVER_X, LEVER_Z = 40.0, 6.0         # m, full scale: the deck point forward of and above the CG
BASE_HEAVE = 0.2                     # m, full scale: the deck point's heave amplitude (rig: 10 mm)
PITCH_DEG, OMEGA = 2.0, 6.0          # deg, rad/s
STOP = 5.0                           # s, simulated
MAP = "down=eta_heave,pitch=eta_pitch,down_rate=eta_heave_rate,pitch_rate=eta_pitch_rate"

VENDOR_SCRIPT = textwrap.dedent(f'''
    """Acme's vessel: CG heave z up (m), pitch bow-down (deg), their rates; updated every step."""
    import math

    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


    class AcmeShip(Fmi2Slave):
        author = "Acme"
        description = "vessel CG motion, z up, bow-down pitch in degrees"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.deck_heave = {BASE_HEAVE!r}   # m, heave amplitude of the customer's deck point
            self.pitch_amplitude = {PITCH_DEG!r}   # deg, bow up
            self.omega = {OMEGA!r}         # rad/s
            self.deck_x, self.deck_z = {LEVER_X!r}, {LEVER_Z!r}   # m, the deck point from the CG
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


@pytest.fixture(scope="module")
def work(built_fmus, tmp_path_factory):
    """A folder with fmus/ (the product's FMUs), fig16.ssp and AcmeShip.fmu."""
    from pythonfmu.builder import FmuBuilder
    root = tmp_path_factory.mktemp("vessel_swap")
    fmus = root / "fmus"
    fmus.mkdir()
    for path in built_fmus.values():
        shutil.copy(path, fmus)
    pack_ssp(scenarios()["fig16"], fmus, root / "fig16.ssp")
    script = root / "acme_ship_swap_test.py"      # a unique module name: pythonfmu FMUs share sys.modules
    script.write_text(VENDOR_SCRIPT)
    vendor = root / "AcmeShip.fmu"
    shutil.move(FmuBuilder.build_FMU(script, dest=root / "build"), vendor)
    _with_units(vendor)
    return root


def _vessel(work, *options, output="acme.ssp"):
    """`dynplat vessel` on fig16 and the vendor FMU: its exit code (argparse's own errors exit)."""
    try:
        return main(["vessel", str(work / "fig16.ssp"), str(work / "AcmeShip.fmu"), "--fmu-dir", str(work / "fmus"),
                     "--output", str(work / output), *options])
    except SystemExit as e:
        return e.code


@pytest.fixture(scope="module")
def swapped(work):
    """(exit code, printout) of the swap and the result of 5 s of the swapped fig16."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = _vessel(work, "--map", MAP, "--heave", "up", "--pitch", "bow-down", "--lever-x", str(LEVER_X),
                       "--lever-z", str(LEVER_Z), "--orientation", "bow", "--scale", str(SCALE))
        assert code == 0
        assert main(["simulate", str(work / "acme.ssp"), "--stop-time", str(STOP), "--no-progress",
                     "--output-file", str(work / "acme.csv"), "--record", "Platform.x", "Platform.theta",
                     "Platform.stroke_alarm", "VesselAdapter.y", "VesselAdapter.phi"]) == 0
    print(out.getvalue())
    return code, out.getvalue(), load(work / "acme.csv")


def test_swapped_archive_is_valid_and_keeps_everything_else(work, swapped):
    assert validate_ssp(work / "acme.ssp") == []
    nominal = scenarios()["fig16"]
    with read_ssp(work / "acme.ssp") as loaded:
        system = loaded.system
        assert set(loaded.fmus) == {c.name for c in system.components}
    names = [c.name for c in system.components]
    assert "BaseMotion" not in names and {"Vessel", "VesselAdapter"} <= set(names)
    for c in nominal.components:
        if c.name != "BaseMotion":
            got = system.component(c.name)
            assert {(p.name, p.value) for p in got.parameters} == {(p.name, p.value) for p in c.parameters}
    assert (system.start_time, system.stop_time, system.step_size, system.events) == \
        (nominal.start_time, nominal.stop_time, nominal.step_size, nominal.events)
    ends = {(n.end_element, n.end_connector): n for n in system.connections}
    for n in nominal.connections:       # BaseMotion's now start at the adapter, the others are as they were
        got = ends[(n.end_element, n.end_connector)]
        expected = "VesselAdapter" if n.start_element == "BaseMotion" else n.start_element
        assert (got.start_element, got.start_connector) == (expected, n.start_connector)
    adapter = {p.name: p.value for p in system.component("VesselAdapter").parameters}
    assert adapter["lever_x"] == LEVER_X / SCALE and adapter["lever_z"] == LEVER_Z / SCALE
    assert adapter["orientation"] == 1 and adapter["use_rates"] is True


def test_printout_names_every_new_connection(swapped):
    _, printout, _ = swapped
    for adapter, vendor in (pair.split("=") for pair in MAP.split(",")):
        assert f"connection Vessel.{vendor} -> VesselAdapter.{adapter}" in printout
    for s in ("y", "y_dot", "y_ddot", "phi", "phi_dot", "phi_ddot"):
        assert f"connection VesselAdapter.{s} -> Platform.{s}" in printout
    assert "product's master" in printout and "scales lengths only" in printout


def test_base_motion_is_the_vendors_deck_point_and_the_platform_isolates(swapped):
    """The adapter's output against the base point computed from the vendor's signals (z up, bow-down
    pitch in degrees, full scale): y = (heave_up + L_x sin(p) + L_z (cos p - 1)) / lambda, phi = p."""
    _, _, result = swapped
    t = result["time"]
    w = OMEGA
    p = math.radians(PITCH_DEG) * np.sin(w * t)                    # bow up, from the vendor's -degrees
    heave_up = BASE_HEAVE * np.sin(w * t) - LEVER_X * np.sin(p) - LEVER_Z * (np.cos(p) - 1.0)
    y = (heave_up + LEVER_X * np.sin(p) + LEVER_Z * (np.cos(p) - 1.0)) / SCALE
    keep = t >= 0.5
    amplitude_y, amplitude_phi = BASE_HEAVE / SCALE, math.radians(PITCH_DEG)
    error_y = np.max(np.abs(result["VesselAdapter.y"][keep] - y[keep])) / amplitude_y
    error_phi = np.max(np.abs(result["VesselAdapter.phi"][keep] - p[keep])) / amplitude_phi
    print(f"largest base error / amplitude: y {error_y:.2e}, phi {error_phi:.2e}")
    # the CG's heave carries 40 m sin(2 deg) = 1.4 m (70 mm at rig scale, 7x the base): a wrong sign,
    # lever arm, unit or scale is an error of order 1; measured 0.4 %, the one step (0.67 ms at 6 rad/s)
    # by which the adapter sees the vendor's sample late
    assert error_y < 0.01 and error_phi < 0.01
    settled = t >= 3.0
    rms = {name: float(np.sqrt(np.mean(result[name][settled] ** 2))) for name in ("Platform.x", "Platform.theta")}
    print("settled RMS", rms)
    assert not np.any(result["Platform.stroke_alarm"] > 0.5)
    assert rms["Platform.x"] < 0.1 * amplitude_y / math.sqrt(2)
    assert rms["Platform.theta"] < 0.1 * amplitude_phi / math.sqrt(2)


@pytest.mark.parametrize("mapping, message", [
    ("down=eta_down,pitch=eta_pitch", "'eta_down' (mapped to down) is not a variable of the FMU"),
    ("down=wave_heading,pitch=eta_pitch", "'wave_heading' (mapped to down) is an input, not an output"),
    ("down=eta_heave,pitch=status", "'status' (mapped to pitch) is an Integer, not a Real"),
    ("down=eta_pitch,pitch=eta_pitch", "'eta_pitch' (mapped to down) has unit 'deg' (rad), not 'm' (m)"),
    ("down=eta_heave,pitch=eta_pitch,down_rate=eta_heave_rate", "map both down_rate and pitch_rate or neither"),
    ("down=eta_heave,roll=eta_pitch", "'roll' is not a VesselAdapter input"),
])
def test_a_wrong_mapping_is_refused_in_one_line(work, capsys, mapping, message):
    code = _vessel(work, "--map", mapping, output="refused.ssp")
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("dynplat vessel: error: ") and message in err, err
    assert not (work / "refused.ssp").exists()


def test_a_bad_option_is_refused_in_one_line(work, capsys):
    assert _vessel(work, "--map", MAP, "--heave", "sideways", output="refused.ssp") == 2
    assert _vessel(work, "--map", MAP, "--scale", "0.5", output="refused.ssp") == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "invalid choice: 'sideways'" in err[0] and "--scale 0.5" in err[1], err
