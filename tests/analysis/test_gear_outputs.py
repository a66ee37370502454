"""Gear quantities in the outputs: sweep tables, maps, time series and ``periodic --json``.

Every value is compared with an independent computation written here: Kahraman & Singh's SDOF pair in its DTE
(``u'' + 2 zeta u' + kappa(t) f(u) = Fm + sum F_j (j w)^2 cos(j w t + phi_j)``, the model file's comment) integrated
by scipy's ``solve_ivp`` one contact region at a time, and its mesh force written from the force law, elastic plus
damping: ``W = kappa(t) f(u) + 2 zeta u'`` (over ``k L``; the damping always acts, ``mesh_damping = "always"``),
with the static force ``Fm`` (at rest, at mean stiffness, ``f(u) = Fm``). The contact-loss fraction is the share of
equally spaced samples of the scipy run out of drive contact (``u < 1``).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

import gearsym
from gearsym.analysis.classify import ClassifySettings, Motion
from gearsym.analysis.gear_quantities import REGIMES, MeshSummary, orbit_quantities
from gearsym.analysis.plane import Axis, PlaneSettings, parameter_plane
from gearsym.analysis.shooting import PeriodicOrbit, shoot
from gearsym.analysis.spectra import TimeSeriesSettings, timeseries
from gearsym.analysis.bifurcation import bifurcation_diagram
from gearsym.analysis.sweep import SweepSettings
from gearsym.cli.main import main
from gearsym.errors import NoMeshError
from tests.scenarios import gear, ode

SAMPLES = 20000
"""Equally spaced samples of the scipy run over which the contact-loss fraction is counted."""


def _law(p: dict):
    w = p["omega"]

    def kappa(t):
        return 1 + p["ka1"] * np.cos(w * t) + p["ka2"] * np.cos(2 * w * t) + p["ka3"] * np.cos(3 * w * t)

    def forcing(t):
        return sum(p[f"F{j}"] * (j * w) ** 2 * np.cos(j * w * t + p[f"phi_e{j}"]) for j in (1, 2, 3))

    def spring(u):
        return np.where(u > 1, u - 1, np.where(u < -1, u + 1, 0.0))

    def force(t, u, v):
        return kappa(t) * spring(u) + 2 * p["zeta"] * v

    def field(t, y):
        return [y[1], p["Fm"] + forcing(t) - kappa(t) * float(spring(np.array(y[0]))) - 2 * p["zeta"] * y[1]]

    return field, force


def _scipy_run(p: dict, y0, t1: float):
    """The run from ``(0, y0)`` to ``t1``: one dense solve per contact region, cut at the region boundaries
    ``u = 1`` and ``u = -1`` (terminal events), so no step straddles a kink. Returns a callable ``y(t)``."""
    field, _ = _law(p)
    events = []
    for level in (1.0, -1.0):
        def ev(t, y, level=level):
            return y[0] - level
        ev.terminal = True
        events.append(ev)
    pieces, t, y = [], 0.0, np.array(y0, dtype=float)
    while t < t1:
        sol = solve_ivp(field, (t, t1), y, method="DOP853", rtol=1e-12, atol=1e-13, events=events,
                        dense_output=True, first_step=1e-6 if pieces else None)
        pieces.append((t, sol.t[-1], sol.sol))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:   # step just across the boundary, into the next region
            y = sol.sol(t + 1e-10)
            t += 1e-10

    def at(tt):
        tt = np.atleast_1d(np.asarray(tt, dtype=float))
        out = np.full((2, len(tt)), np.nan)
        for a, b, s in pieces:   # each time from the piece it lies in (a boundary from the later one)
            inside = (tt >= a) & (tt <= b)
            if inside.any():
                out[:, inside] = s(tt[inside])
        gaps = np.isnan(out[0])   # within a 1e-10 hop between pieces: the nearer end
        for k in np.flatnonzero(gaps):
            a, b, s = min(pieces, key=lambda piece: min(abs(tt[k] - piece[0]), abs(tt[k] - piece[1])))
            out[:, k] = s(min(max(tt[k], a), b))
        return out
    return at


def _independent(p: dict, y0, t1: float) -> dict:
    """Max force, K_v, contact loss and regime of the run from ``y0`` over ``[0, t1]``, from scipy alone."""
    _, force = _law(p)
    y = _scipy_run(p, y0, t1)
    t = np.linspace(0.0, t1, SAMPLES + 1)
    u = y(t)
    W = force(t, u[0], u[1])
    k = int(np.argmax(W))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, SAMPLES)]
    best = minimize_scalar(lambda s: -float(force(s, *y(s)[:, 0])), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-12})
    peak = max(float(W[k]), -float(best.fun))
    inside = u[0][:-1]
    loss = float(np.mean(inside < 1.0))
    regime = "double-sided" if np.any(inside < -1) else ("single-sided" if np.any(inside < 1) else "no-impact")
    return {"max_force": peak, "K_v": peak / p["Fm"], "contact_loss": loss, "regime": regime}


def _check(q, ref: dict) -> None:
    assert q.max_force == pytest.approx(ref["max_force"], rel=1e-6)
    assert q.dynamic_factor == pytest.approx(ref["K_v"], rel=1e-6)
    assert q.contact_loss == pytest.approx(ref["contact_loss"], abs=3.0 / SAMPLES)
    assert q.regime == ref["regime"]


QUICK = SweepSettings(transient=100, record=8, lyapunov_periods=0, settle=0)


@pytest.fixture(scope="module")
def sweep():
    """Three periodic points of kahraman_sdof (single-sided at 0.5 and 0.9, no impact at 0.7) with scipy's values
    of their orbits, and one point with no period yet (transient 0, from rest)."""
    system = gear("kahraman_sdof")
    periodic = bifurcation_diagram(system, start=0.5, stop=0.9, step=0.2, ss=QUICK, cs=ClassifySettings(
        max_period=4))
    early = bifurcation_diagram(system, start=0.5, stop=0.6, step=0.1,
                                ss=SweepSettings(transient=0, record=6, lyapunov_periods=0, settle=0),
                                cs=ClassifySettings(max_period=2))
    refs = []
    for point in periodic.points:
        at = system.with_params(omega=point.value)
        refs.append(_independent(dict(at.params), point.samples[-1], at.forcing_period))
    return system, periodic, early, refs


def test_a_sweep_point_of_a_periodic_motion_has_its_orbit_quantities(sweep):
    _, table, _, refs = sweep
    assert [p.label for p in table.points] == ["period-1"] * 3
    assert [r["regime"] for r in refs] == ["single-sided", "no-impact", "single-sided"]
    for point, ref in zip(table.points, refs):
        assert point.quantities_over == "orbit (1 T)"
        _check(point.quantities[0], ref)


def test_a_point_without_a_period_is_measured_over_its_recorded_window(sweep):
    system, _, table, _ = sweep
    point = table.points[0]
    assert point.motion.period == 0 and point.quantities_over == "window (5 T, no period)"
    at = system.with_params(omega=point.value)
    _check(point.quantities[0], _independent(dict(at.params), point.samples[0], 5 * at.forcing_period))


def test_the_table_has_the_columns_of_each_mesh_and_an_ode_model_keeps_its_own(sweep, tmp_path):
    _, table, _, _ = sweep
    columns = table.columns()
    assert columns[-5:] == ["max_force_m", "K_v_m", "contact_loss_m", "regime_m", "quantities_over"]
    rows = list(table.iter_rows())
    q = table.points[0].quantities[0]
    assert rows[0][-5:] == [q.max_force, q.dynamic_factor, q.contact_loss, q.regime, "orbit (1 T)"]
    mathieu = bifurcation_diagram(ode("mathieu"), param="a", start=0.2, stop=0.6, step=0.4, y0=[1.0, 0.0],
                                  ss=QUICK)
    assert mathieu.columns()[-1] == "reason" and all(not p.quantities for p in mathieu.points)


def test_a_failed_point_has_empty_cells_and_says_why(sweep):
    _, table, _, _ = sweep
    broken = type(table.points[0])("up", 1.0, Motion("divergent", 0, "test"), np.empty((0, 2)), math.nan,
                                   math.nan, math.nan, np.full(2, math.nan))
    row = list(type(table)(table.param, (broken,), table.state_names, meshes=table.meshes).iter_rows())[0]
    assert row[-5:] == [None, None, None, None, "not measured: divergent"]


def test_a_map_of_a_mesh_quantity_is_the_orbit_s(sweep):
    system, _, _, refs = sweep
    x, y = Axis("omega", 0.5, 0.9, 3), Axis("zeta", 0.05, 0.05, 1)
    for quantity, expected in (("dynamic_factor", [r["K_v"] for r in refs]),
                               ("regime", [float(REGIMES.index(r["regime"])) for r in refs])):
        got = parameter_plane(system, x, y, plane=PlaneSettings(quantity=quantity, transient=100, record=8,
                                                                max_period=4))
        assert [p.label for p in got] == ["period-1"] * 3
        np.testing.assert_allclose([p.value for p in got], expected, rtol=1e-5)


def test_a_mesh_quantity_of_a_model_without_meshes_is_one_line_and_exit_2(tmp_path, capsys):
    mathieu = str(Path(__file__).parents[1] / "data" / "ode" / "mathieu.toml")
    out = tmp_path / "m.csv"
    code = main(["map", mathieu, "--x", "a", "0.1", "0.2", "2", "--y", "q", "0.1", "0.2", "2", "--quantity",
                 "contact_loss", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "mathieu has no meshes" in err[0] and "contact loss" in err[0]
    assert not list(tmp_path.iterdir())
    with pytest.raises(NoMeshError, match="no meshes"):
        parameter_plane(ode("mathieu"), Axis("a", 0.1, 0.2, 2), Axis("q", 0.1, 0.1, 1),
                        plane=PlaneSettings(quantity="regime"))


def test_the_map_command_and_the_analysis_know_the_same_mesh_quantities():
    from gearsym.analysis import plane
    from gearsym.cli import scale

    assert scale.MESH_QUANTITIES == plane.MESH_QUANTITIES


# --- time series -----------------------------------------------------------------------------------------------

TS = TimeSeriesSettings(transient=40, duration=4, samples_per_period=64)


@pytest.fixture(scope="module")
def series():
    return timeseries(gear("kahraman_sdof"), ts=TS)


def test_the_force_history_and_its_spectrum_are_the_force_law_s(series):
    p = dict(gear("kahraman_sdof").params)
    _, force = _law(p)
    W = force(series.t, series.y[0], series.y[1])
    np.testing.assert_allclose(series.forces[0], W, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(series.dtes[0], series.y[0], rtol=0, atol=0)   # the DTE coordinate itself
    N = len(W) - 1
    amp = np.abs(np.fft.rfft(W[:-1] - W[:-1].mean())) * 2 / N
    amp[-1] /= 2
    np.testing.assert_allclose(series.force_spectrum.amplitude[0], amp, rtol=1e-9, atol=1e-13)
    assert series.force_spectrum.frequency[4] == pytest.approx(1.0)   # 4 periods: the mesh frequency is bin 4


def _kahraman_scales() -> dict:
    """1/omega_ref [s], L [m], k L [N] of kahraman_sdof, from its file (time_scale mesh, length half_backlash)."""
    f = tomllib.loads((Path(gearsym.__file__).parent / "models" / "builtin" / "kahraman_sdof.toml").read_text())
    mesh = f["meshes"]["m"]
    I1, I2 = f["inertias"]["g1"]["J"]["value"], f["inertias"]["g2"]["J"]["value"]
    r1, r2 = mesh["ra"]["value"], mesh["rb"]["value"]
    k, b = mesh["stiffness"]["mean"]["value"], mesh["backlash"]["value"]
    m_e = I1 * I2 / (I1 * r2**2 + I2 * r1**2)
    return {"time": 1 / math.sqrt(k / m_e), "length": b, "force": k * b}


def test_timeseries_writes_the_force_in_newtons_and_its_spectrum_in_hertz(series, tmp_path, capsys):
    out, spec = tmp_path / "ts.csv", tmp_path / "spec.csv"
    code = main(["timeseries", "kahraman_sdof", "--transient", "40", "--duration", "4", "--samples-per-period", "64",
                 "--units", "physical", "--out", str(out), "--spectrum-out", str(spec)])
    assert code == 0, capsys.readouterr().err
    sc = _kahraman_scales()
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert table.dtype.names == ("t", "u_m", "u_m_d", "force_m", "dte_m")
    np.testing.assert_allclose(table["t"], series.t * sc["time"], rtol=1e-12)
    np.testing.assert_allclose(table["force_m"], series.forces[0] * sc["force"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(table["dte_m"], series.y[0] * sc["length"] * 1e6, rtol=1e-12, atol=1e-12)
    lines = np.genfromtxt(spec, delimiter=",", names=True)
    T_s = series.period * sc["time"]   # the mesh period in s
    np.testing.assert_allclose(lines["frequency"], series.force_spectrum.frequency / T_s, rtol=1e-12)
    np.testing.assert_allclose(lines["force_m"], series.force_spectrum.amplitude[0] * sc["force"], rtol=1e-12,
                               atol=1e-9)
    meta = json.loads(spec.with_suffix(".json").read_text())
    assert meta["column_units"]["frequency"] == "Hz" and meta["column_units"]["force_m"] == "N"
    assert "largest spectral lines of the force of mesh m (Hz; N)" in capsys.readouterr().out


def test_an_ode_model_s_time_series_has_no_force_and_no_physical_units(capsys, tmp_path):
    s = timeseries(ode("duffing"), ts=TimeSeriesSettings(transient=10, duration=4))
    assert s.forces is None and s.force_spectrum is None and s.mesh_names == ()
    duffing = str(Path(__file__).parents[1] / "data" / "ode" / "duffing.toml")
    code = main(["timeseries", duffing, "--units", "physical", "--out", str(tmp_path / "t.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no physical parameters" in err[0]
    assert not list(tmp_path.iterdir())


# --- periodic --json ---------------------------------------------------------------------------------------------

def test_periodic_json_round_trips_every_field_of_the_orbit_and_its_mesh_quantities(capsys):
    assert main(["periodic", "kahraman_sdof", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    system = gear("kahraman_sdof")
    orbit = shoot(system)
    keys = {"label": "bifurcation"}
    number = (lambda v: math.nan if v is None else v)
    back = {}
    for f in fields(PeriodicOrbit):
        assert keys.get(f.name, f.name) in data, f.name
        back[f.name] = data[keys.get(f.name, f.name)]
    back["state"] = np.array(back["state"])
    back["state_names"] = tuple(back["state_names"])
    back["multipliers"] = np.array([complex(a, b) for a, b in back["multipliers"]])
    back["monodromy"] = np.array(back["monodromy"])
    again = PeriodicOrbit(**back)
    np.testing.assert_allclose(again.state, orbit.state, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.monodromy, orbit.monodromy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(again.multipliers, orbit.multipliers, rtol=0, atol=1e-9)
    assert (again.period, again.multiple, again.stable, again.label) == (orbit.period, 1, orbit.stable, orbit.label)
    expected = orbit_quantities(system, orbit)
    assert data["mesh_span"] == [expected.t0, expected.t1]
    history = data["mesh_history"]
    np.testing.assert_allclose(history["t"], expected.times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(history["forces"]["m"], expected.forces[:, 0], rtol=1e-9, atol=1e-12)
    assert set(f.name for f in fields(type(expected))) == {"t0", "t1", "meshes", "times", "forces"}
    for mesh, ref in zip(data["meshes"], expected.meshes):
        summary = MeshSummary(**{f.name: mesh[f.name] for f in fields(MeshSummary)})
        for f in fields(MeshSummary):
            got, want = getattr(summary, f.name), getattr(ref, f.name)
            if isinstance(want, float):
                assert number(got) == pytest.approx(want, rel=1e-9, nan_ok=True), f.name
            elif isinstance(want, tuple):
                np.testing.assert_allclose(got, want, rtol=1e-9)
            else:
                assert got == want, f.name
        assert mesh["contact_loss"] == pytest.approx(ref.contact_loss, rel=1e-9)


def test_the_time_series_figure_in_physical_units_labels_seconds_and_hertz(series, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from gearsym.plot.timeseries import plot_timeseries

    figures = []
    real = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: (figures.append(self), real(self, *a, **k))[1])
    sc = _kahraman_scales()
    plot_timeseries(series.in_seconds(sc), tmp_path / "ts.png", window=2, max_frequency=1e5)
    (fig,) = figures
    history, _, _, spectrum = fig.axes
    assert history.get_xlabel() == "$t$ (s)" and spectrum.get_xlabel() == "$f$ (Hz)"
    t = history.get_lines()[0].get_xdata()
    np.testing.assert_allclose(t, series.t[series.t >= series.t[-1] - 2 * series.period] * sc["time"], rtol=1e-12)
    f = spectrum.get_lines()[0].get_xdata()
    np.testing.assert_allclose(f[4], 1 / (series.period * sc["time"]), rtol=1e-12)   # the mesh frequency in Hz


@pytest.mark.parametrize("quantity, label, good, bad", [
    ("regime", "period-1", ["0.0", "2.0"], ["1.5", "3.0", "-1.0", "nan"]),
    ("regime", "divergent", ["nan"], ["0.0"]),
    ("contact_loss", "unresolved", ["0.0", "0.25", "1.0"], ["1.5", "-0.1", "nan"]),
    ("contact_loss", "failed", ["nan"], ["0.0"]),
    ("dynamic_factor", "period-1", ["2.5", "-3.0", "nan"], ["inf"]),   # K_v < 0: all on the back side
    ("dynamic_factor", "divergent", ["nan"], ["2.5"])])
def test_a_resumed_map_reads_back_only_values_a_mesh_quantity_can_have(quantity, label, good, bad):
    """A measured motion has a regime and a contact loss; a divergent or failed point has no motion to measure."""
    from gearsym.cli.scale import _Rows

    def row(value):
        return {"index": "0", "ix": "0", "iy": "0", "omega": "0.5", "zeta": "0.05", quantity: value, "label": label}
    for value in good:
        assert _Rows(Axis("omega", 0.5, 0.5, 1), Axis("zeta", 0.05, 0.05, 1), quantity, 4)(row(value)) is None
    for value in bad:
        assert "which is not a value for" in _Rows(Axis("omega", 0.5, 0.5, 1), Axis("zeta", 0.05, 0.05, 1),
                                                   quantity, 4)(row(value))


@pytest.mark.parametrize("backend", ["c", "python"])
def test_the_mesh_series_of_a_run_is_the_mesh_state_of_each_sample(backend):
    from gearsym.errors import ParameterError

    system = gear("kahraman_sdof") if backend == "c" else gearsym.load_system("kahraman_sdof", backend="python")
    rng = np.random.default_rng(7)
    t, y = rng.uniform(0, 40, 60), rng.uniform(-2.5, 2.5, (2, 60))   # every contact region
    force, dte, contact = system.mesh_series(t, y)
    each = [system.mesh_state(a, b) for a, b in zip(t, y.T)]
    np.testing.assert_array_equal(force, np.array([e[0] for e in each]).T)
    np.testing.assert_array_equal(dte, np.array([e[1] for e in each]).T)
    np.testing.assert_array_equal(contact, np.array([e[2] for e in each]).T)
    assert set(contact.ravel()) == {-1, 0, 1}
    with pytest.raises(ParameterError, match=r"not t of shape \(60,\) and y of shape \(3, 60\)"):
        system.mesh_series(t, np.zeros((3, 60)))
    with pytest.raises(ParameterError, match="not finite"):
        system.mesh_series(t, np.where(y > 2, np.nan, y))
