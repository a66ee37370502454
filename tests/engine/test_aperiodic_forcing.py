"""Periodic analyses need a field that repeats over the forcing period: a frequency ratio beyond the denominator
limit (gearsym/periods.py), or a declared period the equations do not have, is refused instead of giving a
different system; a fractional ratio within the limit repeats over the common period."""

from __future__ import annotations

import numpy as np
import pytest

import gearsym
from gearsym.analysis.shooting import forcing_period_of, shoot
from gearsym.analysis.bifurcation import bifurcation_diagram
from gearsym.analysis.sweep import SweepSettings
from gearsym.engine.integrate import flow
from gearsym.engine.simulate import periodic_flow
from gearsym.errors import AperiodicForcingError
from tests import scenarios

WRONG_PERIOD = '''kind = "ode"
name = "wrong_period"
states = ["x", "v"]
period = "2*pi/omega"
[parameters]
zeta = 0.1
omega = 1.0
[equations]
x = "v"
v = "-2*zeta*v - x + cos(omega*t*t/10)"
'''


@pytest.fixture(scope="module")
def micro():
    return gearsym.load_system("micro_segment").with_params(Fp1=0.05)


AWKWARD = 0.1234567891   # no fraction p/q with q <= 100 within 8 ulps


@pytest.mark.slow   # long: run by the slow step (.ci/run)
def test_a_ratio_beyond_the_limit_does_not_repeat_and_is_refused(micro):
    half = micro.with_params(rho_p=AWKWARD)
    T = half.forcing_period
    # independent of the check: two periods from the same state in absolute time do not give the same map
    y = np.array([1.0, 0.0])
    first = flow(half, y, 0.0, T, steps=2048).y
    second = flow(half, y, T, 2 * T, steps=2048).y
    assert np.max(np.abs(first - second)) > 1e-3
    with pytest.raises(AperiodicForcingError, match=r"rho_p = 0.1234567891 is beyond the denominator limit 100"):
        forcing_period_of(half)
    with pytest.raises(AperiodicForcingError, match="simulate it instead"):
        shoot(half)
    # Lyapunov exponents run in absolute time: the end state is one integrator call over the whole span
    run = gearsym.lyapunov(half, y, lyap=gearsym.LyapunovSettings(transient=2, duration=20))
    assert run.unit.startswith("reference periods (aperiodic forcing, absolute time)")
    reference = flow(half, y, 0.0, 22 * T, steps=22 * 2048).y
    np.testing.assert_allclose(run.final_state, reference, rtol=0, atol=1e-7 * (1 + np.max(np.abs(reference))))


@pytest.mark.parametrize("rho, multiple", [(1.0, 1), (2.0, 1), (3.0, 1), (0.5, 2), (1.5, 2), (0.4, 5), (0.01, 100)])
def test_rational_ratios_repeat_over_the_common_period(micro, rho, multiple):
    s = micro.with_params(rho_p=rho)
    assert s.period_multiple == multiple
    assert forcing_period_of(s) == pytest.approx(multiple * s.reference_period, rel=1e-15)
    if True:   # the same check for every ratio
        T = s.forcing_period
        y = np.array([1.0, 0.0])
        n = 256 * multiple
        a, b = flow(s, y, 0.0, T, steps=n).y, flow(s, y, T, 2 * T, steps=n).y
        np.testing.assert_allclose(a, b, atol=1e-9)
        if multiple > 1:   # and not over one reference period: the multiple is needed
            T1 = s.reference_period
            a, b = flow(s, y, 0.0, T1, steps=256).y, flow(s, y, T1, 2 * T1, steps=256).y
            assert np.max(np.abs(a - b)) > 1e-6


def test_an_ode_model_declaring_a_period_its_equations_do_not_have_is_refused(tmp_path):
    path = tmp_path / "wrong_period.toml"
    path.write_text(WRONG_PERIOD)
    s = gearsym.load_system(path, backend="python")
    assert s.period_multiple == 1   # cos(omega t^2/10) has no frequency: the check of the field finds it
    with pytest.raises(AperiodicForcingError, match="wrong_period: the field does not repeat"):
        forcing_period_of(s)
    # a sweep labels each such point, with the reason, and goes on
    table = bifurcation_diagram(s, param="zeta", start=0.1, stop=0.2,
                                step=0.1, ss=SweepSettings(transient=4, record=4, lyapunov_periods=0, settle=0))
    assert [p.label for p in table.points] == ["failed", "failed"]
    assert all("does not repeat" in p.motion.reason for p in table.points)


def test_simulate_and_time_series_run_in_absolute_time_when_the_field_does_not_repeat(micro):
    half = micro.with_params(rho_p=AWKWARD)
    T = half.forcing_period
    y = np.array([1.0, 0.0])
    # the reference: one integrator call over [0, 4T] in absolute time, no period cut at all
    reference = flow(half, y, 0.0, 4 * T, steps=4 * 4096).y
    sim = gearsym.simulate(half, y, (0.0, 4 * T), t_eval=[0.0, 1.3 * T, 4 * T])
    np.testing.assert_allclose(sim.y[:, -1], reference, rtol=1e-6, atol=1e-6)
    series = gearsym.timeseries(half, y, ts=gearsym.TimeSeriesSettings(transient=0, duration=4,
                                                                         samples_per_period=64))
    np.testing.assert_allclose(series.y[:, -1], reference, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("backend", ["c", "python"])
def test_the_excitations_are_the_closed_forms_of_the_model(backend):
    """neither_shaft: kappa = 1 + ka sin(omega t), e = ea cos(omega t + phi_e) and its two derivatives
    (docs/models.md), from System.excitations, which the periodicity check compares one period apart."""
    import math

    s = gearsym.load_system("neither_shaft", backend=backend).with_params(omega=1.3, ka=0.2, ea=0.7, phi_e=0.4)
    p = s.params
    for t in (0.0, 0.77, 3.1):
        w = p["omega"] * t + p["phi_e"]
        expected = [1 + p["ka"] * math.sin(p["omega"] * t), p["ea"] * math.cos(w), -p["ea"] * p["omega"] * math.sin(w),
                    -p["ea"] * p["omega"] ** 2 * math.cos(w)]
        np.testing.assert_allclose(s.excitations(t), expected, rtol=1e-14, atol=1e-15)


def test_an_ode_term_at_a_third_of_the_declared_frequency_is_analysed_over_three_periods(tmp_path):
    path = tmp_path / "third.toml"
    path.write_text(WRONG_PERIOD.replace("wrong_period", "third").replace("cos(omega*t*t/10)", "cos(omega*t/3)"))
    s = gearsym.load_system(path, backend="python")
    assert s.period_multiple == 3
    assert forcing_period_of(s) == pytest.approx(3 * 2 * np.pi / s.params["omega"], rel=1e-14)


def test_two_stage_second_mesh_at_an_aperiodic_ratio_is_seen_not_to_repeat():
    """two_stage with its second mesh at a frequency ratio beyond the denominator limit (a time-varying
    stiffness) does not repeat over any period *in contact*; the periodicity probe once looked only at a state
    where both meshes are apart (no stiffness in the field), called it periodic, and the per-period integration
    (``periodic_flow``: lyapunov, poincare, sweeps) then restarted every period at phase 0 -- silently wrong."""
    s = scenarios.gear("two_stage").with_params(rho_m2=0.4000123457)
    T = s.forcing_period
    y = 0.37 + 0.11 * np.arange(s.n_state)
    drive = [1] * len(s.switching_names)   # every mesh in drive contact
    # the evidence, independently: the contact field one period apart differs
    assert np.max(np.abs(s.rhs(0.3 * T, y, sides=drive) - s.rhs(1.3 * T, y, sides=drive))) > 1e-3
    with pytest.raises(AperiodicForcingError, match=r"two_stage: the frequency ratio rho_m2 = 0.4000123457 is beyond the denominator limit 100"):
        forcing_period_of(s)
    # the Lyapunov run keeps absolute time: its end state is one call over the whole span
    y1 = np.zeros(s.n_state)
    run = gearsym.lyapunov(s, y1, lyap=gearsym.LyapunovSettings(transient=0, duration=20))
    whole = flow(s, y1, 0.0, 20 * T, steps=20 * 2048).y
    np.testing.assert_allclose(run.final_state, whole, rtol=0, atol=1e-7 * (1 + np.max(np.abs(whole))))
    # and the per-period integration keeps absolute time: it equals one call over the whole span
    y0 = np.zeros(s.n_state)
    y0[0], y0[2] = 5.0, 5.5
    one = flow(s, y0, 0.0, 3 * T, steps=3 * 1024).y
    per = periodic_flow(s, y0, 0.0, 3 * T, steps=3 * 1024, settings=gearsym.Settings())[0]
    np.testing.assert_allclose(per, one, rtol=0, atol=1e-8)


def test_two_stage_with_a_whole_ratio_still_repeats():
    s = scenarios.gear("two_stage").with_params(rho_m2=2.0)
    assert forcing_period_of(s) == s.forcing_period


def test_a_map_over_a_ratio_labels_its_aperiodic_points_failed_and_goes_on(tmp_path, capsys):
    """rho_m2 = 0.355 = 71/200 lies beyond the limit inside the box: that point is failed with nan, as a sweep's
    point is, and the others are computed (the map stopped there with exit 2 and left an empty partial table,
    which then refused the next run)."""
    from gearsym.cli.main import main
    from gearsym.io.tables import read_table

    out = tmp_path / "m.csv"
    argv = ["map", "two_stage", "--x", "rho_m2", "0.3", "0.41", "3", "--y", "zeta", "0.05", "0.05", "1",
            "--transient", "2", "--record", "4", "--max-period", "2", "--steps", "32", "--quiet", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    rows, _ = read_table(out)
    assert [(float(r["rho_m2"]), r["label"]) for r in rows] == [(0.3, "unresolved"), (0.355, "failed"),
                                                                 (0.41, "unresolved")]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "m.json"]
    with pytest.raises(AperiodicForcingError, match="rho_m2 = 0.355 is beyond the denominator limit 100"):
        forcing_period_of(scenarios.gear("two_stage").with_params(rho_m2=0.355))


def test_a_fixed_start_sweep_in_lanes_labels_an_aperiodic_point_failed_as_the_carried_sweep_does():
    """In lanes (fixed start, C backend) the aperiodic point was integrated as if its reference period were a
    forcing period, and its samples at it were labelled as a motion ('unresolved'); it is failed with the
    reason, as the carried sweep's point (the scalar path) is."""
    s = scenarios.gear("two_stage")
    ss = SweepSettings(transient=2, record=4, settle=0, lyapunov_periods=0, progress=False)
    cheap = gearsym.Settings(steps=32)
    runs = {mode: bifurcation_diagram(s, param="rho_m2", start=0.3, stop=0.41, step=0.055, settings=cheap, ss=ss,
                                      fixed_start=mode == "fixed") for mode in ("fixed", "up")}
    for mode, table in runs.items():
        (point,) = [p for p in table.points if abs(p.value - 0.355) < 1e-12]
        assert point.label == "failed", (mode, point.label)
        assert "rho_m2 = 0.355 is beyond the denominator limit 100" in point.motion.reason
        assert len(point.samples) == 0
