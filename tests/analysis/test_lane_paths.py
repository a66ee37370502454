"""Basin maps and parameter maps in lanes (the C backend's default) against their scalar path (``lanes=False``).

The lane path integrates each block's transients and samples in one
integrator call per piece (tests/engine/test_lanes.py holds each lane to the
scalar ``flow`` to the bit); here the whole maps must come out the same:
the same labels, reasons and attractors, the same states and exponents to the
bit, also where some lanes of a block leave the bound or diverge while the
others finish.
"""

from __future__ import annotations

import math

import numpy as np

from gearsym.analysis.basins import BasinSettings, basins
from gearsym.analysis.plane import Axis, PlaneSettings, parameter_plane
from gearsym.engine.settings import Settings
from gearsym import load_system
from tests.scenarios import gear, ode


def _cells(system, grid, bs, lanes):
    got = []
    m = basins(system, grid=grid, bs=bs, lanes=lanes, on_cell=lambda k, o: got.append((k, o)))
    return m, got


def _same_outcomes(a, b):
    assert [k for k, _ in a] == [k for k, _ in b]
    for (_, x), (_, y) in zip(a, b):
        assert (x.label, x.period, x.reason, x.stable) == (y.label, y.period, y.reason, y.stable)
        np.testing.assert_array_equal(x.end_state, y.end_state)
        for u, v in ((x.shooting_state, y.shooting_state), (x.cycle, y.cycle)):
            assert (u is None) == (v is None)
            if u is not None:
                np.testing.assert_array_equal(u, v)


def test_a_basin_map_in_lanes_is_the_scalar_map():
    """neither_shaft's hysteresis window, 5 x 4 cells (blocks of 8, the last one short); with a bound that the large
    2T orbit leaves, so that some lanes of a block stop as divergent while the others finish."""
    system = gear("neither_shaft").with_params(omega=0.79)
    grid = (("x_m", -10.0, 6.0, 5), ("x_m_d", -6.0, 6.0, 4))
    for bs in (BasinSettings(transient=150, record=16, lyapunov_periods=0),
               BasinSettings(transient=150, record=16, lyapunov_periods=0, bound=6.0)):
        (ma, a), (mb, b) = _cells(system, grid, bs, False), _cells(system, grid, bs, True)
        np.testing.assert_array_equal(ma.index, mb.index)
        assert [at.name for at in ma.attractors] == [at.name for at in mb.attractors]
        _same_outcomes(a, b)
    labels = {o.label for _, o in b}
    assert {"divergent", "period-1"} <= labels, labels   # the bounded run: both kinds in the blocks
    assert all("beyond the bound 6" in o.reason for _, o in b if o.label == "divergent")


def test_lanes_that_diverge_in_the_integrator_keep_their_reason():
    """A softening Duffing oscillator: the starts outside the potential well escape to infinity (the integrator
    stops them as diverged), those inside stay; both in one block."""
    system = ode("duffing").with_params(beta=-0.2, F=0.05)
    grid = (("x", -0.5, 4.0, 4), ("xd", 0.0, 3.0, 3))
    bs = BasinSettings(transient=40, record=8, lyapunov_periods=0)
    (ma, a), (mb, b) = _cells(system, grid, bs, False), _cells(system, grid, bs, True)
    _same_outcomes(a, b)
    reasons = [o.reason for _, o in b if o.label == "divergent"]
    assert reasons and all(r.startswith("diverged: the integration diverged") for r in reasons), reasons
    assert any(o.label == "period-1" for _, o in b)


def test_a_lambda1_map_in_lanes_is_the_scalar_map():
    system = gear("neither_shaft")
    plane = PlaneSettings(quantity="lambda1", transient=100, record=40)
    x, y = Axis("omega", 0.6, 2.2, 5), Axis("zeta", 0.02, 0.1, 2)
    a = parameter_plane(system, x, y, plane=plane, settings=Settings(steps=256), lanes=False)
    b = parameter_plane(system, x, y, plane=plane, settings=Settings(steps=256), lanes=True)
    assert [(p.index, p.label) for p in a] == [(p.index, p.label) for p in b]
    assert all(p.value == q.value or (math.isnan(p.value) and math.isnan(q.value)) for p, q in zip(a, b))
    assert len({p.label for p in b}) > 1


def test_a_map_block_with_divergent_points_gives_the_others(tmp_path):
    model = tmp_path / "runaway.toml"
    model.write_text('kind = "ode"\nname = "runaway"\nstates = ["x"]\nperiod = "2*pi/w"\n'
                     '[parameters]\nw = 1.0\ng = 1.0\n[equations]\nx = "g*x*x + cos(w*t) + 1"\n')
    system = load_system(model)
    plane = PlaneSettings(quantity="lambda1", transient=20, record=20, max_period=2)
    x, y = Axis("w", 1.0, 2.0, 3), Axis("g", -1.0, 1.0, 2)
    a = parameter_plane(system, x, y, settings=Settings(steps=64), plane=plane, lanes=False)
    b = parameter_plane(system, x, y, settings=Settings(steps=64), plane=plane, lanes=True)
    assert [p.label for p in b] == [p.label for p in a]
    assert [p.label for p in b][3:] == ["divergent"] * 3 and "divergent" not in [p.label for p in b][:3]
    assert [p.value for p in b][:3] == [p.value for p in a][:3]


def test_the_basins_table_gives_each_cells_reason(tmp_path):
    """A block in which some starts escape: the table has every cell's row, the escaped ones with their reason."""
    import csv

    from gearsym.cli.main import main
    from tests.scenarios import ODE

    out = tmp_path / "b.csv"
    code = main(["basins", str(ODE / "duffing.toml"), "--set", "beta=-0.2", "--set", "F=0.05", "--grid", "x", "-0.5",
                 "4", "4", "--grid", "xd", "0", "3", "3", "--transient", "40", "--record", "8", "--lyapunov-periods",
                 "0", "--quiet", "--out", str(out)])
    assert code == 0
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 12
    escaped = [r for r in rows if r["label"] == "divergent"]
    assert escaped and all(r["reason"].startswith("diverged: the integration diverged") for r in escaped)
    assert any(r["label"] == "period-1" and r["reason"] for r in rows)


def _same_plane(system, x, y, plane, settings):
    a = parameter_plane(system, x, y, plane=plane, settings=settings, lanes=False)
    b = parameter_plane(system, x, y, plane=plane, settings=settings, lanes=True)
    assert [(p.index, p.label) for p in a] == [(p.index, p.label) for p in b]
    assert all(p.value == q.value or (math.isnan(p.value) and math.isnan(q.value)) for p, q in zip(a, b)), \
        [(p.value, q.value) for p, q in zip(a, b)]
    return b


def test_lanes_give_a_forcing_period_of_several_reference_periods_all_its_steps():
    """two_tone_impact's forcing period is two reference periods (tones omega and 3 omega / 2): each gets --steps
    steps on the scalar path (period_steps), and so in lanes; a lane on the grid of one reference period per
    forcing period would reach other states (checked here too, so the comparison can fail)."""
    from gearsym.analysis.lanes import periods_in_lanes
    from gearsym.analysis.transient import periods

    system = ode("two_tone_impact")
    assert system.period_multiple == 2
    settings = Settings(steps=64)
    _same_plane(system, Axis("omega", 1.0, 1.6, 3), Axis("F1", 0.4, 0.4, 1),
                PlaneSettings(quantity="lambda1", transient=40, record=20, max_period=4), settings)
    start = np.zeros(2)
    lane = periods_in_lanes([system], [start], 8, per=4, settings=settings, bound=1e6, keep=True, what="")[0]
    whole = periods(system, start, 8, per=4, settings=settings, bound=1e6, keep=True, what="")
    coarse = periods(system, start, 8, per=4, settings=Settings(steps=32), bound=1e6, keep=True, what="")
    np.testing.assert_array_equal(lane[1], whole[1])
    assert np.max(np.abs(whole[1] - coarse[1])) > 1e-9


def test_a_map_block_whose_points_have_different_common_periods_is_the_scalar_map():
    """micro_segment's ratio rho_p sets the common period: rho_p = 1, 0.75, 0.5 give forcing periods of 1, 4 and 2
    reference periods, in one block of lanes; each point is integrated on its own grid, as alone."""
    system = gear("micro_segment").with_params(Fp1=0.05)
    x = Axis("rho_p", 0.5, 1.0, 3)
    assert [system.with_params(rho_p=v).period_multiple for v in x.values()] == [2, 4, 1]
    points = _same_plane(system, x, Axis("zeta", 0.08, 0.08, 1),
                         PlaneSettings(quantity="lambda1", transient=20, record=20, max_period=4), Settings(steps=64))
    assert all(math.isfinite(p.value) for p in points)


def test_a_fixed_start_bifurcation_diagram_in_lanes_is_the_scalar_one():
    """The dead-zone oscillator (switching) over omega, 11 points from one start: blocks of lanes against one task
    per point, point by point to the bit (labels, reasons, samples, exponents), with transients that stop early
    at different checks and one that never repeats."""
    from gearsym.analysis.classify import ClassifySettings
    from gearsym.analysis.bifurcation import bifurcation_diagram
    from gearsym.analysis.sweep import SweepSettings

    system = ode("deadzone_oscillator").with_params(F=0.3, zeta=0.02)
    ss = SweepSettings(transient=200, record=32, lyapunov_periods=40, settle=0, mesh_quantities=False)
    tables = [bifurcation_diagram(system, start=0.3, stop=1.3, step=0.1, fixed_start=True, y0=[0.5, 0.0],
                                  settings=Settings(steps=128), ss=ss, cs=ClassifySettings(), lanes=lanes)
              for lanes in (False, True)]
    a, b = (t.points for t in tables)
    assert [p.value for p in a] == [p.value for p in b] and len(b) == 11
    for p, q in zip(a, b):
        assert (p.label, p.motion.reason) == (q.label, q.motion.reason)
        np.testing.assert_array_equal(p.samples, q.samples)
        assert p.lambda1 == q.lambda1 or (math.isnan(p.lambda1) and math.isnan(q.lambda1))
    reasons = [q.motion.reason for q in b]
    assert any("transient stopped" in r for r in reasons) and not all("transient stopped" in r for r in reasons)


def test_a_charts_region_starts_in_lanes_are_the_scalar_ones():
    """The region labels of a stability chart, one task per region against blocks of them in lanes: the same
    outcomes to the bit (labels, reasons, end and shooting states), and the same impact regimes of a gear train."""
    from gearsym.analysis import chart
    from gearsym.analysis.basins import BasinSettings
    from gearsym.analysis.classify import ClassifySettings

    bs = BasinSettings(transient=150, record=16, lyapunov_periods=0)
    cases = [(ode("deadzone_oscillator"), "omega", "F", [(w, F) for w in (0.3, 0.6, 0.9) for F in (0.3, 1.0)], False),
             (gear("kahraman_sdof"), "omega", "zeta", [(0.8, 0.05), (1.2, 0.05), (1.5, 0.1)], True)]
    for system, xname, yname, starts, regimes in cases:
        shared = (system, xname, yname, None, Settings(steps=128), bs, ClassifySettings(), regimes)
        alone = [chart._region_task(shared, s) for s in starts]
        lanes = chart._region_block(shared, tuple(starts))
        assert len(lanes) == len(alone)
        for (a, ra), (b, rb) in zip(alone, lanes):
            assert (a.label, a.period, a.reason, a.stable) == (b.label, b.period, b.reason, b.stable)
            np.testing.assert_array_equal(a.end_state, b.end_state)
            assert (a.shooting_state is None) == (b.shooting_state is None)
            if a.shooting_state is not None:
                np.testing.assert_array_equal(a.shooting_state, b.shooting_state)
            assert ra[0] == rb[0] and ra[2] == rb[2]   # the regimes, and the span they were measured over
            assert (ra[1] is None) == (rb[1] is None)
            if ra[1] is not None:
                np.testing.assert_array_equal(ra[1], rb[1])   # the start they were measured from
        if regimes:
            assert any(r[0] for _, r in lanes)   # the gear train's regimes were measured
