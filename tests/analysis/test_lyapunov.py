"""Lyapunov exponents: published values of classical flows, Floquet multipliers of periodic orbits, saltation.

Published values (base e, per unit time):

* Lorenz, sigma = 10, rho = 28, beta = 8/3: (0.906, 0, -14.572), J. C. Sprott,
  "Lyapunov exponent of the Lorenz attractor", https://sprott.physics.wisc.edu/chaos/lorenzle.htm
  (RK4, step 0.001, over 1e6 time units). The sum is the divergence of the
  flow, -(sigma + 1 + beta), a constant.
* Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t (Y. Ueda, J. Stat. Phys.
  20, 181 (1979); J. C. Sprott, Chaos and Time-Series Analysis, Oxford 2003,
  pp. 182-183): (0.0999, 0, -0.1499) with the time direction's zero
  exponent, as listed at https://sites.google.com/view/lyapunov-spectrum/home/duffing_eqs.
  The two exponents of the forced oscillator are the first and last; their
  sum is the divergence, -0.05.
"""

import json
import math

import numpy as np
import pytest

import gearsym
from gearsym.analysis.lyapunov import LyapunovSettings, block_statistics, lyapunov, qr_step
from gearsym.analysis.shooting import shoot
from gearsym.errors import SettingsError
from tests.scenarios import gear, ode
from tests.scenarios import gate_field, reference_orbit

LORENZ_SPROTT = (0.906, 0.0, -14.572)
UEDA = (0.0999, -0.1499)
ROUNDING = 5e-4   # of the published digits


def test_lorenz_full_spectrum_matches_the_published_values_and_sums_to_the_divergence():
    s = ode("lorenz")
    p = s.params
    r = lyapunov(s, [1.0, 1.0, 1.0], lyap=LyapunovSettings(transient=50, duration=1000, spectrum=True))
    assert r.unit == "model time" and r.exponents_per_period is None and r.period is None
    assert np.all(r.error > 0) and r.error[0] < 0.03
    for value, error, published in zip(r.exponents_per_time, r.error, LORENZ_SPROTT):
        assert abs(value - published) <= 3 * error + ROUNDING, (value, error, published)
    divergence = -(p["sigma"] + 1 + p["beta"])   # trace of the Jacobian, the same everywhere
    assert abs(float(np.sum(r.exponents_per_time)) - divergence) < 1e-6


def test_a_renormalisation_interval_of_an_autonomous_flow_can_be_set():
    s = ode("lorenz")
    a = lyapunov(s, [1.0, 1.0, 1.0], lyap=LyapunovSettings(transient=50, duration=500, interval=0.25))
    b = lyapunov(s, [1.0, 1.0, 1.0], lyap=LyapunovSettings(transient=50, duration=500, interval=2.0))
    assert a.interval == 0.25 and len(a.running) == 2000 and len(b.running) == 250
    assert abs(a.lambda1 - b.lambda1) <= 3 * math.hypot(a.lambda1_error, b.lambda1_error)
    assert abs(a.lambda1 - LORENZ_SPROTT[0]) <= 3 * a.lambda1_error + ROUNDING


def test_ueda_oscillator_largest_exponent_matches_the_published_value():
    s = ode("ueda")
    r = lyapunov(s, [1.0, 0.0], lyap=LyapunovSettings(transient=100, duration=3000, spectrum=True))
    assert r.unit == "forcing periods" and r.period == pytest.approx(2 * math.pi)
    assert r.error[0] < 0.005
    for value, error, published in zip(r.exponents_per_time, r.error, UEDA):
        assert abs(value - published) <= 3 * error + ROUNDING, (value, error, published)
    assert abs(float(np.sum(r.exponents_per_time)) + s.params["k"]) < 1e-6
    np.testing.assert_allclose(r.exponents_per_period, r.exponents_per_time * 2 * math.pi, rtol=1e-14)
    two = lyapunov(s, [1.0, 0.0], lyap=LyapunovSettings(transient=100, duration=3000, method="two-trajectory"))
    assert abs(two.lambda1 - UEDA[0]) <= 3 * two.lambda1_error + ROUNDING


@pytest.mark.parametrize("omega, multiple", [(0.5, 1), (0.9, 2)])
def test_on_a_stable_orbit_lambda1_is_log_of_the_largest_multiplier_over_the_period(omega, multiple):
    s = gear("neither_shaft").with_params(omega=omega)
    orbit = shoot(s, multiple=multiple)
    assert orbit.converged and orbit.stable
    expected = math.log(abs(orbit.multipliers[0])) / orbit.period
    r = lyapunov(s, orbit.state, lyap=LyapunovSettings(transient=0, duration=2000))
    assert abs(r.lambda1 - expected) < 1e-3
    assert abs(r.exponents_per_period[0] - expected * s.forcing_period) < 1e-3 * s.forcing_period


def test_on_a_discontinuous_ode_model_lambda1_matches_a_scipy_reference_orbit():
    s = ode("gate_oscillator").with_params(omega=2.0)    # real multipliers
    p = s.params
    T = s.forcing_period
    guess = shoot(s).state
    _, lam = reference_orbit(gate_field(p["c"], p["F"], p["omega"]), [lambda t, y: y[0]], T, guess)
    r = lyapunov(s, guess, lyap=LyapunovSettings(transient=0, duration=1000, spectrum=True))
    np.testing.assert_allclose(r.exponents_per_time, np.log(np.abs(lam)) / T, atol=1e-3)


# --- tangent dynamics with saltation against two trajectories ------------------------------------------

def test_tangent_and_two_trajectory_agree_on_a_chaotic_gear_attractor_and_dropping_saltation_breaks_it():
    """neither_shaft, contact-only damping: the gate makes the field jump at separation, S != I.

    At zeta = 0.2, omega = 1.15 the attractor is chaotic. With the saltation
    matrices the tangent estimate equals the two-trajectory one within two
    combined errors (the two follow trajectories that part by rounding, so the
    estimates are independent); without them it is off by more than three, and on
    the same trajectory (the tangent runs with and without saltation integrate
    the state alike) the bias is more than five times its own error.
    """
    s = gear("neither_shaft", (("mesh_damping", "contact"),)).with_params(zeta=0.2, omega=1.15)
    run = LyapunovSettings(transient=500, duration=4000)
    tangent = lyapunov(s, lyap=run)
    two = lyapunov(s, lyap=LyapunovSettings(transient=500, duration=4000, method="two-trajectory"))
    wrong = lyapunov(s, settings=gearsym.Settings(saltation=False), lyap=run)
    assert tangent.lambda1 > 5 * tangent.lambda1_error    # chaotic
    combined = math.hypot(tangent.lambda1_error, two.lambda1_error)
    assert abs(tangent.lambda1 - two.lambda1) <= 2 * combined
    assert wrong.saltation is False and tangent.saltation is True
    assert abs(wrong.lambda1 - two.lambda1) > 3 * combined
    # on the same trajectory the difference is measured per interval; without saltation it is systematic
    T = s.forcing_period

    def per_interval(r):
        total = r.running[:, 0] * T * np.arange(1, len(r.running) + 1)
        return np.diff(np.concatenate([[0.0], total]))[:, None]
    np.testing.assert_array_equal(wrong.final_state, tangent.final_state)
    bias, bias_error = block_statistics(per_interval(wrong) - per_interval(tangent), T, 20)
    assert bias[0] > 5 * bias_error[0]


def test_tangent_and_two_trajectory_agree_on_a_chaotic_ode_model():
    """The two methods follow trajectories that part by rounding (the tangent method runs many periods per
    integrator call), so their estimates are independent: they must agree within two combined errors."""
    s = ode("deadzone_oscillator").with_params(omega=1.2)
    a = lyapunov(s, lyap=LyapunovSettings(transient=200, duration=4000))
    b = lyapunov(s, lyap=LyapunovSettings(transient=200, duration=4000, method="two-trajectory"))
    assert a.lambda1 > 5 * a.lambda1_error
    assert abs(a.lambda1 - b.lambda1) <= 2 * math.hypot(a.lambda1_error, b.lambda1_error)


# --- the pieces, and what is refused --------------------------------------------------------------------

def test_qr_step_and_block_statistics_against_hand_values():
    M = np.array([[2.0, 1.0], [0.0, 0.5]])
    Q, logs = qr_step(np.eye(2), M)
    np.testing.assert_allclose(logs, np.log([2.0, 0.5]))
    np.testing.assert_allclose(Q.T @ Q, np.eye(2), atol=1e-15)
    logs = np.array([[1.0], [3.0], [1.0], [3.0]])
    mean, err = block_statistics(logs, 0.5, 2)
    assert mean[0] == pytest.approx(4.0) and err[0] == pytest.approx(0.0)
    mean, err = block_statistics(np.array([[1.0], [1.0], [3.0], [3.0]]), 0.5, 2)
    assert err[0] == pytest.approx(np.std([2.0, 6.0], ddof=1) / math.sqrt(2))


def test_the_json_form_has_the_documented_keys():
    forced = lyapunov(ode("gate_oscillator"), lyap=LyapunovSettings(transient=10, duration=40)).as_dict()
    assert {"exponents_per_time", "exponents_per_period", "error", "method", "transient", "duration"} <= set(forced)
    auto = lyapunov(ode("lorenz"), [1, 1, 1], lyap=LyapunovSettings(transient=1, duration=40)).as_dict()
    assert "exponents_per_period" not in auto and auto["unit"] == "model time"
    json.dumps(auto)


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "wolf"}, "method = 'wolf' is not one of tangent, two-trajectory"),
    ({"method": "two-trajectory", "spectrum": True}, "largest exponent only"),
    ({"duration": 10, "blocks": 20}, "fewer than blocks = 20"),
    ({"transient": -1}, "transient must be a finite number >= 0"),
    ({"separation": 0.5}, "separation must be a positive finite number below 0.01"),
    ({"interval": 0}, "interval must be a positive finite number"),
])
def test_bad_settings_are_refused(kwargs, match):
    with pytest.raises(SettingsError, match=match):
        LyapunovSettings(**kwargs)


def test_a_forced_model_counts_whole_periods():
    with pytest.raises(SettingsError, match="must be whole numbers"):
        lyapunov(ode("gate_oscillator"), lyap=LyapunovSettings(transient=10.5, duration=40))
