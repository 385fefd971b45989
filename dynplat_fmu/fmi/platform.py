"""The `Platform` FMU: plant physics (core.platform) and instrumentation (core.sensors).

Step range: 0 < h <= MAX_SUBSTEPS * max_substep (33 s at the defaults: the cap on RK4 work
per step, core.platform), and in the rig sensor mode h >= the anti-aliasing filters'
smallest step (8e-9 s at 200 Hz, core.filters.check_step). A step outside is refused with
fmi2Error and a message saying which bound, and changes nothing.
"""
from __future__ import annotations

from dataclasses import fields

from . import fast_path
from ..core.filters import ANTIALIAS_CUTOFF_MIN
from ..core.parameters import PlatformParameters
from ..core.platform import MAX_SUBSTEP_RANGE, N_SUBSTEPS_RANGE, PlatformModel
from ..core.sensors import CHANNELS, COMBINATIONS, Instrumentation, SensorSettings
from .ports import BASE_MOTION, BOOLEAN, INTEGER, input_, output, parameter, parameters_of
from .slave import DynplatSlave, changed_step

_BASE_INPUTS = tuple(input_(*port) for port in BASE_MOTION)
_MEASURED = {
    "E_x": ("m", "measured relative heave x - y (potentiometer)"),
    "E_theta": ("rad", "measured relative pitch theta - phi (potentiometer)"),
    "a_P1": ("m/s2", "measured vertical acceleration of the platform at actuator 1 (-R)"),
    "a_P2": ("m/s2", "measured vertical acceleration of the platform at actuator 2 (+R)"),
    "a_B1": ("m/s2", "measured vertical acceleration of the base at -a"),
    "a_B2": ("m/s2", "measured vertical acceleration of the base at +a"),
    "F1": ("N", "measured force of actuator 1 on the platform, positive pushes it away from the base"),
    "F2": ("N", "measured force of actuator 2 on the platform"),
    "I1": ("A", "measured motor current of actuator 1"),
    "I2": ("A", "measured motor current of actuator 2"),
    "alpha1": ("rad", "measured interior angle at platform joint 1 between platform and actuator"),
    "alpha2": ("rad", "measured interior angle at platform joint 2"),
    "l1": ("m", "measured length of actuator 1"),
    "l2": ("m", "measured length of actuator 2"),
    "x_ddot_m": ("m/s2", "measured platform heave acceleration (a_P1 + a_P2)/2"),
    "theta_ddot_m": ("rad/s2", "measured platform pitch acceleration (a_P2 - a_P1)/(2R), small-angle"),
    "y_ddot_m": ("m/s2", "measured base heave acceleration (a_B1 + a_B2)/2"),
    "phi_ddot_m": ("rad/s2", "measured base pitch acceleration (a_B2 - a_B1)/(2a), small-angle"),
}
_TRUE = (("x", "m", "true platform heave from the desired mean position, up"),
         ("x_dot", "m/s", "true platform heave velocity"),
         ("x_ddot", "m/s2", "true platform heave acceleration"),
         ("theta", "rad", "true platform pitch, positive raises the actuator-2 end"),
         ("theta_dot", "rad/s", "true platform pitch rate"),
         ("theta_ddot", "rad/s2", "true platform pitch acceleration"),
         ("l1_dot", "m/s", "true extension rate of actuator 1"),
         ("l2_dot", "m/s", "true extension rate of actuator 2"),
         ("V1_applied", "V", "amplifier output voltage of actuator 1 (after DAC and saturation)"),
         ("V2_applied", "V", "amplifier output voltage of actuator 2"))

_INPUTS = (
    input_("V1", "V", "voltage command of actuator 1"),
    input_("V2", "V", "voltage command of actuator 2"),
) + _BASE_INPUTS + (
    input_("payload_mass", "kg", "point payload mass on the platform", min=0.0),
    input_("payload_offset", "m", "payload position along the platform from the centroid, toward actuator 2"),
    input_("F_L", "N", "extra external force on the platform, positive down"),
    input_("T_L", "N.m", "extra external torque on the platform, positive pushes theta negative"),
)
_INPUT_NAMES = tuple(p.name for p in _INPUTS)


class PlatformSlave(DynplatSlave):
    MODEL_NAME = "Platform"
    DESCRIPTION = ("Dynamic platform on two ball-screw actuators (Rieger & Bouazza-Marouf): exact planar "
                   "rigid-body dynamics, DC motors with back-e.m.f., friction and rotor inertia, end stops, "
                   "and the rig's instrumentation. No direct feedthrough.")

    PARAMETERS = parameters_of(PlatformParameters) + (
        parameter("x0", 0.0, "m", "initial platform heave"),
        parameter("theta0", 0.0, "rad", "initial platform pitch"),
        parameter("x_dot0", 0.0, "m/s", "initial platform heave velocity"),
        parameter("theta_dot0", 0.0, "rad/s", "initial platform pitch rate"),
        parameter("n_substeps", 2, "1", "least number of RK4 steps per communication step", type=INTEGER,
                  min=N_SUBSTEPS_RANGE[0], max=N_SUBSTEPS_RANGE[1]),
        parameter("max_substep", 1.0 / 3000.0, "s", "longest RK4 step (a long communication step gets more "
                  "substeps)", min=MAX_SUBSTEP_RANGE[0], max=MAX_SUBSTEP_RANGE[1]),
        parameter("hold_base", False, "1", "hold the base motion over a step instead of extrapolating it "
                  "with its velocity and acceleration", type=BOOLEAN),
        parameter("sensor_mode", 0, "1", "instrumentation: 0 ideal, 1 rig (ADC/DAC, noise, filters, "
                  "hysteresis)", type=INTEGER, min=0, max=1),
        parameter("seed", 1, "1", "seed of the sensor noise", type=INTEGER),
        parameter("noise_scale", 1.0, "1", "multiplies every sensor noise RMS (0 switches noise off)", min=0.0),
        parameter("antialias_cutoff_accel", SensorSettings.cutoff_accel, "Hz",
                  "cut-off of the 2nd-order Butterworth anti-aliasing filter on accelerations and forces",
                  min=ANTIALIAS_CUTOFF_MIN),
        parameter("antialias_cutoff_current", SensorSettings.cutoff_current, "Hz",
                  "cut-off of the anti-aliasing filter on currents", min=ANTIALIAS_CUTOFF_MIN),
        parameter("hysteresis_force", SensorSettings.hysteresis_force, "N", "width of the force-sensor hysteresis",
                  min=0.0),
        parameter("accel_offset_platform", SensorSettings.offset_accel_platform, "m/s2",
                  "rig mode: DC error (zero-g offset, or error of the subtracted 1 g) of both platform "
                  "accelerometers; shifts x_ddot_m"),
    )
    INPUTS = _INPUTS
    OUTPUTS = (tuple(output(name, unit, description, initial_depends_on=_INPUT_NAMES)
                     for name, unit, description in _TRUE)
               + tuple(output(name, *_MEASURED[name], initial_depends_on=_INPUT_NAMES)
                       for name in CHANNELS + COMBINATIONS)
               + (output("stroke_alarm", "1", "an actuator is beyond its stroke (on its end stop)", type=BOOLEAN,
                         initial_depends_on=_INPUT_NAMES),))

    def create(self, parameters):
        """The plant (PlatformModel) and its Instrumentation from the parameters."""
        plant = PlatformParameters(**{f.name: parameters[f.name] for f in fields(PlatformParameters)})
        model = PlatformModel(params=plant, **{name: parameters[name] for name in (
            "x0", "theta0", "x_dot0", "theta_dot0", "n_substeps", "hold_base", "max_substep")})
        settings = SensorSettings(noise_scale=parameters["noise_scale"],
                                  cutoff_accel=parameters["antialias_cutoff_accel"],
                                  cutoff_force=parameters["antialias_cutoff_accel"],
                                  cutoff_current=parameters["antialias_cutoff_current"],
                                  hysteresis_force=parameters["hysteresis_force"],
                                  offset_accel_platform=parameters["accel_offset_platform"])
        sensors = Instrumentation(mode=parameters["sensor_mode"], sample_time=self.DEFAULT_STEP,
                                  seed=parameters["seed"], R=plant.R, a=plant.a, settings=settings,
                                  V_max=plant.V_max)
        self.core = _PlatformCore(model, sensors)

    def initial_outputs(self, inputs):
        """The measured and true signals at the initial state."""
        return self.core.outputs(inputs, 0.0)

    def advance(self, t, h, inputs):
        """The outputs after integrating over the step, the sensors redesigned first for a step h other
        than theirs (warnings logged).
        """
        if h != self.core.sample_time and changed_step(h, self.core.sample_time):
            self.logging_warnings(self.core.set_sample_time, h)
        return self.core.advance(h, inputs)

    def step_rule(self):
        """advance() at the step the sensors are designed for, with the step passed on."""
        return self.core.advance, fast_path.WITH_STEP, self.core.sample_time


class _PlatformCore:
    """Plant + sensors + the step size the sensor filters are designed for."""

    def __init__(self, model: PlatformModel, sensors: Instrumentation):
        self.model, self.sensors = model, sensors
        self.sample_time = sensors.sample_time

    def _split(self, inputs):
        V1, V2, y, y_dot, y_ddot, phi, phi_dot, phi_ddot, m_L, d_L, F_L, T_L = inputs
        V1, V2 = self.sensors.command(V1, V2)
        return (self.model.saturate(V1), self.model.saturate(V2), (y, y_dot, y_ddot, phi, phi_dot, phi_ddot),
                m_L, d_L, F_L, T_L)

    def set_sample_time(self, h):
        """Redesign the sensors for the step h (s), after checking the plant can take it."""
        self.model.check_step(h)
        self.sensors.set_sample_time(h)
        self.sample_time = h

    def advance(self, h, inputs):
        V1, V2, base, m_L, d_L, F_L, T_L = self._split(inputs)
        return self._outputs(V1, V2, self.model.step_and_read(h, V1, V2, base, m_L, d_L, F_L, T_L))

    def outputs(self, inputs, h):
        """Outputs at the current state; the base is extrapolated over the h just stepped."""
        V1, V2, base, m_L, d_L, F_L, T_L = self._split(inputs)
        return self._outputs(V1, V2, self.model.signal_values(V1, V2, self.model.base_at_end(base, h),
                                                              m_L, d_L, F_L, T_L))

    def _outputs(self, V1, V2, signals):
        """The FMU's outputs from the plant's signal_values() for the held voltages V1, V2."""
        (x, theta, x_dot, theta_dot, x_ddot, theta_ddot, l1, l2, l1_dot, l2_dot, F1, F2, I1, I2, alpha1, alpha2,
         a_P1, a_P2, a_B1, a_B2, y, phi, stroke_alarm) = signals
        measured = self.sensors.measure((x - y, theta - phi, a_P1, a_P2, a_B1, a_B2, F1, F2, I1, I2, alpha1, alpha2,
                                         l1, l2))
        return [x, x_dot, x_ddot, theta, theta_dot, theta_ddot, l1_dot, l2_dot, V1, V2, *measured, stroke_alarm]
