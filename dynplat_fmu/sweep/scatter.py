"""The workability of a wave scatter diagram on an operability map (operability.py): the diagram
(CSV, with the spectrum its Tz are meant with), the spectrum's Tp/Tz, and the conservative lookup
of each class in the map; module docstring of operability.py, "Workability"."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..core.sea import jonswap_spectrum
from .cells import _grid_of

if TYPE_CHECKING:   # pandas is imported by an operability run only
    import pandas as pd

SCATTER = "iacs_rec34_north_atlantic.csv"    # package data: see its header for the source and status


@dataclass
class Scatter:
    """A wave scatter diagram: occurrences[i, j] of Hs class centre hs[i] (m) and Tz class
    centre tz[j] (s); `source` its comment lines; `spectrum` the spectrum its Tz are meant with
    and `gamma` its JONSWAP peak enhancement (1: Pierson-Moskowitz).

    Parameters
    ----------
    hs : ndarray
        The Hs class centres, m, increasing.
    tz : ndarray
        The Tz class centres, s.
    occurrences : ndarray
        occurrences[i, j] of the class (hs[i], tz[j]), any scale (only their shares count).
    source : list of str
        The CSV's comment lines.
    spectrum : str
        The comment line naming the spectrum its Tz are meant with.
    gamma : float
        That spectrum's JONSWAP peak enhancement, 1 (1: Pierson-Moskowitz).
    """
    hs: np.ndarray
    tz: np.ndarray
    occurrences: np.ndarray
    source: list[str]
    spectrum: str
    gamma: float


SPECTRUM = re.compile(r"^spectrum:\s*(pierson-moskowitz|pm|jonswap(?:\s+gamma)?\s+([0-9.]+))\b", re.IGNORECASE)


def _spectrum(source: list[str], label: str) -> tuple[str, float]:
    """(the line, gamma) of the comment line "spectrum: Pierson-Moskowitz" or "spectrum: JONSWAP
    gamma 3.3" (a table's Tz <-> Tp conversion); ValueError without one."""
    for line in source:
        match = SPECTRUM.match(line)
        if match:
            gamma = 1.0 if match.group(2) is None else float(match.group(2))
            if not gamma >= 1.0:
                raise ValueError(f"{label}: the spectrum's gamma must be >= 1, not {gamma:g}")
            return line, gamma
    raise ValueError(f"{label}: no comment line '# spectrum: Pierson-Moskowitz' or '# spectrum: JONSWAP gamma "
                     "<value>' says which spectrum its Tz are meant with")


def read_scatter(path: str | Path | None = None) -> Scatter:
    """A scatter diagram CSV (format in the shipped file's header); None: the shipped one.

    Parameters
    ----------
    path : str or Path, optional
        The CSV file; None: the shipped IACS Rec. 34 North Atlantic diagram.

    Raises
    ------
    ValueError
        For a missing file, a table that is not a scatter diagram or no spectrum line.
    """
    if path is None:
        text = resources.files(__package__).joinpath(SCATTER).read_text()
    else:
        if not Path(path).is_file():
            raise ValueError(f"no such scatter diagram: {path}")
        text = Path(path).read_text()
    lines = text.splitlines()
    source = [line.lstrip("# ").rstrip() for line in lines if line.startswith("#")]
    rows = [line.split(",") for line in lines if line.strip() and not line.startswith("#")]
    try:
        tz = np.array([float(v) for v in rows[0][1:]])
        hs = np.array([float(r[0]) for r in rows[1:]])
        occurrences = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    except (ValueError, IndexError):
        raise ValueError(f"{path or SCATTER}: not a scatter diagram (a header Hs\\Tz,<Tz...> and rows "
                         "<Hs>,<occurrences...>)") from None
    if occurrences.shape != (len(hs), len(tz)) or (occurrences < 0).any() or not occurrences.sum() > 0:
        raise ValueError(f"{path or SCATTER}: every row needs one occurrence >= 0 per Tz, and some > 0")
    if len(hs) < 2 or (np.diff(hs) <= 0).any():
        raise ValueError(f"{path or SCATTER}: the Hs class centres must increase, two at least (their spacing "
                         "gives the classes' bounds)")
    spectrum, gamma = _spectrum(source, str(path or SCATTER))
    return Scatter(hs, tz, occurrences, source, spectrum, gamma)


def tp_per_tz(gamma: float) -> float:
    """Tp / Tz of the JONSWAP spectrum with peak enhancement `gamma` (Tz = 2 pi sqrt(m0/m2)),
    gamma 1 for Pierson-Moskowitz.

    Parameters
    ----------
    gamma : float
        The JONSWAP peak enhancement (>= 1).

    Returns
    -------
    float
        Tp / Tz, 1.
    """
    cut = 40.0   # omega / omega_p; beyond it S = S(cut) (cut / omega)^5 to 1e-6, integrated in closed form
    omega = np.linspace(0.05, cut, 400_001)   # rad/s for Tp = 2 pi s (omega_p = 1)
    s = jonswap_spectrum(omega, 1.0, 2.0 * math.pi, gamma)
    m0 = np.trapezoid(s, omega) + s[-1] * cut / 4
    m2 = np.trapezoid(omega ** 2 * s, omega) + s[-1] * cut / 2 * cut ** 2
    return 2.0 * math.pi / (2.0 * math.pi * math.sqrt(m0 / m2))


@dataclass
class Workability:
    """A scatter diagram's workability on an operability map.

    Parameters
    ----------
    tp_per_tz : float
        Tp / Tz of the scatter diagram's spectrum, by which its classes were placed on the map, 1.
    """
    percent: float          # probability of the operable sea states, %
    outside_percent: float  # probability of the sea states beyond the map (counted not workable), %
    tp_per_tz: float


def upper_bounds(centres: np.ndarray) -> np.ndarray:
    """The classes' upper bounds: midway to the next centre, the last one as far above as the one
    before it lies below.

    Parameters
    ----------
    centres : ndarray
        The class centres, increasing, two at least.
    """
    centres = np.asarray(centres, float)
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.append(mid, centres[-1] + (centres[-1] - mid[-1]))


def workability(cells: pd.DataFrame, scatter: Scatter) -> Workability:
    """The scatter diagram's workability on the cell table's operable map, for any grid: a class
    (Hs, Tz) is judged at Tp = (Tp/Tz) Tz of the table's own spectrum, in the map's first Hs row
    at or above the class's upper Hs bound (the response grows with Hs), where both map Tp
    columns that bracket its Tp (one where it falls on a column) must be operable (the response is
    not monotone in Tp: the unfavourable side of the two). A class above the map's largest Hs or
    with its Tp outside the map's Tp range is not workable and counted as outside the map.

    Parameters
    ----------
    cells : pandas.DataFrame
        The cell table (cells.cell_table), with its `operable` column.
    scatter : Scatter
        The scatter diagram.
    """
    hs, tp, operable = _grid_of(cells, "operable")
    ratio = tp_per_tz(scatter.gamma)
    upper = upper_bounds(scatter.hs)
    total = scatter.occurrences.sum()
    workable = outside = 0.0
    eps = 1e-9
    for i, bound in enumerate(upper):
        rows = np.flatnonzero(hs >= bound - eps)
        for j, tz in enumerate(scatter.tz):
            p = scatter.occurrences[i, j]
            if p == 0:
                continue
            t = ratio * tz
            if not rows.size or not tp[0] - eps <= t <= tp[-1] + eps:
                outside += p
                continue
            below, above = np.flatnonzero(tp <= t + eps)[-1], np.flatnonzero(tp >= t - eps)[0]
            if operable[rows[0], below] == 1 and operable[rows[0], above] == 1:
                workable += p
    return Workability(100 * workable / total, 100 * outside / total, ratio)
