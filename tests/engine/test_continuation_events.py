"""Events and step control of the continuation core: Neimark-Sacker points against an independent monodromy,
their place in summaries and figures, and the core on a curve known in closed form."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import pyplot as plt
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from gearsym.analysis.continuation import ContinuationSettings
from gearsym.analysis.loci import LocusSettings
from gearsym.analysis.pathfollow import EndReason, PathProblem, StepControl, TestFunction, follow
from gearsym.cli.main import main
from tests.scenarios import ODE, fd_monodromy

VDP = ODE / "van_der_pol.toml"   # x'' - mu (1 - x^2) x' + x = F cos(omega t), mu = 0.2, F = 0.3


def vdp_period_map(y, omega, mu=0.2, F=0.3):
    def rhs(t, u):
        return [u[1], mu * (1 - u[0] ** 2) * u[1] - u[0] + F * np.cos(omega * t)]
    return solve_ivp(rhs, (0.0, 2 * np.pi / omega), y, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]


def torus_margin(omega: float, guess) -> tuple[float, np.ndarray, np.ndarray]:
    """Independent: the orbit by Newton on scipy's period map, its finite-difference monodromy's multipliers,
    and how far the complex pair lies outside the unit circle."""
    def P(u):
        return vdp_period_map(u, omega)

    y = np.array(guess, dtype=float)
    for _ in range(20):
        r = P(y) - y
        if np.linalg.norm(r) < 1e-11:
            break
        y = y - np.linalg.solve(fd_monodromy(P, y, eps=1e-6) - np.eye(2), r)
    assert np.linalg.norm(P(y) - y) < 1e-10
    mu = np.linalg.eigvals(fd_monodromy(P, y, eps=1e-6))
    return float(np.abs(mu).max() - 1), mu, y


@pytest.fixture
def figures(monkeypatch):
    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    yield kept
    monkeypatch.undo()
    for fig in kept:
        plt.close(fig)


@pytest.mark.slow
def test_neimark_sacker_points_are_located_listed_and_marked(tmp_path, capsys, figures):
    import csv

    out, fig = tmp_path / "vdp.csv", tmp_path / "vdp.png"
    assert main(["resonance", str(VDP), "--range", "0.6", "1.4", "--out", str(out), "--plot", str(fig)]) == 0
    summary = capsys.readouterr().out.strip()
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    ns = [r for r in rows if r["label"] == "neimark-sacker"]
    assert len(ns) == 2
    values = [float(r["omega"]) for r in ns]
    # the summary: each unstable stretch on its own (before the first and after the second point), the points
    assert f"unstable on [0.6, {values[0]:.6g}], [{values[1]:.6g}, 1.4]" in summary
    assert f"Neimark-Sacker at {values[0]:.6g}, {values[1]:.6g}" in summary and "period doubling" not in summary
    for r, w in zip(ns, values):
        # the complex pair of the reported point is on the unit circle
        pair = complex(float(r["mult0_re"]), float(r["mult0_im"]))
        assert abs(pair.imag) > 0.1 and abs(abs(pair) - 1) < 1e-6
        # independent: scipy's orbits and finite-difference monodromies on either side, and the crossing of the
        # unit circle between them found by root finding, agree with the located point
        state = np.array([float(r["y0_x"]), float(r["y0_v"])])
        below, mu_below, _ = torus_margin(w - 2e-3, state)
        above, mu_above, _ = torus_margin(w + 2e-3, state)
        assert below * above < 0 and np.all(np.abs(mu_below.imag) > 0.1) and np.all(np.abs(mu_above.imag) > 0.1)
        crossing = brentq(lambda v: torus_margin(v, state)[0], w - 2e-3, w + 2e-3, xtol=1e-8)
        assert crossing == pytest.approx(w, abs=2e-6)
    # the figure marks both, with their own legend entry
    ax = figures[0].axes[0]
    marks = [(line.get_xdata()[0], line.get_ydata()[0]) for line in ax.lines if line.get_marker() == "D"]
    np.testing.assert_allclose(sorted(marks), sorted((w, float(r["amplitude"])) for w, r in zip(values, ns)))
    assert "Neimark-Sacker" in [t.get_text() for t in ax.get_legend().get_texts()]


class Circle(PathProblem):
    """x^2 + lam^2 = 1, followed in (x, lam): turning points in lam at x = 0, the range lam <= 0.5 from below."""

    def __init__(self, top=np.inf):
        self.points, self.labels, self.top = [], [], top
        self.tests = (TestFunction("fold", lambda c: float(c.t[-1])),)

    def residual(self, X):
        x, lam = X
        return np.array([x * x + lam * lam - 1.0]), np.array([[2 * x, 2 * lam]]), np.eye(1)

    def record(self, point, label="", note=""):
        self.points.append(point.X)
        self.labels.append(label)

    def outside(self, point):
        return point.X[-1] > self.top


CONTROL = StepControl(step=0.05, min_step=1e-6, max_step=0.2, max_points=500, newton_tol=1e-12, corrector_tol=1e-11,
                      max_newton=10, max_angle=0.3)


def test_the_core_on_a_circle_locates_its_turning_points_and_closes():
    problem = Circle()
    stop = follow(problem, np.array([1.0, 0.0]), np.array([0.0, 1.0]), CONTROL)
    assert stop.reason == EndReason.CLOSED and stop.reason.finished
    folds = [X for X, label in zip(problem.points, problem.labels) if label == "fold"]
    np.testing.assert_allclose(sorted(folds, key=lambda X: X[1]), [[0.0, -1.0], [0.0, 1.0]], atol=1e-9)
    np.testing.assert_allclose([np.hypot(*X) for X in problem.points], 1.0, atol=1e-11)
    # every step within the limits: the turn of the tangent below max_angle means chords below 2 sin(0.15)
    chords = np.linalg.norm(np.diff(np.array(problem.points), axis=0), axis=1)
    assert chords.max() <= CONTROL.max_step + 1e-12


def test_the_core_ends_on_the_edge_of_a_range_without_an_edge_finder():
    problem = Circle(top=0.5)
    stop = follow(problem, np.array([1.0, 0.0]), np.array([0.0, 1.0]), CONTROL)
    assert stop.reason == EndReason.LEFT_RANGE and stop.detail == "the edge of the range could not be located"
    assert problem.points[-1][1] <= 0.5 and not stop.reason == EndReason.CLOSED


def test_the_point_limit_is_a_status_that_is_not_finished():
    problem = Circle()
    stop = follow(problem, np.array([1.0, 0.0]), np.array([0.0, 1.0]),
                  StepControl(**{**CONTROL.__dict__, "max_points": 5}))
    assert stop.reason == EndReason.POINT_LIMIT and not stop.reason.finished and len(problem.points) == 5


def test_resonance_curves_and_loci_shrink_their_steps_by_one_rule():
    """One rule, more than two thirds of the corrector's iterations, gives the thresholds each driver had."""
    curve, locus = ContinuationSettings().control(), LocusSettings().control()
    assert min(k for k in range(1, 20) if curve.slow(k)) == 6      # max_newton 8
    assert min(k for k in range(1, 20) if locus.slow(k)) == 7      # max_newton 10
    assert curve.kink_step == ContinuationSettings().kink_step and locus.kink_step is None
