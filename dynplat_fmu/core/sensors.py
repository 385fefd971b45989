"""The rig's instrumentation: what the controllers can see of the plant (paper §5).

Two modes:

* ``0`` (ideal): every measured signal equals the true one; the DAC passes commands through.
* ``1`` (rig): each channel runs through the signal chain of the real rig,

      true value -> [force-sensor hysteresis, F1/F2 only] -> + sensor noise
                 -> [2nd-order Butterworth anti-aliasing low-pass, acceleration/force/current]
                 -> 12-bit ADC (round to nearest code, clip to the range),

  and the voltage commands pass a 12-bit DAC over ±V_max.

Conventions (all SI):

* ADC/DAC: a converter with ``bits`` bits spans the range [lo, hi] with LSB = (hi - lo) / 2**bits,
  codes 0 ... 2**bits - 1 reading lo + code·LSB, so the top code reads hi - LSB (as a
  two's-complement/offset-binary converter does) and a bipolar range reproduces 0 exactly.
  Values beyond the range read the end codes.
* Hysteresis is applied *before* the noise: it is mechanical (the strain-gauge beam), the
  noise electrical (bridge and amplifier). It is a play (backlash) operator of total width
  ``hysteresis_force``: the ascending branch reads F - w/2, the descending F + w/2, and after a
  reversal the reading holds until the force has moved by w. It starts centred on the first
  sample (reading = true force).
* Noise is Gaussian, from one seeded ``random.Random`` drawn in channel order. ``noise_*`` is the
  RMS at the ADC input, i.e. after the anti-aliasing filter where there is one: white noise is
  added before the filter with its per-sample RMS scaled by 1/sqrt(sum h[k]**2) of the discrete
  filter, so the in-band RMS a user sees on the channel does not depend on the sample time.
  The quantisation adds its own LSB/sqrt(12) on top.
* The anti-aliasing filters are discretised at the sample time with the pre-warped bilinear
  transform (``filters.butterworth``), so the -3 dB point is exact; they model the in-band gain
  and phase lag of the rig's analogue filters (a sampled simulation has no content above
  Nyquist to alias). Acceleration and force share one cut-off because the system
  identification (paper §4.3) is insensitive to filter lag only when both see the same lag.
  Each filter starts at steady state on its first (noise-free) input, so a constant true
  signal produces no start-up transient.
* Combinations are computed in software from the *measured* end accelerations, small-angle:
  x_ddot_m = (a_P1 + a_P2)/2, theta_ddot_m = (a_P2 - a_P1)/(2R), y_ddot_m and phi_ddot_m
  likewise with the base half-span a. (An end of a rigid platform accelerates vertically by
  x'' ± R(theta'' cos(theta) - theta'**2 sin(theta)); for a sinusoidal pitch of amplitude
  theta0 the neglected terms stay below theta0**2 of the peak theta'': 0.12 % at 2°.)

Every object holds plain floats, lists, filter objects and a ``random.Random``, so
``copy.deepcopy`` and ``pickle`` capture the complete state and a restored copy continues bit
for bit. The Platform FMU ships this module compiled by Cython (fmu/compiled.py): sensors.pxd
declares Instrumentation an extension type whose C fields the ``__slots__`` here name (an FMU
state is the same data in either build) and the sample loop's locals C doubles.
"""
from __future__ import annotations

import math
import math as libm  # the compiled module's libm.cos etc. are the C library's (sensors.pxd), as Python's are
import random
from dataclasses import dataclass
from typing import NamedTuple, Sequence

from .filters import butterworth, usable_cutoff, white_noise_gain

CHANNELS = ("E_x", "E_theta", "a_P1", "a_P2", "a_B1", "a_B2", "F1", "F2", "I1", "I2",
            "alpha1", "alpha2", "l1", "l2")
COMBINATIONS = ("x_ddot_m", "theta_ddot_m", "y_ddot_m", "phi_ddot_m")

MODE_IDEAL = 0
MODE_RIG = 1

_TWO_PI = 2.0 * math.pi  # random.TWOPI
_AA_ORDER = 2  # the paper's second-order Butterworth filters
_FORCE_CHANNELS = (CHANNELS.index("F1"), CHANNELS.index("F2"))
_A_P1, _A_P2, _A_B1, _A_B2 = (CHANNELS.index(n) for n in ("a_P1", "a_P2", "a_B1", "a_B2"))

# Channel -> sensor group of SensorSettings (range_<g>, noise_<g>, cutoff_<g> if filtered).
_GROUP = {"E_x": "E_x", "E_theta": "E_theta",
          "a_P1": "accel", "a_P2": "accel", "a_B1": "accel", "a_B2": "accel",
          "F1": "force", "F2": "force", "I1": "current", "I2": "current",
          "alpha1": "alpha", "alpha2": "alpha", "l1": "length", "l2": "length"}
_FILTERED_GROUPS = ("accel", "force", "current")


class ChannelSpec(NamedTuple):
    """One channel's instrument: ADC range lo..hi and LSB (channel unit), noise RMS at the ADC
    input (channel unit), anti-aliasing cut-off in Hz (None: no filter)."""
    lo: float
    hi: float
    lsb: float
    noise_rms: float
    cutoff_hz: float | None


@dataclass(frozen=True)
class SensorSettings:
    """Instrument parameters of the rig mode (the ideal mode ignores them).

    Ranges are (lo, hi) ADC spans in the channel's SI unit; noise values are RMS at the ADC
    input in the same unit; cut-offs in Hz. Defaults are this product's choice for the paper's
    rig (static load ≈45 N and ≈0.6 A per actuator, rest angle ≈1.46 rad, rest length ≈0.453 m
    with a ±50 mm stroke, base motion 10 mm / 2° at 6 rad/s giving end accelerations < 0.7 m/s²):

    ======== ============== ========== ============ =========
    group    range          12-bit LSB noise RMS    cut-off
    ======== ============== ========== ============ =========
    E_x      ±0.1 m         48.8 µm    20 µm        —
    E_theta  ±0.35 rad      171 µrad   100 µrad     —
    accel    ±10 m/s²       4.88 mm/s² 5 mm/s²      200 Hz
    force    ±200 N         97.7 mN    0.3 N        200 Hz
    current  ±20 A          9.77 mA    10 mA        200 Hz
    alpha    0 … π rad      767 µrad   200 µrad     —
    length   0.3 … 0.6 m    73.2 µm    20 µm        —
    ======== ============== ========== ============ =========

    The current range covers the amplifier's stall current V_max/R_T = 16 A; the force range
    is the load cell's (≈4× the static load); the length range covers ±0.15 m about the rest
    length, so the ±0.25 m stroke of the paper's simulations (run in ideal mode) would clip.

    Parameters
    ----------
    adc_bits, dac_bits : int
        Resolution of the ADC and of the DAC, bits (1 to 32).
    range_E_x, range_E_theta, range_accel, range_force, range_current, range_alpha, range_length : tuple of float
        (lo, hi) ADC span of each group, in its SI unit (m, rad, m/s², N, A, rad, m).
    noise_E_x, noise_E_theta, noise_accel, noise_force, noise_current, noise_alpha, noise_length : float
        Noise RMS at the ADC input of each group, in the same unit.
    noise_scale : float
        Multiplies every noise RMS, 1 (0 turns the noise off).
    cutoff_accel, cutoff_force, cutoff_current : float
        Cut-off of the anti-aliasing low-pass of the filtered groups, Hz.
    hysteresis_force : float
        The width between the ascending and descending branches of the force reading, N
        (0.1 N = 0.05 % of full scale, a typical strain-gauge load cell; the paper had to filter
        its force-based estimates heavily because of it: with 1 N the identification is biased
        by +20 %, see docs).
    offset_accel_platform : float
        A DC error of both platform accelerometers, m/s² (default 0), added to a_P1 and a_P2
        ahead of the anti-aliasing filter: the zero-g offset left in the channel, or equally the
        error of the 1 g that a DC-coupled (closed-loop) accelerometer reads at rest and the rig
        subtracts with its nominal calibration (a sensitivity error ε leaves ε·g). It shifts
        x_ddot_m by the offset and leaves theta_ddot_m alone; the base accelerometers stay
        unbiased (see core/equilibrium.py, Active Force).
    """
    adc_bits: int = 12
    dac_bits: int = 12
    range_E_x: tuple[float, float] = (-0.1, 0.1)
    range_E_theta: tuple[float, float] = (-0.35, 0.35)
    range_accel: tuple[float, float] = (-10.0, 10.0)
    range_force: tuple[float, float] = (-200.0, 200.0)
    range_current: tuple[float, float] = (-20.0, 20.0)
    range_alpha: tuple[float, float] = (0.0, math.pi)
    range_length: tuple[float, float] = (0.3, 0.6)
    noise_E_x: float = 2e-5
    noise_E_theta: float = 1e-4
    noise_accel: float = 5e-3
    noise_force: float = 0.3
    noise_current: float = 0.01
    noise_alpha: float = 2e-4
    noise_length: float = 2e-5
    noise_scale: float = 1.0
    cutoff_accel: float = 200.0
    cutoff_force: float = 200.0
    cutoff_current: float = 200.0
    hysteresis_force: float = 0.1
    offset_accel_platform: float = 0.0

    def __post_init__(self):
        for bits in (self.adc_bits, self.dac_bits):
            if not (isinstance(bits, int) and 1 <= bits <= 32):
                raise ValueError(f"converter resolution must be an integer 1..32 bits, got {bits!r}")
        for group in set(_GROUP.values()):
            lo, hi = getattr(self, f"range_{group}")
            if not lo < hi:
                raise ValueError(f"range_{group} = ({lo}, {hi}) must have lo < hi")
            if not getattr(self, f"noise_{group}") >= 0.0:
                raise ValueError(f"noise_{group} must be >= 0")
        for group in _FILTERED_GROUPS:
            if not getattr(self, f"cutoff_{group}") > 0.0:
                raise ValueError(f"cutoff_{group} must be > 0 Hz")
        if not (self.noise_scale >= 0.0 and self.hysteresis_force >= 0.0):
            raise ValueError("noise_scale and hysteresis_force must be >= 0")
        if not math.isfinite(self.offset_accel_platform):
            raise ValueError(f"offset_accel_platform = {self.offset_accel_platform!r} must be a finite m/s^2")

    def channel_specs(self) -> dict[str, ChannelSpec]:
        """Per-channel ADC range, LSB, noise RMS and anti-aliasing cut-off, in CHANNELS order."""
        specs = {}
        for name in CHANNELS:
            group = _GROUP[name]
            lo, hi = (float(v) for v in getattr(self, f"range_{group}"))
            cutoff = float(getattr(self, f"cutoff_{group}")) if group in _FILTERED_GROUPS else None
            specs[name] = ChannelSpec(lo, hi, (hi - lo) / 2 ** self.adc_bits,
                                      self.noise_scale * float(getattr(self, f"noise_{group}")),
                                      cutoff)
        return specs


def _quantise(v: float, lo: float, lsb: float, inv_lsb: float, top) -> float:
    """Nearest converter level lo + code·LSB, code clipped to 0..top; NaN stays NaN."""
    q = (v - lo) * inv_lsb
    if q >= top:
        return lo + top * lsb
    if q > 0.0:
        return lo + libm.floor(q + 0.5) * lsb
    if q <= 0.0:
        return lo
    return math.nan


class Instrumentation:
    """Sensors, signal conditioning, ADC and DAC of the rig.

    Parameters
    ----------
    mode : int
        0 ideal, 1 rig (see the module docstring).
    sample_time : float
        The ADC/DAC sample time, s (the FMU communication step).
    seed : int
        Seed of the noise generator.
    R : float
        Platform half-span, m (accelerometers at -R and +R).
    a : float
        Base half-span, m (accelerometers at -a and +a).
    settings : SensorSettings
        Instrument parameters of the rig mode.
    V_max : float
        The DAC spans ±V_max, V.
    """

    # The fields, which the compiled build's extension type (sensors.pxd) declares as C fields.
    __slots__ = ("mode", "settings", "_inv_2R", "_inv_2a", "_rng", "_top", "_adc", "_noise_out", "_cutoff",
                 "_half_play", "_play", "_last", "_started", "_dac_lo", "_dac_lsb", "_dac_inv_lsb", "_dac_top",
                 "_filters", "_noise_in", "_channels", "sample_time")

    def __init__(self, *, mode: int, sample_time: float, seed: int, R: float, a: float,
                 settings: SensorSettings = SensorSettings(), V_max: float = 24.0):
        if mode not in (MODE_IDEAL, MODE_RIG):
            raise ValueError(f"instrumentation mode must be 0 (ideal) or 1 (rig), got {mode!r}")
        if not (R > 0.0 and a > 0.0 and V_max > 0.0):
            raise ValueError("R, a and V_max must be > 0")
        self.mode = int(mode)
        self.settings = settings
        self._inv_2R = 0.5 / R
        self._inv_2a = 0.5 / a
        self._rng = random.Random(seed)
        specs = settings.channel_specs()
        self._top = top = 2 ** settings.adc_bits - 1
        # ADC per channel: (lo, LSB, 1/LSB, the top level lo + top·LSB)
        self._adc = [(s.lo, s.lsb, 1.0 / s.lsb, s.lo + top * s.lsb) for s in specs.values()]
        self._noise_out = [s.noise_rms for s in specs.values()]
        self._cutoff = [s.cutoff_hz for s in specs.values()]
        self._half_play = 0.5 * settings.hysteresis_force
        self._play = [0.0, 0.0]            # hysteresis outputs for F1, F2
        self._last = [0.0] * len(CHANNELS)  # last filter outputs, to carry across a redesign
        self._started = False
        self._dac_lo = -float(V_max)
        self._dac_lsb = 2.0 * V_max / 2 ** settings.dac_bits
        self._dac_inv_lsb = 1.0 / self._dac_lsb
        self._dac_top = 2 ** settings.dac_bits - 1
        self._filters = [None] * len(CHANNELS)
        self._noise_in = list(self._noise_out)
        self._channels = []   # per channel (filter biquad, noise_in, *ADC), see set_sample_time
        self.sample_time = 0.0
        self.set_sample_time(sample_time)

    def set_sample_time(self, h: float) -> None:
        """Redesign the anti-aliasing filters for a new sample time.

        A running filter restarts at steady state on its last output, so the reading does not
        jump. A cut-off above the new Nyquist frequency is lowered (filters.usable_cutoff).
        The rig mode's step range is h >= filters.smallest_step of the lowest cut-off (8e-9 s
        at 200 Hz, where the noise gain's 1e6-sample sum is still exact to ~1e-6), with no
        upper bound; the ideal mode takes any h > 0. A shorter step raises ValueError and
        changes nothing.

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        if not h > 0.0:
            raise ValueError(f"sample time must be > 0 s, got {h!r}")
        if self.mode == MODE_RIG:
            filters, noise_in = list(self._filters), list(self._noise_out)
            noise_gains = {}   # per cut-off: white_noise_gain costs up to 1e6 filter steps at the shortest h
            for k, fc in enumerate(self._cutoff):
                if fc is None:
                    continue
                what = f"anti-aliasing filter of {CHANNELS[k]}"
                fc = usable_cutoff(fc, h, what)
                filters[k] = butterworth(_AA_ORDER, fc, h, what=what)
                if fc not in noise_gains:
                    noise_gains[fc] = white_noise_gain(_AA_ORDER, fc, h)
                noise_in[k] = self._noise_out[k] / noise_gains[fc]
                if self._started:
                    filters[k].reset(self._last[k])
            self._filters, self._noise_in = filters, noise_in
        # One tuple per channel for the sample loop of _measure_rig.
        self._channels = [(None if f is None else f.biquad(), self._noise_in[k], *self._adc[k])
                          for k, f in enumerate(self._filters)]
        self.sample_time = float(h)

    def measure(self, true_values: Sequence[float]) -> list[float]:
        """Measured signals for one sample.

        Parameters
        ----------
        true_values : sequence of float
            The true signals in CHANNELS order (SI units).

        Returns
        -------
        list of float
            The measured CHANNELS followed by COMBINATIONS (m/s², rad/s², m/s², rad/s²).
        """
        if len(true_values) != len(CHANNELS):
            raise ValueError(f"measure() needs {len(CHANNELS)} values {CHANNELS}, got {len(true_values)}")
        if self.mode == MODE_IDEAL:
            out = [float(v) for v in true_values]
        else:
            out = self._measure_rig(true_values)
        aP1, aP2, aB1, aB2 = out[_A_P1], out[_A_P2], out[_A_B1], out[_A_B2]
        out += [0.5 * (aP1 + aP2), (aP2 - aP1) * self._inv_2R,
                0.5 * (aB1 + aB2), (aB2 - aB1) * self._inv_2a]
        return out

    def _measure_rig(self, true_values: Sequence[float]) -> list[float]:
        # Annotated for the compiled module (fmu/compiled.py: C doubles); plain Python ignores them.
        r: float; f: float; p: float; low: float; high: float; offset: float
        v: float; s: float; lo: float; lsb: float; inv_lsb: float; top_level: float; top: float
        q: float; z: float; y: float; x2pi: float; g2rad: float
        b0: float; b1: float; b2: float; a1: float; a2: float
        values = list(map(float, true_values))
        r, play = self._half_play, self._play
        if self._started:
            for j, k in enumerate(_FORCE_CHANNELS):
                # min(max(play, f - r), f + r) as comparisons: the same value, fewer calls
                f, p = values[k], play[j]
                low, high = f - r, f + r
                if low > p:
                    p = low
                if high < p:
                    p = high
                play[j] = values[k] = p
        else:
            play[:] = map(values.__getitem__, _FORCE_CHANNELS)  # no comprehension: values stays a fast local
        offset = self.settings.offset_accel_platform
        if offset:
            values[_A_P1] += offset
            values[_A_P2] += offset
        if not self._started:
            for filt, v in zip(self._filters, values):
                if filt is not None:
                    filt.reset(v)
        # random.gauss(0.0, s) written out, without a Python call per channel: the same
        # Box-Muller pairs from rng.random (the spare kept in rng.gauss_next) and mu + z·sigma.
        rng = self._rng
        uniform, spare = rng.random, rng.gauss_next
        # Each reading overwrites its own true value in `values` (fresh above), so no list is built.
        top, last, channels = self._top, self._last, self._channels
        for k in range(len(channels)):
            biquad, s, lo, lsb, inv_lsb, top_level = channels[k]
            v = values[k]
            if s:
                if spare is None:
                    x2pi = uniform() * _TWO_PI
                    g2rad = libm.sqrt(-2.0 * libm.log(1.0 - uniform()))
                    z, spare = libm.cos(x2pi) * g2rad, libm.sin(x2pi) * g2rad
                else:
                    z, spare = spare, None
                v += 0.0 + z * s
            if biquad is not None:  # the anti-aliasing filter's step(v), written out
                b0, b1, b2, a1, a2, state = biquad
                y = b0 * v + state[0]
                state[0] = b1 * v - a1 * y + state[1]
                state[1] = b2 * v - a2 * y
                v = last[k] = y
            # ADC: _quantise(v, lo, lsb, inv_lsb, top) written out (a call per channel is slow).
            q = (v - lo) * inv_lsb
            if q >= top:
                values[k] = top_level
            elif q > 0.0:
                values[k] = lo + libm.floor(q + 0.5) * lsb
            elif q <= 0.0:
                values[k] = lo
            else:
                values[k] = math.nan
        rng.gauss_next = spare
        self._started = True
        return values

    def command(self, V1: float, V2: float) -> tuple[float, float]:
        """Voltage commands as the DAC outputs them: identity in ideal mode; in rig mode the nearest
        of the 2**dac_bits levels -V_max + code·2V_max/2**dac_bits, clipped.

        Parameters
        ----------
        V1, V2 : float
            The commands to actuators 1 and 2, V.
        """
        if self.mode == MODE_IDEAL:
            return float(V1), float(V2)
        lo, lsb, inv_lsb, top = self._dac_lo, self._dac_lsb, self._dac_inv_lsb, self._dac_top
        return _quantise(float(V1), lo, lsb, inv_lsb, top), _quantise(float(V2), lo, lsb, inv_lsb, top)
