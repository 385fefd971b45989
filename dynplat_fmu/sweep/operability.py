"""Operability of the sea scenario over full-scale Hs x Tp: a sweep preset, the per-cell table,
heatmaps, and the workability of a wave scatter diagram.

The preset runs BaseMotion's irregular sea (JONSWAP, mode 2) with both output targets off
(heave_significant_amplitude = pitch_rms = 0), so the base motion grows with Hs through the RAOs
and the Froude scale; Hs and Tp are full scale. A cell is operable when every seed ran and the
maximum over its seeds of the residual heave RMS, of the residual pitch RMS (when limited) and
of the stroke-alarm share are within the limits. A cell's RMS is the quadratic mean over seeds.

Workability: each scatter-diagram cell (Hs, Tz) is looked up at Tp = (Tp/Tz) Tz, the ratio of
the JONSWAP spectrum with the scenario's gamma (from its moments, Tz = 2 pi sqrt(m0/m2)), in the
map cell of the smallest map Hs >= Hs (conservative) and the nearest map Tp; sea states beyond
the map's largest Hs or more than half a Tp spacing outside its Tp range count as not workable
(reported as outside the map). Workability = the probability of the operable cells.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..core.base_motion import jonswap_spectrum
from ..fmi.registry import slave_class
from ..ssp.model import System
from .cases import grid
from .store import OK, STATUS

if TYPE_CHECKING:   # pandas is imported by an operability run only, not at the command line's start-up
    import pandas as pd

HS, TP, SEED = "BaseMotion.Hs", "BaseMotion.Tp", "BaseMotion.seed"
PRESET = {"BaseMotion.mode": 2, "BaseMotion.heave_significant_amplitude": 0.0, "BaseMotion.pitch_rms": 0.0}
SCATTER = "iacs_rec34_north_atlantic.csv"    # package data: see its header for the source and status
# Prefixes of the sweep table's metric columns (metrics.generic's names, "<name> [<unit>]").
HEAVE, PITCH = "residual heave RMS [", "residual pitch RMS ["
ALARM, HEAVE_ATT, PITCH_ATT = "stroke alarm (", "heave RMS attenuation", "pitch RMS attenuation"


def cases(hs: list[float], tp: list[float], seeds: list[int]) -> list[dict]:
    """The preset's cases: every Hs x Tp x seed (full-scale m and s) with PRESET."""
    return [{**PRESET, **case} for case in grid({HS: hs, TP: tp}, seeds)]


def sea_parameter(system: System, overrides: dict, name: str) -> float:
    """BaseMotion's `name`: an override, else the system's binding, else the FMU's default."""
    if f"BaseMotion.{name}" in overrides:
        return float(overrides[f"BaseMotion.{name}"])
    bound = {p.name: p.value for c in system.components if c.name == "BaseMotion" for p in c.parameters}
    if name in bound:
        return float(bound[name])
    return float(next(p.start for p in slave_class("BaseMotion").ports() if p.name == name))


@dataclass
class Limits:
    """Residual heave RMS (mm at rig scale), residual pitch RMS (deg, None: not limited) and
    stroke-alarm share (%) a cell may reach; `froude_scale` converts heave to full scale."""
    heave_rms: float
    pitch_rms: float | None
    alarm_share: float
    froude_scale: float

    @classmethod
    def given(cls, heave_rms: float, pitch_rms: float | None, alarm_share: float, froude_scale: float,
              scale: str = "rig") -> "Limits":
        """From a heave limit given at `scale` "rig" (mm) or "full" (mm at full scale: / lambda)."""
        if scale not in ("rig", "full"):
            raise ValueError(f"the limits' scale is rig or full, not {scale!r}")
        for value, what in ((heave_rms, "heave RMS"), (pitch_rms, "pitch RMS"), (alarm_share, "alarm share")):
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"the {what} limit must be a finite number >= 0, not {value!r}")
        return cls(heave_rms / froude_scale if scale == "full" else heave_rms, pitch_rms, alarm_share, froude_scale)

    def lines(self) -> list[str]:
        pitch = f"<= {self.pitch_rms:g} deg" if self.pitch_rms is not None else "not limited"
        return [f"residual heave RMS <= {self.heave_rms:.4g} mm at rig scale "
                f"({self.heave_rms * self.froude_scale / 1e3:.4g} m full scale, Froude scale 1:{self.froude_scale:g})",
                f"residual pitch RMS {pitch} (angles are the same at both scales)",
                f"stroke-alarm share <= {self.alarm_share:g} % of the run",
                "over every seed of a cell (its maximum); a cell with a failed case is not operable"]


def _column(frame: pd.DataFrame, prefix: str) -> str:
    found = [c for c in frame.columns if str(c).startswith(prefix)]
    if not found:
        raise ValueError(f"the sweep table has no column {prefix}...")
    return found[0]


def cell_table(frame: pd.DataFrame, limits: Limits) -> pd.DataFrame:
    """One row per (Hs, Tp) of a sweep table: seeds, failed, quadratic-mean and maximum residual
    RMS (mm, deg), maximum and mean stroke-alarm share (%), mean attenuations (%), operable."""
    out = []
    for (hs, tp), group in frame.groupby([HS, TP], sort=True):
        ran = group[group[STATUS] == OK]
        row = {HS: hs, TP: tp, "seeds": len(group), "failed": int((group[STATUS] != OK).sum())}
        for label, prefix in (("heave", HEAVE), ("pitch", PITCH)):
            values = ran[_column(frame, prefix)].to_numpy(float) if len(ran) else np.array([math.nan])
            row[f"{label} RMS [{'mm' if label == 'heave' else 'deg'}]"] = float(np.sqrt(np.mean(values ** 2)))
            row[f"{label} RMS max over seeds [{'mm' if label == 'heave' else 'deg'}]"] = float(np.max(values))
        alarm = ran[_column(frame, ALARM)].to_numpy(float) if len(ran) else np.array([math.nan])
        row["stroke alarm max [%]"], row["stroke alarm mean [%]"] = float(np.max(alarm)), float(np.mean(alarm))
        for label, prefix in (("heave", HEAVE_ATT), ("pitch", PITCH_ATT)):
            row[f"{label} attenuation [%]"] = float(ran[_column(frame, prefix)].mean()) if len(ran) else math.nan
        row["operable"] = bool(row["failed"] == 0 and row["heave RMS max over seeds [mm]"] <= limits.heave_rms
                               and (limits.pitch_rms is None
                                    or row["pitch RMS max over seeds [deg]"] <= limits.pitch_rms)
                               and row["stroke alarm max [%]"] <= limits.alarm_share)
        out.append(row)
    import pandas as pd   # heavy: see the TYPE_CHECKING import
    return pd.DataFrame(out)


PANELS = (("heave RMS [mm]", "residual heave RMS, mm"), ("heave RMS max over seeds [mm]", "max over seeds, mm"),
          ("heave attenuation [%]", "heave RMS attenuation, %"), ("stroke alarm max [%]", "stroke-alarm share (max), %"),
          ("pitch RMS [deg]", "residual pitch RMS, deg"), ("pitch RMS max over seeds [deg]", "max over seeds, deg"),
          ("pitch attenuation [%]", "pitch RMS attenuation, %"), ("operable", "operable (1) within the limits"))


def _grid_of(cells: pd.DataFrame, column: str):
    hs, tp = np.unique(cells[HS]), np.unique(cells[TP])
    values = np.full((len(hs), len(tp)), np.nan)
    for _, row in cells.iterrows():
        values[np.searchsorted(hs, row[HS]), np.searchsorted(tp, row[TP])] = float(row[column])
    return hs, tp, values


def heatmaps(cells: pd.DataFrame, limits: Limits, path: str | Path) -> Path:
    """The PNG of the cell table's maps over Tp (x) and Hs (y), full scale, the operability
    boundary (where the limits are reached) drawn on each; the limits in the title."""
    from matplotlib.figure import Figure   # heavy: imported by a drawing only
    figure = Figure(figsize=(16, 7.5), layout="constrained")
    axes = figure.subplots(2, 4)
    hs, tp, operable = _grid_of(cells, "operable")
    for ax, (column, title) in zip(axes.flat, PANELS):
        _, _, values = _grid_of(cells, column)
        mesh = ax.pcolormesh(tp, hs, values, shading="nearest", cmap="RdYlGn" if column == "operable" else "viridis")
        figure.colorbar(mesh, ax=ax)
        if len(hs) > 1 and len(tp) > 1 and 0 < np.nansum(operable) < operable.size:
            ax.contour(tp, hs, operable, levels=[0.5], colors="k", linewidths=2, linestyles="--")
        ax.set_title(title)
        ax.set_xlabel("Tp full scale, s")
        ax.set_ylabel("Hs full scale, m")
    heave, pitch, alarm = limits.lines()[:3]
    figure.suptitle(f"Operability (dashed: the limit contour). Limits: {heave};\n{pitch}; {alarm}", fontsize=10)
    figure.savefig(path, dpi=80)
    return Path(path)


@dataclass
class Scatter:
    """A wave scatter diagram: occurrences[i, j] of Hs class centre hs[i] (m) and Tz class
    centre tz[j] (s); `source` its comment lines."""
    hs: np.ndarray
    tz: np.ndarray
    occurrences: np.ndarray
    source: list[str]


def read_scatter(path: str | Path | None = None) -> Scatter:
    """A scatter diagram CSV (format in the shipped file's header); None: the shipped one."""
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
    return Scatter(hs, tz, occurrences, source)


def tp_per_tz(gamma: float) -> float:
    """Tp / Tz of the JONSWAP spectrum with peak enhancement `gamma` (Tz = 2 pi sqrt(m0/m2))."""
    omega = np.linspace(0.05, 40.0, 400_001)   # rad/s for Tp = 2 pi s (omega_p = 1): m2's tail ~ omega^-3
    s = jonswap_spectrum(omega, 1.0, 2.0 * math.pi, gamma)
    m0, m2 = np.trapezoid(s, omega), np.trapezoid(omega ** 2 * s, omega)
    tp, tz = 2.0 * math.pi, 2.0 * math.pi * math.sqrt(m0 / m2)
    return tp / tz


@dataclass
class Workability:
    percent: float          # probability of the operable sea states, %
    outside_percent: float  # probability of the sea states beyond the map (counted not workable), %
    tp_per_tz: float


def workability(cells: pd.DataFrame, scatter: Scatter, gamma: float) -> Workability:
    """The scatter diagram's workability on the cell table's operable map (module docstring)."""
    hs, tp, operable = _grid_of(cells, "operable")
    ratio = tp_per_tz(gamma)
    half = (np.diff(tp).min() / 2) if len(tp) > 1 else 0.5 * tp[0]
    total = scatter.occurrences.sum()
    workable = outside = 0.0
    for i, h in enumerate(scatter.hs):
        for j, tz in enumerate(scatter.tz):
            p = scatter.occurrences[i, j]
            if p == 0:
                continue
            t = ratio * tz
            row = np.searchsorted(hs, h - 1e-9)
            if row == len(hs) or not tp[0] - half <= t <= tp[-1] + half:
                outside += p
                continue
            if operable[row, np.argmin(np.abs(tp - t))] == 1:
                workable += p
    return Workability(100 * workable / total, 100 * outside / total, ratio)
