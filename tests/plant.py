"""The plant as the tests see it: rest-pose expectations derived here, and one closed loop.

The expectations come from the geometry and Table 1 alone (no call into core/kinematics or
core/platform): at X = Y = 0 a platform joint sits at (+-R, h) and its base joint at (+-a, 0),
so each actuator points along (a - R, h) / l0 and its vertical direction cosine is
n_z = h / sqrt(h^2 + (a - R)^2). Two actuators carry the weight: 2 n_z F = M g.
"""
import math

import numpy as np

from dynplat_fmu.core.parameters import PlatformParameters
from dynplat_fmu.core.platform import PlatformModel

H = 1.0 / 1500.0            # s, the product's communication step
REST = (0.0,) * 6           # base motion (y, y_dot, y_ddot, phi, phi_dot, phi_ddot) at rest
P = PlatformParameters()


def n_z_at_rest(p=P):
    """Vertical direction cosine of an actuator at X = Y = 0 (1)."""
    return p.h / math.hypot(p.h, p.a - p.R)


def static_force(p=P, mass=None):
    """Force per actuator that holds `mass` (kg; None: the platform's M_P) still at rest, N."""
    mass = p.M_P if mass is None else mass
    return mass * p.g / (2.0 * n_z_at_rest(p))


def static_voltage(p=P, mass=None):
    """Voltage per actuator whose stall force, F = (K_B K_T / R_T) V, is static_force, V."""
    return static_force(p, mass) * p.R_T / (p.K_B * p.K_T)


def damping(p=P):
    """Viscous damping of one actuator at the rod, c_v = K_B^2 (K_T K_E / R_T + C_f), N s/m."""
    return p.K_B ** 2 * (p.K_T * p.K_E / p.R_T + p.C_f)


def sink_speed(p=P, mass=None):
    """Speed (m/s, > 0) at which `mass` (kg; None: M_P) sinks with V = 0, carried by the damping
    alone: 2 n_z c_v (n_z v) = M g."""
    mass = p.M_P if mass is None else mass
    return mass * p.g / (2.0 * n_z_at_rest(p) ** 2 * damping(p))


def closed_loop(control, duration, *, params=P, base=None, payload=None, v0=0.0, x0=0.0, theta0=0.0):
    """Step a PlatformModel for `duration` at H, the voltages held over each step as in the
    co-simulation.

    Parameters
    ----------
    control : callable
        ``control(t, s, b) -> (V1, V2)``: the commands (V) held over the step from t (s), given
        the plant's true signals s at t under the last step's voltages (PlantSignals) and the
        base motion b at t (REST's order; m, m/s, m/s^2, rad, rad/s, rad/s^2). The amplifier
        saturates them.
    duration : float
        Simulated time, s (round(duration / H) steps).
    params : PlatformParameters
        The plant's parameters.
    base : callable, optional
        ``base(t)``: the base motion at t (s); None keeps the base at rest.
    payload : callable, optional
        ``payload(t)``: the centred payload mass at t, kg; None: no payload.
    v0 : float
        Voltage on both actuators before the first step (what s sees at t = 0), V.
    x0, theta0 : float
        Initial heave (m) and pitch (rad), from rest.

    Returns
    -------
    numpy.ndarray
        Shape (steps, 4): x (m), theta (rad), x_dot (m/s), theta_dot (rad/s) after each step.
    """
    plant = PlatformModel(params=params, x0=x0, theta0=theta0)
    V1 = V2 = v0
    states = []
    for k in range(int(round(duration / H))):
        t = k * H
        b = base(t) if base is not None else REST
        m_L = payload(t) if payload is not None else 0.0
        s = plant.signals(V1, V2, b, m_L=m_L)
        V1, V2 = (plant.saturate(v) for v in control(t, s, b))
        plant.step(H, V1, V2, b, m_L=m_L)
        states.append(list(plant.state))
    return np.array(states, dtype=float)
