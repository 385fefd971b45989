"""Paper-figure layouts of a result, drawn with matplotlib (no pyplot unless shown).

Motion figures (fig10, fig11, fig13-fig16, sea): row (a) vertical platform position x,
row (b) angular platform position θ, as the paper's panels; the left panel spans the run
with the base motion beside the platform, the right panel is the platform alone from the
residual window on, on its own scale (the residual is 1 % of the base motion). Identification
figures (fig12, fig17): (a) platform mass estimate, (b) platform inertia estimate, each with
its true value (the Platform's parameter plus the payload of the scenario's events). Any
other system: the motion rows and identification rows its result has, else one panel per
recorded column. Switching instants (block switch-ons, events) are dashed lines labelled on
the top axis.
"""
from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .fmi.registry import FMU_CLASSES, slave_class
from .ssp.model import System
from .summary import platform_name, platform_parameters, settled_from

if TYPE_CHECKING:   # matplotlib is imported by a drawing only, not at the command line's start-up
    from matplotlib.figure import Figure

MOTION = ("fig10", "fig11", "fig13", "fig14", "fig15", "fig16", "sea")
IDENTIFICATION = ("fig12", "fig17")
GENERIC_PANELS = 8          # at most this many columns drawn for a result of no known layout


@dataclass(frozen=True)
class Signal:
    """A result column as drawn: value * scale in `unit`, named `symbol` (mathtext)."""
    column: str     # e.g. "Platform.x"
    scale: float    # drawn unit per the column's unit, e.g. 1000 for m -> mm
    symbol: str     # the axis label's symbol, mathtext
    unit: str       # the drawn unit

    def label(self, what: str) -> str:
        """An axis label: `what`, then the signal's symbol and drawn unit, e.g. "vertical platform position $x$ [mm]".

        Parameters
        ----------
        what : str
            The quantity's name.
        """
        return f"{what} {self.symbol} [{self.unit}]"


HEAVE = (Signal("Platform.x", 1e3, r"$x$", "mm"), Signal("BaseMotion.y", 1e3, r"$y$", "mm"),
         "vertical platform position")
PITCH = (Signal("Platform.theta", 1e3, r"$\theta$", "mrad"), Signal("BaseMotion.phi", 1e3, r"$\varphi$", "mrad"),
         "angular platform position")
MASS = (Signal("SystemIdentification.M_P_est", 1.0, r"$\hat{M}_\mathrm{P}$", "kg"), r"$M_\mathrm{P}$",
        "platform mass estimation")
INERTIA = (Signal("SystemIdentification.J_P_est", 1.0, r"$\hat{J}_\mathrm{P}$", "kg m$^2$"), r"$J_\mathrm{P}$",
           "platform inertia estimation")


def switching_instants(system: System) -> list[tuple[float, str]]:
    """(time, label) of every block switch-on after the start and every scenario event,
    in time order; several at one time share one label.

    Parameters
    ----------
    system : System
        The run's system.
    """
    marks: dict[float, list[str]] = {}
    for c in system.components:
        for p in c.parameters:
            if p.name == "t_on" and p.value > system.start_time:
                marks.setdefault(float(p.value), []).append(f"{c.name} on")
    for e in system.events:
        unit = _unit_of(e.variable)
        marks.setdefault(float(e.time), []).append(
            f"{e.variable.split('.')[-1]} = {e.value:g}" + (f" {unit}" if unit != "1" else ""))
    return [(t, ", ".join(labels)) for t, labels in sorted(marks.items())]


def true_mass_and_inertia(system: System, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plant's M_P (kg) and J_P (kg m^2) at the times t: the Platform's parameters plus the
    point payload the scenario's events put on it (m_L, and m_L d^2 at the offset d).

    Parameters
    ----------
    system : System
        The run's system.
    t : np.ndarray
        The times, s.
    """
    m_l, d = np.zeros_like(t), np.zeros_like(t)
    for e in sorted(system.events, key=lambda e: e.time):
        if e.variable == "Platform.payload_mass":
            m_l[t >= e.time] = float(e.value)
        elif e.variable == "Platform.payload_offset":
            d[t >= e.time] = float(e.value)
    plant = platform_parameters(system, platform_name(system), names=("M_P", "J_P"))
    return plant["M_P"] + m_l, plant["J_P"] + m_l * d ** 2


def _mark_switches(ax, system: System, t0: float, t1: float, label: bool) -> None:
    marks = [(t, text) for t, text in switching_instants(system) if t0 < t < t1]
    for t, _ in marks:
        ax.axvline(t, color="C3", ls="--", lw=0.8)
    if label and marks:
        top = ax.secondary_xaxis("top")
        top.set_xticks([t for t, _ in marks], [text for _, text in marks], fontsize=7, color="C3")
        top.tick_params(length=0)
        for (t, _), text in zip(marks, top.get_xticklabels()):  # labels near an end grow inward
            fraction = (t - t0) / (t1 - t0)
            text.set_horizontalalignment("left" if fraction < 0.15 else "right" if fraction > 0.85 else "center")


def _tag(ax, tag: str, title: str) -> None:
    ax.set_title(f"({tag}) {title}", loc="left", fontsize=9)


def _motion_row(fig, gs, row: int, tag: str, quantity, result, system) -> None:
    platform, base, title = quantity
    t = result["time"]
    t0, t1 = float(t[0]), float(t[-1])
    ax = fig.add_subplot(gs[row, 0])
    if base.column in result:
        ax.plot(t, result[base.column] * base.scale, color="0.65", lw=0.8, label=base.label("base"))
    ax.plot(t, result[platform.column] * platform.scale, color="C0", lw=0.9, label=platform.label("platform"))
    ax.set_xlim(t0, t1)
    ax.set_ylabel(f"{platform.symbol}, {base.symbol} [{platform.unit}]")
    _tag(ax, tag, f"{title}, {platform.symbol}")
    _mark_switches(ax, system, t0, t1, label=row == 0)
    ax.grid(True, lw=0.3)
    start = settled_from(system, t0, t1)
    keep = t >= start
    zoom = fig.add_subplot(gs[row, 1])
    zoom.plot(t[keep], result[platform.column][keep] * platform.scale, color="C0", lw=0.9,
              label=platform.label("platform"))
    zoom.set_xlim(float(t[keep][0]), t1)
    zoom.set_ylabel(platform.label("residual"))
    zoom.set_title(f"residual, $t$ ≥ {start:g} s", loc="left", fontsize=9)
    zoom.grid(True, lw=0.3)
    _legend(zoom, ax)


def _identification_row(fig, gs, row: int, tag: str, quantity, result, system, columns: int) -> None:
    estimate, truth_symbol, title = quantity
    t = result["time"]
    truth = true_mass_and_inertia(system, t)[0 if quantity is MASS else 1]
    ax = fig.add_subplot(gs[row, :columns])
    ax.plot(t, result[estimate.column] * estimate.scale, color="C0", lw=1.0, label=estimate.label("estimate"))
    ax.plot(t, truth, color="k", ls="--", lw=0.9, label=f"true {truth_symbol} [{estimate.unit}]")
    # The axis spans the truth, the estimate's start and the estimate without its rarest
    # spikes (rig noise).
    values = result[estimate.column] * estimate.scale
    low = min(truth.min(), values[0], np.percentile(values, 0.5))
    high = max(truth.max(), values[0], np.percentile(values, 99.5))
    pad = 0.08 * (high - low) or 0.05 * abs(high) or 1.0
    ax.set_ylim(low - pad, high + pad)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_ylabel(f"{truth_symbol} [{estimate.unit}]")
    _tag(ax, tag, f"{title}, {estimate.symbol}")
    _mark_switches(ax, system, float(t[0]), float(t[-1]), label=row == 0)
    ax.grid(True, lw=0.3)
    _legend(ax, ax)


def _legend(host, source) -> None:
    """The legend of `source`'s lines to the right of `host`, clear of every trace."""
    host.legend(*source.get_legend_handles_labels(), loc="center left", bbox_to_anchor=(1.01, 0.5),
                fontsize=8, frameon=False)


def _unit_of(column: str) -> str:
    instance, _, name = column.partition(".")
    if instance in FMU_CLASSES:
        for p in slave_class(instance).ports():
            if p.name == name:
                return p.unit
    return "1"


def figure(result: dict, system: System, fig: Figure | None = None) -> Figure:
    """Draw `result` ({column: array}, with "time" in s) in the layout of `system.name`.

    Parameters
    ----------
    result : dict
        Columns of a result CSV (master.result.load), SI units.
    system : System
        The scenario it is a run of: its name picks the layout, its switch-ons and events
        are marked, its Platform parameters and events give the true M_P and J_P.
    fig : Figure, optional
        The figure to draw into (e.g. pyplot's, to show it); a new one by default.
    """
    from matplotlib.figure import Figure   # heavy: see the TYPE_CHECKING import
    fig = fig or Figure(figsize=(11, 6.5))
    fig.set_layout_engine("constrained")
    has_motion = HEAVE[0].column in result and PITCH[0].column in result
    has_identification = MASS[0].column in result and INERTIA[0].column in result
    rows: list[tuple[str, tuple]] = []
    if system.name in MOTION or (system.name not in IDENTIFICATION and has_motion):
        rows += [("motion", HEAVE), ("motion", PITCH)]
    if system.name in IDENTIFICATION or (system.name not in MOTION and has_identification):
        rows += [("identification", MASS), ("identification", INERTIA)]
    t = result["time"]
    if rows:
        columns = 2 if any(kind == "motion" for kind, _ in rows) else 1
        gs = fig.add_gridspec(len(rows), columns, width_ratios=[3, 2][:columns])
        for row, (kind, quantity) in enumerate(rows):
            tag = "abcdefgh"[row]
            if kind == "motion":
                _motion_row(fig, gs, row, tag, quantity, result, system)
            else:
                _identification_row(fig, gs, row, tag, quantity, result, system, columns)
    else:
        names = [c for c in result if c != "time"][:GENERIC_PANELS]
        gs = fig.add_gridspec(max(1, len(names)), 1)
        for row, name in enumerate(names):
            ax = fig.add_subplot(gs[row, 0])
            unit = _unit_of(name)
            ax.plot(t, result[name], color="C0", lw=0.9, label=f"{name} [{unit}]")
            ax.set_xlim(float(t[0]), float(t[-1]))
            ax.set_ylabel(f"[{unit}]")
            _tag(ax, "abcdefgh"[row], name)
            _mark_switches(ax, system, float(t[0]), float(t[-1]), label=row == 0)
            ax.grid(True, lw=0.3)
            _legend(ax, ax)
    for ax in fig.axes:
        if hasattr(ax, "get_subplotspec") and ax.get_subplotspec() is not None and ax.get_subplotspec().is_last_row():
            ax.set_xlabel("time $t$ [s]")
    fig.suptitle(textwrap.fill(system.description, 150), fontsize=8, x=0.01, ha="left")
    return fig


def plot(result: dict, system: System, path: Path | None = None, show: bool = False) -> None:
    """Draw the figure of `system.name` from `result` (see `figure`); save it as a PNG at
    `path` and/or show it in a window.

    Parameters
    ----------
    result : dict
        The result (metrics.load).
    system : System
        Its system.
    path : Path or None
        The PNG to write (None: none).
    show : bool
        Show the figure in a window.
    """
    if show:
        import matplotlib.pyplot as plt
        fig = figure(result, system, plt.figure(figsize=(11, 6.5)))
    else:
        fig = figure(result, system)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
    if show:
        plt.show()
        plt.close(fig)
