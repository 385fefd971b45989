"""Operability of the sea scenario over full-scale Hs x Tp: a sweep preset, the per-cell
statistics, heatmaps, and the workability of a wave scatter diagram.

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
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..api import Result
from ..core.kinematics import lengths
from ..core.raos import GRAVITY, HEAD_SEAS, RaoTable
from ..core.sea import IrregularSea, dnv_peak_enhancement
from ..fmi.registry import slave_class
from ..ssp.model import System
from ..summary import platform_name, platform_parameters
from . import statistics as st
from .cases import grid
from .store import OK, STATUS

if TYPE_CHECKING:   # pandas is imported by an operability run only, not at the command line's start-up
    import pandas as pd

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
EXPOSURE = 3 * 3600.0  # s full scale, the default exposure
TOLERANCE = 0.2        # the largest disagreement of seeds' and halves' sigmas a converged cell shows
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
# the display unit of each channel at full scale and the factor from SI to it
DISPLAY = {"heave": ("m", 1.0), "pitch": ("deg", math.degrees(1.0)), "heave velocity": ("m/s", 1.0),
           "pitch velocity": ("deg/s", math.degrees(1.0)), "heave acceleration": ("m/s^2", 1.0),
           "pitch acceleration": ("deg/s^2", math.degrees(1.0))}
# The default limits at full scale (m, deg, m/s, deg/s, m/s^2, deg/s^2; None: not limited), stated in every
# output (docs/sweep.md "Criteria"); an operation's own criteria replace them. The motions' are this product's
# choices for a motion-compensated access deck; the heave acceleration's is NORDFORSK (1987)'s RMS criterion
# for heavy manual work, 0.15 g (as tabulated by Faltinsen 1990, Sea Loads on Ships and Offshore Structures).
DEFAULT_LIMITS = {"heave": 0.5, "pitch": 1.0, "heave velocity": 0.5, "pitch velocity": None,
                  "heave acceleration": 0.15 * GRAVITY, "pitch acceleration": None}
END_STOP_RISK = 1.0    # %, the default largest end-stop probability within the exposure
RIG_DISPLAY = {"heave": ("mm", 1e3), "pitch": ("deg", math.degrees(1.0)), "heave velocity": ("mm/s", 1e3),
               "pitch velocity": ("deg/s", math.degrees(1.0)), "heave acceleration": ("m/s^2", 1.0),
               "pitch acceleration": ("deg/s^2", math.degrees(1.0))}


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


def _column(channel: str, stat: str, unit: str) -> str:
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
        out[_column(channel, "mean", unit)] = whole.mean
        out[_column(channel, "m0", SQUARED[unit][0])] = whole.m0
        out[_column(channel, "m2", SQUARED[unit][1])] = whole.m2
        for label, part in (("first half", settled & ~half), ("second half", half)):
            out[_column(channel, f"m0 {label}", SQUARED[unit][0])] = of(part).m0
    p = platform_parameters(system, name, result.parameters)
    nominal = lengths(0.0, 0.0, 0.0, 0.0, p["R"], p["a"], p["h"])
    for k in ACTUATORS:
        travel = result[f"{name}.l{k}"][settled] - nominal[k - 1]
        m = st.moments(travel, result[f"{name}.l{k}_dot"][settled])
        out[_column(f"actuator {k} travel", "mean", "m")] = m.mean
        out[_column(f"actuator {k} travel", "m0", "m^2")] = m.m0
        out[_column(f"actuator {k} travel", "m2", "m^2/s^2")] = m.m2
    out["stroke [m]"] = float(p["stroke"])
    out["settled record [s]"] = float(t[-1] - t[settled][0])
    return out


@dataclass
class Criteria:
    """What a cell may reach, at full scale: `limits` {channel: limit or None (not limited)} in
    DISPLAY's units (m, deg, m/s, deg/s, m/s^2, deg/s^2); the motions' statistic ("mpm" over the
    exposure or "significant"), the accelerations' always their RMS in the wave band; the end-stop
    risk (a probability) within the exposure (s, full scale); the tolerance of the convergence
    flag; the Froude scale lambda.

    Parameters
    ----------
    limits : dict of str to float or None
        {channel: limit} at full scale in DISPLAY's units; None: not limited.
    end_stop_risk : float
        The largest end-stop probability within the exposure, 1 (a share, not %).
    exposure : float
        The exposure, s full scale.
    froude_scale : float
        lambda.
    statistic : str
        The motions' statistic, "mpm" or "significant".
    tolerance : float
        The convergence flag's tolerance, a share of the sigmas' mean.
    """
    limits: dict[str, float | None]
    end_stop_risk: float
    exposure: float
    froude_scale: float
    statistic: str = "mpm"
    tolerance: float = TOLERANCE

    @classmethod
    def given(cls, limits: dict[str, float], end_stop_risk_percent: float, exposure_hours: float,
              froude_scale: float, scale: str = "full", statistic: str = "mpm",
              tolerance_percent: float = 100 * TOLERANCE) -> "Criteria":
        """Criteria from limits as a user gives them: a channel not given takes DEFAULT_LIMITS (full
        scale); ValueError for an unknown channel, scale or statistic or a value out of range.

        Parameters
        ----------
        limits : dict of str to float
            Channel -> limit on its residual motion, at `scale`: "full" in DISPLAY's units, "rig" in
            RIG_DISPLAY's units at the rig (converted by Froude); inf for not limited.
        end_stop_risk_percent : float
            The largest accepted probability that either actuator leaves its stroke within the
            exposure, %.
        exposure_hours : float
            The exposure the MPM and the end-stop risk refer to, h at full scale.
        froude_scale : float
            The rig's Froude scale lambda (1:lambda).
        scale : str
            "full" or "rig": the scale `limits` are given at.
        statistic : str
            "mpm" (most probable maximum over the exposure) or "significant" (2 sigma).
        tolerance_percent : float
            The convergence flag's tolerance: how far the seeds' and record halves' sigmas may
            differ, % of their mean.
        """
        if scale not in ("rig", "full"):
            raise ValueError(f"the limits' scale is rig or full, not {scale!r}")
        if statistic not in ("mpm", "significant"):
            raise ValueError(f"the statistic is mpm or significant, not {statistic!r}")
        unknown = sorted(set(limits) - set(CHANNELS))
        if unknown:
            raise ValueError(f"no such channel {unknown[0]!r} (channels: {', '.join(CHANNELS)})")
        for what, value in {**limits, "end-stop risk": end_stop_risk_percent, "exposure": exposure_hours,
                            "tolerance": tolerance_percent}.items():
            if math.isnan(value) or value < 0 or (math.isinf(value) and what not in CHANNELS):
                raise ValueError(f"the {what} limit must be a finite number >= 0, not {value!r}")
        if not exposure_hours > 0:
            raise ValueError(f"the exposure must be > 0 h, not {exposure_hours!r}")
        full = dict(DEFAULT_LIMITS)
        for channel, value in limits.items():
            if scale == "rig":
                value *= DISPLAY[channel][1] / RIG_DISPLAY[channel][1] * froude_scale ** (CHANNELS[channel][3] / 2)
            full[channel] = None if math.isinf(value) else value
        return cls(full, end_stop_risk_percent / 100, exposure_hours * 3600.0, froude_scale, statistic,
                   tolerance_percent / 100)

    def limit(self, channel: str) -> float | None:
        """The full-scale limit on a channel's residual, in DISPLAY's unit; None when not limited.

        Parameters
        ----------
        channel : str
            A key of CHANNELS.
        """
        return self.limits[channel]

    def lines(self) -> list[str]:
        """The criteria as report lines: each channel's limit, the end-stop risk and the statistics."""
        what = (f"MPM over {self.exposure / 3600:g} h full scale" if self.statistic == "mpm"
                else "significant amplitude (2 sigma)")
        out = []
        for channel in CHANNELS:
            unit, _ = DISPLAY[channel]
            value = self.limit(channel)
            statistic = (f"RMS in the wave band (<= {WAVE_BAND:g} omega_p)" if channel in ACCELERATIONS else what)
            source = " (0.15 g, NORDFORSK 1987)" if channel in ACCELERATIONS and value == DEFAULT_LIMITS[channel] \
                else ""
            out.append(f"residual {channel} {statistic} <= {value:.4g} {unit} full scale{source}" if value is not None
                       else f"residual {channel}: not limited")
        out.append(f"end-stop risk (either actuator leaves the stroke within {self.exposure / 3600:g} h full "
                   f"scale) <= {100 * self.end_stop_risk:g} %")
        out.append(f"statistics of the seeds' pooled spectral moments, plus |mean|, Froude scale "
                   f"1:{self.froude_scale:g}; converged: seeds and record halves agree in sigma within "
                   f"{100 * self.tolerance:g} %")
        return out


def _cell_statistics(ran: pd.DataFrame, criteria: Criteria) -> dict:
    """A cell's statistics from its seeds' rows (module docstring)."""
    lam = criteria.froude_scale
    exposure = criteria.exposure / math.sqrt(lam)   # at rig scale
    row, spread = {}, []
    utilisation = 0.0
    for channel, (_, _, unit, power) in CHANNELS.items():
        mean = ran[_column(channel, "mean", unit)].to_numpy(float)
        m0 = ran[_column(channel, "m0", SQUARED[unit][0])].to_numpy(float)
        m2 = ran[_column(channel, "m2", SQUARED[unit][1])].to_numpy(float)
        pooled = st.Moments(float(np.mean(np.abs(mean))), float(np.mean(m0)), float(np.mean(m2)))
        display, factor = DISPLAY[channel]
        scale = factor * lam ** (power / 2)
        significant = (abs(pooled.mean) + st.significant_amplitude(pooled)) * scale
        most_probable = (abs(pooled.mean) + st.mpm(pooled, exposure)) * scale
        row[f"{channel} significant [{display}]"] = significant
        row[f"{channel} MPM [{display}]"] = most_probable
        if channel in ACCELERATIONS:
            row[f"{channel} RMS [{display}]"] = st.rms(pooled) * scale
        sigmas = np.sqrt(np.concatenate((m0, ran[_column(channel, "m0 first half", SQUARED[unit][0])].to_numpy(float),
                                         ran[_column(channel, "m0 second half", SQUARED[unit][0])].to_numpy(float))))
        disagreement = float((sigmas.max() - sigmas.min()) / np.mean(sigmas)) if np.mean(sigmas) > 0 else 0.0
        row[f"{channel} uncertainty [%]"] = 100 * disagreement
        limit = criteria.limit(channel)
        if limit is not None:
            value = (st.rms(pooled) * scale if channel in ACCELERATIONS
                     else most_probable if criteria.statistic == "mpm" else significant)
            utilisation = max(utilisation, value / limit if limit > 0 else (math.inf if value > 0 else 0.0))
            spread.append(disagreement)
    rates = []
    for k in ACTUATORS:
        m = st.Moments(float(ran[_column(f"actuator {k} travel", "mean", "m")].mean()),
                       float(ran[_column(f"actuator {k} travel", "m0", "m^2")].mean()),
                       float(ran[_column(f"actuator {k} travel", "m2", "m^2/s^2")].mean()))
        rates.append(st.upcrossing_rate(m, float(ran["stroke [m]"].iloc[0])))
    hit = bool((ran[_alarm(ran)].to_numpy(float) > 0).any())
    row["end-stop risk [%]"] = 100.0 if hit else 100 * st.exceedance_probability(rates, exposure)
    row["utilisation"] = utilisation
    row["uncertainty [%]"] = 100 * max(spread, default=0.0)
    row["converged"] = bool(max(spread, default=0.0) <= criteria.tolerance)
    return row


def _alarm(frame: pd.DataFrame) -> str:
    found = [c for c in frame.columns if str(c).startswith(ALARM)]
    if not found:
        raise ValueError(f"the sweep table has no column {ALARM}...")
    return found[0]


def cell_table(frame: pd.DataFrame, criteria: Criteria) -> pd.DataFrame:
    """One row per (Hs, Tp) of a sweep table: seeds, failed, per channel the significant value,
    the MPM (full scale) and the uncertainty, the end-stop risk (%), the utilisation (the
    largest statistic / limit), the uncertainty (%), converged, the mean attenuations (%) and
    operable. ValueError for a table made without the moments (an older release's).

    Parameters
    ----------
    frame : pandas.DataFrame
        The sweep's result table (record_moments' columns among them).
    criteria : Criteria
        What a cell may reach.
    """
    ran = frame[frame[STATUS] == OK]
    needed = [_column(channel, "m0", SQUARED[unit][0]) for channel, (_, _, unit, _) in CHANNELS.items()]
    if len(ran) and (any(c not in frame.columns for c in needed) or ran[needed].isna().any().any()):
        raise ValueError("the sweep table has rows without the spectral moments of every channel (made by an older "
                         "release): start a new one")
    out = []
    for (hs, tp), group in frame.groupby([HS, TP], sort=True):
        ran = group[group[STATUS] == OK]
        row = {HS: hs, TP: tp, "seeds": len(group), "failed": int((group[STATUS] != OK).sum())}
        if GAMMA in group:
            row["gamma"] = float(group[GAMMA].iloc[0])
        row["converged"] = False   # a cell where no case ran has nothing to converge
        if len(ran):
            row.update(_cell_statistics(ran, criteria))
            for label, prefix in (("heave", HEAVE_ATT), ("pitch", PITCH_ATT)):
                found = [c for c in frame.columns if str(c).startswith(prefix)]
                row[f"{label} attenuation [%]"] = float(ran[found[0]].mean()) if found else math.nan
        row["operable"] = bool(row["failed"] == 0 and len(ran) and row["utilisation"] <= 1
                               and row["end-stop risk [%]"] <= 100 * criteria.end_stop_risk)
        out.append(row)
    import pandas as pd   # heavy: see the TYPE_CHECKING import
    return pd.DataFrame(out)


PANELS = (("heave MPM [m]", "residual heave MPM, m full scale"), ("pitch MPM [deg]", "residual pitch MPM, deg"),
          ("heave velocity MPM [m/s]", "residual heave velocity MPM, m/s"),
          ("pitch velocity MPM [deg/s]", "residual pitch rate MPM, deg/s"),
          ("heave acceleration RMS [m/s^2]", "residual heave acceleration RMS (wave band), m/s^2"),
          ("pitch acceleration RMS [deg/s^2]", "residual pitch acceleration RMS (wave band), deg/s^2"),
          ("end-stop risk [%]", "end-stop risk within the exposure, %"),
          ("utilisation", "utilisation (statistic / limit)"),
          ("uncertainty [%]", "uncertainty: seeds' and halves' sigmas, %"),
          ("operable", "operable (1) within the limits"))


def _grid_of(cells: pd.DataFrame, column: str):
    hs, tp = np.unique(cells[HS]), np.unique(cells[TP])
    values = np.full((len(hs), len(tp)), np.nan)
    for _, row in cells.iterrows():
        values[np.searchsorted(hs, row[HS]), np.searchsorted(tp, row[TP])] = float(row.get(column, math.nan))
    return hs, tp, values


def heatmaps(cells: pd.DataFrame, caption: list[str], path: str | Path) -> Path:
    """The PNG of the cell table's maps over Tp (x) and Hs (y), full scale, the operability
    boundary (where the limits are reached) drawn on each; `caption` (what the map is: record,
    exposure, spectrum, vessel, criteria) under them.

    Parameters
    ----------
    cells : pandas.DataFrame
        The cell table (cell_table's).
    caption : list of str
        The caption's lines.
    path : str or Path
        The PNG written.
    """
    from matplotlib.figure import Figure   # heavy: imported by a drawing only
    figure = Figure(figsize=(20, 8.5 + 0.17 * len(caption)), layout="constrained")
    axes = figure.subplots(2, 5)
    hs, tp, operable = _grid_of(cells, "operable")
    unconverged = [(row[TP], row[HS]) for _, row in cells.iterrows() if not row.get("converged", True)]
    for ax, (column, title) in zip(axes.flat, PANELS):
        _, _, values = _grid_of(cells, column)
        mesh = ax.pcolormesh(tp, hs, values, shading="nearest", cmap="RdYlGn" if column == "operable" else "viridis")
        figure.colorbar(mesh, ax=ax)
        if len(hs) > 1 and len(tp) > 1 and 0 < np.nansum(operable) < operable.size:
            ax.contour(tp, hs, operable, levels=[0.5], colors="k", linewidths=2, linestyles="--")
        for x, y in unconverged:
            ax.plot(x, y, "x", color="w", markersize=8, markeredgewidth=2)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("Tp full scale, s")
        ax.set_ylabel("Hs full scale, m")
    figure.suptitle("Operability (dashed: the limit contour; x: not converged)", fontsize=11)
    figure.supxlabel("\n".join(caption), fontsize=8, ha="left", x=0.01)
    figure.savefig(path, dpi=80)
    return Path(path)
