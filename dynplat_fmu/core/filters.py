"""Discrete-time filters that run one scalar sample at a time.

Designs come from scipy.signal (bilinear transform with the cut-off pre-warped, so the
digital -3 dB point sits exactly at the requested frequency); the run-time is a cascade
of second-order sections in transposed direct form II written in plain Python, which
is several times faster than calling scipy per sample at 1.5 kHz. Filter objects hold
only floats and lists, so `copy.deepcopy` and `pickle` capture their whole state.

A cut-off that a (long) sample time cannot represent is lowered to 0.9 of the Nyquist
frequency with a `CutoffLoweredWarning`, not refused: a host that steps at, say, 0.2 s
(fmpy's SSP runner uses stop time / 100) still runs, with a filter that is only as good as
its step allows, and the FMI layer logs the warning.

A step too short for a cut-off is refused instead (`check_step`): with 2 pi f_c h small the
poles crowd z = 1 and the coefficients, of size 1, carry the filter's dynamics only in their
last bits. The bound 2 pi f_c h >= 1e-5 keeps the DC gain of an order 1-8 Butterworth within
about 1e-6 of 1 (1e-4 at 1e-6, 1e-3 at 1e-7; at ~1e-10 the design divides by zero).
"""
from __future__ import annotations

import math
import warnings

from scipy import signal


class SosFilter:
    """A cascade of biquads, y = H(z) u, evaluated sample by sample.

    Args:
        sos: second-order sections as returned by scipy.signal (rows b0 b1 b2 a0 a1 a2).
    """

    def __init__(self, sos):
        self._sections = [tuple(float(c) / float(row[3]) for c in row) for row in sos]
        self._state = [[0.0, 0.0] for _ in self._sections]

    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state for a constant input u0."""
        u = u0
        for k, (b0, b1, b2, _, a1, a2) in enumerate(self._sections):
            y = u * (b0 + b1 + b2) / (1.0 + a1 + a2)
            # Transposed DF-II steady state: s1 = y - b0 u, s2 = b2 u - a2 y (in place: see biquad).
            self._state[k][:] = (y - b0 * u, b2 * u - a2 * y)
            u = y

    def biquad(self) -> tuple:
        """(b0, b1, b2, a1, a2, state) of a one-section filter, for a hot loop that runs the
        recurrence of step() itself: `state` is the filter's own [s1, s2], updated in place
        by both, so reset() and deepcopy/pickle of the owner keep working."""
        if len(self._sections) != 1:
            raise ValueError(f"biquad() needs one second-order section, the filter has {len(self._sections)}")
        b0, b1, b2, _, a1, a2 = self._sections[0]
        return b0, b1, b2, a1, a2, self._state[0]

    def step(self, u: float) -> float:
        if len(self._state) == 1:  # a single biquad (every 2nd-order filter) without the loop: 2x faster
            state = self._state[0]
            b0, b1, b2, _, a1, a2 = self._sections[0]
            y = b0 * u + state[0]
            state[0] = b1 * u - a1 * y + state[1]
            state[1] = b2 * u - a2 * y
            return y
        for state, (b0, b1, b2, _, a1, a2) in zip(self._state, self._sections):
            s1, s2 = state
            y = b0 * u + s1
            state[0] = b1 * u - a1 * y + s2
            state[1] = b2 * u - a2 * y
            u = y
        return u


def step_biquad_pair(biquads, u1: float, u2: float) -> tuple[float, float]:
    """Two one-section filters, given as their biquad() views, stepped on u1 and u2: the
    arithmetic of SosFilter.step in one call, for the blocks' two-channel per-step paths."""
    (b0, b1, b2, a1, a2, s), (c0, c1, c2, d1, d2, r) = biquads
    y1 = b0 * u1 + s[0]
    s[0] = b1 * u1 - a1 * y1 + s[1]
    s[1] = b2 * u1 - a2 * y1
    y2 = c0 * u2 + r[0]
    r[0] = c1 * u2 - d1 * y2 + r[1]
    r[1] = c2 * u2 - d2 * y2
    return y1, y2


class CutoffLoweredWarning(UserWarning):
    """A filter's cut-off was lowered to fit below the Nyquist frequency of the sample time."""


NYQUIST_FRACTION = 0.9


def usable_cutoff(cutoff_hz: float, sample_time: float, what: str = "filter") -> float:
    """The cut-off (Hz) to design for the sample time (s): cutoff_hz itself, or 0.9 of the
    Nyquist frequency with a CutoffLoweredWarning when cutoff_hz is above that.
    Raises ValueError for a cut-off that is not a positive number."""
    if not (math.isfinite(cutoff_hz) and cutoff_hz > 0.0):
        raise ValueError(f"{what} cut-off {cutoff_hz!r} Hz must be > 0")
    limit = NYQUIST_FRACTION * 0.5 / sample_time
    if cutoff_hz <= limit:  # a cut-off lowered once passes again silently
        return cutoff_hz
    warnings.warn(f"{what} cut-off {cutoff_hz:g} Hz lowered to {limit:g} Hz (0.9 x Nyquist) "
                  f"for the {sample_time:g} s step", CutoffLoweredWarning, stacklevel=2)
    return limit


MIN_NORMALISED_CUTOFF = 1e-5   # least 2 pi f_c h (module docstring)


def smallest_step(cutoff_hz: float) -> float:
    """The shortest sample time (s) a digital filter with this cut-off (Hz) is designed for."""
    return MIN_NORMALISED_CUTOFF / (2.0 * math.pi * cutoff_hz)


def check_step(sample_time: float, cutoff_hz: float, what: str = "filter") -> None:
    """Refuse a sample time (s) shorter than smallest_step(cutoff_hz), naming the filter."""
    h_min = smallest_step(cutoff_hz)
    if not sample_time >= h_min:
        raise ValueError(f"step {sample_time:g} s is below the smallest step the {what} (cut-off "
                         f"{cutoff_hz:g} Hz) supports, {h_min:.3g} s (2 pi f h >= {MIN_NORMALISED_CUTOFF:g} "
                         "keeps its digital coefficients accurate)")


def check_cutoff(name: str, cutoff_hz: float, sample_time: float) -> None:
    """Refuse a cut-off parameter (Hz) that the design step (s) cannot represent: a parameter
    set by the user is an error, only a host's longer step lowers a cut-off (usable_cutoff)."""
    if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < 0.5 / sample_time):
        raise ValueError(f"parameter {name} = {cutoff_hz!r} Hz must lie in (0, {0.5 / sample_time:g}) Hz "
                         f"for the {sample_time:g} s design step")


def butterworth(order: int, cutoff_hz: float, sample_time: float, kind: str = "lowpass",
                what: str = "filter") -> SosFilter:
    """Digital Butterworth filter (bilinear, pre-warped) for a sample time in s; the
    cut-off is lowered below Nyquist with a warning if it must be (usable_cutoff). Raises
    ValueError for a sample time too short for the cut-off (check_step)."""
    fs = 1.0 / sample_time
    cutoff_hz = usable_cutoff(cutoff_hz, sample_time, what)
    check_step(sample_time, cutoff_hz, what)
    return SosFilter(signal.butter(order, cutoff_hz, btype=kind, output="sos", fs=fs))


class Integrator:
    """Trapezoidal integrator y[k] = y[k-1] + h/2 (u[k] + u[k-1]), with optional clamping."""

    def __init__(self, *, sample_time: float, lower: float = -math.inf, upper: float = math.inf):
        self.h = sample_time
        self.lower, self.upper = lower, upper
        self.y = 0.0
        self._u_prev = 0.0

    def reset(self, y0: float = 0.0, u0: float = 0.0) -> None:
        self.y, self._u_prev = y0, u0

    def step(self, u: float) -> float:
        y = self.y + 0.5 * self.h * (u + self._u_prev)
        self._u_prev = u
        self.y = min(self.upper, max(self.lower, y))
        return self.y
