"""The common period: trains and ode models whose frequencies are in rational ratios are analysed over it.

Every number is checked against an independent computation written here:
scipy's ``solve_ivp`` on the generated right-hand side (not gearsym's
integrators, not its variational equations or saltation), finite
differences for the monodromy, and exact fractions for the rule.
"""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gearsym
from gearsym.analysis.gear_quantities import orbit_quantities
from gearsym.analysis.shooting import forcing_period_of, shoot
from gearsym.errors import AperiodicForcingError, SettingsError
from gearsym.periods import MAX_COMMON_MULTIPLE, RATIO_ULPS, common_multiple, ratio_fraction

TWO_TONE = Path(__file__).parents[1] / "data" / "ode" / "two_tone_impact.toml"


def _phi(system, y0, T, *, rtol=1e-12, atol=1e-13):
    out = solve_ivp(lambda t, y: system.rhs(t, y), (0.0, T), np.asarray(y0, dtype=float), method="DOP853",
                    rtol=rtol, atol=atol)
    assert out.success, out.message
    return out.y[:, -1]


def _phi_across(system, y0, T, *, rtol=1e-12, atol=1e-13):
    """``_phi`` for a field with a kink at ``x = 0``: each crossing located by scipy's events and the
    integration restarted there, so no adaptive step straddles it."""
    t, y = 0.0, np.asarray(y0, dtype=float)
    crossing = lambda t, y: y[0]   # noqa: E731
    crossing.terminal = True
    while t < T:
        out = solve_ivp(lambda t, y: system.rhs(t, y), (t, T), y, method="DOP853", rtol=rtol, atol=atol,
                        events=crossing, first_step=None)
        assert out.status >= 0, out.message
        if out.status == 0:
            return out.y[:, -1]
        t, y = float(out.t_events[0][0]), out.y_events[0][0]
        # step off the surface on the side the flow goes to, by a tiny exact-enough Taylor step
        dt = 1e-12 * max(1.0, T)
        y = y + dt * system.rhs(t, y)
        t += dt
    return y


def _fd_monodromy(system, y0, T, h=1e-6, phi=None):
    phi = phi or _phi
    n = len(y0)
    M = np.empty((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = h * (1.0 + abs(y0[j]))
        M[:, j] = (phi(system, y0 + d, T) - phi(system, y0 - d, T)) / (2 * d[j])
    return M


def _matched(found, reference, tol):
    """Every multiplier in ``found`` has a partner in ``reference`` within ``tol`` (one each)."""
    left = list(reference)
    for z in found:
        k = int(np.argmin([abs(z - w) for w in left]))
        assert abs(z - left[k]) <= tol, (z, left[k])
        left.pop(k)


# ------------------------------------------------------------------------------------------ the rule

def test_the_rule_reads_floats_as_the_smallest_denominator_fraction_within_a_few_ulps():
    assert ratio_fraction(1.5) == Fraction(3, 2)
    assert ratio_fraction(0.4) == Fraction(2, 5)
    assert ratio_fraction(2.0) == Fraction(2)
    assert ratio_fraction(0.1234567891) is None
    assert ratio_fraction(1.5 + 1e-9) is None
    # at the tolerance and just past it: the double 0.4 lies 0.4 ulp above 2/5, so k ulps above it lie
    # k + 0.4 ulps from 2/5: within 8 ulps for k = 7, beyond for k = 8
    def up(k):
        v = 0.4
        for _ in range(k):
            v = math.nextafter(v, 1.0)
        return v

    assert abs(Fraction(0.4) - Fraction(2, 5)) == pytest.approx(0.4 * math.ulp(0.4), rel=1e-3)
    assert ratio_fraction(up(RATIO_ULPS - 1)) == Fraction(2, 5)
    assert ratio_fraction(up(RATIO_ULPS)) is None


def test_the_denominator_limit_and_the_common_multiple_limit():
    N = MAX_COMMON_MULTIPLE
    assert ratio_fraction(1 / N) == Fraction(1, N)
    assert ratio_fraction(7 / N) == Fraction(7, N) if math.gcd(7, N) == 1 else True
    assert ratio_fraction(1 / (N + 1)) is None
    assert common_multiple([1.0, 1 / N]).multiple == N
    beyond = common_multiple([1 / 9, 1 / 13], ["a", "b"])     # each within the limit, together 117
    assert beyond.multiple is None and "after 117 reference periods, beyond the limit of 100" in beyond.problem
    one = common_multiple([1 / 101], ["rho_x"])
    assert one.multiple is None and one.problem.startswith("the frequency ratio rho_x = ")
    assert "is beyond the denominator limit 100" in one.problem
    assert common_multiple([1.0, 1.5, 2 / 3]).multiple == 6


# ------------------------------------------------------------------------------------------ two_stage at 5T

@pytest.fixture(scope="module")
def two_stage():
    return gearsym.load_system("two_stage", backend="c")


@pytest.fixture(scope="module")
def orbit(two_stage):
    return shoot(two_stage)


def test_two_stage_has_a_common_period_of_five_mesh_periods(two_stage):
    T = two_stage.reference_period
    assert two_stage.period_multiple == 5
    assert forcing_period_of(two_stage) == pytest.approx(5 * T, rel=1e-15)
    # independently: the field at a contact state repeats over 5 T and not over T
    y = 0.37 + 0.11 * np.arange(two_stage.n_state)
    drive = [1] * len(two_stage.switching_names)
    for t in (0.3, 1.7, 4.1):
        a = two_stage.rhs(t * T, y, sides=drive)
        np.testing.assert_allclose(two_stage.rhs(t * T + 5 * T, y, sides=drive), a, rtol=1e-10, atol=1e-10)
        assert np.max(np.abs(two_stage.rhs(t * T + T, y, sides=drive) - a)) > 1e-3


def test_periodic_two_stage_is_a_fixed_point_of_scipy_over_five_periods(two_stage, orbit):
    assert orbit.converged, orbit.reason
    T = two_stage.reference_period
    assert orbit.period == pytest.approx(5 * T, rel=1e-15)
    python = gearsym.load_system("two_stage", backend="python")   # the generated Python right-hand side
    end = _phi(python, orbit.state, 5 * T, rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(end - orbit.state)) <= 1e-6 * (1 + np.max(np.abs(orbit.state)))
    # and it is no fixed point over one reference period
    one = _phi(python, orbit.state, T, rtol=1e-9, atol=1e-10)
    assert np.max(np.abs(one - orbit.state)) > 1e-3


def test_the_floquet_multipliers_of_two_stage_equal_a_finite_difference_monodromy(two_stage, orbit):
    M = _fd_monodromy(two_stage, orbit.state, orbit.period)
    _matched(orbit.multipliers, np.linalg.eigvals(M), 1e-6)


def test_the_mesh_quantities_of_two_stage_are_measured_at_the_resolution_of_every_reference_period(two_stage, orbit):
    # an orbit of Q = 5 reference periods is measured with settings.steps steps in each of them, as it was shot;
    # measured with settings.steps over the whole common period (12.8 steps a mesh period at 64), the largest
    # mesh force was 4e-3 off
    settings = gearsym.Settings(steps=64)
    run = orbit_quantities(two_stage, orbit, settings=settings)
    assert len(run.times) == 5 * 64 + 1
    python = gearsym.load_system("two_stage", backend="python")   # scipy on the generated Python right-hand side
    path = solve_ivp(lambda t, y: python.rhs(t, y), (0.0, orbit.period), orbit.state, method="DOP853", rtol=1e-11,
                     atol=1e-12, dense_output=True)
    ts = np.linspace(0.0, orbit.period, 20001)
    forces = np.array([two_stage.mesh_state(t, y)[0] for t, y in zip(ts, path.sol(ts).T)])
    for j, mesh in enumerate(run.meshes):
        assert mesh.regime == "no-impact"
        assert mesh.max_force == pytest.approx(forces[:, j].max(), rel=1e-4)
        assert mesh.min_force == pytest.approx(forces[:, j].min(), rel=1e-4)


def test_the_time_series_of_two_stage_has_its_poincare_points_and_spectrum_on_the_common_period(two_stage):
    # 3 + 12 reference periods at Q = 5: the Poincare points at phase 0 of the common period (15 T; they were at
    # 3 T and 8 T, its phase 3/5), the spectra over the last 10 (whole common periods: the second mesh's 0.4 is a
    # line; over all 12 it fell between the lines 5/12 and 4/12 and leaked)
    from gearsym.analysis.spectra import TimeSeriesSettings, timeseries

    T = two_stage.reference_period
    series = timeseries(two_stage, settings=gearsym.Settings(steps=64),
                        ts=TimeSeriesSettings(transient=3, duration=12, samples_per_period=32))
    at = [k for k, t in enumerate(series.t) if abs(t / (5 * T) - round(t / (5 * T))) < 1e-9]
    assert [round(series.t[k] / T) for k in at] == [5, 10, 15]
    np.testing.assert_array_equal(series.poincare, series.y[:, at].T)
    assert series.spectrum_span == 10
    force = series.forces[1, -1 - 10 * 32:-1]   # the last 10 periods, by numpy's FFT
    lines = np.abs(np.fft.rfft(force - force.mean())) * 2 / len(force)
    frequency = np.fft.rfftfreq(len(force), d=1 / 32)
    k = int(np.argmin(np.abs(frequency - 0.4)))
    assert frequency[k] == pytest.approx(0.4, abs=1e-12)
    j = int(np.argmin(np.abs(series.force_spectrum.frequency - 0.4)))
    assert series.force_spectrum.frequency[j] == pytest.approx(0.4, abs=1e-12)
    assert series.force_spectrum.amplitude[1, j] == pytest.approx(lines[k], rel=1e-9)
    with pytest.raises(SettingsError, match=r"duration = 4 reference periods holds no whole common period of "
                                            r"two_stage \(5 reference periods\)"):
        timeseries(two_stage, ts=TimeSeriesSettings(transient=0, duration=4))


def test_the_transient_of_a_time_series_runs_at_the_resolution_of_its_record(two_stage):
    # settings.steps per reference period, as simulate (the record) takes them, whatever Q is: the record's first
    # state is simulate's state after the transient; the transient had Q = 5 times finer steps before
    from gearsym.analysis.lyapunov import start_state
    from gearsym.analysis.spectra import TimeSeriesSettings, timeseries

    T, coarse = two_stage.reference_period, gearsym.Settings(steps=64)
    series = timeseries(two_stage, settings=coarse, ts=TimeSeriesSettings(transient=3, duration=5))
    y0 = start_state(two_stage, None)
    after = gearsym.simulate(two_stage, y0, (0.0, 3 * T), settings=coarse).y[:, -1]
    finer = gearsym.simulate(two_stage, y0, (0.0, 3 * T), settings=gearsym.Settings(steps=5 * 64)).y[:, -1]
    np.testing.assert_allclose(series.y[:, 0], after, rtol=0, atol=1e-12)
    assert np.max(np.abs(after - finer)) > 1e-9   # the two resolutions are told apart


def test_a_ratio_parameter_change_recomputes_the_common_period(two_stage):
    assert two_stage.with_params(rho_m2=1.5).period_multiple == 2
    assert two_stage.with_params(rho_m2=2.0).period_multiple == 1
    aperiodic = two_stage.with_params(rho_m2=0.1234567891)
    assert aperiodic.period_multiple is None
    with pytest.raises(AperiodicForcingError, match=r"rho_m2 = 0.1234567891 is beyond the denominator limit 100"):
        forcing_period_of(aperiodic)
    with pytest.raises(AperiodicForcingError, match="beyond the denominator limit"):
        shoot(aperiodic)
    # the original is unchanged
    assert two_stage.period_multiple == 5


# ------------------------------------------------------------------------------------------ generic: an ode model

def test_an_ode_model_with_two_tones_is_analysed_at_its_common_period():
    s = gearsym.load_system(TWO_TONE, backend="c")
    py = gearsym.load_system(TWO_TONE, backend="python")   # the generated Python right-hand side, for scipy
    omega = s.params["omega"]
    assert s.period_multiple == 2
    assert forcing_period_of(s) == pytest.approx(2 * (2 * math.pi / omega), rel=1e-14)
    orbit = shoot(s, settings=gearsym.Settings(steps=8192), shooting=gearsym.ShootingSettings(transient=20))
    assert orbit.converged, orbit.reason
    T = orbit.period
    end = _phi(py, orbit.state, T)
    np.testing.assert_allclose(end, orbit.state, rtol=0, atol=1e-7)
    assert np.max(np.abs(_phi(py, orbit.state, T / 2) - orbit.state)) > 1e-3
    # the orbit crosses the switching surface (x changes sign), so the saltation is exercised
    path = solve_ivp(lambda t, y: py.rhs(t, y), (0.0, T), orbit.state, method="DOP853", rtol=1e-10, atol=1e-12,
                     dense_output=True)
    xs = path.sol(np.linspace(0.0, T, 400))[0]
    assert xs.min() < 0 < xs.max()
    # the monodromy by scipy: the variational equations with the generated Python Jacobian, each crossing of
    # x = 0 located by scipy's events (the field is continuous there, so the saltation matrix is the identity)
    def augmented(t, z):
        return np.concatenate([py.rhs(t, z[:2]), (py.jacobian(t, z[:2]) @ z[2:].reshape(2, 2)).ravel()])

    crossing = lambda t, z: z[0]   # noqa: E731
    crossing.terminal = True
    t, z = 0.0, np.concatenate([orbit.state, np.eye(2).ravel()])
    while True:
        out = solve_ivp(augmented, (t, T), z, method="DOP853", rtol=1e-13, atol=1e-14, events=crossing)
        assert out.status >= 0, out.message
        if out.status == 0:
            z = out.y[:, -1]
            break
        t, z = float(out.t_events[0][0]), out.y_events[0][0]
        z, t = z + 1e-13 * augmented(t, z), t + 1e-13   # step off the surface
    np.testing.assert_allclose(orbit.monodromy, z[2:].reshape(2, 2), rtol=0, atol=1e-8)
    _matched(orbit.multipliers, np.linalg.eigvals(z[2:].reshape(2, 2)), 1e-8)
    # and finite differences of scipy runs, which their event restarts limit to about 1e-5 here
    _matched(orbit.multipliers, np.linalg.eigvals(_fd_monodromy(py, orbit.state, T, h=1e-5, phi=_phi_across)), 3e-5)


def test_the_derived_report_states_the_common_period():
    model = gearsym.derive("two_stage")
    text = model.text()
    assert "common period: 5 T (frequency ratios 1, rho_m2 = 2/5)" in text
    assert model.as_dict()["period"] == {"reference": "2*pi/omega", "multiple": 5, "ratios": ["1", "rho_m2"],
                                         "fractions": ["1", "2/5"], "problem": None}
    ode = gearsym.derive(TWO_TONE)
    assert "common period: 2 T (frequency ratios 1/2)" in ode.text()


def test_a_resonance_curve_of_two_stage_follows_orbits_of_the_common_period(two_stage):
    from gearsym.analysis.continuation import ContinuationSettings, resonance_curve

    curve = resonance_curve(two_stage, param="omega", start=1.0, stop=0.97, cont=ContinuationSettings(max_points=5))
    point = curve[0].points[-1]
    assert point.multiple == 1 and point.value != 1.0
    at = two_stage.with_params(omega=point.value)
    T = 5 * 2 * math.pi / point.value
    assert at.forcing_period == pytest.approx(T, rel=1e-14)
    python = gearsym.load_system("two_stage", backend="python").with_params(omega=point.value)
    end = _phi(python, point.state, T, rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(end - point.state)) <= 1e-6 * (1 + np.max(np.abs(point.state)))


def test_a_frequency_ratio_cannot_be_continued(two_stage):
    from gearsym.analysis.continuation import resonance_curve
    from gearsym.errors import SettingsError

    with pytest.raises(SettingsError, match=r"'rho_m2' sets the frequency ratio rho_m2, so the common period jumps"):
        resonance_curve(two_stage, param="rho_m2", start=0.4, stop=0.5)


def test_a_time_series_counts_reference_periods_and_strobes_each_common_period():
    s = gearsym.load_system(TWO_TONE, backend="c")
    ts = gearsym.TimeSeriesSettings(transient=40, duration=40, samples_per_period=32)
    series = gearsym.timeseries(s, ts=ts)
    T = 2 * math.pi / s.params["omega"]
    assert series.t[-1] - series.t[0] == pytest.approx(40 * T, rel=1e-12)
    assert len(series.poincare) == 21   # one per common period of 2 T, both ends included
    # the response's spectrum has its lines at the two forcing frequencies, 1 and 3/2 of the reference
    spec = series.spectrum
    top = spec.frequency[np.argsort(-spec.amplitude[0])[:6]]
    assert np.min(np.abs(top - 1.0)) < 1e-9 and np.min(np.abs(top - 1.5)) < 1e-9
    # the stroboscopic points repeat (a stable periodic response of the common period), those one T apart do not
    strobe = series.poincare
    np.testing.assert_allclose(strobe[-1], strobe[-2], atol=1e-6)
    half = series.y[:, ::32].T
    assert np.max(np.abs(half[-1] - half[-2])) > 1e-3


def test_a_ratio_from_tooth_counts_is_exact(tmp_path):
    """Two stages of 17/53 and 19/71 teeth: the second mesh runs at 19/53 of the first, a common period of 53
    mesh periods, read exactly from the teeth (the double nearest to 19/53), not from the radii's rounding."""
    text = (Path(gearsym.__file__).parent / "models" / "builtin" / "two_stage.toml").read_text()
    text = text.replace("frequency_ratio = 0.4\n", "")
    for mesh, (za, zb) in (("m1", (17, 53)), ("m2", (19, 71))):
        head = f"[meshes.{mesh}]\n"
        start = text.index(head)
        end = text.index("damping", start)
        text = text[:start] + head + text[start + len(head):end].split("ra =")[0] + \
            f"ra = {0.002 * za / 2!r}\nrb = {0.002 * zb / 2!r}\nteeth_a = {za}\nteeth_b = {zb}\n" + text[end:]
    path = tmp_path / "toothed.toml"
    path.write_text(text.replace('name = "two_stage"', 'name = "toothed"'))
    from gearsym.models import load_spec

    train = load_spec(path)
    rho = next(m for m in train.meshes if m.name == "m2").frequency_ratio.value
    assert rho == float(Fraction(19, 53))
    assert ratio_fraction(rho) == Fraction(19, 53)
    assert common_multiple([1.0, rho]).multiple == 53
