"""Instrumentation (core/sensors.py), checked from first principles: converter levels, noise
statistics, Butterworth gain, play-operator width, reproducibility of the saved state."""
import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

from dynplat_fmu.core.filters import CutoffLoweredWarning
from dynplat_fmu.core.sensors import (CHANNELS, COMBINATIONS, Instrumentation, SensorSettings)

H = 1 / 1500
R, A = 0.2, 0.25
N_CH = len(CHANNELS)
IDX = {n: k for k, n in enumerate(CHANNELS)}
QUIET = SensorSettings(noise_scale=0.0)
FILTERED = ("a_P1", "a_P2", "a_B1", "a_B2", "F1", "F2", "I1", "I2")
# A plausible operating point of the rig (SI units, CHANNELS order).
REST = [0.001, 0.01, 0.3, 0.35, 0.2, 0.25, 45.1, 44.9, 0.6, 0.61, 1.46, 1.461, 0.4528, 0.4529]


def rig(settings=SensorSettings(), seed=1, h=H):
    return Instrumentation(mode=1, sample_time=h, seed=seed, R=R, a=A, settings=settings)


def run(ins, rows):
    return np.array([ins.measure(row) for row in rows])


def varying_inputs(n, t0=0.0):
    t = t0 + H * np.arange(n)
    base = np.array(REST)
    wiggle = np.outer(np.sin(6 * t), 0.05 * np.abs(base) + 1e-3)
    return base + wiggle


def amplitude(y, f, h):
    """Least-squares amplitude of the f (Hz) component of y (offset removed)."""
    t = h * np.arange(len(y))
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(c[0], c[1])


def specs(settings=SensorSettings()):
    return settings.channel_specs()


# ---------------------------------------------------------------- ideal mode

def test_ideal_mode_is_identity():
    ins = Instrumentation(mode=0, sample_time=0.1, seed=7, R=R, a=A)  # no filters, so any sample time is fine
    rng = np.random.default_rng(0)
    for _ in range(50):
        true = list(rng.normal(0.0, 500.0, N_CH))  # far outside every rig range
        out = ins.measure(true)
        assert len(out) == N_CH + len(COMBINATIONS)
        assert out[:N_CH] == true
    assert ins.command(40.0, -1e-7) == (40.0, -1e-7)


def test_combinations_recover_rigid_body_accelerations():
    x_dd, th_dd, y_dd, ph_dd = 0.3, -1.2, -0.25, 0.7
    true = list(REST)
    true[IDX["a_P1"]], true[IDX["a_P2"]] = x_dd - R * th_dd, x_dd + R * th_dd
    true[IDX["a_B1"]], true[IDX["a_B2"]] = y_dd - A * ph_dd, y_dd + A * ph_dd
    out = Instrumentation(mode=0, sample_time=H, seed=0, R=R, a=A).measure(true)
    assert out[N_CH:] == pytest.approx([x_dd, th_dd, y_dd, ph_dd], abs=1e-12)

    out = rig(QUIET).measure(true)
    m = {n: out[k] for k, n in enumerate(CHANNELS)}
    assert out[N_CH:] == [0.5 * (m["a_P1"] + m["a_P2"]), (m["a_P2"] - m["a_P1"]) / (2 * R),
                          0.5 * (m["a_B1"] + m["a_B2"]), (m["a_B2"] - m["a_B1"]) / (2 * A)]
    lsb = specs()["a_P1"].lsb
    assert out[N_CH:] == pytest.approx([x_dd, th_dd, y_dd, ph_dd], abs=lsb / (2 * R))


# ---------------------------------------------------------------- ADC

def test_adc_levels_steps_and_clipping():
    # A slow ramp over 150 % of every range (less than one LSB per sample, even through a filter).
    n = 20000
    u = np.linspace(-0.25, 1.25, n)
    sp = specs()
    lo = np.array([s.lo for s in sp.values()])
    span = np.array([s.hi - s.lo for s in sp.values()])
    rows = lo + np.outer(u, span)
    out = run(rig(QUIET), rows)
    for k, name in enumerate(CHANNELS):
        s = sp[name]
        lsb = span[k] / 4096
        assert s.lsb == lsb
        y = out[:, k]
        steps = np.diff(y)
        tol = 1e-9 * span[k]
        assert np.all((np.abs(steps) < tol) | (np.abs(steps - lsb) < tol)), name
        assert len(np.unique(np.round((y - s.lo) / lsb))) == 4096, name  # every code, in order
        assert y.min() == pytest.approx(s.lo, abs=tol) and y.max() == pytest.approx(s.hi - lsb, abs=tol)
        assert np.all(y[rows[:, k] < s.lo - s.lsb] == y.min()), name  # clipped below
        if s.cutoff_hz is None:  # round to nearest inside the range
            inside = (rows[:, k] >= s.lo) & (rows[:, k] <= s.hi - lsb)
            assert np.max(np.abs(y - rows[:, k])[inside]) <= 0.5 * lsb + tol, name


def test_constant_input_has_no_startup_transient():
    ins = rig(QUIET)
    first = ins.measure(REST)
    for _ in range(300):
        assert ins.measure(REST) == first
    # The hysteresis starts centred, so even the forces read their true value.
    for k, s in enumerate(specs().values()):
        assert abs(first[k] - REST[k]) <= 0.5 * s.lsb + 1e-12, CHANNELS[k]


# ---------------------------------------------------------------- noise

@pytest.mark.parametrize("h", [H, H / 4])
def test_noise_rms_matches_setting(h):
    # 16 bits make the quantisation a small, known addition: var = sigma² + LSB²/12.
    settings = SensorSettings(adc_bits=16)
    n = 20000
    out = run(rig(settings, h=h), [REST] * n)
    ratios = {}
    for k, (name, s) in enumerate(settings.channel_specs().items()):
        expected = math.sqrt(s.noise_rms ** 2 + s.lsb ** 2 / 12)
        ratios[name] = np.std(out[:, k]) / expected
        # Filtered noise is correlated over a few samples: allow 10 sigma/sqrt(N) for the mean.
        assert np.mean(out[:, k]) == pytest.approx(REST[k], abs=10 * expected / math.sqrt(n)), name
        if s.cutoff_hz is None:
            assert ratios[name] == pytest.approx(1.0, rel=0.03), name
    # Filtered noise has fewer independent samples (more so at the faster rate): pool the
    # eight channels; the setting is the RMS after the filter, whatever the sample time.
    pooled = math.sqrt(np.mean([ratios[name] ** 2 for name in FILTERED]))
    assert pooled == pytest.approx(1.0, rel=0.03)
    assert all(r == pytest.approx(1.0, rel=0.08) for r in ratios.values()), ratios


def test_noise_off_and_on():
    assert np.all(np.ptp(run(rig(QUIET), [REST] * 500), axis=0) == 0.0)
    assert np.all(np.ptp(run(rig(), [REST] * 500)[:, :N_CH], axis=0) > 0.0)


def test_seeds_reproduce_and_differ():
    rows = varying_inputs(400)
    a, b, c = run(rig(seed=3), rows), run(rig(seed=3), rows), run(rig(seed=4), rows)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


# ---------------------------------------------------------------- anti-aliasing filters

def drive_sine(ins, f, n, h):
    """Drive every filtered channel with a sine at f Hz of 1/4 of its half-range about mid-range."""
    sp = specs(ins.settings)
    mid = np.array([(s.lo + s.hi) / 2 for s in sp.values()])
    amp = np.array([(s.hi - s.lo) / 8 if s.cutoff_hz else 0.0 for s in sp.values()])
    t = h * np.arange(n)
    return run(ins, mid + np.outer(np.sin(2 * np.pi * f * t), amp)), amp


@pytest.mark.parametrize("h", [H, 1 / 3000])
def test_filter_gain_at_cutoff_and_700_hz(h):
    settings = SensorSettings(adc_bits=16, noise_scale=0.0, hysteresis_force=0.0)
    n = round(1.0 / h)  # 1 s: whole periods of both test frequencies
    fc = 200.0
    # -3 dB at the cut-off; at 700 Hz at least the analogue |H|² = 1/(1 + (f/fc)^4) (-21.8 dB),
    # and the pre-warped bilinear map pushes 700 Hz near the 750 Hz Nyquist far down the skirt.
    floor_700 = -40.0 if h == H else -10 * math.log10(1 + (700.0 / fc) ** 4)
    for f, check in ((fc, lambda g: abs(g + 10 * math.log10(2)) < 0.3), (700.0, lambda g: g < floor_700)):
        out, amp = drive_sine(rig(settings, h=h), f, 2 * n, h)
        for name in FILTERED:
            k = IDX[name]
            gain_db = 20 * math.log10(amplitude(out[n:, k], f, h) / amp[k])
            assert check(gain_db), (name, f, gain_db)


def test_filter_dc_gain_is_one():
    settings = SensorSettings(adc_bits=16, noise_scale=0.0, hysteresis_force=0.0)
    ins = rig(settings)
    ins.measure(REST)
    new = [1.1 * v for v in REST]  # a step, still inside every range
    for _ in range(500):
        out = ins.measure(new)
    for k, s in enumerate(settings.channel_specs().values()):
        assert out[k] == pytest.approx(new[k], abs=0.5 * s.lsb + 1e-12)


def test_set_sample_time_redesigns_without_a_jump():
    settings = SensorSettings(adc_bits=16, noise_scale=0.0, hysteresis_force=0.0)
    ins = rig(settings)
    before = [ins.measure(REST) for _ in range(20)][-1]
    ins.set_sample_time(1 / 3000)
    assert ins.sample_time == 1 / 3000
    assert ins.measure(REST) == before  # restarted at steady state on its last output
    out, amp = drive_sine(ins, 200.0, 6000, 1 / 3000)
    k = IDX["a_P1"]
    gain_db = 20 * math.log10(amplitude(out[3000:, k], 200.0, 1 / 3000) / amp[k])
    assert abs(gain_db + 3.0103) < 0.3
    with pytest.warns(CutoffLoweredWarning) as lowered:
        ins.set_sample_time(1 / 300)  # Nyquist 150 Hz < 200 Hz cut-off
    messages = [str(w.message) for w in lowered]
    assert len(messages) == 8 and all("cut-off 200 Hz lowered to 135 Hz" in m for m in messages)  # once per channel
    out, amp = drive_sine(ins, 135.0, 3000, 1 / 300)
    gain_db = 20 * math.log10(amplitude(out[1500:, k], 135.0, 1 / 300) / amp[k])
    assert abs(gain_db + 3.0103) < 0.3  # the lowered cut-off is where the filter has its -3 dB


# ---------------------------------------------------------------- hysteresis

def test_force_hysteresis_width_between_branches():
    width = 1.0
    settings = SensorSettings(adc_bits=16, noise_scale=0.0, hysteresis_force=width)
    ins = rig(settings)
    k = IDX["F1"]
    n = 15000  # 2 N/s: the filter's ramp lag (sqrt(2)/(2 pi 200 Hz) * slope) is 2 mN
    up = np.linspace(40.0, 60.0, n)
    force = np.concatenate([up, up[::-1]])
    rows = np.tile(REST, (2 * n, 1))
    rows[:, k] = force
    y = run(ins, rows)[:, k]
    mid = slice(n // 4, 3 * n // 4)  # well clear of the reversal
    rising, falling = y[:n][mid], y[n:][::-1][mid]
    assert np.mean(falling - rising) == pytest.approx(width, abs=0.02)
    assert np.mean(rising - up[mid]) == pytest.approx(-width / 2, abs=0.01)
    # After the reversal at 60 N the reading holds until the force has dropped by the width.
    assert y[n + n // 40] == pytest.approx(60.0 - width / 2, abs=0.01)  # dropped 0.5 N
    j = n + n // 10  # dropped 2 N
    assert y[j] == pytest.approx(force[j] + width / 2, abs=0.01)


# ---------------------------------------------------------------- state save/restore

def test_deepcopy_and_pickle_continue_bit_for_bit():
    rows = varying_inputs(600)
    ins = rig(seed=11)
    run(ins, rows[:200])
    snap, blob = copy.deepcopy(ins), pickle.dumps(ins)
    ref = run(ins, rows[200:])
    assert np.array_equal(run(snap, rows[200:]), ref)
    assert np.array_equal(run(pickle.loads(blob), rows[200:]), ref)
    fresh = rig(seed=11)  # a copy taken before the first sample starts the same way
    twin = copy.deepcopy(fresh)
    assert np.array_equal(run(fresh, rows), run(twin, rows))


# ---------------------------------------------------------------- DAC

def test_dac_levels_and_clipping():
    ins = rig()
    lsb = 2 * 24.0 / 4096
    v = np.linspace(-30.0, 30.0, 12001)  # 5 mV steps, below the 11.7 mV LSB
    out = np.array([ins.command(x, -x) for x in v])
    assert np.array_equal(out[:, 1], np.array([ins.command(-x, x)[0] for x in v]))
    y = out[:, 0]
    steps = np.diff(y)
    assert np.all((steps == 0) | (np.abs(steps - lsb) < 1e-12))
    assert len(np.unique(y)) == 4096
    assert y.min() == -24.0 and y.max() == pytest.approx(24.0 - lsb, abs=1e-12)
    inside = np.abs(v) <= 24.0 - lsb
    assert np.max(np.abs(y - v)[inside]) <= lsb / 2 + 1e-12
    assert ins.command(0.0, 0.0) == (0.0, 0.0)
    low = Instrumentation(mode=1, sample_time=H, seed=0, R=R, a=A, V_max=12.0)
    assert low.command(100.0, -100.0) == (12.0 - 24.0 / 4096, -12.0)


# ---------------------------------------------------------------- argument checks

def test_bad_arguments_raise():
    with pytest.raises(ValueError):
        Instrumentation(mode=2, sample_time=H, seed=0, R=R, a=A)
    with pytest.raises(ValueError):
        rig(h=0.0)
    with pytest.raises(ValueError):
        rig().measure(REST[:-1])
    with pytest.raises(ValueError):
        SensorSettings(range_force=(10.0, -10.0))
    with pytest.raises(ValueError):
        dataclasses.replace(SensorSettings(), noise_accel=-1.0)
