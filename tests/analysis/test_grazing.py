"""Grazing points on a resonance curve against a brute-force bisection written here.

The reference: at each omega, the periodic orbit is shot and sampled on a grid twenty times finer than the
continuation's; its smallest value of the drive-side surface function ``u - 1`` (kahraman_sdof: drive contact
for u >= 1) is the brute-force distance, and a bisection in omega finds where it crosses zero.
"""

from __future__ import annotations

import numpy as np
import pytest

import gearsym
from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
from gearsym.analysis.grazing import _hermite_extreme, surface_extremes
from gearsym.analysis.shooting import shoot
from gearsym.engine.integrate import flow
from gearsym.errors import SettingsError


def _brute_distance(system, omega: float) -> float:
    s = system.with_params(omega=omega)
    orbit = shoot(s)
    assert orbit.converged
    samples = flow(s, orbit.state, 0.0, orbit.period, steps=20000, record=True).samples
    return float((samples[:, 0] - 1.0).min())


def _bisect(system, a: float, b: float) -> float:
    fa = _brute_distance(system, a)
    assert np.sign(fa) != np.sign(_brute_distance(system, b))
    while b - a > 1e-8:
        m = 0.5 * (a + b)
        fm = _brute_distance(system, m)
        if np.sign(fm) == np.sign(fa):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


@pytest.fixture(scope="module")
def reference() -> float:
    """The brute-force grazing omega of kahraman_sdof in [0.52, 0.56], by bisection."""
    return _bisect(gearsym.load_system("kahraman_sdof"), 0.52, 0.56)


def test_a_grazing_point_on_a_resonance_curve_is_where_the_orbit_touches_the_surface(reference):
    system = gearsym.load_system("kahraman_sdof")
    curve = resonance_curve(system, start=0.52, stop=0.56, cont=ContinuationSettings(grazing=True, step=0.02))
    grazing = [p.value for b in curve for p in b.points if p.label == "grazing h_m_drive"]
    assert len(grazing) == 1
    assert grazing[0] == pytest.approx(reference, abs=1e-6)
    # no other surface is touched in the range: the back side stays two half-backlashes away
    assert not [p for b in curve for p in b.points if p.label == "grazing h_m_back"]


def test_the_hermite_step_finds_the_extreme_of_a_quadratic():
    # values 1, 1 and slopes -1, 1: p(s) = s^2 - s + 1, smallest 3/4 at s = 1/2; values 0, 0 and slopes 2, -2 (a
    # step of 2): p(s) = 2 s - 2 s^2, largest 1/2; slopes of one sign: no extreme inside
    assert _hermite_extreme(1.0, 1.0, -1.0, 1.0, 1.0) == pytest.approx(0.75)
    assert _hermite_extreme(0.0, 0.0, 1.0, -1.0, 2.0) == pytest.approx(0.5)
    assert _hermite_extreme(0.0, 1.0, 1.0, 1.0, 1.0) is None


def test_extremes_of_an_ode_orbit_against_its_samples():
    # generic: a kind = "ode" model's surfaces (the dead-zone oscillator), against a grid 20 times finer
    system = gearsym.load_system("tests/data/ode/deadzone_oscillator.toml")
    orbit = shoot(system)
    assert orbit.converged
    ext = surface_extremes(system, orbit.state, 0.0, orbit.period, steps=1024)
    fine = flow(system, orbit.state, 0.0, orbit.period, steps=20480, record=True).samples
    times = np.linspace(0.0, orbit.period, 20481)
    h = np.array([system.switching(t, y) for t, y in zip(times, fine)])
    assert ext[:, 0] == pytest.approx(h.min(axis=0), abs=1e-7)
    assert ext[:, 1] == pytest.approx(h.max(axis=0), abs=1e-7)


def test_grazing_is_a_yes_or_no_setting():
    with pytest.raises(SettingsError, match="grazing must be True or False"):
        ContinuationSettings(grazing="yes")


@pytest.mark.slow
def test_a_grazing_locus_in_omega_and_zeta_passes_through_the_resonance_curves_grazing_points():
    from gearsym.analysis.loci import continue_locus, locus_point

    system = gearsym.load_system("kahraman_sdof")
    seed = (0.5427076418, 0.05)   # the grazing point of the resonance curve at zeta = 0.05 (the test above)
    box = {"omega": (0.3, 0.8), "zeta": (0.03, 0.08)}
    loci = [continue_locus(system, kind="grazing", x="omega", y="zeta", start=seed, surface="h_m_drive",
                           direction=d, bounds=box) for d in (1.0, -1.0)]
    points = sorted(((p.y, p.x, p.state) for L in loci for p in L.points), key=lambda q: (q[0], q[1]))
    assert points[0][0] == pytest.approx(0.03) and points[-1][0] == pytest.approx(0.08)
    for zeta in (0.034, 0.043, 0.057, 0.066, 0.075):   # none of them a seed
        # the locus at this zeta: from the interpolation between its two nearest points, corrected onto it
        k = next(i for i in range(len(points) - 1) if points[i][0] <= zeta <= points[i + 1][0])
        (z0, w0, y0), (z1, w1, y1) = points[k], points[k + 1]
        f = (zeta - z0) / (z1 - z0)
        on = locus_point(system, kind="grazing", x="omega", y="zeta", start=(w0 + f * (w1 - w0), zeta),
                         state=y0 + f * (y1 - y0), surface="h_m_drive")
        # the plain resonance curve at this zeta, with its grazing point located
        s = system.with_params(zeta=zeta)
        curve = resonance_curve(s, start=on.x - 0.01, stop=on.x + 0.01,
                                cont=ContinuationSettings(grazing=True, step=0.005))
        found = [p.value for b in curve for p in b.points if p.label == "grazing h_m_drive"]
        assert len(found) == 1, zeta
        assert found[0] == pytest.approx(on.x, abs=1e-5), zeta


def test_a_grazing_locus_names_its_surface():
    from gearsym.analysis.loci import continue_locus

    system = gearsym.load_system("kahraman_sdof", backend="python")
    with pytest.raises(SettingsError, match="a grazing locus needs the surface it touches: surface = None is not one "
                                            "of h_m_drive, h_m_back"):
        continue_locus(system, kind="grazing", x="omega", y="zeta", start=(0.54, 0.05))
    with pytest.raises(SettingsError, match="surface applies to a grazing locus, not a fold locus"):
        continue_locus(system, kind="fold", x="omega", y="zeta", start=(0.54, 0.05), surface="h_m_drive")


def test_the_resonance_command_lists_and_marks_the_grazing_points(tmp_path, reference):
    import re
    import subprocess
    import sys

    plot = tmp_path / "curve.png"
    out = subprocess.run([sys.executable, "-m", "gearsym.cli.main", "resonance", "kahraman_sdof", "--range", "0.52",
                          "0.56", "--grazing", "--quiet", "--plot", str(plot)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    found = re.findall(r"grazing h_m_drive at ([0-9.]+)", out.stdout)
    # printed to 8 significant digits: within 1e-6 of the brute-force bisection
    assert len(found) == 1 and float(found[0]) == pytest.approx(reference, abs=1e-6)
    assert plot.is_file() and plot.stat().st_size > 0


def test_the_resonance_table_carries_each_mesh_regime_changing_at_the_grazing_point(tmp_path, reference):
    import csv
    import subprocess
    import sys

    table = tmp_path / "curve.csv"
    out = subprocess.run([sys.executable, "-m", "gearsym.cli.main", "resonance", "kahraman_sdof", "--range", "0.52",
                          "0.56", "--mesh-quantities", "--quiet", "--out", str(table)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(table.open()))
    fm = gearsym.load_system("kahraman_sdof").params["Fm"]   # the static mesh force of the pair, over k L
    assert len(rows) >= 4
    for row in rows:
        omega = float(row["omega"])
        if abs(omega - reference) > 1e-6:
            assert row["regime_m"] == ("single-sided" if omega < reference else "no-impact"), omega
            assert (float(row["contact_loss_m"]) > 0) == (omega < reference)
        assert float(row["K_v_m"]) == pytest.approx(float(row["max_force_m"]) / fm, rel=1e-12)


def test_mesh_quantities_of_a_model_without_meshes_say_why():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "gearsym.cli.main", "resonance", "tests/data/ode/mathieu.toml",
                          "--param", "a", "--range", "1", "1.5", "--mesh-quantities"], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "mathieu has no meshes (a model written as equations)" in lines[0]


def test_switching_along_a_run_equals_the_switching_at_each_point():
    from gearsym.errors import ParameterError

    system = gearsym.load_system("kahraman_sdof")
    orbit = shoot(system)
    times = np.linspace(0.0, orbit.period, 65)
    samples = flow(system, orbit.state, 0.0, orbit.period, steps=64, record=True).samples
    along = system.switching_along(times, samples)
    assert along.shape == (65, 2)
    assert np.array_equal(along, np.array([system.switching(t, y) for t, y in zip(times, samples)]))
    with pytest.raises(ParameterError, match=r"times of shape \(n,\) and states of shape \(n, 2\), not \(65,\) and "
                                             r"\(64, 2\)"):
        system.switching_along(times, samples[:-1])
    bad = samples.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ParameterError, match="switching_along needs finite times and states"):
        system.switching_along(times, bad)
