"""Parameter-plane points: the period from stroboscopic samples, lambda1 from tangent dynamics, failure labels."""

import math
from pathlib import Path

import numpy as np
import pytest

from gearsym.analysis.classify import detect_period
from gearsym.analysis.plane import Axis, PlaneSettings, check_plane, evaluate, grid, parameter_plane
from gearsym.analysis.shooting import shoot
from gearsym.engine.settings import Settings
from gearsym.errors import ParameterError, SettingsError
from gearsym.build import load_system

ROOT = Path(__file__).parents[2]
LINEAR = ROOT / "tests/data/ode/linear_oscillator.toml"


def test_the_period_test_on_known_sequences():
    cycle = np.array([[1.0, 0.0], [2.0, 1.0], [3.0, -1.0]])
    samples = np.vstack([cycle] * 5)
    assert detect_period(samples, max_period=8, tol=1e-12) == 3
    assert detect_period(samples, max_period=2, tol=1e-12) == 0
    assert detect_period(np.ones((6, 2)) * 4.0, max_period=3, tol=1e-12) == 1
    noisy = samples + 1e-9 * np.arange(samples.size).reshape(samples.shape)
    assert detect_period(noisy, max_period=8, tol=1e-6) == 3
    assert detect_period(noisy, max_period=8, tol=1e-13) == 0
    drifting = np.linspace(0, 1, 20)[:, None]
    assert detect_period(drifting, max_period=5, tol=1e-6) == 0


def test_axes_and_the_grid():
    assert Axis("omega", 1.0, 2.0, 5).values() == [1.0, 1.25, 1.5, 1.75, 2.0]
    assert Axis("omega", 0.1, 0.7, 7).values()[-1] == 0.7
    assert Axis("zeta", 0.3, 0.3, 1).values() == [0.3]
    with pytest.raises(SettingsError, match=r"the zeta axis has one point, so its start and stop must be equal, "
                                            r"not 0.05 and 0.1"):
        Axis("zeta", 0.05, 0.1, 1)   # it would compute 0.05 alone and say [0.05, 0.1]
    cells = grid(Axis("a", 0.0, 1.0, 3), Axis("b", 5.0, 6.0, 2))
    assert [c[0] for c in cells] == list(range(6))
    assert cells[4] == (4, 1, 1, 0.5, 6.0)
    with pytest.raises(SettingsError, match=r"the omega axis needs a whole number of points in \[1, 1000000\]"):
        Axis("omega", 1.0, 2.0, 0)
    with pytest.raises(SettingsError, match="the omega axis stop must be finite, not inf"):
        Axis("omega", 1.0, math.inf, 3)


def test_plane_settings_are_checked():
    with pytest.raises(SettingsError, match="quantity = 'lambda2' is not one of period, lambda1"):
        PlaneSettings(quantity="lambda2")
    with pytest.raises(SettingsError, match="max_period = 20 needs at least twice as many recorded periods"):
        PlaneSettings(record=10, max_period=20)
    with pytest.raises(SettingsError, match="tol must be a number in"):
        PlaneSettings(tol=0.0)
    with pytest.raises(SettingsError, match="start must be finite numbers"):
        PlaneSettings(start=(0.0, math.nan))
    # the limits of a bifurcation diagram's settings (and of the command line's --transient and --record)
    assert PlaneSettings(transient=10**8).transient == 10**8
    with pytest.raises(SettingsError, match=r"transient must be a whole number in \[0, 100000000\], not 100000001"):
        PlaneSettings(transient=10**8 + 1)
    with pytest.raises(SettingsError, match=r"record must be a whole number in \[2, 1000000\], not 1000001"):
        PlaneSettings(record=10**6 + 1)
    with pytest.raises(SettingsError, match="stop_early must be True or False, not 1"):
        PlaneSettings(stop_early=1)


def test_a_linear_oscillator_is_period_one_with_lambda1_minus_zeta():
    """x'' + 2 zeta x' + x = cos(omega t): both exponents are -zeta (the eigenvalues -zeta +- i sqrt(1 - zeta^2))."""
    system = load_system(LINEAR)
    for zeta in (0.05, 0.1, 0.3):
        s = system.with_params(zeta=zeta)
        value, label = evaluate(s, Settings(steps=512), PlaneSettings(quantity="lambda1", transient=200, record=300))
        assert label == "period-1"
        assert value == pytest.approx(-zeta, abs=2e-3)
        assert evaluate(s, Settings(steps=256), PlaneSettings(transient=300, record=32)) == (1.0, "period-1")


def test_the_period_agrees_with_shooting():
    """Where the map says period 2, the 1T orbit is unstable and the 2T orbit found by shooting is stable."""
    system = load_system("neither_shaft").with_params(omega=0.8, zeta=0.05)
    value, label = evaluate(system, Settings(), PlaneSettings(transient=400, record=40))
    assert (value, label) == (2.0, "period-2")
    assert shoot(system, multiple=1).stable is False
    double = shoot(system, multiple=2)
    assert double.converged and double.stable
    one = load_system("neither_shaft").with_params(omega=2.0)
    assert evaluate(one, Settings(), PlaneSettings(transient=300, record=32)) == (1.0, "period-1")
    assert shoot(one, multiple=1).stable


def test_a_divergent_point_is_labelled_not_fatal(tmp_path):
    model = tmp_path / "runaway.toml"
    model.write_text('kind = "ode"\nname = "runaway"\nstates = ["x"]\nperiod = "2*pi/w"\n'
                     '[parameters]\nw = 1.0\ng = 1.0\n[equations]\nx = "g*x*x + cos(w*t) + 1"\n')
    system = load_system(model)
    value, label = evaluate(system, Settings(steps=64), PlaneSettings(transient=50, record=5, max_period=2))
    assert math.isnan(value) and label == "divergent"
    points = parameter_plane(system, Axis("w", 1.0, 2.0, 2), Axis("g", -1.0, 1.0, 2), settings=Settings(steps=64),
                             plane=PlaneSettings(transient=20, record=4, max_period=2))
    assert [p.label for p in points][2:] == ["divergent", "divergent"]


def test_plane_problems_are_gathered_before_computing():
    system = load_system("neither_shaft")
    with pytest.raises(ParameterError) as err:
        check_plane(system, Axis("omega", 1.0, 2.0, 3), Axis("omega", 0.1, 0.2, 3))
    assert err.value.problems == ("the two axes vary the same parameter 'omega'",)
    with pytest.raises(ParameterError) as err:
        check_plane(system, Axis("omeg", 1.0, 2.0, 3), Axis("zet", 0.1, 0.2, 3))
    assert len(err.value.problems) == 2 and "'omeg' is not a parameter" in err.value.problems[0]
    with pytest.raises(ParameterError, match=r"at omega = 1, zeta = -0\.1: zeta = -0\.1 must not be negative"):
        check_plane(system, Axis("omega", 1.0, 2.0, 3), Axis("zeta", -0.1, 0.2, 3))


def test_done_points_are_skipped_and_each_arrives_once_in_order():
    system = load_system("neither_shaft")
    x, y = Axis("omega", 1.5, 2.5, 3), Axis("zeta", 0.1, 0.2, 2)
    plane = PlaneSettings(transient=30, record=6, max_period=3)
    arrived = []
    points = parameter_plane(system, x, y, plane=plane, done={0, 4}, on_point=arrived.append)
    assert [p.index for p in points] == [1, 2, 3, 5] and arrived == points
    full = {p.index: p for p in parameter_plane(system, x, y, plane=plane)}
    assert all(full[p.index] == p or (math.isnan(p.value) and p.label == full[p.index].label) for p in points)
