"""The parts every controller block is built from: its parameter estimates, switch-on and input guard.

* `HatParameters` — the block's estimates ("hat" values, paper §4.1) of the plant
  parameters. They default to the plant's defaults (paper Table 1, SPEC §2 geometry) so an
  unconfigured block is exact for the default plant; set them apart to study mismatch.
* `Enable` — the `t_on` / `enabled` semantics common to all blocks:

  - the block's output is exactly 0 while it is off (before `t_on`, or `enabled` false);
  - its filters run from the first step on, whether the block is on or not, so that at
    switch-on the output steps to the settled value of the signal and carries no filter
    start-up transient ("switching on must not kick");
  - integrators (held by the blocks that have them) start from zero at the switch-on step,
    which `Enable.step` reports as a rising edge.

* `InputGuard` — a non-finite input (an unconnected or failing upstream FMU) is replaced by
  the last finite value of that input (0 before there was one), so a filter state can never
  become NaN and the outputs stay finite. This is the convention of `estimator.BaseEstimator`.

All objects hold plain floats, lists and tuples: `copy.deepcopy` and `pickle` capture them
whole.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

from .kinematics import interior_angles
from .parameters import PlatformParameters

_PLANT = PlatformParameters()

# Tolerance on the switch-on time, s: the master's time grid t_k = t_0 + k h is exact only to
# rounding, and t_on = 5 s must switch on at the step whose time prints as 5 s. 1 ns is far
# below any sensible step and far above the rounding of t ~ 1e3 s.
_T_ON_TOLERANCE = 1e-9


def _is_finite_number(value) -> bool:
    try:
        return math.isfinite(value)
    except TypeError:
        return False


@dataclass
class HatParameters:
    """A controller block's own estimates of the plant parameters (SI units).

    Defaults are the plant defaults (paper Table 1 and the SPEC §2 geometry).
    """

    R_T: float = _PLANT.R_T    # motor terminal resistance, ohm
    K_T: float = _PLANT.K_T    # torque constant, N m/A
    K_B: float = _PLANT.K_B    # ball-screw ratio, rad/m
    K_E: float = _PLANT.K_E    # back-e.m.f. constant, V s/rad
    C_f: float = _PLANT.C_f    # motor viscous friction, N m s/rad
    J_A: float = _PLANT.J_A    # rotor + screw inertia, kg m^2
    M_P: float = _PLANT.M_P    # platform mass (incl. a centred payload), kg
    J_P: float = _PLANT.J_P    # platform pitch inertia, kg m^2
    R: float = _PLANT.R        # centroid to platform joint, m
    a: float = _PLANT.a        # base reference point to base joint, m
    h: float = _PLANT.h        # platform centroid height above the base point at X = 0, m

    # A zero here is meaningful: it switches the matching compensation off (C_f = 0: no
    # friction feedforward, ...). The others divide or set the geometry and must be > 0.
    _NON_NEGATIVE = ("K_E", "C_f", "J_A")

    def validate(self) -> None:
        """Raise ValueError naming the first non-finite or impossible estimate."""
        for f in fields(self):
            value = getattr(self, f.name)
            if not _is_finite_number(value):
                raise ValueError(f"hat parameter {f.name} = {value!r} is not a finite number")
            if f.name in self._NON_NEGATIVE:
                if value < 0.0:
                    raise ValueError(f"hat parameter {f.name} = {value} must be >= 0")
            elif value <= 0.0:
                raise ValueError(f"hat parameter {f.name} = {value} must be > 0")

    def scaled(self, factor: float, names=None) -> "HatParameters":
        """A copy with the named estimates (default: all but the geometry R, a, h)
        multiplied by factor, e.g. scaled(1.05) for +5 % errors."""
        if names is None:
            names = ("R_T", "K_T", "K_B", "K_E", "C_f", "J_A", "M_P", "J_P")
        return dataclasses.replace(self, **{n: factor * getattr(self, n) for n in names})

    @property
    def volts_per_newton(self) -> float:
        """R_T/(K_T K_B), V/N: the voltage that makes one actuator push 1 N at stall."""
        return self.R_T / (self.K_T * self.K_B)

    def rest_angles(self) -> tuple[float, float]:
        """alpha1, alpha2 (rad) of the estimated geometry with platform and base at X = Y = 0."""
        return interior_angles(0.0, 0.0, 0.0, 0.0, self.R, self.a, self.h)


class Enable:
    """Switch-on logic of a controller block.

    Args:
        t_on: s, the block is on at every step with t >= t_on (to 1 ns).
        enabled: False keeps the block off whatever the time.
    """

    def __init__(self, *, t_on: float = 0.0, enabled: bool = True):
        if not _is_finite_number(t_on):
            raise ValueError(f"parameter t_on = {t_on!r} must be a finite time in s")
        self.t_on = float(t_on)
        self.enabled = bool(enabled)
        self.on = False

    def step(self, t: float) -> bool:
        """Update for the step at time t (s); True at the step the block switches on.

        `self.on` then tells whether the block's output is live at this step.
        """
        was_on = self.on
        self.on = self.enabled and t >= self.t_on - _T_ON_TOLERANCE
        return self.on and not was_on


class InputGuard:
    """Replaces each non-finite input by the last finite value of the same input.

    Args:
        initial: the values used before an input has been finite once.
    """

    def __init__(self, initial):
        self.last = [float(v) for v in initial]

    def __call__(self, *values: float) -> list[float]:
        last = self.last
        # Every input finite (the usual case): one conversion pass, no per-value test. A
        # non-finite value makes the sum non-finite (an overflowing sum takes the loop too).
        if len(values) == len(last):
            out = list(map(float, values))
            if math.isfinite(sum(out)):
                last[:] = out
                return out
        out = []
        for k, v in enumerate(values):
            v = float(v)
            if math.isfinite(v):
                last[k] = v
            else:
                v = last[k]
            out.append(v)
        return out
