"""gearsym.simulate against scipy: a smooth ode model, crossings of discontinuous ode models and of a gear model.

The references are independent of the generated code: each field is written
here in numpy (or in tests/scenarios.py) and integrated by scipy's DOP853,
whose own event location (on its dense output) finds the crossings.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gearsym
from gearsym.engine.integrate import flow
from gearsym.engine.simulate import period_segments, simulate
from gearsym.errors import ParameterError, SettingsError
from tests.scenarios import ODE, gear, ode
from tests.scenarios import AIHARA_NEITHER, gate_flow, piecewise_flow


def duffing_field(p):
    return lambda t, y: [y[1], -2 * p["zeta"] * y[1] - p["alpha"] * y[0] - p["beta"] * y[0] ** 3
                         + p["F"] * math.cos(p["omega"] * t)]


@pytest.mark.parametrize("method", ["rk4", "dp45"])
def test_a_smooth_model_agrees_with_solve_ivp(method):
    s = ode("duffing")
    te = np.linspace(0.0, 50.0, 201)
    ref = solve_ivp(duffing_field(s.params), (0, 50), [1.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=te)
    settings = gearsym.Settings(method=method, rtol=1e-12, atol=1e-14)
    sol = gearsym.simulate(s, [1.0, 0.0], (0.0, 50.0), t_eval=te, settings=settings)
    assert sol.status == "ok" and sol.success and sol.y.shape == (2, 201)
    np.testing.assert_array_equal(sol.t, te)
    np.testing.assert_allclose(sol.y, ref.y, atol=1e-8, rtol=0)
    # uneven output times take one integrator call per interval, with the same accuracy
    picks = [0, 3, 17, 100, 200]
    uneven = gearsym.simulate(s, [1.0, 0.0], (0.0, 50.0), t_eval=te[picks], settings=settings)
    np.testing.assert_allclose(uneven.y, ref.y[:, picks], atol=1e-8, rtol=0)


def test_without_t_eval_every_step_is_returned():
    s = ode("duffing")
    sol = simulate(s, [1.0, 0.0], (0.0, 3 * s.forcing_period))
    assert len(sol.t) == 3 * 1024 + 1 and sol.t[-1] == 3 * s.forcing_period
    assert sol.step == pytest.approx(s.forcing_period / 1024, rel=1e-12)
    ref = solve_ivp(duffing_field(s.params), (0, sol.t[-1]), [1.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sol.y[:, -1], ref.y[:, -1], atol=1e-8)


def test_an_autonomous_model_steps_per_unit_time():
    s = ode("lorenz")
    p = s.params
    field = lambda t, y: [p["sigma"] * (y[1] - y[0]), y[0] * (p["rho"] - y[2]) - y[1], y[0] * y[1] - p["beta"] * y[2]]
    sol = simulate(s, [1.0, 1.0, 1.0], (0.0, 2.0), t_eval=[0.5, 1.0, 2.0])
    ref = solve_ivp(field, (0, 2), [1.0, 1.0, 1.0], method="DOP853", rtol=1e-12, atol=1e-12, t_eval=[0.5, 1.0, 2.0])
    assert sol.step == pytest.approx(1 / 1024)
    np.testing.assert_allclose(sol.y, ref.y, atol=1e-7)


@pytest.mark.parametrize("backend", ["c", "python"])
def test_crossings_of_a_discontinuous_ode_model_match_scipy(backend):
    s = ode("gate_oscillator") if backend == "c" else gearsym.load_system(ODE / "gate_oscillator.toml", backend="python")
    p = s.params
    T = s.forcing_period
    y0, t1 = [0.4, -0.2], 3 * T
    sol = simulate(s, y0, (0.0, t1), t_eval=[t1])
    _, ref = gate_flow(p, y0, 0.0, t1)
    assert len(sol.events) == len(ref) >= 4
    np.testing.assert_allclose(sol.events.t, [e[0] for e in ref], atol=1e-8)
    assert list(sol.events.surface) == [e[1] for e in ref]
    assert list(sol.events.direction) == [e[2] for e in ref]
    # the state at each crossing lies on the surface x = 0, and matches the reference state there
    np.testing.assert_allclose(sol.events.y[:, 0], 0.0, atol=1e-9)
    for t, y in zip(sol.events.t[:3], sol.events.y[:3]):
        np.testing.assert_allclose(y, gate_flow(p, y0, 0.0, t)[0], atol=1e-7)


def neither_shaft_field(omega):
    """Aihara model A as models.md section 4 writes it, time scale 'paper' (c1 = 1/2), contact backlash origin."""
    q = AIHARA_NEITHER
    zeta, eta, ka, ea, phi, Tbar = q["zeta"], q["eta"], q["ka"], q["ea"], q["phi_e"], q["T"]

    def error(t):
        return ea * math.cos(omega * t + phi), -ea * omega * math.sin(omega * t + phi)

    def field(t, y, s):
        e, de = error(t)
        d = y[0] - e
        f = d if s[0] > 0 else (d + 2 * eta if s[1] < 0 else 0.0)
        kappa = 1 + ka * math.sin(omega * t)
        return np.array([y[1], 0.5 * (Tbar - 2 * zeta * (y[1] - de) - kappa * f)])

    surfaces = [lambda t, y: y[0] - error(t)[0], lambda t, y: y[0] - error(t)[0] + 2 * eta]
    return field, surfaces


def test_the_crossings_of_a_gear_model_match_a_dense_output_scipy_run():
    omega = 1.3
    s = gear("neither_shaft").with_params(omega=omega)
    T = s.forcing_period
    y0 = [0.5, 0.0]
    sol = simulate(s, y0, (0.0, 12 * T), t_eval=np.linspace(0, 12 * T, 13))
    field, surfaces = neither_shaft_field(omega)
    y_ref, ref = piecewise_flow(field, surfaces, y0, 0.0, 12 * T)
    assert len(sol.events) == len(ref) >= 10
    np.testing.assert_allclose(sol.events.t, [e[0] for e in ref], atol=1e-7)
    assert list(zip(sol.events.surface, sol.events.direction)) == [(e[1], e[2]) for e in ref]
    np.testing.assert_allclose(sol.y[:, -1], y_ref, atol=1e-7)
    assert sol.events.names == ("h_m_drive", "h_m_back")
    drive = sol.events.of("h_m_drive", +1)
    assert len(drive) == sum(1 for e in ref if e[1] == 0 and e[2] == 1)


def test_a_jump_of_the_excitation_at_phase_0_is_never_inside_a_call():
    """Pair-summed stiffness (Huang's Eq. 10) jumps at phase 0: a long simulation equals one period at a time."""
    s = gear("micro_segment", (("profile_harmonics", 1),)).with_params(omega=0.7)
    T = s.forcing_period
    y = gearsym.flow(s, [0.0, 0.0], 0.0, T, steps=1024).y
    sol = simulate(s, y, (0.0, 8 * T), t_eval=np.linspace(0.0, 8 * T, 9))
    step = y
    for k in range(8):
        step = gearsym.flow(s, step, 0.0, T, steps=1024).y
        np.testing.assert_allclose(sol.y[:, k + 1], step, atol=1e-10)
    assert period_segments(s, 0.5 * T, 2.5 * T) == [(0.5 * T, T, 0.0), (T, 2 * T, T), (2 * T, 2.5 * T, 2 * T)]


def test_a_failed_integration_is_returned_with_its_status():
    s = ode("coulomb")
    sol = simulate(s, [1.0, 0.0], (0.0, 40.0), t_eval=np.linspace(0, 40, 41))
    assert sol.status == "sliding" and not sol.success
    assert "slides along the switching surface h_v" in sol.message
    assert 0 < len(sol.t) < 41 and sol.y.shape == (2, len(sol.t))


@pytest.mark.parametrize("kwargs, error, match", [
    ({"t_span": (1.0, 0.0)}, ParameterError, "t_span must run forward"),
    ({"t_span": (0.0, float("nan"))}, ParameterError, "two finite numbers"),
    ({"t_eval": [2.0, 1.0]}, ParameterError, "sorted in increasing order"),
    ({"t_eval": [0.0, 11.0]}, ParameterError, r"within t_span \[0, 10\]"),
    ({"max_step": 0.0}, SettingsError, "max_step must be a positive finite number"),
    ({"y0": [1.0]}, ParameterError, r"the start state must be 2 finite numbers \(x, v\), not 1"),
    ({"settings": "rk4"}, SettingsError, "Settings value"),
])
def test_bad_arguments_are_refused(kwargs, error, match):
    args = {"y0": [0.1, 0.0], "t_span": (0.0, 10.0)} | kwargs
    with pytest.raises(error, match=match):
        simulate(ode("gate_oscillator"), args.pop("y0"), args.pop("t_span"), **args)


def test_an_equal_grid_that_starts_after_t0_is_reached_first():
    s = ode("gate_oscillator")
    te = np.linspace(3.0, 20.0, 50)
    grid = simulate(s, [0.4, -0.2], (0.0, 20.0), t_eval=te)
    uneven = simulate(s, [0.4, -0.2], (0.0, 20.0), t_eval=np.append(te[:-1], 20.0 - 1e-9))
    np.testing.assert_allclose(grid.y[:, :-1], uneven.y[:, :-1], atol=1e-12)
    np.testing.assert_allclose(grid.events.t, uneven.events.t, atol=1e-12)
    assert grid.events.t[0] < 3.0    # the crossings before the first output time are kept


# --- a long simulate and a diverged one -----------------------------------------------------------

@pytest.mark.parametrize("t_eval", [[0.0, 8.0], [0.0, 3.0, 8.0]], ids=["two points", "uneven"])
def test_simulate_never_steps_over_an_excitation_jump_at_phase_0(t_eval):
    """Whatever t_eval is, a long simulate equals one forcing period per call (docs/chaos.md)."""
    s = gear("micro_segment", (("profile_harmonics", 1),)).with_params(omega=0.7)
    T = s.forcing_period
    y = flow(s, [0.0, 0.0], 0.0, T, steps=1024).y
    sol = simulate(s, y, (0.0, 8 * T), t_eval=np.array(t_eval) * T)
    assert sol.status == "ok"
    step = y
    for k in range(8):
        step = flow(s, step, 0.0, T, steps=1024).y
    np.testing.assert_allclose(sol.y[:, -1], step, atol=1e-10)


BLOW_UP = """kind = "ode"
name = "blow_up"
states = ["x"]
period = "2*pi/omega"

[parameters]
omega = 1.0

[equations]
x = "x**2 + 1"
"""


def test_a_diverged_simulation_keeps_the_record_up_to_the_last_output_time_reached(tmp_path):
    """x' = x^2 + 1 from 0 is tan(t): it leaves the numbers near pi/2, and the record must reach that far."""
    path = tmp_path / "blow_up.toml"
    path.write_text(BLOW_UP)
    s = gearsym.load_system(str(path), backend="c")
    sol = simulate(s, [0.0], (0.0, 10.0))
    assert sol.status == "diverged"
    assert abs(sol.t[-1] - np.pi / 2) < 0.05   # RK4 steps a little past the pole before the numbers run out
    early = sol.t < 1.3
    assert early.sum() > 200
    np.testing.assert_allclose(sol.y[0, early], np.tan(sol.t[early]), rtol=1e-6)
