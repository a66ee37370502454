"""Every tool on the built-in ``planetary``, each checked against an independent computation.

The reference is the generated Python twin's right-hand side
(``generated/planetary/model.py``) integrated by scipy's DOP853 at tight
tolerances, with nothing of gearsym's engine in between: no RK4, no event
location, no shooting, no Floquet, no QR. The field is continuous across the
switching surfaces (a backlash force is continuous, the damping acts in every
region), so an adaptive scipy step integrates it to ~1e-10 without events,
and its divergence (the trace of the Jacobian, computed here by central
differences) is one constant: Liouville's formula gives the product of the
Floquet multipliers ``exp(T tr J)`` and the sum of the Lyapunov exponents
``tr J`` exactly.

The built-in's numbers balance every planet exactly (its sun-planet and
ring-planet meshes in phase with equal stiffness): its static state is its
periodic orbit, which ``test_periodic_of_the_balanced_built_in_is_its_static_state``
checks. Everywhere else ``ka1_rp = -0.2`` (the ring-planet meshes' stiffness
variation opposite the sun-planet ones', for one harmonic the same as
``ring_phase = 1/2``) excites the planet modes: a softening resonance with
tooth separation at all 8 meshes near omega = 0.8 and two stable orbits
between its folds (0.767 and 0.807).
"""

import csv
import importlib.util
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gearsym.cli.main import main

ROOT = Path(__file__).parents[2]
TWIN_PATH = ROOT / "generated" / "planetary" / "model.py"
EXCITED = ["--set", "ka1_rp=-0.2"]
STATES = ["x_sp1", "x_sp1_d", "x_sp2", "x_sp2_d", "x_sp3", "x_sp3_d", "x_sp4", "x_sp4_d", "x_rp1", "x_rp1_d"]


def _twin_module():
    spec = importlib.util.spec_from_file_location("planetary_twin", TWIN_PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TWIN = _twin_module()


class Reference:
    """The twin's field at one parameter set, integrated by scipy alone."""

    def __init__(self, params: dict[str, float]):
        self.p = [float(params[n]) for n in TWIN.PARAM_NAMES] + [0.0] * TWIN.N_DERIVED
        TWIN.gs_prepare(self.p)
        self.T = 2 * math.pi / params["omega"]

    def field(self, t, y):
        dy = [0.0] * TWIN.N_STATE
        TWIN.gs_field(t, list(y), self.p, None, dy)
        return dy

    def flow(self, y0, t0, t1, *, rtol=1e-12, **kw):
        return solve_ivp(self.field, (t0, t1), np.asarray(y0, float), method="DOP853", rtol=rtol, atol=rtol, **kw)

    def period_map(self, y0, periods=1, **kw):
        return self.flow(y0, 0.0, periods * self.T, **kw).y[:, -1]

    def trace(self, t=0.37, y=None):
        """The divergence of the field by central differences (constant: the damping acts in every region)."""
        y = np.full(TWIN.N_STATE, 1.3) if y is None else np.asarray(y, float)
        h = 1e-6
        return sum((self.field(t, y + h * e)[k] - self.field(t, y - h * e)[k]) / (2 * h)
                   for k, e in enumerate(np.eye(TWIN.N_STATE)))

    def deflections(self, y):
        """The 8 mesh deflections from the states: x_rpn = x_sp1 + x_rp1 - x_spn (the derivation's rule)."""
        sp = [y[0], y[2], y[4], y[6]]
        return sp + [y[8] + y[0] - s for s in sp]


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def state_of(row, prefix=""):
    return np.array([float(row[prefix + s]) for s in STATES])


def run_json(capsys, argv):
    assert main(argv) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_derive_prints_parker_and_lin_lags_and_the_scales(capsys):
    """The printed lags, dependent deflections and groups, against Parker & Lin and the file's numbers."""
    assert main(["derive", "planetary"]) == 0
    out = capsys.readouterr().out
    # Parker & Lin (2004): gamma_sn = frac(Z_s psi_n / 360), gamma_rn = frac(-Z_r psi_n / 360), psi_n = 90 (n - 1)
    lags = {f"sp{n}": (29 * 90 * (n - 1) / 360) % 1 for n in range(1, 5)}
    lags |= {f"rp{n}": (-111 * 90 * (n - 1) / 360) % 1 for n in range(1, 5)}
    line = next(x for x in out.splitlines() if "mesh lags" in x)
    printed = dict(re.findall(r"(\w+p\d) ([\d/]+)", line))
    assert {k: float(eval(v)) for k, v in printed.items()} == lags   # noqa: S307 (fractions like 1/4)
    for n in (2, 3, 4):
        assert f"x_rp{n} = x_rp1 + x_sp1 - x_sp{n}" in out
    assert len(re.findall(r"^  h_[rs]p\d_(drive|back) = ", out, flags=re.M)) == 16
    # the groups from the file: Fm = T / (b k r_s); omega = omega_m / sqrt(k / m_e)
    r = {z: 0.5 * 2.5e-3 * z * math.cos(math.radians(24.6)) for z in (29, 41)}
    J_s, J_p, k, b = 4.236761124239959e-4, 1.3245578293261675e-3, 5.0e8, 1.0e-5
    m_e = J_p * J_s / (J_p * r[29] ** 2 + J_s * r[41] ** 2)
    params = dict(re.findall(r"^  (\w+) = ([-\d.e+]+)    --", out, flags=re.M))
    assert float(params["Fm"]) == pytest.approx(329.598 / (b * k * r[29]), rel=1e-11)
    assert float(params["omega"]) == pytest.approx(7223.42 / math.sqrt(k / m_e), rel=1e-11)


def test_periodic_of_the_balanced_built_in_is_its_static_state(capsys):
    """Sun-planet and ring-planet mesh of each planet in phase, equal stiffness: x = 1 + Fm/4 at every mesh, still."""
    d = run_json(capsys, ["periodic", "planetary", "--json"])
    fm = d["params"]["Fm"]
    static = np.array([1 + fm / 4, 0.0] * 5)        # each sun-planet mesh carries a quarter of T/r_s; F_rp = F_sp
    np.testing.assert_allclose(d["state"], static, atol=1e-12)
    ref = Reference(d["params"])
    np.testing.assert_allclose(ref.period_map(static), static, atol=1e-10)


@pytest.fixture(scope="module")
def orbit_085():
    """``gearsym periodic`` on the upper branch at omega = 0.85, where every mesh separates once a period."""
    from io import StringIO
    from contextlib import redirect_stdout
    buf = StringIO()
    with redirect_stdout(buf):
        assert main(["periodic", "planetary", *EXCITED, "--set", "omega=0.85", "--json"]) == 0
    return json.loads(buf.getvalue())


def test_periodic_is_a_fixed_point_of_scipy_with_separation_at_every_mesh(orbit_085):
    d = orbit_085
    ref = Reference(d["params"])
    assert d["converged"] and d["multiple"] == 1 and d["period"] == pytest.approx(ref.T, rel=1e-14)
    y0 = np.array(d["state"])
    sol = ref.flow(y0, 0.0, ref.T, dense_output=True)
    np.testing.assert_allclose(sol.y[:, -1], y0, atol=2e-8)
    # tooth separation at all 8 meshes along the orbit (|delta| < 1: inside the backlash)
    path = np.array([ref.deflections(sol.sol(t)) for t in np.linspace(0, ref.T, 2001)])
    assert np.all(path.min(axis=0) < 1.0) and np.all(path.max(axis=0) > 1.0)
    # Liouville: the product of the multipliers is exp(T tr J)
    mult = np.array([complex(a, b) for a, b in d["multipliers"]])
    assert np.prod(mult).real == pytest.approx(math.exp(ref.T * ref.trace()), rel=1e-7)
    assert d["stable"] == bool(np.max(np.abs(mult)) < 1)


@pytest.mark.slow
def test_resonance_with_subharmonics_gives_orbits_on_both_sides_of_the_folds(tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = main(["resonance", "planetary", *EXCITED, "--range", "0.74", "0.84", "--subharmonics", "2",
                 "--step", "0.05", "--out", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert code == 0 and "fold at" in text, text
    rows = rows_of(out)
    stable = [r for r in rows if r["stable"] == "1"]
    unstable = [r for r in rows if r["stable"] == "0"]
    assert stable and unstable, "the curve passes the folds: an unstable middle branch"
    # the unstable rows lie between the folds, where the curve is three-valued
    om = [float(r["omega"]) for r in unstable]
    assert 0.76 < min(om) and max(om) < 0.81
    for row in (stable[0], unstable[len(unstable) // 2], stable[-1]):
        omega = float(row["omega"])
        ref = Reference(json.loads(out.with_suffix(".json").read_text())["params"] | {"omega": omega})
        y0 = state_of(row, "y0_")
        np.testing.assert_allclose(ref.period_map(y0), y0, atol=2e-8, err_msg=f"omega {omega}")
        mult = [complex(float(row[f"mult{k}_re"]), float(row[f"mult{k}_im"])) for k in range(10)]
        assert abs(np.prod(mult)) == pytest.approx(math.exp(ref.T * ref.trace()), rel=1e-6)


def test_bifurcation_up_and_down_agree_where_single_valued_and_split_between_the_folds(tmp_path, capsys):
    out = tmp_path / "b.csv"
    code = main(["bifurcation", "planetary", *EXCITED, "--range", "0.70", "0.86", "--step", "0.04", "--sweep", "both",
                 "--transient", "100", "--record", "8", "--max-period", "4", "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    rows = [r for r in rows_of(out) if r["sample"] == "0"]
    by = {(r["sweep"], round(float(r["omega"]), 6)): r for r in rows}
    assert {r["label"] for r in rows} == {"period-1"}
    for omega in (0.70, 0.74, 0.82, 0.86):                # one stable orbit: both sweeps on it
        np.testing.assert_allclose(state_of(by["up", omega]), state_of(by["down", omega]), atol=1e-8)
    up, down = state_of(by["up", 0.78]), state_of(by["down", 0.78])
    assert np.max(np.abs(up - down)) > 0.1, "between the folds the sweeps stay on different branches"
    params = json.loads(out.with_suffix(".json").read_text())["params"] | {"omega": 0.78}
    ref = Reference(params)
    for y in (up, down):                                   # both are orbits of the independent flow
        np.testing.assert_allclose(ref.period_map(y), y, atol=2e-8)


def test_poincare_on_a_separation_surface_is_where_scipy_crosses_it(orbit_085, tmp_path, capsys):
    out = tmp_path / "p.csv"
    d = run_json(capsys, ["poincare", "planetary", *EXCITED, "--set", "omega=0.85", "--points", "6",
                          "--transient", "100", "--section", "surface:h_sp1_drive:-", "--out", str(out), "--json"])
    rows = rows_of(out)
    assert d["points"] == 6 and len(rows) == 6 and d["complete"]
    ref = Reference(orbit_085["params"])

    def leaves_contact(t, y):
        return y[0] - 1.0
    leaves_contact.direction = -1
    sol = ref.flow(orbit_085["state"], 0.0, ref.T, events=leaves_contact)
    (t_cross,), (y_cross,) = sol.t_events[0], sol.y_events[0]
    for r in rows:
        assert float(r["x_sp1"]) == pytest.approx(1.0, abs=1e-12) and float(r["x_sp1_d"]) < 0
        np.testing.assert_allclose(state_of(r), y_cross, atol=1e-7)
        assert math.remainder(float(r["t"]) - t_cross, ref.T) == pytest.approx(0.0, abs=1e-7)


def test_lyapunov_spectrum_sums_to_the_divergence_and_matches_the_multipliers(orbit_085, capsys):
    d = run_json(capsys, ["lyapunov", "planetary", *EXCITED, "--set", "omega=0.85", "--transient", "100",
                          "--duration", "200", "--spectrum", "--json"])
    ref = Reference(orbit_085["params"])
    exps = np.array(d["exponents_per_time"])
    assert exps.sum() == pytest.approx(ref.trace(), rel=1e-6)
    assert d["sum_per_time"] == pytest.approx(exps.sum(), rel=1e-12)
    # a stable period-1 orbit: its largest exponent is log|mu_1| / T (shooting and QR, two code paths)
    mu1 = max(abs(complex(a, b)) for a, b in orbit_085["multipliers"])
    assert exps[0] == pytest.approx(math.log(mu1) / ref.T, abs=5 * d["error"][0] + 1e-4)


def test_map_labels_match_the_independent_flow(tmp_path, capsys):
    out = tmp_path / "m.csv"
    code = main(["map", "planetary", *EXCITED, "--x", "omega", "0.70", "0.86", "3", "--y", "Fm", "1.0", "2.0", "2",
                 "--transient", "100", "--record", "8", "--max-period", "4", "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    rows = rows_of(out)
    assert len(rows) == 6 and {r["label"] for r in rows} == {"period-1"}
    # the period-1 label at (0.70, 1.0): the scipy flow from rest settles onto a fixed point of its period map
    params = json.loads(out.with_suffix(".json").read_text())["params"] | {"omega": 0.70, "Fm": 1.0}
    ref = Reference(params)
    y = ref.period_map(np.zeros(10), periods=60, rtol=1e-9)
    step = ref.period_map(y, rtol=1e-11)
    assert np.max(np.abs(step - y)) < 1e-5


def test_basins_find_both_orbits_between_the_folds(tmp_path, capsys):
    out = tmp_path / "basins.csv"
    lower = "1.1353057,-0.1457502,1.7273807,-0.3160683,1.9457372,0.1457502,1.3536622,0.3160683,1.9457372,0.1457502"
    code = main(["basins", "planetary", *EXCITED, "--set", "omega=0.78", "--grid", "x_sp1", "0.6", "1.8", "2",
                 "--grid", "x_sp1_d", "-1", "1", "3", "--transient", "60", "--record", "8", "--y0", lower,
                 "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    meta = json.loads(out.with_suffix(".json").read_text())
    attractors = meta["attractors"]
    assert len(attractors) == 2 and all(a["label"] == "period-1" for a in attractors)
    ref = Reference(meta["params"])
    states = [np.array(a["shooting_state"]) for a in attractors]
    for y in states:
        np.testing.assert_allclose(ref.period_map(y), y, atol=2e-8)
    assert np.max(np.abs(states[0] - states[1])) > 0.1
    # one start of each basin, followed by scipy: it ends nearer the attractor the map gave it
    base = np.array([float(v) for v in lower.split(",")])
    rows = rows_of(out)
    for index in (0, 1):
        row = next(r for r in rows if int(r["attractor"]) == index)
        y0 = base.copy()
        y0[0], y0[1] = float(row["x_sp1"]), float(row["x_sp1_d"])
        y = ref.period_map(y0, periods=30, rtol=1e-9)
        near = [np.linalg.norm(y - s) for s in states]
        assert int(np.argmin(near)) == index and near[index] < 0.1 * near[1 - index], (row, near)


@pytest.mark.slow
def test_chart_fold_loci_do_not_move_with_the_load(tmp_path, capsys):
    """Without back-side contact the motion scales with the load: u = x - 1 and Fm enter the drive-side and the
    free-flight equations linearly and the separation surface is u = 0, so the folds lie at one omega for every Fm.
    """
    out = tmp_path / "c.csv"
    code = main(["chart", "planetary", *EXCITED, "--x", "omega", "0.74", "0.84", "--y", "Fm", "1.8", "2.2",
                 "--seeds", "2", "--resolution", "8", "--transient", "30", "--record", "8", "--settle", "0",
                 "--lyapunov-periods", "0", "--loci", "fold", "--subharmonics", "", "--steps", "256",
                 "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    rows = rows_of(out)
    loci = {}
    for r in rows:
        loci.setdefault(r["locus"], []).append((float(r["omega"]), float(r["Fm"])))
    assert len(loci) == 2 and {r["kind"] for r in rows} == {"fold"}
    for points in loci.values():
        fm = [p[1] for p in points]
        assert min(fm) == pytest.approx(1.8) and max(fm) == pytest.approx(2.2), "each locus crosses the box"
        om = [p[0] for p in points]
        assert max(om) - min(om) < 1e-8
    folds = sorted(p[0][0] for p in loci.values())
    # between them the bifurcation and basins tests find two stable orbits (0.78), outside one (0.74, 0.82)
    assert 0.74 < folds[0] < 0.78 < folds[1] < 0.82
