"""Motion labels from Poincaré points, amplitude spectra, and the four-panel time series."""

import math

import numpy as np
import pytest

from gearsym.analysis.classify import ClassifySettings, classify, converging, detect_period
from gearsym.analysis.spectra import TimeSeriesSettings, amplitude_spectrum, timeseries
from gearsym.errors import SettingsError
from tests.scenarios import ode


def cycle(points, times):
    return [list(p) for p in points] * times


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_the_period_of_repeating_points(n):
    rng = np.random.default_rng(n)
    base = rng.normal(size=(n, 2))
    assert detect_period(cycle(base, 6)) == n
    assert classify(cycle(base, 6)).label == f"period-{n}"


def test_a_repeat_within_the_tolerance_counts_and_one_outside_does_not():
    base = np.array([[1.0, 2.0], [3.0, -1.0]])
    pts = np.array(cycle(base, 8))
    scale = 1 + 3.0
    near = pts + 0.4e-6 * scale * (-1) ** np.arange(16)[:, None] / 2
    assert detect_period(near, tol=1e-6) == 2
    far = pts.copy()
    far[7] += 3e-6 * scale
    assert detect_period(far, tol=1e-6) == 0
    assert detect_period(far, tol=1e-5) == 2


def test_a_period_needs_two_repeats_in_the_record():
    pts = cycle(np.arange(10.0)[:, None] * [1.0, 0.0], 1) + [[0.0, 0.0]]
    assert detect_period(pts, max_period=16) == 0   # period 10 seen once only in 11 points


def test_labels_of_points_with_no_period():
    rng = np.random.default_rng(0)
    torus = [[math.cos(0.5 * k * math.sqrt(5)), math.sin(0.5 * k * math.sqrt(5))] for k in range(32)]
    chaos = rng.normal(size=(32, 2))
    cs = ClassifySettings()
    assert classify(chaos, lambda1=0.05, error=0.001, cs=cs).label == "chaotic"
    assert classify(chaos, lambda1=0.002, error=0.001, cs=cs).label == "quasi-periodic"   # not 3 errors from 0
    assert classify(torus, lambda1=0.0001, error=0.001, cs=cs).label == "quasi-periodic"
    assert classify(torus, lambda1=-0.05, error=0.001, cs=cs).label == "unresolved"
    assert classify(torus).label == "unresolved"   # no exponent to judge by
    spiral = [[0.95 ** k * (-1) ** k, 0.0] for k in range(32)]     # a period-1 orbit still being reached
    assert converging(spiral) == 1
    assert classify(spiral, lambda1=-0.0001, error=0.001).label == "unresolved"
    assert "close in on a period-1 orbit" in classify(spiral, lambda1=-0.0001, error=0.001).reason


def test_points_within_a_few_percent_of_a_period_are_unresolved_not_quasi_periodic():
    """Next to a period doubling a 2T orbit carries a slowly dying 4T wobble: no period to 1e-6, no trend in 32
    samples, an exponent zero within its error. That is not a torus."""
    pts = [[(1.0 if k % 2 else -1.0) + 0.01 * math.cos(2.3 * k), 0.5] for k in range(32)]
    assert detect_period(pts) == 0 and converging(pts) == 0
    m = classify(pts, lambda1=-0.0005, error=0.001)
    assert m.label == "unresolved" and "nearly period-2" in m.reason
    assert classify(pts, lambda1=-0.0005, error=0.001, cs=ClassifySettings(near_tol=0.001)).label == "quasi-periodic"


def test_the_amplitude_spectrum_against_a_direct_discrete_fourier_sum():
    T = 2 * math.pi / 1.3
    n_per, periods = 32, 8
    t = np.arange(n_per * periods) * (T / n_per)
    x = 1.5 + 0.7 * np.cos(2 * math.pi * t / (2 * T) + 0.3) + 0.2 * np.sin(2 * math.pi * 3 * t / T)
    s = amplitude_spectrum(x[None, :], T / n_per, unit_period=T)
    N = len(t)
    for k in range(1, 40):
        direct = abs(sum(x[j] * np.exp(-2j * math.pi * k * j / N) for j in range(N))) * 2 / N
        assert s.amplitude[0, k] == pytest.approx(direct, abs=1e-12)
    assert s.frequency[np.argsort(s.amplitude[0])[-2:]].tolist() == [3.0, 0.5]
    assert s.amplitude[0, 0] == pytest.approx(0.0, abs=1e-12)    # the mean is removed
    assert s.unit == "forcing frequency"


def test_the_time_series_of_a_linear_oscillator_has_the_exact_response_amplitude():
    s = ode("linear_oscillator")
    zeta, omega = s.params["zeta"], s.params["omega"]
    r = timeseries(s, ts=TimeSeriesSettings(transient=300, duration=20, samples_per_period=64))
    exact = 1 / math.sqrt((1 - omega ** 2) ** 2 + (2 * zeta * omega) ** 2)
    k = int(np.argmax(r.spectrum.amplitude[0]))
    assert r.spectrum.frequency[k] == 1.0
    assert r.spectrum.amplitude[0, k] == pytest.approx(exact, rel=1e-6)
    assert r.y.shape == (2, 20 * 64 + 1) and r.poincare.shape == (21, 2)
    np.testing.assert_allclose(r.poincare, np.tile(r.poincare[0], (21, 1)), atol=1e-9)


def test_the_time_series_of_a_discontinuous_model_logs_its_crossings():
    s = ode("deadzone_oscillator")
    r = timeseries(s, ts=TimeSeriesSettings(transient=200, duration=10, samples_per_period=64))
    assert len(r.events) > 0 and set(r.events.names) == {"h_drive", "h_back"}
    assert np.all((r.events.t >= r.t[0]) & (r.events.t <= r.t[-1]))


def test_an_autonomous_time_series_is_in_model_time():
    r = timeseries(ode("lorenz"), [1.0, 1.0, 1.0], ts=TimeSeriesSettings(transient=5, duration=10,
                                                                          samples_per_period=50))
    assert r.period is None and len(r.poincare) == 0 and r.spectrum.unit == "cycles per unit time"
    assert r.t[0] == 5.0 and r.t[-1] == pytest.approx(15.0)


def test_bad_time_series_settings():
    with pytest.raises(SettingsError, match="samples_per_period must be a whole number"):
        TimeSeriesSettings(samples_per_period=1)
    with pytest.raises(SettingsError, match="must be whole numbers"):
        timeseries(ode("gate_oscillator"), ts=TimeSeriesSettings(transient=1.5))
