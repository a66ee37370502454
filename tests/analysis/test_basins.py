"""Basin maps: coexisting orbits of the neither-shaft hysteresis window, exact steady states, errors, the CLI."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from gearsym.analysis.basins import BasinSettings, _cycle_distance, basins, settle
from gearsym.analysis.shooting import shoot
from gearsym.analysis.bifurcation import bifurcation_diagram
from gearsym.analysis.sweep import SweepSettings
from gearsym.cli.main import main
from gearsym.engine.integrate import flow
from gearsym.errors import SettingsError
from tests.scenarios import ODE, gear, ode

LINEAR = str(ODE / "linear_oscillator.toml")


def orbit_cycle(system, orbit) -> np.ndarray:
    """The orbit's stroboscopic points, integrated here period by period from its shooting state."""
    T = system.forcing_period
    points = [orbit.state]
    for _ in range(orbit.multiple - 1):
        points.append(flow(system, points[-1], 0.0, T, steps=1024).y)
    return np.array(points)


def same_cycle(a: np.ndarray, b: np.ndarray, tol: float = 1e-6) -> bool:
    return len(a) == len(b) and min(np.max(np.abs(a - np.roll(b, k, axis=0))) for k in range(len(b))) < tol


@pytest.mark.slow   # long: run by the slow step (.ci/run)
def test_both_orbits_of_the_hysteresis_window_have_their_own_basins():
    """neither_shaft at omega = 0.79: the up sweep is on the main orbit, the down sweep on a large 2T orbit.

    Both orbits are found here independently (shooting from rest, and from the end of a down sweep), each
    stable; the basin map finds both, and the cell of each shooting state lies in that orbit's basin.
    """
    system = gear("neither_shaft").with_params(omega=0.79)
    main_orbit = shoot(system)
    down = bifurcation_diagram(gear("neither_shaft"), start=0.9, stop=0.79, step=0.01, sweep="down",
                               ss=SweepSettings(transient=300, lyapunov_periods=0))
    assert down.points[-1].label == "period-2"
    sub_orbit = shoot(system, down.points[-1].final_state, multiple=2)
    assert main_orbit.converged and sub_orbit.converged and main_orbit.stable and sub_orbit.stable
    assert sub_orbit.amplitude > 3 * main_orbit.amplitude

    m = basins(system, grid=(("x_m", -10.0, 6.0, 12), ("x_m_d", -6.0, 6.0, 12)))
    assert m.complete and np.all(m.index >= 0)
    periodic = [a for a in m.attractors if a.period]
    assert sorted((a.label, a.period) for a in periodic) == [("period-1", 1), ("period-2", 2)]
    assert sum(a.cells for a in m.attractors) == 144
    for orbit in (main_orbit, sub_orbit):
        mine = [a for a in periodic if same_cycle(a.cycle, orbit_cycle(system, orbit))]
        assert len(mine) == 1, orbit.multiple
        ix, iy = m.cell_of(orbit.state)
        assert m.index[iy, ix] == mine[0].index
        # the start at the shooting state itself reaches the same attractor
        assert m.which(settle(system, orbit.state)) == mine[0].index


def test_a_linear_oscillator_has_one_attractor_at_its_exact_steady_state(tmp_path):
    """x'' + 2 zeta x' + x = cos(omega t): x = A cos(omega t) + B sin(omega t) from every start."""
    system = ode("linear_oscillator")
    zeta, omega = system.params["zeta"], system.params["omega"]
    D = (1 - omega**2) ** 2 + (2 * zeta * omega) ** 2
    A, B = (1 - omega**2) / D, 2 * zeta * omega / D
    m = basins(system, grid=(("x", -2.0, 2.0, 3), ("xd", -1.0, 1.0, 2)), bs=BasinSettings(transient=400, record=4))
    assert m.index.tolist() == [[0, 0, 0], [0, 0, 0]]
    (a,) = m.attractors
    assert (a.label, a.period, a.stable, a.cells) == ("period-1", 1, True, 6)
    np.testing.assert_allclose(a.shooting_state, [A, B * omega], atol=1e-9)


def test_cycles_match_up_to_a_cyclic_shift_only():
    a = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    assert _cycle_distance(a, np.roll(a, 1, axis=0)) == 0.0
    # reversed, (5, 3, 1): its best shift (1, 5, 3) is off by 0, 2 and 2 entrywise
    assert _cycle_distance(a, a[::-1]) == 2.0


@pytest.mark.parametrize("grid, message", [
    ((("x", -1, 1, 3), ("v", -1, 1, 3)), r"'v' is not a state of this model \(states: x, xd\)"),
    ((("x", -1, 1, 3), ("x", -1, 1, 3)), r"the two grid axes are the same state 'x'"),
    ((("x", -1, 1, 3),), r"grid must be two"),
    ((("x", 1, 1, 3), ("xd", -1, 1, 0)), r"start and stop must differ"),
])
def test_bad_grids_are_refused(grid, message):
    with pytest.raises(SettingsError, match=message):
        basins(ode("linear_oscillator"), grid=grid)


def test_bad_basin_settings_are_refused():
    with pytest.raises(SettingsError, match=r"match_tol") as err:
        BasinSettings(match_tol=0.0, lyapunov_periods=5)
    assert len(err.value.problems) == 2


def test_the_basins_command_writes_a_table_read_back_by_dictreader(tmp_path, capsys):
    out, fig = tmp_path / "b.csv", tmp_path / "b.png"
    code = main(["basins", LINEAR, "--grid", "x", "-1", "1", "2", "--grid", "xd", "-1", "1", "3",
                 "--transient", "300", "--record", "4", "--quiet", "--out", str(out), "--plot", str(fig)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and {r["attractor"] for r in rows} == {"0"} and {r["label"] for r in rows} == {"period-1"}
    assert [(r["ix"], r["iy"]) for r in rows[:3]] == [("0", "0"), ("1", "0"), ("0", "1")]
    assert [float(r["x"]) for r in rows[:2]] == [-1.0, 1.0]
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["kind"] == "basin map" and meta["attractors"][0]["period"] == 1 and meta["complete"] is True
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_basins_command_errors_one_line_each(capsys):
    code = main(["basins", LINEAR, "--grid", "x", "-1", "1", "1", "--grid", "q", "0", "0", "3", "--grid", "xd",
                 "0", "1", "2", "--match-tol", "0", "--out", "b.txt"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert lines[0] == "gearsym: error: 4 problems:"
    assert "  - --grid (axis 1) N must be a whole number in [2, 2000], not '1'" in lines
    assert "  - --grid (axis 2) A and B must differ, not both 0" in lines
    assert "  - --match-tol must be a positive number, not '0'" in lines
    assert any("the suffix must be .csv" in line for line in lines)
    assert len(lines) == 5


def test_basins_command_checks_the_state_names_and_y0_together(capsys):
    code = main(["basins", LINEAR, "--grid", "x", "-1", "1", "2", "--grid", "v", "0", "1", "2", "--y0", "1,2,3"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--y0 needs 2 numbers (x, xd), not 3" in err
    assert "--grid 'v' is not a state of linear_oscillator (states: x, xd)" in err
