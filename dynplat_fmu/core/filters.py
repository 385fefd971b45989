"""Discrete-time filters that run one scalar sample at a time, and their designs.

The designs: digital Butterworth sections (`butterworth_sections`, checked as `butterworth`),
their series connection (`cascade`), frequency response and white-noise gain; the analog
Butterworth prototype they discretise, which the blocks also model, is butterworth_prototype.py's.

Designs are scipy.signal.butter's, written out in plain Python (bilinear transform with the
cut-off pre-warped, so the digital -3 dB point sits exactly at the requested frequency); the run-time is a cascade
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

import cmath
import math
import warnings

from .butterworth_prototype import prototype_poles

# The highest order of a block's Butterworth filter parameter: the orders the step bound above
# holds for.
MAX_ORDER = 8
# Least cut-offs a block's settings declare (Hz): low enough for any sea (the slowest swell is
# about 0.25 rad/s, 0.04 Hz) and high enough for the 1/1500 s design step to meet every step
# bound (check_step): 2 pi f h = 4.2e-5 at 0.01 Hz.
CUTOFF_MIN = 0.01
# An anti-aliasing filter of a 1.5 kHz rig sits at hundreds of Hz; the bound keeps the
# noise-gain sum that each initialisation runs (white_noise_gain) short: 7 000 samples at 1 Hz.
ANTIALIAS_CUTOFF_MIN = 1.0


class SosFilter:
    """A cascade of biquads, y = H(z) u, evaluated sample by sample.

    Parameters
    ----------
    sos : sequence of sequence of float
        Second-order sections, rows b0 b1 b2 a0 a1 a2.
    """

    # The fields, which the compiled build's extension type (filters.pxd) declares as C fields.
    __slots__ = ('_sections', '_state')

    def __init__(self, sos):
        self._sections = [tuple(float(c) / float(row[3]) for c in row) for row in sos]
        self._state = [[0.0, 0.0] for _ in self._sections]

    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state for a constant input.

        Parameters
        ----------
        u0 : float
            The constant input, in the signal's unit.
        """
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
        """Filter one sample: the output for input u (transposed direct form II, section by section).

        Parameters
        ----------
        u : float
            The input sample, in the signal's unit.
        """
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
    arithmetic of SosFilter.step in one call, for the blocks' two-channel per-step paths.

    Parameters
    ----------
    biquads : tuple
        The two filters' SosFilter.biquad() views (b0, b1, b2, a1, a2, state).
    u1, u2 : float
        The inputs of the first and second filter, in their signals' units.
    """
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

    Parameters
    ----------
    cutoff_hz : float
        The asked cut-off, Hz.
    sample_time : float
        The sample time, s.
    what : str
        The filter, as the warning names it.

    Raises ValueError for a cut-off that is not a positive number.
    """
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
    """The shortest sample time (s) a digital filter with this cut-off is designed for.

    Parameters
    ----------
    cutoff_hz : float
        The cut-off, Hz.
    """
    return MIN_NORMALISED_CUTOFF / (2.0 * math.pi * cutoff_hz)


def check_step(sample_time: float, cutoff_hz: float, what: str = "filter") -> None:
    """Refuse (ValueError) a sample time shorter than smallest_step(cutoff_hz), naming the filter.

    Parameters
    ----------
    sample_time : float
        The sample time, s.
    cutoff_hz : float
        The filter's cut-off, Hz.
    what : str
        The filter, as the message names it.
    """
    h_min = smallest_step(cutoff_hz)
    if not sample_time >= h_min:
        raise ValueError(f"step {sample_time:g} s is below the smallest step the {what} (cut-off "
                         f"{cutoff_hz:g} Hz) supports, {h_min:.3g} s (2 pi f h >= {MIN_NORMALISED_CUTOFF:g} "
                         "keeps its digital coefficients accurate)")


def check_cutoff(name: str, cutoff_hz: float, sample_time: float) -> None:
    """Refuse (ValueError) a cut-off parameter that the design step cannot represent: a parameter
    set by the user is an error, only a host's longer step lowers a cut-off (usable_cutoff).

    Parameters
    ----------
    name : str
        The parameter, as the message names it.
    cutoff_hz : float
        Its value, Hz.
    sample_time : float
        The design step, s.
    """
    if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < 0.5 / sample_time):
        raise ValueError(f"parameter {name} = {cutoff_hz!r} Hz must lie in (0, {0.5 / sample_time:g}) Hz "
                         f"for the {sample_time:g} s design step")


def butterworth_sections(order: int, cutoff_hz: float, sample_time: float,
                         kind: str = "lowpass") -> tuple:
    """Second-order sections of a digital Butterworth filter, bilinear with the cut-off pre-warped.

    Parameters
    ----------
    order : int
        Filter order, 1..8.
    cutoff_hz : float
        -3 dB frequency in Hz, below the Nyquist frequency 0.5 / sample_time (unchecked:
        see `butterworth` for the checked design).
    sample_time : float
        Sample time h in s.
    kind : str
        "lowpass" or "highpass".

    Returns
    -------
    tuple of tuple of float
        One row (b0, b1, b2, 1, a1, a2) per section, normalised by its a0.
    """
    if kind not in ("lowpass", "highpass"):
        raise ValueError(f"filter kind must be 'lowpass' or 'highpass', got {kind!r}")
    # scipy.signal.butter's design in plain Python (scipy.signal costs ~0.9 s to import in
    # every FMU): the analog prototype at the pre-warped corner 4 tan(pi f_c h) of the
    # normalised sample rate 2, the bilinear transform z = (4 + s)/(4 - s), and second-order
    # sections as scipy's zpk2sos forms them (pairing "nearest"), the gain in the first.
    prototype = prototype_poles(order, 1.0)
    corner = 4.0 * math.tan(math.pi * cutoff_hz * sample_time)
    if kind == "lowpass":
        poles, zero = [corner * p for p in prototype], -1.0
        gain = corner ** order / _product([4.0 - p for p in poles]).real
    else:  # s -> corner/s: n zeros at the origin, mapped to z = 1
        poles, zero = [corner / p for p in prototype], 1.0
        gain = (1.0 / _product([-p for p in prototype])).real * (4.0 ** order / _product([4.0 - p for p in poles])).real
    digital = [(4.0 + p) / (4.0 - p) for p in poles]
    # (pole, partner) per section, nearest to the unit circle first, as zpk2sos picks them; each
    # takes the two zeros nearest its pole (an odd order pads a pole and a zero at the origin)
    groups = [(p, p.conjugate()) for p in digital if p.imag > 0.0]
    zeros = [zero] * order
    if order % 2:
        groups.append((min(digital, key=lambda p: abs(p.imag)).real, 0.0))
        zeros.append(0.0)
    groups.sort(key=lambda g: abs(1.0 - abs(g[0])))
    sections = []
    for p1, p2 in groups:
        z1 = min(zeros, key=lambda z: abs(z - p1))
        zeros.remove(z1)
        z2 = min(zeros, key=lambda z: abs(z - p1))
        zeros.remove(z2)
        sections.append((1.0, -(z1 + z2), z1 * z2, 1.0, -(p1 + p2).real, (p1 * p2).real))
    sections.reverse()
    first = sections[0]
    sections[0] = (gain * first[0], gain * first[1], gain * first[2], *first[3:])
    return tuple(sections)


def _product(values) -> complex:
    """The product of complex values, in their order (as numpy.prod)."""
    result = 1.0 + 0j
    for v in values:
        result *= v
    return result


def butterworth(order: int, cutoff_hz: float, sample_time: float, kind: str = "lowpass",
                what: str = "filter") -> SosFilter:
    """Digital Butterworth filter (bilinear, pre-warped) for a sample time; the cut-off is
    lowered below Nyquist with a warning if it must be (usable_cutoff). Raises ValueError for a
    sample time too short for the cut-off (check_step).

    Parameters
    ----------
    order : int
        The filter's order, 1 ... MAX_ORDER.
    cutoff_hz : float
        Its cut-off, Hz.
    sample_time : float
        The sample time, s.
    kind : str
        "lowpass" or "highpass".
    what : str
        The filter, as warnings and errors name it.
    """
    cutoff_hz = usable_cutoff(cutoff_hz, sample_time, what)
    check_step(sample_time, cutoff_hz, what)
    return SosFilter(butterworth_sections(order, cutoff_hz, sample_time, kind))


def cascade(*filters: SosFilter) -> SosFilter:
    """One SosFilter running the sections of the given filters in series, from the zero state.

    Parameters
    ----------
    *filters : SosFilter
        The stages, input side first.

    Returns
    -------
    SosFilter
        Their product H_1(z) H_2(z) ...
    """
    return SosFilter([row for filt in filters for row in filt._sections])


def frequency_response(sections, omega: float, sample_time: float) -> complex:
    """Frequency response H(e^(j omega h)) of digital second-order sections.

    Parameters
    ----------
    sections : sequence of (b0, b1, b2, 1, a1, a2)
        Normalised sections, as from `butterworth_sections`.
    omega : float
        Angular frequency in rad/s.
    sample_time : float
        Sample time h in s.

    Returns
    -------
    complex
        The gain (1) and phase (rad) of the sections at omega.
    """
    z_inv = cmath.exp(-1j * omega * sample_time)
    response = 1.0 + 0j
    for b0, b1, b2, _, a1, a2 in sections:
        response *= (b0 + z_inv * (b1 + z_inv * b2)) / (1.0 + z_inv * (a1 + z_inv * a2))
    return response


def white_noise_gain(order: int, cutoff_hz: float, sample_time: float) -> float:
    """RMS response of a digital Butterworth low-pass (`butterworth`) to unit-variance white noise.

    sqrt(sum h[k]^2) over its impulse response h[k], summed until the tail is below 1e-18 of
    the sum. Plain Python on purpose: no BLAS call runs inside an FMU (a BLAS thread pool
    first started from an FMU call can corrupt the heap at process exit).

    Parameters
    ----------
    order : int
        Filter order, 1..8.
    cutoff_hz : float
        Cut-off in Hz.
    sample_time : float
        Sample time h in s.

    Returns
    -------
    float
        The noise gain (1): output RMS per input RMS.
    """
    impulse = butterworth(order, cutoff_hz, sample_time)
    total, u = 0.0, 1.0
    for k in range(1_000_000):
        y = impulse.step(u)
        u = 0.0
        total += y * y
        if k > 10 and y * y < 1e-18 * total:
            break
    return math.sqrt(total)


class Integrator:
    """Trapezoidal integrator y[k] = y[k-1] + h/2 (u[k] + u[k-1]), with optional clamping.

    Parameters
    ----------
    sample_time : float
        h, s.
    lower, upper : float
        Bounds of y, in u's unit times s (infinite: none).
    """

    # The fields, which the compiled build's extension type (filters.pxd) declares as C fields.
    __slots__ = ('h', 'lower', 'upper', 'y', '_u_prev')

    def __init__(self, *, sample_time: float, lower: float = -math.inf, upper: float = math.inf):
        self.h = sample_time
        self.lower, self.upper = lower, upper
        self.y = 0.0
        self._u_prev = 0.0

    def reset(self, y0: float = 0.0, u0: float = 0.0) -> None:
        """Restart the integral.

        Parameters
        ----------
        y0 : float
            The integral's new value, in the input's unit times s.
        u0 : float
            The input taken as the previous sample, in the input's unit.
        """
        self.y, self._u_prev = y0, u0

    def step(self, u: float) -> float:
        """Integrate one sample (trapezoidal rule) and return the integral, clamped to [lower, upper].

        Parameters
        ----------
        u : float
            The input sample, in the input's unit.
        """
        y = self.y + 0.5 * self.h * (u + self._u_prev)
        self._u_prev = u
        self.y = min(self.upper, max(self.lower, y))
        return self.y
