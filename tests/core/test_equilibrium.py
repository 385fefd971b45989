"""EquilibriumPoint (core/equilibrium.py) in closed loop with the plant, from first principles.

The loop is closed as in the co-simulation: at each step the plant's true forces (and
accelerations, angles) at the current state, under the voltage held over the last step, go
into the block, whose output is held over the next plant step. Base at rest, platform
started at rest at X = 0 with V = 0.

First principles used (per actuator at X = 0: l_dot = n_z x_dot, n_z = h/sqrt(h^2 + (a-R)^2),
back-e.m.f. damping c_v = K_B^2 (K_T K_E/R_T + C_f)):
  * with V = 0 the weight is carried by the damping alone: 2 n_z c_v n_z x_dot = -M g, the sink
    v_sink = M g/(2 n_z^2 c_v) ~ 12 mm/s;
  * with the loop closed and exact hats, the force is fed back through a filter of DC gain 1,
    so the steady state needs x_dot = 0; while the filter output rises the platform sinks by
    v_sink times the area between 1 and the filter's step response, which for a 2nd-order
    Butterworth of cut-off w_c is sqrt(2)/w_c (0.225 s at 1 Hz); a payload step m likewise
    costs m g/(2 n_z^2 c_v) sqrt(2)/w_c;
  * a wrong force-voltage gain, g = (K_B K_T/R_T)(R_T_hat/(K_T_hat K_B_hat)) != 1, leaves the
    drift (g - 1) v_sink;
  * the Active Force law subtracts M_hat X_ddot* from the force; at a steady drift X_ddot = 0,
    so a mass estimate 5 % off changes neither the steady state nor the drift rate: with the
    same force-gain error both modes drift alike;
  * but the *measured* X_ddot* need not be zero at DC: an accelerometer offset b becomes the
    force error M_hat b, fed back with the gain g, i.e. the extra drift -g M_hat b/(2 n_z^2 c_v)
    in mode 2 (the Fig. 13 vs Fig. 14 mechanism); mode 1 never reads the acceleration.
"""
from __future__ import annotations

import copy
import math
import re
import pickle

import numpy as np
import pytest

from dynplat_fmu.core.block_parts import HatParameters
from dynplat_fmu.core.equilibrium import EquilibriumPoint, steady_heave_drift
from dynplat_fmu.core.filters import CutoffLoweredWarning
from dynplat_fmu.core.kinematics import jacobian
from dynplat_fmu.core.sensors import MODE_IDEAL, MODE_RIG, Instrumentation, SensorSettings

from plant import H, P, closed_loop, damping, n_z_at_rest, sink_speed

PAYLOAD = 2.0  # kg, centred
N_Z, C_V = n_z_at_rest(P), damping(P)
V_SINK = sink_speed(P)                               # m/s
LAG = math.sqrt(2.0) / (2 * math.pi * 1.0)           # s, default 2nd order 1 Hz


def heave_in_loop(block, duration, payload_at=None, accel_offset=0.0):
    """Heave x(t) (m) of the plant driven by the block's C_E (None: V = 0); the block sees the
    heave acceleration accel_offset (m/s^2) high, as from a biased accelerometer."""
    def control(t, s, b):
        if block is None:
            return 0.0, 0.0
        return block.step(t, s.F1, s.F2, s.x_ddot + accel_offset, s.theta_ddot, s.alpha1, s.alpha2)

    payload = None if payload_at is None else (lambda t: PAYLOAD if t >= payload_at else 0.0)
    x = closed_loop(control, duration, payload=payload)[:, 0]
    return H * np.arange(1, len(x) + 1), x


def rate(t, x, t0, t1):
    """Mean drift rate (m/s): slope of the least-squares line over [t0, t1]."""
    m = (t >= t0) & (t <= t1)
    return np.polyfit(t[m], x[m], 1)[0]


def at(t, x, time):
    return x[int(round(time / H)) - 1]


def test_open_loop_sinks_at_the_damping_rate():
    t, x = heave_in_loop(None, 0.5)
    assert rate(t, x, 0.1, 0.5) == pytest.approx(-V_SINK, rel=0.01)
    assert 11e-3 < V_SINK < 13e-3


@pytest.mark.parametrize("mode", [1, 2])
def test_gravity_sink_is_removed_and_a_payload_step_absorbed(mode):
    t, x = heave_in_loop(EquilibriumPoint(mode=mode), 7.0, payload_at=3.0)
    assert abs(rate(t, x, 1.5, 3.0)) < 1e-3          # the brief's bound, 1 mm/s
    assert abs(rate(t, x, 1.5, 3.0)) < 1e-3 * V_SINK  # and in fact ~0
    assert at(t, x, 3.0) == pytest.approx(-V_SINK * LAG, rel=0.03)
    # the payload step: sinks while the filter catches up, then holds again
    v_payload = sink_speed(P, PAYLOAD)
    assert at(t, x, 7.0) - at(t, x, 3.0) == pytest.approx(-v_payload * LAG, rel=0.05)
    assert abs(rate(t, x, 4.5, 7.0)) < 1e-3
    assert abs(rate(t, x, 4.5, 7.0)) < 1e-3 * V_SINK


@pytest.mark.parametrize("factor", [1.05, 0.95])
def test_a_force_gain_error_leaves_the_predicted_drift(factor):
    hats = HatParameters().scaled(factor)
    gain = (P.K_B * P.K_T / P.R_T) * (hats.R_T / (hats.K_T * hats.K_B))  # = 1/factor
    t, x = heave_in_loop(EquilibriumPoint(hats=hats), 4.0)
    assert rate(t, x, 1.5, 4.0) == pytest.approx((gain - 1.0) * V_SINK, rel=0.03)
    assert abs(rate(t, x, 1.5, 4.0)) < 1e-3  # 5 % hats still meet the 1 mm/s of fig10


@pytest.mark.parametrize("gain_factor", [1.0, 1.05])
@pytest.mark.parametrize("mass_factor", [0.95, 1.05])
def test_active_force_drift_is_set_by_the_force_gain_not_the_mass_estimate(gain_factor, mass_factor):
    gain_hats = HatParameters().scaled(gain_factor, ["R_T", "K_T", "K_B"])
    both = HatParameters().scaled(gain_factor, ["R_T", "K_T", "K_B"]).scaled(mass_factor, ["M_P", "J_P"])
    t1, x1 = heave_in_loop(EquilibriumPoint(hats=gain_hats, mode=1), 4.0)
    t2, x2 = heave_in_loop(EquilibriumPoint(hats=both, mode=2), 4.0)
    drift1, drift2 = rate(t1, x1, 1.5, 4.0), rate(t2, x2, 1.5, 4.0)
    expected = (1.0 / gain_factor - 1.0) * V_SINK
    assert drift1 == pytest.approx(expected, rel=0.03, abs=1e-6)
    assert drift2 == pytest.approx(drift1, rel=0.01, abs=1e-6)


@pytest.mark.parametrize("offset", [0.05 * 9.80665, -0.2])
def test_an_accelerometer_offset_drifts_the_active_force_law_and_not_mode_1(offset):
    hats = HatParameters().scaled(1.05)   # the rig scenarios' magnitudes: g = 1/1.05, M_hat = 1.05 M_P
    gain = (P.K_B * P.K_T / P.R_T) * (hats.R_T / (hats.K_T * hats.K_B))
    # Per actuator, quasi-static: F = M g/(2 n_z) = g (F - M_hat b/(2 n_z)) - c_v n_z x_dot.
    expected1 = (gain - 1.0) * P.M_P * P.g / (2 * N_Z ** 2 * C_V)
    expected2 = ((gain - 1.0) * P.M_P * P.g - gain * hats.M_P * offset) / (2 * N_Z ** 2 * C_V)
    t1, x1 = heave_in_loop(EquilibriumPoint(hats=hats, mode=1), 4.0, accel_offset=offset)
    t2, x2 = heave_in_loop(EquilibriumPoint(hats=hats, mode=2), 4.0, accel_offset=offset)
    assert rate(t1, x1, 1.5, 4.0) == pytest.approx(expected1, rel=0.02)
    assert rate(t2, x2, 1.5, 4.0) == pytest.approx(expected2, rel=0.02)
    # An upward offset adds to the sink, a downward one takes from it.
    assert (abs(expected2) > abs(expected1)) == (offset > 0)
    assert steady_heave_drift(hats) == pytest.approx(expected1, rel=1e-12)
    assert steady_heave_drift(hats, mode=2, accel_offset=offset) == pytest.approx(expected2, rel=1e-12)
    assert steady_heave_drift(hats, mode=1, accel_offset=offset) == pytest.approx(expected1, rel=1e-12)


def test_the_rig_platform_accelerometer_offset_shifts_the_heave_acceleration_only():
    offset, R, a = 0.49, 0.2, 0.25
    true = [0.001, 0.002, 0.3, -0.1, 0.05, 0.07, 45.0, 46.0, 0.6, 0.61, 1.46, 1.46, 0.45, 0.45]
    rig = Instrumentation(mode=MODE_RIG, sample_time=H, seed=1, R=R, a=a,
                          settings=SensorSettings(offset_accel_platform=offset, noise_scale=0.0))
    plain = Instrumentation(mode=MODE_RIG, sample_time=H, seed=1, R=R, a=a, settings=SensorSettings(noise_scale=0.0))
    ideal = Instrumentation(mode=MODE_IDEAL, sample_time=H, seed=1, R=R, a=a,
                            settings=SensorSettings(offset_accel_platform=offset))
    for _ in range(3000):   # constant inputs: the filters stay settled
        biased, unbiased, exact = rig.measure(true), plain.measure(true), ideal.measure(true)
    lsb = 20.0 / 2 ** 12
    x_dd, th_dd, y_dd, ph_dd = (len(true) + k for k in range(4))
    assert biased[x_dd] - unbiased[x_dd] == pytest.approx(offset, abs=lsb)
    assert biased[x_dd] - 0.5 * (true[2] + true[3]) == pytest.approx(offset, abs=lsb)
    assert biased[th_dd] == pytest.approx(unbiased[th_dd], abs=lsb / R)
    n = len(true)   # the other channels and the base combinations are untouched
    assert biased[:2] + biased[4:n] + biased[y_dd:] == unbiased[:2] + unbiased[4:n] + unbiased[y_dd:]
    assert exact == true + [0.5 * (true[2] + true[3]), (true[3] - true[2]) / (2 * R),
                            0.5 * (true[4] + true[5]), (true[5] - true[4]) / (2 * a)]
    with pytest.raises(ValueError, match="offset_accel_platform"):
        SensorSettings(offset_accel_platform=math.nan)


def test_steady_output_is_the_force_times_volts_per_newton():
    hats = HatParameters().scaled(1.1, ["R_T"])
    block = EquilibriumPoint(hats=hats)
    for k in range(int(round(8.0 / H))):
        C1, C2 = block.step(k * H, 45.0, -12.5)
    assert C1 == pytest.approx(45.0 * hats.R_T / (hats.K_T * hats.K_B), rel=1e-9)
    assert C2 == pytest.approx(-12.5 * hats.R_T / (hats.K_T * hats.K_B), rel=1e-9)


def test_active_force_subtracts_the_inertial_force_through_A():
    hats = HatParameters()
    alpha1, alpha2 = 1.40, 1.52
    x_ddot, theta_ddot = 0.7, -2.0
    F = (45.0, 46.0)
    mode1, mode2 = EquilibriumPoint(hats=hats, mode=1), EquilibriumPoint(hats=hats, mode=2)
    for k in range(int(round(8.0 / H))):
        c1 = mode1.step(k * H, *F)
        c2 = mode2.step(k * H, *F, x_ddot, theta_ddot, alpha1, alpha2)
    # Force the mode-2 voltage leaves out, mapped to generalised forces by A = J^T, with J
    # at theta = 0 from the kinematics (J_i = (sin alpha_i, s_i R sin alpha_i)).
    dF = [(a - b) / hats.volts_per_newton for a, b in zip(c1, c2)]
    J = [(math.sin(alpha1), -hats.R * math.sin(alpha1)), (math.sin(alpha2), hats.R * math.sin(alpha2))]
    generalised = [J[0][j] * dF[0] + J[1][j] * dF[1] for j in range(2)]
    assert generalised == pytest.approx([hats.M_P * x_ddot, hats.J_P * theta_ddot], rel=1e-9)
    # That form of J is the exact Jacobian of the kinematics at a level platform.
    s1, s2 = (math.sin(a) for a in hats.rest_angles())
    J_rest = jacobian(0.0, 0.0, 0.0, 0.0, hats.R, hats.a, hats.h)
    assert J_rest[0] == pytest.approx((s1, -hats.R * s1), rel=1e-12)
    assert J_rest[1] == pytest.approx((s2, hats.R * s2), rel=1e-12)
    # Without angle inputs mode 2 uses the rest angles of its geometry.
    no_angles, rest_angles = EquilibriumPoint(hats=hats, mode=2), EquilibriumPoint(hats=hats, mode=2)
    assert no_angles.step(0.0, 40.0, 41.0, 0.3, 0.2) == \
        rest_angles.step(0.0, 40.0, 41.0, 0.3, 0.2, *hats.rest_angles())


def test_enable_switches_onto_the_running_filter():
    t_on = 2.0
    late, always = EquilibriumPoint(t_on=t_on), EquilibriumPoint()
    settled = 45.0 * HatParameters().volts_per_newton
    for k in range(int(round(3.0 / H))):
        t = k * H
        F = 45.0 + 0.5 * math.sin(6 * t)
        a, b = late.step(t, F, F), always.step(t, F, F)
        if t < t_on - 1e-9:
            assert a == (0.0, 0.0)
        else:
            assert a == b
            if abs(t - t_on) < 0.5 * H:  # the switch-on step: the settled value, no transient
                assert abs(a[0] - settled) < 0.02 * settled
    assert EquilibriumPoint(enabled=False).step(5.0, 45.0, 45.0) == (0.0, 0.0)


def test_sample_time_change_mid_run_does_not_jump():
    block = EquilibriumPoint()
    for k in range(3000):
        before = block.step(k * H, 45.0, 44.0)
    block.set_sample_time(2 * H)
    after = block.step(3000 * H, 45.0, 44.0)
    assert after == pytest.approx(before, rel=1e-6)
    for k in range(3000):
        out = block.step(2.0 + 2 * k * H, 30.0, 30.0)
    assert out == pytest.approx((30.0 * HatParameters().volts_per_newton,) * 2, rel=1e-6)
    with pytest.warns(CutoffLoweredWarning, match="EquilibriumPoint low-pass L cut-off 1 Hz lowered to 0.45 Hz"):
        block.set_sample_time(1.0)
    # Still a unity-DC low-pass, so the loop keeps its no-drift property at the long step.
    for k in range(100):
        out = block.step(20.0 + k, 30.0, 30.0)
    assert out == pytest.approx((30.0 * HatParameters().volts_per_newton,) * 2, rel=1e-9)


def test_state_round_trips_bit_for_bit():
    block = EquilibriumPoint(mode=2, t_on=0.5)
    inputs = lambda t: (45 + math.sin(7 * t), 44 + math.cos(5 * t), 0.1 * math.sin(6 * t),
                        0.3 * math.cos(6 * t), 1.46 + 1e-3 * math.sin(t), 1.461)
    for k in range(500):
        block.step(k * H, *inputs(k * H))
    clones = [copy.deepcopy(block), pickle.loads(pickle.dumps(block))]
    for k in range(500, 1500):
        reference = block.step(k * H, *inputs(k * H))
        for clone in clones:
            assert clone.step(k * H, *inputs(k * H)) == reference


def test_bad_inputs_keep_the_output_finite():
    block = EquilibriumPoint(mode=2)
    good = block.step(0.0, 45.0, 45.0, 0.1, 0.1, 1.46, 1.46)
    clone = copy.deepcopy(block)
    held = block.step(H, math.nan, math.inf, math.nan, -math.inf, math.nan, math.nan)
    assert held == clone.step(H, 45.0, 45.0, 0.1, 0.1, 1.46, 1.46)
    broken_angle = block.step(2 * H, 45.0, 45.0, 0.1, 0.1, 0.0, math.pi)
    assert all(math.isfinite(v) for v in good + broken_angle)


def test_parameters_are_validated():
    with pytest.raises(ValueError, match="mode"):
        EquilibriumPoint(mode=3)
    with pytest.raises(ValueError, match="filter_order"):
        EquilibriumPoint(filter_order=0)
    with pytest.raises(ValueError, match="cutoff_hz"):
        EquilibriumPoint(cutoff_hz=-1.0)
    with pytest.raises(ValueError, match="cutoff_hz = 800.0 Hz must lie in"):
        EquilibriumPoint(cutoff_hz=800.0)
    with pytest.raises(ValueError, match="R_T"):
        EquilibriumPoint(hats=HatParameters(R_T=0.0))
    with pytest.raises(ValueError, match="M_P"):
        EquilibriumPoint(hats=HatParameters(M_P=math.nan))


def test_a_step_too_short_for_the_filter_is_refused_and_changes_nothing():
    """Below 2 pi f_c h = 1e-5 a digital Butterworth's coefficients no longer hold its
    dynamics (its DC gain, 1 by design, drifts; near 1e-10 the design divides by zero): such
    a step is refused naming the bound; at the bound the DC gain is still 1 within 1e-5."""
    import pickle

    from dynplat_fmu.core.filters import butterworth
    block = EquilibriumPoint(hats=None, sample_time=1.0 / 1500.0)
    block.step(0.0, 45.0, 45.0)
    before = pickle.dumps(block)
    h_min = 1e-5 / (2.0 * math.pi * 1.0)
    for h in (1e-300, 1e-12, 0.99 * h_min):
        with pytest.raises(ValueError, match=re.escape(f"step {h:g} s is below the smallest step")):
            block.set_sample_time(h)
        assert pickle.dumps(block) == before
    for order in (1, 2, 4, 8):
        lowpass = butterworth(order, 1.0, 1.001 * h_min)
        lowpass.reset(1.0)   # settled on a unit input: the next output is the DC gain
        assert lowpass.step(1.0) == pytest.approx(1.0, abs=1e-5)
