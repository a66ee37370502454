"""The event log of one integration against scipy's own event location, and where each crossing leaves the state.

The reference is the gate oscillator's field written in numpy
(tests/scenarios.py), integrated by DOP853 and restarted at scipy-located
events. A crossing must be logged at scipy's time, with scipy's new side,
and the logged state must lie on that new side (``side * h >= 0``): the
state a crossing leaves is the far side's, so that a run restarted from it
reads the same sides. A start off every surface logs no crossing of its own.
"""

from __future__ import annotations

import numpy as np
import pytest

import gearsym
from gearsym.engine.integrate import flow
from tests.scenarios import ODE, gate_flow


@pytest.mark.parametrize("backend", ["c", "python"])
def test_crossings_are_logged_where_scipy_finds_them_each_on_its_new_side(backend):
    system = gearsym.load_system(ODE / "gate_oscillator.toml", backend=backend)
    p = system.params
    T = system.forcing_period
    y0 = np.array([0.3, -0.2])   # off the surface h = x
    out = flow(system, y0, 0.0, 3 * T, steps=3 * 512, log_events=64)
    _, ref = gate_flow(p, y0, 0.0, 3 * T, rtol=1e-13, atol=1e-14)
    assert out.events == len(ref) == len(out.event_log) >= 4
    for row, (t, k, side) in zip(out.event_log, ref):
        assert row[0] == pytest.approx(t, abs=1e-7)
        assert (int(row[1]), int(row[2])) == (k, side)
        h = system.switching(row[0], row[3:])[int(row[1])]
        assert row[2] * h >= 0.0, (row, h)   # on the new side, not a rounding short of it


@pytest.mark.parametrize("backend", ["c", "python"])
def test_the_papers_method_logs_each_change_of_side_with_the_side_of_its_state(backend):
    """events = "paper": no location; the sides are read again from the state at each step's end, and a change is
    logged there with the side that state is on (the count is scipy's: one change per crossing here)."""
    from gearsym.engine.settings import Settings

    system = gearsym.load_system(ODE / "gate_oscillator.toml", backend=backend)
    p = system.params
    T = system.forcing_period
    y0 = np.array([0.3, -0.2])
    out = flow(system, y0, 0.0, 3 * T, steps=3 * 512, log_events=64, settings=Settings(events="paper"))
    _, ref = gate_flow(p, y0, 0.0, 3 * T, rtol=1e-13, atol=1e-14)
    assert out.events == len(ref) == len(out.event_log) >= 4
    for row, (t, k, side) in zip(out.event_log, ref):
        h = system.switching(row[0], row[3:])[int(row[1])]
        assert int(row[2]) == side == (1 if h >= 0 else -1), (row, h)
        assert abs(row[0] - t) <= T / 512   # at the end of the step the crossing lies in
