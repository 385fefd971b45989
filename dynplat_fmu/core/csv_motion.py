"""Replay of a recorded base motion (the BaseMotion FMU's CSV mode) through a not-a-knot cubic
spline per degree of freedom."""
from __future__ import annotations

import bisect
import csv
import io
import math
import os
import stat
from pathlib import Path

import numpy as np

from .declare import environment_limit
from .motion import Motion

# The largest CSV file the replay reads, bytes: 32 MiB holds about 1.3 million rows of three numbers
# (an hour at 2.7 ms), which the spline keeps in about 0.5 GB; the environment variable changes it.
CSV_MAX_BYTES, CSV_MAX_BYTES_ENV = 32 * 1024 ** 2, "DYNPLAT_CSV_MAX_BYTES"


def max_bytes() -> int:
    """The largest CSV file CsvMotion reads, bytes: DYNPLAT_CSV_MAX_BYTES, else CSV_MAX_BYTES."""
    return environment_limit(CSV_MAX_BYTES_ENV, CSV_MAX_BYTES, "the largest CSV file, in bytes,")


def _not_a_knot_slopes(dx: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """The first derivatives at the n knots of the not-a-knot cubic spline (n, m).

    dx: the n - 1 knot spacings; slope: the chords' slopes, (n - 1, m). The system is scipy's
    CubicSpline's (continuous second derivative at each inner knot; a continuous third at the
    second and the last-but-one knot). Subtracting each end row from its neighbour, which has the
    same coefficient of the end slope, leaves a tridiagonal system in the inner slopes whose every
    row is diagonally dominant, solved without pivoting by the Thomas algorithm in O(n): a CSV
    replay may hold over a million rows. The end slopes then follow from the end rows.
    """
    n = dx.size + 1
    if n == 2:   # a line, as scipy makes it: both end slopes are the chord's
        return np.vstack([slope, slope])
    if n == 3:   # the parabola through the three points, as scipy makes it
        curvature = (slope[1] - slope[0]) / (dx[0] + dx[1])   # half its second derivative
        return np.vstack([slope[0] - curvature * dx[0], slope[0] + curvature * dx[0],
                          slope[1] + curvature * dx[1]])
    h0, h1, g0, g1 = dx[0], dx[1], dx[-1], dx[-2]   # spacings at the start and (from it) the end
    d, e = h0 + h1, g0 + g1
    # Inner rows i = 1 .. n-2: dx[i] s[i-1] + 2 (dx[i-1] + dx[i]) s[i] + dx[i-1] s[i+1] = rhs[i].
    lower, diagonal, upper = dx[1:].tolist(), (2.0 * (dx[:-1] + dx[1:])).tolist(), dx[:-1].tolist()
    rhs = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    # The first inner row less the start row (h1 s0 + d s1 = b0), the last less the end row; the
    # right sides written out, without the cancellation of subtracting them.
    diagonal[0], diagonal[-1] = d, e
    rhs[0] = (h1 ** 2 * slope[0] + (2.0 * h0 + 3.0 * h1) * h0 * slope[1]) / d
    rhs[-1] = ((3.0 * g1 + 2.0 * g0) * g0 * slope[-2] + g1 ** 2 * slope[-1]) / e
    k = n - 2
    factor = [0.0] * k
    for j in range(1, k):   # forward elimination, shared by all columns
        factor[j] = w = lower[j] / diagonal[j - 1]
        diagonal[j] -= w * upper[j - 1]
    s = np.empty((n, slope.shape[1]))
    for column in range(slope.shape[1]):
        r = rhs[:, column].tolist()
        for j in range(1, k):
            r[j] -= factor[j] * r[j - 1]
        r[k - 1] /= diagonal[k - 1]
        for j in range(k - 2, -1, -1):
            r[j] = (r[j] - upper[j] * r[j + 1]) / diagonal[j]
        s[1:-1, column] = r
    start = ((h0 + 2.0 * d) * h1 * slope[0] + h0 ** 2 * slope[1]) / d   # the end rows' right sides
    end = (g0 ** 2 * slope[-2] + (2.0 * e + g0) * g1 * slope[-1]) / e
    s[0] = (start - d * s[1]) / h1
    s[-1] = (end - e * s[-2]) / g1
    return s


def _not_a_knot_spline(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Piecewise-polynomial coefficients (4, n - 1, m) of the not-a-knot cubic spline through
    the n >= 2 points (x, y), x increasing, y (n, m): on [x[i], x[i+1]] column j is
    sum_k c[k, i, j] (t - x[i])^(3 - k), the layout and the values of scipy's
    CubicSpline(x, y, bc_type="not-a-knot").c. With two points it is the line, with three the
    parabola, and it reproduces any cubic exactly. Numpy only: scipy.interpolate would add scipy
    to the portable BaseMotion FMU (about 30 MB, issue 18).
    """
    dx = np.diff(x)
    slope = np.diff(y, axis=0) / dx[:, None]
    s = _not_a_knot_slopes(dx, slope)
    t = (s[:-1] + s[1:] - 2.0 * slope) / dx[:, None]
    return np.stack([t / dx[:, None], (slope - s[:-1]) / dx[:, None] - t, s[:-1], y[:-1]])


class CsvMotion:
    """Replay of a recorded base motion through a cubic spline per DOF.

    The CSV has a header row with a `time` column (s, strictly increasing) and any of `y`
    (m) and `phi` (rad); the product's own result columns `BaseMotion.y` and
    `BaseMotion.phi` are accepted too, other columns are ignored and a missing DOF is 0.
    Interpolation: the cubic spline with 'not-a-knot' ends (scipy's CubicSpline, in numpy:
    _not_a_knot_spline), which reproduces any cubic exactly and, unlike a natural spline,
    does not force zero acceleration at the ends; velocity and acceleration are its
    derivatives, so all three stay consistent.

    Outside [t_first, t_last] the end position is held with zero velocity and
    acceleration: a co-simulation that runs a little longer than the record keeps a
    finite, motionless base instead of failing or extrapolating a cubic. (Rates jump to
    zero there; record the motion starting and ending at rest to avoid that.)

    The file is read only if it is a regular file of at most `max_bytes()` bytes
    (CSV_MAX_BYTES_ENV, default CSV_MAX_BYTES): a FIFO, a device such as /dev/zero or a
    folder is refused at once instead of blocking or filling the memory.

    Parameters
    ----------
    path : str or Path
        The CSV file, BaseMotion's csv_file (unused when `table` is given).
    table : str, optional
        The CSV's text itself (BaseMotion's csv_table), for a table that travels as a
        parameter value inside an SSP rather than as a file beside it (`dynplat vessel --froude`).

    Raises
    ------
    ValueError
        Naming the parameter, the file and the line, for no file given, a file that cannot be
        read, is not a regular file, is too large or not UTF-8, no `time` column, fewer than
        two rows, a non-numeric or non-finite value, or a time that does not increase. The
        messages never quote the file's content: a path from someone else's SSP must not
        show the user's files.
    """

    COLUMNS = {"y": ("y", "BaseMotion.y"), "phi": ("phi", "BaseMotion.phi")}

    def __init__(self, path: str | Path = "", table: str | None = None):
        self.path = Path(path)
        if table is None and not str(path):
            raise ValueError("base-motion CSV replay (mode 3): neither csv_file nor csv_table is set")
        self._label = f"base-motion csv_file '{self.path}'" if table is None else "base-motion csv_table"
        time, dofs = self._read(self._text() if table is None else table)
        self.start, self.end = float(time[0]), float(time[-1])  # s
        # Per interval (c3, c2, c1, c0) for y then phi: evaluated in plain Python below,
        # ten times faster at one point than a vectorised evaluation.
        c = _not_a_knot_spline(time, np.column_stack(dofs))  # (4, n - 1, 2)
        self._breaks = time.tolist()
        self._coeffs = [tuple(c[:, i, 0].tolist()) + tuple(c[:, i, 1].tolist())
                        for i in range(c.shape[1])]
        end = self.evaluate(self.end)   # the last interval's cubic at its end: the hold is continuous
        self._end_y, self._end_phi = end.y, end.phi

    def _text(self) -> str:
        """The file's text: a regular file within max_bytes(), opened without blocking (a FIFO)."""
        limit = max_bytes()
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        except OSError as e:
            raise ValueError(f"{self._label}: cannot read ({e.strerror})") from None
        try:
            mode = os.fstat(fd).st_mode
            if not stat.S_ISREG(mode):
                kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                        else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket")
                raise ValueError(f"{self._label}: {kind}, not a regular file")
            with os.fdopen(os.dup(fd), "rb") as f:
                data = f.read(limit + 1)   # the size stat gives may grow while it is read
        except OSError as e:
            raise ValueError(f"{self._label}: cannot read ({e.strerror})") from None
        finally:
            os.close(fd)
        if len(data) > limit:
            raise ValueError(f"{self._label}: larger than {limit} bytes, the limit {CSV_MAX_BYTES_ENV} sets "
                             f"(default {CSV_MAX_BYTES})")
        try:
            return data.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            line = data.count(b"\n", 0, e.start) + 1
            raise ValueError(f"{self._label}, line {line}: not UTF-8 text") from None

    def _read(self, text: str):
        reader = csv.reader(io.StringIO(text, newline=""))
        try:
            header = [name.strip() for name in next(reader, [])]
            if not header:
                raise ValueError(f"{self._label} is empty")
            if "time" not in header:
                raise ValueError(f"{self._label}, line 1: no 'time' column in the header")
            columns = {"time": header.index("time")}
            for dof, names in self.COLUMNS.items():
                found = [n for n in names if n in header]
                if found:
                    columns[dof] = header.index(found[0])
            if len(columns) == 1:
                raise ValueError(f"{self._label}, line 1: none of the columns 'y', 'phi' (or 'BaseMotion.y', "
                                 "'BaseMotion.phi') in the header")
            data = {name: [] for name in columns}
            lines = []   # the line of each data row, for the time check
            for row in reader:
                if not any(cell.strip() for cell in row):
                    continue
                line = reader.line_num
                for name, index in columns.items():
                    cell = row[index].strip() if index < len(row) else ""
                    try:
                        value = float(cell)
                    except ValueError:
                        raise ValueError(f"{self._label}, line {line}, column '{header[index]}': "
                                         f"{'empty' if not cell else 'not a number'}") from None
                    if not math.isfinite(value):
                        raise ValueError(f"{self._label}, line {line}, column '{header[index]}': not a finite number")
                    data[name].append(value)
                lines.append(line)
        except csv.Error as e:   # a field over csv's size limit: csv's reason quotes no content
            raise ValueError(f"{self._label}, line {reader.line_num}: not CSV text ({e})") from None
        time = data["time"]
        if len(time) < 2:
            raise ValueError(f"{self._label}: needs at least two data rows")
        for i in range(1, len(time)):
            if not time[i] > time[i - 1]:
                raise ValueError(f"{self._label}, line {lines[i]}: the time does not increase "
                                 f"(from line {lines[i - 1]})")
        zeros = [0.0] * len(time)
        dofs = [data[dof] if dof in data else zeros for dof in self.COLUMNS]
        return np.array(time), dofs

    def evaluate(self, t: float) -> Motion:
        """Base motion at time t; the end values, at rest, outside the record.

        Parameters
        ----------
        t : float
            Time, s.
        """
        if t < self.start:
            return Motion(self._coeffs[0][3], 0.0, 0.0, self._coeffs[0][7], 0.0, 0.0)
        if t > self.end:
            return Motion(self._end_y, 0.0, 0.0, self._end_phi, 0.0, 0.0)
        i = min(bisect.bisect_right(self._breaks, t) - 1, len(self._coeffs) - 1)
        dt = t - self._breaks[i]
        a, b, c, d, ap, bp, cp, dp = self._coeffs[i]
        return Motion(((a * dt + b) * dt + c) * dt + d, (3.0 * a * dt + 2.0 * b) * dt + c,
                      6.0 * a * dt + 2.0 * b,
                      ((ap * dt + bp) * dt + cp) * dt + dp, (3.0 * ap * dt + 2.0 * bp) * dt + cp,
                      6.0 * ap * dt + 2.0 * bp)
