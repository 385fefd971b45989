"""Drift Compensation controller (paper §4.2, eq. 16-20), with its pole-placement design.

    X*  = L_E (E* - E0 + Y*)                                                  (eq. 19)
    B   = (R_T_hat/K_T_hat) (-A^-1 M_hat - J_A_hat K_B_hat^2 A^T)
    C_C = B G_P X*  +  integral of B G_I X* dt                                (eq. 20)

E* the measured relative position (m, rad), Y* the base position estimate (m, rad), E0 the
reference, L_E a Butterworth low-pass, M_hat = diag(M_P_hat, J_P_hat) (kg, kg m^2); C_C in V per
actuator, G_P = diag(G_P_x, G_P_theta) in m/(rad s^2) and G_I in m/(rad s^3) between B and X*,
the integral clamped to +/- integrator_limit (V). Per axis the closed loop is
P(s) = s^2 (s + a) D_E(s) + (K_B G_P s + K_B G_I) N_E(s), a the back-e.m.f. damping rate (1/s);
`design_gains` places its dominant pair. Derivation, defaults and the E0 modes:
docs/controllers.md, "DriftCompensation".
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .block_parts import Enable, HatParameters, InputGuard, switch, switch_on_time
from .declare import configured, flag, integer, quantity
from .butterworth_prototype import analog_butterworth
from .filters import CUTOFF_MIN, MAX_ORDER, Integrator, butterworth, check_cutoff, step_biquad_pair

E0_AT_START = 0
E0_AT_T_ON = 1
E0_GIVEN = 2
LOWPASS_ORDER_RANGE = (0, MAX_ORDER)   # of L_E; 0: none

# A real actuator stands far from the platform (alpha ~ 84 deg at rest); the bound only keeps
# a broken angle signal (0 or pi) from making A singular.
_SIN_MIN = 0.1


@dataclass
class DriftSettings:
    """The DriftCompensation's settings, each declared once (core/declare.py): its FMU's
    parameter ports besides the estimates, in port order."""

    t_on: float = switch_on_time("drift compensation")
    enabled: bool = switch("drift compensation")
    bandwidth_x: float = quantity(2.0, "rad/s", "heave loop: the designed double pole at -bandwidth", min=0.0,
                                  min_exclusive=True)
    bandwidth_theta: float = quantity(2.0, "rad/s", "pitch loop: the designed double pole at -bandwidth", min=0.0,
                                      min_exclusive=True)
    lowpass_order: int = integer(2, "order of the Butterworth low-pass L_E (0: none)", bounds=LOWPASS_ORDER_RANGE)
    lowpass_cutoff_hz: float = quantity(10.0, "Hz", "cut-off of L_E", min=CUTOFF_MIN)
    E0_mode: int = integer(E0_AT_START, "E0: 0 captured at the first step, 1 captured at t_on, 2 given by E0_x, "
                           "E0_theta", bounds=(E0_AT_START, E0_GIVEN))
    # The given reference, also the value before a capture.
    E0_x: float = quantity(0.0, "m", "given E0 heave (E0_mode 2)")
    E0_theta: float = quantity(0.0, "rad", "given E0 pitch (E0_mode 2)")
    use_base_estimate: bool = flag(True, "Y* from the y_est, phi_est inputs (else the constant Y_m)")
    Y_m_x: float = quantity(0.0, "m", "constant base heave used without the estimate")
    Y_m_theta: float = quantity(0.0, "rad", "constant base pitch used without the estimate")
    # The M_P_est, J_P_est inputs are used while they are > 0 (SystemIdentification outputs 0 while off).
    use_identified_mass: bool = flag(False, "use the M_P_est, J_P_est inputs instead of M_P_hat, J_P_hat")
    integrator_limit: float = quantity(2.0, "V", "clamp of each actuator's integral contribution", min=0.0)
    # 80 % of the +/-50 mm stroke in heave, and 0.2 rad (= 0.04 m/R) in pitch.
    alarm_x: float = quantity(0.04, "m", "alarm when |E_x - E0_x| exceeds this", min=0.0, min_exclusive=True)
    alarm_theta: float = quantity(0.2, "rad", "alarm when |E_theta - E0_theta| exceeds this", min=0.0,
                                  min_exclusive=True)


class DriftGains(NamedTuple):
    """Gains of eq. 20 per axis. G_P in m/(rad s^2), G_I in m/(rad s^3): K_B G_P (s^-2) and
    K_B G_I (s^-3) are the closed loop's coefficients k_P, k_I (docs/controllers.md)."""
    G_P_x: float
    G_P_theta: float
    G_I_x: float
    G_I_theta: float


def damping_rates(hats: HatParameters) -> tuple[float, float]:
    """(a_x, a_theta) in 1/s: the back-e.m.f. damping per unit mass at the rest pose,
    D = (M + m_A A A^T)^-1 c_v A A^T, from the hat parameters.

    Parameters
    ----------
    hats : HatParameters
        The estimates (R_T, K_T, K_B, K_E, C_f, J_A, M_P, J_P and the geometry).
    """
    c_v = hats.K_B ** 2 * (hats.K_T * hats.K_E / hats.R_T + hats.C_f)
    m_A = hats.J_A * hats.K_B ** 2
    alpha1, alpha2 = hats.rest_angles()
    # A A^T at the rest pose: J = A^T has rows (sin alpha_i, -/+ R sin alpha_i).
    heave = math.sin(alpha1) ** 2 + math.sin(alpha2) ** 2
    pitch = hats.R ** 2 * (math.sin(alpha1) ** 2 + math.sin(alpha2) ** 2)
    return c_v * heave / (hats.M_P + m_A * heave), c_v * pitch / (hats.J_P + m_A * pitch)


def characteristic_polynomial(a: float, k_P: float, k_I: float, lowpass_order: int = 2,
                              lowpass_cutoff_hz: float = 10.0) -> np.ndarray:
    """Coefficients (highest power first) of s^2 (s + a) D_E(s) + (k_P s + k_I) N_E(s).

    Parameters
    ----------
    a : float
        The back-e.m.f. damping rate of the axis, 1/s (damping_rates).
    k_P, k_I : float
        The loop's coefficients K_B G_P (1/s^2) and K_B G_I (1/s^3).
    lowpass_order : int
        Order of the Butterworth L_E = N_E/D_E (0: none).
    lowpass_cutoff_hz : float
        Its cut-off, Hz.
    """
    num, den = analog_butterworth(lowpass_order, lowpass_cutoff_hz)   # L_E = N_E/D_E
    return np.polyadd(np.polymul([1.0, a, 0.0, 0.0], den), np.polymul([k_P, k_I], num))


def _place(a: float, poles, lowpass_order: int, lowpass_cutoff_hz: float) -> tuple[float, float]:
    """(k_P, k_I) that put the two poles into P(s) exactly."""
    num, den = analog_butterworth(lowpass_order, lowpass_cutoff_hz)
    base = np.polymul([1.0, a, 0.0, 0.0], den)   # P(s) = base + k_P s N_E + k_I N_E
    s_num = np.polymul([1.0, 0.0], num)
    p1, p2 = (complex(p) for p in poles)
    if abs(p1 - p2) <= 1e-9 * max(1.0, abs(p1)):
        # A double pole: P and P' vanish there.
        conditions = [(s_num, num, base, p1),
                      (np.polyder(s_num), np.polyder(num), np.polyder(base), p1)]
    else:
        conditions = [(s_num, num, base, p) for p in (p1, p2)]
    rows, rhs = [], []
    for c_P, c_I, c_0, p in conditions:
        vP, vI, v0 = np.polyval(c_P, p), np.polyval(c_I, p), np.polyval(c_0, p)
        rows += [[vP.real, vI.real], [vP.imag, vI.imag]]
        rhs += [-v0.real, -v0.imag]
    (k_P, k_I), _, rank, _ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    residual = np.abs(np.array(rows) @ np.array([k_P, k_I]) - np.array(rhs)).max()
    if rank < 2 or residual > 1e-6 * max(1.0, np.abs(rhs).max()):
        raise ValueError(f"poles {poles} cannot be placed with real gains: give a complex "
                         "conjugate pair or two real poles")
    return float(k_P), float(k_I)


def design_gains(hats: HatParameters | None = None, bandwidth=(2.0, 2.0), damping=(1.0, 1.0),
                 poles=None, lowpass_order: int = 2, lowpass_cutoff_hz: float = 10.0) -> DriftGains:
    """Gains that place the dominant closed-loop pair of each axis (docs/controllers.md).

    Parameters
    ----------
    hats : HatParameters or None
        The estimates the design uses (None: Table 1).
    bandwidth : tuple of float
        (w_x, w_theta) in rad/s, natural frequency of the dominant pair.
    damping : tuple of float
        (z_x, z_theta), its damping ratio (1: a double real pole at -w).
    poles : tuple or None
        ((p1, p2) heave, (p1, p2) pitch) in 1/s, overrides bandwidth and damping.
    lowpass_order, lowpass_cutoff_hz : int, float
        The L_E the block uses (order 0: none; cut-off in Hz).

    Raises ValueError for poles that are not in the left half plane, that cannot be placed
    with real gains, or that leave another closed-loop pole unstable.
    """
    hats = HatParameters() if hats is None else hats
    hats.validate()
    if poles is None:
        poles = []
        for w, z in zip(bandwidth, damping):
            if not (math.isfinite(w) and w > 0.0 and math.isfinite(z) and z > 0.0):
                raise ValueError(f"bandwidth {w!r} rad/s and damping {z!r} must be > 0")
            root = cmath.sqrt(z * z - 1.0)
            poles.append((-w * (z - root), -w * (z + root)))
    gains = []
    for axis, a, axis_poles in zip(("x", "theta"), damping_rates(hats), poles):
        if any(not complex(p).real < 0.0 for p in axis_poles):
            raise ValueError(f"poles_{axis} = {axis_poles} must lie in the left half plane")
        k_P, k_I = _place(a, axis_poles, lowpass_order, lowpass_cutoff_hz)
        roots = np.roots(characteristic_polynomial(a, k_P, k_I, lowpass_order, lowpass_cutoff_hz))
        if k_P <= 0.0 or k_I <= 0.0 or roots.real.max() >= 0.0:
            raise ValueError(f"poles_{axis} = {axis_poles} leave the closed loop unstable "
                             f"(poles {np.round(roots, 3).tolist()}) or need negative gains")
        gains.append((k_P / hats.K_B, k_I / hats.K_B))
    (G_P_x, G_I_x), (G_P_theta, G_I_theta) = gains
    return DriftGains(G_P_x, G_P_theta, G_I_x, G_I_theta)


def _positive_pair(value, name: str) -> tuple[float, float]:
    try:
        first, second = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"parameter {name} = {value!r} must be a pair of numbers") from None
    for v in (first, second):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"parameter {name} = {value!r} must hold finite positive numbers")
    return first, second


class DriftCompensation:
    """C_C of eq. 20 for both actuators (V), with the X* estimate and the E alarm.

    Parameters
    ----------
    settings : DriftSettings or None
        The loop bandwidths (rad/s, used when gains is None), L_E (lowpass_order, 0: no
        filter; lowpass_cutoff_hz in Hz), the E0 mode (E0_AT_START, E0_AT_T_ON or E0_GIVEN)
        and given E0 (m, rad), the base estimate or constant Y_m (m, rad), the identified
        mass, the integrator_limit (V), the alarm bounds on |E - E0| (m, rad), t_on (s; C_C
        is 0 V before it) and enabled (None: the declared defaults).
    hats : HatParameters or None
        The block's estimates (R_T, K_T, K_B, J_A, M_P, J_P, R used by the law; K_E, C_f, a,
        h also by the default design); validated here.
    sample_time : float
        The communication step h between step() calls, s.
    gains : DriftGains or None
        G_P in m/(rad s^2), G_I in m/(rad s^3); None: design_gains with the settings'
        bandwidths, `damping` and this L_E.
    damping : tuple of float
        (z_x, z_theta), the damping ratios of the design, used when gains is None.
    **changes
        Settings fields to replace, e.g. ``E0_mode=E0_GIVEN``.
    """

    # The fields, which the compiled build's extension type (drift.pxd) declares as C fields.
    __slots__ = ('hats', 'gains', 'lowpass_order', 'lowpass_cutoff_hz', 'E0_mode', 'E0', 'use_base_estimate', 'Y_m',
                 'use_identified_mass', 'integrator_limit', 'alarm_bounds', 'enable', '_volts_per_torque', '_m_A',
                 '_guard', '_captured', '_started', '_filtered', '_filters', '_biquads', '_integrators', 'h')

    OUTPUTS = ("C_C1", "C_C2", "x_est", "theta_est", "alarm")

    def __init__(self, settings: DriftSettings | None = None, *, hats: HatParameters | None = None,
                 sample_time: float = 1.0 / 1500.0, gains: DriftGains | None = None, damping=(1.0, 1.0),
                 **changes):
        s = configured(DriftSettings, settings, changes)
        hats = HatParameters() if hats is None else hats
        hats.validate()
        lowpass_order, lowpass_cutoff_hz, E0_mode = s.lowpass_order, s.lowpass_cutoff_hz, s.E0_mode
        check_cutoff("lowpass_cutoff_hz", lowpass_cutoff_hz, sample_time)
        if gains is None:
            gains = design_gains(hats, (float(s.bandwidth_x), float(s.bandwidth_theta)),
                                 _positive_pair(damping, "damping"), None, lowpass_order,
                                 lowpass_cutoff_hz)
        else:
            for name, value in zip(DriftGains._fields, gains):
                if not (math.isfinite(value) and value >= 0.0):
                    raise ValueError(f"parameter {name} = {value!r} must be finite and >= 0")
            gains = DriftGains(*(float(g) for g in gains))
        self.hats = hats
        self.gains = gains
        self.lowpass_order = lowpass_order
        self.lowpass_cutoff_hz = float(lowpass_cutoff_hz)
        self.E0_mode = E0_mode
        self.E0 = (float(s.E0_x), float(s.E0_theta))
        self.use_base_estimate = bool(s.use_base_estimate)
        self.Y_m = (float(s.Y_m_x), float(s.Y_m_theta))
        self.use_identified_mass = bool(s.use_identified_mass)
        self.integrator_limit = float(s.integrator_limit)
        self.alarm_bounds = (float(s.alarm_x), float(s.alarm_theta))
        self.enable = Enable(t_on=s.t_on, enabled=s.enabled)
        self._volts_per_torque = hats.R_T / hats.K_T     # V per N m at stall
        self._m_A = hats.J_A * hats.K_B ** 2             # reflected rotor inertia, kg
        self._guard = InputGuard([0.0] * 4 + list(hats.rest_angles()) + [0.0, 0.0])
        self._captured = E0_mode == E0_GIVEN
        self._started = False
        self._filtered = [0.0, 0.0]    # L_E(E* + Y*), m and rad
        self._filters: list = []
        self._biquads = None           # (b0, b1, b2, a1, a2, state) per filter, see set_sample_time
        self._integrators: list = []
        self.h = 0.0
        self.set_sample_time(sample_time)

    def set_sample_time(self, h: float) -> None:
        """Redesign L_E for the step h; a running filter restarts settled on its last output, so X*
        does not jump; the integrals keep their values. A cut-off above the new Nyquist frequency
        is lowered (filters.usable_cutoff). The step range is h >= filters.smallest_step(
        lowpass_cutoff_hz) (1.6e-7 s at 10 Hz; any h > 0 without L_E), with no upper bound; a
        shorter step raises ValueError and changes nothing.

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"sample time must be > 0 s, got {h!r}")
        if self.lowpass_order:
            filters = [butterworth(self.lowpass_order, self.lowpass_cutoff_hz, h,
                                   what="DriftCompensation low-pass L_E") for _ in range(2)]
            if self._started:
                for filt, value in zip(filters, self._filtered):
                    filt.reset(value)
            self._filters = filters
            # L_E of order 1 or 2 is one biquad, which step() runs written out (SosFilter.biquad).
            self._biquads = tuple(filt.biquad() for filt in filters) if self.lowpass_order <= 2 else None
        if self._integrators:
            for integrator in self._integrators:
                integrator.h = float(h)
        else:
            limit = self.integrator_limit
            self._integrators = [Integrator(sample_time=float(h), lower=-limit, upper=limit) for _ in range(2)]
        self.h = float(h)

    def _voltages(self, A11, A12, A21, A22, M_P, J_P, v_x, v_theta, w_x, w_theta):
        """B (v_x, v_theta) and B (w_x, w_theta), with B = (R_T/K_T)(-A^-1 M - m_A A^T), in V;
        v = G_P X*, w = G_I X* in m^2/s^2 and m/s^2 (module docstring, eq. 20)."""
        det = A11 * A22 - A12 * A21
        m_A = self._m_A
        k = self._volts_per_torque
        # A^-1 = [[A22, -A12], [-A21, A11]] / det;  A^T = [[A11, A21], [A12, A22]]; M v = (M_P v_x, J_P v_theta).
        f_x, f_theta = M_P * v_x, J_P * v_theta
        F1 = -(A22 * f_x - A12 * f_theta) / det - m_A * (A11 * v_x + A21 * v_theta)
        F2 = -(A11 * f_theta - A21 * f_x) / det - m_A * (A12 * v_x + A22 * v_theta)
        f_x, f_theta = M_P * w_x, J_P * w_theta
        G1 = -(A22 * f_x - A12 * f_theta) / det - m_A * (A11 * w_x + A21 * w_theta)
        G2 = -(A11 * f_theta - A21 * f_x) / det - m_A * (A12 * w_x + A22 * w_theta)
        return k * F1, k * F2, k * G1, k * G2

    def step(self, t, E_x, E_theta, y_est=0.0, phi_est=0.0, alpha1=None, alpha2=None,
             M_P_est=0.0, J_P_est=0.0):
        """Outputs for the step at time t (s), in OUTPUTS order.

        Parameters
        ----------
        t : float
            The step's time, s.
        E_x, E_theta : float
            Measured relative position E = X - Y, m and rad.
        y_est, phi_est : float
            Base position estimate Y*, m and rad (ignored with use_base_estimate false).
        alpha1, alpha2 : float or None
            Measured interior angles, rad (None: the rest angles of the estimated geometry).
        M_P_est, J_P_est : float
            Identified kg and kg m^2 (used with use_identified_mass).

        Returns
        -------
        tuple
            (C_C1 V, C_C2 V, x_est m, theta_est rad, alarm bool); C_C is 0 V while off.
        """
        # The guard turns a missing angle (NaN) into the last one, at first the rest angle.
        E_x, E_theta, y_est, phi_est, alpha1, alpha2, M_P_est, J_P_est = self._guard.check((
            E_x, E_theta, y_est, phi_est, math.nan if alpha1 is None else alpha1,
            math.nan if alpha2 is None else alpha2, M_P_est, J_P_est))
        if not self.use_base_estimate:
            y_est, phi_est = self.Y_m
        u_x, u_theta = E_x + y_est, E_theta + phi_est      # E* + Y*: X + E0 when Y* = Y
        filtered = self._filtered
        if self.lowpass_order:
            filt_x, filt_theta = self._filters
            if not self._started:
                filt_x.reset(u_x)
                filt_theta.reset(u_theta)
            if self._biquads:   # single-biquad L_E
                filtered[0], filtered[1] = step_biquad_pair(self._biquads, u_x, u_theta)
            else:
                filtered[0], filtered[1] = filt_x.step(u_x), filt_theta.step(u_theta)
        else:
            filtered[0], filtered[1] = u_x, u_theta
        switched_on = self.enable.step(t)
        if not self._captured and (self.E0_mode == E0_AT_START or switched_on):
            self.E0 = (filtered[0], filtered[1])
            self._captured = True
        self._started = True
        E0_x, E0_theta = self.E0
        x_est, theta_est = filtered[0] - E0_x, filtered[1] - E0_theta
        bound_x, bound_theta = self.alarm_bounds
        alarm = abs(E_x - E0_x) > bound_x or abs(E_theta - E0_theta) > bound_theta
        if not self.enable.on:
            return 0.0, 0.0, x_est, theta_est, alarm

        hats = self.hats
        M_P, J_P = hats.M_P, hats.J_P
        if self.use_identified_mass:
            if M_P_est > 0.0:
                M_P = M_P_est
            if J_P_est > 0.0:
                J_P = J_P_est
        # A at the absolute pitch E_theta + phi* (theta is needed now, not low-passed).
        theta = u_theta
        # Each bounded below by _SIN_MIN, as max(value, _SIN_MIN) but without the builtin call.
        sin1, sin2 = math.sin(alpha1), math.sin(alpha2)
        A11, A12 = math.sin(alpha1 + theta), math.sin(alpha2 - theta)
        sin1 = _SIN_MIN if sin1 < _SIN_MIN else sin1
        sin2 = _SIN_MIN if sin2 < _SIN_MIN else sin2
        A11 = _SIN_MIN if A11 < _SIN_MIN else A11
        A12 = _SIN_MIN if A12 < _SIN_MIN else A12
        A21, A22 = -hats.R * sin1, hats.R * sin2
        g = self.gains
        P1, P2, rate1, rate2 = self._voltages(A11, A12, A21, A22, M_P, J_P, g.G_P_x * x_est,
                                              g.G_P_theta * theta_est, g.G_I_x * x_est, g.G_I_theta * theta_est)
        int1, int2 = self._integrators
        if switched_on:
            int1.reset(0.0, rate1)
            int2.reset(0.0, rate2)
            I1 = I2 = 0.0
        else:
            I1, I2 = int1.step(rate1), int2.step(rate2)
        return P1 + I1, P2 + I2, x_est, theta_est, alarm
