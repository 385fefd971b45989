"""Feedforward of the base motion (paper §4.1, eq. 7 and 12-13), exact for inclined actuators.

Derivation. One actuator of the plant (platform.py, Coulomb friction left out as the
paper's unknown disturbance) pushes the platform with

    F = K_B (K_T I - C_f psi_dot) - J_A K_B^2 l_ddot,   I = (V - K_E psi_dot)/R_T,   psi = K_B l
      = (K_B K_T/R_T) V - K_B^2 (K_T K_E/R_T + C_f) l_dot - J_A K_B^2 l_ddot.

For the platform to stay where it is (X_dot = X_ddot = 0) while the base moves, each
actuator must change its length at the rate the base imposes,

    l_dot_b  = -(dl/dY) Y_dot                          (the rate at X_dot = 0)
    l_ddot_b = q(X, 0, Y, Y_dot, Y_ddot)               (base acceleration + velocity products)

and the voltage must supply the motor torque that this motion costs, so that F keeps the
value that balances the platform's load (the Equilibrium Point loop's job). Setting the
l_dot and l_ddot terms of F to zero with V = C_FFW:

    C_FFW = K_B K_E l_dot_b + (R_T/K_T) K_B C_f l_dot_b + (R_T/K_T) K_B J_A l_ddot_b
          =     C_EMF       +         C_F               +          C_B

C_EMF is the back-e.m.f. the motor generates at psi_dot = K_B l_dot_b, C_F the voltage that
drives the current for the viscous torque C_f psi_dot, C_B the one for the rotor's inertial
torque J_A psi_ddot. These are the paper's factors; every estimate is the block's hat value.
(The brief's C_F = (R_T/K_T) K_B C_f K_B l_dot has one K_B too many: it is not in volts.)
With exact hats the plant sees F = (K_B K_T/R_T)(V - C_FFW) for the rest of V: the base
motion costs no force at all.

Signs and geometry. With the SPEC's convention (V > 0 extends the actuator) C_FFW has the
sign of l_dot_b. The paper prints the vertical-actuator shorthand (y_dot -/+ phi_dot R cos phi,
...), which is -l_dot_b for actuators standing vertically under joints at +/-R; its sign
belongs to the opposite voltage convention, and the first row of its C_F reads y_ddot for
y_dot (a typo). Here l_dot_b and l_ddot_b come from the exact vector kinematics
(kinematics.actuator at x = theta = 0, velocity zero) with the block's own geometry R_hat,
a_hat, h_hat and the base pose y, phi of the input, so the inclination of the actuators, the
base joints at +/-a (not +/-R) and the centripetal terms are all included.

Why the pose X = 0 and not the measured angles alpha1, alpha2: the feedforward is meant to
hold the platform at its reference pose, where this geometry is exact, smooth and
noise-free; the measured angles carry the rig's ADC step (0.77 mrad) and noise, and turning
them into actuator directions needs theta, which the block does not see. The choice costs
nothing measurable: a heave drift of 10 mm changes l_dot_b by 2.6e-4 of itself. The inputs
alpha1, alpha2 are therefore a cross-check: the outputs alpha_error1, alpha_error2 are the
measured minus the modelled angles, which reveal a wrong geometry estimate or a platform
that has left its reference pose (about 0.23 mrad per mm of heave).

Zero-order hold. The master holds the block's output over the next communication step, so
the voltage the motor sees over [t, t + h] is the value computed at t, while the demand
keeps moving; over a sinusoid that is a lag of h/2 (0.2 % of C_FFW at 6 rad/s and 1.5 kHz).
`lead_steps` (default 0.5) evaluates the feedforward for the base extrapolated
lead_steps * h ahead with constant acceleration, which is the mid-step value and removes
the lag to second order. Set it to 0 for eq. 7 evaluated at the input instant; under a
Jacobi master, whose inputs arrive one step late, 1.5 compensates that delay as well.
The lead is capped at MAX_LEAD (1 s) with a warning: extrapolating a sea's motion with a
constant acceleration over a good part of its period means nothing, and over a very long
step (1e300 s) it overflows. Every step h > 0 is therefore accepted.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from .block_parts import Enable, HatParameters, InputGuard, switch, switch_on_time
from .declare import configured, quantity
from .kinematics import actuators, actuators_at, base_terms, interior_angles

MAX_LEAD = 1.0   # s, the longest extrapolation of the base motion (module docstring)
# Constant-acceleration extrapolation holds only for leads short against a period.
LEAD_STEPS_MAX = 10.0


@dataclass
class FeedforwardSettings:
    """The Feedforward's settings, each declared once (core/declare.py): its FMU's parameter
    ports besides the estimates, in port order."""

    t_on: float = switch_on_time("feedforward")
    enabled: bool = switch("feedforward")
    # 0.5 compensates the hold of the output over the step; 0: no extrapolation.
    lead_steps: float = quantity(0.5, "1", "the base motion is extrapolated lead_steps communication steps "
                                 "ahead, for the hold of the voltage over the step", min=0.0, max=LEAD_STEPS_MAX)


class Feedforward:
    """C_FFW = C_B + C_F + C_EMF for both actuators (V), discrete-time.

    Parameters
    ----------
    settings : FeedforwardSettings or None
        lead_steps (the base motion is extrapolated lead_steps * h ahead), t_on (s; outputs
        are 0 V before it) and enabled (None: the declared defaults).
    hats : HatParameters or None
        The block's parameter estimates (R_T, K_T, K_B, K_E, C_f, J_A and the geometry R, a,
        h are used); validated here.
    sample_time : float
        The communication step h between step() calls, s.
    **changes
        Settings fields to replace, e.g. ``lead_steps=0.0``.
    """

    # The fields, which the compiled build's extension type (feedforward.pxd) declares as C fields.
    __slots__ = ('hats', 'lead_steps', 'enable', '_guard', '_gain_emf', '_gain_f', '_gain_b', 'h', '_lead')

    OUTPUTS = ("C_FFW1", "C_FFW2", "C_B1", "C_B2", "C_F1", "C_F2", "C_EMF1", "C_EMF2",
               "alpha_error1", "alpha_error2")

    def __init__(self, settings: FeedforwardSettings | None = None, *, hats: HatParameters | None = None,
                 sample_time: float = 1.0 / 1500.0, **changes):
        settings = configured(FeedforwardSettings, settings, changes)
        hats = HatParameters() if hats is None else hats
        hats.validate()
        self.hats = hats
        self.lead_steps = float(settings.lead_steps)
        self.enable = Enable(t_on=settings.t_on, enabled=settings.enabled)
        self._guard = InputGuard([0.0] * 6 + list(hats.rest_angles()))  # base motion, then alpha1, alpha2
        torque_volts = hats.R_T / hats.K_T  # V per N m of motor torque at stall
        self._gain_emf = hats.K_B * hats.K_E                  # V s/m
        self._gain_f = torque_volts * hats.K_B * hats.C_f     # V s/m
        self._gain_b = torque_volts * hats.K_B * hats.J_A     # V s^2/m
        self.h = 0.0
        self._lead = 0.0
        self.set_sample_time(sample_time)

    def set_sample_time(self, h: float) -> None:
        """Change the communication step; the lead follows it, up to MAX_LEAD (warned).

        Parameters
        ----------
        h : float
            The new sample time, s.
        """
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"sample time must be > 0 s, got {h!r}")
        self.h = float(h)
        self._lead = self.lead_steps * self.h
        if self._lead > MAX_LEAD:
            warnings.warn(f"Feedforward lead lead_steps x h = {self._lead:g} s shortened to {MAX_LEAD:g} s for the "
                          f"{h:g} s step", stacklevel=2)
            self._lead = MAX_LEAD

    def demand(self, y, y_dot, y_ddot, phi, phi_dot, phi_ddot):
        """Actuator rates and accelerations (l_dot_b1, l_dot_b2, l_ddot_b1, l_ddot_b2) in m/s, m/s^2
        that keep a platform at X = 0 stationary under this base motion.

        Parameters
        ----------
        y, y_dot, y_ddot : float
            Base heave, m, and its rate, m/s, and acceleration, m/s^2.
        phi, phi_dot, phi_ddot : float
            Base pitch, rad, and its rate, rad/s, and acceleration, rad/s^2.
        """
        hats = self.hats
        _, ld1, _, _, ldd1, _, ld2, _, _, ldd2 = actuators(0.0, 0.0, 0.0, 0.0, y, y_dot, y_ddot, phi, phi_dot,
                                                           phi_ddot, hats.R, hats.a, hats.h)
        return ld1, ld2, ldd1, ldd2

    def step(self, t, y, y_dot, y_ddot, phi, phi_dot, phi_ddot, alpha1=None, alpha2=None):
        """Outputs for the step at time t (s), in OUTPUTS order.

        Parameters
        ----------
        t : float
            The step's time, s.
        y, y_dot, y_ddot : float
            Base heave, m, m/s, m/s^2 (measured or estimated).
        phi, phi_dot, phi_ddot : float
            Base pitch, rad, rad/s, rad/s^2.
        alpha1, alpha2 : float or None
            Measured interior angles, rad (None: the cross-check reads 0).

        Returns
        -------
        tuple
            (C_FFW1, C_FFW2, C_B1, C_B2, C_F1, C_F2, C_EMF1, C_EMF2) in V, all 0 while the block is
            off, then alpha_error1, alpha_error2 in rad (always live).
        """
        hats = self.hats
        if alpha1 is None or alpha2 is None:   # the guard's first six values only
            y, y_dot, y_ddot, phi, phi_dot, phi_ddot = self._guard.check((y, y_dot, y_ddot, phi, phi_dot, phi_ddot))
            alpha_error1 = alpha_error2 = 0.0
        else:
            y, y_dot, y_ddot, phi, phi_dot, phi_ddot, alpha1, alpha2 = self._guard.check((
                y, y_dot, y_ddot, phi, phi_dot, phi_ddot, alpha1, alpha2))
            model1, model2 = interior_angles(0.0, 0.0, y, phi, hats.R, hats.a, hats.h)
            alpha_error1, alpha_error2 = alpha1 - model1, alpha2 - model2
        self.enable.step(t)
        if not self.enable.on:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, alpha_error1, alpha_error2
        tau = self._lead
        if tau:
            y, y_dot = y + tau * (y_dot + 0.5 * tau * y_ddot), y_dot + tau * y_ddot
            phi, phi_dot = phi + tau * (phi_dot + 0.5 * tau * phi_ddot), phi_dot + tau * phi_ddot
        # demand(y, ...) without its two calls (every step): actuators() is actuators_at() of base_terms()
        _, ld1, _, _, ldd1, _, ld2, _, _, ldd2, _, _ = actuators_at(
            0.0, 0.0, 0.0, 0.0, base_terms(y, y_dot, y_ddot, phi, phi_dot, phi_ddot, hats.a, hats.h), hats.R)
        gain_b, gain_f, gain_emf = self._gain_b, self._gain_f, self._gain_emf
        C_B1, C_B2 = gain_b * ldd1, gain_b * ldd2
        C_F1, C_F2 = gain_f * ld1, gain_f * ld2
        C_EMF1, C_EMF2 = gain_emf * ld1, gain_emf * ld2
        return (C_B1 + C_F1 + C_EMF1, C_B2 + C_F2 + C_EMF2, C_B1, C_B2, C_F1, C_F2,
                C_EMF1, C_EMF2, alpha_error1, alpha_error2)
