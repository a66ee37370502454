"""Impact-regime charts and grazing loci in ``gearsym chart``.

* The command's grazing-locus points equal the API's locus (``locus_point(kind="grazing")`` corrected at each
  point's own ``y``), and each is a grazing orbit: the brute-force smallest ``u - 1`` of the orbit shot there,
  sampled on a fine grid, is zero.
* Each region's impact regime equals an independent count of separations and back contacts: scipy's
  ``solve_ivp`` with terminal events, one contact region at a time (tests/scenarios.py: scipy_contacts), from the
  region's orbit state over the same span; scipy's run also comes back to its start (the state is an orbit).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import gearsym
from gearsym.analysis.chart import ChartSettings, stability_chart
from gearsym.analysis.gear_quantities import regime_of
from gearsym.analysis.loci import locus_point
from gearsym.analysis.shooting import shoot
from gearsym.cli.main import main
from gearsym.engine.integrate import flow
from gearsym.engine.settings import Settings
from gearsym.errors import NoMeshError, SettingsError
from tests.scenarios import ODE, scipy_contacts

STEPS = 128   # a coarse grid keeps the locus cheap; the comparisons below are made at the same steps
KAHRAMAN = ["chart", "kahraman_sdof", "--x", "omega", "0.52", "0.56", "--y", "zeta", "0.045", "0.055", "--loci",
            "grazing", "--seeds", "1", "--resolution", "16", "--subharmonics", "", "--steps", str(STEPS), "--regimes",
            "--transient", "60", "--record", "8", "--lyapunov-periods", "0", "--quiet"]


def _regions_equal_scipy(name: str, system, regions, xname: str, yname: str) -> list[str]:
    found = []
    for r in regions:
        at = system.with_params(**{xname: r["x"], yname: r["y"]})
        separations, back, visited, end = scipy_contacts(name, dict(at.params), r["state"], 0.0, r["span"])
        assert np.linalg.norm(end - r["state"]) < 1e-6 * (1 + np.linalg.norm(r["state"])), r   # an orbit
        assert r["regimes"] == [regime_of(visited)], (r, separations, back)
        found.append(r["regimes"][0])
    return found


def test_the_chart_command_draws_grazing_loci_of_the_api_and_labels_regions_as_scipy_counts(tmp_path, capsys):
    table = tmp_path / "chart.csv"
    assert main([*KAHRAMAN, "--out", str(table)]) == 0
    out = capsys.readouterr().out
    rows = list(csv.DictReader(table.open()))
    meta = json.loads(table.with_suffix(".json").read_text())
    system = gearsym.load_system("kahraman_sdof")
    settings = Settings(steps=STEPS)
    assert rows and {r["kind"] for r in rows} == {"grazing h_m_drive"}
    assert "locus 0: grazing h_m_drive (1T)" in out
    for row in rows:
        x, y = float(row["omega"]), float(row["zeta"])
        api = locus_point(system, kind="grazing", x="omega", y="zeta", start=(x, y), surface="h_m_drive",
                          settings=settings)
        assert api.x == pytest.approx(x, abs=1e-8), row
        # brute force: the orbit there just touches the drive surface u = 1
        s = system.with_params(omega=x, zeta=y)
        orbit = shoot(s, settings=settings)
        u = flow(s, orbit.state, 0.0, orbit.period, steps=20 * STEPS, settings=settings, record=True).samples[:, 0]
        assert abs(u.min() - 1.0) < 1e-6, row
    regions = [{"x": r["omega"], "y": r["zeta"], **r} for r in meta["regions"]]
    assert meta["meshes"] == ["m"]
    found = _regions_equal_scipy("kahraman_sdof", system, regions, "omega", "zeta")
    # below the grazing omega the orbit separates once a period, above it stays in contact (docs/gear-quantities.md)
    assert sorted(found) == ["no-impact", "single-sided"]
    for r in regions:
        assert f"zeta = {r['y']:.6g}: period-1; {r['regimes'][0]}" in out


@pytest.mark.slow
def test_a_neither_shaft_regime_chart_in_omega_and_T_equals_scipy_in_every_region():
    # a smaller backlash (eta = 0.6): at T = 1 the resonance curve grazes the drive side at omega = 0.4748, the
    # back side at 0.4881 and 0.8953, and doubles its period at 0.894 and 1.4006 (docs/gear-quantities.md), so the
    # box holds the three regimes (a period-2 double-sided motion between the period doublings)
    system = gearsym.load_system("neither_shaft").with_params(eta=0.6)
    chart = stability_chart(system, x=("omega", 0.42, 1.7), y=("T", 0.9, 1.1), loci=["grazing", "pd"],
                            settings=Settings(steps=256),
                            chart=ChartSettings(seeds=1, subharmonics=(), resolution=32, regimes=True, transient=200,
                                                record=8, lyapunov_periods=0))
    assert {L.surface for L in chart.loci if L.kind == "grazing"} == {"h_m_drive", "h_m_back"}
    regions = [{"x": r.x, "y": r.y, "regimes": list(r.regimes), "state": r.state, "span": r.span}
               for r in chart.regions if r.regimes]
    found = _regions_equal_scipy("neither_shaft", system, regions, "omega", "T")
    assert set(found) == {"no-impact", "single-sided", "double-sided"}


def test_regimes_need_meshes_and_a_yes_or_no():
    with pytest.raises(SettingsError, match="regimes must be True or False"):
        ChartSettings(regimes="yes")
    system = gearsym.load_system(str(ODE / "duffing.toml"))
    with pytest.raises(NoMeshError, match="duffing has no meshes .* no impact regime chart"):
        stability_chart(system, x=("omega", 0.8, 2.2), y=("F", 0.2, 0.4), chart=ChartSettings(regimes=True))


def test_the_chart_command_refuses_regimes_of_a_model_without_meshes(capsys):
    code = main(["chart", str(ODE / "duffing.toml"), "--x", "omega", "0.8", "2.2", "--y", "F", "0.2", "0.4",
                 "--regimes"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "duffing has no meshes" in err[0] and "impact regime chart" in err[0]


def test_the_no_impact_boundary_of_the_linear_pair_is_its_closed_form():
    # Kahraman & Singh's pair with constant stiffness: in drive contact it is linear, u - 1 = Fm + A cos(.) with
    # A = F1 w^2 / |1 - w^2 + 2 i zeta w|, and the orbit grazes the drive surface where A = Fm:
    # F1 = Fm |1 - w^2 + 2 i zeta w| / w^2 (the no-impact region lies below)
    system = gearsym.load_system("kahraman_sdof").with_params(ka1=0.0, ka2=0.0, ka3=0.0, F2=0.0, F3=0.0)
    p = system.params

    def closed(w: float) -> float:
        return p["Fm"] * abs(1 - w**2 + 2j * p["zeta"] * w) / w**2

    for w in (0.6, 1.6):   # from the linear orbit on the no-impact side (shooting from rest finds a rattling one)
        F1 = 0.97 * closed(w)
        Z = F1 * w**2 / (1 - w**2 + 2j * p["zeta"] * w)     # u = 1 + Fm + Re(Z e^{i w t})
        P = locus_point(system, kind="grazing", x="F1", y="omega", start=(F1, w), surface="h_m_drive",
                        state=[1 + p["Fm"] + Z.real, (1j * w * Z).real], settings=Settings(steps=256))
        assert P.x == pytest.approx(closed(w), rel=1e-6), w


def test_regime_probes_need_regimes_on_the_command_line(capsys):
    code = main(["chart", "kahraman_sdof", "--x", "omega", "0.5", "0.6", "--y", "zeta", "0.04", "0.06",
                 "--regime-probes", "4"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--regime-probes needs --regimes" in err[0]


def test_each_cell_takes_the_regime_of_its_nearest_start_in_its_region():
    from gearsym.analysis.chart import Chart, Region

    # two regions side by side on a 4 x 4 raster of [0, 4] x [0, 4]; the left one's start is single-sided and its
    # probe at the top double-sided, the right one has no regime (a divergent start)
    region_map = np.array([[0, 0, 1, 1]] * 4)
    left = Region(0, 1.0, 0.5, "period-1", 1, "", 8, True, ("single-sided",), np.zeros(2), 1.0,
                  ((1.0, 3.5, ("double-sided",)),))
    right = Region(1, 3.0, 2.0, "divergent", 0, "", 8)
    chart = Chart(("omega", 0.0, 4.0), ("F1", 0.0, 4.0), (), (left, right), (), region_map, True, ("m",))
    from gearsym.analysis.chart_regimes import regime_cells

    codes = regime_cells(chart)
    assert codes[:, 2:].tolist() == [[-1, -1]] * 4
    assert codes[:, :2].tolist() == [[1, 1], [1, 1], [2, 2], [2, 2]]   # rows 0, 1 nearer y = 0.5; rows 2, 3 nearer 3.5


def test_an_ode_model_grazing_locus_point_is_on_the_closed_form():
    # generic, cheap: the dead-zone oscillator below, its locus read at two values of omega
    system = gearsym.load_system(str(ODE / "deadzone_oscillator.toml"))
    p = system.params
    for w in (1.6, 1.8):
        F = p["Fm"] * abs(1 - w**2 + 2j * p["zeta"] * w)
        Z = 0.97 * F / (1 - w**2 + 2j * p["zeta"] * w)       # the linear orbit just inside the no-impact side
        P = locus_point(system, kind="grazing", x="F", y="omega", start=(0.97 * F, w), surface="h_drive",
                        state=[p["b"] + p["Fm"] + Z.real, (1j * w * Z).real], settings=Settings(steps=256))
        assert P.x == pytest.approx(F, rel=1e-6), w


@pytest.mark.slow
def test_a_chart_of_an_ode_model_draws_its_grazing_locus_on_the_closed_form():
    # generic: a kind = "ode" model with switching surfaces (no meshes, so no regimes): the forced dead-zone
    # oscillator x'' + 2 zeta x' + f(x) = Fm + F cos(w t) is linear in contact, x - b = Fm + A cos(.) with
    # A = F / |1 - w^2 + 2 i zeta w|, and grazes the drive surface x = b where F = Fm |1 - w^2 + 2 i zeta w|
    system = gearsym.load_system(str(ODE / "deadzone_oscillator.toml"))
    chart = stability_chart(system, x=("omega", 1.55, 1.75), y=("F", 0.15, 0.2), loci=["grazing"],
                            settings=Settings(steps=STEPS),
                            chart=ChartSettings(seeds=1, subharmonics=(), resolution=8, transient=20, record=8,
                                                lyapunov_periods=0))
    p = system.params
    assert [L.label for L in chart.loci] == ["grazing h_drive"]
    points = chart.loci[0].points
    assert len(points) >= 3 and {points[0].y, points[-1].y} == {0.15, 0.2}   # across the box
    for q in points:
        assert q.y == pytest.approx(p["Fm"] * abs(1 - q.x**2 + 2j * p["zeta"] * q.x), rel=1e-6), q
