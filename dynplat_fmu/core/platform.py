"""Rigid-body dynamics of the platform on two ball-screw actuators (paper eq. 1-4, made exact).

State X = (x, theta), X_dot. For actuator i (motor angle psi_i = K_B l_i, no inductance):
    current   I_i = (V_i - K_E psi_dot_i) / R_T
    rod force F_i = K_B (K_T I_i - C_f psi_dot_i - T_c tanh(psi_dot_i/omega_c)) - J_A K_B^2 l_ddot_i + F_stop,i
and with l_ddot = A^T X_ddot + q (kinematics.py), the platform with a point payload m_L at
offset d_L obeys
    (M(theta) + J_A K_B^2 A A^T) X_ddot = A [f_i - J_A K_B^2 q] - F_D - v
    f_i = (K_B K_T/R_T) V_i - c_v l_dot_i - K_B T_c tanh(K_B l_dot_i/omega_c) + F_stop,i
    M = [[M_P + m_L, m_L d_L cos th], [m_L d_L cos th, J_P + m_L d_L^2]],  v = (-m_L d_L th_dot^2 sin th, 0)
    F_D = (M_P g + m_L g + F_L, m_L g d_L cos th + T_L)
Coulomb friction is smooth (tanh over the motor speed scale omega_c) so the fixed-step
integrator stays accurate. The end stops are a spring-damper that acts only while the
actuator is beyond nominal length +/- stroke and never pulls the platform into the stop.

Integration: classic RK4 with n_substeps per communication step, more when the step is
longer than n_substeps * max_substep (the actuators' 1.2 ms time constants make RK4
unstable beyond about 3 ms, so a host with a long step still gets an accurate plant).
The work per communication step is capped at MAX_SUBSTEPS RK4 steps (about 4 s of CPU), so
the step range is 0 < h <= MAX_SUBSTEPS * max_substep (33 s at the default 1/3000 s); a
longer step is refused with ValueError before anything changes, since a plant run with
longer substeps would be unstable, not merely inaccurate. Voltages are held over
the step (the amplifier output of the last command); the base motion inside the step is
either extrapolated with its own velocity and acceleration (constant base acceleration,
default, kinematically consistent) or held at the step-start values.

The Platform FMU ships this module, with kinematics and sensors, compiled by Cython
(fmu/compiled.py): platform.pxd declares PlatformModel and _HeldDynamics extension types with C
fields (named by the same ``__slots__`` here, so an FMU state is the same data in either build) and
their per-step methods with C doubles; the arithmetic is the same IEEE double operations in the
same order, so both give the same numbers bit for bit.
"""
from __future__ import annotations

import math  # the compiled module's math.tanh is the C library's (platform.pxd), as Python's is
from math import ceil

from .kinematics import SIDES, actuator, actuators_at, base_terms, end_accelerations, interior_angles
from .parameters import PlatformParameters


# The most RK4 steps one communication step may take: the bound on work per step.
MAX_SUBSTEPS = 100_000
# The ranges of n_substeps and max_substep (s). Below 1e-6 s (1000 substeps of the 1/1500 s
# step) RK4's local error for the 1.2 ms time constants, ~(dt/tau)^5/120 < 1e-18, is below
# rounding: more substeps only cost time. Above 0.01 s RK4 is unstable for any plant whose
# back-e.m.f. damping rate exceeds 280 1/s (Table 1: 817 1/s, stable to 3.4 ms).
N_SUBSTEPS_RANGE = (1, 1000)
MAX_SUBSTEP_RANGE = (1e-6, 0.01)


class PlantSignals:
    """True plant signals at one instant (SI units)."""

    __slots__ = ("x", "theta", "x_dot", "theta_dot", "x_ddot", "theta_ddot", "l1", "l2", "l1_dot", "l2_dot",
                 "F1", "F2", "I1", "I2", "alpha1", "alpha2", "a_P1", "a_P2", "a_B1", "a_B2", "y", "phi",
                 "stroke_alarm")


class PlatformModel:
    """The plant: state, inputs held over a step, and an RK4 integrator.

    Parameters
    ----------
    params : PlatformParameters
        Plant parameters (validated here).
    x0, theta0, x_dot0, theta_dot0 : float
        Initial state, m, rad, m/s, rad/s.
    n_substeps : int
        Least number of RK4 steps per communication step, within N_SUBSTEPS_RANGE.
    hold_base : bool
        Hold the base motion over the step instead of extrapolating it.
    max_substep : float
        Longest RK4 step, s (default 1/3000: two per 1/1500 s step), within
        MAX_SUBSTEP_RANGE.
    """

    # The fields, which the compiled build's extension type (platform.pxd) declares as C fields.
    __slots__ = ("p", "n_substeps", "max_substep", "hold_base", "state", "l_nominal", "_k_V", "_c_v", "_m_A",
                 "_friction_force", "_friction_rate", "_stroke", "_R", "_a", "_h")

    def __init__(self, *, params: PlatformParameters, x0=0.0, theta0=0.0, x_dot0=0.0, theta_dot0=0.0,
                 n_substeps: int = 2, hold_base: bool = False, max_substep: float = 1.0 / 3000.0):
        params.validate()
        lo, hi = N_SUBSTEPS_RANGE
        if not lo <= n_substeps <= hi:
            raise ValueError(f"parameter n_substeps = {n_substeps} must lie in {lo}..{hi}")
        lo, hi = MAX_SUBSTEP_RANGE
        if not lo <= max_substep <= hi:
            raise ValueError(f"parameter max_substep = {max_substep} must lie in [{lo:g}, {hi:g}] s")
        self.p = params
        self.n_substeps = int(n_substeps)
        self.max_substep = float(max_substep)
        self.hold_base = bool(hold_base)
        self.state = [float(x0), float(theta0), float(x_dot0), float(theta_dot0)]
        p = params
        # Nominal lengths at X = Y = 0 define the middle of the stroke.
        self.l_nominal = tuple(actuator(s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p.R, p.a, p.h)[0]
                               for s in SIDES)
        self._k_V = p.force_per_volt
        self._c_v = p.c_v
        self._m_A = p.reflected_inertia
        self._friction_force = p.K_B * p.T_c
        self._friction_rate = p.K_B / p.omega_c
        self._stroke = p.stroke
        self._R, self._a, self._h = p.R, p.a, p.h

    # -- physics ---------------------------------------------------------------------------
    def saturate(self, V):
        """The amplifier output for a command V: V clamped to +-V_max.

        Parameters
        ----------
        V : float
            The voltage command, V.
        """
        V_max = self.p.V_max
        return V_max if V > V_max else (-V_max if V < -V_max else V)

    def _stop_force(self, l, l_dot, l_nominal):
        p = self.p
        overshoot = l - l_nominal
        if overshoot > p.stroke:
            return min(0.0, -p.k_stop * (overshoot - p.stroke) - p.c_stop * l_dot)
        if overshoot < -p.stroke:
            return max(0.0, p.k_stop * (-p.stroke - overshoot) - p.c_stop * l_dot)
        return 0.0

    def accelerations(self, x, theta, x_dot, theta_dot, V1, V2, base, m_L, d_L, F_L, T_L, detail=False):
        """X_ddot = (x_ddot m/s^2, theta_ddot rad/s^2) at a state; with detail=True also the
        per-actuator (l, l_dot, F, I).

        Parameters
        ----------
        x, theta : float
            Platform heave, m, and pitch, rad.
        x_dot, theta_dot : float
            Their rates, m/s and rad/s.
        V1, V2 : float
            Amplifier voltages of actuators 1 and 2, V.
        base : Motion
            Base motion (y, y_dot, y_ddot, phi, phi_dot, phi_ddot), m and rad.
        m_L, d_L : float
            Point payload mass, kg, and its offset along the platform toward actuator 2, m.
        F_L, T_L : float
            Extra external force on the platform, N, positive down, and torque, N m.
        detail : bool
            Whether to return the per-actuator values too.
        """
        held = _HeldDynamics(self, V1, V2, m_L, d_L, F_L, T_L)
        terms = self._terms_at(base, 0.0)
        if not detail:
            return held.accel(x, theta, x_dot, theta_dot, terms)
        x_ddot, theta_ddot, l1, ld1, F1, I1, l2, ld2, F2, I2 = held.detail(x, theta, x_dot, theta_dot, terms)
        return x_ddot, theta_ddot, ((l1, ld1, F1, I1), (l2, ld2, F2, I2))

    # -- time stepping ---------------------------------------------------------------------
    def _base_at(self, base, tau: float):
        y: float; y_dot: float; y_ddot: float; phi: float; phi_dot: float; phi_ddot: float
        y, y_dot, y_ddot, phi, phi_dot, phi_ddot = base
        if self.hold_base or tau == 0.0:
            return y, y_dot, y_ddot, phi, phi_dot, phi_ddot
        return (y + tau * (y_dot + 0.5 * tau * y_ddot), y_dot + tau * y_ddot, y_ddot,
                phi + tau * (phi_dot + 0.5 * tau * phi_ddot), phi_dot + tau * phi_ddot, phi_ddot)

    def _terms_at(self, base, tau: float):
        """kinematics.base_terms() of the base motion tau (s) into the step (_base_at)."""
        y, y_dot, y_ddot, phi, phi_dot, phi_ddot = self._base_at(base, tau)
        return base_terms(y, y_dot, y_ddot, phi, phi_dot, phi_ddot, self._a, self._h)

    @property
    def longest_step(self) -> float:
        """The longest communication step (s) within MAX_SUBSTEPS substeps of max_substep."""
        return MAX_SUBSTEPS * self.max_substep

    def check_step(self, h) -> None:
        """Raise ValueError for a communication step that would need more than MAX_SUBSTEPS RK4
        steps; nothing changes.

        Parameters
        ----------
        h : float
            The communication step, s.
        """
        if not h / self.max_substep <= MAX_SUBSTEPS + 1e-9:
            raise ValueError(f"step {h:g} s is above the longest step the Platform supports, "
                             f"{self.longest_step:g} s: it would need {h / self.max_substep:.3g} RK4 steps of at "
                             f"most max_substep = {self.max_substep:g} s, and one communication step takes at most "
                             f"{MAX_SUBSTEPS} (a longer substep would make the plant unstable)")

    def step(self, h, V1, V2, base, m_L=0.0, d_L=0.0, F_L=0.0, T_L=0.0):
        """Advance the state by h (check_step) with amplifier voltages and loads held.

        Parameters
        ----------
        h : float
            The communication step, s.
        V1, V2 : float
            Amplifier voltages of actuators 1 and 2, V.
        base : Motion
            Base motion at the start of the step (y, y_dot, y_ddot, phi, phi_dot, phi_ddot), m and rad.
        m_L, d_L : float
            Point payload mass, kg, and its offset along the platform toward actuator 2, m.
        F_L, T_L : float
            Extra external force on the platform, N, positive down, and torque, N m.
        """
        self._integrate(h, _HeldDynamics(self, V1, V2, m_L, d_L, F_L, T_L), base)

    def step_and_read(self, h, V1, V2, base, m_L=0.0, d_L=0.0, F_L=0.0, T_L=0.0) -> tuple:
        """step(), then signal_values() at the new state for the base at the end of the step
        (base_at_end): what the FMU outputs after each step, its held terms formed once.

        Parameters
        ----------
        h : float
            The communication step, s.
        V1, V2 : float
            Amplifier voltages of actuators 1 and 2, V.
        base : Motion
            Base motion at the start of the step, m and rad.
        m_L, d_L : float
            Point payload mass, kg, and its offset along the platform toward actuator 2, m.
        F_L, T_L : float
            Extra external force on the platform, N, positive down, and torque, N m.
        """
        held = _HeldDynamics(self, V1, V2, m_L, d_L, F_L, T_L)
        self._integrate(h, held, base)
        return self._values(held, self._base_at(base, h))

    def _integrate(self, h, held, base):
        """RK4 over h (s) with the held dynamics `held` (_HeldDynamics) and base motion `base`."""
        ratio: float; dt: float; hd: float; w: float
        a1x: float; a1t: float; a2x: float; a2t: float; a3x: float; a3t: float; a4x: float; a4t: float
        v2x: float; v2t: float; v3x: float; v3t: float; v4x: float; v4t: float
        ratio = h / self.max_substep
        if not ratio <= MAX_SUBSTEPS + 1e-9:
            self.check_step(h)
        n = max(self.n_substeps, ceil(ratio - 1e-9))
        dt = h / n
        hd, w = 0.5 * dt, dt / 6.0
        b0 = bm = b1 = self._terms_at(base, 0.0)   # a held base: one instant for every stage
        x: float; th: float; xd: float; thd: float
        x, th, xd, thd = self.state
        for k in range(n):
            if not self.hold_base:  # b0 is the last substep's b1: the same instant
                bm = self._terms_at(base, (k + 0.5) * dt)
                b1 = self._terms_at(base, (k + 1) * dt)
            a1x, a1t = held.accel(x, th, xd, thd, b0)
            v2x, v2t = xd + hd * a1x, thd + hd * a1t
            a2x, a2t = held.accel(x + hd * xd, th + hd * thd, v2x, v2t, bm)
            v3x, v3t = xd + hd * a2x, thd + hd * a2t
            a3x, a3t = held.accel(x + hd * v2x, th + hd * v2t, v3x, v3t, bm)
            v4x, v4t = xd + dt * a3x, thd + dt * a3t
            a4x, a4t = held.accel(x + dt * v3x, th + dt * v3t, v4x, v4t, b1)
            x += w * (xd + 2.0 * (v2x + v3x) + v4x)
            th += w * (thd + 2.0 * (v2t + v3t) + v4t)
            xd += w * (a1x + 2.0 * (a2x + a3x) + a4x)
            thd += w * (a1t + 2.0 * (a2t + a3t) + a4t)
            b0 = b1
        self.state = [x, th, xd, thd]

    def signal_values(self, V1, V2, base, m_L=0.0, d_L=0.0, F_L=0.0, T_L=0.0) -> tuple:
        """signals() as one flat tuple, in the order of PlantSignals.__slots__.

        Parameters
        ----------
        V1, V2 : float
            Amplifier voltages of actuators 1 and 2, V.
        base : Motion
            Base motion now, m and rad.
        m_L, d_L : float
            Point payload mass, kg, and its offset along the platform toward actuator 2, m.
        F_L, T_L : float
            Extra external force on the platform, N, positive down, and torque, N m.
        """
        return self._values(_HeldDynamics(self, V1, V2, m_L, d_L, F_L, T_L), self._base_at(base, 0.0))

    def signals(self, V1, V2, base, m_L=0.0, d_L=0.0, F_L=0.0, T_L=0.0) -> PlantSignals:
        """All true signals at the current state for held voltages and loads.

        Parameters
        ----------
        V1, V2 : float
            Amplifier voltages of actuators 1 and 2, V.
        base : Motion
            Base motion now, m and rad.
        m_L, d_L : float
            Point payload mass, kg, and its offset along the platform toward actuator 2, m.
        F_L, T_L : float
            Extra external force on the platform, N, positive down, and torque, N m.
        """
        s = PlantSignals()
        for name, value in zip(PlantSignals.__slots__, self.signal_values(V1, V2, base, m_L, d_L, F_L, T_L)):
            setattr(s, name, value)
        return s

    def _values(self, held, base) -> tuple:
        x, th, xd, thd = self.state
        y, y_dot, y_ddot, phi, phi_dot, phi_ddot = base
        x_ddot, th_ddot, l1, ld1, F1, I1, l2, ld2, F2, I2 = held.detail(
            x, th, xd, thd, base_terms(y, y_dot, y_ddot, phi, phi_dot, phi_ddot, self._a, self._h))
        alpha1, alpha2 = interior_angles(x, th, y, phi, self._R, self._a, self._h)
        a_P1, a_P2 = end_accelerations(x_ddot, th, thd, th_ddot, self._R)
        a_B1, a_B2 = end_accelerations(y_ddot, phi, phi_dot, phi_ddot, self._a)
        l1_nominal, l2_nominal = self.l_nominal
        stroke_alarm = (abs(l1 - l1_nominal) > self._stroke) or (abs(l2 - l2_nominal) > self._stroke)
        return (x, th, xd, thd, x_ddot, th_ddot, l1, l2, ld1, ld2, F1, F2, I1, I2, alpha1, alpha2,
                a_P1, a_P2, a_B1, a_B2, y, phi, stroke_alarm)

    def base_at_end(self, base, h):
        """The base motion the plant assumes at the end of a step (for its outputs).

        Parameters
        ----------
        base : Motion
            Base motion at the start of the step, m and rad.
        h : float
            The step, s.
        """
        return self._base_at(base, h)


class _HeldDynamics:
    """The plant's accelerations for voltages V1, V2 (V) and payload (m_L kg at d_L m, F_L N, T_L
    N.m) held over a step: the terms fixed over the step formed once here, for the nine
    evaluations of a communication step."""

    # The fields, which the compiled build's extension type (platform.pxd) declares as C fields.
    __slots__ = ("model", "V1", "V2", "T_L", "m_A", "c_v", "friction_force", "friction_rate", "R", "k_V_V1",
                 "k_V_V2", "m_L_d_L", "M_L", "J_L", "m_L_g_d_L", "M_L_g_F_L", "l1_nominal", "l2_nominal", "stroke")

    def __init__(self, model: PlatformModel, V1, V2, m_L, d_L, F_L, T_L):
        p = model.p
        M_P, J_P, g = p.M_P, p.J_P, p.g
        self.model, self.V1, self.V2, self.T_L = model, V1, V2, T_L
        self.m_A, self.c_v = model._m_A, model._c_v
        self.friction_force, self.friction_rate, self.R = model._friction_force, model._friction_rate, model._R
        self.k_V_V1, self.k_V_V2 = model._k_V * V1, model._k_V * V2
        # With M_L = M_P + m_L, J_L = J_P + m_L d_L^2:
        self.m_L_d_L, self.M_L, self.J_L, self.m_L_g_d_L = m_L * d_L, M_P + m_L, J_P + m_L * d_L * d_L, m_L * g * d_L
        self.M_L_g_F_L = self.M_L * g + F_L
        self.l1_nominal, self.l2_nominal = model.l_nominal
        self.stroke = model._stroke

    def _solve(self, x, theta, x_dot, theta_dot, base):
        """(x_ddot, theta_ddot) and the terms detail() needs: per actuator the length l, rate
        l_dot, force without the inertial part f, Jacobian row (J_x, J_theta) and q."""
        m_A = self.m_A
        l1, ld1, J1x, J1t, q1, l2, ld2, J2x, J2t, q2, ct, st = actuators_at(x, theta, x_dot, theta_dot, base, self.R)
        f1, f2 = self.k_V_V1 - self.c_v * ld1, self.k_V_V2 - self.c_v * ld2
        if not -self.stroke <= l1 - self.l1_nominal <= self.stroke:  # on an end stop (the call costs time, the test little)
            f1 += self.model._stop_force(l1, ld1, self.l1_nominal)
        if not -self.stroke <= l2 - self.l2_nominal <= self.stroke:
            f2 += self.model._stop_force(l2, ld2, self.l2_nominal)
        if self.friction_force:
            f1 -= self.friction_force * math.tanh(self.friction_rate * ld1)
            f2 -= self.friction_force * math.tanh(self.friction_rate * ld2)
        m11 = self.M_L + m_A * (J1x * J1x + J2x * J2x)
        m12 = self.m_L_d_L * ct + m_A * (J1x * J1t + J2x * J2t)
        m22 = self.J_L + m_A * (J1t * J1t + J2t * J2t)
        b1, b2 = f1 - m_A * q1, f2 - m_A * q2
        rhs_x = J1x * b1 + J2x * b2 - self.M_L_g_F_L + self.m_L_d_L * theta_dot * theta_dot * st
        rhs_t = J1t * b1 + J2t * b2 - self.m_L_g_d_L * ct - self.T_L
        inv_det = 1.0 / (m11 * m22 - m12 * m12)
        x_ddot = (m22 * rhs_x - m12 * rhs_t) * inv_det
        theta_ddot = (m11 * rhs_t - m12 * rhs_x) * inv_det
        return x_ddot, theta_ddot, l1, ld1, f1, J1x, J1t, q1, l2, ld2, f2, J2x, J2t, q2

    def accel(self, x, theta, x_dot, theta_dot, base):
        """(x_ddot, theta_ddot) in m/s^2, rad/s^2 at the state (m, rad, m/s, rad/s) for the base
        given as kinematics.base_terms()."""
        x_ddot, theta_ddot, l1, ld1, f1, J1x, J1t, q1, l2, ld2, f2, J2x, J2t, q2 = self._solve(
            x, theta, x_dot, theta_dot, base)
        return x_ddot, theta_ddot

    def detail(self, x, theta, x_dot, theta_dot, base):
        """accel() and per actuator the length, rate, force on the platform and motor current,
        as (x_ddot, theta_ddot, l1, l1_dot, F1, I1, l2, l2_dot, F2, I2)."""
        x_ddot, theta_ddot, l1, ld1, f1, J1x, J1t, q1, l2, ld2, f2, J2x, J2t, q2 = self._solve(
            x, theta, x_dot, theta_dot, base)
        # Per actuator F = f - m_A (J_x x_ddot + J_theta theta_ddot + q), I = (V - K_E K_B l_dot)/R_T.
        p, m_A = self.model.p, self.m_A
        K_E_K_B = p.K_E * p.K_B
        F1 = f1 - m_A * (J1x * x_ddot + J1t * theta_ddot + q1)
        F2 = f2 - m_A * (J2x * x_ddot + J2t * theta_ddot + q2)
        I1, I2 = (self.V1 - K_E_K_B * ld1) / p.R_T, (self.V2 - K_E_K_B * ld2) / p.R_T
        return x_ddot, theta_ddot, l1, ld1, F1, I1, l2, ld2, F2, I2
