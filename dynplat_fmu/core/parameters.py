"""Physical parameters of the dynamic platform rig (paper Table 1, SPEC §2 geometry).

All values SI. The names follow the paper's symbols so equations read like the paper. Each
field is the one declaration of its parameter (core/declare.py): the Platform FMU's ports and
the controller blocks' estimates (block_parts.HatParameters) take unit, description and
range from it.
"""
from __future__ import annotations

from dataclasses import dataclass

from .declare import check, quantity


def _positive(default, unit, description):
    return quantity(default, unit, description, min=0.0, min_exclusive=True)


def _non_negative(default, unit, description):
    return quantity(default, unit, description, min=0.0)


@dataclass
class PlatformParameters:
    """Plant parameters. Defaults are Table 1 of the paper plus the product's geometry."""

    # Table 1
    C_f: float = _non_negative(5e-6, "N.m.s/rad", "viscous friction coefficient of a motor")
    J_A: float = _positive(4.35e-9, "kg.m2", "rotor and screw inertia of an actuator")
    J_P: float = _positive(0.37326, "kg.m2", "platform pitch inertia about its centroid")
    K_B: float = _positive(1570.8, "rad/m", "ball-screw gear ratio (motor angle per metre of stroke)")
    K_E: float = _positive(0.0478, "V.s/rad", "motor back-e.m.f. constant")
    K_T: float = _positive(0.04802, "N.m/A", "motor torque constant")
    M_P: float = _positive(9.1392, "kg", "platform mass")
    R: float = _positive(0.2, "m", "platform centroid to platform joint distance")
    R_B: float = _positive(0.00525, "m", "ball-screw mean radius (informative: K_B alone enters the model)")
    R_T: float = _positive(1.5, "ohm", "motor terminal resistance")
    # Geometry (not in the paper; SPEC §2 defaults)
    a: float = _positive(0.25, "m", "base reference point to base joint distance")
    h: float = _positive(0.45, "m", "height of the platform centroid above the base reference point at "
                         "x = theta = 0")
    g: float = _non_negative(9.80665, "m/s2", "gravitational acceleration")
    # Actuator non-idealities and limits
    T_c: float = _non_negative(0.0, "N.m", "Coulomb friction torque of a motor (the paper's unknown "
                               "disturbance), smooth model T_c tanh(psi_dot/omega_c)")
    omega_c: float = _positive(2.0, "rad/s", "motor speed scale of the smooth Coulomb friction")
    V_max: float = _positive(24.0, "V", "amplifier saturation voltage")
    stroke: float = _positive(0.05, "m", "allowed stroke about the nominal actuator length; end stops beyond")
    k_stop: float = _non_negative(1e6, "N/m", "end-stop stiffness")
    c_stop: float = _non_negative(2e3, "N.s/m", "end-stop damping")

    def validate(self) -> None:
        """Raise ValueError naming the first non-finite or physically impossible parameter."""
        check(self)

    @property
    def c_v(self) -> float:
        """Viscous damping of one actuator seen at the rod, K_B^2 (K_T K_E / R_T + C_f), N s/m."""
        return self.K_B ** 2 * (self.K_T * self.K_E / self.R_T + self.C_f)

    @property
    def force_per_volt(self) -> float:
        """Stall force per volt of one actuator, K_B K_T / R_T, N/V."""
        return self.K_B * self.K_T / self.R_T

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen as a mass at the rod, J_A K_B^2, kg."""
        return self.J_A * self.K_B ** 2
