"""The controller output (paper eq. 5-6): V = C_C + C_FFW + C_E, as the amplifier takes it.

V_i = C_C,i + C_FFW,i + C_E,i, saturated at +/-V_max (the amplifier's rail), then optionally
through a DAC of dac_bits bits over +/-V_max with the convention of sensors.py (LSB =
2 V_max / 2**bits, codes -V_max + code * LSB rounded to the nearest, clipped to the end
codes, so 0 V is exact and the top code reads V_max - LSB). The quantiser is the one of
`sensors.Instrumentation.command`. The Platform's rig instrumentation already applies that
DAC to its voltage inputs, so the DAC here is off by default; quantising twice changes
nothing (a converter level maps onto itself).

A non-finite contribution is replaced by its last finite value (controller.InputGuard), so
the amplifier is never commanded NaN.
"""
from __future__ import annotations

from dataclasses import dataclass

from .block_parts import Enable, InputGuard, switch, switch_on_time
from .declare import configured, flag, integer, quantity
from .parameters import PlatformParameters
from .sensors import _quantise

DAC_BITS_RANGE = (1, 32)   # the DAC's resolution, bits: its levels count in a 32-bit integer


@dataclass
class ControlSumSettings:
    """The ControlSum's settings, each declared once (core/declare.py): its FMU's parameter
    ports, in port order."""

    t_on: float = switch_on_time("amplifier")
    enabled: bool = switch("amplifier")
    # The amplifier's rail, by default the plant's.
    V_max: float = quantity(PlatformParameters.V_max, "V", "saturation of the commands", min=0.0, min_exclusive=True)
    dac: bool = flag(False, "quantise the commands with a DAC over +/-V_max")
    dac_bits: int = integer(12, "DAC resolution", bounds=DAC_BITS_RANGE)   # 12: the rig's


class ControlSum:
    """V1, V2 (V) from the controller contributions.

    Parameters
    ----------
    settings : ControlSumSettings or None
        V_max (V, the amplifier's +/-V_max), dac (quantise the saturated command with a
        dac_bits DAC over +/-V_max), dac_bits, t_on (s; V1 = V2 = 0 before it) and enabled
        (False holds the command at 0 V); None: the declared defaults.
    **changes
        Settings fields to replace, e.g. ``dac=True``.
    """

    # The fields, which the compiled build's extension type (control_sum.pxd) declares as C fields.
    __slots__ = ('V_max', 'dac', 'dac_bits', '_dac_lo', '_dac_lsb', '_dac_inv_lsb', '_dac_top', 'enable', '_guard')

    OUTPUTS = ("V1", "V2")

    def __init__(self, settings: ControlSumSettings | None = None, **changes):
        settings = configured(ControlSumSettings, settings, changes)
        dac_bits = settings.dac_bits
        self.V_max = float(settings.V_max)
        self.dac = bool(settings.dac)
        self.dac_bits = dac_bits
        self._dac_lo = -self.V_max
        self._dac_lsb = 2.0 * self.V_max / 2 ** dac_bits
        self._dac_inv_lsb = 1.0 / self._dac_lsb
        self._dac_top = 2 ** dac_bits - 1
        self.enable = Enable(t_on=settings.t_on, enabled=settings.enabled)
        self._guard = InputGuard([0.0] * 6)

    def step(self, t, C_C1=0.0, C_C2=0.0, C_FFW1=0.0, C_FFW2=0.0, C_E1=0.0, C_E2=0.0):
        """(V1, V2) in V for the step at time t: the saturated (and, with a DAC, quantised) sums.

        Parameters
        ----------
        t : float
            The step's time, s.
        C_C1, C_C2 : float
            The feedback controller's contributions to actuators 1 and 2, V.
        C_FFW1, C_FFW2 : float
            The feedforward's contributions, V.
        C_E1, C_E2 : float
            The equilibrium point's contributions, V.
        """
        C_C1, C_C2, C_FFW1, C_FFW2, C_E1, C_E2 = self._guard.check((C_C1, C_C2, C_FFW1, C_FFW2, C_E1, C_E2))
        self.enable.step(t)
        if not self.enable.on:
            return 0.0, 0.0
        V1, V2, V_max = C_C1 + C_FFW1 + C_E1, C_C2 + C_FFW2 + C_E2, self.V_max
        # The saturation written out for both (called every step), then the optional DAC.
        V1 = V_max if V1 > V_max else (-V_max if V1 < -V_max else V1)
        V2 = V_max if V2 > V_max else (-V_max if V2 < -V_max else V2)
        if self.dac:
            lo, lsb, inv_lsb, top = self._dac_lo, self._dac_lsb, self._dac_inv_lsb, self._dac_top
            V1, V2 = _quantise(V1, lo, lsb, inv_lsb, top), _quantise(V2, lo, lsb, inv_lsb, top)
        return V1, V2
