"""What a run did, at a glance: the summary `dynplat simulate` prints after every run.

It works for any system: the Platform is the component whose FMU is Platform.fmu (else the
instance named Platform); the base motion is what the SSP connects into the Platform's inputs
y, phi (and their rates), with the connections' linear transformations applied, so a vendor
vessel behind an adapter is read as the Platform sees it. Without a system the columns
`Platform.*` and `BaseMotion.*` (else `VesselAdapter.*`) are read. Whatever the result does
not hold, the summary names as unknown instead of guessing.

Shares are fractions of the recorded samples of the whole run; RMS values are about zero (x and
theta are measured from the desired mean position, y and phi from the base's datum) over the
settled window (`settled_from`: after the last switch-on, so that a start-up transient does not
pass for a residual). The warnings look at the whole run.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .core.kinematics import lengths
from .fmi.registry import slave_class

PLATFORM, ESTIMATOR = "Platform", "BaseEstimator"
FALLBACK_BASES = ("BaseMotion", "VesselAdapter")
GEOMETRY = ("R", "a", "h", "stroke", "V_max")    # the Platform parameters the summary needs
ESTIMATES = {"y": "y_est", "y_dot": "y_dot_est", "phi": "phi_est", "phi_dot": "phi_dot_est"}
SATURATION_SHARE = 0.01   # amplifier at its limit for more than 1 % of the run: a warning
SHIP_PITCH_MAX = 0.35     # rad (20 deg): no ship pitches more; larger values are degrees read as rad
SETTLE_SHARE = 0.1        # of the run: the settled window starts this long after the last switch-on
SETTLE_MIN = 1.5          # s, and at least this long
FULL_SCALE_RATIO = 4.0    # base heave p-p at least 4 full strokes: a full-scale motion, not a sign slip
# The base's mean over the settled window within this share of its RMS: the window holds whole
# cycles, so the platform's mean there is an offset and not a part of a cycle.
WHOLE_CYCLES_MEAN = 0.1
# The platform's motion (RMS about its drift line) against the base's RMS, where the residual is
# larger than the base's: above SIGN_SLIP_RATIO it is driven against the compensation (a sign slip
# gives about 2), down to STILL_RATIO it rides with the base (about 1: nothing cancels the base),
# below that it is still and its offset or drift is the residual.
SIGN_SLIP_RATIO = 1.5
STILL_RATIO = 0.5
SCALE_DOC = "docs/vendor_vessel.md"


@dataclass
class Channel:
    """Heave (m) or pitch (rad): the platform's residual against the base motion."""
    residual_rms: float | None = None           # RMS of the platform's position (m or rad)
    residual_mean: float | None = None          # the least-squares line through the platform's position:
    residual_drift: float | None = None         # its mean and slope (per s), an offset and a drift,
    residual_motion: float | None = None        # and the RMS about it, the platform's motion
    residual_peak: float | None = None          # max |platform|
    residual_peak_to_peak: float | None = None  # max - min of the platform's position
    base_rms: float | None = None               # the base motion's RMS,
    base_mean: float | None = None              # mean
    base_peak_to_peak: float | None = None      # and max - min
    attenuation: float | None = None        # 1 - RMS(platform) / RMS(base)


@dataclass
class RunSummary:
    """The figures of one run (SI units; shares as fractions of the recorded samples).
    None means the result does not hold what the figure needs; `unknown` says what."""
    simulated_time: float                   # s, the run's span
    wall_time: float | None                 # s of wall clock (None: not measured)
    real_time_factor: float | None          # wall time / simulated time, the project's RTF: < 1 is faster than real time
    stroke: float                           # m, about the nominal actuator length
    V_max: float                            # V
    stroke_alarm_share: float | None = None  # of the samples with Platform.stroke_alarm set
    stroke_alarm_first: float | None = None  # s, first instant on an end stop
    end_stops: dict = field(default_factory=dict)    # actuator -> {"share", "first"} (only those that hit)
    saturation_share: dict = field(default_factory=dict)   # actuator -> share at +-V_max
    settled_from: float | None = None        # s: residual, attenuation and estimator error are over [settled_from, end]
    heave: Channel = field(default_factory=Channel)   # the residual in heave (m)
    pitch: Channel = field(default_factory=Channel)   # and in pitch (rad)
    estimator_rms_error: dict = field(default_factory=dict)  # y, y_dot, phi, phi_dot -> RMS(estimate - truth)
    warnings: list[str] = field(default_factory=list)   # what the run's figures warn of, in plain words
    unknown: list[str] = field(default_factory=list)    # the figures the result cannot give, and why

    def to_dict(self) -> dict:
        """The summary as a dictionary of its fields (for JSON)."""
        return asdict(self)

    def lines(self) -> list[str]:
        """The summary for the terminal, one figure per line, warnings last."""
        speed = (f" (wall {self.wall_time:.3g} s, RTF {self.real_time_factor:.3g})"
                 if self.real_time_factor is not None else "")
        out = [f"simulated {self.simulated_time:.6g} s{speed}"]
        if self.stroke_alarm_share is not None:
            first = f", first at {self.stroke_alarm_first:.4g} s" if self.stroke_alarm_first is not None else ""
            which = "".join(f"; actuator {k} {_pct(v['share'])} from {v['first']:.4g} s"
                            for k, v in self.end_stops.items())
            out.append(f"stroke alarm (±{_mm(self.stroke)}): {_pct(self.stroke_alarm_share)} of the run{first}{which}")
        if self.saturation_share:
            out.append(f"amplifier at ±{self.V_max:g} V: " + ", ".join(
                f"actuator {k} {_pct(v)}" for k, v in self.saturation_share.items()))
        for label, c, show in (("heave", self.heave, _mm), ("pitch", self.pitch, _deg)):
            parts = []
            if c.residual_rms is not None:
                parts.append(f"residual RMS {show(c.residual_rms)} (mean {show(c.residual_mean)}), "
                             f"max {show(c.residual_peak)}, p-p {show(c.residual_peak_to_peak)}")
            if c.base_rms is not None:
                parts.append(f"base RMS {show(c.base_rms)}, p-p {show(c.base_peak_to_peak)}")
            if c.attenuation is not None:
                parts.append(f"RMS attenuation {_pct(c.attenuation)}")
            if parts:
                out.append(f"{label} from {self.settled_from:.4g} s: " + "; ".join(parts))
        if self.estimator_rms_error:
            units = {"y": _mm, "y_dot": lambda v: f"{v * 1e3:.3g} mm/s", "phi": _deg,
                     "phi_dot": lambda v: f"{math.degrees(v):.3g} deg/s"}
            out.append(f"base estimator RMS error from {self.settled_from:.4g} s: " + ", ".join(
                f"{k} {units[k](v)}" for k, v in self.estimator_rms_error.items()))
        out += [f"cannot tell: {u}" for u in self.unknown]
        out += [f"WARNING: {w}" for w in self.warnings]
        return out


def _pct(share: float) -> str:
    return f"{share * 100:.3g} %"


def _mm(metres: float) -> str:
    """A length in mm, or in m from 1 m on (a full-scale motion)."""
    return f"{metres:.3g} m" if abs(metres) >= 1 else f"{metres * 1e3:.3g} mm"


def _deg(rad: float) -> str:
    return f"{math.degrees(rad):.3g} deg"


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v ** 2)))


def platform_name(system) -> str:
    """The instance name of the Platform in `system`: the component whose FMU is Platform.fmu,
    else "Platform".

    Parameters
    ----------
    system : System or None
        The run's system.
    """
    if system is None:
        return PLATFORM
    for c in system.components:
        if Path(c.source).stem == PLATFORM:
            return c.name
    return PLATFORM


def platform_parameters(system, name: str, overrides: dict | None = None,
                        names: tuple[str, ...] = GEOMETRY) -> dict[str, float]:
    """The Platform parameters `names` of instance `name`: the run's overrides, else the system's
    binding, else the FMU's default.

    Parameters
    ----------
    system : System or None
        The run's system.
    name : str
        The Platform's instance name (platform_name).
    overrides : dict or None
        The run's {"Instance.variable": value}.
    names : tuple of str
        The parameters wanted.
    """
    ports = {p.name: p.start for p in slave_class(PLATFORM).ports() if p.name in names}
    if system is not None and any(c.name == name for c in system.components):
        ports.update({p.name: p.value for p in system.component(name).parameters if p.name in names})
    for key, value in (overrides or {}).items():
        instance, _, variable = key.partition(".")
        if instance == name and variable in names:
            ports[variable] = value
    return {k: float(v) for k, v in ports.items()}


def _base_signal(result, system, platform: str, port: str, unknown: list[str]):
    """The Platform's base input `port` over the run as the Platform sees it, or None."""
    if system is None:
        for instance in FALLBACK_BASES:
            if f"{instance}.{port}" in result:
                return result[f"{instance}.{port}"]
        unknown.append(f"the base {port} (no column {' or '.join(f'{i}.{port}' for i in FALLBACK_BASES)})")
        return None
    connection = next((c for c in system.connections if (c.end_element, c.end_connector) == (platform, port)), None)
    if connection is None:
        unknown.append(f"the base {port} (nothing is connected to {platform}.{port})")
        return None
    column = f"{connection.start_element}.{connection.start_connector}"
    if column not in result:
        unknown.append(f"the base {port} ({column} is not recorded)")
        return None
    units = [next((k.unit for k in system.component(e).connectors if k.name == n), None)
             for e, n in ((connection.start_element, connection.start_connector), (platform, port))]
    if None not in units and units[0] != units[1] and not connection.suppress_unit_conversion:
        unknown.append(f"the base {port} ({column} -> {platform}.{port} converts {units[0]} to {units[1]})")
        return None
    t = connection.transformation
    return result[column] if t is None else t.factor * result[column] + t.offset


def summarize(result: dict[str, np.ndarray], system=None, wall_time: float | None = None,
              overrides: dict | None = None) -> RunSummary:
    """The summary of one run.

    Parameters
    ----------
    result : {column: samples}, a result CSV as master.result.load reads it (time in s).
    system : the ssp.model.System that ran, or None to read the columns by their usual names.
    wall_time : s the run took, or None.
    overrides : the run's --set values {"Instance.variable": value}; the Platform's R, a, h,
        stroke and V_max among them take precedence over the system's bindings.
    """
    t = result["time"]
    simulated = float(t[-1] - t[0])
    name = platform_name(system)
    p = platform_parameters(system, name, overrides)
    out = RunSummary(simulated, wall_time, wall_time / simulated if wall_time and simulated > 0 else None, p["stroke"], p["V_max"])
    unknown = out.unknown
    _end_stops(out, result, name, p, t)
    for k in (1, 2):
        column = f"{name}.V{k}_applied"
        if column in result:
            out.saturation_share[k] = float(np.mean(np.abs(result[column]) >= p["V_max"] * (1 - 1e-9)))
        else:
            unknown.append(f"amplifier saturation of actuator {k} ({column} is not recorded)")
    base = {port: _base_signal(result, system, name, port, unknown) for port in ESTIMATES}
    out.settled_from = settled_from(system, float(t[0]), float(t[-1]))
    settled = t >= out.settled_from
    for channel, platform, port in ((out.heave, "x", "y"), (out.pitch, "theta", "phi")):
        column = f"{name}.{platform}"
        if column in result:
            residual = result[column][settled]
            channel.residual_rms = _rms(residual)
            channel.residual_mean, channel.residual_drift, channel.residual_motion = _line_fit(t[settled], residual)
            channel.residual_peak = float(np.max(np.abs(residual)))
            channel.residual_peak_to_peak = float(np.ptp(residual))
        else:
            unknown.append(f"the platform's {platform} ({column} is not recorded)")
        if base[port] is not None:
            channel.base_rms = _rms(base[port][settled])
            channel.base_mean = float(np.mean(base[port][settled]))
            channel.base_peak_to_peak = float(np.ptp(base[port][settled]))
            if channel.residual_rms is not None and channel.base_rms > 0:
                channel.attenuation = 1 - channel.residual_rms / channel.base_rms
    estimator = _estimator_name(system)
    for truth, estimate in ESTIMATES.items():
        column = f"{estimator}.{estimate}"
        if column in result and base[truth] is not None:
            out.estimator_rms_error[truth] = _rms((result[column] - base[truth])[settled])
    out.warnings = _warnings(out, base)
    return out


def _line_fit(t: np.ndarray, x: np.ndarray) -> tuple[float, float, float]:
    """(mean, slope per s, RMS about the line) of the least-squares line through x(t)."""
    if len(t) < 2:
        return float(np.mean(x)), 0.0, 0.0
    slope, mean = np.polyfit(t - np.mean(t), x, 1)
    return float(mean), float(slope), _rms(x - mean - slope * (t - np.mean(t)))


def settled_from(system, t0: float, t1: float) -> float:
    """Start (s) of the settled window of a run over [t0, t1]: max(SETTLE_MIN, SETTLE_SHARE of the
    run) after the last block switch-on (a t_on binding) or scenario event inside the run; t0
    when that leaves nothing, or when `system` is None.

    Parameters
    ----------
    system : System or None
        The run's system.
    t0, t1 : float
        The run's span, s.
    """
    if system is None:
        return t0
    switches = [float(p.value) for c in system.components for p in c.parameters
                if p.name == "t_on" and t0 < float(p.value) < t1]
    switches += [float(e.time) for e in system.events if t0 < e.time < t1]
    start = max([t0, *switches]) + max(SETTLE_MIN, SETTLE_SHARE * (t1 - t0))
    return start if start < t1 else t0


def _estimator_name(system) -> str:
    if system is None:
        return ESTIMATOR
    return next((c.name for c in system.components if Path(c.source).stem == ESTIMATOR), ESTIMATOR)


def _end_stops(out: RunSummary, result, name: str, p: dict, t: np.ndarray) -> None:
    """Stroke-alarm share and first instant; which actuator from l1, l2 against the nominal
    lengths (the plant's: X = Y = 0) and the stroke."""
    nominal = lengths(0.0, 0.0, 0.0, 0.0, p["R"], p["a"], p["h"])
    on_stop = {}
    for k in (1, 2):
        column = f"{name}.l{k}"
        if column in result:
            on_stop[k] = np.abs(result[column] - nominal[k - 1]) > p["stroke"]
        else:
            out.unknown.append(f"which actuator is on its end stop ({column} is not recorded)")
    for k, stop in on_stop.items():
        if stop.any():
            out.end_stops[k] = {"share": float(np.mean(stop)), "first": float(t[np.argmax(stop)])}
    alarm_column = f"{name}.stroke_alarm"
    if alarm_column in result:
        alarm = result[alarm_column] > 0.5
    elif len(on_stop) == 2:
        alarm = on_stop[1] | on_stop[2]
    else:
        out.unknown.append(f"the stroke alarm ({alarm_column} is not recorded)")
        return
    out.stroke_alarm_share = float(np.mean(alarm))
    out.stroke_alarm_first = float(t[np.argmax(alarm)]) if alarm.any() else None


def _warnings(s: RunSummary, base: dict) -> list[str]:
    """Plain words for what is physically off."""
    stroke = f"±{_mm(s.stroke)}"
    out = []
    heave_pp = float(np.ptp(base["y"])) if base["y"] is not None else None
    too_large = heave_pp is not None and heave_pp > 2 * s.stroke
    if s.stroke_alarm_share:
        who = (" and ".join(f"actuator {k} {_pct(v['share'])} from {v['first']:.4g} s" for k, v in s.end_stops.items())
               or f"{_pct(s.stroke_alarm_share)} from {s.stroke_alarm_first:.4g} s")
        why = f"the base motion exceeds the {stroke} stroke" if too_large else f"the platform leaves its {stroke} stroke"
        out.append(f"on the end stops ({_pct(s.stroke_alarm_share)} of the run from {s.stroke_alarm_first:.4g} s; "
                   f"{who}): {why} - check signs, lever arm and scale")
    saturated = {k: v for k, v in s.saturation_share.items() if v > SATURATION_SHARE}
    if saturated:
        out.append(" and ".join(f"amplifier {k} at ±{s.V_max:g} V {_pct(v)} of the run" for k, v in saturated.items())
                   + ": the actuators cannot follow the commands - check the base motion's size and the controller")
    for label, c, show in (("heave", s.heave, _mm), ("pitch", s.pitch, _deg)):
        # on the end stops the platform is pushed by the base: the end-stop warning says why
        if c.attenuation is None or c.attenuation >= 0 or s.stroke_alarm_share:
            continue
        ratio = c.residual_motion / c.base_rms
        if ratio > SIGN_SLIP_RATIO or abs(c.base_mean) > WHOLE_CYCLES_MEAN * c.base_rms:
            out.append(f"the platform moves more than the base in {label} (RMS attenuation "
                       f"{_pct(c.attenuation)}): check the {label} sign")
        elif ratio > STILL_RATIO:
            out.append(f"the platform rides with the base in {label} (RMS attenuation {_pct(c.attenuation)}; it "
                       f"moves {show(c.residual_motion)} RMS, the base {show(c.base_rms)}): nothing cancels the "
                       "base motion - is a Feedforward connected and switched on?")
        else:
            where = (f"{show(abs(c.residual_mean))} {'below' if c.residual_mean < 0 else 'above'} its set height"
                     if label == "heave" else f"tilted {show(c.residual_mean)} from level")
            out.append(f"the platform sits {where}, drifting {show(c.residual_drift)}/s, from {s.settled_from:.4g} s, "
                       f"moving only {show(c.residual_motion)} RMS against the base's {show(c.base_rms)}: an offset "
                       "that no position feedback removes (a drift, or a load the controllers do not know)")
    if too_large:
        hint = (f"a full-scale vessel motion? Froude-scale it (lengths / lambda, times / sqrt(lambda); {SCALE_DOC})"
                if heave_pp >= FULL_SCALE_RATIO * 2 * s.stroke else "check the heave sign, the lever arm and the scale")
        out.append(f"base heave p-p {_mm(heave_pp)} against a {stroke} stroke: {hint}")
    if base["phi"] is not None and np.max(np.abs(base["phi"])) > SHIP_PITCH_MAX:
        peak = float(np.max(np.abs(base["phi"])))
        out.append(f"base pitch up to {peak:.3g} rad ({math.degrees(peak):.3g} deg), more than a ship pitches "
                   f"({SHIP_PITCH_MAX:g} rad): pitch in degrees? The ports take rad")
    return out
