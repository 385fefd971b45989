"""Plant physics against independent computations: statics, kinematics, energy, symmetry, solve_ivp."""
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from dynplat_fmu.core.kinematics import interior_angles, jacobian
from dynplat_fmu.core.parameters import PlatformParameters
from dynplat_fmu.core.platform import PlatformModel

from plant import damping, n_z_at_rest, sink_speed, static_voltage

P = PlatformParameters()
REST = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def lengths_numpy(x, theta, y, phi, p=P):
    """Actuator lengths from joint positions, written independently of kinematics.py."""
    out = []
    for s in (-1.0, 1.0):
        joint_platform = np.array([s * p.R * math.cos(theta), p.h + x + s * p.R * math.sin(theta)])
        joint_base = np.array([s * p.a * math.cos(phi), y + s * p.a * math.sin(phi)])
        out.append(np.linalg.norm(joint_platform - joint_base))
    return np.array(out)


def test_rest_geometry_matches_spec():
    A_T = jacobian(0, 0, 0, 0, P.R, P.a, P.h)
    assert A_T[0][0] == pytest.approx(0.99388, abs=1e-5) and A_T[1][0] == pytest.approx(0.99388, abs=1e-5)
    assert A_T[0][1] == pytest.approx(-0.19878, abs=1e-5) and A_T[1][1] == pytest.approx(0.19878, abs=1e-5)
    assert math.degrees(interior_angles(0, 0, 0, 0, P.R, P.a, P.h)[0]) == pytest.approx(83.66, abs=0.01)
    assert static_voltage() == pytest.approx(0.8966, abs=1e-4)


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0, 0.0), (0.01, 0.05, -0.008, 0.03), (-0.03, -0.1, 0.02, -0.04)])
def test_A_is_J_transpose_by_finite_differences(pose):
    x, theta, y, phi = pose
    eps = 1e-6
    J_fd = np.column_stack([
        (lengths_numpy(x + eps, theta, y, phi) - lengths_numpy(x - eps, theta, y, phi)) / (2 * eps),
        (lengths_numpy(x, theta + eps, y, phi) - lengths_numpy(x, theta - eps, y, phi)) / (2 * eps)])
    J = np.array(jacobian(x, theta, y, phi, P.R, P.a, P.h))
    np.testing.assert_allclose(J, J_fd, atol=1e-8)
    # The closed form in the interior angles, for the SPEC's sign rule (see kinematics.py).
    alpha1, alpha2 = interior_angles(x, theta, y, phi, P.R, P.a, P.h)
    A = np.array([[math.sin(alpha1 + theta), math.sin(alpha2 - theta)],
                  [-P.R * math.sin(alpha1), P.R * math.sin(alpha2)]])
    np.testing.assert_allclose(A, J.T, atol=1e-12)


def test_static_equilibrium_voltage_holds_the_platform():
    model = PlatformModel(params=P)
    V = static_voltage()
    for _ in range(1500):
        model.step(1 / 1500, V, V, REST)
    assert abs(model.state[0]) < 1e-9 and abs(model.state[2]) < 1e-9


def test_free_sinking_speed_with_zero_voltage():
    # Steady state of M x_ddot = -c_v (sum n_z^2) x_dot - M g, c_v = K_B^2 (K_T K_E/R_T + C_f).
    expected = -sink_speed()
    model = PlatformModel(params=P)
    for _ in range(75):  # 50 ms: many 1.2 ms time constants, 0.6 mm of sinking
        model.step(1 / 1500, 0.0, 0.0, REST)
    assert model.state[2] == pytest.approx(expected, rel=2e-3)
    assert expected == pytest.approx(-0.012, rel=0.01)


def test_coulomb_friction_slows_the_sink():
    params = PlatformParameters(T_c=0.004, omega_c=2.0)
    c_v = damping(params)
    n_z = n_z_at_rest(params)

    def force_balance(v):  # per actuator: n_z F = M g/2 with F = -c_v l_dot - K_B T_c tanh(K_B l_dot/omega_c)
        l_dot = n_z * v
        F = -c_v * l_dot - params.K_B * params.T_c * math.tanh(params.K_B * l_dot / params.omega_c)
        return 2 * n_z * F - params.M_P * params.g

    expected = brentq(force_balance, -1.0, 0.0)
    model = PlatformModel(params=params)
    for _ in range(75):
        model.step(1 / 1500, 0.0, 0.0, REST)
    assert model.state[2] == pytest.approx(expected, rel=2e-3)
    assert abs(expected) < 0.9 * sink_speed(params)   # slower than without friction


def test_saturation_and_end_stop():
    model = PlatformModel(params=P)
    assert model.saturate(30.0) == P.V_max and model.saturate(-30.0) == -P.V_max and model.saturate(1.0) == 1.0
    for _ in range(int(8 * 1500)):  # sinks 12 mm/s onto the lower stop at -50 mm of stroke
        model.step(1 / 1500, 0.0, 0.0, REST)
    s = model.signals(0.0, 0.0, REST)
    overshoot = model.l_nominal[0] - s.l1 - P.stroke
    # At rest on the stops the spring carries the weight: 2 n_z k overshoot = M g (n_z at the stop).
    n_z = (P.h + s.x) / s.l1
    assert overshoot == pytest.approx(P.M_P * P.g / (2 * n_z * P.k_stop), rel=0.02)
    assert s.stroke_alarm and abs(s.x_dot) < 1e-6


def _payload_energy(m_L, d_L, x, theta, x_dot, theta_dot, p=P):
    vel_s = -d_L * math.sin(theta) * theta_dot
    vel_z = x_dot + d_L * math.cos(theta) * theta_dot
    return 0.5 * m_L * (vel_s ** 2 + vel_z ** 2) + m_L * p.g * (x + d_L * math.sin(theta))


def test_power_balance_per_step():
    """Electrical energy in = copper losses + (K_E/K_T)(friction losses + stored mechanical energy).

    K_E ψ̇ I is the electrical power converted; the motor delivers K_T I ψ̇ mechanically (Table 1
    has K_E ≠ K_T by 0.5 %, so the two differ by that ratio). Base at rest, off-centre payload.
    """
    p = PlatformParameters(T_c=0.003)
    model = PlatformModel(params=p, n_substeps=1)
    h, m_L, d_L = 2e-5, 1.5, 0.08

    def record(V1, V2):
        s = model.signals(V1, V2, REST, m_L, d_L)
        psi_dot = (p.K_B * s.l1_dot, p.K_B * s.l2_dot)
        electrical = V1 * s.I1 + V2 * s.I2
        copper = p.R_T * (s.I1 ** 2 + s.I2 ** 2)
        friction = sum(p.C_f * w * w + p.T_c * math.tanh(w / p.omega_c) * w for w in psi_dot)
        stored = (0.5 * p.J_A * sum(w * w for w in psi_dot) + 0.5 * p.M_P * s.x_dot ** 2
                  + 0.5 * p.J_P * s.theta_dot ** 2 + p.M_P * p.g * s.x
                  + _payload_energy(m_L, d_L, s.x, s.theta, s.x_dot, s.theta_dot, p))
        return electrical, copper, friction, stored

    residuals, throughput = [], []
    t = 0.0
    V = lambda t: (1.2 + 2.0 * math.sin(40 * t), 0.6 - 1.5 * math.sin(25 * t + 0.4))
    V1, V2 = V(0.0)
    before = record(V1, V2)
    for k in range(4000):
        model.step(h, V1, V2, REST, m_L, d_L)
        after = record(V1, V2)  # voltages held over the step: evaluate with the same V
        e_in = 0.5 * h * (before[0] + after[0])
        copper = 0.5 * h * (before[1] + after[1])
        friction = 0.5 * h * (before[2] + after[2])
        residuals.append(e_in - copper - p.K_E / p.K_T * (friction + after[3] - before[3]))
        throughput.append(abs(e_in))
        t += h
        V1, V2 = V(t)
        before = record(V1, V2)
    residuals, throughput = np.abs(residuals), np.array(throughput)
    assert residuals.max() < 1e-3 * throughput.max()
    assert abs(sum(residuals)) < 1e-4 * throughput.sum()


def test_mirror_inputs_give_mirrored_pitch():
    base = (0.004, 0.02, -0.1, 0.02, 0.1, -0.5)
    mirrored_base = (0.004, 0.02, -0.1, -0.02, -0.1, 0.5)
    a = PlatformModel(params=P, theta0=0.01)
    b = PlatformModel(params=P, theta0=-0.01)
    for k in range(300):
        V1, V2 = 0.9 + 0.5 * math.sin(k / 50), 0.7 - 0.3 * math.cos(k / 30)
        a.step(1 / 1500, V1, V2, base, 1.0, 0.05, 2.0, 0.3)
        b.step(1 / 1500, V2, V1, mirrored_base, 1.0, -0.05, 2.0, -0.3)
    xa, tha, xda, thda = a.state
    xb, thb, xdb, thdb = b.state
    assert xa == pytest.approx(xb, abs=1e-13) and tha == pytest.approx(-thb, abs=1e-13)
    assert xda == pytest.approx(xdb, abs=1e-11) and thda == pytest.approx(-thdb, abs=1e-11)
    assert abs(tha) > 1e-3


def test_off_centre_payload_static_voltages():
    """Solve A F = F_D independently (the platform's and payload's weight and moment) and apply it."""
    m_L, d_L = 2.0, 0.1
    J = np.array(jacobian(0, 0, 0, 0, P.R, P.a, P.h))
    F_D = np.array([(P.M_P + m_L) * P.g, m_L * P.g * d_L])
    F = np.linalg.solve(J.T, F_D)
    V1, V2 = F * P.R_T / (P.K_B * P.K_T)
    x_ddot, theta_ddot = PlatformModel(params=P).accelerations(0, 0, 0, 0, V1, V2, REST, m_L, d_L, 0.0, 0.0)
    assert abs(x_ddot) < 1e-12 and abs(theta_ddot) < 1e-12
    assert V2 > V1  # the payload sits toward actuator 2


# ---- integrator accuracy against solve_ivp -------------------------------------------------
H = 1 / 1500
DURATION = 20.0


def scripted_voltages(t):
    Vs = static_voltage()
    return (Vs + 0.3 * math.sin(2 * math.pi * 0.7 * t) + 0.2 * math.sin(2 * math.pi * 3.1 * t + 1.0),
            Vs + 0.25 * math.sin(2 * math.pi * 0.5 * t + 0.3) - 0.2 * math.sin(2 * math.pi * 2.3 * t))


def sine_base(t, A=0.01, B=math.radians(2), w=6.0):
    return (A * math.sin(w * t), A * w * math.cos(w * t), -A * w * w * math.sin(w * t),
            B * math.sin(w * t), B * w * math.cos(w * t), -B * w * w * math.sin(w * t))


def extrapolated(sample, tau):
    y, yd, ydd, phi, phid, phidd = sample
    return (y + yd * tau + 0.5 * ydd * tau * tau, yd + ydd * tau, ydd,
            phi + phid * tau + 0.5 * phidd * tau * tau, phid + phidd * tau, phidd)


def reference(base_inside_step):
    """solve_ivp (DOP853, rtol 1e-10) step by step with the voltages held, as the FMU sees them."""
    rhs_model = PlatformModel(params=P)
    n = int(round(DURATION / H))
    state = np.zeros(4)
    states = [state]
    for k in range(n):
        t_k = k * H
        V1, V2 = scripted_voltages(t_k)

        def f(t, s):
            x_dd, th_dd = rhs_model.accelerations(s[0], s[1], s[2], s[3], V1, V2, base_inside_step(k, t), 0, 0, 0, 0)
            return [s[2], s[3], x_dd, th_dd]

        state = solve_ivp(f, (t_k, t_k + H), state, method="DOP853", rtol=1e-10, atol=1e-12).y[:, -1]
        states.append(state)
    return np.array(states)


def fmu_like(hold_base):
    model = PlatformModel(params=P, hold_base=hold_base)
    states = [list(model.state)]
    for k in range(int(round(DURATION / H))):
        model.step(H, *scripted_voltages(k * H), sine_base(k * H))
        states.append(list(model.state))
    return np.array(states)


@pytest.mark.parametrize("hold_base", [False, True], ids=["extrapolated-base", "held-base"])
def test_integrator_matches_solve_ivp_over_20s(hold_base):
    if hold_base:
        ref = reference(lambda k, t: sine_base(k * H))
    else:
        ref = reference(lambda k, t: extrapolated(sine_base(k * H), t - k * H))
    got = fmu_like(hold_base)
    assert np.abs(got[:, 0] - ref[:, 0]).max() < 1e-6
    assert np.abs(got[:, 1] - ref[:, 1]).max() < 1e-5
    assert np.ptp(ref[:, 0]) > 0.01  # the test moves the platform


def test_extrapolated_base_matches_the_continuous_base_motion():
    """With the base's velocity and acceleration used inside the step the plant is also within
    tolerance of the reference driven by the true, continuous 6 rad/s base motion."""
    ref = reference(lambda k, t: sine_base(t))
    got = fmu_like(hold_base=False)
    assert np.abs(got[:, 0] - ref[:, 0]).max() < 1e-6
    assert np.abs(got[:, 1] - ref[:, 1]).max() < 1e-5


def test_long_communication_steps_get_enough_substeps():
    """A host with a 0.2 s step (fmpy's SSP runner at stop time / 100) still gets the plant:
    the state after 1 s equals the one of 1/1500 s steps to within the integration error."""
    fine, coarse = PlatformModel(params=P), PlatformModel(params=P)
    V = static_voltage() + 0.2
    for _ in range(1500):
        fine.step(1 / 1500, V, V - 0.1, REST)
    for _ in range(5):
        coarse.step(0.2, V, V - 0.1, REST)
    np.testing.assert_allclose(coarse.state, fine.state, rtol=1e-6, atol=1e-9)


def test_the_work_per_step_is_capped_and_a_longer_step_changes_nothing():
    """At most MAX_SUBSTEPS RK4 steps per communication step: a step that would need more
    (a 1e9 s step, or 1e300 s) is refused before the state moves; n_substeps and max_substep
    are refused outside their declared ranges."""
    from dynplat_fmu.core.platform import MAX_SUBSTEP_RANGE, MAX_SUBSTEPS, N_SUBSTEPS_RANGE
    model = PlatformModel(params=P, x0=0.001)
    h_max = MAX_SUBSTEPS / 3000.0
    for h in (1.001 * h_max, 1e9, 1e300):
        with pytest.raises(ValueError, match=re.escape(f"step {h:g} s is above the longest step")):
            model.step(h, 0.9, 0.9, REST)
        assert model.state == [0.001, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="n_substeps"):
        PlatformModel(params=P, n_substeps=N_SUBSTEPS_RANGE[1] + 1)
    for max_substep in (0.5 * MAX_SUBSTEP_RANGE[0], 2.0 * MAX_SUBSTEP_RANGE[1], math.nan):
        with pytest.raises(ValueError, match="max_substep"):
            PlatformModel(params=P, max_substep=max_substep)
    model.step(1e-300, 0.9, 0.9, REST)       # any short step is fine: the state moves by ~ h
    assert model.state[:2] == [0.001, 0.0] and max(abs(v) for v in model.state[2:]) < 1e-290
