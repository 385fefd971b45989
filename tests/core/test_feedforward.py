"""Feedforward (core/feedforward.py) against the plant physics and the exact kinematics.

First principles used:
  * the base-induced actuator motion of a platform held at X = 0 is the time derivative of
    the actuator lengths along the base trajectory (checked by finite differences of
    kinematics.lengths, not through the block's own kinematics call);
  * with exact hats the base motion costs the plant no force: at X = 0, X_dot = 0 the
    plant's acceleration under V0 + C_FFW and a moving base equals its acceleration under
    V0 with the base frozen at the same pose, also with C_f and J_A 1000x (so C_F and C_B
    matter), which pins every factor of C_FFW;
  * the static voltage holding gravity, M_P g/(2 n_z) R_T/(K_B K_T) with
    n_z = h/sqrt(h^2 + (a - R)^2), plus C_FFW keeps a platform started at rest at X = 0
    within 1 % (peak-to-peak, after 0.5 s, over 10 s) of the base's 10 mm / 2 deg at 6 rad/s;
    without feedforward it follows the base (> 50 %);
  * with every hat +/-5 % the back-e.m.f. part, which dominates, is off by
    (1 +/- 0.05)^2 - 1, and since the plant's response to a voltage error is its response to
    the base times that relative error, the residual is ~10 % of the uncompensated motion.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

from dynplat_fmu.core.block_parts import HatParameters
from dynplat_fmu.core.feedforward import Feedforward
from dynplat_fmu.core.kinematics import lengths
from dynplat_fmu.core.parameters import PlatformParameters
from dynplat_fmu.core.platform import PlatformModel

from plant import H, closed_loop, static_voltage

W = 6.0                     # rad/s
Y_AMP = 0.010               # m
PHI_AMP = math.radians(2.0)  # rad


def base_motion(t):
    s, c = math.sin(W * t), math.cos(W * t)
    return (Y_AMP * s, W * Y_AMP * c, -W * W * Y_AMP * s,
            PHI_AMP * s, W * PHI_AMP * c, -W * W * PHI_AMP * s)


def run_plant(feedforward, duration=10.0):
    """Platform from rest at X = 0 under the base motion; V = static + C_FFW (or static)."""
    V_static = static_voltage()

    def control(t, s, b):
        C1, C2 = feedforward.step(t, *b)[:2] if feedforward else (0.0, 0.0)
        return V_static + C1, V_static + C2

    states = closed_loop(control, duration, base=base_motion)
    x, theta = states[:, 0], states[:, 1]
    settled = slice(int(round(0.5 / H)), None)
    return np.ptp(x[settled]) / (2 * Y_AMP), np.ptp(theta[settled]) / (2 * PHI_AMP)


@pytest.fixture(scope="module")
def uncompensated():
    return run_plant(None)


def test_demand_is_the_time_derivative_of_the_actuator_lengths():
    p = PlatformParameters()
    ff = Feedforward()
    d = 1e-4
    for t in (0.1, 0.37, 0.8, 1.3):
        def l_of(tt):
            y, _, _, phi, _, _ = base_motion(tt)
            return np.array(lengths(0.0, 0.0, y, phi, p.R, p.a, p.h))
        l_dot_fd = (l_of(t + d) - l_of(t - d)) / (2 * d)
        l_ddot_fd = (l_of(t + d) - 2 * l_of(t) + l_of(t - d)) / d ** 2
        ld1, ld2, ldd1, ldd2 = ff.demand(*base_motion(t))
        assert np.allclose([ld1, ld2], l_dot_fd, rtol=0, atol=1e-8)
        assert np.allclose([ldd1, ldd2], l_ddot_fd, rtol=0, atol=1e-5)
    # The rates really are those of inclined actuators with the joints at +/-a, not the
    # paper's vertical shorthand -(y_dot -/+ R phi_dot cos phi).
    y, y_dot, _, phi, phi_dot, _ = base_motion(0.0)
    ld1, ld2, _, _ = ff.demand(*base_motion(0.0))
    assert abs(ld2 + (y_dot + p.R * phi_dot * math.cos(phi))) > 0.01 * abs(ld2)


@pytest.mark.parametrize("scale", [1.0, 1000.0])
def test_with_exact_hats_the_base_motion_costs_the_plant_no_force(scale):
    p = PlatformParameters(C_f=scale * 5e-6, J_A=scale * 4.35e-9)
    hats = HatParameters(C_f=p.C_f, J_A=p.J_A)
    ff = Feedforward(hats=hats, sample_time=H, lead_steps=0.0)
    plant = PlatformModel(params=p)  # state X = 0, X_dot = 0
    V0 = 0.9
    for t in (0.05, 0.3, 0.61, 1.0):
        base = base_motion(t)
        C1, C2 = ff.step(t, *base)[:2]
        moving = plant.signals(V0 + C1, V0 + C2, base)
        frozen = plant.signals(V0, V0, (base[0], 0.0, 0.0, base[3], 0.0, 0.0))
        assert moving.x_ddot == pytest.approx(frozen.x_ddot, rel=0, abs=1e-9)
        assert moving.theta_ddot == pytest.approx(frozen.theta_ddot, rel=0, abs=1e-9)
        assert (moving.F1, moving.F2) == pytest.approx((frozen.F1, frozen.F2), rel=1e-10)
        # ... and it is a real cancellation: the base speed is ~0.1 m/s at the joints.
        assert max(abs(C1), abs(C2)) > 1.0


def test_platform_stays_within_one_percent_of_the_base_motion(uncompensated):
    heave, pitch = run_plant(Feedforward())
    assert heave < 0.01 and pitch < 0.01
    heave_off, pitch_off = uncompensated
    assert heave_off > 0.5 and pitch_off > 0.5


def test_hold_compensation_removes_the_half_step_lag():
    # lead_steps = 0 is eq. 7 at the input instant; held over the step it lags by h/2,
    # a residual ~ W h/2 = 0.2 % of the base motion. The mid-step value removes it.
    heave0, pitch0 = run_plant(Feedforward(lead_steps=0.0), duration=3.0)
    heave, pitch = run_plant(Feedforward(), duration=3.0)
    assert 0.5 * W * H / 2 < heave0 < 2 * W * H / 2
    assert heave < 0.2 * heave0 and pitch < 0.2 * pitch0


@pytest.mark.parametrize("factor", [1.05, 0.95])
def test_hat_errors_leave_the_proportional_residual(factor, uncompensated):
    heave, pitch = run_plant(Feedforward(hats=HatParameters().scaled(factor)))
    expected = abs(factor ** 2 - 1.0)  # C_EMF = K_B_hat K_E_hat l_dot carries the error
    heave_off, pitch_off = uncompensated
    assert 0.7 * expected < heave / heave_off < 1.3 * expected
    assert 0.7 * expected < pitch / pitch_off < 1.3 * expected


def test_each_part_vanishes_with_its_parameter_and_scales_linearly():
    base = base_motion(0.2)
    names = dict(zip(Feedforward.OUTPUTS, Feedforward().step(0.0, *base)))
    for part, parameter in (("C_B", "J_A"), ("C_F", "C_f"), ("C_EMF", "K_E")):
        for i in (1, 2):
            assert abs(names[f"{part}{i}"]) > 0.0
        zero = dict(zip(Feedforward.OUTPUTS, Feedforward(
            hats=dataclasses.replace(HatParameters(), **{parameter: 0.0})).step(0.0, *base)))
        triple = dict(zip(Feedforward.OUTPUTS, Feedforward(
            hats=HatParameters().scaled(3.0, [parameter])).step(0.0, *base)))
        for i in (1, 2):
            assert zero[f"{part}{i}"] == 0.0
            assert triple[f"{part}{i}"] == pytest.approx(3.0 * names[f"{part}{i}"], rel=1e-12)
            for other in {"C_B", "C_F", "C_EMF"} - {part}:
                assert zero[f"{other}{i}"] == names[f"{other}{i}"]
    for i in (1, 2):
        assert names[f"C_FFW{i}"] == pytest.approx(
            names[f"C_B{i}"] + names[f"C_F{i}"] + names[f"C_EMF{i}"], rel=1e-15)
    # R_T/K_T sets the current parts (C_B, C_F), not the back-e.m.f.
    doubled = dict(zip(Feedforward.OUTPUTS, Feedforward(
        hats=HatParameters().scaled(2.0, ["R_T"])).step(0.0, *base)))
    for i in (1, 2):
        assert doubled[f"C_B{i}"] == pytest.approx(2 * names[f"C_B{i}"], rel=1e-12)
        assert doubled[f"C_F{i}"] == pytest.approx(2 * names[f"C_F{i}"], rel=1e-12)
        assert doubled[f"C_EMF{i}"] == names[f"C_EMF{i}"]


def test_alpha_cross_check_reads_the_pose_error():
    p = PlatformParameters()
    ff = Feedforward()
    base = base_motion(0.3)
    s = PlatformModel(params=p).signals(0.0, 0.0, base)  # platform at X = 0, base pitched
    e1, e2 = ff.step(0.0, *base, s.alpha1, s.alpha2)[-2:]
    assert abs(e1) < 1e-12 and abs(e2) < 1e-12
    # Platform 2 mm up, base at rest: cos(alpha) = (a - R)/sqrt((a - R)^2 + (h + x)^2).
    x = 0.002
    s = PlatformModel(params=p, x0=x).signals(0.0, 0.0, (0.0,) * 6)
    e1, e2 = ff.step(0.0, *(0.0,) * 6, s.alpha1, s.alpha2)[-2:]
    d = p.a - p.R
    expected = math.acos(d / math.hypot(d, p.h + x)) - math.acos(d / math.hypot(d, p.h))
    assert e1 == pytest.approx(expected, rel=1e-9) and e2 == pytest.approx(expected, rel=1e-9)
    assert expected > 4e-4  # ~0.23 mrad per mm of heave


def test_enable_outputs_zero_before_t_on_and_then_the_live_signal():
    t_on = 0.5
    late, always = Feedforward(t_on=t_on), Feedforward()
    n = int(round(1.0 / H))
    for k in range(n):
        t = k * H
        base = base_motion(t)
        a, b = late.step(t, *base, 1.46, 1.46), always.step(t, *base, 1.46, 1.46)
        if t < t_on - 1e-9:
            assert a[:8] == (0.0,) * 8
        else:
            assert a == b
        assert a[8:] == b[8:]  # the cross-check is live throughout
    off = Feedforward(enabled=False)
    assert off.step(1.0, *base_motion(1.0))[:8] == (0.0,) * 8


def test_t_on_on_the_time_grid_switches_at_that_step():
    ff = Feedforward(t_on=5.0)
    k_on = 7500
    t_before, t_at = (k_on - 1) * H, k_on * H  # k H rounds to either side of 5.0
    assert ff.step(t_before, *base_motion(1.0))[0] == 0.0
    assert ff.step(t_at, *base_motion(1.0))[0] != 0.0


def test_state_round_trips_bit_for_bit():
    ff = Feedforward(t_on=0.4)  # saved while still off: the switch-on must survive the copy
    for k in range(400):
        ff.step(k * H, *base_motion(k * H), 1.46, 1.46)
    clones = [copy.deepcopy(ff), pickle.loads(pickle.dumps(ff))]
    for k in range(400, 1200):
        t = k * H
        reference = ff.step(t, *base_motion(t), 1.46, 1.47)
        for clone in clones:
            assert clone.step(t, *base_motion(t), 1.46, 1.47) == reference


def test_non_finite_inputs_hold_the_last_finite_value():
    ff = Feedforward()
    good = ff.step(0.0, *base_motion(0.1), 1.46, 1.46)
    held = ff.step(H, math.nan, *base_motion(0.1)[1:], math.inf, 1.46)
    assert held == good


def test_set_sample_time_moves_the_lead_and_parameters_are_validated():
    base = base_motion(0.1)
    a, b = Feedforward(sample_time=H), Feedforward(sample_time=2 * H)
    a.set_sample_time(2 * H)
    assert a.step(0.0, *base) == b.step(0.0, *base)
    with pytest.raises(ValueError, match="sample time"):
        a.set_sample_time(0.0)
    with pytest.raises(ValueError, match="lead_steps"):
        Feedforward(lead_steps=-1.0)
    with pytest.raises(ValueError, match="K_T"):
        Feedforward(hats=HatParameters(K_T=0.0))
    with pytest.raises(ValueError, match="J_A"):
        Feedforward(hats=HatParameters(J_A=-1e-9))
    with pytest.raises(ValueError, match="h "):
        Feedforward(hats=HatParameters(h=math.nan))
    with pytest.raises(ValueError, match="t_on"):
        Feedforward(t_on=math.inf)


def test_the_lead_is_capped_at_one_second_with_a_warning():
    """A very long step does not extrapolate the base motion over it: the lead stops at
    MAX_LEAD = 1 s, the same output as a block whose lead is 1 s by its own parameters."""
    from dynplat_fmu.core.feedforward import MAX_LEAD, Feedforward
    base = (0.01, 0.06, -0.36, 0.03, 0.2, -1.2)
    reference = Feedforward(hats=None, sample_time=1.0, lead_steps=MAX_LEAD)
    for h in (1e3, 1e300):
        block = Feedforward(hats=None, sample_time=1.0 / 1500.0)
        with pytest.warns(UserWarning, match="shortened to 1 s"):
            block.set_sample_time(h)
        assert block.step(0.0, *base, 1.4, 1.4) == reference.step(0.0, *base, 1.4, 1.4)
