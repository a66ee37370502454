"""Stability charts, basin maps and loci: bad requests refused once with every problem, Ctrl-C keeps what was done."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gearsym.analysis.basins as basins_module
import gearsym.analysis.chart_seeds as seeds_module
from gearsym.analysis.basins import BasinSettings, basins, minimal_period, settle
from gearsym.analysis.chart import Chart, ChartSettings, stability_chart
from gearsym.analysis.loci import continue_locus, locus_point
from gearsym.analysis.shooting import shoot
from gearsym.cli.main import main
from gearsym.errors import Interrupted, ParameterError, SettingsError
from tests.scenarios import ode

ODE = Path(__file__).parents[1] / "data" / "ode"
SMALL = ChartSettings(seeds=1, subharmonics=(), resolution=8, transient=10, lyapunov_periods=0)
QUICK = BasinSettings(transient=10, record=4, lyapunov_periods=0)


# --- loci ------------------------------------------------------------------------------------------

def test_locus_point_refuses_a_kind_it_does_not_know():
    # "pd" was taken as a Neimark-Sacker test function and "corrected" to omega = 1.2e8
    with pytest.raises(SettingsError, match=r"kind = 'pd' is not one of fold, period-doubling, neimark-sacker"):
        locus_point(ode("duffing"), kind="pd", x="omega", y="F", start=(1.5, 0.3))


def test_locus_point_checks_like_continue_locus():
    with pytest.raises(SettingsError, match=r"x and y must be two different parameters") as err:
        locus_point(ode("mathieu"), kind="fold", x="q", y="q", start=(1.0, 0.3), fixed_state=True)
    assert any("fixed_state needs the state" in p for p in err.value.problems)
    assert len(err.value.problems) == 2


def test_a_bad_locus_request_is_refused_with_every_problem():
    with pytest.raises(SettingsError) as err:
        continue_locus(ode("duffing"), kind="fold", x="omega", y="F", start=("a", 0.3), direction="up",
                       bounds={"omega": (2.0, 1.0), "q": (0, 1), "F": (np.nan, 1.0)}, locus=SMALL)
    text = "\n".join(err.value.problems)
    for needle in ("start must be two finite numbers", "direction must be a nonzero number",
                   "bounds['omega'] must be two numbers lo < hi", "bounds: 'q' is neither",
                   "bounds['F'] must be two numbers", "locus must be a LocusSettings value"):
        assert needle in text
    assert len(err.value.problems) == 6


def test_a_start_outside_the_bounds_is_refused():
    with pytest.raises(SettingsError, match=r"the start q = 0.3 lies outside bounds\['q'\]"):
        continue_locus(ode("mathieu"), kind="period-doubling", x="a", y="q", start=(1.28, 0.3), state=[0.0, 0.0],
                       fixed_state=True, bounds={"q": (0.4, 0.6)})


# --- chart -----------------------------------------------------------------------------------------

def test_a_bad_chart_request_is_refused_once_with_every_problem():
    with pytest.raises(SettingsError) as err:
        stability_chart(ode("duffing"), x=("omega", 1.0, 1.0), y=("F", 0.2, 0.4), loci=["x"], settings=3,
                        executor=2, log=3)
    text = "\n".join(err.value.problems)
    for needle in ("settings must be a Settings value", "executor must be an Executor value",
                   "log must be a function", "'x' is not a locus kind", "x: the range must not be empty"):
        assert needle in text


def test_the_chart_start_is_checked_before_any_curve(monkeypatch):
    def no_curve(*args, **kwargs):   # pragma: no cover - the failure this test guards against
        raise AssertionError("a resonance curve ran before y0 was checked")

    monkeypatch.setattr(seeds_module, "resonance_curve", no_curve)
    with pytest.raises(ParameterError, match=r"y0: the start state must be 2 finite numbers"):
        stability_chart(ode("duffing"), x=("omega", 0.8, 2.2), y=("F", 0.2, 0.4), y0=[1.0, 2.0, 3.0], chart=SMALL)


def test_a_chart_takes_a_list_box_and_a_kinds_string(monkeypatch):
    calls = []
    monkeypatch.setattr(seeds_module, "resonance_curve", lambda *a, **k: calls.append(k) or [])
    c = stability_chart(ode("duffing"), x=["omega", 0.8, 2.2], y=("F", np.float64(0.2), 0.4), loci="fold,pd",
                        chart=SMALL)
    assert c.x == ("omega", 0.8, 2.2) and c.y == ("F", 0.2, 0.4) and len(calls) == 1 and c.complete


def test_an_interrupted_seeding_curve_gives_the_partial_chart(monkeypatch):
    def interrupted(*args, **kwargs):
        raise Interrupted("interrupted: 3 points traced", partial=[])   # resonance_curve's own partial: branches

    monkeypatch.setattr(seeds_module, "resonance_curve", interrupted)
    with pytest.raises(Interrupted) as err:
        stability_chart(ode("duffing"), x=("omega", 0.8, 2.2), y=("F", 0.2, 0.4), chart=SMALL)
    assert isinstance(err.value.partial, Chart) and not err.value.partial.complete


def test_an_interrupted_chart_command_saves_the_partial_table(monkeypatch, tmp_path, capsys):
    def interrupted(*args, **kwargs):
        raise Interrupted("interrupted: 3 points traced", partial=[])

    monkeypatch.setattr(seeds_module, "resonance_curve", interrupted)
    out = tmp_path / "c.csv"
    code = main(["chart", str(ODE / "duffing.toml"), "--x", "omega", "0.8", "2.2", "--y", "F", "0.2", "0.4",
                 "--seeds", "1", "--resolution", "8", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 130 and "internal error" not in err and "interrupted after 0 loci" in err
    assert json.loads(out.with_suffix(".json").read_text())["complete"] is False


def test_a_huge_resolution_is_refused_up_front(capsys):
    code = main(["chart", str(ODE / "duffing.toml"), "--x", "omega", "0.8", "2.2", "--y", "F", "0.2", "0.4",
                 "--resolution", "4000"])
    assert code == 2 and "--resolution must be a whole number in [8, 2000]" in capsys.readouterr().err
    with pytest.raises(SettingsError, match=r"resolution must be a whole number in \[8, 2000\]"):
        ChartSettings(resolution=4000)


# --- basins ----------------------------------------------------------------------------------------

def test_a_bad_basin_request_is_refused_once_with_every_problem():
    s = ode("duffing")
    with pytest.raises(SettingsError, match=r"grid must be two") as err:
        basins(s, grid=None, y0=[1.0], bs=QUICK, on_cell=5, executor=2)
    assert len(err.value.problems) == 4
    with pytest.raises(SettingsError) as err:
        basins(s, grid=(("q", -1, 1, 2), ("xd", -1, 1, 2)), y0=[1.0], bs=QUICK)
    assert len(err.value.problems) == 2 and "y0: the start state must be 2" in err.value.problems[1]


def test_minimal_period_of_a_cycle():
    a, b = [1.0, 0.0], [2.0, 0.5]
    assert minimal_period(np.array([a, b, a, b, a, b]), 1e-9) == 2
    assert minimal_period(np.array([a, a, a]), 1e-9) == 1
    assert minimal_period(np.array([a, b, b]), 1e-9) == 3


def test_an_unsettled_start_joins_the_period_1_orbit_it_reaches():
    # after 50 periods the samples of this start "repeat every 7"; the orbit shot from them is the period-1
    # orbit, which the basin map had listed a second time as a period-7 attractor
    s = ode("duffing")
    o = settle(s, [-0.3157894736842106, -0.10526315789473695], bs=BasinSettings(transient=50))
    reference = shoot(s, multiple=1)
    assert reference.converged
    assert (o.label, o.period) == ("period-1", 1) and o.cycle.shape == (1, 2)
    assert np.max(np.abs(o.shooting_state - reference.state)) < 1e-6


def test_an_interrupted_basin_map_with_no_cell_done_says_why_nothing_is_saved(monkeypatch, tmp_path, capsys):
    def interrupt(shared, item):
        raise KeyboardInterrupt

    monkeypatch.setattr(basins_module, "_cell", interrupt)
    monkeypatch.setattr(basins_module, "_block", interrupt)   # the C backend's task: a block of cells, in lanes
    code = main(["basins", str(ODE / "duffing.toml"), "--grid", "x", "-1", "1", "2", "--grid", "xd", "-1", "1", "2",
                 "--quiet", "--out", str(tmp_path / "b.csv")])
    err = capsys.readouterr().err
    assert code == 130 and "nothing saved (no cell finished)" in err and "no --out" not in err


BASINS = ["basins", str(ODE / "linear_oscillator.toml"), "--grid", "x", "-1", "1", "2", "--grid", "xd", "-1", "1",
          "2", "--transient", "20", "--record", "4", "--lyapunov-periods", "0", "--quiet"]


def _gearsym(args, **kwargs):
    return subprocess.run([sys.executable, "-m", "gearsym.cli.main", *args], capture_output=True, text=True,
                          timeout=300, **kwargs)


def test_two_workers_end_quietly_with_the_same_table(tmp_path):
    one = _gearsym([*BASINS, "--out", str(tmp_path / "one.csv")])
    two = _gearsym([*BASINS, "--out", str(tmp_path / "two.csv"), "--workers", "2"])
    assert one.returncode == two.returncode == 0
    assert "Traceback" not in two.stderr and "KeyboardInterrupt" not in two.stderr
    assert (tmp_path / "one.csv").read_text() == (tmp_path / "two.csv").read_text()


def test_a_closed_standard_output_keeps_the_table(tmp_path):
    out = tmp_path / "b.csv"
    p = subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", *BASINS, "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()   # gearsym basins ... | head -0
    p.wait(timeout=300)
    p.stderr.close()
    assert p.returncode == 141
    assert out.exists() and json.loads(out.with_suffix(".json").read_text())["complete"] is True
