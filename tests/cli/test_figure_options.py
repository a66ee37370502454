"""``--title``, ``--size W H`` and ``--style paper|screen``: one declaration (gearsym/cli/options.py) taken by every
command that draws a figure, checked before anything is computed, applied by the plot functions."""

from __future__ import annotations

import argparse

import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread

from gearsym.cli import options as o
from gearsym.cli.main import build_parser, main
from tests.scenarios import ODE

DUFFING = str(ODE / "duffing.toml")
POINCARE = ["poincare", DUFFING, "--points", "5", "--transient", "10", "--no-lyapunov"]


def commands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_command_that_draws_takes_the_figure_options_of_the_one_declaration():
    drawing = {name for name, p in commands().items()
               if any("--plot" in a.option_strings for a in p._actions)} | {"demo"}
    assert drawing >= {"resonance", "bifurcation", "poincare", "timeseries", "chart", "basins", "map", "demo"}
    for name, parser in commands().items():
        declared = {getattr(a, "declared", None) for a in parser._actions}
        has = [option in declared for option in o.FIGURE]
        assert all(has) if name in drawing else not any(has), name


@pytest.mark.parametrize("argv, problems", [
    (["--size", "0", "inf", "--title", "two\nlines"],
     ["--title must be one line of printable characters (found U+000A)",
      "--size width must be a number of inches in [1, 20], not 0", "--size height must be a finite number, not 'inf'"]),
    (["--size", "21", "x"], ["--size width must be a number of inches in [1, 20], not 21",
                             "--size height must be a number, not 'x'"]),
    (["--size", "4", "1e-9"], ["--size height must be a number of inches in [1, 20], not 1e-09"]),
    (["--title", "t" * 401], ["--title is 401 characters long; at most 400 are allowed"]),
])
def test_bad_figure_options_are_one_line_each_exit_2_and_nothing_is_written(argv, problems, tmp_path, capsys):
    figure, table = tmp_path / "f.png", tmp_path / "t.csv"
    assert main([*POINCARE, "--plot", str(figure), "--out", str(table), *argv]) == 2
    err = capsys.readouterr().err
    lines = [line.strip().removeprefix("- ") for line in err.splitlines()[1 if len(problems) > 1 else 0:]]
    assert lines == (problems if len(problems) > 1 else [f"gearsym: error: {problems[0]}"]), err
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_style_is_one_line_and_exit_2(tmp_path, capsys):
    assert main([*POINCARE, "--plot", str(tmp_path / "f.png"), "--style", "poster"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--style: invalid choice: 'poster'" in err
    assert list(tmp_path.iterdir()) == []


def test_a_figure_option_without_a_figure_is_refused(tmp_path, capsys):
    assert main([*POINCARE, "--title", "T", "--style", "screen", "--out", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert "--title has no effect without --plot" in err and "--style has no effect without --plot" in err
    assert list(tmp_path.iterdir()) == []


def test_the_figure_options_reach_the_figure(tmp_path, capsys, monkeypatch):
    drawn = []
    real = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: (drawn.append(self), real(self, *a, **k))[1])
    path = tmp_path / "f.png"
    assert main([*POINCARE, "--plot", str(path), "--size", "4", "3", "--style", "screen", "--title", "Fig. 1"]) == 0
    height, width = imread(path).shape[:2]
    assert (width, height) == (400, 300)   # 4 by 3 inches at the screen style's 100 dots per inch
    (fig,) = drawn
    assert fig.axes[0].get_title().split("\n")[0] == "Fig. 1"   # instead of the model's title and its values
    assert "Duffing" not in fig.axes[0].get_title()
    assert fig.axes[0].xaxis.label.get_fontsize() == 11
