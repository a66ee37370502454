"""The generic hybrid core on expression models: regions from surfaces, saltation, events inside a step, sliding.

Every reference here is independent of the generated code: the fields are
written in numpy in tests/scenarios.py and integrated by scipy's DOP853 with
scipy's own event location, restarted at each crossing.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
from gearsym.analysis.shooting import shoot
from gearsym.engine.integrate import flow
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError, ModelFileError
from tests.scenarios import deadzone_field, fd_monodromy, gate_reference, piecewise_flow, reference_orbit

ROOT = Path(__file__).parents[2]
ODE = ROOT / "tests" / "data" / "ode"


def _cases():
    """(model, field, surfaces, start of the shooting): the dead-zone oscillator at omega = 0.8 has unstable
    period-1 orbits beside its stable one and a long irregular transient from rest, so its shooting starts near
    the stable orbit (the reference orbit is found from the same start, independently)."""
    gate = gearsym.derive(ODE / "gate_oscillator.toml")
    dead = gearsym.derive(ODE / "deadzone_oscillator.toml")
    p, q = gate.params, dead.params
    return {
        "gate": (gate, *gate_reference(p), None),
        "deadzone": (dead, deadzone_field(q["zeta"], q["b"], q["Fm"], q["F"], q["omega"]),
                     [lambda t, y: y[0] - q["b"], lambda t, y: y[0] + q["b"]], [0.8, 2.7]),
    }


CASES = _cases()


@pytest.mark.parametrize("backend", ["c", "python"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_monodromy_and_multipliers_match_an_event_located_reference(case, backend):
    model, field, surfaces, start = CASES[case]
    system = gearsym.load_system(model, backend=backend)
    orbit = shoot(system, start)
    assert orbit.converged and orbit.stable
    T = system.forcing_period
    y_ref, lam_ref = reference_orbit(field, surfaces, T, orbit.state)
    np.testing.assert_allclose(orbit.state, y_ref, atol=1e-8)
    np.testing.assert_allclose(orbit.multipliers, lam_ref, atol=1e-6)
    M_ref = fd_monodromy(lambda y: piecewise_flow(field, surfaces, y, 0.0, T)[0], y_ref)
    np.testing.assert_allclose(orbit.monodromy, M_ref, atol=1e-6)


def test_without_saltation_the_gate_monodromy_is_wrong():
    model, field, surfaces, _ = CASES["gate"]
    system = gearsym.load_system(model, backend="c")
    orbit = shoot(system)
    T = system.forcing_period
    M_ref = fd_monodromy(lambda y: piecewise_flow(field, surfaces, y, 0.0, T)[0], orbit.state)
    wrong = flow(system, orbit.state, 0.0, T, steps=1024, variational=True, settings=Settings(saltation=False))
    assert np.abs(wrong.monodromy - M_ref).max() > 1e-2


def test_the_field_is_that_of_the_region_not_of_the_stage_state():
    """On either side of the surface, ``sides`` picks the field; the state alone does not."""
    system = gearsym.load_system(CASES["gate"][0], backend="c")
    y = np.array([0.3, -0.7])   # x > 0: damped side
    damped, undamped = system.rhs(0.0, y, sides=[1]), system.rhs(0.0, y, sides=[-1])
    assert damped[1] - undamped[1] == pytest.approx(-system.params["c"] * y[1])
    np.testing.assert_array_equal(system.rhs(0.0, y), damped)


@pytest.mark.parametrize("case, span", [("gate", (0.5, 1.5)), ("deadzone", (0.4, 1.2))])
def test_resonance_curve_over_three_to_one_runs_without_newton_failure(case, span):
    system = gearsym.load_system(CASES[case][0], backend="c")
    branches = resonance_curve(system, start=span[0], stop=span[1], cont=ContinuationSettings(step=0.05))
    main = branches[0]
    assert main.end.reason == "left the range", main.end
    values = [p.value for p in main.points]
    assert min(values) <= span[0] + 1e-12 and max(values) >= span[1] - 1e-12
    assert all(p.stable is not None for p in main.points)
    # one point of the curve against the reference
    mid = main.points[len(main.points) // 2]
    field = (gate_reference(system.params, omega=mid.value)[0] if case == "gate" else
             deadzone_field(*(system.params[k] for k in ("zeta", "b", "Fm", "F")), mid.value))
    _, lam = reference_orbit(field, CASES[case][2], 2 * np.pi / mid.value, mid.state)
    np.testing.assert_allclose(mid.multipliers, lam, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("backend", ["c", "python"])
@pytest.mark.parametrize("c, steps, tol, where", [(0.9995, 64, 1e-4, 0.5), (1 - 2e-6, 1024, 1e-9, 0.5),
                                                  (0.99999, 64, 1e-3, 0.3)])
def test_a_surface_crossed_twice_inside_one_step_is_located_both_times(backend, c, steps, tol, where):
    """x = cos t rises above c = cos(a) for |t| < a only, and both crossings sit inside one step.

    At 64 steps per period with c = 0.9995 (and at the papers' 1024 with a
    contact only 2e-6 deep) the grid straddles each peak, so the ends of every
    step lie below the surface. The crossing times are located on the RK4 step
    map, whose own error at 64 steps (4e-5 after three periods) sets the
    tolerance there. With c = 0.99999 the contact lasts a tenth of a step and
    its peak sits at 0.3 of the step, away from the middle: the lowest point of
    the distance must be found where it is, on the step's interpolant (the
    crossings' slope is only sin(a) = 0.0045 there, so the step map's error in
    the state is 200 times larger in time: hence 1e-3).
    """
    system = gearsym.load_system(ODE / "peak_surface.toml", backend=backend).with_params(c=c)
    a, H = np.arccos(c), 2 * np.pi / steps
    t0 = -(steps // 4 + where) * H          # each peak at the fraction `where` of a step
    out = flow(system, [np.cos(t0), -np.sin(t0)], t0, t0 + 3 * 2 * np.pi, steps=3 * steps, record=True,
               log_events=16)
    assert np.all(out.samples[:, 0] < c), "the step ends never see the surface: only the check inside a step can"
    expected = sorted(2 * np.pi * k + s * a for k in range(3) for s in (-1, 1))
    assert out.events == 6
    np.testing.assert_allclose(out.event_log[:, 0], expected, atol=tol)
    np.testing.assert_array_equal(out.event_log[:, 2], [1, -1] * 3)   # up through, then back down
    np.testing.assert_allclose(out.event_log[:, 3], c, atol=1e-9)      # the logged state lies on the surface


COULOMB = """
import sys, gearsym
from gearsym.engine.integrate import flow
from gearsym.errors import IntegrationError
s = gearsym.load_system(sys.argv[1], backend=sys.argv[2])
try:
    flow(s, [2.0, 0.0], 0.0, 200 * s.forcing_period, steps=200 * 1024)
except IntegrationError as err:
    print(err.status, err.surface, float(err.time), *err.state)
    print(err)
"""


@pytest.mark.parametrize("backend", ["c", "python"])
def test_coulomb_friction_stops_promptly_naming_sliding(backend):
    out = subprocess.run([sys.executable, "-c", COULOMB, str(ODE / "coulomb.toml"), backend], capture_output=True,
                         text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    first, message = out.stdout.strip().splitlines()
    status, surface, t, x, v = first.split()
    assert (status, surface) == ("sliding", "h_v")
    assert "slides along the switching surface h_v" in message and "not supported" in message
    # at the sticking point the velocity vanishes and the spring plus forcing cannot beat friction
    mu, F, omega = 0.5, 0.3, 1.0
    assert abs(float(v)) < 1e-9
    assert abs(-float(x) + F * np.cos(omega * float(t))) < mu


def test_an_untied_condition_is_refused_at_load(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text((ODE / "gate_oscillator.toml").read_text().replace('h_x = "x"', 'h_x = "x - 1"'))
    with pytest.raises(ModelFileError, match=r"equations\.v: the condition x >= 0 is tied to no switching surface; "
                                             r"declare it under \[switching\], for example h = \"x\""):
        gearsym.derive(path)


def test_a_condition_on_a_scaled_surface_expression_is_tied(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text((ODE / "gate_oscillator.toml").read_text().replace("step(x)", "step(-2*x)"))
    system = gearsym.load_system(path, backend="c")
    y = np.array([0.3, -0.7])   # -2x < 0: undamped here, on the positive side of h_x = x
    undamped, damped = system.rhs(0.0, y, sides=[1]), system.rhs(0.0, y, sides=[-1])
    np.testing.assert_array_equal(system.rhs(0.0, y), undamped)
    assert damped[1] - undamped[1] == pytest.approx(-system.params["c"] * y[1])


def test_the_papers_method_at_1024_steps_is_within_2e_5_of_a_located_reference():
    """neither_shaft, contact damping, origin at contact, total backlash 7, mesh time scale, omega = 1.6.

    The periodic orbit found with events = "paper" at 1024 steps per period
    lies 8.5e-6 from the one found with located events at 65536 steps (this
    machine); the located method at 1024 steps lies within 1e-9 of it.
    """
    options = {"mesh_damping": "contact", "backlash_origin": "contact", "backlash_eta": "total",
               "time_scale": "mesh"}
    system = gearsym.load_system("neither_shaft", options=options, backend="c").with_params(omega=1.6)
    ref = shoot(system, settings=Settings(steps=65536))
    paper = shoot(system, ref.state, settings=Settings(events="paper"))
    located = shoot(system, ref.state)
    assert ref.converged and paper.converged and located.converged
    assert np.abs(paper.state - ref.state).max() < 2e-5
    assert np.abs(located.state - ref.state).max() < 1e-9


@pytest.mark.parametrize("kwargs, message", [
    ({"method": "rk45"}, r"method = 'rk45' is not one of rk4, dp45"),
    ({"events": "locate "}, r"events = 'locate ' is not one of locate, paper"),
    ({"steps": 0}, r"steps must be a whole number in \[16, 16777216\], not 0"),
    ({"steps": 2**32 + 1}, r"steps must be a whole number"),
    ({"steps": 1024.0}, r"steps must be a whole number"),
    ({"rtol": 0.0}, r"rtol must be a positive finite number below 1"),
    ({"atol": float("nan")}, r"atol must be a positive finite number, not nan"),
    ({"saltation": "yes"}, r"saltation must be True or False"),
    ({"max_events_per_step": 0}, r"max_events_per_step must be a whole number"),
    ({"method": "dp45", "events": "paper"}, r"events = 'paper' is a fixed-step method"),
])
def test_bad_settings_raise_settings_errors(kwargs, message):
    with pytest.raises(gearsym.SettingsError, match=message):
        Settings(**kwargs)


def test_every_settings_problem_is_listed_at_once():
    with pytest.raises(gearsym.SettingsError) as info:
        Settings(method="rk45", events="exact", steps=-1)
    assert len(info.value.problems) == 3


def test_dp45_needs_the_c_backend_and_says_so():
    system = gearsym.load_system(CASES["gate"][0], backend="python")
    with pytest.raises(gearsym.SettingsError, match="method = 'dp45' needs the C backend"):
        flow(system, [0.0, 0.0], 0.0, 1.0, steps=10, settings=Settings(method="dp45"))


def test_dp45_records_on_its_dense_output():
    """The recorded grid of dp45 agrees with RK4 at many steps, so nothing fell back to RK4 at the coarse grid."""
    system = gearsym.load_system(CASES["gate"][0], backend="c")
    T = system.forcing_period
    fine = flow(system, [1.0, 0.0], 0.0, T, steps=8192, record=True).samples[::128]
    dp = flow(system, [1.0, 0.0], 0.0, T, steps=64, record=True, settings=Settings(method="dp45"))
    coarse = flow(system, [1.0, 0.0], 0.0, T, steps=64, record=True)
    assert np.abs(dp.samples - fine).max() < 1e-7
    assert np.abs(coarse.samples - fine).max() > 1e-6   # a 64-step RK4 record could not pass


@pytest.mark.parametrize("y0, message", [
    ([1.0], r"the start state must be 2 finite numbers \(x, v\), not 1"),
    ([1.0, float("nan")], r"the start state must be finite"),
    (["a", "b"], r"the start state must be 2 real numbers"),
])
def test_flow_checks_its_start_state(y0, message):
    system = gearsym.load_system(CASES["gate"][0], backend="c")
    with pytest.raises(gearsym.ParameterError, match=message):
        flow(system, y0, 0.0, 1.0, steps=10)
