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
import re

import numpy as np
import pytest

import gearsym
from gearsym.analysis import renormalisation as renorm
from gearsym.analysis.lyapunov import (LyapunovSettings, block_statistics, initial_vectors, lyapunov, qr_step,
                                       tangent_run)
from gearsym.analysis.shooting import shoot
from gearsym.cli.main import main
from gearsym.errors import EquilibriumError, SettingsError
from tests.scenarios import HOPF_FAST, ODE, STOP_OSCILLATOR, gear, ode, text_model
from tests.scenarios import gate_reference, reference_orbit

LORENZ_SPROTT = (0.906, 0.0, -14.572)
UEDA = (0.0999, -0.1499)
ROUNDING = 5e-4   # of the published digits


def test_lorenz_full_spectrum_matches_the_published_values_and_sums_to_the_divergence():
    """The default interval: the first trial intervals of 1 spread by about 20 (above two thirds of the limit,
    12), so it is halved once; the whole run then spreads by at most SPREAD_LIMIT."""
    s = ode("lorenz")
    p = s.params
    r = lyapunov(s, [1.0, 1.0, 1.0], lyap=LyapunovSettings(transient=50, duration=1000, spectrum=True))
    assert r.unit == "model time" and r.exponents_per_period is None and r.period is None
    assert r.interval_chosen and r.interval == 0.5 and len(r.running) == 2000
    assert 0 < r.spread <= renorm.SPREAD_LIMIT and r.equilibrium is None and r.note == ""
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
    _, lam = reference_orbit(*gate_reference(p), T, guess)
    r = lyapunov(s, guess, lyap=LyapunovSettings(transient=0, duration=1000, spectrum=True))
    np.testing.assert_allclose(r.exponents_per_time, np.log(np.abs(lam)) / T, atol=1e-3)


# --- tangent dynamics with saltation against two trajectories ------------------------------------------

@pytest.mark.slow   # long: run by the slow step (.ci/run)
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


# --- the renormalisation interval: the logs' spread within one interval ------------------------------------

@pytest.fixture(scope="module")
def hopf(tmp_path_factory):
    return text_model(HOPF_FAST, tmp_path_factory.mktemp("hopf"))


def test_the_default_interval_is_halved_until_the_spread_is_well_below_the_limit(hopf):
    """hopf_fast (mu = 30) on its cycle: exponents 0, -2, -mu in closed form, and the logs of an interval d
    spread by mu d. From 1 (spread 30) the interval is halved to 1/4 (7.5, below 12 = two thirds of the limit)."""
    mu = hopf.params["mu"]
    r = lyapunov(hopf, [1.0, 0.0, 0.5], lyap=LyapunovSettings(transient=20, duration=400, spectrum=True))
    assert r.interval_chosen and r.interval == 0.25
    assert abs(r.spread - mu * 0.25) < 1e-3
    for value, error, exact in zip(r.exponents_per_time, r.error, (0.0, -2.0, -mu)):
        assert abs(value - exact) <= 3 * error + 1e-3, (value, error, exact)
    assert abs(float(np.sum(r.exponents_per_time)) - (-2.0 - mu)) < 1e-5   # the divergence on the cycle


def test_a_given_interval_whose_logs_spread_too_far_is_refused_with_the_spread_and_a_suggestion(hopf):
    """At interval 1 the logs spread by mu = 30 > -log(eps)/2: refused, naming the spread and 1/4; the
    suggested interval then runs and gives the closed-form spectrum."""
    mu = hopf.params["mu"]
    with pytest.raises(SettingsError, match=r"the exponents part by up to (\S+) \(the spread of log\|R_ii\|\) "
                                            r"within one renormalisation interval of 1 .*-log\(eps\)/2 = 18.*"
                                            r"use a shorter interval: 0.25 is suggested") as info:
        lyapunov(hopf, [1.0, 0.0, 0.5], lyap=LyapunovSettings(transient=20, duration=400, spectrum=True,
                                                                 interval=1.0))
    named = float(re.search(r"part by up to (\S+) ", str(info.value)).group(1))
    assert abs(named - mu) < 0.05
    r = lyapunov(hopf, [1.0, 0.0, 0.5], lyap=LyapunovSettings(transient=20, duration=400, spectrum=True,
                                                                 interval=0.25))
    assert not r.interval_chosen and r.spread <= renorm.SPREAD_LIMIT
    assert abs(r.exponents_per_time[2] + mu) <= 3 * r.error[2] + 1e-3
    # the largest exponent alone has no such bound: nothing is taken off the first direction
    one = lyapunov(hopf, [1.0, 0.0, 0.5], lyap=LyapunovSettings(transient=20, duration=400, interval=1.0))
    assert abs(one.lambda1) <= 3 * one.lambda1_error + 1e-3


def test_why_the_spread_is_bounded_lorenz_at_the_origin_loses_its_weakest_direction_at_interval_1():
    """The tangent dynamics at the origin are exp(J t): the logs of an interval d spread by sqrt(1201) d (the
    eigenvalues (-11 +- sqrt(1201)) / 2, -beta). At d = 1 (34.7, near -log(eps) = 36) the weakest exponent of the
    aligned basis (the second half of the run) is 0.039 off; at d = 1/4 (8.7) it is right to 1e-6."""
    s = ode("lorenz")
    expected = np.sort(np.linalg.eigvals(lorenz_jacobian(s.params, 0.0, 0.0, 0.0)).real)[::-1]
    for d, off in ((1.0, True), (0.25, False)):
        n = int(round(40 / d))
        _, _, logs = tangent_run(s, np.zeros(3), initial_vectors(3, 3), intervals=n, dt=d, steps=int(1024 * d),
                                 settings=gearsym.Settings())
        assert abs(renorm.spread_of(logs) - math.sqrt(1201) * d) < 0.2
        aligned = logs[n // 2:].sum(axis=0) / ((n - n // 2) * d)
        assert bool(abs(aligned[2] - expected[2]) > 0.01) == off
        if not off:
            np.testing.assert_allclose(aligned, expected, rtol=0, atol=1e-6)


def test_a_chosen_interval_is_halved_and_the_run_repeated_when_the_whole_run_spreads_too_far(monkeypatch):
    """A trial that accepts interval 1 (its target raised to 30 here) while the whole Lorenz run spreads by about
    29 somewhere: the run is repeated at a shorter interval, whose spread is within the limit."""
    monkeypatch.setattr(renorm, "TRIAL_TARGET", 30.0)
    runs = []
    real = tangent_run

    def counted(*args, **kw):
        runs.append(kw["intervals"])
        return real(*args, **kw)
    monkeypatch.setattr(gearsym.analysis.lyapunov, "tangent_run", counted)
    s = ode("lorenz")
    r = lyapunov(s, [1.0, 1.0, 1.0], lyap=LyapunovSettings(transient=50, duration=1000, spectrum=True))
    assert runs[:2] == [renorm.TRIAL_INTERVALS, 1000] and len(runs) == 3 and runs[2] == 1000 / r.interval
    assert r.interval < 1 and r.spread <= renorm.SPREAD_LIMIT
    assert abs(float(np.sum(r.exponents_per_time)) + (s.params["sigma"] + 1 + s.params["beta"])) < 1e-6


def test_a_forced_spectrum_that_spreads_too_far_within_one_period_is_refused():
    """x'' + 2 zeta x' + x = cos(omega t) with zeta = 5: exponents -5 +- sqrt(24) = -0.10, -9.90, which part by
    9.8 T = 51 within one forcing period (T = 2 pi / 1.2); a forced model renormalises once a period at most."""
    s = ode("linear_oscillator").with_params(zeta=5.0)
    with pytest.raises(SettingsError, match=r"interval of 1 over the trial intervals.*renormalisation within one "
                                            r"forcing period is not supported: ask for the largest exponent only"):
        lyapunov(s, lyap=LyapunovSettings(transient=0, duration=100, spectrum=True))
    r = lyapunov(s, lyap=LyapunovSettings(transient=0, duration=100))
    assert abs(r.lambda1 - (-5.0 + math.sqrt(24.0))) < 1e-3


# --- constant solutions: the exponents of the point itself -------------------------------------------------

def lorenz_jacobian(p, x, y, z):
    return np.array([[-p["sigma"], p["sigma"], 0.0], [p["rho"] - z, -1.0, -x], [y, x, -p["beta"]]])


def real_parts(J):
    return np.sort(np.linalg.eigvals(J).real)[::-1]


@pytest.mark.parametrize("lyap", [
    LyapunovSettings(transient=0, duration=20, spectrum=True),                      # the interval chosen
    LyapunovSettings(transient=0, duration=20, spectrum=True, interval=1.0),        # a spread of 34.7, yet exact
    LyapunovSettings(transient=5, duration=20),                                     # the largest only
    LyapunovSettings(transient=0, duration=20, method="two-trajectory"),
], ids=["chosen", "interval-1", "largest", "two-trajectory"])
def test_lorenz_from_rest_gives_the_eigenvalues_at_the_origin_and_says_so(lyap):
    s = ode("lorenz")
    expected = real_parts(lorenz_jacobian(s.params, 0.0, 0.0, 0.0))[:3 if lyap.spectrum else 1]
    r = lyapunov(s, lyap=lyap)
    np.testing.assert_allclose(r.exponents_per_time, expected, rtol=0, atol=1e-6)
    assert np.all(np.abs(r.exponents_per_time - expected) <= r.error) and np.all(r.error < 1e-9)
    assert r.from_start and np.array_equal(r.equilibrium, np.zeros(3))
    assert r.note == ("the start state is an equilibrium (|F| = 0); the exponents are the real parts of its "
                      "Jacobian's eigenvalues")
    if lyap.spectrum:
        assert abs(float(np.sum(r.exponents_per_time)) + (s.params["sigma"] + 1 + s.params["beta"])) < 1e-9


def test_a_trajectory_that_converges_to_a_stable_equilibrium_has_its_eigenvalues():
    """Lorenz at rho = 10 (below the Hopf point 24.74): from (1, 1, 1) to C+ = (sqrt(beta (rho - 1)), same, rho - 1)."""
    s = ode("lorenz").with_params(rho=10.0)
    p = s.params
    c = math.sqrt(p["beta"] * (p["rho"] - 1))
    r = lyapunov(s, [1.0, 1.0, 1.0], lyap=LyapunovSettings(transient=200, duration=100, spectrum=True))
    np.testing.assert_allclose(r.equilibrium, [c, c, p["rho"] - 1], rtol=1e-9)
    np.testing.assert_allclose(r.exponents_per_time, real_parts(lorenz_jacobian(p, c, c, p["rho"] - 1)), atol=1e-6)
    assert not r.from_start and r.note.startswith("the trajectory converges to (4.89898, 4.89898, 9), an equilibrium")
    assert np.all(r.error < 1e-6)
    # on the z axis (invariant: x' = y' = 0 there) the flow falls into the saddle at the origin
    on_axis = lyapunov(ode("lorenz"), [0.0, 0.0, 5.0], lyap=LyapunovSettings(transient=100, duration=20,
                                                                            spectrum=True))
    assert on_axis.note.startswith("the trajectory converges to (0, 0, 0), an equilibrium (|F| = 0)")
    np.testing.assert_allclose(on_axis.exponents_per_time, real_parts(lorenz_jacobian(ode("lorenz").params, 0, 0, 0)),
                               atol=1e-6)


@pytest.fixture(scope="module")
def stop(tmp_path_factory):
    return text_model(STOP_OSCILLATOR, tmp_path_factory.mktemp("stop"))


def test_an_equilibrium_of_a_switching_model_off_its_surface_has_its_region_eigenvalues(stop):
    """From rest the force f = 0.2 swings the mass past the stop at b = 0.3 (an undamped swing reaches 2 f): it
    crosses the surface, then settles at (f, 0) below it, where J = [[0, 1], [-1, -2 zeta]]."""
    zeta, f = stop.params["zeta"], stop.params["f"]
    expected = real_parts(np.array([[0.0, 1.0], [-1.0, -2 * zeta]]))
    swing = gearsym.simulate(stop, [0.0, 0.0], (0.0, 10.0))
    assert swing.y[0].max() > stop.params["b"] and len(swing.events) > 0
    r = lyapunov(stop, lyap=LyapunovSettings(transient=300, duration=100, spectrum=True))
    np.testing.assert_allclose(r.equilibrium, [f, 0.0], atol=1e-12)
    np.testing.assert_allclose(r.exponents_per_time, expected, atol=1e-6)
    assert not r.from_start
    at = lyapunov(stop, [f, 0.0], lyap=LyapunovSettings(transient=0, duration=20, spectrum=True))
    assert at.from_start and "the start state is an equilibrium" in at.note
    np.testing.assert_allclose(at.exponents_per_time, expected, atol=1e-6)


def test_an_equilibrium_on_a_switching_surface_whose_sides_differ_is_refused(stop):
    s = stop.with_params(b=0.2)    # the equilibrium (f, 0) = (0.2, 0) on h_stop = x - b
    with pytest.raises(EquilibriumError, match=r"stays at \(0.2, 0\), a state where the field vanishes on the "
                                               r"switching surface h_stop, whose two sides have different Jacobians"):
        lyapunov(s, [0.2, 0.0], lyap=LyapunovSettings(transient=0, duration=20, spectrum=True))


def mathieu_floquet(a, q):
    """log|mu| / pi of the monodromy of y'' + (a - 2 q cos 2t) y = 0 over its period pi, by scipy."""
    from scipy.integrate import solve_ivp

    def variational(t, m):
        return (np.array([[0.0, 1.0], [-(a - 2 * q * math.cos(2 * t)), 0.0]]) @ m.reshape(2, 2)).ravel()
    M = solve_ivp(variational, (0.0, math.pi), np.eye(2).ravel(), rtol=1e-12, atol=1e-12).y[:, -1].reshape(2, 2)
    return np.sort(np.log(np.abs(np.linalg.eigvals(M))) / math.pi)[::-1]


def test_a_forced_model_at_rest_where_its_field_vanishes_has_its_floquet_exponents():
    """Mathieu's equation at rest: the exponents are its Floquet exponents; (a, q) = (1, 0.5) lies in the first
    tongue, so they are +-0.2431."""
    s = ode("mathieu")
    expected = mathieu_floquet(s.params["a"], s.params["q"])
    r = lyapunov(s, lyap=LyapunovSettings(transient=0, duration=40, spectrum=True))
    np.testing.assert_allclose(r.exponents_per_time, expected, atol=1e-6)
    assert r.from_start and r.note.startswith("the start state is a constant solution")
    assert np.all(r.error < 1e-6)
    np.testing.assert_allclose(r.exponents_per_period, expected * math.pi, atol=1e-6)


def test_the_poincare_exponent_at_a_constant_solution_is_its_floquet_exponent_too():
    s = ode("mathieu")
    r = gearsym.poincare(s, ps=gearsym.PoincareSettings(points=50, transient=0))
    assert abs(r.lyapunov.lambda1 - mathieu_floquet(s.params["a"], s.params["q"])[0]) < 1e-6
    assert r.lyapunov.from_start and r.lyapunov.note.startswith("the start state is a constant solution")
    moving = gearsym.poincare(s, [0.1, 0.0], ps=gearsym.PoincareSettings(points=50, transient=0))
    assert moving.lyapunov.note == "" and moving.lyapunov.equilibrium is None


def test_a_forced_switching_model_resting_inside_its_dead_zone_has_exponents_0_and_minus_2_zeta():
    """deadzone_oscillator with no force rests anywhere in |x| < b (a continuum: J = [[0, 1], [0, -2 zeta]])."""
    s = ode("deadzone_oscillator").with_params(F=0.0, Fm=0.0)
    r = lyapunov(s, [0.5, 0.0], lyap=LyapunovSettings(transient=0, duration=40, spectrum=True))
    np.testing.assert_allclose(r.exponents_per_time, [0.0, -2 * s.params["zeta"]], atol=1e-6)
    assert r.from_start and "constant solution" in r.note


def test_a_state_that_is_not_at_rest_is_not_called_an_equilibrium():
    r = lyapunov(ode("mathieu"), [0.1, 0.0], lyap=LyapunovSettings(transient=0, duration=40, spectrum=True))
    assert r.equilibrium is None and r.note == "" and not r.from_start


# --- the command line ---------------------------------------------------------------------------------------

LORENZ = str(ODE / "lorenz.toml")


def test_the_command_says_the_start_is_an_equilibrium_and_gives_its_eigenvalues(capsys):
    assert main(["lyapunov", LORENZ, "--spectrum", "--transient", "0", "--duration", "20", "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1] == ("the start state is an equilibrium (|F| = 0); the exponents are the real parts of its "
                      "Jacobian's eigenvalues; give --y0 to start elsewhere")
    assert "renormalised every 0.25 (chosen)" in out[0]
    assert main(["lyapunov", LORENZ, "--spectrum", "--transient", "0", "--duration", "20", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    p = ode("lorenz").params
    np.testing.assert_allclose(data["exponents_per_time"], real_parts(lorenz_jacobian(p, 0.0, 0.0, 0.0)), atol=1e-6)
    assert data["equilibrium"] == [0.0, 0.0, 0.0] and data["from_start"] is True and data["interval_chosen"] is True
    assert data["note"].startswith("the start state is an equilibrium")


def test_the_command_refuses_a_long_interval_and_an_equilibrium_on_a_surface(tmp_path, capsys):
    (tmp_path / "hopf.toml").write_text(HOPF_FAST)
    code = main(["lyapunov", str(tmp_path / "hopf.toml"), "--y0", "1,0,0.5", "--spectrum", "--transient", "20",
                 "--duration", "100", "--interval", "1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "part by up to 30 " in err and "0.25 is suggested" in err
    (tmp_path / "stop.toml").write_text(STOP_OSCILLATOR)
    code = main(["lyapunov", str(tmp_path / "stop.toml"), "--set", "b=0.2", "--y0", "0.2,0", "--spectrum",
                 "--transient", "0", "--duration", "20", "--quiet"])
    err = capsys.readouterr().err
    assert code == 3 and "on the switching surface h_stop" in err and len(err.strip().splitlines()) == 1
