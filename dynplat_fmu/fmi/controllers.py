"""The controller-block FMUs (paper §4): each declares its ports and delegates to its core.

Timing, the same for every block: the inputs set before doStep(t, h) are taken as the
sample at t + h (under the product's Gauss-Seidel master the Platform has already stepped
to t + h), and the outputs after doStep are the block's response to that sample, held
until the next step. At initialisation the block takes the start inputs as the sample at
the start time. Outputs therefore change only in doStep: no direct feedthrough is
declared, and a Jacobi master sees every block one step late.

Step range, per block (each accepts any longer step, lowering a filter cut-off above the new
Nyquist frequency with a warning): a block with a digital filter refuses a step shorter than
its filters' conditioning allows, 2 pi f_c h >= 1e-5 (core.filters.check_step): the
EquilibriumPoint 1.6e-6 s at its default 1 Hz, the DriftCompensation 1.6e-7 s at 10 Hz (none
without L_E), the SystemIdentification 3.2e-6 s at 0.5 Hz (and in its RLS mode at most
20 rls_memory, 40 s, for an accurate covariance update); the BaseEstimator also caps its
sample buffers (core.estimator, 8.0e-5 s for its default lag-corrected method). The
Feedforward and the ControlSum take any h > 0. A refused step is an fmi2Error whose message
gives the smallest step and why, and it changes nothing: the next step of a valid size runs.
Each block's parameter ports are its core settings' fields (e.g. core.equilibrium.
EquilibriumSettings: default, unit, description and range declared once there), with the
estimates (HatParameters) after t_on and enabled; their declared bounds keep the design step
1/1500 s inside every range.
"""
from __future__ import annotations

from dataclasses import fields

from . import fast_path
from ..core.block_parts import HatParameters
from ..core.control_sum import ControlSum, ControlSumSettings
from ..core.drift import DriftCompensation, DriftSettings
from ..core.equilibrium import EquilibriumPoint, EquilibriumSettings
from ..core.estimator import BaseEstimatorBlock, BaseEstimatorSettings
from ..core.feedforward import Feedforward, FeedforwardSettings
from ..core.sysid import SystemIdentification, SystemIdentificationSettings
from .ports import BASE_MOTION, BOOLEAN, input_, output, parameters_of
from .slave import DynplatSlave, changed_step

_HAT = HatParameters()
HAT_PARAMETERS = parameters_of(HatParameters, suffix="_hat")
# The settings every block has, whose ports come before the estimates.
_SWITCH = ("t_on", "enabled")


def settings_parameters(settings, with_hats: bool = True) -> tuple:
    """The parameter ports of a block whose core takes `settings`: t_on and enabled, the
    estimates, then the block's own settings.

    Parameters
    ----------
    settings : type
        The core's settings dataclass, its fields declared with core.declare.
    with_hats : bool
        Whether the block takes estimates of the plant parameters (HAT_PARAMETERS).
    """
    ports = parameters_of(settings)
    return (tuple(p for p in ports if p.name in _SWITCH) + (HAT_PARAMETERS if with_hats else ())
            + tuple(p for p in ports if p.name not in _SWITCH))


def with_inputs(outputs, inputs):
    """Output ports whose initial values are computed from the given inputs.

    Parameters
    ----------
    outputs : tuple of Port
        The output ports.
    inputs : tuple of Port
        The inputs every output's initial value depends on.
    """
    names = tuple(p.name for p in inputs)
    return tuple(output(p.name, p.unit, p.description, type=p.type, initial_depends_on=names) for p in outputs)


ALPHA_INPUTS = (input_("alpha1", "rad", "measured interior angle at platform joint 1", start=_HAT.rest_angles()[0]),
                input_("alpha2", "rad", "measured interior angle at platform joint 2", start=_HAT.rest_angles()[1]))


class ControllerSlave(DynplatSlave):
    """A block whose core CORE(settings, hats=..., sample_time=...) has step(t, *inputs) ->
    outputs in OUTPUTS order; SETTINGS is its settings dataclass, which with the estimates
    (HATS) makes its PARAMETERS."""

    INPUT_SAMPLING = "end"
    CORE: type
    SETTINGS: type
    HATS = True      # the core takes estimates of the plant parameters (HatParameters)
    SAMPLED = True   # the core is designed for a sample time (its filters, buffers or lead)

    def make_core(self, p: dict):
        """The core for the parameter values: CORE(SETTINGS(...), hats=HatParameters(...),
        sample_time=DEFAULT_STEP), the estimates with HATS, the sample time when SAMPLED.

        Parameters
        ----------
        p : dict
            Parameter port name -> value, in the port's unit (an estimate's port with suffix _hat).
        """
        options = {}
        if self.HATS:
            options["hats"] = HatParameters(**{f.name: p[f"{f.name}_hat"] for f in fields(HatParameters)})
        if self.SAMPLED:
            options["sample_time"] = self.DEFAULT_STEP
        return self.CORE(self.SETTINGS(**{f.name: p[f.name] for f in fields(self.SETTINGS)}), **options)

    def create(self, parameters):
        """The core make_core builds."""
        self.core = self.make_core(parameters)

    def initial_outputs(self, inputs):
        """The core's response to the start inputs, taken as the sample at the start time."""
        return list(self.core.step(self._start_time, *inputs))

    def advance(self, t, h, inputs):
        """The core's response to the inputs as the sample at t + h, after redesigning it for a
        step h other than its own (warnings logged).
        """
        designed_for = getattr(self.core, "h", h)
        if h != designed_for and changed_step(h, designed_for):
            self.logging_warnings(self.core.set_sample_time, h)
        return self.core.step(t + h, *inputs)   # a tuple or list, in OUTPUTS order

    def step_rule(self):
        """advance() at the step the core is designed for (any step for a core without one)."""
        return self.core.step, fast_path.AT_END, getattr(self.core, "h", None)


_ESTIMATOR_INPUTS = (input_("y_ddot_m", "m/s2", "measured base heave acceleration"),
                     input_("phi_ddot_m", "rad/s2", "measured base pitch acceleration"))


class BaseEstimatorSlave(ControllerSlave):
    MODEL_NAME = "BaseEstimator"
    DESCRIPTION = ("Base heave and pitch position and velocity, and the motion frequency, from the measured base "
                   "accelerations (paper §4.2): half-cycle, quarter-cycle (eq. 21-22), lag-corrected (eq. 23-24), "
                   "the leaky integrator of ref. [5], or a broadband double integrator for irregular motion.")
    CORE, SETTINGS, HATS = BaseEstimatorBlock, BaseEstimatorSettings, False
    PARAMETERS = settings_parameters(SETTINGS, with_hats=False)
    INPUTS = _ESTIMATOR_INPUTS
    OUTPUTS = with_inputs((output("y_est", "m", "estimated base heave"),
                           output("y_dot_est", "m/s", "estimated base heave velocity"),
                           output("phi_est", "rad", "estimated base pitch"),
                           output("phi_dot_est", "rad/s", "estimated base pitch rate"),
                           output("omega_est", "rad/s", "estimated base motion frequency (heave channel)")),
                          _ESTIMATOR_INPUTS)


_FEEDFORWARD_INPUTS = tuple(input_(name, unit, f"{description} (measured or estimated)")
                            for name, unit, description in BASE_MOTION) + ALPHA_INPUTS


class FeedforwardSlave(ControllerSlave):
    MODEL_NAME = "Feedforward"
    DESCRIPTION = ("Feedforward C_FFW = C_B + C_F + C_EMF (paper eq. 7), exact for inclined actuators: the voltage "
                   "that makes the actuators follow the base so a stationary platform needs no extra force.")
    CORE, SETTINGS = Feedforward, FeedforwardSettings
    PARAMETERS = settings_parameters(SETTINGS)
    INPUTS = _FEEDFORWARD_INPUTS
    OUTPUTS = with_inputs((
        output("C_FFW1", "V", "feedforward voltage of actuator 1"),
        output("C_FFW2", "V", "feedforward voltage of actuator 2"),
        output("C_B1", "V", "rotor-inertia part of C_FFW1"), output("C_B2", "V", "rotor-inertia part of C_FFW2"),
        output("C_F1", "V", "viscous-friction part of C_FFW1"), output("C_F2", "V", "viscous-friction part of C_FFW2"),
        output("C_EMF1", "V", "back-e.m.f. part of C_FFW1"), output("C_EMF2", "V", "back-e.m.f. part of C_FFW2"),
        output("alpha_error1", "rad", "measured minus modelled alpha1 (geometry cross-check, live also before t_on)"),
        output("alpha_error2", "rad", "measured minus modelled alpha2")), _FEEDFORWARD_INPUTS)


_EQUILIBRIUM_INPUTS = (
    input_("F1", "N", "measured force of actuator 1"),
    input_("F2", "N", "measured force of actuator 2"),
    input_("x_ddot_m", "m/s2", "measured platform heave acceleration (mode 2)"),
    input_("theta_ddot_m", "rad/s2", "measured platform pitch acceleration (mode 2)"),
) + ALPHA_INPUTS


class EquilibriumPointSlave(ControllerSlave):
    MODEL_NAME = "EquilibriumPoint"
    DESCRIPTION = ("Equilibrium Point control C_E = R_T/(K_T K_B) L F* (paper eq. 10) on the low-passed measured "
                   "forces; mode 2 is the Active Force law of ref. [5] with the mass matrix and measured "
                   "acceleration.")
    CORE, SETTINGS = EquilibriumPoint, EquilibriumSettings
    PARAMETERS = settings_parameters(SETTINGS)
    INPUTS = _EQUILIBRIUM_INPUTS
    OUTPUTS = with_inputs((output("C_E1", "V", "equilibrium-point voltage of actuator 1"),
                           output("C_E2", "V", "equilibrium-point voltage of actuator 2")), _EQUILIBRIUM_INPUTS)


_SUM_INPUTS = tuple(input_(f"{part}{i}", "V", f"{label} of actuator {i}")
                    for part, label in (("C_C", "drift-compensation voltage"), ("C_FFW", "feedforward voltage"),
                                        ("C_E", "equilibrium-point voltage"))
                    for i in (1, 2))


class ControlSumSlave(ControllerSlave):
    MODEL_NAME = "ControlSum"
    DESCRIPTION = "Voltage commands V = C_C + C_FFW + C_E (paper eq. 5-6), saturated at +/-V_max, optional DAC."
    CORE, SETTINGS, HATS, SAMPLED = ControlSum, ControlSumSettings, False, False
    PARAMETERS = settings_parameters(SETTINGS, with_hats=False)
    INPUTS = _SUM_INPUTS
    OUTPUTS = with_inputs((output("V1", "V", "voltage command of actuator 1"),
                           output("V2", "V", "voltage command of actuator 2")), _SUM_INPUTS)


_DRIFT_INPUTS = (
    input_("E_x", "m", "measured relative heave x - y"),
    input_("E_theta", "rad", "measured relative pitch theta - phi"),
    input_("y_est", "m", "base heave estimate Y* (from the BaseEstimator)"),
    input_("phi_est", "rad", "base pitch estimate Y*"),
) + ALPHA_INPUTS + (
    input_("M_P_est", "kg", "identified platform mass (used when use_identified_mass)"),
    input_("J_P_est", "kg.m2", "identified platform pitch inertia (used when use_identified_mass)"),
)


class DriftCompensationSlave(ControllerSlave):
    MODEL_NAME = "DriftCompensation"
    DESCRIPTION = ("Drift Compensation (paper eq. 16-20): X* = L_E(E - E0 + Y*) from the relative position and the "
                   "base estimate (or a constant Y_m), proportional-integral law through the decoupling matrix "
                   "(-A^-1 M - J_A K_B^2 A^T) with anti-windup, and an alarm when E leaves its bounds.")
    CORE, SETTINGS = DriftCompensation, DriftSettings
    PARAMETERS = settings_parameters(SETTINGS)
    INPUTS = _DRIFT_INPUTS
    OUTPUTS = with_inputs((output("C_C1", "V", "drift-compensation voltage of actuator 1"),
                           output("C_C2", "V", "drift-compensation voltage of actuator 2"),
                           output("x_est", "m", "platform heave estimate X* (live also before t_on)"),
                           output("theta_est", "rad", "platform pitch estimate X* (live also before t_on)"),
                           output("alarm", "1", "E has left its bounds", type=BOOLEAN)), _DRIFT_INPUTS)


_SYSID_INPUTS = (
    input_("F1", "N", "measured force of actuator 1"),
    input_("F2", "N", "measured force of actuator 2"),
    input_("x_ddot_m", "m/s2", "measured platform heave acceleration"),
    input_("theta_ddot_m", "rad/s2", "measured platform pitch acceleration"),
) + ALPHA_INPUTS + (
    input_("theta", "rad", "platform pitch for A(theta) (e.g. DriftCompensation.theta_est)"),
)


class SystemIdentificationSlave(ControllerSlave):
    MODEL_NAME = "SystemIdentification"
    DESCRIPTION = ("System identification (paper eq. 25-28): M_P and J_P from the high-passed generalised force "
                   "A F and platform acceleration by gated point-wise division and a 4th-order Butterworth on the "
                   "estimates; the paper's literal A (H F) form and recursive least squares as modes.")
    CORE, SETTINGS = SystemIdentification, SystemIdentificationSettings
    PARAMETERS = settings_parameters(SETTINGS)
    INPUTS = _SYSID_INPUTS
    OUTPUTS = with_inputs((output("M_P_est", "kg", "identified platform mass"),
                           output("J_P_est", "kg.m2", "identified platform pitch inertia"),
                           output("valid", "1", "the estimates have settled", type=BOOLEAN)), _SYSID_INPUTS)
