"""Poincaré maps: stroboscopic points of periodic orbits, switching-surface and hyperplane sections."""

import math

import numpy as np
import pytest

import gearsym
from gearsym.analysis.lyapunov import LyapunovSettings, lyapunov
from gearsym.analysis.poincare import (PhaseSection, PlaneSection, PoincareSettings, SurfaceSection, parse_section,
                                       poincare)
from gearsym.analysis.shooting import shoot
from gearsym.errors import SettingsError, UnforcedModelError
from tests.scenarios import gear, ode
from tests.scenarios import gate_flow


@pytest.mark.parametrize("omega, multiple", [(0.5, 1), (0.9, 2)])
def test_stroboscopic_points_of_a_stable_orbit_equal_the_shooting_state(omega, multiple):
    s = gear("neither_shaft").with_params(omega=omega)
    orbit = shoot(s, multiple=multiple)
    assert orbit.converged and orbit.stable
    r = poincare(s, ps=PoincareSettings(points=8, transient=600))
    assert r.motion.label == f"period-{multiple}" and r.motion.period == multiple
    images = [orbit.state]
    for _ in range(multiple - 1):
        images.append(gearsym.flow(s, images[-1], 0.0, s.forcing_period, steps=1024).y)
    # every point is one of the orbit's points at phase 0, to 1e-6
    for p in r.points:
        assert min(np.max(np.abs(p - q)) for q in images) < 1e-6
    np.testing.assert_allclose(r.times, s.forcing_period * np.arange(601, 609), rtol=1e-14)


def test_a_section_at_another_forcing_phase():
    s = ode("gate_oscillator")
    orbit = shoot(s)
    T = s.forcing_period
    phase = 2.0
    r = poincare(s, section=PhaseSection(phase), ps=PoincareSettings(points=3, transient=200))
    expected = gearsym.flow(s, orbit.state, 0.0, phase / (2 * math.pi) * T, steps=512).y
    np.testing.assert_allclose(r.points, np.tile(expected, (3, 1)), atol=1e-7)
    assert str(r.section) == "phase:2"


def test_a_switching_surface_section_holds_the_located_crossings():
    s = ode("gate_oscillator")
    p = s.params
    orbit = shoot(s)
    T = s.forcing_period
    r = poincare(s, orbit.state, section=SurfaceSection("h_x", +1), ps=PoincareSettings(points=4, transient=0))
    assert r.motion is None and r.complete
    np.testing.assert_allclose(r.points[:, 0], 0.0, atol=1e-10)   # on the surface x = 0
    assert np.all(r.points[:, 1] > 0)                                # crossed upwards
    # the reference: scipy's own event location on the field written in numpy
    _, events = gate_flow(p, orbit.state, 0.0, T)
    t_up = next(t for t, k, side in events if side == 1)
    np.testing.assert_allclose(r.times[0], t_up, atol=1e-7)
    y_up = gate_flow(p, orbit.state, 0.0, t_up)[0]
    np.testing.assert_allclose(r.points[0], y_up, atol=1e-7)
    np.testing.assert_allclose(r.points[1:], np.tile(r.points[0], (3, 1)), atol=1e-8)   # once per period
    both = poincare(s, orbit.state, section=SurfaceSection("h_x"), ps=PoincareSettings(points=4, transient=0))
    assert list(np.sign(both.points[:, 1])) == [1, -1, 1, -1] or list(np.sign(both.points[:, 1])) == [-1, 1, -1, 1]


def test_a_hyperplane_section_gives_the_extrema_of_the_orbit():
    s = ode("gate_oscillator")
    orbit = shoot(s)
    tops = poincare(s, orbit.state, section=parse_section("plane:v=0:-", state_names=s.state_names),
                    ps=PoincareSettings(points=3, transient=0))
    bottoms = poincare(s, orbit.state, section=PlaneSection((0.0, 1.0), 0.0, +1),
                       ps=PoincareSettings(points=3, transient=0))
    np.testing.assert_allclose(tops.points[:, 1], 0.0, atol=1e-11)
    np.testing.assert_allclose(bottoms.points[:, 1], 0.0, atol=1e-11)
    assert (tops.points[0, 0] - bottoms.points[0, 0]) / 2 == pytest.approx(orbit.amplitude, abs=1e-8)


def test_an_autonomous_flow_has_hyperplane_sections_but_no_stroboscopic_one():
    s = ode("lorenz")
    r = poincare(s, [1.0, 1.0, 1.0], section=PlaneSection((0.0, 0.0, 1.0), 27.0, -1),
                 ps=PoincareSettings(points=50, transient=20, interval=0.5))
    np.testing.assert_allclose(r.points[:, 2], 27.0, atol=1e-9)
    assert r.lyapunov.unit == "model time" and r.lyapunov.exponents_per_period is None
    assert r.lyapunov.lambda1 > 0
    with pytest.raises(UnforcedModelError, match="no forcing phase"):
        poincare(s, [1.0, 1.0, 1.0])


def test_the_exponent_along_the_map_is_that_of_the_same_trajectory():
    s = gear("neither_shaft").with_params(omega=1.3)
    r = poincare(s, ps=PoincareSettings(points=200, transient=100))
    ref = lyapunov(s, lyap=LyapunovSettings(transient=100, duration=200))
    assert r.motion.label == "chaotic"
    assert r.lyapunov.lambda1 == pytest.approx(ref.lambda1, abs=1e-12)
    np.testing.assert_allclose(r.points[-1], ref.final_state, atol=1e-12)


def test_a_section_never_crossed_is_reported_incomplete():
    s = ode("gate_oscillator")
    r = poincare(s, section=PlaneSection((1.0, 0.0), 50.0), ps=PoincareSettings(points=5, transient=0,
                                                                              max_duration=20))
    assert not r.complete and len(r.points) == 0


def test_the_phase_section_defaults_to_phase_0():
    assert parse_section("phase") == PhaseSection(0.0)
    assert parse_section("phase:0.5") == PhaseSection(0.5)


@pytest.mark.parametrize("text, match", [
    ("surface:h_y", "'h_y' is not a switching surface of this model"),
    ("surface:h_x:up", "the direction must be \\+ or -"),
    ("plane:w=0", "a plane is STATE=VALUE"),
    ("plane:x=abc", "the value must be a finite number"),
    ("phase:abc", "the phase must be a number"),
    ("phase:", "the phase must be a number"),   # a colon with no phase after it is not phase 0
    ("phase:7", r"in \[0, 2 pi\)"),
    ("circle", "is not phase, phase:RAD, surface:NAME or plane:STATE=VALUE"),
])
def test_bad_sections_are_refused(text, match):
    with pytest.raises(SettingsError, match=match):
        parse_section(text, state_names=("x", "v"), surfaces=("h_x",))


def test_a_surface_the_model_lacks_is_refused():
    with pytest.raises(SettingsError, match="not a switching surface of duffing"):
        poincare(ode("duffing"), section=SurfaceSection("h_x"))
    with pytest.raises(SettingsError, match="the plane normal has 3 entries"):
        poincare(ode("duffing"), section=PlaneSection((1.0, 0.0, 0.0)))


def test_an_exponent_over_one_interval_says_it_has_no_error_estimate():
    # two crossings of x = 0 lie within one forcing period: one renormalisation interval, so no block error; the
    # line said "± nan"
    from gearsym.plot.poincare import exponent_text

    s = ode("gate_oscillator")
    r = poincare(s, shoot(s).state, section=SurfaceSection("h_x"), ps=PoincareSettings(points=2, transient=0))
    assert r.lyapunov.duration == 1 and math.isnan(r.lyapunov.error[0])
    text = exponent_text(r.lyapunov)
    assert "nan" not in text and "±" not in text
    assert text.endswith(f"; no error estimate: the points span 1 forcing periods, ask for more points)")
    assert f"{r.lyapunov.exponents_per_period[0]:.4f} per period" in text
