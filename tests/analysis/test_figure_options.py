"""The figure options of every plot function: keyword-only ``title``, ``size`` (inches) and ``style`` (paper, screen),
checked all at once before anything is drawn or written (gearsym/plot/style.py)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import numpy as np
import pytest
from matplotlib.image import imread

import gearsym.plot
from gearsym.errors import FigureOptionError
from gearsym.plot.plane import plot_plane
from gearsym.plot.style import look, styled


def plot_functions():
    """Every ``plot_*`` function of gearsym.plot's modules and of the reproduction's composite figures."""
    modules = [importlib.import_module(f"gearsym.plot.{m.name}") for m in pkgutil.iter_modules(gearsym.plot.__path__)]
    modules.append(importlib.import_module("gearsym.reproduce.plots"))
    found = {f"{m.__name__}.{name}": f for m in modules for name, f in vars(m).items()
             if name.startswith("plot_") and inspect.isfunction(f) and f.__module__ == m.__name__}
    assert len(found) >= 10
    return found


FUNCTIONS = plot_functions()


def plane(path, **options):
    values = np.array([[-0.2, 0.1, np.nan], [-0.05, 0.3, 0.0]])
    labels = [["period-1", "chaotic", ""], ["period-2", "chaotic", "quasi-periodic"]]
    return plot_plane([1.0, 1.1, 1.2], [0.2, 0.3], values, labels, path, xparam="omega", yparam="F",
                      quantity="lambda1", **options)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_every_plot_function_takes_the_three_options_as_keywords(name):
    parameters = inspect.signature(FUNCTIONS[name]).parameters
    for option, default in (("title", ""), ("size", None), ("style", "paper")):
        assert parameters[option].kind is inspect.Parameter.KEYWORD_ONLY, (name, option)
        assert parameters[option].default == default, (name, option)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_bad_options_are_refused_before_the_data_is_read_and_nothing_is_written(name, tmp_path):
    path = tmp_path / "f.png"
    positional = [p for p in inspect.signature(FUNCTIONS[name]).parameters.values()
                  if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD and p.default is inspect.Parameter.empty]
    arguments = [None] * (len(positional) - 1) + [path]   # no data at all: the options fail first
    required = {p.name: "omega" for p in inspect.signature(FUNCTIONS[name]).parameters.values()
                if p.kind is inspect.Parameter.KEYWORD_ONLY and p.default is inspect.Parameter.empty}
    with pytest.raises(FigureOptionError, match=r"3 problems:\n  - title must be one line of printable .*\n"
                                                r"  - width must be a number of inches in \[1, 20\], not 0\n"
                                                r"  - style must be 'paper' or 'screen', not 'poster'"):
        FUNCTIONS[name](*arguments, title="two\nlines", size=(0, 4), style="poster", **required)
    assert not path.exists()


@pytest.mark.parametrize("size, problem", [
    ((3, float("nan")), "height must be a finite number of inches, not nan"),
    ((21, 3), r"width must be a number of inches in \[1, 20\], not 21"),
    ((3, -1), r"height must be a number of inches in \[1, 20\], not -1"),
    ((True, 3), "width must be a number of inches, not 'True'"),
    ("4x3", r"size must be \(width, height\) in inches, not '4x3'"),
    ((3, 4, 5), r"size must be \(width, height\) in inches"),
])
def test_a_size_is_two_finite_numbers_of_inches_within_bounds(size, problem, tmp_path):
    with pytest.raises(FigureOptionError, match=problem):
        plane(tmp_path / "m.png", size=size)
    assert not (tmp_path / "m.png").exists()
    with pytest.raises(FigureOptionError, match="is 401 characters long; at most 400"):
        look(title="x" * 401)


@pytest.mark.parametrize("style, dpi", [("paper", 150), ("screen", 100)])
def test_a_given_size_is_the_canvas_exactly(style, dpi, tmp_path):
    path = plane(tmp_path / "m.png", size=(9.5, 3.6), style=style, title="a map")
    height, width = imread(path).shape[:2]
    assert (width, height) == (round(9.5 * dpi), round(3.6 * dpi))


def test_a_size_too_small_for_what_is_drawn_grows_the_canvas_rather_than_clip_it(drawn, tmp_path):
    path = plane(tmp_path / "m.png", size=(3, 1.2), title="a map with a title far wider than three inches")
    (fig,) = drawn
    height, width = imread(path).shape[:2]
    assert width > 3 * 150   # the title, the legend: all of it is in the file
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    drawn_box = fig.get_tightbbox(canvas.get_renderer())
    assert width / 150 >= drawn_box.width and height / 150 >= drawn_box.height   # nothing drawn is cut off


def test_screen_is_the_same_figure_larger_in_larger_type_and_the_title_is_the_one_given(drawn, tmp_path):
    plane(tmp_path / "p.png", title="Fig. 3: $x$ as text")
    plane(tmp_path / "s.png", title="", style="screen")
    paper, screen = drawn
    assert tuple(screen.get_size_inches()) == pytest.approx(1.25 * paper.get_size_inches())
    assert screen.axes[0].xaxis.label.get_fontsize() > paper.axes[0].xaxis.label.get_fontsize()
    assert {t.get_fontname() for f in drawn for t in f.findobj(lambda a: hasattr(a, "get_fontname"))} == {
        "DejaVu Serif"}   # one family in both styles
    assert paper._suptitle.get_text() == r"Fig. 3: \$x\$ as text"   # text, never mathtext
    assert screen._suptitle is None   # '' is no title


def test_styled_yields_the_look_that_sizes_the_figure():
    with styled(size=(3.3, 2.5), style="screen") as chosen:
        assert chosen.figsize((6.4, 4.6)) == (3.3, 2.5)
    with styled(style="screen") as chosen:
        assert chosen.figsize((6.4, 4.6)) == pytest.approx((8.0, 5.75))
