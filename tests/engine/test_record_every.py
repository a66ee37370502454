"""``record_every``: a record of every e-th grid point (``opt[GS_OPT_RECORD_EVERY]``) is the whole record's rows
``::e``, to the bit, on the C integrators (RK4 and DP45), in lanes and on the Python backend's oracle; a stride
that does not divide the grid is refused before anything runs.

The dead-zone oscillator crosses ``x = +-b`` within the span, so recorded points fall between crossings that the
general loop locates and steps the glide takes, at strides that cut the long span into pieces
(``piece_steps``) as well.
"""

from __future__ import annotations

import numpy as np
import pytest

from gearsym import load_system
from gearsym.engine.integrate import flow, piece_steps
from gearsym.engine.lanes import lane_flows
from gearsym.engine.settings import Settings
from gearsym.errors import SettingsError
from tests.scenarios import ODE, ode

STEPS = 128
SPAN = 6


@pytest.mark.parametrize("method", ["rk4", "dp45"])
def test_a_strided_record_is_every_eth_row_of_the_whole_one(method):
    s = ode("deadzone_oscillator").with_params(F=0.6, omega=0.9)
    T, settings = s.forcing_period, Settings(method=method)
    whole = flow(s, [1.5, 0.0], 0.0, SPAN * T, steps=SPAN * STEPS, record=True, settings=settings)
    assert whole.events > 2 * SPAN   # it crosses its surfaces in every period
    for every in (1, 2, 3, STEPS, 2 * STEPS, SPAN * STEPS):
        strided = flow(s, [1.5, 0.0], 0.0, SPAN * T, steps=SPAN * STEPS, record=True, record_every=every,
                       settings=settings)
        assert strided.samples.shape == (SPAN * STEPS // every + 1, 2)
        np.testing.assert_array_equal(strided.samples, whole.samples[::every])
        np.testing.assert_array_equal(strided.y, whole.y)
        assert strided.events == whole.events


def test_lanes_record_every_eth_point_and_the_python_oracle_too():
    s = ode("deadzone_oscillator").with_params(F=0.6, omega=0.9)
    T = s.forcing_period
    starts = [np.array([x, 0.0]) for x in np.linspace(-2.0, 2.0, 11)]   # a block of 8 and one of 3
    lanes = lane_flows([s] * 11, starts, [(0.0, SPAN * T)] * 11, steps=SPAN * STEPS, record=True,
                       record_every=STEPS)
    for y0, lane in zip(starts, lanes):
        whole = flow(s, y0, 0.0, SPAN * T, steps=SPAN * STEPS, record=True)
        np.testing.assert_array_equal(lane.samples, whole.samples[::STEPS])
    py = load_system(ODE / "deadzone_oscillator.toml", backend="python").with_params(F=0.6, omega=0.9)
    whole = flow(py, [1.5, 0.0], 0.0, 2 * T, steps=2 * 32, record=True)
    strided = flow(py, [1.5, 0.0], 0.0, 2 * T, steps=2 * 32, record=True, record_every=32)
    np.testing.assert_array_equal(strided.samples, whole.samples[::32])


def test_long_spans_are_cut_on_recorded_points():
    """Over several pieces of an integrator call: a stride that divides CHUNK_STEPS keeps the pieces, so the
    bits; one that does not cuts the span at whole strides, so each piece starts on a recorded point, and its
    grid times may differ in the last bit (the record agrees to the rounding of 600 periods of times)."""
    assert piece_steps(0, 1) == 2**18 and piece_steps(0, 1000) == 262000 and piece_steps(64, 1000) == 256000
    s = ode("linear_oscillator")
    T = s.forcing_period
    for spp, same_bits in ((1024, True), (1000, False)):
        steps = 600 * spp   # three pieces
        whole = flow(s, [1.0, 0.0], 0.0, 600 * T, steps=steps, record=True)
        strided = flow(s, [1.0, 0.0], 0.0, 600 * T, steps=steps, record=True, record_every=spp)
        assert strided.samples.shape == (601, 2)
        if same_bits:
            np.testing.assert_array_equal(strided.samples, whole.samples[::spp])
        else:
            np.testing.assert_allclose(strided.samples, whole.samples[::spp], rtol=0, atol=1e-10)
    unrecorded = flow(s, [1.0, 0.0], 0.0, 600 * T, steps=600 * 1000, record_every=1000)
    np.testing.assert_array_equal(unrecorded.y, whole.y)   # without a record the stride changes nothing


@pytest.mark.parametrize("bad", [0, 3, -128, 2.5, True, "128"])
def test_a_stride_that_does_not_divide_the_grid_is_refused(bad):
    s = ode("linear_oscillator")
    with pytest.raises(SettingsError, match=r"record_every must be a whole number of grid steps dividing "
                                            rf"steps = 256, not {bad!r}"):
        flow(s, [1.0, 0.0], 0.0, s.forcing_period, steps=256, record=True, record_every=bad)
    with pytest.raises(SettingsError, match="record_every must be"):
        lane_flows([s], [[1.0, 0.0]], [(0.0, s.forcing_period)], steps=256, record=True, record_every=bad)
