"""Figures: resonance branches as runs of equal stability, two-colour diagrams, lambda1 in the map's title."""

import numpy as np
import pytest
from matplotlib import pyplot as plt
from matplotlib.colors import to_rgba

from gearsym.analysis.continuation import Branch, BranchPoint
from gearsym.analysis.poincare import PoincareSettings, poincare
from gearsym.analysis.spectra import TimeSeriesSettings, timeseries
from gearsym.analysis.bifurcation import bifurcation_diagram
from gearsym.analysis.sweep import SweepSettings
from gearsym.errors import OutputError
from gearsym.plot.bifurcation import plot_bifurcation
from gearsym.plot.poincare import plot_poincare
from gearsym.plot.resonance import plot_resonance, stability_runs
from gearsym.plot.timeseries import plot_timeseries
from tests.scenarios import ode


@pytest.fixture
def figures(monkeypatch):
    """The figures the plot functions close, kept for inspection."""
    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    yield kept
    monkeypatch.undo()
    for fig in kept:
        plt.close(fig)


def branch(id_, multiple, stable):
    pts = [BranchPoint(id_, multiple, 0.5 + 0.1 * k, np.zeros(2), 1.0 + 0.1 * k, np.zeros(2, complex), s)
           for k, s in enumerate(stable)]
    return Branch(id_, multiple, pts)


def test_each_run_of_equal_stability_is_one_polyline_so_the_dashes_show(tmp_path, figures):
    main = branch(0, 1, [True] * 4 + [False] * 3 + [True] * 2)
    sub = branch(1, 2, [True] * 6)
    plot_resonance([main, sub], tmp_path / "r.png")
    ax = figures[0].axes[0]
    drawn = [(tuple(line.get_xdata()), line.get_color(), line.get_linestyle()) for line in ax.lines
             if len(line.get_xdata()) > 1]
    assert [(len(x), c, s) for x, c, s in drawn] == [(4, "black", "-"), (5, "red", "-"), (2, "black", "-"),
                                                      (6, "black", "--")]
    # consecutive runs share their end points: the curve is unbroken
    assert drawn[0][0][-1] == drawn[1][0][0] and drawn[1][0][-1] == drawn[2][0][0]


def test_the_legend_names_only_what_the_figure_shows(tmp_path, figures):
    stable_only = branch(0, 1, [True] * 5)
    plot_resonance([stable_only], tmp_path / "r.png")
    names = [t.get_text() for t in figures[0].axes[0].get_legend().get_texts()]
    assert names == ["stable", "main (1T)"]
    marked = branch(0, 1, [True, True, False, True])
    pts = list(marked.points)
    pts[1] = BranchPoint(0, 1, pts[1].value, np.zeros(2), pts[1].amplitude, np.zeros(2, complex), True,
                         "period-doubling")
    plot_resonance([Branch(0, 1, pts)], tmp_path / "s.png")
    names = [t.get_text() for t in figures[1].axes[0].get_legend().get_texts()]
    assert names == ["stable", "unstable", "main (1T)", "period doubling"]


def test_stability_runs_by_hand():
    pts = branch(0, 1, [False, True, True, True]).points
    assert [(c, [p.stable for p in r]) for c, r in stability_runs(pts)] == [("red", [False, True]),
                                                                              ("black", [True, True, True])]


def test_the_up_and_down_sweeps_are_drawn_in_two_colours(tmp_path, figures):
    table = bifurcation_diagram(ode("deadzone_oscillator"), start=0.75, stop=0.85, step=0.05, sweep="both",
                                ss=SweepSettings(transient=200, record=8, lyapunov_periods=100))
    plot_bifurcation(table, tmp_path / "b.png", title="deadzone")
    ax = figures[0].axes[0]
    samples = [line for line in ax.lines if line.get_marker() == "o"]
    assert len(samples) == 2
    assert to_rgba(samples[0].get_color()) != to_rgba(samples[1].get_color())
    assert sorted(line.get_label() for line in samples) == ["sweep down", "sweep up"]
    assert len(figures[0].axes) == 2 and figures[0].axes[1].get_ylabel() == r"$\lambda_1$ per period"
    outside = sum(1 for p in table.points for s in p.samples if s[0] > 1.0)
    plot_bifurcation(table, tmp_path / "c.png", ylim=(-3.0, 1.0))
    clipped = figures[1].axes[0]
    assert clipped.get_ylim() == (-3.0, 1.0) and 0 < outside
    assert clipped.get_ylabel() == f"$x$ at phase 0 ({outside} samples beyond the range)"   # the state as its symbol


def test_the_map_title_carries_lambda1(tmp_path, figures):
    r = poincare(ode("deadzone_oscillator").with_params(omega=1.2), ps=PoincareSettings(points=100, transient=100))
    plot_poincare(r, tmp_path / "p.png", title="deadzone")
    title = figures[0].axes[0].get_title()
    assert f"{r.lyapunov.exponents_per_period[0]:.4f}" in title and "per period" in title


def test_the_time_series_figure_has_the_four_panels(tmp_path, figures):
    r = timeseries(ode("gate_oscillator"), ts=TimeSeriesSettings(transient=50, duration=10, samples_per_period=32))
    plot_timeseries(r, tmp_path / "t.png")
    assert [ax.get_title() for ax in figures[0].axes] == ["(a) time history", "(b) phase portrait",
                                                         "(c) Poincaré points (11)", "(d) FFT spectrum"]


def test_a_figure_needs_a_figure_suffix(tmp_path):
    r = poincare(ode("gate_oscillator"), ps=PoincareSettings(points=5, transient=10))
    with pytest.raises(OutputError, match="must end in .png, .svg or .pdf"):
        plot_poincare(r, tmp_path / "p.jpg")
