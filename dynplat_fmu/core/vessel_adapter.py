"""The VesselAdapter FMU's core: a vendor vessel simulator's motion at its centre of gravity (NED,
possibly updated at a low rate, without accelerations) turned into smooth, consistent base-point
motion for the Platform; the only stateful base-motion source."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .declare import check, quantity
from .kinematics import lengths
from .motion import Motion
from .parameters import PlatformParameters


class _Reconstruction:
    """Smooth, C2 reconstruction of one sampled-and-held signal.

    At each vendor update a polynomial p(t) is fitted through the most recent samples
    (Hermite: positions and, where given, velocities) and extrapolated until the next
    update. The output is p(t) + e(t): at an update, e absorbs the jump between the old and
    the new polynomial in position, velocity and acceleration, so the output stays
    twice continuously differentiable, and e then decays by the critically damped
    (D + w_b)^3 e = 0, integrated in closed form. Within an update the output is
    therefore exact for motions the polynomial reproduces; w_b trades how fast an
    extrapolation error is corrected against how sharp the correction is.
    """

    def __init__(self, bandwidth: float):
        self.bandwidth = bandwidth
        self.samples: list[tuple[float, float, float | None]] = []  # (t, p, v or None)
        self.coeffs = [0.0]  # polynomial in s = (t - t_ref)/scale
        self.t_ref, self.scale = 0.0, 1.0
        self.error = [0.0, 0.0, 0.0]  # e, e', e'' at time t_error
        self.t_error = 0.0

    def polynomial(self, t: float) -> tuple[float, float, float]:
        s = (t - self.t_ref) / self.scale
        p = v = a = 0.0
        n = len(self.coeffs)
        for j in range(n - 1, -1, -1):  # Horner for the value and two derivatives
            a = a * s + 2.0 * v
            v = v * s + p
            p = p * s + self.coeffs[j]
        return p, v / self.scale, a / self.scale ** 2

    def advance(self, t: float) -> None:
        """Propagate e exactly to time t: e = (u0 + u1 d + u2 d^2/2) exp(-w_b d)."""
        w, d = self.bandwidth, t - self.t_error
        e0, e1, e2 = self.error
        u0, u1, u2 = e0, e1 + w * e0, e2 + 2.0 * w * e1 + w * w * e0
        u = u0 + (u1 + 0.5 * u2 * d) * d
        du = u1 + u2 * d
        decay = math.exp(-w * d)
        self.error = [u * decay, (du - w * u) * decay, (u2 - 2.0 * w * du + w * w * u) * decay]
        self.t_error = t

    def sample(self, t: float, position: float, velocity: float | None, history: int) -> None:
        """Register a vendor update at time t (after `advance(t)`)."""
        before = self.polynomial(t) if self.samples else (position, velocity or 0.0, 0.0)
        self.samples = (self.samples + [(t, position, velocity)])[-history:]
        self._fit(t, before)

    def hold(self, t: float, position: float) -> None:
        """Restart from rest at `position`: the vendor has stopped updating."""
        before = self.polynomial(t)
        self.samples = [(t, position, 0.0)]
        self._fit(t, before)

    def _fit(self, t: float, before: tuple[float, float, float]) -> None:
        self.t_ref = t
        self.scale = t - self.samples[-2][0] if len(self.samples) > 1 else 1.0
        rows, rhs = [], []
        for ti, pi, vi in self.samples:
            s = (ti - t) / self.scale
            rows.append(("p", s, pi))
            if vi is not None:
                rows.append(("v", s, vi * self.scale))
        n = len(rows)
        matrix = np.zeros((n, n))
        for r, (kind, s, value) in enumerate(rows):
            for j in range(n):
                if kind == "p":
                    matrix[r, j] = s ** j
                elif j > 0:
                    matrix[r, j] = j * s ** (j - 1)
            rhs.append(value)
        self.coeffs = np.linalg.solve(matrix, rhs).tolist()
        after = self.polynomial(t)
        self.error = [e + b - a for e, b, a in zip(self.error, before, after)]

    def output(self, t: float) -> tuple[float, float, float]:
        p, v, a = self.polynomial(t)
        e0, e1, e2 = self.error
        return p + e0, v + e1, a + e2


class _RateCheck:
    """Whether a vendor's rate agrees with the rate of change of its position (one DOF).

    At each vendor update the rate is integrated (trapezoidal over the updates) since the
    last comparison; once SPAN has passed, the position's difference quotient q over that
    span is compared with the mean rate r so integrated. Both estimate the mean rate over
    the span: for a sine of omega sampled every T they differ by a factor
    cos(omega T / 2) / sinc(omega T / 2) (3 % at 6 rad/s and 10 Hz, 22 % at 16 rad/s), while
    a flipped sign gives r = -q, a rate of zero r = 0 and one in wrong units r = k q. Every
    WINDOW comparisons, the rate disagrees when sum (q - r)^2 > TOLERANCE sum (q^2 + r^2) / 2,
    unless the window is too quiet to judge (RMS below FLOOR). A hold of the vendor's output
    restarts the comparison (`restart`).
    """

    SPAN = 0.05       # s, shortest span a position is differentiated over (keeps sample noise small)
    WINDOW = 10       # comparisons per verdict
    # Residual / signal energy above which the rate disagrees: 2 (1 - k)^2 / (1 + k^2) for r = k q, so
    # k < 0.72 or k > 1.38; a consistent sine sampled at 10 Hz gives 0.001 at 6 rad/s, 0.06 at 16 rad/s.
    TOLERANCE = 0.1
    FLOOR = 1e-3      # m/s or rad/s, RMS below which a window is too quiet to judge

    def __init__(self, position: str, rate: str, unit: str):
        self.position, self.rate, self.unit = position, rate, unit
        self.warned = False
        self.restart()
        self.residual = self.energy = 0.0  # sums of (q - r)^2 and (q^2 + r^2) / 2 in this window
        self.count = 0

    def restart(self) -> None:
        self.anchor: tuple[float, float] | None = None  # (t, position) where the span starts
        self.last = (0.0, 0.0)                          # (t, rate) of the previous update
        self.integral = 0.0                             # of the rate since the anchor

    def update(self, t: float, position: float, rate: float) -> str | None:
        """Register a vendor update at time t; returns a warning when a window disagrees."""
        if self.anchor is None:
            self.anchor, self.last, self.integral = (t, position), (t, rate), 0.0
            return None
        t_last, rate_last = self.last
        self.integral += 0.5 * (rate + rate_last) * (t - t_last)
        self.last = (t, rate)
        t_anchor, p_anchor = self.anchor
        span = t - t_anchor
        if span < self.SPAN:
            return None
        q, r = (position - p_anchor) / span, self.integral / span
        self.anchor, self.integral = (t, position), 0.0
        self.residual += (q - r) ** 2
        self.energy += 0.5 * (q * q + r * r)
        self.count += 1
        if self.count < self.WINDOW:
            return None
        residual, energy, self.residual, self.energy, self.count = self.residual, self.energy, 0.0, 0.0, 0
        if energy <= self.WINDOW * self.FLOOR ** 2 or residual <= self.TOLERANCE * energy:
            return None
        return (f"VesselAdapter: input {self.rate} disagrees with the rate of change of input {self.position} "
                f"(at t = {t:.3f} s over {span:.3f} s: d({self.position})/dt = {q:.4g} {self.unit}, "
                f"{self.rate} = {r:.4g} {self.unit}; RMS of the difference {math.sqrt(residual / self.WINDOW):.3g} "
                f"{self.unit} over the last {self.WINDOW} comparisons). Check the sign and unit of both signals: "
                "the base motion is reconstructed from both.")


@dataclass
class AdapterRanges:
    """The VesselAdapter settings with a range, each declared once (core/declare.py): the
    adapter checks them and the VesselAdapter FMU's ports declare them (fmi/base_motion.py)."""
    bandwidth: float = quantity(20.0, "rad/s", "bandwidth of the filter that blends vendor updates", min=0.0,
                                min_exclusive=True)
    history: int = quantity(3, "1", "vendor updates fitted when rates are used", min=1)
    position_history: int = quantity(4, "1", "vendor updates fitted with positions only", min=1)


# What the adapter assumes of the Platform it feeds (it cannot see the Platform's parameters).
_PLATFORM = PlatformParameters()
_NOMINAL = lengths(0.0, 0.0, 0.0, 0.0, _PLATFORM.R, _PLATFORM.a, _PLATFORM.h)


def holding_travel(dy: float, dphi: float) -> float:
    """The actuator travel that holds a Platform of the default geometry still while its base
    moves (exact kinematics; compare with its stroke).

    Parameters
    ----------
    dy : float
        The base's heave displacement, m.
    dphi : float
        The base's pitch displacement, rad.

    Returns
    -------
    float
        The largest actuator length change, m.
    """
    p = _PLATFORM
    return max(abs(l - l0) for l, l0 in zip(lengths(0.0, 0.0, dy, dphi, p.R, p.a, p.h), _NOMINAL))


class VesselAdapter:
    """A vendor vessel simulator's motion at its CG turned into this product's base motion.

    Inputs per communication step: NED `down` position of the CG (m, positive down) and
    bow-up `pitch` (rad), optionally their rates (m/s, rad/s). The vendor may update them
    at a low rate (10 Hz) and hold them in between; an update is recognised when any input
    changes. Each DOF is reconstructed smoothly (see `_Reconstruction`): a polynomial through
    the last `history` updates in position and velocity (degree 2 history - 1; with
    positions only, through the last `position_history` positions), extrapolated between
    updates, with the jumps at updates blended out by a critically damped third-order
    filter of bandwidth `bandwidth`. Position, velocity and acceleration are exact
    derivatives of one another and continuous across updates. A vendor output that stops
    changing for two update intervals is taken as the vessel at rest at the held position
    (the history restarts from there), so that the extrapolation cannot run away.

    Then, exactly for any pitch angle, heave up = -down and the lever arm from the CG to
    the base point (lever_x forward, lever_z up) gives
        y = -down + lever_x sin(pitch) + lever_z (cos(pitch) - 1),   phi = orientation pitch,
    with y_dot and y_ddot by the chain rule.

    Accuracy for a 6 rad/s motion updated at 10 Hz with velocities (defaults, measured at
    h = 1/1500 s): amplitude -0.2 %, lag 1.9 ms (0.011 rad), largest error 1.2 % of the
    amplitude in position and 5 % in acceleration, and the acceleration changes per step
    at most 1.3 times as much as the true one. (The held samples alone lag 50 ms on average,
    a 30 % error.) bandwidth 10 / 30 rad/s gives 3.5 % / 0.7 % error with a smoother /
    rougher acceleration. At 1 rad/s (full-scale ship motion) the error is 3e-7 (5e-5 in
    acceleration).
    Positions only is poor at 6 rad/s and 10 Hz (37 % error, 53 ms lead: derivatives of a
    6 rad/s motion cannot be recovered causally from 10 Hz positions) but fine at 1 rad/s
    (0.04 %). The price of the degree-5 extrapolation is noise gain: white sample noise of
    sigma in position (and sigma/T in velocity) comes out about 90 sigma in position;
    history=2 gives 15 sigma at the price of a 9 % error at 6 rad/s and 10 Hz, positions
    only 6 sigma. Feed it clean signals.

    Plausibility (fmi2Warning once each, the outputs are not changed): when rates are given,
    each is compared with the rate of change of its position (`_RateCheck`); and the base
    motion passed on is compared with what the Platform's stroke can follow: the actuator
    travel that holding the platform still at its place at the first step would need, from
    the exact kinematics with the Platform's default geometry and stroke (+-50 mm). The
    messages wait in `pending_warnings` for the FMU to log them.

    Parameters
    ----------
    lever_x : float
        Base point forward of the CG, m.
    lever_z : float
        Base point above the CG, m.
    orientation : int
        +1 when the platform's actuator 2 points to the bow, -1 to the stern.
    bandwidth : float
        w_b of the blending filter, rad/s (default 20).
    history : int
        Vendor updates used when rates are given (default 3).
    position_history : int
        Vendor updates used with positions only (default 4, cubic).
    base_point : bool
        Move each vendor sample to the base point exactly at its instant and
        reconstruct the base point's heave and pitch (else the CG's down and pitch, moved
        afterwards). The CG's down carries lever_x sin(pitch), whose cubic (3 omega) part a
        0.1 s prediction gets wrong; at the base point only its own motion is predicted.
        With history=4 at 10 Hz and 6 rad/s (test_vendor_vessel.py, docs/vendor_vessel.md):
        position error 0.14 %, acceleration ripple 0.8 % (defaults 7.3 %), lead 0.2 ms, noise
        gain 451 (defaults 84): for clean simulator outputs.
    """

    def __init__(self, *, lever_x: float = 0.0, lever_z: float = 0.0, orientation: int = 1,
                 bandwidth: float = AdapterRanges.bandwidth, history: int = AdapterRanges.history,
                 position_history: int = AdapterRanges.position_history, base_point: bool = False):
        if orientation not in (1, -1):
            raise ValueError(f"orientation must be +1 (actuator 2 to the bow) or -1 (to the "
                             f"stern), not {orientation}")
        check(AdapterRanges(bandwidth, history, position_history), "VesselAdapter:")
        self.lever_x, self.lever_z = float(lever_x), float(lever_z)
        self.orientation = int(orientation)
        self.history, self.position_history = int(history), int(position_history)
        self.base_point = bool(base_point)
        # the two reconstructed DOFs: the CG's (down, pitch), or with base_point the base point's (y, phi)
        self._down = _Reconstruction(float(bandwidth))
        self._pitch = _Reconstruction(float(bandwidth))
        self._inputs: tuple | None = None
        self._t_update = self._interval = math.nan
        self.time = math.nan
        self._rate_checks = (_RateCheck("down", "down_rate", "m/s"), _RateCheck("pitch", "pitch_rate", "rad/s"))
        # (y, phi) of the first step's output, the reference of the stroke check; nan once it has warned
        self._start: tuple[float, float] | None = None
        self.pending_warnings: list[str] = []

    def step(self, t: float, h: float, down: float, pitch: float,
             down_rate: float | None = None, pitch_rate: float | None = None) -> Motion:
        """Advance from t to t + h and return the base motion at t + h.

        The inputs are taken as the vendor's values at t + h (a Gauss-Seidel master that steps the
        vessel first); under Jacobi they are one step older, a 0.67 ms lag.

        Parameters
        ----------
        t : float
            The step's start time, s.
        h : float
            The step, s.
        down, pitch : float
            The vendor's NED down position of the CG, m (positive down), and pitch, rad, at t + h.
        down_rate, pitch_rate : float, optional
            Their rates, m/s and rad/s; None when the vendor gives positions only.
        """
        if not h > 0.0:
            raise ValueError(f"VesselAdapter: step size {h} s must be > 0")
        t_end = t + h
        if t_end <= self.time:
            raise ValueError(f"VesselAdapter: time {t_end} s is not after {self.time} s")
        inputs = (down, pitch, down_rate, pitch_rate)
        for name, value in zip(("down", "pitch", "down_rate", "pitch_rate"), inputs):
            if value is not None and not math.isfinite(value):
                raise ValueError(f"VesselAdapter: input {name} = {value} at t = {t_end} s "
                                 f"is not finite")
        for dof in (self._down, self._pitch):
            dof.advance(t_end)
        changed = inputs != self._inputs
        if changed or t_end - self._t_update > 2.0 * self._interval:  # False while nan
            self._interval, self._t_update, self._inputs = t_end - self._t_update, t_end, inputs
            samples = ((self._down, down, down_rate), (self._pitch, pitch, pitch_rate))
            if self.base_point:   # the vendor's sample moved to the base point, exactly, at its instant
                rates = down_rate is not None and pitch_rate is not None
                m = self._base_point((down, down_rate or 0.0, 0.0), (pitch, pitch_rate or 0.0, 0.0))
                samples = ((self._down, m.y, m.y_dot if rates else None),
                           (self._pitch, m.phi, m.phi_dot if rates else None))
            for dof, position, rate in samples:
                if not changed:
                    dof.hold(t_end, position)
                elif rate is None:
                    dof.sample(t_end, position, None, self.position_history)
                else:
                    dof.sample(t_end, position, rate, self.history)
            self._check_rates(t_end, inputs, changed)
        self.time = t_end
        if self.base_point:
            motion = Motion(*self._down.output(t_end), *self._pitch.output(t_end))
        else:
            motion = self._base_point(self._down.output(t_end), self._pitch.output(t_end))
        start = self._start
        # |change of l_i| <= |change of base joint i| <= |dy| + a |dphi|: the exact check only when that exceeds
        # the stroke (inline, as this runs every step)
        if start is None or abs(motion.y - start[0]) + _PLATFORM.a * abs(motion.phi - start[1]) > _PLATFORM.stroke:
            self._check_stroke(t_end, motion)
        return motion

    def _check_rates(self, t: float, inputs: tuple, changed: bool) -> None:
        down, pitch, down_rate, pitch_rate = inputs
        for rate_check, position, rate in zip(self._rate_checks, (down, pitch), (down_rate, pitch_rate)):
            if rate is None or rate_check.warned:
                continue
            if not changed:
                rate_check.restart()
                continue
            message = rate_check.update(t, position, rate)
            if message:
                self.pending_warnings.append(message)
                rate_check.warned = True

    def _check_stroke(self, t: float, motion: Motion) -> None:
        if self._start is None:
            self._start = (motion.y, motion.phi)
            return
        dy, dphi = motion.y - self._start[0], motion.phi - self._start[1]
        p = _PLATFORM
        travel = holding_travel(dy, dphi)
        if travel > p.stroke:
            self._start = (math.nan, math.nan)  # warned: the pre-test in step() is False from now on
            self.pending_warnings.append(
                f"VesselAdapter: at t = {t:.3f} s the base has moved {dy:.4g} m in heave and {dphi:.4g} rad in pitch "
                f"since the first step, which needs {travel:.4g} m of actuator travel to hold the platform still; "
                f"the Platform's stroke (default) is +-{p.stroke:g} m, so it will hit its end stops")

    def convert(self, down: float, pitch: float, down_rate: float = 0.0, pitch_rate: float = 0.0) -> Motion:
        """Base motion for a vessel state with no acceleration (used at initialisation).

        Parameters
        ----------
        down, pitch : float
            The vendor's NED down position of the CG, m (positive down), and pitch, rad.
        down_rate, pitch_rate : float
            Their rates, m/s and rad/s.
        """
        return self._base_point((down, down_rate, 0.0), (pitch, pitch_rate, 0.0))

    def _base_point(self, down, pitch) -> Motion:
        d, d_dot, d_ddot = down
        p, p_dot, p_ddot = pitch
        s, c = math.sin(p), math.cos(p)
        arm = self.lever_x * c - self.lever_z * s  # d z_base / d pitch
        curvature = self.lever_x * s + self.lever_z * c  # -d^2 z_base / d pitch^2
        o = self.orientation
        return Motion(-d + self.lever_x * s + self.lever_z * (c - 1.0),
                      -d_dot + arm * p_dot,
                      -d_ddot + arm * p_ddot - curvature * p_dot * p_dot,
                      o * p, o * p_dot, o * p_ddot)
