"""Weather windows from a hindcast on an operability map: the share of start times from which an
operation of reference period T_R = T_POP + T_C fits in a window where every sea state lies
within the forecast limit OP_WF = alpha OP_LIM (DNV-ST-N001's weather-restricted operations),
per month.

OP_LIM is the map's: at a Tp the largest map Hs up to which every map cell of that Tp column is
operable, on both map columns beside the Tp (the unfavourable one, as the scatter lookup); a sea
state is within the limit when its Hs <= alpha OP_LIM(Tp); a Tp outside the map's range is not.
Each hindcast record stands for the sea from its time for one step (the median spacing); a start
time counts when the hindcast covers its whole T_R without a gap.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .operability import HS, TP
from .scatter import _spectrum, tp_per_tz

if TYPE_CHECKING:   # pandas is imported by an operability run only
    import pandas as pd


@dataclass
class Hindcast:
    """Sea states in time: times (numpy datetime64), Hs (m), Tp (s); `spectrum` says how a Tz
    column was converted (None: the hindcast gave Tp); `direction` whether it had one (unused).

    Parameters
    ----------
    time : ndarray
        The sea states' times, numpy datetime64, increasing.
    hs : ndarray
        Hs, m.
    tp : ndarray
        Tp, s.
    spectrum : str, optional
        How a Tz column was converted to Tp; None: the hindcast gave Tp.
    direction : bool
        Whether the hindcast had a direction column (unused).
    """
    time: np.ndarray
    hs: np.ndarray
    tp: np.ndarray
    spectrum: str | None
    direction: bool


def _name(column: str) -> str:
    return str(column).split("[")[0].strip().lower()


def read_hindcast(path: str | Path) -> Hindcast:
    """A hindcast CSV: '#' comment lines, a header with `time` (ISO 8601), `Hs` (m) and `Tp` or
    `Tz` (s), optionally `direction` (deg), one row per sea state in time order. A Tz column is
    converted with the spectrum of a '# spectrum:' line (Pierson-Moskowitz when there is none).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Raises
    ------
    ValueError
        For a missing file, missing columns, unreadable or out-of-range values, times that do not
        increase.
    """
    import pandas as pd   # heavy: see the TYPE_CHECKING import
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such hindcast: {path}")
    text = path.read_text()
    source = [line.lstrip("# ").rstrip() for line in text.splitlines() if line.startswith("#")]
    try:
        frame = pd.read_csv(path, comment="#")
    except Exception as e:  # noqa: BLE001 - pandas' parse errors: one line
        raise ValueError(f"{path}: not a hindcast CSV ({' '.join(str(e).split())})") from None
    columns = {_name(c): c for c in frame.columns}
    if "time" not in columns or "hs" not in columns or not ({"tp", "tz"} & set(columns)):
        raise ValueError(f"{path}: a hindcast needs the columns time, Hs and Tp or Tz, not {list(frame.columns)}")
    try:
        time = pd.to_datetime(frame[columns["time"]]).to_numpy()
        hs = frame[columns["hs"]].to_numpy(float)
        period = frame[columns["tp" if "tp" in columns else "tz"]].to_numpy(float)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{path}: unreadable times or values ({' '.join(str(e).split())})") from None
    if len(time) < 2 or not np.isfinite(hs).all() or not np.isfinite(period).all() or (hs < 0).any() \
            or (period <= 0).any():
        raise ValueError(f"{path}: at least two rows, with finite Hs >= 0 and periods > 0")
    if (np.diff(time) <= np.timedelta64(0)).any():
        raise ValueError(f"{path}: the times must increase")
    spectrum = None
    if "tp" not in columns:
        try:
            spectrum, gamma = _spectrum(source, str(path))
        except ValueError:
            spectrum, gamma = "spectrum: Pierson-Moskowitz (no '# spectrum:' line: assumed)", 1.0
        period = period * tp_per_tz(gamma)
    return Hindcast(time, hs, period, spectrum, "direction" in columns)


def hs_limits(cells: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(map Tp, OP_LIM per Tp): the largest map Hs up to which the column is operable (0 when its
    first cell is not).

    Parameters
    ----------
    cells : pandas.DataFrame
        The map's cell table (cells.cell_table), with its `operable` column.
    """
    hs = np.unique(cells[HS])
    tp = np.unique(cells[TP])
    limits = np.zeros(len(tp))
    for j, t in enumerate(tp):
        column = cells[cells[TP] == t].set_index(HS)["operable"]
        for h in hs:
            if not bool(column.get(h, False)):
                break
            limits[j] = h
    return tp, limits


def within_limit(hindcast: Hindcast, cells: pd.DataFrame, alpha: float) -> np.ndarray:
    """Per record: Hs <= alpha OP_LIM at its Tp (the lower of the two map columns beside it).

    Parameters
    ----------
    hindcast : Hindcast
        The sea states.
    cells : pandas.DataFrame
        The map's cell table (cells.cell_table), with its `operable` column.
    alpha : float
        The forecast factor, OP_WF = alpha OP_LIM.

    Returns
    -------
    ndarray of bool
        One per hindcast record.
    """
    tp, limits = hs_limits(cells)
    eps = 1e-9
    out = np.zeros(len(hindcast.hs), dtype=bool)
    for i, (h, t) in enumerate(zip(hindcast.hs, hindcast.tp)):
        if not tp[0] - eps <= t <= tp[-1] + eps:
            continue
        below, above = np.flatnonzero(tp <= t + eps)[-1], np.flatnonzero(tp >= t - eps)[0]
        out[i] = h <= alpha * min(limits[below], limits[above]) + eps
    return out


@dataclass
class Windows:
    """Per month (1-12, the months the hindcast has): start times counted and those from which the
    operation fits; the whole hindcast's share.

    Parameters
    ----------
    months : dict of int to (int, int)
        Per month: (start times counted, those from which the operation fits).
    alpha : float
        The forecast factor, OP_WF = alpha OP_LIM.
    """
    months: dict[int, tuple[int, int]]
    reference_period: float   # h
    alpha: float

    def percent(self, month: int | None = None) -> float:
        """The share of start times from which the operation fits, %; NaN when none were counted.

        Parameters
        ----------
        month : int, optional
            The month, 1-12; None for the whole hindcast.
        """
        counted, fits = (self.months[month] if month is not None else
                         tuple(map(sum, zip(*self.months.values()))))
        return 100.0 * fits / counted if counted else math.nan


def weather_windows(hindcast: Hindcast, cells: pd.DataFrame, operation_hours: float, contingency_hours: float,
                    alpha: float) -> Windows:
    """The share of start times (each record's time) from which every sea state of the next T_R =
    operation + contingency hours lies within alpha OP_LIM, per calendar month of the start.

    Parameters
    ----------
    hindcast : Hindcast
        The sea states.
    cells : pandas.DataFrame
        The map's cell table (cells.cell_table), with its `operable` column.
    operation_hours : float
        T_POP, h full scale (> 0).
    contingency_hours : float
        T_C, h full scale (>= 0).
    alpha : float
        The forecast factor, 0 < alpha <= 1.

    Raises
    ------
    ValueError
        For T_POP, T_C or alpha out of range.
    """
    if not (operation_hours > 0 and contingency_hours >= 0 and 0 < alpha <= 1):
        raise ValueError(f"the operation needs T_POP > 0 h, T_C >= 0 h and 0 < alpha <= 1, not {operation_hours!r}, "
                         f"{contingency_hours!r}, {alpha!r}")
    ok = within_limit(hindcast, cells, alpha)
    hours = (hindcast.time - hindcast.time[0]) / np.timedelta64(1, "h")
    step = float(np.median(np.diff(hours)))
    reference = operation_hours + contingency_hours
    bad = np.concatenate(([0], np.cumsum(~ok)))  # records not within the limit before index i
    # a gap (more than 1.5 steps to the next record) ends the known sea: no window runs across it
    gap = np.concatenate(([0], np.cumsum(np.diff(hours) > 1.5 * step)))
    months: dict[int, list[int]] = {}
    month_of = hindcast.time.astype("datetime64[M]").astype(int) % 12 + 1
    for i, start in enumerate(hours):
        last = int(np.searchsorted(hours, start + reference - 1e-9))   # records in [start, start + T_R)
        # each record stands for one step: the span is known when its records reach its end without a gap
        if hours[last - 1] + step < start + reference - 1e-9 or gap[last - 1] != gap[i]:
            continue
        counted = months.setdefault(int(month_of[i]), [0, 0])
        counted[0] += 1
        counted[1] += int(bad[last] - bad[i] == 0)
    return Windows({m: (c[0], c[1]) for m, c in sorted(months.items())}, reference, alpha)
