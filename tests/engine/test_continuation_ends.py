"""Resonance curves from both ends of the range: the whole curve, a branch that leaves the range where it
began, traces that join where one failed, and an incomplete curve reported with exit code 3."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gearsym
from gearsym.analysis import continuation as cont_module
from gearsym.analysis.continuation import ContinuationSettings, EndReason, resonance_curve
from gearsym.analysis.shooting import ShootingSettings, shoot
from gearsym.cli.main import main
from tests.scenarios import gear, ode

# x'' + 2 zeta x' + x + beta x^3 = F cos(omega t): a hardening Duffing oscillator whose folds are at
# omega = 1.194 (the lower one) and 1.3326 (the upper one). From rest at omega = 1.2 it settles on the upper,
# large orbit; continued up in omega that orbit turns at the upper fold and comes back on the unstable middle
# orbit, which leaves the range [1.2, 2] at 1.2, where the curve began.
DUFFING = """kind = "ode"
name = "duffing_fold"
title = "Hardening Duffing oscillator with a fold near the start of the range"
states = ["x", "xd"]
period = "2*pi/omega"

[parameters]
zeta = 0.05
beta = 0.2
F = 0.3
omega = 1.4

[domains]
omega = "positive"

[equations]
x = "xd"
xd = "-2*zeta*xd - x - beta*x**3 + F*cos(omega*t)"
"""


def rows_of(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def pieces(rows, states) -> list[tuple[np.ndarray, np.ndarray]]:
    """The period-1 branches of a table: each as (parameter values, states) in branch order."""
    out = []
    for b in sorted({r["branch"] for r in rows if r["multiple"] == "1"}, key=int):
        mine = [r for r in rows if r["branch"] == b]
        out.append((np.array([float(r["omega"]) for r in mine]),
                    np.array([[float(r[f"y0_{s}"]) for s in states] for r in mine])))
    return out


def on_curve(system, curve, omega: float, y: np.ndarray) -> bool:
    """Whether the orbit ``y`` at ``omega`` is on the curve: some chord of a branch that brackets ``omega``,
    shot at ``omega`` from its interpolated state, converges onto ``y``."""
    for w, Y in curve:
        for k in range(len(w) - 1):
            if (w[k] - omega) * (w[k + 1] - omega) > 0 or w[k] == w[k + 1]:
                continue
            u = (omega - w[k]) / (w[k + 1] - w[k])
            orbit = shoot(system.with_params(omega=omega), Y[k] + u * (Y[k + 1] - Y[k]))
            if orbit.converged and np.linalg.norm(orbit.state - y) < 1e-6 * (1 + np.linalg.norm(y)):
                return True
    return False


@pytest.mark.slow
def test_the_one_shaft_curve_holds_every_orbit_that_shooting_sweeps_find(tmp_path, capsys):
    """The command of issue 19: it used to trace only the fold at 0.500-0.514 and stop at 0.5."""
    out = tmp_path / "one.csv"
    assert main(["resonance", "one_shaft", "--range", "0.5", "2.0", "--subharmonics", "2", "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    system = gear("one_shaft")
    curve = pieces(rows_of(out), system.state_names)
    assert min(w.min() for w, _ in curve) == 0.5 and max(w.max() for w, _ in curve) == 2.0
    # independent: plain shooting at 31 values, each from the orbit found at the value before (the first from
    # rest), swept up and swept down; every orbit found is on the curve
    for omegas in (np.linspace(0.5, 2.0, 31), np.linspace(2.0, 0.5, 31)):
        y, found = None, 0
        for w in omegas:
            orbit = shoot(system.with_params(omega=w), y)
            if not orbit.converged:
                continue    # past the fold at 0.514 the up sweep needs a few values to settle
            y, found = orbit.state, found + 1
            assert on_curve(system, curve, w, y), w
        assert found >= 29
    assert "period doubling at none" not in summary
    assert "branch 2 (2T)" in summary and "closed at a period-doubling point" in summary


@pytest.fixture(scope="module")
def duffing_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("duffing") / "duffing_fold.toml"
    path.write_text(DUFFING)
    return path


def period_map(y, omega, zeta=0.05, beta=0.2, F=0.3):
    """scipy's DOP853 over one forcing period: the independent reference."""
    def rhs(t, u):
        return [u[1], -2 * zeta * u[1] - u[0] - beta * u[0] ** 3 + F * np.cos(omega * t)]
    return solve_ivp(rhs, (0.0, 2 * np.pi / omega), y, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]


def test_a_branch_that_leaves_the_range_where_it_began_is_completed_from_the_other_end(tmp_path, capsys,
                                                                                      duffing_file):
    out = tmp_path / "d.csv"
    assert main(["resonance", str(duffing_file), "--range", "1.2", "2.0", "--out", str(out)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert len(text) == 2
    assert text[0].startswith("branch 0 (1T)") and "fold at 1.3326" in text[0] and text[0].endswith(
        "left the range at 1.2")
    assert text[1].startswith("branch 1 (1T)") and "stable throughout" in text[1] and text[1].endswith(
        "left the range at 1.2")
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["complete"] is True and meta["problems"] == []
    rows = rows_of(out)
    first = [r for r in rows if r["branch"] == "0"]
    second = [r for r in rows if r["branch"] == "1"]
    assert float(first[0]["omega"]) == float(first[-1]["omega"]) == 1.2
    assert float(second[0]["omega"]) == 2.0 and float(second[-1]["omega"]) == 1.2
    # the three ends at omega = 1.2 are three different periodic orbits of the scipy period map
    ends = [np.array([float(r["y0_x"]), float(r["y0_xd"])]) for r in (first[0], first[-1], second[-1])]
    for y in ends:
        np.testing.assert_allclose(period_map(y, 1.2), y, atol=1e-7)
    assert min(np.linalg.norm(a - b) for k, a in enumerate(ends) for b in ends[k + 1:]) > 0.1
    # the upper orbit (from rest) is stable, the middle one unstable, the lower one stable
    assert [first[0]["stable"], first[-1]["stable"], second[-1]["stable"]] == ["1", "0", "1"]


def test_an_incomplete_curve_is_reported_with_exit_code_3(tmp_path, capsys, duffing_file, monkeypatch):
    """No orbit can be shot at the far end (Newton stopped after one iteration there): the branch from the
    start leaves the range where it began, and the rest of the range has no branch."""
    real = cont_module.shoot

    def shoot_but_not_at_2(system, y0=None, **kwargs):
        if y0 is None and system.params["omega"] == 2.0:
            kwargs["shooting"] = ShootingSettings(max_iter=1, tol=1e-15, step_tol=1e-15)
        return real(system, y0, **kwargs)

    monkeypatch.setattr(cont_module, "shoot", shoot_but_not_at_2)
    out = tmp_path / "d.csv"
    assert main(["resonance", str(duffing_file), "--range", "1.2", "2.0", "--out", str(out)]) == 3
    captured = capsys.readouterr()
    assert captured.out.startswith("branch 0 (1T)") and len(captured.out.splitlines()) == 1
    problems = [line for line in captured.err.splitlines() if line.startswith("gearsym: incomplete")]
    assert len(problems) == 2
    assert problems[0].startswith("gearsym: incomplete resonance curve: no period-1 branch was traced over "
                                  "omega = 1.3326") and problems[0].endswith(" to 2")
    assert problems[1] == ("gearsym: incomplete resonance curve: no periodic orbit was found at omega = 2 to "
                           "trace from: iteration cap reached")
    meta = json.loads(out.with_suffix(".json").read_text())   # what was traced is kept, and says so
    assert meta["complete"] is False and len(meta["problems"]) == 2 and meta["rows"] == len(rows_of(out)) > 10


def test_a_trace_from_the_far_end_joins_one_that_stopped_on_the_way():
    """The trace from 1.4 stops at its point limit; the one from 2.5 runs down to that point and ends there."""
    system = ode("duffing")
    cont = ContinuationSettings(step=0.05, max_points=10)
    curve = resonance_curve(system, start=1.4, stop=2.5, cont=cont)
    first, second = curve
    assert first.end.reason == EndReason.POINT_LIMIT and len(first.points) == 10
    assert second.end.reason == EndReason.JOINED and second.end.other == 0
    assert second.end.value == first.end.value == first.points[-1].value
    # the join is where the first trace stopped: its last orbit, which the second one passes
    np.testing.assert_array_equal(second.end.state, first.points[-1].state)
    last = second.points[-1]
    assert last.value < first.end.value < second.points[-2].value
    assert curve.gaps() == [] and curve.problems() == [] and curve.complete
    # without the second trace's points the range would have a gap, and the first trace's end would count
    alone = cont_module.ResonanceCurve([first], param="omega", start=1.4, stop=2.5)
    assert alone.problems() == ["branch 0 (1T) ended with point limit at %.6g" % first.end.value,
                                "no period-1 branch was traced over omega = %.6g to 2.5" % first.end.value]


def test_a_curve_whose_start_has_no_orbit_is_traced_from_its_other_end(monkeypatch):
    system = ode("duffing")
    real = cont_module.shoot

    def no_orbit_at_the_start(s, y0=None, **kwargs):
        if y0 is None and s.params["omega"] == 1.4:
            kwargs["shooting"] = ShootingSettings(max_iter=1, tol=1e-15, step_tol=1e-15)
        return real(s, y0, **kwargs)

    monkeypatch.setattr(cont_module, "shoot", no_orbit_at_the_start)
    curve = resonance_curve(system, start=1.4, stop=2.5, cont=ContinuationSettings(step=0.05))
    assert len(curve) == 1 and curve[0].points[0].value == 2.5 and curve[0].end.value == 1.4
    assert curve.unshot == [(1.4, "iteration cap reached")] and curve.complete


# --- a curve stopped by sliding -------------------------------------------------------------------

FRICTION = """
kind = "ode"
name = "friction"
states = ["x", "v"]
period = "2*pi/omega"
[parameters]
zeta = 0.05
mu = 0.1
F = 2.0
omega = 1.0
[equations]
x = "v"
v = "-x - 2*zeta*v - mu*sign(v) + F*cos(omega*t)"
[switching]
h_v = "v"
"""


def test_a_curve_stopped_by_sliding_ends_with_that_reason(tmp_path):
    """Damped Coulomb friction that slips near resonance: the curve reaches frequencies where the mass sticks."""
    path = tmp_path / "friction.toml"
    path.write_text(FRICTION)
    system = gearsym.load_system(path, backend="c")
    branches = resonance_curve(system, start=1.0, stop=0.3, cont=ContinuationSettings(step=0.05))
    end = branches[0].end
    assert end.reason == "sliding", end
    assert "slides along the switching surface h_v" in end.detail
