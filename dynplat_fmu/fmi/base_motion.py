"""The `BaseMotion` FMU (ship-motion source) and the `VesselAdapter` FMU (vendor vessel -> base point)."""
from __future__ import annotations

import math
from dataclasses import fields

from ..core.csv_motion import CsvMotion
from ..core.motion import SineMotion, SumOfSines
from ..core.raos import DEFAULT_HULL, HEAD_SEAS
from ..core.sea import IrregularSea, SeaRanges
from ..core.vessel_adapter import AdapterRanges, VesselAdapter
from .ports import BASE_MOTION, BOOLEAN, INTEGER, REAL, STRING, input_, output, parameter
from .slave import DynplatSlave

MOTION_OUTPUTS = tuple(output(*port) for port in BASE_MOTION)
# The String parameters that name a file, by model: a master takes the value an SSP binds as a path
# inside that SSP (master/execution.py), and `dynplat validate` flags one that leaves it.
FILE_PARAMETERS = {"BaseMotion": ("csv_file",)}


def _declared(name: str, ranges, field: str, mode: str = "", type: str = REAL):
    """The parameter port `name` of the core's declaration `field` of `ranges` (SeaRanges,
    AdapterRanges): default, unit, description (after `mode`) and min/max as the core checks them."""
    f = next(f for f in fields(ranges) if f.name == field)
    m = f.metadata
    return parameter(name, f.default, m["unit"], mode + m["description"], type=type, min=m["min"], max=m["max"])


class BaseMotionSlave(DynplatSlave):
    MODEL_NAME = "BaseMotion"
    DESCRIPTION = ("Ship-deck motion at the platform's base point: sine, sum of sines, JONSWAP irregular sea "
                   "through heave/pitch RAOs (Froude-scaled), or CSV replay. Outputs are exact derivatives of "
                   "each other. Replace it by a vendor vessel FMU through VesselAdapter.")
    PARAMETERS = (
        parameter("mode", 0, "1", "0 sine, 1 sum of sines, 2 irregular sea (JONSWAP), 3 CSV replay", type=INTEGER,
                  min=0, max=3),
        parameter("heave_amplitude", 0.010, "m", "sine mode: heave amplitude"),
        parameter("heave_omega", 6.0, "rad/s", "sine mode: heave angular frequency"),
        parameter("heave_phase", 0.0, "rad", "sine mode: heave phase, y = A sin(omega t + phase)"),
        parameter("pitch_amplitude", math.radians(2.0), "rad", "sine mode: pitch amplitude"),
        parameter("pitch_omega", 6.0, "rad/s", "sine mode: pitch angular frequency"),
        parameter("pitch_phase", 0.0, "rad", "sine mode: pitch phase"),
        parameter("heave_components", "", "1", "sum-of-sines mode: heave components 'A:omega:phase; ...' in m, "
                  "rad/s, rad", type=STRING),
        parameter("pitch_components", "", "1", "sum-of-sines mode: pitch components 'A:omega:phase; ...' in rad, "
                  "rad/s, rad", type=STRING),
        parameter("Hs", 2.5, "m", "sea mode: significant wave height, full scale"),
        parameter("Tp", 8.0, "s", "sea mode: peak period, full scale"),
        parameter("gamma", 3.3, "1", "sea mode: JONSWAP peak enhancement factor"),
        parameter("vessel_length", 50.0, "m", "sea mode: waterline length of the vessel, full scale"),
        _declared("froude_scale", SeaRanges, "froude_scale", "sea mode: "),
        _declared("heave_significant_amplitude", SeaRanges, "heave_significant_amplitude", "sea mode: "),
        _declared("pitch_rms", SeaRanges, "pitch_rms", "sea mode: "),
        _declared("n_components", SeaRanges, "components", "sea mode: ", type=INTEGER),
        parameter("seed", 1, "1", "sea mode: seed of the random frequencies and phases", type=INTEGER),
        parameter("rao_model", 0, "1", "sea mode: RAOs, 0 generic (rigid hull following the wave times a resonance, "
                  "head seas), 1 box hull of Jensen, Mansour & Olsen 2004 (vessel_length, _breadth, _draft, "
                  "block_coefficient), 2 the table rao_table", type=INTEGER, min=0, max=2),
        parameter("vessel_breadth", DEFAULT_HULL["breadth"], "m", "sea mode, box hull: breadth, full scale"),
        parameter("vessel_draft", DEFAULT_HULL["draft"], "m", "sea mode, box hull: draft, full scale"),
        parameter("block_coefficient", DEFAULT_HULL["block_coefficient"], "1", "sea mode, box hull: block coefficient"),
        parameter("heading", HEAD_SEAS, "rad", "sea mode: wave heading, pi head seas, 0 following (box hull, table)"),
        parameter("rao_table", "", "1", "sea mode, RAO table: CSV text, columns period [s] or frequency [rad/s], "
                  "heading [deg], heave amplitude [m/m], heave phase [deg], pitch amplitude [deg/m], pitch phase "
                  "[deg] (phase: lead over the wave at the reference point)", type=STRING),
        parameter("base_point_x", 0.0, "m", "sea mode: base point forward of the RAOs' reference point, full scale"),
        _declared("spreading_exponent", SeaRanges, "spreading_exponent", "sea mode: "),
        parameter("csv_file", "", "1", "CSV mode: file with columns time (s) and y (m) and/or phi (rad); "
                  "a relative path is taken from the working directory (bound in an SSP: from the SSP's root "
                  "under the product's master)", type=STRING),
        parameter("csv_table", "", "1", "CSV mode: the text of such a file, which travels with the system's "
                  "parameters (dynplat vessel --froude); used instead of csv_file when not empty", type=STRING),
    )
    OUTPUTS = MOTION_OUTPUTS

    def create(self, parameters):
        """The motion source `mode` selects: 0 SineMotion, 1 SumOfSines, 2 IrregularSea, 3 CsvMotion."""
        mode = parameters["mode"]
        if mode == 0:
            self.core = SineMotion(
                heave_amplitude=parameters["heave_amplitude"], heave_omega=parameters["heave_omega"],
                heave_phase=parameters["heave_phase"], pitch_amplitude=parameters["pitch_amplitude"],
                pitch_omega=parameters["pitch_omega"], pitch_phase=parameters["pitch_phase"])
        elif mode == 1:
            self.core = SumOfSines(heave=parameters["heave_components"], pitch=parameters["pitch_components"])
        elif mode == 2:
            self.core = IrregularSea(
                significant_wave_height=parameters["Hs"], peak_period=parameters["Tp"], gamma=parameters["gamma"],
                vessel_length=parameters["vessel_length"], froude_scale=parameters["froude_scale"],
                seed=parameters["seed"], components=parameters["n_components"],
                heave_significant_amplitude=parameters["heave_significant_amplitude"],
                pitch_rms=parameters["pitch_rms"], rao_model=parameters["rao_model"],
                vessel_breadth=parameters["vessel_breadth"], vessel_draft=parameters["vessel_draft"],
                block_coefficient=parameters["block_coefficient"], heading=parameters["heading"],
                rao_table=parameters["rao_table"], base_point_x=parameters["base_point_x"],
                spreading_exponent=parameters["spreading_exponent"])
        else:
            self.core = CsvMotion(parameters["csv_file"], table=parameters["csv_table"] or None)

    def initial_outputs(self, inputs):
        """The source's motion at the start time."""
        return list(self.core.evaluate(self._start_time))

    def advance(self, t, h, inputs):
        """The source's motion at t + h: a source is a function of time, with nothing to integrate."""
        return list(self.core.evaluate(t + h))


class VesselAdapterSlave(DynplatSlave):
    MODEL_NAME = "VesselAdapter"
    DESCRIPTION = ("Converts a vendor vessel simulator's motion at its centre of gravity (NED down, bow-up pitch, "
                   "possibly updated at a low rate and without accelerations) into smooth, consistent base-point "
                   "motion for the Platform: heave up = -down, exact lever arm, orientation sign.")
    PARAMETERS = (
        parameter("lever_x", 0.0, "m", "base point forward of the vessel's centre of gravity"),
        parameter("lever_z", 0.0, "m", "base point above the vessel's centre of gravity"),
        parameter("orientation", 1, "1", "+1 when the platform's actuator 2 points to the bow, -1 to the stern",
                  type=INTEGER, min=-1, max=1),
        parameter("use_rates", True, "1", "use the vendor's down_rate and pitch_rate inputs (else positions only)",
                  type=BOOLEAN),
        _declared("bandwidth", AdapterRanges, "bandwidth"),
        _declared("history", AdapterRanges, "history", type=INTEGER),
        _declared("position_history", AdapterRanges, "position_history", type=INTEGER),
        parameter("base_point", False, "1", "reconstruct the base point's heave and pitch from the vendor's samples "
                  "(else the CG's down and pitch, then moved to the base point)", type=BOOLEAN),
    )
    INPUTS = (
        input_("down", "m", "vessel CG position, NED down"),
        input_("pitch", "rad", "vessel pitch, bow up"),
        input_("down_rate", "m/s", "vessel CG velocity, NED down"),
        input_("pitch_rate", "rad/s", "vessel pitch rate, bow up"),
    )
    OUTPUTS = tuple(output(p.name, p.unit, p.description, initial_depends_on=("down", "pitch", "down_rate",
                                                                              "pitch_rate"))
                    for p in MOTION_OUTPUTS)

    def create(self, parameters):
        """The VesselAdapter its parameters configure, with or without the vendor's rates."""
        self.core = _Adapter(VesselAdapter(
            lever_x=parameters["lever_x"], lever_z=parameters["lever_z"], orientation=parameters["orientation"],
            bandwidth=parameters["bandwidth"], history=parameters["history"],
            position_history=parameters["position_history"], base_point=parameters["base_point"]),
            parameters["use_rates"])

    def initial_outputs(self, inputs):
        """The base motion of the vendor's state at the start, taken at rest in acceleration."""
        down, pitch, down_rate, pitch_rate = inputs
        if not self.core.use_rates:
            down_rate = pitch_rate = 0.0
        return list(self.core.adapter.convert(down, pitch, down_rate, pitch_rate))

    def advance(self, t, h, inputs):
        """The adapter's base motion at t + h, its plausibility warnings logged once each."""
        outputs = list(self.core.step(t, h, inputs))
        pending = self.core.adapter.pending_warnings
        if pending:  # the adapter's plausibility checks (core VesselAdapter), once each
            for message in pending:
                self._warning(message)
            pending.clear()
        return outputs


class _Adapter:
    def __init__(self, adapter: VesselAdapter, use_rates: bool):
        self.adapter, self.use_rates = adapter, use_rates

    def step(self, t, h, inputs):
        down, pitch, down_rate, pitch_rate = inputs
        if self.use_rates:
            return self.adapter.step(t, h, down, pitch, down_rate, pitch_rate)
        return self.adapter.step(t, h, down, pitch)
