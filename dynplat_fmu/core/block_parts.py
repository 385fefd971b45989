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

from .declare import check, estimate_of, flag, is_finite_number, quantity
from .kinematics import interior_angles
from .parameters import PlatformParameters

_PLANT = {f.name: f for f in fields(PlatformParameters)}

# Tolerance on the switch-on time, s: the master's time grid t_k = t_0 + k h is exact only to
# rounding, and t_on = 5 s must switch on at the step whose time prints as 5 s. 1 ns is far
# below any sensible step and far above the rounding of t ~ 1e3 s.
_T_ON_TOLERANCE = 1e-9


def _estimate(name: str, **changes):
    return estimate_of(_PLANT[name], **changes)


def switch_on_time(block: str):
    """The declaration of a block's `t_on` setting (s).

    Parameters
    ----------
    block : str
        The block as its description names it, e.g. "feedforward".
    """
    return quantity(0.0, "s", f"time at which the {block} switches on (outputs are 0 before)")


def switch(block: str):
    """The declaration of a block's `enabled` setting.

    Parameters
    ----------
    block : str
        The block as its description names it, e.g. "feedforward".
    """
    return flag(True, f"false keeps the {block} off")


@dataclass
class HatParameters:
    """A controller block's own estimates of the plant parameters (SI units).

    Each field is the plant parameter's declaration (PlatformParameters) read as an estimate:
    the same default, unit and range. Defaults are the plant defaults (paper Table 1 and the
    SPEC §2 geometry).
    """

    R_T: float = _estimate("R_T")
    K_T: float = _estimate("K_T")
    K_B: float = _estimate("K_B")
    # A zero estimate of K_E or J_A is meaningful: it switches the matching compensation off
    # (as C_f = 0, which the plant allows too: no friction feedforward).
    K_E: float = _estimate("K_E", min_exclusive=False)
    C_f: float = _estimate("C_f")
    J_A: float = _estimate("J_A", min_exclusive=False)
    M_P: float = _estimate("M_P")
    J_P: float = _estimate("J_P")
    R: float = _estimate("R")
    a: float = _estimate("a")
    h: float = _estimate("h")

    def validate(self) -> None:
        """Raise ValueError naming the first non-finite or impossible estimate."""
        check(self, "hat parameter")

    def scaled(self, factor: float, names=None) -> "HatParameters":
        """A copy with the named estimates multiplied by factor, e.g. scaled(1.05) for +5 % errors.

        Parameters
        ----------
        factor : float
            The multiplier, 1.
        names : sequence of str, optional
            The fields to scale; default all but the geometry R, a, h.
        """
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

    Parameters
    ----------
    t_on : float
        s, the block is on at every step with t >= t_on (to 1 ns).
    enabled : bool
        False keeps the block off whatever the time.
    """

    # The fields, which the compiled build's extension type (block_parts.pxd) declares as C fields.
    __slots__ = ('t_on', 'enabled', 'on')

    def __init__(self, *, t_on: float, enabled: bool):
        if not is_finite_number(t_on):
            raise ValueError(f"parameter t_on = {t_on!r} must be a finite time in s")
        self.t_on = float(t_on)
        self.enabled = bool(enabled)
        self.on = False

    def step(self, t: float) -> bool:
        """Update for the step at time t; True at the step the block switches on.

        `self.on` then tells whether the block's output is live at this step.

        Parameters
        ----------
        t : float
            The step's time, s.
        """
        was_on = self.on
        self.on = self.enabled and t >= self.t_on - _T_ON_TOLERANCE
        return self.on and not was_on


class InputGuard:
    """Replaces each non-finite input by the last finite value of the same input.

    Parameters
    ----------
    initial : sequence of float
        The values used before an input has been finite once, one per input.
    """

    # The fields, which the compiled build's extension type (block_parts.pxd) declares as C fields.
    __slots__ = ('last',)

    def __init__(self, initial):
        self.last = [float(v) for v in initial]

    def __call__(self, *values: float) -> list[float]:
        return self.check(values)

    def check(self, values: tuple) -> list[float]:
        """The values, each non-finite one replaced by that input's last finite value, as floats: the
        call without the argument packing, for the blocks' per-step paths (InputGuard.check is a C
        method in the compiled build).

        Parameters
        ----------
        values : tuple of float
            One value per input, in the order of `initial`, in the inputs' units.
        """
        last = self.last
        # Every input finite (the usual case): one summing pass, no per-value test. A
        # non-finite value makes the sum non-finite (an overflowing sum takes the loop too).
        if len(values) == len(last):
            total = 0.0
            for v in values:
                total += v
            if math.isfinite(total):
                out = []
                for v in values:
                    out.append(float(v))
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
