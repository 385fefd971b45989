"""`dynplat operability` as a library: the options turned into the sea preset's cases and the
criteria (plan_operability), and the sweep's table turned into the map's products, operability.csv,
operability.png and operability.json (OperabilityMap.write); operability.py and cells.py hold the pieces."""
from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..ssp.model import System
from ..ssp.reader import read_ssp
from .cases import seeds as seed_values, values
from .cells import END_STOP_RISK, EXPOSURE, TOLERANCE, Criteria, cell_table, heatmaps
from .operability import STOP_TIME, cases, gamma_option, sea_line, sea_parameter, vessel_line, vessel_parameters
from .scatter import Scatter, read_scatter, workability
from .store import KEY
from .windows import Hindcast, read_hindcast, weather_windows


class MapError(ValueError):
    """The sweep's rows make no map (a criterion's column missing, a hindcast beyond the map)."""


@dataclass
class OperabilityMap:
    """An operability run planned: its sea states, seeds, vessel and criteria; `cases()` what
    the sweep runs, `write()` the map from the sweep's table.

    The fields without a comment on their declaration:

    Parameters
    ----------
    ssp : Path
        The sea scenario's SSP archive or folder.
    seeds : list of int
        The seeds each cell runs with.
    scatter : Scatter
        The scatter diagram the workability is judged on.
    vessel_label : str
        How the products name the vessel (box, generic or the RAO table's file).
    system : System
        The SSP's system.
    criteria : Criteria
        The cells' operability criteria.
    hindcast : Hindcast, optional
        The hindcast of the weather windows; None: none judged.
    hindcast_file : str, optional
        Its file, as the products name it.
    """
    ssp: Path
    hs: list[float]                   # full-scale Hs, m
    tp: list[float]                   # full-scale Tp, s
    seeds: list[int]
    gamma: float | None               # JONSWAP's, None: DNV-RP-C205's gamma(Hs, Tp) per cell
    scatter: Scatter
    scatter_file: str | None          # None: the shipped IACS Rec. 34 table
    overrides: dict                   # the vessel's parameters and the --set ones, in every case
    vessel_label: str
    system: System
    criteria: Criteria
    heading: float                    # wave heading, deg
    spreading: float                  # the exponent n of cos^n, 0 long-crested
    stop_time: float                  # s at the rig
    hindcast: Hindcast | None
    hindcast_file: str | None
    operation_hours: float | None     # T_POP, h full scale
    contingency_hours: float          # T_C, h full scale
    alpha: float | None               # the forecast factor of OP_WF = alpha OP_LIM

    def cases(self) -> list[dict]:
        """Every Hs x Tp x seed case of the sea preset with the overrides."""
        return [{**case, **self.overrides} for case in cases(self.hs, self.tp, self.seeds, self.gamma)]

    def write(self, table: Path, keys, out: Path) -> list[str]:
        """The map of the sweep's rows: operability.csv, .png and .json into `out`; returns the
        lines that tell what it found.

        Parameters
        ----------
        table : Path
            The sweep's result table (Parquet), its lock released.
        keys : collection of str
            The case keys of this run's cases (the table may hold others).
        out : Path
            The existing folder written into.

        Raises
        ------
        MapError
            For rows that make no map, a hindcast whose windows cannot be judged.
        """
        import pandas as pd   # heavy: imported by an operability run only
        frame = pd.read_parquet(table)
        try:
            rows = frame[frame[KEY].isin(keys)]
            cells = cell_table(rows, self.criteria)
        except ValueError as e:
            raise MapError(str(e)) from None
        work = workability(cells, self.scatter)
        lam = self.criteria.froude_scale
        settled = rows["settled record [s]"].min() if "settled record [s]" in rows else math.nan
        record = (f"record: {self.stop_time:g} s at the rig ({self.stop_time * math.sqrt(lam) / 60:.3g} min full "
                  f"scale), statistics from the settled part ({settled:.4g} s at the rig) of {len(self.seeds)} "
                  f"seed(s) per cell")
        what = (f"a Froude-similar copy of the rig at 1:{lam:g} (stroke +-50 mm <-> +-{0.05 * lam:.3g} m, its sensor "
                f"noise and delays), not a full-scale product")
        vessel_text = vessel_line(self.system, self.overrides, self.vessel_label)
        sea = sea_line(self.gamma, math.radians(self.heading), self.spreading)
        caption = [record, *self.criteria.lines(), sea, vessel_text, what]
        cells.to_csv(out / "operability.csv", index=False)
        heatmaps(cells, caption, out / "operability.png")
        summary = {
            "criteria": self.criteria.lines(), "caption": caption, "exposure_s": self.criteria.exposure,
            "statistic": self.criteria.statistic, "stop_time_s": self.stop_time, "froude_scale": lam,
            "gamma": "DNV-RP-C205 3.5.5.5 gamma(Hs, Tp)" if self.gamma is None else self.gamma, "sea": sea,
            "spreading_exponent": self.spreading, "vessel": vessel_text,
            "scatter_spectrum": self.scatter.spectrum, "scatter_Tp_per_Tz": work.tp_per_tz,
            "seeds": self.seeds, "Hs": self.hs, "Tp": self.tp, "operable_cells": int(cells["operable"].sum()),
            "cells": len(cells), "unconverged_cells": int((~cells["converged"].astype(bool)).sum()),
            "workability_percent": work.percent, "outside_map_percent": work.outside_percent,
            "scatter": str(self.scatter_file or "shipped IACS Rec. 34 North Atlantic"),
            "scatter_source": self.scatter.source}
        (out / "operability.json").write_text(json.dumps(summary, indent=2) + "\n")
        windows = None
        if self.hindcast is not None:
            try:
                windows = weather_windows(self.hindcast, cells, self.operation_hours, self.contingency_hours,
                                          self.alpha)
            except ValueError as e:
                raise MapError(str(e)) from None
            summary["weather_windows"] = {
                "hindcast": str(self.hindcast_file), "T_POP_h": self.operation_hours, "T_C_h": self.contingency_hours,
                "T_R_h": windows.reference_period, "alpha": windows.alpha,
                "Tz_converted_with": self.hindcast.spectrum, "direction_used": False, "percent": windows.percent(),
                "per_month": {str(m): {"start_times": c, "fitting": f, "percent": windows.percent(m)}
                              for m, (c, f) in windows.months.items()}}
            (out / "operability.json").write_text(json.dumps(summary, indent=2) + "\n")
        lines = [*caption,
                 f"operable: {int(cells['operable'].sum())} of {len(cells)} Hs x Tp cells, "
                 f"{int((~cells['converged'].astype(bool)).sum())} not converged",
                 f"workability {work.percent:.3g} % of the scatter diagram ({work.outside_percent:.3g} % of its sea "
                 f"states lie beyond the map; Tp = {work.tp_per_tz:.4g} Tz of the table's spectrum, "
                 f"{self.scatter.spectrum})"]
        if windows is not None:
            months = ", ".join(f"{m}: {windows.percent(m):.3g} %" for m in windows.months)
            lines.append(f"weather windows ({self.hindcast_file}): an operation of T_R = {windows.reference_period:g} "
                         f"h (T_POP {self.operation_hours:g} h + T_C {self.contingency_hours:g} h) within alpha "
                         f"{windows.alpha:g} x the map's Hs limit fits from {windows.percent():.3g} % of the start "
                         f"times (per month {months}); the scatter diagram's {work.percent:.3g} % is its upper bound")
        about = " ".join(itertools.takewhile(lambda line: not line.startswith("Format"), self.scatter.source))
        lines.append(f"scatter diagram {self.scatter_file or '(shipped)'}: {about}")
        lines.append(f"wrote {out / 'operability.csv'}, {out / 'operability.png'}, {out / 'operability.json'}")
        return lines


def plan_operability(ssp: Path, *, hs: str = "1:4:1", tp: str = "6:12:2", seeds: str = "1-3", gamma: str = "dnv",
                     scatter: str | None = None, overrides: dict | None = None, vessel: str = "box",
                     heading: float = 180.0, base_point_x: float = 0.0, spreading: float = 0.0,
                     hindcast: str | None = None, operation_hours: float | None = None,
                     contingency_hours: float | None = None, alpha: float | None = None,
                     limits: dict[str, float] | None = None, end_stop_risk: float = END_STOP_RISK,
                     exposure: float = EXPOSURE / 3600, limit_scale: str = "full", statistic: str = "mpm",
                     tolerance: float = 100 * TOLERANCE, stop_time: float = STOP_TIME) -> OperabilityMap:
    """An operability run from `dynplat operability`'s options, each checked before anything runs.

    Parameters
    ----------
    ssp : Path
        The sea scenario's SSP archive or folder.
    hs, tp : str
        Full-scale Hs (m) and Tp (s), START:STOP:STEP or A,B,C.
    seeds : str
        Seeds per cell, 1-3 or 1,4,9.
    gamma : str
        "dnv" (DNV-RP-C205's gamma(Hs, Tp) per cell) or a fixed value >= 1.
    scatter : str, optional
        A scatter diagram Hs x Tz CSV (default: the shipped IACS Rec. 34 table).
    overrides : dict, optional
        {"Instance.variable": value} in every case; not BaseMotion.gamma.
    vessel : str
        "box", "generic" or an RAO table CSV.
    heading : float
        Wave heading, deg (180 head seas).
    base_point_x : float
        The base point forward of the RAOs' reference point, m full scale.
    spreading : float
        The exponent n of cos^n directional spreading, 0 long-crested.
    hindcast : str, optional
        A hindcast CSV for the weather windows; needs `operation_hours` and `alpha`.
    operation_hours, contingency_hours : float, optional
        T_POP and T_C in h full scale (T_C default: T_POP, DNV-ST-N001's practice when the
        contingency has not been assessed).
    alpha : float, optional
        The forecast factor, OP_WF = alpha OP_LIM.
    limits : dict of str to float, optional
        {channel: limit} at `limit_scale`, inf for not limited (others: DEFAULT_LIMITS).
    end_stop_risk : float
        The largest end-stop probability within the exposure, %.
    exposure : float
        Full-scale exposure of the MPM and the end-stop risk, h.
    limit_scale : str
        "full" or "rig" for the limits.
    statistic : str
        "mpm" or "significant".
    tolerance : float
        The convergence flag's tolerance, %.
    stop_time : float
        Each case's record at the rig, s.

    Raises
    ------
    ValueError
        For any option out of its range (CaseError among them), with the option named.
    """
    overrides = dict(overrides or {})
    hs_values, tp_values, seed_list = values(hs), values(tp), seed_values(seeds)
    for option, axis, least in (("--hs", hs_values, ">= 0"), ("--tp", tp_values, "> 0")):
        for v in axis:   # a text here would run every case only to fail the maps at the end
            if isinstance(v, (bool, str)) or v < 0 or (least == "> 0" and v == 0):
                raise ValueError(f"{option} takes full-scale numbers {least}, not {v!r}")
    scatter_table = read_scatter(scatter)
    fixed_gamma = gamma_option(gamma)
    if "BaseMotion.gamma" in overrides:
        raise ValueError("give the sea's gamma by --gamma, not by --set BaseMotion.gamma")
    vessel_values, vessel_label = vessel_parameters(vessel, heading, base_point_x, spreading)
    hindcast_table = read_hindcast(hindcast) if hindcast else None
    if hindcast_table is None and (operation_hours is not None or alpha is not None
                                   or contingency_hours is not None):
        raise ValueError("--operation-hours, --contingency-hours and --alpha go with --hindcast")
    if hindcast_table is not None and (operation_hours is None or alpha is None):
        raise ValueError("--hindcast needs --operation-hours (the operation's planned duration T_POP) and --alpha "
                         "(DNV-ST-N001's alpha factor for that T_POP and the forecast level)")
    overrides = {**vessel_values, **overrides}
    with read_ssp(ssp, require_fmus=False) as loaded:
        system = loaded.system
    criteria = Criteria.given(limits or {}, end_stop_risk, exposure, sea_parameter(system, overrides, "froude_scale"),
                              limit_scale, statistic, tolerance)
    return OperabilityMap(ssp, hs_values, tp_values, seed_list, fixed_gamma, scatter_table, scatter, overrides,
                          vessel_label, system, criteria, heading, spreading, stop_time, hindcast_table, hindcast,
                          operation_hours, operation_hours if contingency_hours is None else contingency_hours, alpha)
