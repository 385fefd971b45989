"""Equilibrium Point controller (paper §4.1, eq. 8-10) and the Active Force law of ref. [5].

Mode 1, Equilibrium Point (eq. 10, numerator corrected to R_T_hat):

    C_E = R_T_hat / (K_T_hat K_B_hat) * L F*                      (V)

Mode 2, Active Force of ref. [5], in actuator coordinates (mode 1 exactly when M_hat X_ddot* = 0):

    C_E = R_T_hat / (K_T_hat K_B_hat) * L (F* - A^-1 M_hat X_ddot*)    (V)

F* = (F1, F2) the measured actuator forces (N), X_ddot* the measured platform accelerations
(m/s^2, rad/s^2), M_hat = diag(M_P_hat, J_P_hat) (kg, kg m^2), L a Butterworth low-pass per
actuator, A from the measured angles with the platform level. The filters run from the first
step, starting from zero; C_E is 0 V before t_on (block_parts.Enable). Derivation, the steady
drift with a biased accelerometer (`steady_heave_drift`) and the choice of L:
docs/controllers.md, "EquilibriumPoint".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .block_parts import Enable, HatParameters, InputGuard, switch, switch_on_time
from .declare import configured, integer, quantity
from .filters import CUTOFF_MIN, MAX_ORDER, butterworth, check_cutoff, step_biquad_pair
from .kinematics import jacobian
from .parameters import PlatformParameters

MODE_EQUILIBRIUM_POINT = 1
MODE_ACTIVE_FORCE = 2
FILTER_ORDER_RANGE = (1, MAX_ORDER)   # of the low-pass L

# A real actuator stands far from the platform (alpha ~ 84 deg at rest); the bound only keeps
# a broken angle signal (0 or pi) from dividing by zero in A^-1.
_SIN_ALPHA_MIN = 0.1


@dataclass
class EquilibriumSettings:
    """The EquilibriumPoint's settings, each declared once (core/declare.py): its FMU's
    parameter ports besides the estimates, in port order."""

    t_on: float = switch_on_time("equilibrium point controller")
    enabled: bool = switch("equilibrium point controller")
    mode: int = integer(MODE_EQUILIBRIUM_POINT, "1 equilibrium point (eq. 10), 2 active force of ref. [5]",
                        bounds=(MODE_EQUILIBRIUM_POINT, MODE_ACTIVE_FORCE))
    filter_order: int = integer(2, "order of the Butterworth low-pass L", bounds=FILTER_ORDER_RANGE)
    cutoff_hz: float = quantity(1.0, "Hz", "cut-off of the low-pass L", min=CUTOFF_MIN)


def steady_heave_drift(hats: HatParameters, plant: PlatformParameters | None = None,
                       mode: int = MODE_EQUILIBRIUM_POINT, accel_offset: float = 0.0) -> float:
    """Steady heave drift rate (m/s, negative = sinking) of the loop without position
    feedback: base at rest, level platform, no Coulomb friction, quasi-static
    (docs/controllers.md): [(g - 1) M g - g M_hat b] / (2 n_z^2 c_v), b = accel_offset in
    mode 2, b = 0 in mode 1.

    Parameters
    ----------
    hats : HatParameters
        The block's estimates.
    plant : PlatformParameters or None
        The true plant (None: the defaults, Table 1).
    mode : int
        MODE_EQUILIBRIUM_POINT or MODE_ACTIVE_FORCE.
    accel_offset : float
        m/s^2, the DC error of the measured heave acceleration (mode 2).
    """
    plant = PlatformParameters() if plant is None else plant
    n_z = jacobian(0.0, 0.0, 0.0, 0.0, plant.R, plant.a, plant.h)[0][0]
    gain = hats.volts_per_newton * plant.K_B * plant.K_T / plant.R_T
    b = accel_offset if mode == MODE_ACTIVE_FORCE else 0.0
    return ((gain - 1.0) * plant.M_P * plant.g - gain * hats.M_P * b) / (2.0 * n_z ** 2 * plant.c_v)


class EquilibriumPoint:
    """C_E from the measured actuator forces (mode 1) or the Active Force law (mode 2).

    Parameters
    ----------
    settings : EquilibriumSettings or None
        mode (1 Equilibrium Point, eq. 10, or 2 Active Force of ref. [5]), filter_order and
        cutoff_hz (Hz) of the low-pass L, t_on (s; outputs are 0 V before it) and enabled
        (None: the declared defaults).
    hats : HatParameters or None
        The block's estimates (R_T, K_T, K_B; mode 2 also M_P, J_P, R); validated here.
    sample_time : float
        The communication step h between step() calls, s.
    **changes
        Settings fields to replace, e.g. ``cutoff_hz=2.0``.
    """

    # The fields, which the compiled build's extension type (equilibrium.pxd) declares as C fields.
    __slots__ = ('hats', 'mode', 'filter_order', 'cutoff_hz', 'enable', '_volts_per_newton', '_sin_rest', '_guard',
                 '_filters', '_biquads', '_last', 'h')

    OUTPUTS = ("C_E1", "C_E2")

    def __init__(self, settings: EquilibriumSettings | None = None, *, hats: HatParameters | None = None,
                 sample_time: float = 1.0 / 1500.0, **changes):
        settings = configured(EquilibriumSettings, settings, changes)
        hats = HatParameters() if hats is None else hats
        hats.validate()
        check_cutoff("cutoff_hz", settings.cutoff_hz, sample_time)
        self.hats = hats
        self.mode = int(settings.mode)
        self.filter_order = settings.filter_order
        self.cutoff_hz = float(settings.cutoff_hz)
        self.enable = Enable(t_on=settings.t_on, enabled=settings.enabled)
        self._volts_per_newton = hats.volts_per_newton
        self._sin_rest = tuple(math.sin(alpha) for alpha in hats.rest_angles())
        self._guard = InputGuard([0.0] * 4 + list(self._sin_rest))
        self._filters: list = []
        self._biquads = None      # (b0, b1, b2, a1, a2, state) per filter, see set_sample_time
        self._last = [0.0, 0.0]   # last filter outputs, N
        self.h = 0.0
        self.set_sample_time(sample_time)

    def set_sample_time(self, h: float) -> None:
        """Redesign L for the step h; the filter restarts at steady state on its last output (0
        before the first step), so C_E does not jump. A cut-off above the new Nyquist frequency is
        lowered (filters.usable_cutoff). The step range is h >= filters.smallest_step(cutoff_hz)
        (1.6e-6 s at 1 Hz), with no upper bound; a shorter step raises ValueError and changes
        nothing.

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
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

        Parameters
        ----------
        t : float
            The step's time, s.
        F1, F2 : float
            Measured actuator forces, N (positive pushes the platform off the base).
        x_ddot_m, theta_ddot_m : float
            Measured platform heave and pitch accelerations, m/s^2 and rad/s^2 (mode 2 only).
        alpha1, alpha2 : float or None
            Measured interior angles, rad (mode 2 only; None: the estimated geometry's rest angles).
        """
        F1, F2, x_ddot_m, theta_ddot_m, sin1, sin2 = self._guard.check((
            F1, F2, x_ddot_m, theta_ddot_m,
            self._sin_rest[0] if alpha1 is None else math.sin(alpha1),
            self._sin_rest[1] if alpha2 is None else math.sin(alpha2)))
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
