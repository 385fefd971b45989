"""The cells of an operability map: a sweep table's cases pooled per (Hs, Tp), judged against
the criteria, and drawn as heatmaps.

Each cell pools its seeds' spectral moments (operability.record_moments' columns; the module
docstring of operability.py, "Statistics", says how), states per channel the significant
amplitude, the MPM over the exposure and the uncertainty, and the end-stop risk, all at full
scale, and is operable when every seed ran and every limited statistic and the end-stop risk
are within their limits (Criteria).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..core.raos import GRAVITY
from . import statistics as st
from .operability import (ACCELERATIONS, ACTUATORS, ALARM, CHANNELS, GAMMA, HEAVE_ATT, HS, PITCH_ATT, SQUARED, TP,
                          WAVE_BAND, moment_column)
from .store import OK, STATUS

if TYPE_CHECKING:   # pandas is imported by an operability run only, not at the command line's start-up
    import pandas as pd

# The criteria's defaults, stated in every output (docs/sweep.md "Criteria").
EXPOSURE = 3 * 3600.0  # s full scale, the default exposure
TOLERANCE = 0.2        # the largest disagreement of seeds' and halves' sigmas a converged cell shows
# the display unit of each channel at full scale and the factor from SI to it
DISPLAY = {"heave": ("m", 1.0), "pitch": ("deg", math.degrees(1.0)), "heave velocity": ("m/s", 1.0),
           "pitch velocity": ("deg/s", math.degrees(1.0)), "heave acceleration": ("m/s^2", 1.0),
           "pitch acceleration": ("deg/s^2", math.degrees(1.0))}
# The default limits at full scale (m, deg, m/s, deg/s, m/s^2, deg/s^2; None: not limited), stated in every
# output (docs/sweep.md "Criteria"); an operation's own criteria replace them. The motions' are this product's
# choices for a motion-compensated access deck; the heave acceleration's is NORDFORSK (1987)'s RMS criterion
# for heavy manual work, 0.15 g (as tabulated by Faltinsen 1990, Sea Loads on Ships and Offshore Structures).
DEFAULT_LIMITS = {"heave": 0.5, "pitch": 1.0, "heave velocity": 0.5, "pitch velocity": None,
                  "heave acceleration": 0.15 * GRAVITY, "pitch acceleration": None}
END_STOP_RISK = 1.0    # %, the default largest end-stop probability within the exposure
RIG_DISPLAY = {"heave": ("mm", 1e3), "pitch": ("deg", math.degrees(1.0)), "heave velocity": ("mm/s", 1e3),
               "pitch velocity": ("deg/s", math.degrees(1.0)), "heave acceleration": ("m/s^2", 1.0),
               "pitch acceleration": ("deg/s^2", math.degrees(1.0))}


@dataclass
class Criteria:
    """What a cell may reach, at full scale: `limits` {channel: limit or None (not limited)} in
    DISPLAY's units (m, deg, m/s, deg/s, m/s^2, deg/s^2); the motions' statistic ("mpm" over the
    exposure or "significant"), the accelerations' always their RMS in the wave band; the end-stop
    risk (a probability) within the exposure (s, full scale); the tolerance of the convergence
    flag; the Froude scale lambda.

    Parameters
    ----------
    limits : dict of str to float or None
        {channel: limit} at full scale in DISPLAY's units; None: not limited.
    end_stop_risk : float
        The largest end-stop probability within the exposure, 1 (a share, not %).
    exposure : float
        The exposure, s full scale.
    froude_scale : float
        lambda.
    statistic : str
        The motions' statistic, "mpm" or "significant".
    tolerance : float
        The convergence flag's tolerance, a share of the sigmas' mean.
    """
    limits: dict[str, float | None]
    end_stop_risk: float
    exposure: float
    froude_scale: float
    statistic: str = "mpm"
    tolerance: float = TOLERANCE

    @classmethod
    def given(cls, limits: dict[str, float], end_stop_risk_percent: float, exposure_hours: float,
              froude_scale: float, scale: str = "full", statistic: str = "mpm",
              tolerance_percent: float = 100 * TOLERANCE) -> "Criteria":
        """Criteria from limits as a user gives them: a channel not given takes DEFAULT_LIMITS (full
        scale); ValueError for an unknown channel, scale or statistic or a value out of range.

        Parameters
        ----------
        limits : dict of str to float
            Channel -> limit on its residual motion, at `scale`: "full" in DISPLAY's units, "rig" in
            RIG_DISPLAY's units at the rig (converted by Froude); inf for not limited.
        end_stop_risk_percent : float
            The largest accepted probability that either actuator leaves its stroke within the
            exposure, %.
        exposure_hours : float
            The exposure the MPM and the end-stop risk refer to, h at full scale.
        froude_scale : float
            The rig's Froude scale lambda (1:lambda).
        scale : str
            "full" or "rig": the scale `limits` are given at.
        statistic : str
            "mpm" (most probable maximum over the exposure) or "significant" (2 sigma).
        tolerance_percent : float
            The convergence flag's tolerance: how far the seeds' and record halves' sigmas may
            differ, % of their mean.
        """
        if scale not in ("rig", "full"):
            raise ValueError(f"the limits' scale is rig or full, not {scale!r}")
        if statistic not in ("mpm", "significant"):
            raise ValueError(f"the statistic is mpm or significant, not {statistic!r}")
        unknown = sorted(set(limits) - set(CHANNELS))
        if unknown:
            raise ValueError(f"no such channel {unknown[0]!r} (channels: {', '.join(CHANNELS)})")
        for what, value in {**limits, "end-stop risk": end_stop_risk_percent, "exposure": exposure_hours,
                            "tolerance": tolerance_percent}.items():
            if math.isnan(value) or value < 0 or (math.isinf(value) and what not in CHANNELS):
                raise ValueError(f"the {what} limit must be a finite number >= 0, not {value!r}")
        if not exposure_hours > 0:
            raise ValueError(f"the exposure must be > 0 h, not {exposure_hours!r}")
        full = dict(DEFAULT_LIMITS)
        for channel, value in limits.items():
            if scale == "rig":
                value *= DISPLAY[channel][1] / RIG_DISPLAY[channel][1] * froude_scale ** (CHANNELS[channel][3] / 2)
            full[channel] = None if math.isinf(value) else value
        return cls(full, end_stop_risk_percent / 100, exposure_hours * 3600.0, froude_scale, statistic,
                   tolerance_percent / 100)

    def limit(self, channel: str) -> float | None:
        """The full-scale limit on a channel's residual, in DISPLAY's unit; None when not limited.

        Parameters
        ----------
        channel : str
            A key of CHANNELS.
        """
        return self.limits[channel]

    def lines(self) -> list[str]:
        """The criteria as report lines: each channel's limit, the end-stop risk and the statistics."""
        what = (f"MPM over {self.exposure / 3600:g} h full scale" if self.statistic == "mpm"
                else "significant amplitude (2 sigma)")
        out = []
        for channel in CHANNELS:
            unit, _ = DISPLAY[channel]
            value = self.limit(channel)
            statistic = (f"RMS in the wave band (<= {WAVE_BAND:g} omega_p)" if channel in ACCELERATIONS else what)
            source = " (0.15 g, NORDFORSK 1987)" if channel in ACCELERATIONS and value == DEFAULT_LIMITS[channel] \
                else ""
            out.append(f"residual {channel} {statistic} <= {value:.4g} {unit} full scale{source}" if value is not None
                       else f"residual {channel}: not limited")
        out.append(f"end-stop risk (either actuator leaves the stroke within {self.exposure / 3600:g} h full "
                   f"scale) <= {100 * self.end_stop_risk:g} %")
        out.append(f"statistics of the seeds' pooled spectral moments, plus |mean|, Froude scale "
                   f"1:{self.froude_scale:g}; converged: seeds and record halves agree in sigma within "
                   f"{100 * self.tolerance:g} %")
        return out


def _cell_statistics(ran: pd.DataFrame, criteria: Criteria) -> dict:
    """A cell's statistics from its seeds' rows (module docstring)."""
    lam = criteria.froude_scale
    exposure = criteria.exposure / math.sqrt(lam)   # at rig scale
    row, spread = {}, []
    utilisation = 0.0
    for channel, (_, _, unit, power) in CHANNELS.items():
        mean = ran[moment_column(channel, "mean", unit)].to_numpy(float)
        m0 = ran[moment_column(channel, "m0", SQUARED[unit][0])].to_numpy(float)
        m2 = ran[moment_column(channel, "m2", SQUARED[unit][1])].to_numpy(float)
        pooled = st.Moments(float(np.mean(np.abs(mean))), float(np.mean(m0)), float(np.mean(m2)))
        display, factor = DISPLAY[channel]
        scale = factor * lam ** (power / 2)
        significant = (abs(pooled.mean) + st.significant_amplitude(pooled)) * scale
        most_probable = (abs(pooled.mean) + st.mpm(pooled, exposure)) * scale
        row[f"{channel} significant [{display}]"] = significant
        row[f"{channel} MPM [{display}]"] = most_probable
        if channel in ACCELERATIONS:
            row[f"{channel} RMS [{display}]"] = st.rms(pooled) * scale
        sigmas = np.sqrt(np.concatenate((m0, ran[moment_column(channel, "m0 first half", SQUARED[unit][0])].to_numpy(float),
                                         ran[moment_column(channel, "m0 second half", SQUARED[unit][0])].to_numpy(float))))
        disagreement = float((sigmas.max() - sigmas.min()) / np.mean(sigmas)) if np.mean(sigmas) > 0 else 0.0
        row[f"{channel} uncertainty [%]"] = 100 * disagreement
        limit = criteria.limit(channel)
        if limit is not None:
            value = (st.rms(pooled) * scale if channel in ACCELERATIONS
                     else most_probable if criteria.statistic == "mpm" else significant)
            utilisation = max(utilisation, value / limit if limit > 0 else (math.inf if value > 0 else 0.0))
            spread.append(disagreement)
    rates = []
    for k in ACTUATORS:
        m = st.Moments(float(ran[moment_column(f"actuator {k} travel", "mean", "m")].mean()),
                       float(ran[moment_column(f"actuator {k} travel", "m0", "m^2")].mean()),
                       float(ran[moment_column(f"actuator {k} travel", "m2", "m^2/s^2")].mean()))
        rates.append(st.upcrossing_rate(m, float(ran["stroke [m]"].iloc[0])))
    hit = bool((ran[_alarm(ran)].to_numpy(float) > 0).any())
    row["end-stop risk [%]"] = 100.0 if hit else 100 * st.exceedance_probability(rates, exposure)
    row["utilisation"] = utilisation
    row["uncertainty [%]"] = 100 * max(spread, default=0.0)
    row["converged"] = bool(max(spread, default=0.0) <= criteria.tolerance)
    return row


def _alarm(frame: pd.DataFrame) -> str:
    found = [c for c in frame.columns if str(c).startswith(ALARM)]
    if not found:
        raise ValueError(f"the sweep table has no column {ALARM}...")
    return found[0]


def cell_table(frame: pd.DataFrame, criteria: Criteria) -> pd.DataFrame:
    """One row per (Hs, Tp) of a sweep table: seeds, failed, per channel the significant value,
    the MPM (full scale) and the uncertainty, the end-stop risk (%), the utilisation (the
    largest statistic / limit), the uncertainty (%), converged, the mean attenuations (%) and
    operable. ValueError for a table made without the moments (an older release's).

    Parameters
    ----------
    frame : pandas.DataFrame
        The sweep's result table (record_moments' columns among them).
    criteria : Criteria
        What a cell may reach.
    """
    ran = frame[frame[STATUS] == OK]
    needed = [moment_column(channel, "m0", SQUARED[unit][0]) for channel, (_, _, unit, _) in CHANNELS.items()]
    if len(ran) and (any(c not in frame.columns for c in needed) or ran[needed].isna().any().any()):
        raise ValueError("the sweep table has rows without the spectral moments of every channel (made by an older "
                         "release): start a new one")
    out = []
    for (hs, tp), group in frame.groupby([HS, TP], sort=True):
        ran = group[group[STATUS] == OK]
        row = {HS: hs, TP: tp, "seeds": len(group), "failed": int((group[STATUS] != OK).sum())}
        if GAMMA in group:
            row["gamma"] = float(group[GAMMA].iloc[0])
        row["converged"] = False   # a cell where no case ran has nothing to converge
        if len(ran):
            row.update(_cell_statistics(ran, criteria))
            for label, prefix in (("heave", HEAVE_ATT), ("pitch", PITCH_ATT)):
                found = [c for c in frame.columns if str(c).startswith(prefix)]
                row[f"{label} attenuation [%]"] = float(ran[found[0]].mean()) if found else math.nan
        row["operable"] = bool(row["failed"] == 0 and len(ran) and row["utilisation"] <= 1
                               and row["end-stop risk [%]"] <= 100 * criteria.end_stop_risk)
        out.append(row)
    import pandas as pd   # heavy: see the TYPE_CHECKING import
    return pd.DataFrame(out)


PANELS = (("heave MPM [m]", "residual heave MPM, m full scale"), ("pitch MPM [deg]", "residual pitch MPM, deg"),
          ("heave velocity MPM [m/s]", "residual heave velocity MPM, m/s"),
          ("pitch velocity MPM [deg/s]", "residual pitch rate MPM, deg/s"),
          ("heave acceleration RMS [m/s^2]", "residual heave acceleration RMS (wave band), m/s^2"),
          ("pitch acceleration RMS [deg/s^2]", "residual pitch acceleration RMS (wave band), deg/s^2"),
          ("end-stop risk [%]", "end-stop risk within the exposure, %"),
          ("utilisation", "utilisation (statistic / limit)"),
          ("uncertainty [%]", "uncertainty: seeds' and halves' sigmas, %"),
          ("operable", "operable (1) within the limits"))


def _grid_of(cells: pd.DataFrame, column: str):
    hs, tp = np.unique(cells[HS]), np.unique(cells[TP])
    values = np.full((len(hs), len(tp)), np.nan)
    for _, row in cells.iterrows():
        values[np.searchsorted(hs, row[HS]), np.searchsorted(tp, row[TP])] = float(row.get(column, math.nan))
    return hs, tp, values


def heatmaps(cells: pd.DataFrame, caption: list[str], path: str | Path) -> Path:
    """The PNG of the cell table's maps over Tp (x) and Hs (y), full scale, the operability
    boundary (where the limits are reached) drawn on each; `caption` (what the map is: record,
    exposure, spectrum, vessel, criteria) under them.

    Parameters
    ----------
    cells : pandas.DataFrame
        The cell table (cell_table's).
    caption : list of str
        The caption's lines.
    path : str or Path
        The PNG written.
    """
    from matplotlib.figure import Figure   # heavy: imported by a drawing only
    figure = Figure(figsize=(20, 8.5 + 0.17 * len(caption)), layout="constrained")
    axes = figure.subplots(2, 5)
    hs, tp, operable = _grid_of(cells, "operable")
    unconverged = [(row[TP], row[HS]) for _, row in cells.iterrows() if not row.get("converged", True)]
    for ax, (column, title) in zip(axes.flat, PANELS):
        _, _, values = _grid_of(cells, column)
        mesh = ax.pcolormesh(tp, hs, values, shading="nearest", cmap="RdYlGn" if column == "operable" else "viridis")
        figure.colorbar(mesh, ax=ax)
        if len(hs) > 1 and len(tp) > 1 and 0 < np.nansum(operable) < operable.size:
            ax.contour(tp, hs, operable, levels=[0.5], colors="k", linewidths=2, linestyles="--")
        for x, y in unconverged:
            ax.plot(x, y, "x", color="w", markersize=8, markeredgewidth=2)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("Tp full scale, s")
        ax.set_ylabel("Hs full scale, m")
    figure.suptitle("Operability (dashed: the limit contour; x: not converged)", fontsize=11)
    figure.supxlabel("\n".join(caption), fontsize=8, ha="left", x=0.01)
    figure.savefig(path, dpi=80)
    return Path(path)
