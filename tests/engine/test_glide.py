"""The glide of ``gs_rk4`` (templates/c/integrate.c) against its general step loop.

Compiled in one unit with a small model, ``gs_rk4`` runs the tabulated whole
steps between events through a copy of its step loop sized to the model, and
hands every step with a surface to look at back to the general loop. It is
meant to do the same arithmetic, so these tests ask for the same numbers to
the bit, with ``opt[OPT_PLAIN] = 1`` (the general loop only) as the
comparison: the state, the monodromy matrix, the recorded grid, the event log
and the counts, over spans with many crossings, for every built-in and for
``kind = "ode"`` models with discontinuous fields. The general loop itself is
held to independent references elsewhere (tests/engine/test_hybrid_core.py).
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from gearsym.engine import status as st
from gearsym.engine.integrate import flow
from tests import scenarios

_P, _I = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)


def run(system, y0, periods: int, *, plain: bool, variational: bool, steps: int = 256, log: int = 4096,
        renorm: int = 0):
    """``gs_rk4`` over ``periods`` forcing periods in one call; the outputs (renormalisation logs last) and ``info``."""
    n = system.n_state
    y = np.array(y0, dtype=float)
    phi = np.eye(n) if variational else None
    rec = np.empty((periods * steps + 1, n))
    elog = np.empty((log, 3 + n))
    logs = np.empty((periods * steps // renorm, n)) if renorm else None
    side = np.zeros(max(len(system.switching_names), 1), dtype=np.intc)
    opt = np.zeros(st.N_OPT)
    opt[[st.OPT_SALTATION, st.OPT_EVENTS_PER_STEP, st.OPT_GRAZING, st.OPT_PLAIN, st.OPT_RENORM]] = [
        1.0, 64, 1e-6, float(plain), renorm]
    info = np.zeros(st.N_INFO)
    lib = system.library
    status = lib.lib.gs_rk4(lib.table_ptr, 0.0, periods * system.forcing_period, periods * steps,
                            y.ctypes.data_as(_P), system.p.ctypes.data_as(_P),
                            None if phi is None else phi.ctypes.data_as(_P), rec.ctypes.data_as(_P),
                            None if logs is None else logs.ctypes.data_as(_P), elog.ctypes.data_as(_P), log,
                            side.ctypes.data_as(_I), opt.ctypes.data_as(_P),
                            info.ctypes.data_as(_P))
    return status, y, phi, rec, elog[: int(info[st.INFO_LOGGED])], info, logs


def start(system, periods: int = 30):
    """A state on the attractor (after ``periods`` forcing periods from rest)."""
    return flow(system, np.zeros(system.n_state), 0.0, periods * system.forcing_period, steps=periods * 256).y


# (kind, name, parameters that give crossings in every period or so)
CASES = [("gear", name, {}) for name in scenarios.BUILTINS if name != "two_stage"]
CASES += [("gear", "two_stage", {"e1": 3.0, "omega": 1.0, "rho_m2": 2.0}), ("ode", "deadzone_oscillator", {}),
          ("ode", "gate_oscillator", {})]


@pytest.mark.parametrize("kind, name, params", CASES, ids=[name for _, name, _ in CASES])
@pytest.mark.parametrize("variational", [False, True], ids=["state", "variational"])
def test_the_glide_gives_the_general_loops_numbers_to_the_bit(kind, name, params, variational):
    system = (scenarios.gear(name) if kind == "gear" else scenarios.ode(name)).with_params(**params)
    y0 = start(system)
    periods = 40
    fast = run(system, y0, periods, plain=False, variational=variational)
    slow = run(system, y0, periods, plain=True, variational=variational)
    assert fast[0] == slow[0] == st.OK
    assert slow[5][st.INFO_GLIDED] == 0
    # the glide took most steps, and the general loop the rest (at least every step with a crossing)
    events = int(slow[5][st.INFO_EVENTS])
    assert events >= periods, f"{name}: too few crossings ({events}) to test the hand-over"
    assert 0.5 * periods * 256 < fast[5][st.INFO_GLIDED] <= periods * 256 - events
    for a, b in zip(fast[1:5], slow[1:5]):
        if a is not None:
            np.testing.assert_array_equal(a, b)
    for slot in (st.INFO_EVENTS, st.INFO_EVALS, st.INFO_STEPS, st.INFO_GRAZING, st.INFO_LOGGED):
        assert fast[5][slot] == slow[5][slot]


def test_the_glide_stops_at_time_discontinuities():
    """micro_segment's stiffness jumps twice a period: the glide leaves each jump's step to the general loop."""
    system = scenarios.gear("micro_segment")
    assert system.library.n_time_events > 0
    y0 = start(system)
    fast = run(system, y0, 20, plain=False, variational=True)
    slow = run(system, y0, 20, plain=True, variational=True)
    np.testing.assert_array_equal(fast[1], slow[1])
    np.testing.assert_array_equal(fast[2], slow[2])
    assert 0 < fast[5][st.INFO_GLIDED] < 20 * 256


@pytest.mark.parametrize("renorm", [256, 64, 7 * 256], ids=["every-period", "quarter-periods", "every-7"])
def test_renormalising_inside_the_glide_gives_the_general_loops_numbers(renorm):
    """The glide stops at each renormalisation; the general loop renormalises where a crossing took its last
    step. Both must give the same logs and basis to the bit, with crossings on many interval ends."""
    system = scenarios.gear("neither_shaft", (("mesh_damping", "contact"),)).with_params(zeta=0.2, omega=1.15)
    y0 = start(system)
    fast = run(system, y0, 70, plain=False, variational=True, renorm=renorm)
    slow = run(system, y0, 70, plain=True, variational=True, renorm=renorm)
    assert fast[0] == slow[0] == st.OK and fast[5][st.INFO_GLIDED] > 0
    np.testing.assert_array_equal(fast[6], slow[6])
    np.testing.assert_array_equal(fast[2], slow[2])
    assert np.all(np.isfinite(fast[6]))
