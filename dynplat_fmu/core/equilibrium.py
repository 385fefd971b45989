"""Equilibrium Point controller (paper §4.1, eq. 8-10) and the Active Force law of ref. [5].

Mode 1, Equilibrium Point (eq. 10, the paper's law):

    C_E = R_T_hat / (K_T_hat K_B_hat) * L F*

F* = (F1, F2) the measured actuator forces, L a Butterworth low-pass per actuator. The
paper prints K_T_hat in the numerator; dimensionally and by eq. 11-14 it is R_T_hat:
(K_B K_T/R_T) V is the stall force of a voltage V, so R_T/(K_T K_B) is the voltage per
newton. The loop feeds the low-frequency part of the force the actuators already deliver
(F_DC, which balances gravity and payload, eq. 9) back as the voltage that produces it, so
the back-e.m.f. no longer has to: with exact hats the steady state needs l_dot = 0 (no
sink), and a wrong gain g = (K_B K_T/R_T)(R_T_hat/(K_T_hat K_B_hat)) leaves the drift
(g - 1) F_DC / c_v in actuator rate (c_v the back-e.m.f. damping), i.e. (g - 1) times the
12 mm/s open-loop sink in heave: 0.57 mm/s for g = 1/1.05.
It uses neither the mass matrix nor the accelerations ("to minimise parameter dependency").

Mode 2, Active Force [5] (Bouazza-Marouf & Hewit 1993): the disturbance is estimated from
the measured forces and the measured platform acceleration with the mass matrix,

    F_D* = A F* - M_hat X_ddot*,      M_hat = diag(M_P_hat, J_P_hat),

and the voltage that supplies it is commanded, low-passed like mode 1:

    C_E = R_T_hat / (K_T_hat K_B_hat) * L (A^-1 F_D*) = R_T_hat/(K_T_hat K_B_hat) * L (F* - A^-1 M_hat X_ddot*)

This is the active-force-control idea of Hewit & Burdess (disturbance = measured actuator
force minus model mass times measured acceleration, then push back with exactly that
force). It is implemented in actuator coordinates (L after A^-1) so that, with
M_hat X_ddot* = 0, mode 2 is mode 1 to the last bit. A is built from the measured angles with
the platform taken level (theta = 0, the pose the controller holds), which gives the closed
form A^-1 (f, tau) = ((f - tau/R_hat)/(2 sin alpha1), (f + tau/R_hat)/(2 sin alpha2)); the
row-1 error of theta != 0 is theta cos(alpha) ~ 0.11 theta.

Why this law and what M_hat does. It is the law the brief states for ref. [5] and the
classic active-force loop, so it is the fair comparison for Fig. 13. The estimate carries
the mass error as (M - M_hat) X_ddot, which vanishes whenever the platform is not
accelerating: with exact accelerometers the steady drift is that of mode 1 with the same
force gain g, whatever M_hat (tests/test_equilibrium.py shows it to 1 %). M_hat shapes only
the response while the platform accelerates; with M_hat exact the law even cancels most of
the force ripple that mode 1 passes at the base frequency (heave residual 0.0025 mm against
0.025 mm peak-to-peak under the 10 mm / 2 deg base motion with exact feedforward; 0.0037 mm
with M_hat 5 % high).

Why Fig. 13 drifts more: the accelerometer's DC error. What mode 2 adds to mode 1 is a
term that multiplies a *measured acceleration* by M_hat, and a measured acceleration is not
zero at DC: the paper's platform accelerometers are of the "active closed-loop type,
capable of detecting low-frequency motion", i.e. DC-coupled force-balance sensors that read
the specific force, 1 g at rest, which the rig has to take out with its calibration; what
is left (a zero-g offset, or a sensitivity error eps times the 1 g subtracted with the
nominal sensitivity: eps g) is a DC acceleration b that the platform does not have. The
Active Force law turns it into the force error M_hat b, and without position feedback
nothing else holds the platform, so it becomes a drift velocity. Mode 1 uses no
acceleration and is immune. Steady state, quasi-static (the mechanical time constant is
1.2 ms), base at rest, platform level, per actuator F = M g/(2 n_z) (n_z = sin alpha at
rest, the heave row of A):

    C_E,i = k_hat (F - M_hat b/(2 n_z)),  k_hat = R_T_hat/(K_T_hat K_B_hat)
    F = (K_B K_T/R_T) C_E,i - c_v l_dot,   l_dot = n_z x_dot
    =>  x_dot = [(g - 1) M g - g M_hat b] / (2 n_z^2 c_v),   g = (K_B K_T/R_T) k_hat

(mode 1: the same with b = 0). b > 0 (the sensor reads an upward acceleration that is not
there) makes the loop hold back force: more sink. The ratio of the two drifts does not
depend on the damping:

    drift_2 / drift_1 = 1 + g M_hat b / ((1 - g) M g)

For the rig scenarios (hats 5 % off, g = 1/1.05, M_hat = 1.05 M) and b = 0.05 g (the
scenarios' 5 % calibration error applied to the 1 g the sensor reads; 50 mg, inside the
initial zero-g offset of IC force-balance accelerometers, tens of mg) the ratio is 2.05:
fig14 -0.57 mm/s and fig13 -1.17 mm/s frictionless; the simulated fig14 and fig13 drift
5 % less (-0.542 and -1.12 mm/s), the Coulomb friction dithered by the base motion acting
as extra damping on both alike (with T_c = 0: -0.565 and -1.166 mm/s). A trimmed servo accelerometer (|b| ~ 1-5 mg) would give a
ratio of only 1.02-1.1 (1.5 needs b > 0.23 m/s^2): Fig. 13's "significant" drift needs a
DC acceleration error of tens of mg, and with the opposite sign (b < 0) mode 2 would drift
*less* than mode 1. The
model does not know ref. [5]'s rig calibration; it states what the Fig. 13 drift requires.
`steady_heave_drift` evaluates the formula. The mode-2 law itself is unchanged by this: the
offset is a property of the Platform's rig instrumentation (`accel_offset_platform`).

Filter. L defaults to 2nd order, 1 Hz: the payload changes are steps (DC), and 1 Hz lets the
loop absorb one in about 0.5 s (the platform sinks by F_step/(2 n_z^2 c_v) * sqrt(2)/(2 pi 1 Hz),
0.6 mm for 2 kg, before the loop has taken it over); a lower cut-off sinks further per
payload step and settles slower, a higher one feeds more of the base-frequency force (6 rad/s
is 0.95 Hz) and of the rig's force-sensor noise and hysteresis back into the voltage. The
2nd order matches the paper's analogue filters. Its DC gain is exactly 1, which the no-drift
property needs.

Enable semantics (block_parts.py): the filters run from the first step on the measured
inputs; the outputs are 0 before t_on and then the running filter output, so switching on
steps straight to the settled C_E. The filters start from zero, not at steady state on the
first sample: a co-simulation starts with V = 0, and if the base is moving then the first
force sample is the back-e.m.f. braking force (about 380 N at the base's 0.1 m/s), not the
load; a filter started on it would start C_E at 7.5 V and lift the platform by ~11 mm.
"""
from __future__ import annotations

import math

from .block_parts import Enable, HatParameters, InputGuard
from .filters import butterworth, check_cutoff, step_biquad_pair
from .kinematics import jacobian
from .parameters import PlatformParameters

MODE_EQUILIBRIUM_POINT = 1
MODE_ACTIVE_FORCE = 2

# A real actuator stands far from the platform (alpha ~ 84 deg at rest); the bound only keeps
# a broken angle signal (0 or pi) from dividing by zero in A^-1.
_SIN_ALPHA_MIN = 0.1


def steady_heave_drift(hats: HatParameters, plant: PlatformParameters | None = None,
                       mode: int = MODE_EQUILIBRIUM_POINT, accel_offset: float = 0.0) -> float:
    """Steady heave drift rate (m/s, negative = sinking) of the loop without position
    feedback: base at rest, level platform, no Coulomb friction, quasi-static
    (module docstring): [(g - 1) M g - g M_hat b] / (2 n_z^2 c_v), b = accel_offset (m/s^2,
    the DC error of the measured heave acceleration) in mode 2, b = 0 in mode 1."""
    plant = PlatformParameters() if plant is None else plant
    n_z = jacobian(0.0, 0.0, 0.0, 0.0, plant.R, plant.a, plant.h)[0][0]
    gain = hats.volts_per_newton * plant.K_B * plant.K_T / plant.R_T
    b = accel_offset if mode == MODE_ACTIVE_FORCE else 0.0
    return ((gain - 1.0) * plant.M_P * plant.g - gain * hats.M_P * b) / (2.0 * n_z ** 2 * plant.c_v)


class EquilibriumPoint:
    """C_E from the measured actuator forces (mode 1) or the Active Force law (mode 2).

    Args:
        hats: the block's estimates (R_T, K_T, K_B; mode 2 also M_P, J_P, R); validated here.
        sample_time: s, the communication step h between step() calls.
        mode: 1 Equilibrium Point (eq. 10) or 2 Active Force of ref. [5].
        filter_order: order of the Butterworth low-pass L (default 2).
        cutoff_hz: Hz, cut-off of L (default 1.0).
        t_on: s, switch-on time; outputs are 0 V before it.
        enabled: False keeps the block off.
    """

    OUTPUTS = ("C_E1", "C_E2")

    def __init__(self, *, hats: HatParameters | None = None, sample_time: float = 1.0 / 1500.0,
                 mode: int = MODE_EQUILIBRIUM_POINT, filter_order: int = 2, cutoff_hz: float = 1.0,
                 t_on: float = 0.0, enabled: bool = True):
        hats = HatParameters() if hats is None else hats
        hats.validate()
        if mode not in (MODE_EQUILIBRIUM_POINT, MODE_ACTIVE_FORCE):
            raise ValueError(f"parameter mode = {mode!r} must be 1 (equilibrium point) or 2 (active force)")
        if not (isinstance(filter_order, int) and 1 <= filter_order <= 8):
            raise ValueError(f"parameter filter_order = {filter_order!r} must be an integer 1..8")
        check_cutoff("cutoff_hz", cutoff_hz, sample_time)
        self.hats = hats
        self.mode = int(mode)
        self.filter_order = filter_order
        self.cutoff_hz = float(cutoff_hz)
        self.enable = Enable(t_on=t_on, enabled=enabled)
        self._volts_per_newton = hats.volts_per_newton
        self._sin_rest = tuple(math.sin(alpha) for alpha in hats.rest_angles())
        self._guard = InputGuard([0.0] * 4 + list(self._sin_rest))
        self._filters: list = []
        self._biquads = None      # (b0, b1, b2, a1, a2, state) per filter, see set_sample_time
        self._last = [0.0, 0.0]   # last filter outputs, N
        self.h = 0.0
        self.set_sample_time(sample_time)

    def set_sample_time(self, h: float) -> None:
        """Redesign L for the step h (s); the filter restarts at steady state on its last
        output (0 before the first step), so C_E does not jump. A cut-off above the new
        Nyquist frequency is lowered (filters.usable_cutoff). The step range is
        h >= filters.smallest_step(cutoff_hz) (1.6e-6 s at 1 Hz), with no upper bound; a
        shorter step raises ValueError and changes nothing."""
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"sample time must be > 0 s, got {h!r}")
        filters = [butterworth(self.filter_order, self.cutoff_hz, h, what="EquilibriumPoint low-pass L")
                   for _ in range(2)]
        for filt, value in zip(filters, self._last):
            filt.reset(value)
        self._filters = filters
        # L of order 1 or 2 is one biquad, which step() runs written out (SosFilter.biquad).
        self._biquads = tuple(filt.biquad() for filt in filters) if self.filter_order <= 2 else None
        self.h = float(h)

    def step(self, t, F1, F2, x_ddot_m=0.0, theta_ddot_m=0.0, alpha1=None, alpha2=None):
        """(C_E1, C_E2) in V for the step at time t (s); 0 while the block is off.

        Args:
            F1, F2: measured actuator forces, N (positive pushes the platform off the base).
            x_ddot_m, theta_ddot_m: measured platform heave and pitch accelerations,
                m/s^2 and rad/s^2 (mode 2 only).
            alpha1, alpha2: measured interior angles, rad (mode 2 only; None: the estimated
                geometry's rest angles).
        """
        F1, F2, x_ddot_m, theta_ddot_m, sin1, sin2 = self._guard(
            F1, F2, x_ddot_m, theta_ddot_m,
            self._sin_rest[0] if alpha1 is None else math.sin(alpha1),
            self._sin_rest[1] if alpha2 is None else math.sin(alpha2))
        if self.mode == MODE_ACTIVE_FORCE:
            hats = self.hats
            force = hats.M_P * x_ddot_m                 # M_hat X_ddot*, heave row, N
            torque_per_R = hats.J_P * theta_ddot_m / hats.R   # pitch row over R_hat, N
            F1 -= 0.5 * (force - torque_per_R) / max(sin1, _SIN_ALPHA_MIN)
            F2 -= 0.5 * (force + torque_per_R) / max(sin2, _SIN_ALPHA_MIN)
        last = self._last
        if self._biquads:   # single-biquad L
            last[0], last[1] = step_biquad_pair(self._biquads, F1, F2)
        else:
            filt1, filt2 = self._filters
            last[0], last[1] = filt1.step(F1), filt2.step(F2)
        self.enable.step(t)
        if not self.enable.on:
            return 0.0, 0.0
        return self._volts_per_newton * last[0], self._volts_per_newton * last[1]
