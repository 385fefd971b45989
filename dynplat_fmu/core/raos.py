"""Vessels' heave and pitch RAOs for the irregular sea: the box-shaped hull of Jensen, Mansour &
Olsen (2004) in closed form, with the documented default hull, and a seakeeping code's RAO table."""
from __future__ import annotations

import csv
import io
import math

import numpy as np

from .parameters import PlatformParameters

GRAVITY = PlatformParameters().g   # m/s^2, the plant's: one declaration of g

# The documented default hull of the box model (rao_model 1) and of operability maps: main dimensions of a
# 50 m offshore support vessel, full scale (draft L/12; block coefficient of a full-bodied workboat).
DEFAULT_HULL = {"length": 50.0, "breadth": 12.0, "draft": 4.17, "block_coefficient": 0.65}
HEAD_SEAS = math.pi   # rad: waves from ahead (0 following, pi/2 from starboard)


def box_hull_raos(omega, length: float, breadth: float, draft: float, block_coefficient: float,
                  heading: float = HEAD_SEAS):
    """Heave (m/m) and pitch (rad/m) RAOs of a homogeneously loaded box-shaped hull at zero speed,
    the closed form of Jensen, Mansour & Olsen (2004, Ocean Eng. 31, 61-85), at wave
    frequencies omega (rad/s, deep water) and `heading` (rad, pi head seas), complex in this
    module's convention (response = Im(RAO a exp(i omega t)) for a wave a sin(omega t) at the
    centre of gravity).

    With k = omega^2/g, k_e = |k cos(heading)|, the equivalent breadth B = C_B B_0 and draft T:
    A = 2 sin(k B/2) exp(-k T) (sectional damping), f = sqrt((1 - k T)^2 + (A^2/(k B))^2),
    kappa = exp(-k T) (Smith correction), F = kappa f sin(s)/s and G = kappa f (24/((k_e L)^2 L))
    (sin s - s cos s), s = k_e L/2; the response factor eta = 1/((1 - 2 k T) + i A^2/(k B)) has
    JMO's magnitude 1/sqrt((1 - 2kT)^2 + (A^2/(kB))^2) and the phase of a damped oscillator of
    natural frequency sqrt(g/(2T)). Heave = eta F (in phase with the wave at long periods), pitch
    = +-i eta G (the wave slope: bow up where the wave rises ahead; the sign of -cos(heading)).
    JMO give amplitudes only: the phases here are those of that oscillator, an approximation.

    Parameters
    ----------
    omega : float or array_like
        Wave frequencies, rad/s (deep water).
    length : float
        Hull length L, m.
    breadth : float
        Breadth B_0, m (the equivalent breadth is C_B B_0).
    draft : float
        Draft T, m.
    block_coefficient : float
        C_B, 1.
    heading : float or array_like
        Wave heading, rad (pi head seas, 0 following); an array gives one per frequency (a
        short-crested sea).

    Returns
    -------
    heave, pitch : ndarray of complex
        The heave RAO (m/m) and the pitch RAO (rad/m) at each frequency.
    """
    omega = np.asarray(omega, dtype=float)
    k = np.maximum(omega ** 2 / GRAVITY, 1e-12)
    # an array of headings (one per frequency: a short-crested sea) or one heading for all
    direction = -np.cos(heading) if np.ndim(heading) else -math.cos(heading)
    k_e = np.maximum(np.abs(k * direction), 1e-12)
    b = block_coefficient * breadth
    a = 2.0 * np.sin(0.5 * k * b) * np.exp(-k * draft)
    damping = a ** 2 / (k * b)
    f = np.sqrt((1.0 - k * draft) ** 2 + damping ** 2)
    kappa = np.exp(-k * draft)
    s = 0.5 * k_e * length
    heave_force = kappa * f * np.sin(s) / s
    pitch_moment = kappa * f * 24.0 / ((k_e * length) ** 2 * length) * (np.sin(s) - s * np.cos(s))
    eta = 1.0 / ((1.0 - 2.0 * k * draft) + 1j * damping)
    return eta * heave_force, 1j * np.copysign(1.0, direction) * eta * pitch_moment


class RaoTable:
    """Heave and pitch RAOs from a seakeeping code's table (CSV text), at a stated reference point.

    Columns (a header row; '#' lines are comments, say where the table comes from and its
    reference point): `period [s]` or `frequency [rad/s]`, `heading [deg]` (180 head seas, 0
    following, 90 from starboard), `heave amplitude [m/m]`, `heave phase [deg]`, `pitch amplitude
    [deg/m]` or `[rad/m]`, `pitch phase [deg]`. Heave is positive up, pitch positive bow up; a
    phase is the lead of the response over the wave elevation at the reference point (eta = a
    cos(omega t) gives a |RAO| cos(omega t + phase)): long head waves give heave phase 0 and pitch
    phase +90 deg (the wave slope). A table in a lag convention needs its phases negated.

    Between tabulated frequencies the complex RAO is interpolated linearly; below the lowest
    the lowest's value is held, above the highest the RAO is 0 (short waves). A heading must be
    tabulated.

    Parameters
    ----------
    text : str
        The table's CSV text.
    label : str
        How error messages name the table (its file, say).
    """

    COLUMNS = ("heading", "heave amplitude", "heave phase", "pitch amplitude", "pitch phase")

    def __init__(self, text: str, label: str = "RAO table"):
        self.label = label
        rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")]
        if len(rows) < 2:
            raise ValueError(f"{label}: a header row and at least one row of RAOs are needed")
        header = [h.strip().lower() for h in rows[0]]

        def column(name: str) -> tuple[int, str]:
            found = [(i, h) for i, h in enumerate(header) if h.split("[")[0].strip() == name]
            if not found:
                raise ValueError(f"{label}: no column {name!r} in the header {rows[0]}")
            return found[0]

        try:
            abscissa, unit = column("period")
            period = True
        except ValueError:
            try:
                abscissa, unit = column("frequency")
            except ValueError:
                raise ValueError(f"{label}: no column 'period [s]' or 'frequency [rad/s]' in the header "
                                 f"{rows[0]}") from None
            period = False
        index = {name: column(name) for name in self.COLUMNS}
        pitch_unit = index["pitch amplitude"][1]
        if "deg/m" in pitch_unit:
            pitch_scale = math.radians(1.0)
        elif "rad/m" in pitch_unit:
            pitch_scale = 1.0
        else:
            raise ValueError(f"{label}: give the pitch amplitude's unit, [deg/m] or [rad/m], not {pitch_unit!r}")
        values = []
        for number, row in enumerate(rows[1:], start=2):
            try:
                values.append([float(row[abscissa])] + [float(row[index[n][0]]) for n in self.COLUMNS])
            except (ValueError, IndexError):
                raise ValueError(f"{label}: row {number} {row} is not a row of numbers") from None
        data = np.array(values)
        if not np.isfinite(data).all() or (data[:, 0] <= 0).any():
            raise ValueError(f"{label}: every value must be finite and every period or frequency > 0")
        omega = 2.0 * math.pi / data[:, 0] if period else data[:, 0]
        self.headings: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for heading in np.unique(data[:, 1]):
            rows_of = data[:, 1] == heading
            order = np.argsort(omega[rows_of])
            w = omega[rows_of][order]
            if (np.diff(w) <= 0).any():
                raise ValueError(f"{label}: heading {heading:g} deg has a period twice")
            block = data[rows_of][order]
            heave = block[:, 2] * np.exp(1j * np.radians(block[:, 3]))
            pitch = block[:, 4] * pitch_scale * np.exp(1j * np.radians(block[:, 5]))
            self.headings[math.radians(float(heading))] = (w, heave, pitch)

    def raos(self, omega, heading=HEAD_SEAS):
        """(heave m/m, pitch rad/m) complex RAOs at omega.

        A table whose headings lie within [0, 180] deg is taken as that of a hull symmetric about
        its centreline (heave and pitch at 360 deg - beta equal those at beta); one with more
        headings is interpolated around the circle.

        Parameters
        ----------
        omega : float or array_like
            Wave angular frequencies, rad/s.
        heading : float or array_like
            Wave heading beta, rad: one, which must be tabulated, or an array of one per frequency
            (a short-crested sea), interpolated linearly in heading between the tabulated ones.
        """
        omega = np.asarray(omega, dtype=float)
        if np.ndim(heading):
            return self._interpolated(omega, np.asarray(heading, dtype=float))
        match = [h for h in self.headings if abs(h - heading) < 1e-6]
        if not match:
            raise ValueError(f"{self.label}: heading {math.degrees(heading):g} deg is not in the table (its headings: "
                             f"{', '.join(f'{math.degrees(h):g}' for h in self.headings)} deg)")
        w, heave, pitch = self.headings[match[0]]
        return self._in_frequency(omega, w, heave), self._in_frequency(omega, w, pitch)

    @staticmethod
    def _in_frequency(omega, w, values):
        inside = np.interp(omega, w, values.real) + 1j * np.interp(omega, w, values.imag)
        return np.where(omega > w[-1], 0.0, inside)   # below w[0]: np.interp holds the end value

    def _interpolated(self, omega, heading):
        tabulated = np.array(sorted(self.headings))
        beta = np.mod(heading, 2.0 * math.pi)
        if tabulated[-1] <= math.pi + 1e-9:   # one side of a symmetric hull
            beta = np.where(beta > math.pi, 2.0 * math.pi - beta, beta)
            outside = (beta < tabulated[0] - 1e-9) | (beta > tabulated[-1] + 1e-9)
            if outside.any():
                raise ValueError(f"{self.label}: a spread sea needs headings from {math.degrees(beta.min()):.3g} to "
                                 f"{math.degrees(beta.max()):.3g} deg, the table has {math.degrees(tabulated[0]):g} "
                                 f"to {math.degrees(tabulated[-1]):g} deg")
            beta = np.clip(beta, tabulated[0], tabulated[-1])
            nodes = tabulated
        else:   # around the circle: the first heading again after the last
            nodes = np.append(tabulated, tabulated[0] + 2.0 * math.pi)
            beta = np.where(beta < tabulated[0], beta + 2.0 * math.pi, beta)
        upper = np.clip(np.searchsorted(nodes, beta, side="right"), 1, len(nodes) - 1)
        lower = upper - 1
        share = np.where(nodes[upper] > nodes[lower], (beta - nodes[lower]) / (nodes[upper] - nodes[lower]), 0.0)
        # every tabulated heading's RAOs at every frequency (rows in `tabulated` order), then per
        # frequency the two rows beside its direction
        rows = [self.headings[float(h)] for h in tabulated]
        heave = np.array([self._in_frequency(omega, w, values) for w, values, _ in rows])
        pitch = np.array([self._in_frequency(omega, w, values) for w, _, values in rows])
        below, above, k = lower % len(tabulated), upper % len(tabulated), np.arange(len(omega))
        return ((1 - share) * heave[below, k] + share * heave[above, k],
                (1 - share) * pitch[below, k] + share * pitch[above, k])


RAO_MODELS = {0: "generic", 1: "box hull (Jensen, Mansour & Olsen 2004)", 2: "RAO table"}
