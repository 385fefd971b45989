"""System identification of the platform mass and inertia (paper §4.3, eq. 25-28).

With Q = A F the generalised force (N, N m) from the measured rod forces F (N) and H a
Butterworth high-pass (with an optional band-limiting low-pass) applied alike to Q and to the
measured accelerations (m/s^2, rad/s^2),

    M_P = (H Q)_x / (H x_ddot),    J_P = (H Q)_theta / (H theta_ddot)        (eq. 28 on Q)

in kg and kg m^2: by gated point-wise division and a Butterworth low-pass on the held ratio
(MODE_DIVISION), the paper's literal A (H F) of eq. 27 (MODE_LITERAL), or recursive least
squares with forgetting (MODE_RLS). The filters H run from the first step; the outputs are 0
(valid false) before t_on. Derivation, the load-step restart, the gates, RLS and `valid`:
docs/controllers.md, "SystemIdentification".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .block_parts import Enable, HatParameters, InputGuard, switch, switch_on_time
from .declare import configured, integer, quantity
from .filters import CUTOFF_MIN, MAX_ORDER, SosFilter, butterworth, cascade, check_cutoff

MODE_DIVISION = 1
MODE_LITERAL = 2
MODE_RLS = 3
# Orders of the high-pass H, of its band-limiting low-pass (0: none) and of the low-pass on the estimates.
ORDER_RANGES = {"highpass_order": (1, MAX_ORDER), "bandlimit_order": (0, MAX_ORDER),
                "estimate_order": (1, MAX_ORDER)}

# A broken angle signal (0 or pi) must not turn A into nonsense; real angles are ~84 deg.
_SIN_MIN = 0.1
# Hz, corner of the light smoothing of the load estimate in the load-step detector.
_LOAD_SMOOTHING_HZ = 50.0
# The longest RLS step in units of rls_memory (docs/controllers.md, RLS).
RLS_MEMORY_STEPS = 20.0
# s: 20 rls_memory = 0.2 s still far above the design step.
RLS_MEMORY_MIN = 0.01


@dataclass
class SystemIdentificationSettings:
    """The SystemIdentification's settings, each declared once (core/declare.py): its FMU's
    parameter ports besides the estimates, in port order."""

    t_on: float = switch_on_time("identification")
    enabled: bool = switch("identification")
    mode: int = integer(MODE_DIVISION, "1 gated division on H(A F), 2 the paper's literal A (H F), 3 recursive "
                        "least squares", bounds=(MODE_DIVISION, MODE_RLS))
    highpass_order: int = integer(2, "order of the Butterworth high-pass H", bounds=ORDER_RANGES["highpass_order"])
    highpass_cutoff_hz: float = quantity(0.5, "Hz", "cut-off of H", min=CUTOFF_MIN)
    bandlimit_order: int = integer(2, "order of H's band-limiting low-pass (0: none)",
                                   bounds=ORDER_RANGES["bandlimit_order"])
    bandlimit_cutoff_hz: float = quantity(10.0, "Hz", "cut-off of H's band-limiting low-pass", min=CUTOFF_MIN)
    estimate_order: int = integer(4, "order of the Butterworth low-pass on the estimates",
                                  bounds=ORDER_RANGES["estimate_order"])
    estimate_cutoff_hz: float = quantity(0.5, "Hz", "cut-off of the low-pass on the estimates", min=CUTOFF_MIN)
    # 0.05 m/s^2: 10x the accelerometer noise.
    gate_x_ddot: float = quantity(0.05, "m/s2", "least filtered heave acceleration for an update", min=0.0,
                                  min_exclusive=True)
    gate_force: float = quantity(0.5, "N", "least filtered generalised force for an update", min=0.0)
    gate_theta_ddot: float = quantity(0.2, "rad/s2", "least filtered pitch acceleration for an update", min=0.0,
                                      min_exclusive=True)
    gate_torque: float = quantity(0.05, "N.m", "least filtered generalised torque for an update", min=0.0)
    rls_memory: float = quantity(2.0, "s", "forgetting time constant of the recursive least squares",
                                 min=RLS_MEMORY_MIN)
    # 3 N: a 0.3 kg payload.
    step_force: float = quantity(3.0, "N", "static load jump treated as a payload change (0: off)", min=0.0)
    step_torque: float = quantity(0.5, "N.m", "static torque jump treated as a payload change (0: off)", min=0.0)


def _band_filter(highpass_order, highpass_cutoff_hz, bandlimit_order, bandlimit_cutoff_hz, h):
    """H: the high-pass cascaded with the optional band-limiting low-pass, digital (bilinear,
    pre-warped) for the sample time h (s); a step too short for a cut-off is refused
    (filters.check_step)."""
    highpass = butterworth(highpass_order, highpass_cutoff_hz, h, "highpass", "SystemIdentification high-pass H")
    if not bandlimit_order:
        return highpass
    return cascade(highpass, butterworth(bandlimit_order, bandlimit_cutoff_hz, h, "lowpass",
                                         "SystemIdentification band limit"))


class _Axis:
    """The identification of one axis (heave: kg from N and m/s^2; pitch: kg m^2 from N m
    and rad/s^2). See docs/controllers.md for the rules."""

    def __init__(self, hat, gate_acceleration, gate_force, step_threshold, owner):
        self.hat = hat
        self.gate_acceleration = gate_acceleration
        self.gate_force = gate_force
        self.step_threshold = step_threshold
        self.load = math.nan      # load estimate Q - m X_ddot (N or N m), lightly smoothed
        self.load_mean = math.nan  # its slow mean
        self.low = hat / owner.plausible_ratio
        self.high = hat * owner.plausible_ratio
        self.P_max = 1.0 / gate_acceleration ** 2
        self.lowpass: SosFilter | None = None
        self.start(0.0)

    def start(self, t):
        """Restart the identification from the hat value at time t (s)."""
        self.held = self.hat
        self.estimate = self.hat
        self.P = self.P_max
        self.gated_time = 0.0
        self.last_gated = -math.inf
        self.reference = self.hat
        self.reference_time = t
        if self.lowpass is not None:
            self.lowpass.reset(self.hat)

    def load_step(self, generalised, acceleration, fast, slow):
        """Track the static load Q - m X_ddot (the estimate m) through a fast one-pole
        low-pass (coefficient fast per step, against sensor noise) and its slow mean (slow);
        True when the two part by more than the threshold, the mark of a load step (both
        then restart on the new value)."""
        load = generalised - self.estimate * acceleration
        if math.isnan(self.load):
            self.load = self.load_mean = load
            return False
        self.load += fast * (load - self.load)
        if abs(self.load - self.load_mean) > self.step_threshold:
            self.load = self.load_mean = load
            return True
        self.load_mean += slow * (self.load - self.load_mean)
        return False

    def restart_after_step(self, t):
        """After a detected load step: the valid counters start again and RLS becomes as
        uncertain as at the start (the mass has probably changed)."""
        self.gated_time = 0.0
        self.reference, self.reference_time = self.estimate, t
        self.P = self.P_max

    def update(self, t, h, generalised, acceleration, owner):
        """One sample of the filtered generalised force and acceleration; returns valid."""
        if abs(acceleration) > self.gate_acceleration:
            if owner.mode == MODE_RLS:
                P = self.P
                gain = P * acceleration / (owner.forgetting + acceleration * acceleration * P)
                self.estimate += gain * (generalised - self.estimate * acceleration)
                self.P = min((P - gain * acceleration * P) / owner.forgetting, self.P_max)
                self.gated_time += h
                self.last_gated = t
            elif abs(generalised) > self.gate_force:
                ratio = generalised / acceleration
                if self.low <= ratio <= self.high:
                    self.held = ratio
                    self.gated_time += h
                    self.last_gated = t
        if owner.mode != MODE_RLS:
            self.estimate = self.lowpass.step(self.held)
        estimate = self.estimate
        if abs(estimate - self.reference) > owner.settle_tolerance * abs(self.reference):
            self.reference, self.reference_time = estimate, t
        return (self.gated_time >= owner.min_gated_time - 0.5 * h
                and t - self.last_gated <= owner.stale_time
                and t - self.reference_time >= owner.settle_time - 0.5 * h)


class SystemIdentification:
    """M_P_est (kg), J_P_est (kg m^2) and valid from measured forces and accelerations.

    Parameters
    ----------
    settings : SystemIdentificationSettings or None
        The mode (MODE_DIVISION: H on A F, gated division; MODE_LITERAL: A (H F), the paper's
        eq. 27-28 as printed; MODE_RLS: RLS on H(A F)), H's Butterworth high-pass and its
        band-limiting low-pass (order 0: none), the low-pass on the held ratios (division
        modes), the gates on |H x_ddot| (m/s^2), |HQ_x| (N), |H theta_ddot| (rad/s^2) and
        |HQ_theta| (N m), the load-step thresholds (N, N m; 0 switches the detection off),
        the RLS memory (s), t_on (s; outputs are 0, valid false, before it) and enabled
        (None: the declared defaults).
    hats : HatParameters or None
        The block's estimates (M_P, J_P: start values and plausibility centre; R: A);
        validated here.
    sample_time : float
        The communication step h between step() calls, s.
    plausible_ratio : float
        Accepted ratios lie within hat/plausible_ratio ... hat*plausible_ratio.
    min_gated_time : float
        s of accepted samples before valid.
    settle_tolerance : float
        Relative band of the settled test.
    settle_time : float
        s the estimate must stay in that band (1 s: longer than half a ringing period of the
        0.5 Hz 4th-order low-pass, so its overshoot cannot flicker valid).
    stale_time : float
        s since the last accepted sample beyond which valid drops.
    **changes
        Settings fields to replace, e.g. ``mode=MODE_RLS``.
    """

    OUTPUTS = ("M_P_est", "J_P_est", "valid")

    def __init__(self, settings: SystemIdentificationSettings | None = None, *, hats: HatParameters | None = None,
                 sample_time: float = 1.0 / 1500.0, plausible_ratio: float = 5.0, min_gated_time: float = 0.5,
                 settle_tolerance: float = 0.01, settle_time: float = 1.0, stale_time: float = 2.0, **changes):
        s = configured(SystemIdentificationSettings, settings, changes)
        hats = HatParameters() if hats is None else hats
        hats.validate()
        mode, highpass_order, highpass_cutoff_hz = s.mode, s.highpass_order, s.highpass_cutoff_hz
        bandlimit_order, bandlimit_cutoff_hz = s.bandlimit_order, s.bandlimit_cutoff_hz
        estimate_order, estimate_cutoff_hz = s.estimate_order, s.estimate_cutoff_hz
        for name in ("highpass_cutoff_hz", "bandlimit_cutoff_hz", "estimate_cutoff_hz"):
            check_cutoff(name, getattr(s, name), sample_time)
        for name, value in (("settle_tolerance", settle_tolerance), ("stale_time", stale_time)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"parameter {name} = {value!r} must be > 0")
        for name, value in (("min_gated_time", min_gated_time), ("settle_time", settle_time)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"parameter {name} = {value!r} must be >= 0")
        if bandlimit_order and not bandlimit_cutoff_hz > highpass_cutoff_hz:
            raise ValueError(f"parameter bandlimit_cutoff_hz = {bandlimit_cutoff_hz!r} must be above "
                             f"highpass_cutoff_hz = {highpass_cutoff_hz!r}")
        if not (math.isfinite(plausible_ratio) and plausible_ratio > 1.0):
            raise ValueError(f"parameter plausible_ratio = {plausible_ratio!r} must be > 1")
        self.hats = hats
        self.mode = mode
        self._band = (highpass_order, float(highpass_cutoff_hz), bandlimit_order,
                      float(bandlimit_cutoff_hz))
        self.estimate_order = estimate_order
        self.estimate_cutoff_hz = float(estimate_cutoff_hz)
        self.plausible_ratio = float(plausible_ratio)
        self.rls_memory = float(s.rls_memory)
        self.min_gated_time = float(min_gated_time)
        self.settle_tolerance = float(settle_tolerance)
        self.settle_time = float(settle_time)
        self.stale_time = float(stale_time)
        self.enable = Enable(t_on=s.t_on, enabled=s.enabled)
        self._guard = InputGuard([0.0] * 4 + list(hats.rest_angles()) + [0.0])
        # 0 switches the load-step detection off.
        self._heave = _Axis(hats.M_P, float(s.gate_x_ddot), float(s.gate_force),
                            float(s.step_force) if s.step_force > 0.0 else math.inf, self)
        self._pitch = _Axis(hats.J_P, float(s.gate_theta_ddot), float(s.gate_torque),
                            float(s.step_torque) if s.step_torque > 0.0 else math.inf, self)
        self._filters: list = []      # H on (Q_x or F1, Q_theta or F2, x_ddot, theta_ddot)
        self._inputs = [0.0] * 4      # their last inputs, to restart a redesigned H
        self._started = False
        self.forgetting = 1.0
        self._load_fast = self._load_slow = 0.0
        self.h = 0.0
        self.set_sample_time(sample_time)

    def set_sample_time(self, h: float) -> None:
        """Redesign every filter for the step h. A running H restarts settled on its last input
        (identically on force and acceleration, so H Q = M H X_ddot still holds); the estimate
        low-passes restart settled on their last outputs; the RLS forgetting factor follows h. A
        cut-off above the new Nyquist frequency is lowered (filters.usable_cutoff). The step
        range is h >= filters.smallest_step of the lowest cut-off (3.2e-6 s at the default 0.5 Hz),
        with no upper bound but in MODE_RLS h <= RLS_MEMORY_STEPS x rls_memory (40 s at the
        default 2 s); a step outside raises ValueError and changes nothing.

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"sample time must be > 0 s, got {h!r}")
        if self.mode == MODE_RLS and h > RLS_MEMORY_STEPS * self.rls_memory:
            raise ValueError(f"step {h:g} s is above the longest step the recursive least squares supports, "
                             f"{RLS_MEMORY_STEPS * self.rls_memory:g} s = {RLS_MEMORY_STEPS:g} rls_memory: its "
                             f"forgetting factor exp(-h/rls_memory) must stay >= e^-{RLS_MEMORY_STEPS:g} for an "
                             "accurate covariance update")
        filters = [_band_filter(*self._band, h) for _ in range(4)]
        lowpasses = [butterworth(self.estimate_order, self.estimate_cutoff_hz, h,
                                 what="SystemIdentification estimate low-pass") for _ in range(2)]
        if self._started:
            for filt, value in zip(filters, self._inputs):
                filt.reset(value)
        for axis, lowpass in zip((self._heave, self._pitch), lowpasses):
            lowpass.reset(axis.estimate)
            axis.lowpass = lowpass
        self._filters = filters
        self.forgetting = math.exp(-h / self.rls_memory)
        # The load's slow mean has H's corner (what H removes counts as load); the fast
        # smoothing passes a step within a few samples but halves the sensor noise.
        self._load_slow = 1.0 - math.exp(-2.0 * math.pi * self._band[1] * h)
        self._load_fast = 1.0 - math.exp(-2.0 * math.pi * _LOAD_SMOOTHING_HZ * h)
        self.h = float(h)

    def step(self, t, F1, F2, x_ddot_m, theta_ddot_m, alpha1=None, alpha2=None, theta=0.0):
        """Outputs for the step at time t (s), in OUTPUTS order.

        Parameters
        ----------
        t : float
            The step's time, s.
        F1, F2 : float
            Measured actuator forces on the platform, N.
        x_ddot_m, theta_ddot_m : float
            Measured platform accelerations, m/s^2 and rad/s^2.
        alpha1, alpha2 : float or None
            Measured interior angles, rad (None: the estimated rest angles).
        theta : float
            Platform pitch, rad, for the heave row of A.

        Returns
        -------
        tuple
            (M_P_est kg, J_P_est kg m^2, valid bool); 0, 0, False while the block is off.
        """
        # The guard turns a missing angle (NaN) into the last one, at first the rest angle.
        F1, F2, x_ddot_m, theta_ddot_m, alpha1, alpha2, theta = self._guard.check((
            F1, F2, x_ddot_m, theta_ddot_m, math.nan if alpha1 is None else alpha1,
            math.nan if alpha2 is None else alpha2, theta))
        R = self.hats.R
        A11 = max(math.sin(alpha1 + theta), _SIN_MIN)
        A12 = max(math.sin(alpha2 - theta), _SIN_MIN)
        A21 = -R * max(math.sin(alpha1), _SIN_MIN)
        A22 = R * max(math.sin(alpha2), _SIN_MIN)
        Q_x, Q_theta = A11 * F1 + A12 * F2, A21 * F1 + A22 * F2
        inputs = self._inputs
        if self.mode == MODE_LITERAL:
            inputs[0], inputs[1] = F1, F2
        else:
            inputs[0], inputs[1] = Q_x, Q_theta
        inputs[2], inputs[3] = x_ddot_m, theta_ddot_m
        filters = self._filters
        heave, pitch = self._heave, self._pitch
        fast, slow = self._load_fast, self._load_slow
        # Both detectors run every step (bitwise or), so both means stay current.
        stepped = (heave.load_step(Q_x, x_ddot_m, fast, slow)
                   | pitch.load_step(Q_theta, theta_ddot_m, fast, slow))
        if not self._started or stepped:
            # At the start, and after a step of the static load F_D, which H would turn into
            # a transient H F_D that the division cannot tell from M H X_ddot: start H settled
            # on the present inputs, force and acceleration alike, so that H Q = M H X_ddot
            # holds exactly from here on.
            for filt, value in zip(filters, inputs):
                filt.reset(value)
            self._started = True
        H0, H1, H_x_ddot, H_theta_ddot = (filt.step(value) for filt, value in zip(filters, inputs))
        if self.mode == MODE_LITERAL:
            HQ_x, HQ_theta = A11 * H0 + A12 * H1, A21 * H0 + A22 * H1
        else:
            HQ_x, HQ_theta = H0, H1
        if self.enable.step(t):
            heave.start(t)
            pitch.start(t)
        elif stepped:
            heave.restart_after_step(t)
            pitch.restart_after_step(t)
        if not self.enable.on:
            return 0.0, 0.0, False
        h = self.h
        valid_x = heave.update(t, h, HQ_x, H_x_ddot, self)
        valid_theta = pitch.update(t, h, HQ_theta, H_theta_ddot, self)
        return heave.estimate, pitch.estimate, valid_x and valid_theta
