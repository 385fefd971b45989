"""The BaseEstimator's frequency detection (core/estimator.py): a detection pre-filter, Schmitt
triggers on the filtered acceleration's zero crossings and extrema, and ω from the events' phases;
with the ring buffer of recent samples that both the detector and the delayed-sample methods read.
"""
from __future__ import annotations

import math

import numpy as np

from .filters import SosFilter, butterworth_sections, usable_cutoff

TWO_PI = 2.0 * math.pi


def lowpass_sections(cutoff_hz: float, sample_time: float, what: str) -> tuple:
    """The 2nd-order Butterworth sections of a pre-filter (filters.butterworth_sections), the
    cut-off lowered below Nyquist with a warning if it must be; the step range is checked by
    BaseEstimator (_step_bounds), not here.

    Parameters
    ----------
    cutoff_hz : float
        The asked cut-off, Hz.
    sample_time : float
        The sample time, s.
    what : str
        The filter, as the warning names it.
    """
    return butterworth_sections(2, usable_cutoff(cutoff_hz, sample_time, what), sample_time)


def warmup_span(p: dict) -> float:
    """The span of raw input kept to restart the low-passes after a change of the sample
    time as if they had always run at the new one: ten time constants of the lowest.

    Parameters
    ----------
    p : dict
        The estimator's parameters: `detection_cutoff_hz` and the optional
        `smoothing_cutoff_hz`, Hz.

    Returns
    -------
    float
        The span, s.
    """
    lowest_cutoff = min(p["detection_cutoff_hz"], p.get("smoothing_cutoff_hz") or p["detection_cutoff_hz"])
    return 10.0 / (math.sqrt(0.5) * TWO_PI * lowest_cutoff)


class SampleHistory:
    """Ring buffer of the recent samples of one signal, read back at a fractional delay.

    Parameters
    ----------
    sample_time : float
        The time between samples, s.
    max_delay : float
        The longest delay to be read back, s: it sizes the buffer.
    """

    # The fields, which the compiled build's extension type (estimator.pxd) declares as C fields.
    __slots__ = ("h", "_samples", "_newest")

    def __init__(self, sample_time: float, max_delay: float):
        self.h = sample_time
        self._samples = [0.0] * (int(math.ceil(max_delay / sample_time)) + 2)
        self._newest = 0

    def push(self, x: float) -> None:
        """Add the newest sample, dropping the oldest.

        Parameters
        ----------
        x : float
            The sample, in the signal's unit.
        """
        self._newest = (self._newest + 1) % len(self._samples)
        self._samples[self._newest] = x

    def tap(self, delay: float) -> tuple[int, float]:
        """A delay as (whole samples, fraction) for read(), clamped to the buffer; valid until the
        sample time changes (resample).

        Parameters
        ----------
        delay : float
            Time before the newest sample, s.
        """
        position = min(delay / self.h, len(self._samples) - 2.0)
        whole = int(position)
        return whole, position - whole

    def read(self, tap: tuple[int, float]) -> float:
        """The signal a tap's delay before the newest sample (linear interpolation); zero before the
        start of the history.

        Parameters
        ----------
        tap : tuple of (int, float)
            What tap(delay) gave: whole samples back and the fraction of one more.
        """
        whole, fraction = tap
        samples = self._samples
        i = (self._newest - whole) % len(samples)
        newer, older = samples[i], samples[i - 1]   # i - 1 = -1 is the last slot, as modulo the length
        return newer + fraction * (older - newer)

    def delayed(self, delay: float) -> float:
        """The signal `delay` before the newest sample (read at tap(delay)).

        Parameters
        ----------
        delay : float
            Time before the newest sample, s.
        """
        return self.read(self.tap(delay))

    def delayed_many(self, delays: np.ndarray) -> np.ndarray:
        """delayed() of each delay, in one numpy pass (the same operations per element).

        Parameters
        ----------
        delays : numpy.ndarray
            Times before the newest sample, s.
        """
        samples, size = self._samples, len(self._samples)
        back = np.array(samples)[(self._newest - np.arange(size)) % size]   # back[j]: j samples back
        position = np.minimum(delays / self.h, size - 2.0)
        whole = position.astype(np.int64)
        newer, older = back[whole], back[whole + 1]
        return newer + (position - whole) * (older - newer)

    def resample(self, sample_time: float, max_delay: float) -> None:
        """Re-grid the stored history onto a new sample time (for a changed step size).

        Parameters
        ----------
        sample_time : float
            The new sample time, s.
        max_delay : float
            The longest delay the history must then hold, s.
        """
        span = (len(self._samples) - 2) * self.h
        size = int(math.ceil(max_delay / sample_time)) + 2
        delays = np.arange(size) * sample_time
        # Newest first, then walk back; index 0 of the new ring holds the newest sample.
        back = np.where(delays <= span, self.delayed_many(delays), 0.0)
        self.h = sample_time
        self._samples = [float(back[0])] + back[:0:-1].tolist()
        self._newest = 0


class CrossingDetector:
    """Schmitt trigger that time-stamps the confirmed zero crossings of one signal.

    A crossing is confirmed when the signal exceeds, on the new side, the threshold
    max(floor, hysteresis × envelope); the reported time (and a caller's payload, e.g. a
    running integral) is that of the last sign change before, linearly interpolated, so
    the threshold delays the report but not the time stamp. The first side the signal
    reaches only arms the trigger. `decay` (per sample) is set by the owner from ω.

    Parameters
    ----------
    hysteresis : float
        The threshold's fraction of the envelope, 1.
    floor : float
        The least threshold, in the signal's unit.
    """

    # The fields, which the compiled build's extension type (estimator.pxd) declares as C fields.
    __slots__ = ("hysteresis", "floor", "decay", "envelope", "side", "crossing_time", "crossing_payload",
                 "_has_previous", "_t_prev", "_x_prev", "_payload_prev")

    def __init__(self, hysteresis: float, floor: float):
        self.hysteresis = hysteresis
        self.floor = floor
        self.decay = 1.0
        self.envelope = 0.0
        self.side = 0
        self.crossing_time = 0.0
        self.crossing_payload = 0.0
        self._has_previous = False
        self._t_prev = self._x_prev = self._payload_prev = 0.0

    def step(self, t: float, x: float, payload: float = 0.0) -> int:
        """Feed a sample at time t; return +1/−1 for a confirmed rising/falling crossing, else 0.

        Parameters
        ----------
        t : float
            The sample's time, s.
        x : float
            The sample of the watched signal.
        payload : float
            A value interpolated to the crossing's instant with it (crossing_payload), e.g. the
            integral of the signal.
        """
        x_prev = self._x_prev
        if self._has_previous and (x_prev < 0.0) != (x < 0.0):
            fraction = x_prev / (x_prev - x)
            t_prev, payload_prev = self._t_prev, self._payload_prev
            self.crossing_time = t_prev + fraction * (t - t_prev)
            self.crossing_payload = payload_prev + fraction * (payload - payload_prev)
        self._has_previous = True
        self._t_prev, self._x_prev, self._payload_prev = t, x, payload
        # envelope = max(|x|, envelope·decay), threshold = max(floor, hysteresis·envelope),
        # written as comparisons (the same values, NaN included) for speed: twice per sample.
        magnitude, envelope = abs(x), self.envelope * self.decay
        self.envelope = envelope = envelope if envelope > magnitude else magnitude
        floor, threshold = self.floor, self.hysteresis * envelope
        if not threshold > floor:
            threshold = floor
        side = self.side
        if x > threshold and side <= 0:
            self.side = 1
            return 1 if side < 0 else 0
        if x < -threshold and side >= 0:
            self.side = -1
            return -1 if side > 0 else 0
        return 0


class FrequencyDetector:
    """The motion frequency of one axis from its acceleration: a low-passed copy (the detection
    pre-filter) through Schmitt triggers on its zero crossings and, where `extrema`, on its
    extrema (the zero crossings of its backward difference); ω from the events' unwrapped phases
    over the last frequency_window intervals. Where `area`, the running integral of the filtered
    acceleration travels with each zero crossing (the half-cycle method's amplitude). The recent
    raw input is kept to restart the pre-filter after a change of the sample time.

    Parameters
    ----------
    sample_time : float
        The time between samples, s.
    omega_initial : float
        The frequency until the first estimate, rad/s.
    parameters : dict
        The estimator's parameters (BaseEstimator): detection_cutoff_hz, hysteresis,
        detection_floor, frequency_window, omega_min and omega_max are read.
    extrema : bool
        Also time-stamp the extrema.
    area : bool
        Carry the running area with each zero crossing.
    """

    def __init__(self, sample_time: float, omega_initial: float, parameters: dict, extrema: bool, area: bool):
        self.h = sample_time
        self.omega = omega_initial
        self.omega_min = parameters["omega_min"]
        self.omega_max = parameters["omega_max"]
        self._cutoff = parameters["detection_cutoff_hz"]
        self._window = parameters["frequency_window"]
        self._floor = parameters["detection_floor"]
        self.prefilter_sos = lowpass_sections(self._cutoff, sample_time, "BaseEstimator detection pre-filter")
        self._prefilter = SosFilter(self.prefilter_sos)
        self._a_f_prev = 0.0
        self._warmup_span = warmup_span(parameters)
        self._recent = SampleHistory(sample_time, self._warmup_span)
        self.zeros = CrossingDetector(parameters["hysteresis"], self._floor)
        self._extrema = (CrossingDetector(parameters["hysteresis"], self._floor * omega_initial) if extrema
                         else None)
        self.area = 0.0 if area else None   # running ∫ ÿ_f dt, m/s (or rad/s)
        # (time s, unwrapped phase rad, phase mod 2π) of the most recent events
        self._events: list[tuple[float, float, float]] = []

    def set_sample_time(self, h: float) -> list[float]:
        """Redesign the pre-filter for step h and run it over the re-gridded recent input (a mere
        restart would shift its phase and with it the next zero-crossing times); return that
        input, oldest first, for the owner's own low-passes.

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        self.h = h
        self._recent.resample(h, self._warmup_span)
        self.prefilter_sos = lowpass_sections(self._cutoff, h, "BaseEstimator detection pre-filter")
        self._prefilter = SosFilter(self.prefilter_sos)
        delays = np.arange(int(self._warmup_span / h), -1, -1) * h
        samples = self._recent.delayed_many(delays).tolist()
        for sample in samples:
            self._a_f_prev = self._prefilter.step(sample)
        return samples

    def refresh(self, omega: float) -> None:
        """Set the triggers' envelope decay (and extrema floor) for a frequency estimate.

        Parameters
        ----------
        omega : float
            The estimated wave frequency omega, rad/s.
        """
        # Envelope time constant of two periods: follows a falling amplitude within a
        # couple of cycles but barely sags between the peaks of one cycle.
        decay = math.exp(-self.h * omega / (2.0 * TWO_PI))
        self.zeros.decay = decay
        if self._extrema is not None:
            self._extrema.decay = decay
            self._extrema.floor = self._floor * omega

    def step(self, t: float, acceleration: float) -> int:
        """Feed the sample at time t; return the direction of a confirmed zero crossing of the
        filtered acceleration (+1 rising, -1 falling, 0 none; its time in zeros).

        Parameters
        ----------
        t : float
            The sample's time, s.
        acceleration : float
            The measured acceleration, m/s^2 (heave) or rad/s^2 (pitch).
        """
        h, zeros = self.h, self.zeros
        self._recent.push(acceleration)
        a_f = self._prefilter.step(acceleration)
        a_f_prev, self._a_f_prev = self._a_f_prev, a_f
        if self.area is not None:
            self.area += 0.5 * h * (a_f + a_f_prev)
            direction = zeros.step(t, a_f, self.area)
        else:
            direction = zeros.step(t, a_f)
        if direction:
            self._on_event(zeros.crossing_time, 0.0 if direction > 0 else math.pi)
        extrema = self._extrema
        if extrema is not None:
            # The backward difference is the derivative half a sample back.
            turn = extrema.step(t - 0.5 * h, (a_f - a_f_prev) / h)
            if turn:
                # Jerk rising through zero: minimum of ÿ (3π/2); falling: maximum (π/2).
                self._on_event(extrema.crossing_time, 1.5 * math.pi if turn > 0 else 0.5 * math.pi)
        return direction

    def _on_event(self, t_event: float, phase: float) -> None:
        if self._events:
            _, last_unwrapped, last_phase = self._events[-1]
            advance = (phase - last_phase) % TWO_PI
            # Same phase twice means a whole cycle in between (the trigger alternates).
            unwrapped = last_unwrapped + (advance if advance > 0.0 else TWO_PI)
        else:
            unwrapped = phase
        self._events.append((t_event, unwrapped, phase))
        if len(self._events) > self._window + 1:
            del self._events[0]
        if len(self._events) > 1:
            t_first, unwrapped_first, _ = self._events[0]
            if t_event > t_first:
                omega = (unwrapped - unwrapped_first) / (t_event - t_first)
                if self.omega_min <= omega <= self.omega_max:
                    self.omega = omega
