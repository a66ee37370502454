"""The tabulated excitations on a grid that does not fit the forcing period.

The integrators tabulate the excitations over one forcing period and reuse the
table in later periods only when the grid fits the period. Over 3.3 periods
in 331 steps it does not (T / H = 100.3): the run must then give what scipy
gives for the field written in numpy, to the accuracy of RK4 at that step.
"""

from __future__ import annotations

import numpy as np
import pytest

import gearsym
from gearsym.engine.integrate import flow
from tests.scenarios import ODE, gate_flow


@pytest.mark.parametrize("steps", [330, 331])   # 330: the grid fits (T / H = 100); 331: it does not
def test_a_grid_that_does_not_fit_the_period_uses_the_true_excitations(steps):
    system = gearsym.load_system(ODE / "gate_oscillator.toml", backend="c")
    p = system.params
    t1 = 3.3 * system.forcing_period
    y0 = np.array([0.3, -0.2])
    got = flow(system, y0, 0.0, t1, steps=steps).y
    ref, _ = gate_flow(p, y0, 0.0, t1, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(got, ref, atol=1e-6)
