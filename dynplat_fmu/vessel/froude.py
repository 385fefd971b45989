"""Froude replay of a vendor's full-scale vessel at the rig (`dynplat vessel --froude LAMBDA`).

A co-simulation cannot compress a vendor FMU's time axis, so the vessel is run alone first,
for the scenario's duration times sqrt(lambda), with the product's FMU host. Its mapped outputs
pass the same unit factors, signs, lever arms and orientation as behind the VesselAdapter
(`VesselAdapter.convert`, exact for any pitch), then Froude's law: lengths / lambda, angles
kept, time / sqrt(lambda) (so linear velocities / sqrt(lambda), angular rates * sqrt(lambda)).
BaseMotion replays the result in its CSV mode from the String parameter csv_table, so the
replay travels in the archive's parameter values (resources/BaseMotion.ssv), which any SSP 1.0
tool passes to the FMU with fmi2SetString; a file beside the archive would be found only by a
master that told the FMU where it extracted the archive, which SSP 1.0 does not provide for.
"""
from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from ..core.vessel_adapter import VesselAdapter, holding_travel
from ..core.parameters import PlatformParameters
from ..fmu import host, unzip
from ..fmu.instance import Instance
from ..ssp.vocabulary import SspError

# Rig-time spacing of the replayed samples: the cubic spline's error at spacing T is about
# 5/384 (omega T)^4 of the amplitude, 1e-6 at 20 rad/s; a vendor's slower updates are all kept.
SPACING = 0.005  # s


@dataclass
class Replay:
    """The recorded, converted and scaled vessel motion and what the command prints."""
    table: str          # BaseMotion's csv_table: time (s), y (m), phi (rad) at rig scale
    lines: list[str]    # what the command prints


def record(fmu: Path, name: str, outputs: dict[str, tuple[str, float]], adapter: VesselAdapter,
           start: float, stop: float, step: float, spacing: float) -> tuple[list[float], list[float], list[float]]:
    """Run the vendor FMU alone and return its base-point motion at full scale.

    Parameters
    ----------
    fmu : Path
        The vendor's FMI 2.0 co-simulation FMU.
    name : str
        Its instance name.
    outputs : dict
        "down" and "pitch" -> (the vendor's output name, the factor into NED down m and bow-up
        rad: its unit's conversion times the sign of its convention).
    adapter : VesselAdapter
        Lever arms and orientation (full scale) of the conversion to the base point.
    start, stop, step : float
        Full-scale start and stop time and communication step, s.
    spacing : float
        Shortest full-scale time between two kept samples, s.

    Returns
    -------
    time, y, phi : list of float
        The vendor's update instants (s), at most one per `spacing`, up to the first at or after
        `stop`; base heave up (m) and pitch (rad) there. Outputs held for over two update intervals
        are kept every `spacing`, as the vessel at rest (the VesselAdapter's reading of a hold).

    Raises
    ------
    SspError
        The FMU refused a call, or a mapped output is NaN or infinite (named, with the time):
        there is no motion to replay.
    """
    md = read_model_description(str(fmu))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    refs = [vrs[outputs[k][0]] for k in ("down", "pitch")]
    factors = [outputs[k][1] for k in ("down", "pitch")]
    time, y, phi = [], [], []
    t = start
    with tempfile.TemporaryDirectory(prefix="dynplat_froude_") as folder:
        inst = None
        try:
            inst = Instance(unzip.extract(fmu, folder), md, name)
            inst.instantiate(host.LogRecorder())
            slave = inst.fmu
            slave.setupExperiment(startTime=start)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            values = _finite(slave.getReal(refs), outputs, t)
            t_changed, interval, k = start, math.inf, 0   # no hold before the vendor's first update
            previous = None
            while True:
                changed = values != previous
                if changed and previous is not None:
                    interval, t_changed = t - t_changed, t
                held = t - t_changed > 2.0 * interval
                constant = t >= stop and interval == math.inf   # it never updated: nothing else to wait for
                if not time or constant or (t - time[-1] >= spacing - 1e-9 * step and (changed or held)):
                    m = adapter.convert(values[0] * factors[0], values[1] * factors[1])
                    time.append(t)
                    y.append(m.y)
                    phi.append(m.phi)
                    if t >= stop:
                        break
                previous = values
                slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                k += 1
                t = start + k * step       # no accumulated rounding
                values = _finite(slave.getReal(refs), outputs, t)
        except _NotFinite as e:
            raise SspError(f"{fmu.name}: {e}") from None
        except Exception as e:  # fmpy raises its FMICallException, or a bare Exception, for a refused call
            logged = "; ".join(inst.logged()) if inst is not None else ""
            raise SspError(f"{fmu.name} failed at t = {t:.6g} s (full scale) while recording its motion: {e}"
                           + (f" (it logged: {logged})" if logged else "")) from None
        finally:
            if inst is not None:
                inst.close()
            host.restore_console_logger()
    return time, y, phi


class _NotFinite(ValueError):
    """A vendor output that is NaN or infinite: no motion to replay."""


def _finite(values: list[float], outputs: dict[str, tuple[str, float]], t: float) -> list[float]:
    """`values` (down, pitch) when both are finite; _NotFinite naming the output and the time else."""
    for value, key in zip(values, ("down", "pitch")):
        if not math.isfinite(value):
            raise _NotFinite(f"output {outputs[key][0]!r} (mapped to {key}) is {value!r} at t = {t:.6g} s "
                             f"(full scale): a replay needs finite motion; the archive is not written")
    return values


def replay(fmu: Path, name: str, outputs: dict[str, tuple[str, float]], adapter: VesselAdapter,
           froude: float, start: float, stop: float, step: float) -> Replay:
    """The vendor's vessel recorded (`record`) and Froude-scaled into BaseMotion's csv_table.

    Parameters
    ----------
    fmu, name, outputs, adapter : see record
        As for `record`.
    froude : float
        Length scale lambda >= 1 of the vessel to the rig.
    start, stop, step : float
        The rig scenario's start and stop time and communication step, s; the vendor runs over
        sqrt(lambda) times each.

    Returns
    -------
    Replay
        The table (rig time s, heave m, pitch rad) and the printout: lambda, the time factor, the
        span recorded, the peaks before and after scaling, the actuator travel and a warning when
        that exceeds the Platform's stroke.
    """
    factor = math.sqrt(froude)
    time, y, phi = record(fmu, name, outputs, adapter, start * factor, stop * factor, step * factor,
                          SPACING * factor)
    rows = ["time,y,phi"] + [f"{t / factor!r},{v / froude!r},{p!r}" for t, v, p in zip(time, y, phi)]
    peak_y, peak_phi = max(abs(v) for v in y), max(abs(p) for p in phi)
    stroke = PlatformParameters().stroke
    travels = _travels([v / froude for v in y], phi)
    travel = max(travels)
    lines = [f"Froude scale lambda = {froude:g}: lengths / {froude:g}, angles kept, time / sqrt(lambda) = "
             f"/ {factor:.6g} (linear velocities / {factor:.6g}, angular rates x {factor:.6g})",
             f"recorded {name} alone: {start * factor:g} .. {time[-1]:.6g} s full scale with step "
             f"{step * factor:.6g} s (rig {start:g} .. {time[-1] / factor:.6g} s), {len(time)} samples "
             f"(its updates, at most one per {SPACING * 1e3:g} ms of rig time)",
             f"peak base motion full scale: heave {peak_y:.4g} m, pitch {math.degrees(peak_phi):.4g} deg; "
             f"at the rig: heave {peak_y / froude:.4g} m, pitch {math.degrees(peak_phi):.4g} deg",
             f"actuator travel to hold the platform still (default geometry, from the first sample): "
             f"{travel:.4g} m, stroke +-{stroke:g} m"]
    if travel > stroke:
        first = next(t for t, d in zip(time, travels) if d > stroke) / factor
        lines.append(f"warning: Froude-scaled by {froude:g}, the motion still needs up to {travel:.4g} m of actuator "
                     f"travel, beyond the Platform's +-{stroke:g} m stroke from t = {first:.3f} s (rig): it will hit "
                     f"its end stops (a larger lambda, or a platform sized for the vessel: docs/vendor_vessel.md "
                     f"'Scale')")
    return Replay("\n".join(rows) + "\n", lines)


def _travels(y: list[float], phi: list[float]) -> list[float]:
    """The actuator travel (m) that holding the platform still needs at each sample of base heave y (m)
    and pitch phi (rad), from the first sample (the reference of the VesselAdapter's stroke check)."""
    return [holding_travel(v - y[0], a - phi[0]) for v, a in zip(y, phi)]
