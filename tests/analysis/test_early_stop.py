"""The early stop of the transient (gearsym/analysis/transient.py) against the whole transient, and in lanes.

On the dead-zone oscillator (a ``kind = "ode"`` model with switching: its
orbits cross ``x = +-b``), at points whose transients stop after 1, 2 or 3
calls of 64 periods, one that stops between calls to meet the whole run's
phase (a period-8 orbit), and chaotic points that never repeat:

* the stopped runs give the labels of the whole transient and its record: the
  same stroboscopic samples (to the size of the transient left, far below
  ``period_tol``) and the same exponent; the runs that never stop keep the whole
  transient's bits;
* in lanes, each lane stops where the scalar rule stops it, with the same bits,
  also when some lanes of the block leave the bound.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gearsym.analysis.classify import ClassifySettings
from gearsym.analysis.lanes import points_in_lanes
from gearsym.analysis.sweep import SweepSettings, sweep_point
from gearsym.analysis.transient import EarlyStop, run_transient
from gearsym.engine.settings import Settings
from tests.scenarios import ODE, ode

SETTINGS = Settings(steps=256)
CS = ClassifySettings()
# (F, zeta, omega): period-1 stopped after 64, 128 and 192 periods, period-2, period-3 and period-4 after 128,
# period-8 after 192 + 4 (to the phase of the whole run's record), chaotic (no stop) twice
POINTS = [(0.3, 0.05, 0.3), (0.3, 0.05, 0.7), (0.6, 0.02, 0.9), (0.3, 0.02, 0.5), (1.0, 0.02, 0.5),
          (1.0, 0.05, 0.3), (0.3, 0.05, 0.9), (0.3, 0.02, 0.9), (0.6, 0.05, 1.2)]


def _systems():
    s = ode("deadzone_oscillator")
    return [s.with_params(F=F, zeta=zeta, omega=omega) for F, zeta, omega in POINTS]


def _ss(stop: bool, bound: float = 1e6) -> SweepSettings:
    return SweepSettings(transient=300, record=32, settle=0, lyapunov_periods=100, mesh_quantities=False,
                         stop_early=stop, bound=bound)


def _used(point) -> int:
    reason = point.motion.reason
    return int(reason.split("transient stopped after ")[1].split()[0]) if "transient stopped" in reason else 300


@pytest.fixture(scope="module")
def both():
    systems = _systems()
    y0 = np.zeros(2)
    return [(sweep_point(s, y0, sweep="fixed", value=math.nan, settings=SETTINGS, ss=_ss(True), cs=CS),
             sweep_point(s, y0, sweep="fixed", value=math.nan, settings=SETTINGS, ss=_ss(False), cs=CS))
            for s in systems]


def test_the_points_cover_the_cases(both):
    got = [(early.label, _used(early)) for early, _ in both]
    assert got == [("period-1", 64), ("period-1", 128), ("period-1", 192), ("period-2", 128), ("period-3", 128),
                   ("period-4", 128), ("period-8", 196), ("chaotic", 300), ("chaotic", 300)], got


def test_a_stopped_transient_gives_the_labels_samples_and_exponents_of_the_whole_one(both):
    for early, full in both:
        assert (early.label, early.motion.period) == (full.label, full.motion.period)
        if early.label == "chaotic":   # never repeated: the whole transient's calls, so its bits
            np.testing.assert_array_equal(early.samples, full.samples)
            assert early.lambda1 == full.lambda1 and early.motion.reason == full.motion.reason
            continue
        # the record ends at the same point of the cycle: sample by sample, not only as a set
        scale = 1.0 + float(np.max(np.abs(full.samples)))
        assert np.max(np.abs(early.samples - full.samples)) <= 1e-8 * scale, early.label
        assert early.lambda1 == pytest.approx(full.lambda1, abs=1e-9)
        n = early.motion.period
        if n > 1:   # a record a period later would not match: the phase matters
            assert np.max(np.abs(early.samples - np.roll(full.samples, 1, axis=0))) > 1e-3 * scale
        assert early.motion.reason == f"{full.motion.reason} (transient stopped after {_used(early)} periods: " \
                                      "a block repeated)"


def test_the_phase_of_a_stop_between_calls():
    """The period-8 point stops at the check after 192 periods (3 calls of 64): 192 + 4 is 300 + 32 modulo 8."""
    system = _systems()[6]
    rule = EarlyStop.of(32, CS)
    y, used, record = run_transient(system, np.zeros(2), 300, per=64, settings=SETTINGS, bound=1e6, stop=rule)
    assert used == 196 and (300 + 32 - used) % 8 == 0 and record.shape == (32, 2)
    np.testing.assert_array_equal(record[-1], y)
    assert rule.extra(count=300, done=192, n=8) == 4 and rule.extra(count=300, done=196, n=8) == 0


@pytest.mark.parametrize("bound", [1e6, 2.0], ids=["all-bounded", "some-beyond-the-bound"])
def test_lanes_stop_each_lane_where_the_scalar_rule_stops_it(bound):
    systems = _systems()
    y0 = np.zeros(2)
    lanes = points_in_lanes(systems, [y0] * len(systems), settings=SETTINGS, ss=_ss(True, bound), cs=CS)
    for s, lane in zip(systems, lanes):
        alone = sweep_point(s, y0, sweep="fixed", value=math.nan, settings=SETTINGS, ss=_ss(True, bound), cs=CS)
        assert (lane.label, lane.motion.reason) == (alone.label, alone.motion.reason)
        np.testing.assert_array_equal(lane.samples, alone.samples)
        np.testing.assert_array_equal(lane.final_state, alone.final_state)
        assert lane.lambda1 == alone.lambda1 or (math.isnan(lane.lambda1) and math.isnan(alone.lambda1))
    labels = [p.label for p in lanes]
    if bound < 10:
        assert "divergent" in labels and len(set(labels)) > 1, labels
        assert all("beyond the bound 2" in p.motion.reason for p in lanes if p.label == "divergent")


def test_the_commands_run_the_whole_transient_when_asked(tmp_path, capsys):
    from gearsym.cli.main import main

    model = str(ODE / "deadzone_oscillator.toml")
    for name, extra in (("early", []), ("full", ["--full-transient"])):
        out = tmp_path / f"map-{name}.csv"
        assert main(["map", model, "--x", "omega", "0.3", "0.7", "2", "--y", "F", "0.3", "0.3", "1", "--steps",
                     "256", "--quiet", "--out", str(out), *extra]) == 0
        meta = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
        assert meta["plane"]["stop_early"] is (name == "early")
        out = tmp_path / f"basins-{name}.csv"
        assert main(["basins", model, "--grid", "x", "-0.5", "0.5", "2", "--grid", "xd", "0", "0.5", "2",
                     "--set", "omega=0.3", "--steps", "256", "--transient", "200", "--quiet", "--out", str(out),
                     *extra]) == 0
        reasons = out.read_text(encoding="utf-8")
        assert ("transient stopped after" in reasons) is (name == "early")
        meta = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
        assert meta["basin_settings"]["stop_early"] is (name == "early")
    capsys.readouterr()
