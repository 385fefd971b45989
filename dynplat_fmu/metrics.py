"""The SPEC §4 figures of a result, and whether each scenario's criteria hold.

Signals are read from the result CSV by their column names (`Platform.x`, ...). A window's
"drift" is the slope of a least-squares fit of offset + slope·t + a sinusoid at the base
frequency; its "6 rad/s component" is that sinusoid's amplitude; "p-p" is max - min.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .core.block_parts import HatParameters
from .core.equilibrium import MODE_ACTIVE_FORCE, MODE_EQUILIBRIUM_POINT, steady_heave_drift
from .core.kinematics import jacobian
from .core.parameters import PlatformParameters
from .scenarios import FIG12_PAYLOAD, RIG_HAT_ERRORS, RIG_PLATFORM_ACCEL_OFFSET
from .summary import RunSummary

BASE_OMEGA = 6.0                          # rad/s, the paper's base frequency
M_P, J_P = PlatformParameters.M_P, PlatformParameters.J_P   # plant truth (Table 1), kg and kg m^2


@dataclass
class Criterion:
    """A figure of a result against its limit; with an infinite limit it is for information
    (always passed, printed INFO)."""
    name: str        # what is measured, over which window
    value: float     # the figure, in `unit`
    limit: float     # the bound it is held to, in `unit` (inf: informational)
    unit: str        # the unit of value and limit, e.g. "mm/s", "%"
    passed: bool     # whether the scenario's criterion holds

    @property
    def informational(self) -> bool:
        """Whether the criterion is for information only (an infinite limit): printed INFO, always passed."""
        return math.isinf(self.limit)

    def line(self) -> str:
        """The criterion as one report line: INFO for an informational row, else PASS/FAIL with the limit."""
        if self.informational:
            return f"INFO  {self.name}: {self.value:.4g} {self.unit}".rstrip()
        verdict = "PASS" if self.passed else "FAIL"
        return f"{verdict}  {self.name}: {self.value:.4g} {self.unit} (limit {self.limit:.4g} {self.unit})"


def info(name: str, value: float, unit: str) -> Criterion:
    """An informational row: the figure `value` in `unit` under the label `name`, no limit.

    Parameters
    ----------
    name : str
        What is measured.
    value : float
        The figure, in `unit`.
    unit : str
        Its unit, e.g. "mm/s".
    """
    return Criterion(name, value, math.inf, unit, True)


def _window(result, name, t0, t1):
    if name not in result:
        raise ValueError(f"the result has no column {name!r}")
    t = result["time"]
    keep = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    if keep.sum() < 3:
        raise ValueError(f"the result has no samples of {name} in [{t0}, {t1}] s")
    return t[keep], result[name][keep]


def fit(result, name, t0, t1, omega=BASE_OMEGA):
    """(offset, drift per s, amplitude at omega) of a signal over [t0, t1], least squares. Units:
    the signal's, its unit per s.

    Parameters
    ----------
    result : dict
        A result (load).
    name : str
        The signal's column, e.g. "Platform.x".
    t0, t1 : float
        The window, s.
    omega : float
        The base frequency of the sinusoid fitted, rad/s.
    """
    t, y = _window(result, name, t0, t1)
    tc = t - t.mean()
    basis = np.column_stack([np.ones_like(t), tc, np.sin(omega * t), np.cos(omega * t)])
    c = np.linalg.lstsq(basis, y, rcond=None)[0]
    return c[0], c[1], math.hypot(c[2], c[3])


def peak_to_peak(result, name, t0, t1):
    """Peak-to-peak value of a signal over [t0, t1], in its unit.

    Parameters
    ----------
    result : dict
        A result (load).
    name : str
        The signal's column.
    t0, t1 : float
        The window, s.
    """
    return float(np.ptp(_window(result, name, t0, t1)[1]))


def value_at(result, name, t):
    """A signal at the recorded time nearest to t, in its unit.

    Parameters
    ----------
    result : dict
        A result (load).
    name : str
        The signal's column.
    t : float
        The time, s.
    """
    times, values = result["time"], result[name]
    return float(values[np.argmin(np.abs(times - t))])


def rms(result, name, t0, t1):
    """Root mean square of a signal over [t0, t1], in its unit.

    Parameters
    ----------
    result : dict
        A result (load).
    name : str
        The signal's column.
    t0, t1 : float
        The window, s.
    """
    y = _window(result, name, t0, t1)[1]
    return float(np.sqrt(np.mean(y ** 2)))


def high_frequency_rms(result, name, t0, t1, omega=BASE_OMEGA):
    """RMS of what the drift-and-base-frequency fit leaves (the high-frequency error) of a
    signal over [t0, t1] (see fit), in the signal's unit.

    Parameters
    ----------
    result : dict
        A result (load).
    name : str
        The signal's column.
    t0, t1 : float
        The window, s.
    omega : float
        The base frequency of the fit, rad/s.
    """
    t, y = _window(result, name, t0, t1)
    tc = t - t.mean()
    basis = np.column_stack([np.ones_like(t), tc, np.sin(omega * t), np.cos(omega * t)])
    residual = y - basis @ np.linalg.lstsq(basis, y, rcond=None)[0]
    return float(np.sqrt(np.mean(residual ** 2)))


def _sink_rate_expected():
    p = PlatformParameters()
    n_z = jacobian(0, 0, 0, 0, p.R, p.a, p.h)[0][0]
    return p.M_P * p.g / (2 * n_z ** 2 * p.c_v)


# fig13's "clearly more vertical drift than fig14": at least 1.5 times fig14's drift rate.
FIG13_DRIFT_RATIO = 1.5


def _rig_drift_expected():
    """Analytic steady heave drift (m/s) of fig13 and fig14 from the scenario parameters
    (core/equilibrium.steady_heave_drift: quasi-static, frictionless, base at rest)."""
    hats = HatParameters()
    for name, error in RIG_HAT_ERRORS.items():
        hats = hats.scaled(1.0 + error, [name])
    return {"fig13": steady_heave_drift(hats, mode=MODE_ACTIVE_FORCE, accel_offset=RIG_PLATFORM_ACCEL_OFFSET),
            "fig14": steady_heave_drift(hats, mode=MODE_EQUILIBRIUM_POINT, accel_offset=RIG_PLATFORM_ACCEL_OFFSET)}


# The scenarios that compare with another's result (--reference): scenario -> the reference's scenario.
REFERENCE_OF = {"fig13": "fig14", "fig15": "fig16"}


def generic(s: RunSummary) -> list[Criterion]:
    """Informational figures of any result from its summary (summary.summarize, the whole run):
    the stroke alarm, amplifier saturation, residual RMS and p-p, RMS attenuation, the base
    estimator's RMS errors; what the result lacks is left out.

    Parameters
    ----------
    s : RunSummary
        The run's summary.
    """
    out = []
    if s.stroke_alarm_share is not None:
        out.append(info(f"stroke alarm (±{s.stroke * 1e3:g} mm), share of the run", s.stroke_alarm_share * 100, "%"))
    out += [info(f"actuator {k} amplifier at ±{s.V_max:g} V, share of the run", v * 100, "%")
            for k, v in s.saturation_share.items()]
    for label, c, scale, unit in (("heave", s.heave, 1e3, "mm"), ("pitch", s.pitch, math.degrees(1), "deg")):
        if c.residual_rms is not None:
            out.append(info(f"residual {label} RMS", c.residual_rms * scale, unit))
            out.append(info(f"residual {label} p-p", c.residual_peak_to_peak * scale, unit))
        if c.attenuation is not None:
            out.append(info(f"{label} RMS attenuation 1 - RMS(platform)/RMS(base)", c.attenuation * 100, "%"))
    for truth, error in s.estimator_rms_error.items():
        base = s.heave.base_rms if truth.startswith("y") else s.pitch.base_rms
        if truth in ("y", "phi") and base:
            out.append(info(f"base estimator RMS error of {truth}, % of the base's RMS", 100 * error / base, "%"))
    return out


def evaluate(scenario: str, result: dict, reference: dict | None = None) -> list[Criterion]:
    """The criteria of one scenario. fig13 and fig15 compare with the result of fig14 and
    fig16 (`reference`); without it fig15 reports only its own figures and fig13 compares
    with fig14's analytic drift.

    Parameters
    ----------
    scenario : str
        The scenario's name, e.g. "fig16".
    result : dict
        Its result (load).
    reference : dict or None
        The reference scenario's result, for fig13 and fig15.
    """
    C = Criterion
    if scenario == "fig10":
        _, sink, follow = fit(result, "Platform.x", 1.0, 5.0)
        _, _, base = fit(result, "BaseMotion.y", 1.0, 5.0)
        _, drift, _ = fit(result, "Platform.x", 7.0, 10.5)
        expected = _sink_rate_expected()
        return [C(f"1-5 s sink rate (analytic M g/(2 n_z^2 c_v) = {expected * 1e3:.2f} mm/s, within ±10 %)",
                  -sink * 1e3, 1.1 * expected * 1e3, "mm/s", abs(-sink - expected) <= 0.1 * expected),
                C("1-5 s platform follows the base (6 rad/s amplitude ratio)", follow / base, 0.9, "", follow / base > 0.9),
                C("7-10.5 s mean drift", abs(drift) * 1e3, 1.0, "mm/s", abs(drift) < 1e-3),
                _ratio(C, "12-20 s heave p-p, of the base's", peak_to_peak(result, "Platform.x", 12, 20),
                       peak_to_peak(result, "BaseMotion.y", 12, 20), 0.01),
                _ratio(C, "12-20 s pitch p-p, of the base's", peak_to_peak(result, "Platform.theta", 12, 20),
                       peak_to_peak(result, "BaseMotion.phi", 12, 20), 0.01)]
    if scenario == "fig11":
        out = []
        for platform, base, label in (("Platform.x", "BaseMotion.y", "heave"), ("Platform.theta", "BaseMotion.phi", "pitch")):
            out.append(_ratio(C, f"6.5-10.5 s {label} 6 rad/s component, of the base's",
                              fit(result, platform, 6.5, 10.5)[2], fit(result, base, 6.5, 10.5)[2], 0.01))
        mean_x = float(np.mean(np.abs(_window(result, "Platform.x", 15, 20)[1])))
        _, drift, _ = fit(result, "Platform.x", 15.0, 20.0)
        return out + [C("15-20 s mean |x|", mean_x * 1e3, 0.5, "mm", mean_x < 0.5e-3),
                      C("15-20 s drift", abs(drift) * 1e3, 0.1, "mm/s", abs(drift) < 0.1e-3)]
    if scenario == "fig12":
        return [_relative(C, "M_P estimate at 4 s", value_at(result, "SystemIdentification.M_P_est", 4.0), M_P, 0.02),
                _relative(C, "J_P estimate at 4 s", value_at(result, "SystemIdentification.J_P_est", 4.0), J_P, 0.02),
                _relative(C, "M_P estimate at 14 s (M_P + 2 kg)", value_at(result, "SystemIdentification.M_P_est", 14.0),
                          M_P + FIG12_PAYLOAD, 0.02),
                _relative(C, "J_P estimate at 14 s", value_at(result, "SystemIdentification.J_P_est", 14.0), J_P, 0.03)]
    if scenario in ("fig13", "fig14"):
        predicted = _rig_drift_expected()
        drift = abs(fit(result, "Platform.x", 5.0, 30.0)[1])
        out = [C(f"5-30 s vertical drift (analytic, frictionless: {abs(predicted[scenario]) * 1e3:.3g} mm/s)",
                 drift * 1e3, math.inf, "mm/s", True)]
        if scenario == "fig13":
            expected = predicted["fig13"] / predicted["fig14"]
            if reference is not None:
                other = abs(fit(reference, "Platform.x", 5.0, 30.0)[1])
                label = f"measured; analytic, frictionless: {abs(predicted['fig14']) * 1e3:.3g} mm/s"
            else:   # no fig14 result given: its analytic drift
                other, label = abs(predicted["fig14"]), "analytic, frictionless; --reference fig14.csv for the measured"
            out += [C(f"fig14's 5-30 s vertical drift ({label})", other * 1e3, math.inf, "mm/s", True),
                    C(f"drift / fig14's drift, clearly more: >= {FIG13_DRIFT_RATIO} (analytic {expected:.3g})",
                      drift / other, FIG13_DRIFT_RATIO, "×", drift >= FIG13_DRIFT_RATIO * other)]
        return out
    if scenario in ("fig15", "fig16"):
        sinusoidal = fit(result, "Platform.x", 5.0, 30.0)[2]
        high = high_frequency_rms(result, "Platform.x", 5.0, 30.0)
        out = [C("5-30 s 6 rad/s drift amplitude", sinusoidal * 1e3, math.inf, "mm", True),
               C("5-30 s high-frequency RMS error", high * 1e3, math.inf, "mm", True)]
        if scenario == "fig15" and reference is not None:
            other_sin = fit(reference, "Platform.x", 5.0, 30.0)[2]
            other_high = high_frequency_rms(reference, "Platform.x", 5.0, 30.0)
            out += [C("fig16 removes the sinusoidal drift (fig16 / fig15 amplitude)", other_sin / sinusoidal, 0.25, "",
                      other_sin < 0.25 * sinusoidal),
                    C("fig16's high-frequency error is larger (fig16 / fig15)", other_high / high, 1.0, "",
                      other_high > high)]
        return out
    if scenario == "fig17":
        return [_relative(C, "M_P estimate at 20 s", value_at(result, "SystemIdentification.M_P_est", 20.0), M_P, 0.05),
                _relative(C, "J_P estimate at 20 s", value_at(result, "SystemIdentification.J_P_est", 20.0), J_P, 0.05)]
    if scenario == "sea":
        return sea_criteria(result)
    raise ValueError(f"no criteria for scenario {scenario!r}")


SEA_WINDOW_START = 30.0   # s: the sea's criteria exclude the start (estimator transient from rest)


def sea_criteria(result: dict, t0: float = SEA_WINDOW_START, t1: float | None = None) -> list[Criterion]:
    """The sea scenario's criteria over [t0, t1]: heave and pitch RMS attenuation
    1 - RMS(x)/RMS(y) >= 90 % (same for theta/phi), peak |x| < 5 mm, then for information the
    base RMS and, when recorded, the BaseEstimator's RMS errors of y*, y_dot*, phi*, phi_dot* in
    % of the true signal's RMS.

    Parameters
    ----------
    result : dict
        The result (load).
    t0 : float
        The window's start, s (30 s: after the start-up).
    t1 : float or None
        Its end, s (None: the end of the result).
    """
    C = Criterion
    t1 = float(result["time"][-1]) if t1 is None else t1
    span = f"{t0:g}-{t1:g} s"
    out = []
    for platform, base, label in (("Platform.x", "BaseMotion.y", "heave"), ("Platform.theta", "BaseMotion.phi", "pitch")):
        attenuation = 1 - rms(result, platform, t0, t1) / rms(result, base, t0, t1)
        out.append(C(f"{span} {label} RMS attenuation", attenuation * 100, 90, "%", attenuation >= 0.9))
    peak = float(np.max(np.abs(_window(result, "Platform.x", t0, t1)[1])))
    out.append(C(f"{span} peak residual heave |x|", peak * 1e3, 5.0, "mm", peak < 5e-3))
    out += [C(f"{span} base heave RMS", rms(result, "BaseMotion.y", t0, t1) * 1e3, math.inf, "mm", True),
            C(f"{span} base pitch RMS", math.degrees(rms(result, "BaseMotion.phi", t0, t1)), math.inf, "deg", True)]
    for estimate, truth in (("y_est", "y"), ("y_dot_est", "y_dot"), ("phi_est", "phi"), ("phi_dot_est", "phi_dot")):
        name, base = f"BaseEstimator.{estimate}", f"BaseMotion.{truth}"
        if name in result and base in result:
            error = _window(result, name, t0, t1)[1] - _window(result, base, t0, t1)[1]
            value = 100 * float(np.sqrt(np.mean(error ** 2))) / rms(result, base, t0, t1)
            out.append(C(f"{span} estimate error of {truth} (RMS, % of the base's)", value, math.inf, "%", True))
    return out


def _ratio(C, name, value, base, limit):
    """`value` in % of `base` (as the README's tables show it), held to the fraction `limit` of it."""
    return C(name, 100 * value / base, 100 * limit, "%", value <= limit * base)


def _relative(C, name, value, truth, tolerance):
    error = abs(value - truth) / truth
    return C(name + f" (truth {truth:.5g})", error * 100, tolerance * 100, "% error", error <= tolerance)


@dataclass
class Difference:
    """One variable of two results on A's time grid (B interpolated onto it)."""
    name: str                         # the column, e.g. "Platform.x"
    max_abs: float                    # largest |A - B|, in the variable's unit
    rms: float                        # RMS of A - B, in the variable's unit
    tolerance: float                  # atol + rtol * max |B|

    @property
    def passed(self) -> bool:
        """Whether the largest absolute difference is within the tolerance."""
        return self.max_abs <= self.tolerance


def compare(a: dict, b: dict, rtol: float = 1e-3, atol: float = 0.0,
            variables: list[str] | None = None) -> list[Difference]:
    """Per-variable max and RMS of A - B over the times both results cover, B linearly
    interpolated onto A's samples there; a variable passes when its largest difference is
    within atol + rtol * max |B| (the reference's scale, as fmpy.util.validate_result bands the
    reference by its range). ValueError when the runs do not overlap in time, share no variable
    or lack a named one.

    Parameters
    ----------
    a, b : dict
        The results A and B (the reference) as {column: array}.
    rtol : float
        Relative tolerance, of max |B|.
    atol : float
        Absolute tolerance, in each variable's unit.
    variables : list of str or None
        The columns to compare (None: every column both hold).
    """
    ta, tb = a["time"], b["time"]
    t0, t1 = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if t0 > t1:
        raise ValueError(f"the results do not overlap in time (A {ta[0]:g}..{ta[-1]:g} s, B {tb[0]:g}..{tb[-1]:g} s)")
    names = variables or [n for n in a if n != "time" and n in b]
    if not names:
        raise ValueError("the results have no variable in common")
    for name in names:
        for label, result in (("A", a), ("B", b)):
            if name not in result:
                raise ValueError(f"result {label} has no column {name!r}")
    keep = (ta >= t0) & (ta <= t1)
    same_grid = len(ta) == len(tb) and np.array_equal(ta, tb)
    out = []
    for name in names:
        other = b[name][keep] if same_grid else np.interp(ta[keep], tb, b[name])
        diff = a[name][keep] - other
        out.append(Difference(name, float(np.max(np.abs(diff))), float(np.sqrt(np.mean(diff ** 2))),
                              atol + rtol * float(np.max(np.abs(b[name])))))
    return out
