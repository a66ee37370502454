"""Every figure type in the one style (gearsym/plot/style.py): it renders, its axes are labelled, every text is in
the one font family, the title names the model, it draws as many points as the result holds, and no legend or text
lies over more than COVER_BOUND of an axes' data (region labels of a chart lie in their regions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

import gearsym
from gearsym.plot.style import FAMILY, symbol
from tests.scenarios import ODE

TITLE = "Hardening Duffing oscillator"
COVER_BOUND = 0.03
"""The largest fraction of an axes' data points (line vertices, lines sampled every 2 pixels, image cells) that may
lie under a legend or a text: docs/cli.md ("Figures") states it."""


@pytest.fixture(scope="module")
def duffing():
    return gearsym.load_system(str(ODE / "duffing.toml"), backend="c")


def check_style(fig, *, title: str = TITLE) -> None:
    data_axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    for ax in data_axes:   # a panel sharing its x axis with one below is labelled there
        xlabel = ax.get_xlabel() or any(o.get_xlabel() for o in ax.get_shared_x_axes().get_siblings(ax))
        assert xlabel and ax.get_ylabel(), f"an axis without a label in {ax.get_title()!r}"
    fig.canvas.draw()
    families = {t.get_fontname() for t in fig.findobj(lambda a: hasattr(a, "get_fontname")) if t.get_text()}
    assert families == {FAMILY}, families
    titles = [fig._suptitle.get_text() if fig._suptitle else ""] + [ax.get_title() for ax in fig.axes]
    assert any(title in t for t in titles), titles
    for name, fraction in covered(fig).items():
        assert fraction <= COVER_BOUND, f"{fraction:.1%} of the data of {name!r} lies under a legend or a text"


def renderer_of(fig):
    """A renderer of ``fig`` as drawn now (a saved figure is closed: it gets a canvas of its own)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def data_points(ax) -> np.ndarray:
    """The display coordinates of what ``ax`` plots inside it: every vertex, the points along each drawn line every
    2 pixels, the centre of each image cell."""
    found = []
    for line in ax.get_lines():
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        found.append(xy)
        if line.get_linestyle() not in ("None", "", " ") and len(xy) > 1:
            for a, b in zip(xy[:-1], xy[1:]):
                n = int(np.hypot(*(b - a)) // 2)
                if n:
                    found.append(a + np.outer(np.arange(1, n + 1) / (n + 1), b - a))
    for image in ax.get_images():
        x0, x1, y0, y1 = image.get_extent()
        ny, nx = image.get_array().shape[:2]
        X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx, y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny)
        found.append(ax.transData.transform(np.column_stack([X.ravel(), Y.ravel()])))
    P = np.vstack(found) if found else np.zeros((0, 2))
    frame = ax.get_window_extent()
    inside = ((P[:, 0] >= frame.x0 - 0.5) & (P[:, 0] <= frame.x1 + 0.5) & (P[:, 1] >= frame.y0 - 0.5)
              & (P[:, 1] <= frame.y1 + 0.5))
    return P[inside]


def covered(fig) -> dict[str, float]:
    """For each data axes (by its title or number), the fraction of its data points under a legend or a text."""
    renderer = renderer_of(fig)
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    boxes = [lg.get_window_extent(renderer) for lg in legends]
    in_legends = {id(t) for lg in legends for t in lg.findobj(Text)}
    for t in fig.findobj(Text):
        if t.get_visible() and t.get_text().strip() and id(t) not in in_legends:
            patch = t.get_bbox_patch()
            boxes.append((patch if patch is not None else t).get_window_extent(renderer))
    out = {}
    for k, ax in enumerate(fig.axes):
        P = data_points(ax)
        if ax.get_label() == "<colorbar>" or not len(P):
            continue
        under = np.zeros(len(P), dtype=bool)
        for b in boxes:
            under |= (P[:, 0] >= b.x0) & (P[:, 0] <= b.x1) & (P[:, 1] >= b.y0) & (P[:, 1] <= b.y1)
        out[ax.get_title() or f"axes {k}"] = float(under.mean())
    return out


def test_the_cover_check_sees_a_legend_over_the_data():
    fig = Figure(figsize=(4, 3))
    ax = fig.subplots()
    X, Y = np.meshgrid(np.linspace(0, 1, 21), np.linspace(0, 1, 21))
    ax.plot(X.ravel(), Y.ravel(), "o", ls="")
    ax.plot([0, 1], [0.5, 0.5], "-", label="a line across the middle")
    ax.legend(loc="center", fontsize=12)
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.05, 1.05)
    box = ax.get_legend().get_window_extent(renderer_of(fig)).transformed(ax.transData.inverted())
    grid = np.mean((X >= box.x0) & (X <= box.x1) & (Y >= box.y0) & (Y <= box.y1))   # counted in data units
    fraction = covered(fig)["axes 0"]
    assert grid > COVER_BOUND and fraction > COVER_BOUND   # the check fails such a figure
    ax.get_legend().remove()
    assert covered(fig)["axes 0"] == 0.0


def points_drawn(ax) -> int:
    return sum(len(line.get_xdata()) for line in ax.get_lines())


def test_symbols_of_names():
    assert symbol("omega") == r"$\omega$" and symbol("x_m_d") == r"$\dot{x}_{m}$"
    assert symbol("a b") == "a b" and symbol("cost$") == r"cost\$"


def test_resonance_figure(duffing, drawn, tmp_path):
    from gearsym.plot.resonance import MARKERS, plot_resonance

    curve = gearsym.resonance_curve(duffing, start=1.0, stop=1.6)
    plot_resonance(curve, tmp_path / "r.png", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    ax = fig.axes[0]
    assert ax.get_xlabel() == r"$\omega$"
    marked = [p for br in curve for p in br.points if p.label in MARKERS]
    markers = [line for line in ax.get_lines() if line.get_linestyle() == "None"]
    assert len(markers) == len(marked) >= 1   # one marker per fold (and any other labelled point)
    curves = [line for line in ax.get_lines() if line.get_linestyle() != "None"]
    # consecutive runs share an end point: the points drawn are the points plus one per extra run
    assert sum(len(line.get_xdata()) for line in curves) == sum(len(br.points) for br in curve) + len(curves) - len(curve)


def test_bifurcation_figure(duffing, drawn, tmp_path):
    from gearsym.plot.bifurcation import plot_bifurcation

    table = gearsym.bifurcation_diagram(duffing, start=1.0, stop=1.2, step=0.1,
                                        ss=gearsym.SweepSettings(transient=20, record=4, lyapunov_periods=0),
                                        cs=gearsym.ClassifySettings(max_period=2))
    plot_bifurcation(table, tmp_path / "b.png", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    assert points_drawn(fig.axes[0]) == sum(len(p.samples) for p in table.points) == 12
    assert len(fig.axes[1].get_lines()[0].get_xdata()) == len(table.points)


def test_poincare_figure(duffing, drawn, tmp_path):
    from gearsym.plot.poincare import plot_poincare

    r = gearsym.poincare(duffing, ps=gearsym.PoincareSettings(points=7, transient=10, lyapunov=False))
    plot_poincare(r, tmp_path / "p.png", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    ax = fig.axes[0]
    assert points_drawn(ax) == 7 and ax.get_xlabel() == "$x$" and ax.get_ylabel() == r"$xd$"


def test_timeseries_figure(duffing, drawn, tmp_path):
    from gearsym.plot.timeseries import plot_timeseries

    ts = gearsym.timeseries(duffing, ts=gearsym.TimeSeriesSettings(transient=10, duration=8))
    plot_timeseries(ts, tmp_path / "t.png", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    assert len(fig.axes) == 4
    assert len(fig.axes[1].get_lines()[0].get_xdata()) == len(ts.t)   # the phase portrait: every sample
    assert points_drawn(fig.axes[2]) == len(ts.poincare) >= 8


def test_map_figure(drawn, tmp_path):
    from gearsym.plot.plane import plot_plane

    values = np.array([[-0.2, 0.1, np.nan], [-0.05, 0.3, 0.0]])
    labels = [["period-1", "chaotic", ""], ["period-2", "chaotic", "quasi-periodic"]]
    plot_plane([1.0, 1.1, 1.2], [0.2, 0.3], values, labels, tmp_path / "m.png", xparam="omega", yparam="F",
               quantity="lambda1", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    left, right = fig.axes[0], fig.axes[1]
    image = left.get_images()[0]
    assert image.norm.vmin == -image.norm.vmax == -0.3 and image.norm(0.0) == 0.5   # diverging, centred on 0
    legend = right.get_legend()
    colours = [tuple(h.get_facecolor()) for h in legend.legend_handles]
    assert len(colours) == 5 == len(set(colours))   # every motion label its own colour


def test_a_regime_map_has_one_fixed_colour_per_regime(drawn, tmp_path):
    """The colour of single-sided is the same whether or not the map also holds double-sided points."""
    from matplotlib.colors import to_rgba

    from gearsym.plot.plane import plot_plane
    from gearsym.plot.style import REGIME_SHADES

    labels = [["period-1", "period-1"]]
    for k, values in enumerate((np.array([[0.0, 1.0]]), np.array([[1.0, 2.0]]))):
        plot_plane([1.0, 1.1], [0.2], values, labels, tmp_path / f"r{k}.png", xparam="omega", yparam="F",
                   quantity="regime")
        image = drawn[-1].axes[0].get_images()[0]
        assert tuple(image.cmap(image.norm(1.0))) == to_rgba(REGIME_SHADES["single-sided"])
        bar = drawn[-1].axes[-1]
        assert [t.get_text() for t in bar.get_yticklabels()] == ["no-impact", "single-sided", "double-sided"]


def test_basins_figure(duffing, drawn, tmp_path):
    from gearsym.analysis.basins import BasinSettings, basins
    from gearsym.plot.basins import plot_basins

    result = basins(duffing, grid=(("x", -2.0, 2.0, 3), ("xd", -2.0, 2.0, 2)),
                    bs=BasinSettings(transient=20, record=4, settle=0, lyapunov_periods=0))
    plot_basins(result, tmp_path / "basins.png", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    ax = fig.axes[0]
    assert ax.get_images()[0].get_array().shape == result.index.shape
    cycles = sum(len(a.cycle) for a in result.attractors if a.cycle is not None)
    shots = sum(1 for a in result.attractors if a.cycle is not None and a.shooting_state is not None)
    assert points_drawn(ax) == cycles + shots


def test_chart_figure(duffing, drawn, tmp_path):
    from gearsym.analysis.chart import ChartSettings, stability_chart
    from gearsym.plot.chart import plot_chart

    chart = stability_chart(duffing, x=("omega", 0.8, 2.2), y=("F", 0.2, 0.4), loci=["fold"],
                            chart=ChartSettings(seeds=1, subharmonics=(), resolution=20, transient=50, lyapunov_periods=50))
    plot_chart(chart, tmp_path / "c.png", title=TITLE)
    (fig,) = drawn
    check_style(fig)
    ax = fig.axes[0]
    loci = [line for line in ax.get_lines() if line.get_linestyle() != "None"]
    assert len(loci) == len(chart.loci) and [len(line.get_xdata()) for line in loci] == [len(L.points) for L in chart.loci]
    labels = [t for t in ax.texts if t.get_bbox_patch() is not None]   # the region labels (in region order)
    assert [t.get_text() for t in labels] == [r.label for r in chart.regions] and len(labels) >= 2
    assert sum(label_in_region(ax, t, chart, r.id) for t, r in zip(labels, chart.regions)) >= 1


def label_in_region(ax, text, chart, region: int) -> bool:
    """The label's anchor lies in its region; where a box of its size fits in the region (searched over every cell,
    by brute force), every raster cell under the label is the region's. Returns whether it fits."""
    grid = chart.region_map
    ny, nx = grid.shape
    (xlo, xhi), (ylo, yhi) = sorted(chart.x[1:]), sorted(chart.y[1:])
    x, y = text.get_position()
    assert grid[int((y - ylo) / (yhi - ylo) * ny), int((x - xlo) / (xhi - xlo) * nx)] == region
    box = text.get_bbox_patch().get_window_extent(renderer_of(ax.figure)).transformed(ax.transData.inverted())
    u0, u1 = (box.x0 - xlo) / (xhi - xlo) * nx, (box.x1 - xlo) / (xhi - xlo) * nx   # in cells
    v0, v1 = (box.y0 - ylo) / (yhi - ylo) * ny, (box.y1 - ylo) / (yhi - ylo) * ny
    hx, hy = (u1 - u0) / 2, (v1 - v0) / 2

    def fits(iy, ix) -> bool:
        a, b = math.floor(ix + 0.5 - hx), math.floor(ix + 0.5 + hx)
        c, d = math.floor(iy + 0.5 - hy), math.floor(iy + 0.5 + hy)
        return a >= 0 and c >= 0 and b < nx and d < ny and bool(np.all(grid[c:d + 1, a:b + 1] == region))

    somewhere = any(fits(iy, ix) for iy in range(ny) for ix in range(nx) if grid[iy, ix] == region)
    if somewhere:
        under = grid[math.floor(v0):math.floor(v1) + 1, math.floor(u0):math.floor(u1) + 1]
        assert under.shape == (math.floor(v1) - math.floor(v0) + 1, math.floor(u1) - math.floor(u0) + 1)   # inside
        assert np.all(under == region), f"the label of region {region} reaches over its boundary"
    return somewhere


def test_the_reproduction_figures(duffing, drawn, tmp_path):
    from types import SimpleNamespace

    from gearsym.reproduce.plots import plot_family, plot_intervals, plot_spectra

    curve = gearsym.resonance_curve(duffing, start=1.0, stop=1.6)
    plot_family([SimpleNamespace(branches=list(curve))], ["F = 0.3"], tmp_path / "f.png", title=TITLE)
    table = gearsym.bifurcation_diagram(duffing, start=1.0, stop=1.2, step=0.1,
                                        ss=gearsym.SweepSettings(transient=20, record=4, lyapunov_periods=0),
                                        cs=gearsym.ClassifySettings(max_period=2))
    plot_intervals([table], [0.05], tmp_path / "i.png", title=TITLE)
    values, frequency = np.array([1.0, 1.1, 1.2]), np.array([0.0, 0.5, 1.0, 1.5])
    spectrum = np.array([[1e-5, 1e-3, 1.0, 1e-2]] * 3)
    plot_spectra(SimpleNamespace(job={"param": "omega"}, values=values, amplitude=np.array([1.0, 1.2, 1.1]),
                                 frequency=frequency, spectrum=spectrum), tmp_path / "s.png", title=TITLE)
    family, intervals, spectra = drawn
    for fig in drawn:
        check_style(fig)
    assert sum(len(line.get_xdata()) for line in family.axes[0].get_lines()) >= sum(len(br.points) for br in curve)
    image = spectra.axes[1].get_images()[0]
    assert image.get_array().shape == (4, 3)   # frequency by parameter value
    assert any(ax.get_label() == "<colorbar>" for ax in spectra.axes)   # the map has its colorbar
