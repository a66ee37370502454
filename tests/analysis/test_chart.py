"""Stability charts: the Duffing cusp chart against resonance curves and an independent classification,
regions from synthetic loci, errors, and the command's table read back."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gearsym.analysis.chart import ChartLocus, ChartSettings, kinds_of, regions_of, stability_chart
from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
from gearsym.analysis.loci import LocusPoint, locus_point
from gearsym.cli.main import main
from gearsym.errors import ParameterError, SettingsError
from tests.scenarios import ODE, ode

DUFFING = str(ODE / "duffing.toml")
BOX = dict(x=("omega", 0.8, 2.2), y=("F", 0.05, 0.4))


@pytest.fixture(scope="module")
def duffing_chart():
    system = ode("duffing")
    return system, stability_chart(system, **BOX, loci=["fold", "pd"],
                                   chart=ChartSettings(seeds=2, subharmonics=(), resolution=80))


def read_x(system, L: ChartLocus, y: float) -> list[float]:
    """Every x of the locus at this y, each corrected onto it from the chord of its bracketing points."""
    found = []
    for a, b in zip(L.points, L.points[1:]):
        if (a.y - y) * (b.y - y) <= 0 and a.y != b.y:
            w = (y - a.y) / (b.y - a.y)
            P = locus_point(system, kind=L.kind, x="omega", y="F", start=(a.x + w * (b.x - a.x), y),
                            state=a.state + w * (b.state - a.state), multiple=L.multiple)
            found.append(P.x)
    return sorted(found)


def strobe_period(omega: float, F: float, p: dict, periods: int = 600, last: int = 8) -> int:
    """Independent classification: scipy's DOP853 from rest, the last stroboscopic points' period (or 0)."""
    def rhs(t, u):
        x, v = u
        return [v, -2 * p["zeta"] * v - p["alpha"] * x - p["beta"] * x**3 + F * np.cos(omega * t)]

    T = 2 * np.pi / omega
    times = T * np.arange(periods - last, periods + 1)
    sol = solve_ivp(rhs, (0.0, times[-1]), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12, t_eval=times)
    P = sol.y.T
    for n in (1, 2, 3, 4):
        if np.max(np.abs(P[n:] - P[:-n])) < 1e-6 * (1 + np.max(np.abs(P))):
            return n
    return 0


@pytest.mark.slow
def test_duffing_chart_has_one_fold_locus_through_both_seeding_curves_with_its_cusp(duffing_chart):
    system, chart = duffing_chart
    assert chart.complete
    assert [(L.kind, L.multiple) for L in chart.loci] == [("fold", 1)]
    (L,) = chart.loci
    assert [p.label for p in L.codim2] == ["cusp"]
    # both seeds of the second curve lie on the locus traced from the first: not traced again
    notes = [s.note for s in chart.seeds]
    assert notes.count("traced as locus 0") == 1 and notes.count("on locus 0, already traced") == 3
    # read at a value of F used by no seed, the locus passes through a plain resonance curve's folds
    F = 0.3
    folds = sorted(p.value for p in resonance_curve(system.with_params(F=F), start=0.8, stop=2.2,
                                                     cont=ContinuationSettings(step=0.05))[0].points
                   if p.label == "fold")
    assert len(folds) == 2
    np.testing.assert_allclose(read_x(system, L, F), folds, atol=1e-6)
    # the box is clipped: every point inside it
    xy = L.xy
    assert xy[:, 0].min() >= 0.8 and xy[:, 0].max() <= 2.2 and xy[:, 1].min() >= 0.05 - 1e-12
    assert xy[:, 1].max() == pytest.approx(0.4, abs=1e-12)


def test_duffing_chart_regions_are_the_cusp_wedge_and_the_rest_labelled_as_an_independent_integration(
        duffing_chart):
    system, chart = duffing_chart
    assert len(chart.regions) == 2
    outside, wedge = chart.regions       # numbered by size, largest first
    # the wedge's sample point lies between the two folds at its own F, the other one outside them
    (L,) = chart.loci
    lo, hi = read_x(system, L, wedge.y)
    assert lo < wedge.x < hi
    folds_there = read_x(system, L, outside.y) if outside.y > L.codim2[0].y else []
    assert not folds_there or not folds_there[0] < outside.x < folds_there[1]
    for region in chart.regions:
        n = strobe_period(region.x, region.y, system.params)
        assert n and region.label == f"period-{n}" and region.period == n


def test_regions_of_a_line_and_a_circle():
    """A vertical line splits the unit box in two; a circle inside adds its disc."""
    def locus(xy) -> ChartLocus:
        return ChartLocus(0, "fold", 1, tuple(LocusPoint(float(x), float(y), np.zeros(1), np.zeros(1))
                                              for x, y in xy))

    line = locus([(0.3, 0.0), (0.3, 1.0)])
    region_map, samples = regions_of([line], ((0.0, 1.0), (0.0, 1.0)), resolution=50, min_region=0.01)
    assert len(samples) == 2
    (xa, _, na), (xb, _, nb) = samples
    assert na > nb and xa > 0.3 > xb            # the larger part, right of the line, first
    assert na + nb + 50 == 2500                 # one column of walls
    t = np.linspace(0, 2 * np.pi, 200)
    circle = locus(np.column_stack([0.7 + 0.2 * np.cos(t), 0.5 + 0.2 * np.sin(t)]))
    region_map, samples = regions_of([line, circle], ((0.0, 1.0), (0.0, 1.0)), resolution=50, min_region=0.01)
    assert len(samples) == 3
    disc = [s for s in samples if np.hypot(s[0] - 0.7, s[1] - 0.5) < 0.2]
    assert len(disc) == 1 and disc[0][2] == pytest.approx(np.pi * 0.2**2 * 2500, rel=0.25)
    assert region_map.shape == (50, 50) and set(np.unique(region_map)) == {-1, 0, 1, 2}


def test_locus_kinds_by_short_and_long_names():
    assert kinds_of(["ns", "pd", "fold", "period-doubling"]) == ("fold", "period-doubling", "neimark-sacker")
    with pytest.raises(SettingsError, match=r"'hopf' is not a locus kind"):
        kinds_of(["hopf"])


@pytest.mark.parametrize("kwargs, error, message", [
    ({"x": ("nope", 1.0, 2.0)}, ParameterError, r"--x 'nope' is not a parameter"),
    ({"x": ("F", 1.0, 2.0)}, ParameterError, r"the two axes vary the same parameter 'F'"),
    ({"x": ("omega", 1.0, 1.0)}, SettingsError, r"x: the range must not be empty"),
    ({"loci": ["fold", "flip"]}, SettingsError, r"'flip' is not a locus kind"),
])
def test_bad_chart_requests_are_refused(kwargs, error, message):
    args = dict(BOX) | kwargs
    with pytest.raises(error, match=message):
        stability_chart(ode("duffing"), **args)


def test_chart_settings_are_checked():
    with pytest.raises(SettingsError, match=r"subharmonics") as err:
        ChartSettings(seeds=0, subharmonics=(3,))
    assert len(err.value.problems) == 2


def test_the_chart_command_writes_a_table_read_back_by_dictreader(tmp_path, capsys):
    out, fig = tmp_path / "c.csv", tmp_path / "c.png"
    code = main(["chart", DUFFING, "--x", "omega", "0.8", "2.2", "--y", "F", "0.2", "0.4", "--loci", "fold",
                 "--seeds", "1", "--subharmonics", "", "--resolution", "40", "--quiet", "--out", str(out),
                 "--plot", str(fig)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["locus", "kind", "multiple", "point", "omega", "F", "codim2"]
    # above the cusp (F = 0.115) the two fold branches leave the box's lower edge apart: two loci
    assert {r["kind"] for r in rows} == {"fold"} and {r["locus"] for r in rows} == {"0", "1"}
    assert all(0.2 - 1e-12 <= float(r["F"]) <= 0.4 + 1e-12 for r in rows)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["kind"] == "stability chart" and meta["rows"] == len(rows) and meta["complete"] is True
    assert [r["label"] for r in meta["regions"]] == ["period-1"] * 3   # left of, between and right of the folds
    assert captured.out.splitlines()[0].startswith("locus 0: fold (1T)")
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_chart_command_errors_one_line_each(capsys):
    code = main(["chart", DUFFING, "--x", "omega", "1", "1", "--y", "F", "x", "0.4", "--loci", "fold,hopf",
                 "--seeds", "0", "--lyapunov-periods", "5", "--plot", "c.gif"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert lines[0] == "gearsym: error: 6 problems:" and len(lines) == 7
    for text in ("--x A and B must differ, not both 1", "--y A must be a number, not 'x'",
                 "--loci 'hopf' is not a locus kind (fold, pd, ns, grazing)", "--seeds must be a whole number",
                 "--lyapunov-periods must be 0 (none) or a whole number of periods in [20, ", "c.gif"):
        assert any(text in line for line in lines), text


def test_chart_command_checks_the_parameter_names_after_loading(capsys):
    code = main(["chart", DUFFING, "--x", "omeg", "1", "2", "--y", "G", "0.1", "0.4", "--y0", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--x 'omeg' is not a parameter of duffing" in err and "--y 'G' is not a parameter of duffing" in err
    assert "--y0 needs 2 numbers (x, xd), not 1" in err


def test_a_seed_located_loosely_by_its_resonance_curve_is_still_found_on_its_locus(duffing_chart):
    """A resonance curve places a bifurcation less tightly than the locus equations: the seed is corrected
    onto its own locus before it is compared, so the same locus is not traced twice."""
    from dataclasses import replace

    from gearsym.analysis import chart_seeds
    from gearsym.engine.settings import Settings

    system, chart = duffing_chart
    (L,) = chart.loci
    seed = next(s for s in chart.seeds if s.note == "on locus 0, already traced")
    loose = replace(seed, x=seed.x + 1e-3)   # 1e-3 off: far beyond same_tol = 1e-5
    names, settings, tol = ("omega", "F"), Settings(), ChartSettings().same_tol
    assert not chart_seeds.on_locus(system, L, names, loose, settings, tol)
    corrected = chart_seeds.corrected_x(system, loose, names, settings)
    assert corrected == pytest.approx(seed.x, abs=1e-6)
    assert chart_seeds.on_locus(system, L, names, loose, settings, tol, corrected)


def test_a_continuation_that_runs_onto_a_traced_locus_is_not_kept_twice(duffing_chart):
    from gearsym.analysis import chart_seeds
    from gearsym.engine.settings import Settings

    system, chart = duffing_chart
    (L,) = chart.loci
    seed = chart.seeds[0]
    names, tol = ("omega", "F"), ChartSettings().same_tol
    # the same points continued again: found to be locus 0
    assert chart_seeds.duplicate(system, [L], seed, L.points, names, Settings(), tol) is L
    # the same kind on another curve of the plane: kept
    shifted = [LocusPoint(p.x + 0.2, p.y, p.state, p.multipliers) for p in L.points]
    assert chart_seeds.duplicate(system, [L], seed, shifted, names, Settings(), tol) is None
