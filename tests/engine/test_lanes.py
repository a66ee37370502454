"""Blocks of lanes (``gs_rk4_lanes`` through :func:`gearsym.engine.lanes.lane_flows`) against the scalar ``flow``.

Each lane of a block is one integration with its own start, parameters,
sides, events and status; what a lane returns must be what
:func:`gearsym.engine.integrate.flow` returns for it alone, to the bit (the
state, the monodromy with saltation, the recorded grid and the counts), on
every built-in model and on ``kind = "ode"`` models with switching, with lanes
that cross their surfaces at different steps, and with one lane that stops
(sliding, divergence) while the others finish. The scalar kernel itself is held
to independent references in tests/engine/test_hybrid_core.py and
tests/engine/test_glide.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gearsym.analysis.lanes import uses_lanes
from gearsym.engine.integrate import flow
from gearsym.engine.lanes import lane_flows
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError, SettingsError
from tests import scenarios

ROOT = Path(__file__).resolve().parents[2]
BUILT_INS = sorted(p.name for p in (ROOT / "generated").iterdir() if (p / "model.c").is_file())
CASES = [("gear", name, {}) for name in BUILT_INS if name != "two_stage"]
CASES += [("gear", "two_stage", {"e1": 3.0, "omega": 1.0, "rho_m2": 2.0}), ("ode", "deadzone_oscillator", {}),
          ("ode", "gate_oscillator", {})]
STEPS = 256


def _system(kind, name, params):
    return (scenarios.gear(name) if kind == "gear" else scenarios.ode(name)).with_params(**params)


def _starts(system, count: int = 4) -> list[np.ndarray]:
    """``count`` states on or near the attractor, at different places of it (so the lanes cross at different
    steps): the state after 30 periods from rest, then after a further fraction of a period each, at phase 0."""
    T = system.forcing_period
    y = flow(system, np.zeros(system.n_state), 0.0, 30 * T, steps=30 * STEPS).y
    out = [y]
    for k in range(1, count):
        out.append(flow(system, y, 0.0, k * T / count, steps=k * STEPS // count).y * (1 + 0.05 * k))
    return out


@pytest.mark.parametrize("kind, name, params", CASES, ids=[name for _, name, _ in CASES])
@pytest.mark.parametrize("variational", [False, True], ids=["state", "variational"])
def test_each_lane_is_the_scalar_flow_to_the_bit(kind, name, params, variational):
    """State only, the lanes run in lockstep (gs_glide_lanes); with Phi, one after the other."""
    system = _system(kind, name, params)
    T, periods = system.forcing_period, 6
    # state only: a full block of 8 lanes and a short one of 3, whose lanes run alone (the drivetrains, slow to
    # integrate: one short block of 5, in lockstep)
    starts = _starts(system, 5 if variational or name in scenarios.DRIVETRAINS else 11)
    lanes = lane_flows([system] * len(starts), starts, [(0.0, periods * T)] * len(starts), steps=periods * STEPS,
                       variational=variational, record=True)
    firsts = []
    for y0, lane in zip(starts, lanes):
        alone = flow(system, y0, 0.0, periods * T, steps=periods * STEPS, variational=variational, record=True,
                     log_events=4)
        assert not isinstance(lane, IntegrationError), lane
        np.testing.assert_array_equal(lane.y, alone.y)
        if variational:
            np.testing.assert_array_equal(lane.monodromy, alone.monodromy)
        np.testing.assert_array_equal(lane.samples, alone.samples)
        assert (lane.events, lane.evaluations, lane.steps, lane.grazing) == (alone.events, alone.evaluations,
                                                                            alone.steps, alone.grazing)
        if alone.events:
            firsts.append(int(alone.event_log[0, 0] / (T / STEPS)))
    if name in scenarios.DRIVETRAINS:   # their mesh contact holds at these parameters: no crossing to test
        return
    # every lane crosses, and the lanes' first crossings lie in different grid steps
    assert len(firsts) == len(starts) and len(set(firsts)) > 1, firsts


def test_lanes_with_their_own_parameters_and_spans():
    """A parameter map's lanes: another forcing frequency each, so another period, span and step size."""
    system = scenarios.gear("neither_shaft")
    omegas = (0.79, 1.1, 1.3, 1.9)
    systems = [system.with_params(omega=w) for w in omegas]
    starts = [np.array([0.5, -0.2])] * 4
    spans = [(0.0, 5 * s.forcing_period) for s in systems]
    plain = lane_flows(systems, starts, spans, steps=5 * STEPS, record=True)   # in lockstep
    for s, y0, (a, b), lane in zip(systems, starts, spans, plain):
        np.testing.assert_array_equal(lane.samples, flow(s, y0, a, b, steps=5 * STEPS, record=True).samples)
    lanes = lane_flows(systems, starts, spans, steps=5 * STEPS, variational=True, renormalise=STEPS)
    for s, y0, (a, b), lane in zip(systems, starts, spans, lanes):
        alone = flow(s, y0, a, b, steps=5 * STEPS, variational=True, renormalise=STEPS)
        np.testing.assert_array_equal(lane.y, alone.y)
        np.testing.assert_array_equal(lane.monodromy, alone.monodromy)
        np.testing.assert_array_equal(lane.logs, alone.logs)


def test_lanes_of_one_parameter_set_at_other_times_or_with_one_other_point():
    """The lockstep reads one excitation table for lanes of one parameter set, grid and place in it; lanes that
    start at other times (another place in the forcing), or a block with one other parameter point, read their
    own. Each is the scalar flow to the bit."""
    system = scenarios.gear("neither_shaft").with_params(omega=0.79)
    span = 3 * system.forcing_period
    starts = _starts(system, 8)
    # the same step size in every lane (t1 - t0 is the span exactly), so only the start time or the stiffness
    # amplitude ka (in the excitations, not in the period) tells the tables apart
    assert all((k / 8 + span) - k / 8 == span for k in range(8))
    for systems, spans in (([system] * 8, [(k / 8, k / 8 + span) for k in range(8)]),
                           ([system] * 7 + [system.with_params(ka=0.2)], [(0.0, span)] * 8)):
        lanes = lane_flows(systems, starts, spans, steps=3 * STEPS, record=True)
        for s, y0, (a, b), lane in zip(systems, starts, spans, lanes):
            alone = flow(s, y0, a, b, steps=3 * STEPS, record=True)
            np.testing.assert_array_equal(lane.samples, alone.samples)
            assert (lane.events, lane.evaluations) == (alone.events, alone.evaluations)
            assert alone.events   # the lanes cross (and so leave the lockstep and come back to it)


@pytest.mark.parametrize("variational", [False, True], ids=["state", "variational"])
def test_a_lane_that_slides_stops_alone_and_the_others_finish(variational):
    """coulomb's weakly forced lane sticks (sliding, refused with its reason); its strongly forced lanes never
    stop, and finish as they do alone."""
    system = scenarios.ode("coulomb")
    systems = [system, system.with_params(F=2.0), system.with_params(F=2.0), system.with_params(F=2.5)]
    starts = [np.array([0.0, 0.0]), np.array([1.0, 0.5]), np.array([-2.0, 1.0]), np.array([0.3, -3.0])]
    span = 8 * system.forcing_period
    lanes = lane_flows(systems, starts, [(0.0, span)] * 4, steps=8 * STEPS, variational=variational)
    with pytest.raises(IntegrationError) as alone:
        flow(systems[0], starts[0], 0.0, span, steps=8 * STEPS, variational=variational)
    assert isinstance(lanes[0], IntegrationError) and lanes[0].status == "sliding"
    assert str(lanes[0]) == str(alone.value) and lanes[0].time == alone.value.time
    for s, y0, lane in zip(systems[1:], starts[1:], lanes[1:]):
        ref = flow(s, y0, 0.0, span, steps=8 * STEPS, variational=variational)
        assert ref.events > 4
        np.testing.assert_array_equal(lane.y, ref.y)
        if variational:
            np.testing.assert_array_equal(lane.monodromy, ref.monodromy)


def test_a_lane_that_diverges_stops_alone():
    """A softening Duffing lane escapes to infinity in finite time; the hardening lanes beside it finish."""
    system = scenarios.ode("duffing")
    systems = [system, system.with_params(beta=-1.0), system]
    starts = [np.array([0.1, 0.0]), np.array([3.0, 3.0]), np.array([-1.0, 0.5])]
    span = 10 * system.forcing_period
    lanes = lane_flows(systems, starts, [(0.0, span)] * 3, steps=10 * STEPS)
    assert isinstance(lanes[1], IntegrationError) and lanes[1].status == "diverged"
    with pytest.raises(IntegrationError, match="diverged") as alone:
        flow(systems[1], starts[1], 0.0, span, steps=10 * STEPS)
    assert str(lanes[1]) == str(alone.value)
    for k in (0, 2):
        np.testing.assert_array_equal(lanes[k].y, flow(system, starts[k], 0.0, span, steps=10 * STEPS).y)


def test_long_spans_run_in_the_pieces_of_flow():
    """A span longer than one call's steps runs as flow's pieces, the sides carried across them."""
    system = scenarios.gear("neither_shaft").with_params(omega=0.79)
    starts = _starts(system, 2)
    steps = 300 * 1024   # more than CHUNK_STEPS
    T = system.forcing_period
    lanes = lane_flows([system] * 2, starts, [(0.0, 300 * T)] * 2, steps=steps)
    for y0, lane in zip(starts, lanes):
        np.testing.assert_array_equal(lane.y, flow(system, y0, 0.0, 300 * T, steps=steps).y)


def test_bad_blocks_are_refused_before_anything_runs():
    system = scenarios.gear("neither_shaft")
    other = scenarios.ode("duffing")
    with pytest.raises(SettingsError, match="one compiled model"):
        lane_flows([system, other], [[0, 0], [0, 0]], [(0, 1), (0, 1)], steps=16)
    with pytest.raises(SettingsError, match="as many starts"):
        lane_flows([system, system], [[0, 0]], [(0, 1), (0, 1)], steps=16)
    with pytest.raises(SettingsError, match="RK4"):
        lane_flows([system], [[0, 0]], [(0, 1)], steps=16, settings=Settings(method="dp45"))


def test_the_python_backend_runs_the_lanes_through_its_oracle():
    """The Python backend's lanes are its oracle on each lane in turn: the same as its flow, a divergence kept."""
    from gearsym import load_system

    system = load_system(scenarios.ODE / "deadzone_oscillator.toml", backend="python")
    starts = [np.array([0.5, 0.0]), np.array([-2.0, 1.0])]
    span = system.forcing_period
    lanes = lane_flows([system] * 2, starts, [(0.0, span)] * 2, steps=64, variational=True)
    for y0, lane in zip(starts, lanes):
        alone = flow(system, y0, 0.0, span, steps=64, variational=True)
        np.testing.assert_array_equal(lane.y, alone.y)
        np.testing.assert_array_equal(lane.monodromy, alone.monodromy)
    assert not uses_lanes(system)   # its maps take the scalar path
