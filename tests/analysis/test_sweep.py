"""Bifurcation diagrams: motion labels, carried states and hysteresis, divergent and failed points, fixed start."""

import csv
import io
import math

import numpy as np
import pytest

from gearsym.analysis import bifurcation as bifurcation_module
from gearsym.analysis import sweep as sweep_module
from gearsym.analysis.classify import ClassifySettings
from gearsym.analysis.shooting import shoot
from gearsym.analysis.bifurcation import bifurcation_diagram
from gearsym.analysis.sweep import SweepSettings, parameter_values
from gearsym.engine.settings import Settings
from gearsym.cli.chaos import ModelRef
from gearsym.engine.executor import Executor
from gearsym.errors import Interrupted, SettingsError, UnforcedModelError
from gearsym.io.tables import write_table
from tests.scenarios import ODE, gear, ode

QUICK = SweepSettings(transient=300, record=16, lyapunov_periods=300)


@pytest.mark.parametrize("omega, multiple", [(0.5, 1), (0.9, 2)])
def test_a_stable_orbit_is_labelled_with_its_period_and_its_exponent_is_that_of_the_multipliers(omega, multiple):
    s = gear("neither_shaft")
    table = bifurcation_diagram(s, start=omega, stop=omega + 0.01, step=0.01, ss=QUICK)
    point = table.points[0]
    assert point.value == omega and point.label == f"period-{multiple}" and point.motion.period == multiple
    orbit = shoot(s.with_params(omega=omega), multiple=multiple)
    assert min(np.max(np.abs(orbit.state - q)) for q in point.samples) < 1e-6
    expected = math.log(abs(orbit.multipliers[0])) / orbit.period
    assert abs(point.lambda1 - expected) < 1e-3
    assert point.lambda1_per_period == pytest.approx(point.lambda1 * 2 * math.pi / omega)
    assert math.isnan(point.lambda1_error)   # from the multipliers, not an average


def test_the_state_carries_so_the_up_and_down_sweeps_find_coexisting_attractors():
    s = ode("deadzone_oscillator")
    table = bifurcation_diagram(s, start=0.75, stop=0.85, step=0.05, sweep="both", ss=QUICK)
    up, down = table.sweep("up"), table.sweep("down")
    assert [round(p.value, 12) for p in up] == [0.75, 0.8, 0.85]
    assert [round(p.value, 12) for p in down] == [0.85, 0.8, 0.75]
    assert up[1].label == "period-1" and down[1].label == "chaotic"     # hysteresis at omega = 0.8
    assert down[1].lambda1 > 3 * down[1].lambda1_error
    # fixed start: every point from rest, each as the first point of a sweep started there
    fixed = bifurcation_diagram(s, start=0.75, stop=0.85, step=0.05, ss=QUICK, fixed_start=True)
    assert [p.sweep for p in fixed.points] == ["fixed"] * 3
    np.testing.assert_array_equal(fixed.points[0].samples, up[0].samples)
    from_rest = bifurcation_diagram(s, start=0.8, stop=0.85, step=0.05, ss=QUICK).points[0]
    np.testing.assert_array_equal(fixed.points[1].samples, from_rest.samples)
    assert fixed.points[1].label == from_rest.label


def test_quasi_periodic_divergent_and_the_sweep_going_on():
    """Undamped Mathieu equation, q = 0.5: stable (a torus) at a = 0.2, inside the first tongue at 0.6 and 1.0."""
    s = ode("mathieu")
    table = bifurcation_diagram(s, param="a", start=0.2, stop=1.0, step=0.4, y0=[1.0, 0.0], ss=QUICK)
    labels = [p.label for p in table.points]
    assert labels == ["quasi-periodic", "divergent", "divergent"]
    assert abs(table.points[0].lambda1) <= 3 * table.points[0].lambda1_error
    assert "beyond the bound" in table.points[1].motion.reason
    assert len(table.points[1].samples) == 0


def test_a_point_that_slides_is_failed_with_its_reason():
    table = bifurcation_diagram(ode("coulomb"), start=0.9, stop=1.0, step=0.1, y0=[1.0, 0.0],
                                ss=SweepSettings(transient=50, record=8))
    assert [p.label for p in table.points] == ["failed", "failed"]
    assert table.points[0].motion.reason.startswith("sliding: the motion slides along the switching surface h_v")


def test_a_discontinuous_ode_model_sweeps_up_and_down():
    s = ode("gate_oscillator")
    table = bifurcation_diagram(s, start=0.5, stop=1.5, step=0.5, sweep="both", ss=QUICK)
    assert [p.label for p in table.points] == ["period-1"] * 6
    for p in table.points:
        orbit = shoot(s.with_params(omega=p.value))
        np.testing.assert_allclose(p.samples[-1], orbit.state, atol=1e-6)


def test_the_table_is_plain_csv_read_back_by_dictreader(tmp_path):
    table = bifurcation_diagram(ode("mathieu"), param="a", start=0.2, stop=0.6, step=0.4, y0=[1.0, 0.0], ss=QUICK)
    path, _ = write_table(tmp_path / "t.csv", table.columns(), table.rows(), {"kind": "bifurcation diagram"})
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["sweep", "a", "sample", "y", "v", "label", "period", "lambda1", "lambda1_per_period",
                             "lambda1_error", "reason"]
    assert len(rows) == 16 + 1    # 16 samples of the torus, one row for the divergent point
    assert {r["label"] for r in rows} == {"quasi-periodic", "divergent"}
    last = rows[-1]
    assert last["sample"] == "" and math.isnan(float(last["y"])) and float(last["a"]) == pytest.approx(0.6)
    np.testing.assert_allclose([float(r["y"]) for r in rows[:16]], table.points[0].samples[:, 0], rtol=0, atol=0)


def test_fixed_start_on_two_worker_processes_equals_one_process():
    s = ode("gate_oscillator")
    one = bifurcation_diagram(s, start=0.8, stop=1.2, step=0.2, ss=QUICK, fixed_start=True)
    two = bifurcation_diagram(s, start=0.8, stop=1.2, step=0.2, ss=QUICK, fixed_start=True,
                              executor=Executor(workers=2), source=ModelRef(str(ODE / "gate_oscillator.toml")))
    assert [p.value for p in one.points] == [p.value for p in two.points]
    for a, b in zip(one.points, two.points):
        assert a.label == b.label
        np.testing.assert_allclose(a.samples, b.samples, atol=1e-13)
    # a compiled System pickles (it reloads from the cache), so it goes to the workers itself
    three = bifurcation_diagram(s, start=0.8, stop=1.2, step=0.2, ss=QUICK, fixed_start=True,
                                executor=Executor(workers=2))
    for a, c in zip(one.points, three.points):
        assert a.label == c.label
        np.testing.assert_allclose(a.samples, c.samples, atol=1e-13)


def test_fixed_start_on_several_workers_refuses_a_system_that_does_not_pickle(monkeypatch):
    monkeypatch.setattr(bifurcation_module, "_picklable", lambda value: False)
    with pytest.raises(SettingsError, match="needs a System that pickles, or a picklable source"):
        bifurcation_diagram(ode("gate_oscillator"), start=0.8, stop=1.2, step=0.2, ss=QUICK, fixed_start=True,
                            executor=Executor(workers=2))


def test_ctrl_c_keeps_the_points_finished(monkeypatch):
    calls = []
    real = bifurcation_module.sweep_point

    def interrupted_on_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)
    monkeypatch.setattr(bifurcation_module, "sweep_point", interrupted_on_the_third)
    with pytest.raises(Interrupted, match="2 of 5 points done") as err:
        bifurcation_diagram(ode("gate_oscillator"), start=0.5, stop=1.3, step=0.2, ss=QUICK)
    partial = err.value.partial
    assert partial.complete is False and [round(p.value, 12) for p in partial.points] == [0.5, 0.7]


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_drawn_on_a_terminal_only(monkeypatch):
    s = ode("gate_oscillator")
    quick = SweepSettings(transient=20, record=4, lyapunov_periods=0, progress=True)
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    bifurcation_diagram(s, start=0.5, stop=0.7, step=0.1, ss=quick)
    assert "/3 [" in terminal.getvalue() and "point/s" in terminal.getvalue()
    pipe = io.StringIO()
    monkeypatch.setattr("sys.stderr", pipe)
    bifurcation_diagram(s, start=0.5, stop=0.7, step=0.1, ss=quick)
    assert pipe.getvalue() == ""


def test_parameter_values_include_the_end_within_rounding():
    np.testing.assert_allclose(parameter_values(2.0, 0.5, 0.005)[[0, -1]], [0.5, 2.0])
    assert len(parameter_values(0.5, 2.0, 0.005)) == 301
    assert len(parameter_values(0.0, 1.0, 0.3)) == 4


@pytest.mark.parametrize("kwargs, error, match", [
    ({"param": "nope"}, SettingsError, "'nope' is not a parameter"),
    ({"step": 0.0}, SettingsError, "step must be positive"),
    ({"sweep": "sideways"}, SettingsError, "sweep = 'sideways' is not one of up, down, both"),
    ({"stop": 0.5}, SettingsError, "the range must not be empty"),
    ({"ss": "fast"}, SettingsError, "ss must be a SweepSettings value"),
    ({"settings": 1, "cs": None, "executor": 2}, SettingsError,
     "(?s)3 problems.*settings must be a Settings value.*cs must be a ClassifySettings value.*executor must be an "
     "Executor value"),
])
def test_bad_sweeps_are_refused(kwargs, error, match):
    args = {"param": "omega", "start": 0.5, "stop": 1.0, "step": 0.1} | kwargs
    with pytest.raises(error, match=match):
        bifurcation_diagram(ode("gate_oscillator"), **args)


def test_an_autonomous_model_has_no_stroboscopic_diagram():
    with pytest.raises(UnforcedModelError, match="needs a forcing period"):
        bifurcation_diagram(ode("lorenz"), param="rho", start=20.0, stop=30.0, step=5.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"record": 1}, "record must be a whole number in \\[2, 1000000\\]"),
    ({"lyapunov_periods": 5}, "at least 20"),
    ({"bound": -1.0}, "bound must be a positive finite number"),
    ({"stop_early": 1}, "stop_early"),
])
def test_bad_sweep_settings_are_refused(kwargs, match):
    with pytest.raises(SettingsError, match=match):
        SweepSettings(**kwargs)
    with pytest.raises(SettingsError, match="period_tol"):
        ClassifySettings(period_tol=2.0)


def test_a_slow_transient_is_integrated_on_until_its_period_shows():
    """zeta = 0.002: a perturbation decays by exp(-0.002 T) per period, so 300 periods leave it near 0.04."""
    s = ode("linear_oscillator").with_params(zeta=0.002)
    short = bifurcation_diagram(s, start=1.2, stop=1.21, step=0.01, ss=SweepSettings(transient=300, record=16,
                                                                                       lyapunov_periods=300,
                                                                                       settle=0)).points[0]
    assert short.label in ("quasi-periodic", "unresolved")
    settled = bifurcation_diagram(s, start=1.2, stop=1.21, step=0.01, ss=SweepSettings(transient=300, record=16,
                                                                                         lyapunov_periods=300,
                                                                                         settle=20000)).points[0]
    assert settled.label == "period-1" and "more periods of transient" in settled.motion.reason
    assert settled.lambda1 == pytest.approx(-0.002, abs=1e-6)    # log|mu| / T = -zeta for x'' + 2 zeta x' + x


def test_an_early_stopped_transient_ends_on_the_exact_steady_state():
    """x'' + 2 zeta x' + x = cos(omega t): the steady state at phase 0 is x = A, x' = omega B with
    (1 - omega^2) A + 2 zeta omega B = 1 and (1 - omega^2) B = 2 zeta omega A. From rest a perturbation of
    size ~1.75 decays by r = exp(-zeta T) = 0.59 per period. The transient runs in calls of 64 periods; after
    each, its last 32 samples must repeat to STOP_MARGIN * 1e-6 (1 + 1.75) = 2.75e-9: after the first call
    (periods 33-64) they move by about 2 * 1.75 r^32 ~ 2e-7, after the second (periods 97-128) by about
    2 * 1.75 r^96 ~ 1e-21. So the transient stops after 128 periods of the 1000, and the state is the steady
    state to the RK4 error."""
    zeta, omega = 0.1, 1.2
    s = ode("linear_oscillator").with_params(zeta=zeta, omega=omega)
    a, b = np.linalg.solve([[1 - omega**2, 2 * zeta * omega], [-2 * zeta * omega, 1 - omega**2]], [1.0, 0.0])
    exact = np.array([a, omega * b])
    ss = SweepSettings(transient=1000, record=32, lyapunov_periods=0, mesh_quantities=False)
    early = bifurcation_diagram(s, start=omega, stop=omega + 0.01, step=0.01, ss=ss).points[0]
    assert early.label == "period-1" and "transient stopped after 128 periods" in early.motion.reason
    assert np.max(np.abs(early.samples - exact)) < 1e-7
    full = bifurcation_diagram(s, start=omega, stop=omega + 0.01, step=0.01,
                               ss=SweepSettings(transient=1000, record=32, lyapunov_periods=0, stop_early=False,
                                                mesh_quantities=False)).points[0]
    assert full.label == "period-1" and "transient stopped" not in full.motion.reason
    assert np.max(np.abs(full.samples - exact)) < 1e-9   # 1000 periods: r^1000 is far below the RK4 error
    assert early.lambda1 == pytest.approx(-zeta, abs=1e-6) and full.lambda1 == pytest.approx(-zeta, abs=1e-6)


def test_many_periods_per_call_give_the_states_of_one_call_per_period(monkeypatch):
    """A field without time jumps runs up to 64 periods per integrator call on the same grid: the transient's
    end and every stroboscopic sample equal those of one call per period, to rounding."""
    s = gear("neither_shaft").with_params(omega=0.9)   # a period-2 orbit with contact loss (chaos would amplify rounding)
    T = s.forcing_period
    assert sweep_module.periods_per_call(s, Settings()) == 64
    y0 = np.array([0.5, 0.0])

    def whole(s, y0):   # the transient of 150 periods, in calls of periods_per_call
        return sweep_module._transient(s, y0, 150, Settings(), 1e6, ss=SweepSettings(stop_early=False),
                                       cs=ClassifySettings())[0]

    many = sweep_module._record(s, whole(s, y0), 70, Settings(), 1e6)
    assert np.max(np.abs(many[2:] - many[:-2])) < 1e-6 and np.max(np.abs(many[1:] - many[:-1])) > 0.1
    monkeypatch.setattr(sweep_module, "PERIODS_PER_CALL", 1)
    assert sweep_module.periods_per_call(s, Settings()) == 1
    one = sweep_module._record(s, whole(s, y0), 70, Settings(), 1e6)
    np.testing.assert_allclose(many, one, rtol=0, atol=1e-9)
    # a field that jumps at phase 0 keeps one call per period
    assert sweep_module.periods_per_call(gear("micro_segment"), Settings()) == 1
