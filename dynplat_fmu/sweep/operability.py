"""Operability of the sea scenario over full-scale Hs x Tp: a sweep preset and each case's record
moments; the per-cell statistics against the criteria and the heatmaps are cells.py's, the
workability of a wave scatter diagram scatter.py's.

The preset runs BaseMotion's irregular sea (JONSWAP, mode 2) with both output targets off
(heave_significant_amplitude = pitch_rms = 0), so the base motion grows with Hs through the RAOs
and the Froude scale; Hs and Tp are full scale.

Statistics (statistics.py): each case keeps its settled record's spectral moments (`record_moments`:
mean, m0, m2 of the residual heave and pitch, of their velocities and of each actuator's travel;
of the residual heave and pitch accelerations in the wave band only, up to WAVE_BAND omega_p, from
the record's periodogram; and m0 of the record's two halves), from SETTLE s after the last
switch-on to the end. A cell
pools its seeds' moments (the mean of each moment: the seeds are realisations of one process)
and states per channel the significant amplitude 2 sigma and the Rayleigh most probable maximum
(MPM) sigma sqrt(2 ln N) over the exposure, N = exposure / T_z, both plus |mean| and at full
scale (Froude: lengths x lambda, velocities x sqrt(lambda), angular rates / sqrt(lambda), times x
sqrt(lambda)); the end-stop risk is the probability that either actuator's travel leaves the
stroke within the exposure (Rice's upcrossing rate, Poisson upcrossings), 1 when a seed's record
reached an end stop. The accelerations are judged by their RMS (NORDFORSK 1987's statistic), the
motions by the chosen statistic. A cell is operable when every seed ran, every limited statistic is within
its limit and the end-stop risk within its limit; its uncertainty is the largest disagreement of
the sigmas of its seeds and of its records' halves, and it is converged when that is within the
tolerance.

Sea states: JONSWAP with gamma(Hs, Tp) by DNV-RP-C205 §3.5.5.5 per cell
(core.sea.dnv_peak_enhancement) unless a fixed gamma is given.

Workability (scatter.py's `workability`): each scatter-diagram class (Hs, Tz) is judged at Tp = (Tp/Tz) Tz
of the table's own spectrum (its "# spectrum:" line; Pierson-Moskowitz for IACS Rec. 34, Tp =
1.408 Tz), in the map's first Hs row at or above the class's upper Hs bound, where the map cells
on both sides of its Tp must be operable; classes beyond the map count as not workable and are
reported as outside it. Workability = the probability of the workable classes.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..api import Result
from ..core.kinematics import lengths
from ..core.raos import HEAD_SEAS, RaoTable
from ..core.sea import IrregularSea, dnv_peak_enhancement
from ..fmi.registry import slave_class
from ..ssp.model import System
from ..summary import platform_name, platform_parameters
from . import statistics as st
from .cases import grid

HS, TP, SEED, GAMMA = "BaseMotion.Hs", "BaseMotion.Tp", "BaseMotion.seed", "BaseMotion.gamma"
# the irregular sea with its targets off; the vessel is the documented default hull (core.raos'
# DEFAULT_HULL through the box-hull closed form) unless --vessel says otherwise
PRESET = {"BaseMotion.mode": 2, "BaseMotion.heave_significant_amplitude": 0.0, "BaseMotion.pitch_rms": 0.0,
          "BaseMotion.rao_model": 1}
VESSELS = {"box": 1, "generic": 0}   # --vessel's named models (rao_model); anything else is an RAO table CSV
# Prefixes of the sweep table's metric columns (metrics.generic's names, "<name> [<unit>]").
ALARM, HEAVE_ATT, PITCH_ATT = "stroke alarm (", "heave RMS attenuation", "pitch RMS attenuation"
# s at rig scale after the last switch-on (Feedforward and Drift Compensation at 20 s in `sea`) where
# the settled record starts: the residual is at its steady level 2 s after the switch-on (docs/sweep.md)
SETTLE = 4.0
STOP_TIME = 300.0      # s at rig scale, the preset's default record (docs/sweep.md: what converges)
# The residual channels: (platform output, its time derivative, SI unit, exponent of sqrt(lambda) in
# the full-scale factor: lengths lambda^1, velocities lambda^(1/2), angles and accelerations 1, angular
# rates lambda^(-1/2), angular accelerations lambda^-1). A channel without a derivative is an
# acceleration, judged in the wave band only (WAVE_BAND): at the rig the plant's acceleration above it
# is sensor noise and the plant's step, which a person on a full-scale deck would not feel as motion
# and which do not scale by Froude.
CHANNELS = {"heave": ("x", "x_dot", "m", 2), "pitch": ("theta", "theta_dot", "rad", 0),
            "heave velocity": ("x_dot", "x_ddot", "m/s", 1),
            "pitch velocity": ("theta_dot", "theta_ddot", "rad/s", -1),
            "heave acceleration": ("x_ddot", None, "m/s^2", 0),
            "pitch acceleration": ("theta_ddot", None, "rad/s^2", -2)}
ACCELERATIONS = tuple(channel for channel, (_, derivative, _, _) in CHANNELS.items() if derivative is None)
# the band of the accelerations: up to the sea's highest wave component, BAND[1] omega_p
WAVE_BAND = IrregularSea.BAND[1]
# the units of m0 and m2 per channel unit
SQUARED = {"m": ("m^2", "m^2/s^2"), "rad": ("rad^2", "rad^2/s^2"), "m/s": ("m^2/s^2", "m^2/s^4"),
           "rad/s": ("rad^2/s^2", "rad^2/s^4"), "m/s^2": ("m^2/s^4", "m^2/s^6"),
           "rad/s^2": ("rad^2/s^4", "rad^2/s^6")}
ACTUATORS = (1, 2)


def cases(hs: list[float], tp: list[float], seeds: list[int], gamma: float | None = None) -> list[dict]:
    """The preset's cases: every Hs x Tp x seed (full-scale m and s) with PRESET and JONSWAP's
    gamma, fixed or (None) DNV-RP-C205's gamma(Hs, Tp) per cell.

    Parameters
    ----------
    hs, tp : list of float
        Full-scale Hs (m) and Tp (s).
    seeds : list of int
        The seeds each cell runs with.
    gamma : float, optional
        JONSWAP's peak enhancement; None: DNV-RP-C205's gamma(Hs, Tp) per cell.
    """
    return [{**PRESET, **case, GAMMA: gamma if gamma is not None else dnv_peak_enhancement(case[HS], case[TP])}
            for case in grid({HS: hs, TP: tp}, seeds)]


def gamma_option(text: str) -> float | None:
    """--gamma: "dnv" (None: DNV-RP-C205's rule per cell) or a fixed value >= 1.

    Parameters
    ----------
    text : str
        The option's text.

    Raises
    ------
    ValueError
        For anything else.
    """
    if text.strip().lower() == "dnv":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value >= 1.0 or math.isinf(value):
        raise ValueError(f"--gamma takes dnv or a number >= 1 (1: Pierson-Moskowitz), not {text!r}")
    return value


def sea_line(gamma: float | None, heading: float = HEAD_SEAS, spreading: float = 0.0) -> str:
    """What the sea is, for the caption and operability.json (heading in rad, `spreading` the
    exponent n of cos^n, 0 long-crested).

    Parameters
    ----------
    gamma : float, optional
        The fixed gamma; None: DNV-RP-C205's per cell.
    heading : float
        Wave heading, rad (pi head seas).
    spreading : float
        The exponent n of cos^n, 0 long-crested.
    """
    spectrum = ("JONSWAP with gamma(Hs, Tp) of DNV-RP-C205 §3.5.5.5 (5 for Tp/sqrt(Hs) <= 3.6, exp(5.75 - 1.15 "
                "Tp/sqrt(Hs)) to 5, 1 beyond)" if gamma is None else f"JONSWAP gamma {gamma:g}")
    seas = "head seas" if abs(heading - HEAD_SEAS) < 1e-9 else f"heading {math.degrees(heading):g} deg"
    crests = (f"short-crested (cos^{spreading:g} spreading about the heading, DNV-RP-C205 §3.5.8)" if spreading > 0
              else "long-crested")
    return f"sea: {spectrum}, {crests}, {seas}"


def vessel_parameters(vessel: str, heading_deg: float, base_point_x: float,
                      spreading: float = 0.0) -> tuple[dict, str]:
    """(BaseMotion overrides, the label) of --vessel box|generic|CSV, --heading (deg),
    --base-point-x (m) and --spreading (n of cos^n, 0 long-crested); ValueError for a table that
    cannot be read or does not cover the spread sea's headings.

    Parameters
    ----------
    vessel : str
        "box", "generic" or the path of an RAO table CSV.
    heading_deg : float
        Wave heading, deg (180 head seas).
    base_point_x : float
        The base point forward of the RAOs' reference point, m full scale.
    spreading : float
        The exponent n of cos^n, 0 long-crested.
    """
    if not (spreading >= 0 and math.isfinite(spreading)):
        raise ValueError(f"--spreading takes n >= 0 of cos^n (0: long-crested), not {spreading!r}")
    overrides = {"BaseMotion.heading": math.radians(heading_deg), "BaseMotion.base_point_x": base_point_x,
                 "BaseMotion.spreading_exponent": spreading}
    if vessel == "generic" and (abs(heading_deg - 180.0) > 1e-9 or spreading > 0):
        raise ValueError(f"--vessel generic is for long-crested head seas only (--heading 180, no --spreading), "
                         f"not {heading_deg:g} deg, spreading {spreading:g}")
    if vessel in VESSELS:
        overrides["BaseMotion.rao_model"] = VESSELS[vessel]
        label = vessel
    else:
        path = Path(vessel)
        if not path.is_file():
            raise ValueError(f"--vessel takes box, generic or an RAO table CSV, not {vessel!r} (no such file)")
        text = path.read_text()
        table = RaoTable(text, str(path))   # its mistakes here, before any run
        if spreading > 0:   # every direction a spread sea can draw
            directions = math.radians(heading_deg) + np.linspace(-0.5 * math.pi, 0.5 * math.pi, 181)
            table.raos(np.ones(len(directions)), directions)
        else:
            table.raos([1.0], math.radians(heading_deg))
        overrides.update({"BaseMotion.rao_model": 2, "BaseMotion.rao_table": text})
        label = f"RAO table {path.name}"
    return overrides, label


def vessel_line(system: System, overrides: dict, label: str) -> str:
    """What the vessel is, for the caption and operability.json.

    Parameters
    ----------
    system : System
        The SSP's system.
    overrides : dict
        {"Instance.variable": value} of every case.
    label : str
        The vessel's label (vessel_parameters'): box, generic or an RAO table's file.
    """
    def value(name):
        return sea_parameter(system, overrides, name)
    where = (f"base point {value('base_point_x'):g} m forward of the RAOs' reference point"
             if value("base_point_x") else "base point at the RAOs' reference point")
    if label == "box":
        return (f"vessel: box hull L {value('vessel_length'):g} m, B {value('vessel_breadth'):g} m, T "
                f"{value('vessel_draft'):g} m, C_B {value('block_coefficient'):g} (Jensen, Mansour & Olsen 2004 "
                f"closed form, zero speed), {where}")
    if label == "generic":
        return (f"vessel: the generic RAO model (sinc x resonance, L {value('vessel_length'):g} m; not a "
                f"seakeeping prediction), {where}")
    return f"vessel: {label}, {where}"


def sea_parameter(system: System, overrides: dict, name: str) -> float:
    """BaseMotion's `name`: an override, else the system's binding, else the FMU's default.

    Parameters
    ----------
    system : System
        The SSP's system.
    overrides : dict
        {"Instance.variable": value} of every case.
    name : str
        The BaseMotion parameter.
    """
    if f"BaseMotion.{name}" in overrides:
        return float(overrides[f"BaseMotion.{name}"])
    bound = {p.name: p.value for c in system.components if c.name == "BaseMotion" for p in c.parameters}
    if name in bound:
        return float(bound[name])
    return float(next(p.start for p in slave_class("BaseMotion").ports() if p.name == name))


def settled_start(system: System, t0: float, t1: float) -> float:
    """Start (s) of the settled record of a run over [t0, t1]: SETTLE after the last switch-on
    (a t_on binding) inside the run, else t0 + SETTLE; t0 when that leaves nothing.

    Parameters
    ----------
    system : System
        The run's system (its t_on bindings).
    t0, t1 : float
        The run's start and end, s.
    """
    switches = [float(p.value) for c in system.components for p in c.parameters
                if p.name == "t_on" and t0 < float(p.value) < t1]
    start = max([t0, *switches]) + SETTLE
    return start if start < t1 else t0


def moment_column(channel: str, stat: str, unit: str) -> str:
    """The sweep table's column of a channel's statistic, "<channel> <stat> [<unit>]".

    Parameters
    ----------
    channel : str
        A key of CHANNELS, or "actuator <k> travel".
    stat : str
        The statistic, e.g. "m0" or "m0 first half".
    unit : str
        Its unit, e.g. "m^2".
    """
    return f"{channel} {stat} [{unit}]"


def record_moments(result: Result) -> dict:
    """The settled record's spectral moments at rig scale (SI), the sweep's extra columns: per
    residual channel and actuator travel (l_k minus its nominal length) the mean, m0 and m2; per
    residual channel m0 of each half of the record.

    Parameters
    ----------
    result : Result
        The case's result in memory.
    """
    system = result.system
    t = result["time"]
    settled = t >= settled_start(system, float(t[0]), float(t[-1]))
    half = t >= 0.5 * (t[settled][0] + t[-1])
    name = platform_name(system)
    dt = float(np.median(np.diff(t)))
    band = WAVE_BAND * 2.0 * math.pi / sea_parameter(system, result.parameters, "Tp") * math.sqrt(
        sea_parameter(system, result.parameters, "froude_scale"))   # rad/s at the rig
    out = {}
    for channel, (signal, derivative, unit, _) in CHANNELS.items():
        x = result[f"{name}.{signal}"]
        if derivative is None:
            def of(part):
                return st.band_moments(x[part], dt, band)
        else:
            dx = result[f"{name}.{derivative}"]

            def of(part):
                return st.moments(x[part], dx[part])
        whole = of(settled)
        out[moment_column(channel, "mean", unit)] = whole.mean
        out[moment_column(channel, "m0", SQUARED[unit][0])] = whole.m0
        out[moment_column(channel, "m2", SQUARED[unit][1])] = whole.m2
        for label, part in (("first half", settled & ~half), ("second half", half)):
            out[moment_column(channel, f"m0 {label}", SQUARED[unit][0])] = of(part).m0
    p = platform_parameters(system, name, result.parameters)
    nominal = lengths(0.0, 0.0, 0.0, 0.0, p["R"], p["a"], p["h"])
    for k in ACTUATORS:
        travel = result[f"{name}.l{k}"][settled] - nominal[k - 1]
        m = st.moments(travel, result[f"{name}.l{k}_dot"][settled])
        out[moment_column(f"actuator {k} travel", "mean", "m")] = m.mean
        out[moment_column(f"actuator {k} travel", "m0", "m^2")] = m.m0
        out[moment_column(f"actuator {k} travel", "m2", "m^2/s^2")] = m.m2
    out["stroke [m]"] = float(p["stroke"])
    out["settled record [s]"] = float(t[-1] - t[settled][0])
    return out
