"""Ship-deck motion at the base reference point O: the `Motion` every base-motion source returns,
and the sine sources.

Base motion is the heave ``y`` (m, positive up) and pitch ``phi`` (rad, positive raises the
+x / actuator-2 end of the base) of the ship deck at O. Every source returns a `Motion`
``(y, y_dot, y_ddot, phi, phi_dot, phi_ddot)`` whose entries are exact time derivatives of
each other, because the platform plant integrates them as one kinematic state.

The sources behind the BaseMotion FMU (all deep-copyable plain data; `VesselAdapter` is the only
stateful one), one module each:
  SineMotion     one sine per DOF (the paper's 6 rad/s test motion by default)       here
  SumOfSines     several sines per DOF, also from a compact string                   here
  IrregularSea   JONSWAP sea through heave/pitch RAOs, Froude-scaled to the rig      core/sea.py
  CsvMotion      replay of a recorded time series through a cubic spline              core/csv_motion.py
  VesselAdapter  a vendor vessel simulator's CG motion (NED, possibly 10 Hz, no       core/vessel_adapter.py
                 accelerations) turned into smooth, consistent base-point motion
SumOfSines and IrregularSea share one sine bank (`SineBank`).
"""
from __future__ import annotations

import math
from typing import Iterable, NamedTuple, Sequence

import numpy as np


class Motion(NamedTuple):
    """Base motion at one instant (m, m/s, m/s^2, rad, rad/s, rad/s^2)."""
    y: float
    y_dot: float
    y_ddot: float
    phi: float
    phi_dot: float
    phi_ddot: float


class SineMotion:
    """y = A_y sin(w_y t + p_y), phi = A_phi sin(w_phi t + p_phi).

    Parameters
    ----------
    heave_amplitude : float
        A_y in m (default 10 mm, this product's choice for the paper runs).
    heave_omega : float
        w_y in rad/s (default 6 rad/s, the paper's frequency).
    heave_phase : float
        p_y in rad.
    pitch_amplitude : float
        A_phi in rad (default 2 deg).
    pitch_omega : float
        w_phi in rad/s.
    pitch_phase : float
        p_phi in rad.
    """

    def __init__(self, *, heave_amplitude: float = 0.010, heave_omega: float = 6.0,
                 heave_phase: float = 0.0, pitch_amplitude: float = math.radians(2.0),
                 pitch_omega: float = 6.0, pitch_phase: float = 0.0):
        self.heave_amplitude = float(heave_amplitude)
        self.heave_omega = float(heave_omega)
        self.heave_phase = float(heave_phase)
        self.pitch_amplitude = float(pitch_amplitude)
        self.pitch_omega = float(pitch_omega)
        self.pitch_phase = float(pitch_phase)

    def evaluate(self, t: float) -> Motion:
        """Base motion at time t.

        Parameters
        ----------
        t : float
            Time, s.
        """
        a, w = self.heave_amplitude, self.heave_omega
        s, c = math.sin(w * t + self.heave_phase), math.cos(w * t + self.heave_phase)
        b, v = self.pitch_amplitude, self.pitch_omega
        sp, cp = math.sin(v * t + self.pitch_phase), math.cos(v * t + self.pitch_phase)
        return Motion(a * s, a * w * c, -a * w * w * s, b * sp, b * v * cp, -b * v * v * sp)


class SineBank:
    """y(t) = Im sum_k Y_k exp(i w_k t) and likewise phi, vectorised over the components.

    Writing each sine as Re(Y) sin(wt) + Im(Y) cos(wt) turns all six outputs into one
    (6 x 2n) matrix times [sin(w t); cos(w t)]: two ufuncs and one product per call.

    Parameters
    ----------
    omega : array_like
        The components' angular frequencies w_k, rad/s.
    heave : array_like
        The heave components' complex amplitudes Y_k, m.
    pitch : array_like
        The pitch components' complex amplitudes, rad.
    """

    def __init__(self, omega, heave, pitch):
        self.omega = np.asarray(omega, dtype=float)
        rows = []
        for amplitude in (np.asarray(heave, dtype=complex), np.asarray(pitch, dtype=complex)):
            re, im, w = amplitude.real, amplitude.imag, self.omega
            rows += [np.concatenate((re, im)),
                     np.concatenate((-w * im, w * re)),
                     np.concatenate((-w * w * re, -w * w * im))]
        self._matrix = np.array(rows).reshape(6, 2 * self.omega.size)

    def evaluate(self, t: float) -> Motion:
        """Base motion at time t: the sum of the components and its derivatives.

        Parameters
        ----------
        t : float
            Time, s.
        """
        arg = self.omega * t
        return Motion(*(self._matrix @ np.concatenate((np.sin(arg), np.cos(arg)))).tolist())


Component = tuple[float, float, float]  # amplitude (m or rad), omega (rad/s), phase (rad)


def parse_components(text: str, label: str = "components") -> list[Component]:
    """Parse ``"A:omega:phase; A:omega:phase"`` (phase optional, default 0) into tuples.

    Parameters
    ----------
    text : str
        The components; units are those of the DOF (m or rad), rad/s and rad. An empty
        string gives no components.
    label : str
        Which parameter the text came from, as the error messages name it.

    Returns
    -------
    list of (float, float, float)
        (amplitude, omega, phase) per component.

    Raises
    ------
    ValueError
        Naming the offending piece.
    """
    components = []
    for index, piece in enumerate(text.split(";"), start=1):
        piece = piece.strip()
        if not piece:
            continue
        fields = [f.strip() for f in piece.split(":")]
        if len(fields) not in (2, 3):
            raise ValueError(f"{label}: piece {index} '{piece}' must be 'amplitude:omega' or "
                             f"'amplitude:omega:phase'")
        values = []
        for name, field in zip(("amplitude", "omega", "phase"), fields):
            try:
                value = float(field)
            except ValueError:
                raise ValueError(f"{label}: piece {index} '{piece}': {name} '{field}' "
                                 f"is not a number") from None
            if not math.isfinite(value):
                raise ValueError(f"{label}: piece {index} '{piece}': {name} must be finite")
            values.append(value)
        if values[1] < 0.0:
            raise ValueError(f"{label}: piece {index} '{piece}': omega must be >= 0 rad/s")
        components.append((values[0], values[1], values[2] if len(values) == 3 else 0.0))
    return components


def _as_components(spec: str | Iterable[Sequence[float]], label: str) -> list[Component]:
    if isinstance(spec, str):
        return parse_components(spec, label)
    components = []
    for item in spec:
        amplitude, omega, *phase = (float(v) for v in item)
        components.append((amplitude, omega, phase[0] if phase else 0.0))
    return components


class SumOfSines:
    """y = sum A_k sin(w_k t + p_k) over heave components, phi likewise over pitch ones.

    Parameters
    ----------
    heave : str or iterable of sequence of float
        Components (amplitude m, omega rad/s[, phase rad]) or a string for
        `parse_components`.
    pitch : str or iterable of sequence of float
        The same with amplitudes in rad.
    """

    def __init__(self, *, heave: str | Iterable[Sequence[float]] = (),
                 pitch: str | Iterable[Sequence[float]] = ()):
        self.heave = _as_components(heave, "heave components")
        self.pitch = _as_components(pitch, "pitch components")
        omega = [w for _, w, _ in self.heave] + [w for _, w, _ in self.pitch]
        heave_amp = [a * np.exp(1j * p) for a, _, p in self.heave] + [0.0] * len(self.pitch)
        pitch_amp = [0.0] * len(self.heave) + [a * np.exp(1j * p) for a, _, p in self.pitch]
        self._bank = SineBank(omega, heave_amp, pitch_amp)

    def evaluate(self, t: float) -> Motion:
        """Base motion at time t.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self._bank.evaluate(t)
