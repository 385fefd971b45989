"""Base-motion estimation from the measured base accelerations (paper §4.2, eq. 21-24).

Over 400 lines as one block: each axis (`_AxisEstimator`) runs one small class per method over a
shared frequency detector (`_FrequencyDetector`: the pre-filter, `_CrossingDetector` triggers and
the `_SampleHistory` of recent input).

`BaseEstimator` turns the heave acceleration ÿ_m (m/s²) and the pitch acceleration φ̈_m
(rad/s²) into y* (m), ẏ* (m/s), φ* (rad), φ̇* (rad/s) and the motion frequency ω (rad/s), one
sample per communication step h (s). Methods:

* ``half_cycle`` (ref. [5]): ω = π/T_H between zero crossings of ÿ, y = −ÿ/ω², ẏ from the
  phase in the half cycle and the amplitude from its area.
* ``quarter_cycle`` (eq. 21-22, sign and ω = (π/2)/T_Q corrected):
  ẏ_t = (1/ω) ÿ(t − π/(2ω)), y_t = −ÿ_t/ω².
* ``lag_corrected`` (eq. 23-24, eq. 24 corrected), for a measurement lagging by φ_lag with
  gain G: ẏ_t = (1/(Gω)) ÿ_m(t − (π − 2φ_lag)/(2ω)), y_t = (1/(Gω²)) ÿ_m(t − (π − φ_lag)/ω).
* ``leaky_integrator`` (ref. [5]): ẏ* = ÿ/(s + ε), y* = ẏ*/(s + ε), optionally corrected at ω.
* ``broadband`` (irregular motion): y* = H(s)/s² ÿ_m, ẏ* = H(s)/s ÿ_m, H = 1 − R/D with D
  the n-th order Butterworth polynomial at ω_c and R its three lowest terms.

ω comes from the zero crossings (and extrema) of a low-passed copy of ÿ through a Schmitt
trigger. Derivations, the frequency detection, the step range and measured accuracy:
docs/controllers.md, "BaseEstimator".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .block_parts import Enable, switch, switch_on_time
from .declare import configured, flag, integer, quantity
from .estimator_detection import TWO_PI, FrequencyDetector, warmup_span
from .estimator_methods import METHOD_CLASSES
from .filters import ANTIALIAS_CUTOFF_MIN, MAX_ORDER, check_cutoff, smallest_step

# Samples per history buffer, the cap on its memory (1 MiB of list) and on the work of a step
# change (a re-grid of every buffer): it sets the shortest step (docs/controllers.md, step range).
MAX_BUFFER = 2 ** 17
# Orders n of the broadband double integrator's Butterworth D(s), at least 3: R is D's three lowest terms.
HP_ORDER_RANGE = (3, 10)
METHODS = ("half_cycle", "quarter_cycle", "lag_corrected", "leaky_integrator", "broadband")
# Least settings (Hz, rad/s) for the 1/1500 s design step to meet every step bound (docs/controllers.md):
DETECTION_CUTOFF_MIN = 0.05   # its 45 s restart span fills 67 500 of MAX_BUFFER samples
OMEGA_MIN = 0.05              # pi/omega_min = 63 s fills 94 000 samples
CORNER_MIN = 0.05             # broadband corner: corner h = 3.3e-5; its start-up decays over ~20 s


@dataclass
class BaseEstimatorSettings:
    """The BaseEstimator block's settings, each declared once (core/declare.py): its FMU's
    parameter ports, in port order. `estimator_options` maps them onto BaseEstimator's method
    and method parameters, whose defaults they are."""

    t_on: float = switch_on_time("estimator")
    enabled: bool = switch("estimator")
    method: int = integer(2, "0 half-cycle, 1 quarter-cycle (eq. 21-22), 2 lag-corrected (eq. 23-24), "
                          "3 leaky integrator, 4 broadband (irregular motion)", bounds=(0, len(METHODS) - 1))
    omega_initial: float = quantity(6.0, "rad/s", "frequency assumed until the first estimate")
    # Also sizes the sample buffer (pi/omega_min).
    omega_min: float = quantity(0.3, "rad/s", "lowest accepted frequency estimate", min=OMEGA_MIN)
    omega_max: float = quantity(40.0, "rad/s", "highest accepted frequency estimate")
    detection_cutoff_hz: float = quantity(3.0, "Hz", "cut-off of the low-pass before the zero-crossing detector",
                                          min=DETECTION_CUTOFF_MIN)
    hysteresis: float = quantity(0.2, "1", "fraction of the signal envelope that confirms a zero crossing",
                                 min=0.0, max=1.0)
    # m/s^2 (heave) or rad/s^2 (pitch).
    detection_floor: float = quantity(1e-3, "1", "least detection threshold, in the input's unit", min=0.0)
    frequency_window: int = integer(1, "event intervals averaged per frequency estimate", bounds=(1, None))
    pitch_own_frequency: bool = flag(True, "pitch uses its own frequency estimate (else the heave one)")
    antialias_order: int = integer(2, "lag-corrected and broadband: order of the Butterworth anti-aliasing "
                                   "filter whose lag is compensated (0: none)", bounds=(0, MAX_ORDER))
    antialias_cutoff_hz: float = quantity(200.0, "Hz", "lag-corrected and broadband: its cut-off (the Platform's "
                                          "rig sensors: 200 Hz)", min=ANTIALIAS_CUTOFF_MIN)
    phase_lag: float = quantity(0.0, "rad", "lag-corrected: extra constant phase lag to compensate")
    # A pure delay lags by omega time_delay.
    time_delay: float = quantity(0.0, "s", "lag-corrected and broadband: extra pure delay to compensate (h under "
                                 "Jacobi)", min=0.0)
    smoothing_cutoff_hz: float = quantity(0.0, "Hz", "lag-corrected: 2nd-order low-pass on the input, its phase "
                                          "compensated (0: off)", min=0.0)
    leak_corner: float = quantity(1.0, "rad/s", "leaky integrator: the leak of each 1/(s + corner)")
    leak_correct: bool = flag(False, "leaky integrator: remove its error analytically at the estimated frequency")
    broadband_order: int = integer(6, "broadband: order n of the Butterworth denominator D(s) of the stabilised "
                                   "double integrator y* = (1 - R/D) y, R the three lowest terms of D",
                                   bounds=HP_ORDER_RANGE)
    broadband_corner: float = quantity(1.3, "rad/s", "broadband: corner of D(s) in the heave channel (band error "
                                       "~ (corner/omega)^(n-2), accelerometer noise in y* ~ corner^-1.5)",
                                       min=CORNER_MIN)
    broadband_corner_pitch: float = quantity(1.5, "rad/s", "broadband: corner of D(s) in the pitch channel",
                                             min=CORNER_MIN)

    def estimator_options(self) -> tuple[str, dict]:
        """(method, method_parameters) of the BaseEstimator these settings describe."""
        method = METHODS[self.method]
        return method, {**_common_options(self), **_method_options(self, method)}


# BaseEstimator's method parameters: the common ones, and per method its name -> the setting.
_COMMON = ("detection_cutoff_hz", "hysteresis", "detection_floor", "frequency_window", "omega_min", "omega_max")
_ANTIALIAS = {"antialias_order": "antialias_order", "antialias_cutoff_hz": "antialias_cutoff_hz",
              "time_delay": "time_delay"}
_METHOD_SETTINGS = {
    "half_cycle": {},
    "quarter_cycle": {},
    "lag_corrected": {**_ANTIALIAS, "phase_lag": "phase_lag", "smoothing_cutoff_hz": "smoothing_cutoff_hz"},
    "leaky_integrator": {"corner": "leak_corner", "correct": "leak_correct"},
    "broadband": {"hp_order": "broadband_order", "hp_corner": "broadband_corner",
                  "hp_corner_pitch": "broadband_corner_pitch", **_ANTIALIAS},
}


def _common_options(settings: BaseEstimatorSettings) -> dict:
    options = {name: getattr(settings, name) for name in _COMMON}
    options["pitch_frequency"] = "own" if settings.pitch_own_frequency else "heave"
    return options


def _method_options(settings: BaseEstimatorSettings, method: str) -> dict:
    return {name: getattr(settings, setting) for name, setting in _METHOD_SETTINGS[method].items()}


# BaseEstimator's defaults: the declared settings'.
_COMMON_PARAMETERS = _common_options(BaseEstimatorSettings())
_METHOD_PARAMETERS = {method: _method_options(BaseEstimatorSettings(), method) for method in METHODS}


def _step_bounds(method: str, p: dict) -> list[tuple[float, str]]:
    """(shortest step s, why) for each part of an estimator with parameters p that limits it."""
    span = warmup_span(p)
    bounds = [(span / (MAX_BUFFER - 2), f"the {span:.3g} s of input kept to restart its low-passes must fit "
                                        f"in {MAX_BUFFER} samples"),
              (smallest_step(p["detection_cutoff_hz"]), f"its detection pre-filter at {p['detection_cutoff_hz']:g} Hz "
                                                       "needs 2 pi f h >= 1e-5 for accurate coefficients")]
    if METHOD_CLASSES[method].EXTREMA:
        delay = math.pi / p["omega_min"]
        bounds.append((delay / (MAX_BUFFER - 2), f"delays up to pi/omega_min = {delay:.3g} s must fit in "
                                                 f"{MAX_BUFFER} samples"))
    if p.get("smoothing_cutoff_hz", 0.0) > 0.0:
        bounds.append((smallest_step(p["smoothing_cutoff_hz"]), f"its smoothing low-pass at "
                       f"{p['smoothing_cutoff_hz']:g} Hz needs 2 pi f h >= 1e-5 for accurate coefficients"))
    for name in ("hp_corner", "hp_corner_pitch"):
        if name in p:
            bounds.append((smallest_step(p[name] / TWO_PI), f"{name} = {p[name]:g} rad/s needs corner h >= 1e-5 "
                                                             "for accurate coefficients"))
    return bounds


class _AxisEstimator:
    """The estimator of one axis (heave in m, or pitch in rad): its method over a frequency
    detector; see docs/controllers.md."""

    def __init__(self, method: str, sample_time: float, omega_initial: float, parameters: dict):
        kind = METHOD_CLASSES[method]
        # broadband: only the heave channel runs the frequency detector (for omega_est)
        self.detects = method != "broadband" or parameters.get("detect", True)
        self.detector = FrequencyDetector(sample_time, omega_initial, parameters, kind.EXTREMA, kind.HALF_CYCLES)
        self._method = kind(self.detector, parameters, sample_time)
        self._half_cycles = kind.HALF_CYCLES
        self._omega_used = math.nan   # ω the method's coefficients belong to

    @property
    def omega(self) -> float:
        """The detected frequency, rad/s."""
        return self.detector.omega

    def set_sample_time(self, h: float) -> None:
        self._method.set_sample_time(h, self.detector.set_sample_time(h))
        self._omega_used = math.nan

    def step(self, t: float, acceleration: float, omega_override: float | None = None
             ) -> tuple[float, float]:
        """One sample at time t (s) → (position, velocity) estimates."""
        method = self._method
        if not self.detects:   # the broadband pitch channel
            return method.estimate(t, acceleration, 0.0)
        detector = self.detector
        direction = detector.step(t, acceleration)
        if direction and self._half_cycles:
            zeros = detector.zeros
            method.on_zero(zeros.crossing_time, zeros.crossing_payload, 0.0 if direction > 0 else math.pi)
        omega = detector.omega if omega_override is None else omega_override
        if omega != self._omega_used:
            self._omega_used = omega
            detector.refresh(omega)
            method.refresh(omega)
        return method.estimate(t, acceleration, omega)


class BaseEstimator:
    """Base heave and pitch position/velocity from measured base accelerations (§4.2).

    Parameters
    ----------
    method : str
        One of METHODS (module docstring).
    sample_time : float
        h, the time between step() calls, s.
    omega_initial : float
        ω used until the first estimate, rad/s.
    **method_parameters
        Common: detection_cutoff_hz (Hz), hysteresis (1), detection_floor (m/s² or rad/s²),
        frequency_window (event intervals), omega_min, omega_max (rad/s), pitch_frequency
        ("own" or "heave"); lag_corrected: antialias_order, antialias_cutoff_hz (Hz), phase_lag
        (rad), time_delay (s), smoothing_cutoff_hz (Hz, 0 = off); leaky_integrator: corner
        (rad/s), correct; broadband: hp_order (3..10), hp_corner (rad/s, heave),
        hp_corner_pitch (rad/s), antialias_order, antialias_cutoff_hz (Hz), time_delay (s).
        Their defaults are BaseEstimatorSettings' (the FMU's).

    The state is floats and lists only: copy.deepcopy and pickle capture it whole.
    """

    METHODS = METHODS

    def __init__(self, *, method: str, sample_time: float, omega_initial: float = BaseEstimatorSettings.omega_initial,
                 **method_parameters):
        if method not in self.METHODS:
            raise ValueError(f"unknown method {method!r}; choose one of {self.METHODS}")
        allowed = {**_COMMON_PARAMETERS, **_METHOD_PARAMETERS[method]}
        unknown = sorted(set(method_parameters) - set(allowed))
        if unknown:
            raise TypeError(f"method {method!r} takes no parameter(s) {', '.join(unknown)}; "
                            f"it takes {', '.join(sorted(allowed))}")
        parameters = {**allowed, **method_parameters}
        self._check(sample_time, omega_initial, parameters)
        self._step_bounds = _step_bounds(method, parameters)
        self._refuse_short(sample_time)
        self.method = method
        self.h = float(sample_time)
        self._shared_frequency = parameters["pitch_frequency"] == "heave"
        self._heave = _AxisEstimator(method, self.h, float(omega_initial), parameters)
        if method == "broadband":
            parameters = {**parameters, "hp_corner": parameters["hp_corner_pitch"], "detect": False}
        self._pitch = _AxisEstimator(method, self.h, float(omega_initial), parameters)
        self._t_base = 0.0
        self._k = -1          # index of the current sample since _t_base; first sample t = 0
        self._last_input = (0.0, 0.0)

    @staticmethod
    def _check(sample_time: float, omega_initial: float, p: dict) -> None:
        if not sample_time > 0.0:
            raise ValueError(f"sample_time must be > 0 s, got {sample_time}")
        if not 0.0 < p["omega_min"] < p["omega_max"]:
            raise ValueError("need 0 < omega_min < omega_max (rad/s)")
        if not p["omega_min"] <= omega_initial <= p["omega_max"]:
            raise ValueError(f"omega_initial {omega_initial} rad/s outside "
                             f"[{p['omega_min']}, {p['omega_max']}]")
        if not 0.0 < p["hysteresis"] < 1.0:
            raise ValueError("hysteresis must lie in (0, 1)")
        if not p["detection_floor"] >= 0.0:
            raise ValueError("detection_floor must be >= 0")
        if int(p["frequency_window"]) != p["frequency_window"] or p["frequency_window"] < 1:
            raise ValueError("frequency_window must be an integer >= 1")
        if p["pitch_frequency"] not in ("own", "heave"):
            raise ValueError("pitch_frequency must be 'own' or 'heave'")
        if "antialias_order" in p and (int(p["antialias_order"]) != p["antialias_order"]
                                       or p["antialias_order"] < 0):
            raise ValueError("antialias_order must be an integer >= 0")
        if "antialias_cutoff_hz" in p and not p["antialias_cutoff_hz"] > 0.0:
            raise ValueError("antialias_cutoff_hz must be > 0")
        if "time_delay" in p and not p["time_delay"] >= 0.0:
            raise ValueError("time_delay must be >= 0 s")
        if p.get("smoothing_cutoff_hz", 0.0) != 0.0:  # 0 switches the smoothing off
            check_cutoff("smoothing_cutoff_hz", p["smoothing_cutoff_hz"], sample_time)
        if "corner" in p and not p["corner"] > 0.0:
            raise ValueError("corner must be > 0 rad/s")
        if "hp_order" in p:
            lo, hi = HP_ORDER_RANGE
            if int(p["hp_order"]) != p["hp_order"] or not lo <= p["hp_order"] <= hi:
                raise ValueError(f"hp_order must be an integer {lo}..{hi}")
            for name in ("hp_corner", "hp_corner_pitch"):
                if not (math.isfinite(p[name]) and 0.0 < p[name] < 0.05 / sample_time):
                    raise ValueError(f"{name} must lie in (0, {0.05 / sample_time:g}) rad/s")
        # At the design step a cut-off must fit below Nyquist; a longer host step lowers it.
        check_cutoff("detection_cutoff_hz", p["detection_cutoff_hz"], sample_time)

    @property
    def smallest_step(self) -> float:
        """The shortest sample time (s) these parameters allow (docs/controllers.md, step range)."""
        return max(h_min for h_min, _ in self._step_bounds)

    def _refuse_short(self, h: float) -> None:
        h_min, why = max(self._step_bounds)
        if not h >= h_min:
            raise ValueError(f"step {h:g} s is below the smallest step the BaseEstimator supports with these "
                             f"parameters, {h_min:.3g} s: {why}")

    def step(self, y_ddot_m: float, phi_ddot_m: float) -> tuple[float, float, float, float, float]:
        """Take the accelerations at the next sample → (y_est m, y_dot_est m/s, phi_est rad,
        phi_dot_est rad/s, omega_est rad/s from the heave channel).

        A non-finite input is replaced by the last finite one, so the outputs stay finite.

        Parameters
        ----------
        y_ddot_m : float
            Measured base heave acceleration, m/s^2.
        phi_ddot_m : float
            Measured base pitch acceleration, rad/s^2.
        """
        last_heave, last_pitch = self._last_input
        if not math.isfinite(y_ddot_m):
            y_ddot_m = last_heave
        if not math.isfinite(phi_ddot_m):
            phi_ddot_m = last_pitch
        self._last_input = (y_ddot_m, phi_ddot_m)
        self._k += 1
        t = self._t_base + self._k * self.h
        y, y_dot = self._heave.step(t, y_ddot_m)
        phi, phi_dot = self._pitch.step(
            t, phi_ddot_m, self._heave.omega if self._shared_frequency else None)
        return y, y_dot, phi, phi_dot, self._heave.omega

    def set_sample_time(self, h: float) -> None:
        """Change the step size between calls, also mid-run: the sample buffers are re-gridded
        (linear interpolation), the low-passes redesigned and re-run over the recent input, the
        integrator states and the frequency estimates kept, so the estimates continue without a
        jump. A cut-off above the new Nyquist frequency is lowered (filters.usable_cutoff). A step
        below smallest_step raises ValueError and changes nothing.

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        if not h > 0.0:
            raise ValueError(f"sample_time must be > 0 s, got {h}")
        if h == self.h:
            return
        self._refuse_short(h)
        self._t_base += max(self._k, 0) * self.h
        self._k = min(self._k, 0)
        self.h = float(h)
        self._heave.set_sample_time(self.h)
        self._pitch.set_sample_time(self.h)


class BaseEstimatorBlock:
    """The BaseEstimator as a controller block: the estimator runs from the first sample,
    its outputs are 0 before t_on (or while disabled), as for every block (controller.Enable).

    Parameters
    ----------
    settings : BaseEstimatorSettings or None
        The method (an index into METHODS), omega_initial (rad/s) and the method's
        parameters (BaseEstimatorSettings.estimator_options), t_on (s; outputs are 0 before
        it) and enabled (None: the declared defaults).
    sample_time : float
        h, the time between step() calls, s.
    **changes
        Settings fields to replace, e.g. ``method=4``.
    """

    OUTPUTS = ("y_est", "y_dot_est", "phi_est", "phi_dot_est", "omega_est")

    def __init__(self, settings: BaseEstimatorSettings | None = None, *, sample_time: float, **changes):
        settings = configured(BaseEstimatorSettings, settings, changes)
        method, options = settings.estimator_options()
        self.estimator = BaseEstimator(method=method, sample_time=sample_time, omega_initial=settings.omega_initial,
                                       **options)
        self.enable = Enable(t_on=settings.t_on, enabled=settings.enabled)

    @property
    def h(self) -> float:
        """The sample time the estimator is designed for, s."""
        return self.estimator.h

    def set_sample_time(self, h: float) -> None:
        """Redesign the estimator for a new step (BaseEstimator.set_sample_time).

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        self.estimator.set_sample_time(h)

    def step(self, t: float, y_ddot_m: float, phi_ddot_m: float) -> tuple[float, float, float, float, float]:
        """Estimates for the sample at time t, in OUTPUTS order (all 0 while the block is off).

        Parameters
        ----------
        t : float
            The sample's time, s.
        y_ddot_m : float
            Measured base heave acceleration, m/s^2.
        phi_ddot_m : float
            Measured base pitch acceleration, rad/s^2.
        """
        estimates = self.estimator.step(y_ddot_m, phi_ddot_m)
        self.enable.step(t)
        return estimates if self.enable.on else (0.0, 0.0, 0.0, 0.0, 0.0)
