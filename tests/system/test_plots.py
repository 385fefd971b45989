"""`dynplat plot`'s layouts, checked on the matplotlib objects of figures drawn from small
synthetic results: panels and tags, axis labels with units, the run's time span, the
residual on its own autoscaled axis, the true M_P and J_P, nothing clipped or overlapping."""
import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from dynplat_fmu.cli import main
from dynplat_fmu.plots import IDENTIFICATION, MOTION, figure
from dynplat_fmu.scenarios import scenarios
from dynplat_fmu.ssp.model import System

M_P, J_P = 9.1392, 0.37326      # Table 1, kg and kg m^2
PAYLOAD, PAYLOAD_TIME = 2.0, 10.0  # fig12: a centred 2 kg payload at 10 s (no inertia about the centroid)
BASE_Y, BASE_PHI, RESIDUAL_X, RESIDUAL_THETA = 0.01, np.radians(2), 2.3e-4, 1e-4


def synthetic(stop_time: float, n: int = 4001) -> dict:
    """Base 10 mm / 2 deg at 6 rad/s; the platform follows it for the first third of the run,
    then moves by a residual of 0.23 mm / 0.1 mrad; estimates converging from -20 %."""
    t = np.linspace(0.0, stop_time, n)
    s = np.sin(6 * t)
    follows = t < stop_time / 3
    return {"time": t, "BaseMotion.y": BASE_Y * s, "BaseMotion.phi": BASE_PHI * s,
            "Platform.x": np.where(follows, BASE_Y * s, RESIDUAL_X * np.sin(6 * t + 1)),
            "Platform.theta": np.where(follows, BASE_PHI * s, RESIDUAL_THETA * np.sin(6 * t + 2)),
            "SystemIdentification.M_P_est": M_P * (1 - 0.2 * np.exp(-t)),
            "SystemIdentification.J_P_est": J_P * (1 - 0.2 * np.exp(-t))}


def drawn(result, system):
    fig = figure(result, system)
    FigureCanvasAgg(fig).draw()
    return fig


def panels(fig):
    return [ax for ax in fig.axes if ax.get_subplotspec() is not None]


def legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


@pytest.mark.parametrize("name", MOTION)
def test_motion_figures(name):
    system = scenarios()[name]
    result = synthetic(system.stop_time)
    t = result["time"]
    fig = drawn(result, system)
    axes = panels(fig)
    assert len(axes) == 4
    full, zoom = [axes[0], axes[2]], [axes[1], axes[3]]
    assert [ax.get_title(loc="left")[:3] for ax in full] == ["(a)", "(b)"]
    for ax, unit in zip(full, ("[mm]", "[mrad]")):
        assert ax.get_xlim() == (t[0], t[-1])
        assert unit in ax.get_ylabel()
    for ax, column, scale, unit in zip(zoom, ("Platform.x", "Platform.theta"), (1e3, 1e3), ("[mm]", "[mrad]")):
        assert unit in ax.get_ylabel() and ax.get_xlim()[1] == t[-1]
        window = result[column][t >= ax.get_xlim()[0]] * scale
        low, high = ax.get_ylim()
        assert low <= window.min() and window.max() <= high
        assert high - low <= 1.2 * np.ptp(window)   # its own scale, not the base's (40 times larger)
    assert axes[-1].get_xlabel() == "time $t$ [s]"
    texts = legend_texts(fig)
    for symbol, unit in ((r"$x$", "mm"), (r"$y$", "mm"), (r"$\theta$", "mrad"), (r"$\varphi$", "mrad")):
        assert any(symbol in text and f"[{unit}]" in text for text in texts), (symbol, texts)


def _truth_line(ax):
    return next(line for line in ax.get_lines() if line.get_label().startswith("true"))


@pytest.mark.parametrize("name", IDENTIFICATION)
def test_identification_figures_show_the_truth(name):
    system = scenarios()[name]
    result = synthetic(system.stop_time)
    t = result["time"]
    fig = drawn(result, system)
    mass, inertia = panels(fig)
    assert mass.get_title(loc="left").startswith("(a)") and inertia.get_title(loc="left").startswith("(b)")
    payload = PAYLOAD * (t >= PAYLOAD_TIME) if name == "fig12" else 0 * t
    np.testing.assert_allclose(_truth_line(mass).get_ydata(), M_P + payload, rtol=1e-12)
    np.testing.assert_allclose(_truth_line(inertia).get_ydata(), J_P, rtol=1e-12)
    for ax, column, unit in ((mass, "SystemIdentification.M_P_est", "[kg]"),
                             (inertia, "SystemIdentification.J_P_est", "[kg m$^2$]")):
        assert ax.get_xlim() == (t[0], t[-1]) and unit in ax.get_ylabel()
        low, high = ax.get_ylim()
        assert low < result[column][0] and high > _truth_line(ax).get_ydata().max()
    texts = legend_texts(fig)
    assert any(r"\hat{M}_\mathrm{P}" in s and "[kg]" in s for s in texts)
    assert any(r"J_\mathrm{P}" in s and "[kg m$^2$]" in s for s in texts)


def test_a_result_of_no_known_layout_gets_one_panel_per_column():
    system = System("custom", "a vendor's system", [], [], 0.0, 3.0, 1 / 1500, [])
    t = np.linspace(0.0, 3.0, 301)
    fig = drawn({"time": t, "ControlSum.V1": np.sin(t), "Vendor.signal": np.cos(t)}, system)
    axes = panels(fig)
    assert len(axes) == 2 and all(ax.get_xlim() == (0.0, 3.0) for ax in axes)
    assert "[V]" in axes[0].get_ylabel() and [ax.get_title(loc="left")[:3] for ax in axes] == ["(a)", "(b)"]


def test_a_full_system_gets_motion_and_identification_rows():
    system = scenarios()["DynamicPlatform"]
    fig = drawn(synthetic(system.stop_time), system)
    titles = [ax.get_title(loc="left")[:3] for ax in panels(fig) if ax.get_title(loc="left")[:1] == "("]
    assert titles == ["(a)", "(b)", "(c)", "(d)"]


@pytest.mark.parametrize("name", ["fig10", "fig11", "fig12", "sea"])
def test_no_text_is_clipped_or_overlaps(name):
    system = scenarios()[name]
    fig = drawn(synthetic(system.stop_time), system)
    renderer = fig.canvas.get_renderer()
    page = fig.bbox
    labels = [fig._suptitle]
    for ax in fig.axes:
        labels += [ax.title, ax._left_title, ax.yaxis.label, ax.xaxis.label]
        if ax.get_legend():
            labels.append(ax.get_legend())
        for child in ax.child_axes:   # the switching instants' labels
            labels += [t for t in child.xaxis.get_ticklabels() if t.get_text()]
    boxes = [(a, a.get_window_extent(renderer)) for a in labels if a.get_visible() and
             (not hasattr(a, "get_text") or a.get_text())]
    for artist, box in boxes:
        assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1, \
            f"clipped: {getattr(artist, 'get_text', lambda: artist)()}"
    for (a, box_a), (b, box_b) in itertools.combinations(boxes, 2):
        assert not box_a.overlaps(box_b), (getattr(a, "get_text", lambda: a)(), getattr(b, "get_text", lambda: b)())


def test_plot_command_writes_the_png(tmp_path):
    result = synthetic(20.0, 201)
    csv = tmp_path / "r.csv"
    names = list(result)
    np.savetxt(csv, np.column_stack([result[n] for n in names]), delimiter=",",
               header=",".join(f'"{n}"' for n in names), comments="")
    assert main(["plot", str(csv), "--scenario", "fig10", "--output", str(tmp_path / "fig10.png")]) == 0
    assert (tmp_path / "fig10.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
