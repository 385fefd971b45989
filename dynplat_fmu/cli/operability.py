"""`dynplat operability`: the sea scenario over full-scale Hs x Tp, its heatmaps, operability table
and workability (sweep/map.py, docs/sweep.md)."""
from __future__ import annotations

from pathlib import Path

from ..sweep.cases import value
from ..sweep.map import MapError, plan_operability
from ..sweep.cells import DEFAULT_LIMITS, END_STOP_RISK, EXPOSURE, TOLERANCE
from ..sweep.operability import STOP_TIME, record_moments
from ._common import REPO_SSP, UserError, distinct, parse_sets
from ._engine import add_engine_arguments, run_sweep_command

# option (its args attribute): the criterion's channel
LIMITS = {"heave_limit": "heave", "pitch_limit": "pitch", "heave_velocity_limit": "heave velocity",
          "pitch_velocity_limit": "pitch velocity", "heave_acceleration_limit": "heave acceleration",
          "pitch_acceleration_limit": "pitch acceleration"}


def add_arguments(parser) -> None:
    """Declare the command's arguments on its argparse `parser`."""
    parser.description = ("Runs the sweep preset (BaseMotion JONSWAP mode with its Froude scale, output targets off) "
                          "over Hs x Tp x seeds and writes cases.parquet, operability.csv, operability.png and "
                          "operability.json into --output-dir (docs/sweep.md).")
    parser.add_argument("ssp", nargs="?", default=str(REPO_SSP / "sea.ssp"), help="default ssp/sea.ssp")
    parser.add_argument("--hs", default="1:4:1", help="full-scale Hs in m, START:STOP:STEP or A,B,C (default 1:4:1)")
    parser.add_argument("--tp", default="6:12:2", help="full-scale Tp in s (default 6:12:2)")
    parser.add_argument("--seeds", default="1-3", help="seeds per cell (default 1-3)")
    parser.add_argument("--gamma", default="dnv", metavar="dnv|GAMMA",
                        help="JONSWAP peak enhancement: dnv (default) for DNV-RP-C205 3.5.5.5's gamma(Hs, Tp) per cell, "
                             "or a fixed value >= 1 (1: Pierson-Moskowitz)")
    parser.add_argument("--vessel", default="box", metavar="box|generic|CSV",
                        help="the vessel's RAOs: box (default: the documented 50 m hull, Jensen-Mansour-Olsen closed "
                             "form), generic (the sea scenario's model) or an RAO table CSV (docs/sweep.md)")
    parser.add_argument("--heading", type=float, default=180.0, metavar="DEG",
                        help="wave heading, 180 head seas (default), 0 following")
    parser.add_argument("--spreading", type=float, default=0.0, metavar="N",
                        help="short-crested seas: directional spreading cos^N about the heading (DNV-RP-C205 3.5.8; "
                             "2: the cos^2 of IACS Rec. 34); default 0: long-crested")
    parser.add_argument("--base-point-x", type=float, default=0.0, metavar="M",
                        help="the base point forward of the RAOs' reference point, m full scale (default 0)")
    parser.add_argument("--statistic", choices=("mpm", "significant"), default="mpm",
                        help="what the limits bound: the most probable maximum over --exposure (default) or the "
                             "significant amplitude 2 sigma, each plus |mean|")
    parser.add_argument("--exposure", type=float, default=EXPOSURE / 3600, metavar="HOURS",
                        help=f"full-scale exposure of the MPM and the end-stop risk (default {EXPOSURE / 3600:g} h)")
    limit = {"type": float, "default": None}   # not given: DEFAULT_LIMITS; "inf": not limited
    parser.add_argument("--heave-limit", metavar="M", **limit,
                        help=f"residual heave limit, m full scale (mm with --limit-scale rig; default "
                             f"{DEFAULT_LIMITS['heave']:g} m; inf: not limited)")
    parser.add_argument("--pitch-limit", metavar="DEG", **limit,
                        help=f"residual pitch limit (default {DEFAULT_LIMITS['pitch']:g} deg; inf: not limited)")
    parser.add_argument("--heave-velocity-limit", metavar="M/S", **limit,
                        help=f"residual heave velocity limit, m/s full scale (mm/s with --limit-scale rig; default "
                             f"{DEFAULT_LIMITS['heave velocity']:g} m/s; inf: not limited)")
    parser.add_argument("--pitch-velocity-limit", metavar="DEG/S", **limit,
                        help="residual pitch rate limit, deg/s full scale (default: not limited)")
    parser.add_argument("--heave-acceleration-limit", metavar="M/S2", **limit,
                        help=f"residual heave acceleration RMS in the wave band, m/s^2 (default "
                             f"{DEFAULT_LIMITS['heave acceleration']:.3g} m/s^2 = 0.15 g, NORDFORSK 1987's heavy manual "
                             f"work; inf: not limited)")
    parser.add_argument("--pitch-acceleration-limit", metavar="DEG/S2", **limit,
                        help="residual pitch acceleration RMS in the wave band, deg/s^2 full scale (default: not "
                             "limited)")
    parser.add_argument("--end-stop-risk", type=float, default=END_STOP_RISK, metavar="PERCENT",
                        help=f"largest probability that an actuator leaves its stroke within the exposure (default "
                             f"{END_STOP_RISK:g} %%)")
    parser.add_argument("--limit-scale", choices=("full", "rig"), default="full",
                        help="the limits are at full scale (default) or at the rig (mm, mm/s), converted by Froude")
    parser.add_argument("--tolerance", type=float, default=100 * TOLERANCE, metavar="PERCENT",
                        help=f"a cell whose seeds' or record halves' sigmas disagree by more is flagged not converged "
                             f"(default {100 * TOLERANCE:g} %%)")
    parser.add_argument("--scatter", metavar="CSV", help="your scatter diagram Hs x Tz (default: the shipped IACS "
                                                         "Rec. 34 North Atlantic table, see its header)")
    parser.add_argument("--hindcast", metavar="CSV", help="a hindcast (time, Hs, Tp or Tz[, direction]): the share of "
                                                           "start times from which the operation fits in a weather "
                                                           "window, per month (default: none)")
    parser.add_argument("--operation-hours", type=float, metavar="T_POP",
                        help="with --hindcast: the operation's planned duration, h full scale (no default: "
                             "required with --hindcast)")
    parser.add_argument("--contingency-hours", type=float, metavar="T_C",
                        help="with --hindcast: contingency time, T_R = T_POP + T_C (DNV-ST-N001; default T_C = T_POP, "
                             "DNV's reference period when the contingency has not been assessed)")
    parser.add_argument("--alpha", type=float, metavar="ALPHA",
                        help="with --hindcast: forecast limit OP_WF = alpha x OP_LIM, the map's Hs limit; "
                             "DNV-ST-N001's alpha factor for T_POP and the forecast level (no default: e.g. 0.68 to "
                             "0.80 for T_R < 12 h in DNV's 1996 rules; 1: a perfect forecast)")
    parser.add_argument("--output-dir", default="operability", help="default operability/")
    parser.set_defaults(series_decimation=10)
    add_engine_arguments(parser, STOP_TIME)


def run(args) -> None:
    """Plan the map, run its cases, write the map and print what it found."""
    ssp = Path(args.ssp)
    if not ssp.exists():
        raise UserError(f"no such SSP archive or folder: {ssp}")
    try:
        overrides = {name: value(text) for name, text in parse_sets(args.set).items()}
        plan = plan_operability(
            ssp, hs=args.hs, tp=args.tp, seeds=args.seeds, gamma=args.gamma, scatter=args.scatter,
            overrides=overrides, vessel=args.vessel, heading=args.heading, base_point_x=args.base_point_x,
            spreading=args.spreading, hindcast=args.hindcast, operation_hours=args.operation_hours,
            contingency_hours=args.contingency_hours, alpha=args.alpha,
            limits={channel: getattr(args, option) for option, channel in LIMITS.items()
                    if getattr(args, option) is not None},
            end_stop_risk=args.end_stop_risk, exposure=args.exposure, limit_scale=args.limit_scale,
            statistic=args.statistic, tolerance=args.tolerance, stop_time=args.stop_time)
    except ValueError as e:   # CaseError among them
        raise UserError(str(e)) from None
    out = Path(args.output_dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"--output-dir {out} is a file, not a folder")
    scatter = Path(args.scatter) if args.scatter else None
    distinct({"SSP archive": ssp, "--scatter": scatter},
             {f"--output-dir's {name}": out / name for name in ("operability.csv", "operability.png",
                                                                "operability.json")})
    out.mkdir(parents=True, exist_ok=True)
    report = run_sweep_command(args, ssp, plan.cases(), args.stop_time, out / "cases.parquet",
                               statistics=record_moments,
                               inputs={"--scatter": scatter, "--hindcast": Path(args.hindcast) if args.hindcast else None})
    try:
        lines = plan.write(out / "cases.parquet", report.keys, out)
    except MapError as e:
        raise UserError(str(e)) from None
    for line in lines:
        print(line)
