"""The planetary gear set: Newton-Euler, Lin & Parker's modal results, Parker & Lin's mesh phasing.

* **Derivation.** The built-in ``planetary`` (physical units) matches a
  Newton-Euler computation written here at random states in every contact
  region of all 8 meshes, to 1e-12 relative: sun, planets and carrier as free
  bodies, each mesh force along its line of action, a planet's pin carrying
  the tangential components ``F cos(alpha)`` to the carrier at radius
  ``r_c`` (from the pressure angle, not from the base radii), the planets'
  masses riding on the carrier, each mesh's stiffness lagging by Parker &
  Lin's (2004) phase computed here from the teeth and planet angles.
* **Modal check.** Linearised with every mesh in contact at mean stiffness
  and no damping, the natural frequencies equal those of Lin & Parker's
  (1999) purely torsional stiffness and inertia matrices (u = r theta) to
  1e-10 relative.
* **Modal structure.** With N equally spaced identical planets the planet
  mode has multiplicity N - 1 at sqrt((k_sp + k_rp) r_p^2 / I_p), and in it
  sun, ring and carrier do not move (N = 3, 4, 5).
"""

import math
import tomllib
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg as la
import sympy as sp

from gearsym.derive.blocks import substitute_laws
from gearsym.derive.pipeline import derive
from gearsym.models import resolve
from tests.scenarios import NEMesh, NewtonEuler, newton_euler_check, parker_lin_lags
from tests.scenarios import planetary_geometry as geometry

BUILTIN = tomllib.loads(resolve("planetary").read_text())


def planetary_newton_euler(data, lags=None) -> NewtonEuler:
    block = data["planetary"][0]
    (zs, zr, _), r, rc, alpha = geometry(block)
    n = block["planets"]
    inertia_table = block["inertia"]
    inertia = {"sun": inertia_table["sun"], "carrier": inertia_table["carrier"] + n * inertia_table["planet_mass"] * rc**2}
    inertia |= {f"p{j}": inertia_table["planet"] for j in range(1, n + 1)}
    lag_s, lag_r = parker_lin_lags(block) if lags is None else lags
    omega = data["operating"]["mesh_frequency"]
    options = data.get("options", {})
    origin, gate = options.get("backlash_origin", "center"), options.get("mesh_damping", "always")
    elements, rows = [], {}
    for kind, lags, tmpl in (("sp", lag_s, block["sun_mesh"]), ("rp", lag_r, block["ring_mesh"])):
        st = tmpl["stiffness"]
        for j in range(1, n + 1):
            planet = f"p{j}"
            if kind == "sp":   # sun and planet at their base circles, the carrier by the pin's tangential force
                arms = {"sun": r["sun"], planet: r["planet"], "carrier": -rc * math.cos(alpha)}
            else:              # ring fixed: the planet and the carrier
                arms = {planet: -r["planet"], "carrier": -rc * math.cos(alpha)}
            lag = 2 * math.pi * float(lags[j - 1])

            def stiffness(t, lag=lag, terms=st["terms"]):
                return 1.0 + sum(x["amplitude"] * (math.cos if x.get("kind", "cos") == "cos" else math.sin)(
                    x["order"] * (omega * t - lag) + x.get("phase", 0.0)) for x in terms)

            def error(t, lag=lag, terms=tmpl.get("error", {}).get("terms", [])):
                # e(t - gamma T): each term's argument r (omega t - 2 pi gamma) + phi
                return (sum(x["amplitude"] * math.cos(x["order"] * (omega * t - lag) + x.get("phase", 0.0))
                            for x in terms),
                        -sum(x["amplitude"] * x["order"] * omega * math.sin(x["order"] * (omega * t - lag)
                                                                             + x.get("phase", 0.0)) for x in terms))
            elements.append(NEMesh(f"{kind}{j}", arms, arms, st["mean"], tmpl["damping"], tmpl["backlash"],
                                   origin, gate, stiffness, error))
            rows[f"x_{kind}{j}"] = arms
    torque = data["drive"]["torque"]
    ratio = 1 + zr / zs                                  # ring fixed, sun in, carrier out (Willis)

    def external(t):
        return {"sun": torque, "carrier": -ratio * torque}

    return NewtonEuler(inertia, elements, external, rows)


@pytest.fixture(scope="module")
def physical():
    return derive("planetary", dimensional=True)


def test_planetary_matches_newton_euler(physical):
    assert [c.symbol.name for c in physical.second_order.coordinates] == ["x_sp1", "x_sp2", "x_sp3", "x_sp4", "x_rp1"]
    ne = planetary_newton_euler(BUILTIN)

    def sample(rng):
        th = {n: rng.normal(scale=6e-4) for n in ne.inertia}
        thd = {n: rng.normal(scale=0.3) for n in ne.inertia}
        return th, thd, rng.uniform(0.0, 2e-3)

    seen = newton_euler_check(physical, ne, sample, trials=120, rng=np.random.default_rng(23))
    assert len(seen) == 8
    for mesh, regions in seen.items():
        assert regions == {"drive", "free", "back"}, (mesh, regions)


def test_phased_errors_and_a_mesh_override_match_newton_euler(tmp_path):
    """Errors lag with their mesh too; an overridden mesh (its own backlash and gate) stays exact."""
    text = resolve("planetary").read_text()
    text = text.replace("[planetary.sun_mesh]\n", "[planetary.sun_mesh]\nerror = { terms = [{ order = 1, amplitude = 3.0e-6, "
                                                  "phase = 0.4 }, { order = 2, amplitude = 1.0e-6, phase = -1.0 }] }\n")
    text = text.replace("[planetary.ring_mesh]\n", "[planetary.ring_mesh]\nerror = { terms = [{ order = 1, amplitude = 2.0e-6, "
                                                   "phase = 1.1 }] }\n")
    text = text.replace("ring_phase = 0.0", "ring_phase = 0.3")
    path = tmp_path / "planetary_errors.toml"
    path.write_text(text)
    m = derive(path, dimensional=True)
    data = tomllib.loads(text)
    ne = planetary_newton_euler(data)
    assert [float(x) for x in parker_lin_lags(data["planetary"][0])[1]] == [0.3, 0.55, 0.8, 0.05]

    def sample(rng):
        th = {n: rng.normal(scale=6e-4) for n in ne.inertia}
        return th, {n: rng.normal(scale=0.3) for n in ne.inertia}, rng.uniform(0.0, 2e-3)

    newton_euler_check(m, ne, sample, trials=40, rng=np.random.default_rng(31))


def test_a_set_with_one_planet_matches_newton_euler(tmp_path):
    """One planet, ring fixed: as many coordinates as a chain's (sun, carrier, planet; sp1, rp1), but the meshes
    join three bodies, so the set is reduced as every planetary set is (it stopped with an internal KeyError)."""
    path = tmp_path / "one_planet.toml"
    path.write_text(resolve("planetary").read_text().replace("planets = 4", "planets = 1"))
    m = derive(path, dimensional=True)
    assert [c.symbol.name for c in m.second_order.coordinates] == ["x_sp1", "x_rp1"]
    ne = planetary_newton_euler(tomllib.loads(path.read_text()))

    def sample(rng):
        th = {n: rng.normal(scale=6e-4) for n in ne.inertia}
        return th, {n: rng.normal(scale=0.3) for n in ne.inertia}, rng.uniform(0.0, 2e-3)

    seen = newton_euler_check(m, ne, sample, trials=60, rng=np.random.default_rng(5))
    assert all(regions == {"drive", "free", "back"} for regions in seen.values()), seen


def test_newton_euler_sees_a_wrong_phase(physical):
    """In-phase planets in the reference (all lags 0) against the sequentially phased built-in: told apart."""
    ne = planetary_newton_euler(BUILTIN, lags=([Fraction(0)] * 4, [Fraction(0)] * 4))
    with pytest.raises(AssertionError):
        newton_euler_check(physical, ne, lambda rng: ({n: rng.normal(scale=6e-4) for n in ne.inertia},
                                                      {n: 0.0 for n in ne.inertia}, rng.uniform(0, 2e-3)),
                           trials=10, rng=np.random.default_rng(1))


def test_mesh_lags_follow_parker_and_lin(physical):
    lag_s, lag_r = parker_lin_lags(BUILTIN["planetary"][0])
    assert [float(x) for x in lag_s] == [0.0, 0.25, 0.5, 0.75]      # Z_s = 29: 29 (n-1)/4 mod 1
    assert [float(x) for x in lag_r] == [0.0, 0.25, 0.5, 0.75]      # -111 (n-1)/4 mod 1
    phases = dict(physical.train.planetaries[0].phases)
    assert [phases[f"sp{j}"] for j in range(1, 5)] == lag_s and [phases[f"rp{j}"] for j in range(1, 5)] == lag_r


def linear_jacobian(model, *, damping: bool):
    """The undamped (or damped) Jacobian with every mesh in drive-side contact and mean stiffness."""
    eq = model.equations
    region = {}
    for law in eq.laws:
        region |= law.in_region("drive")
    F = sp.Matrix([sp.expand(substitute_laws(f, region)) for f in eq.rhs])
    values = dict(model.params)
    if not damping:
        values |= {k: 0.0 for k in values if k.startswith("c_")}
    subs = {p: values[p.name] for p in eq.params} | {e.symbol: 1.0 for e in eq.excitations}
    return np.array(F.jacobian(sp.Matrix(eq.states)).subs(subs), dtype=float)


def lin_parker_frequencies(data):
    """Lin & Parker (1999), purely torsional, ring fixed: K phi = w^2 M phi in u = (u_c, u_s, u_1..u_N)."""
    block = data["planetary"][0]
    (_, _, _), r, rc, alpha = geometry(block)
    n = block["planets"]
    inertia = block["inertia"]
    ks, kr = block["sun_mesh"]["stiffness"]["mean"], block["ring_mesh"]["stiffness"]["mean"]
    M = np.diag([inertia["carrier"] / rc**2 + n * inertia["planet_mass"], inertia["sun"] / r["sun"] ** 2]
                + [inertia["planet"] / r["planet"] ** 2] * n)
    K = np.zeros((n + 2, n + 2))
    for j in range(n):
        vs, vr = np.zeros(n + 2), np.zeros(n + 2)
        vs[0], vs[1], vs[2 + j] = -math.cos(alpha), 1.0, 1.0      # delta_sn = u_s + u_n - u_c cos(alpha_s)
        vr[0], vr[2 + j] = -math.cos(alpha), -1.0                 # delta_rn = u_r - u_n - u_c cos(alpha_r), u_r = 0
        K += ks * np.outer(vs, vs) + kr * np.outer(vr, vr)
    w2 = np.sort(la.eigh(K, M, eigvals_only=True))
    assert abs(w2[0]) < 1e-9 * w2[-1], "one rigid rotation"
    return np.sqrt(w2[1:])


def derived_frequencies(model):
    lam = la.eigvals(linear_jacobian(model, damping=False))
    assert np.max(np.abs(lam.real)) < 1e-6 * np.max(np.abs(lam)), "undamped: purely imaginary"
    return np.sort(lam.imag[lam.imag > 0])


def test_natural_frequencies_equal_lin_and_parker(physical):
    expected = lin_parker_frequencies(BUILTIN)
    got = derived_frequencies(physical)
    assert len(got) == len(expected) == 5
    np.testing.assert_allclose(got, expected, rtol=1e-10)


def test_modal_check_can_fail(physical):
    wrong = tomllib.loads(resolve("planetary").read_text())
    wrong["planetary"][0]["inertia"]["planet_mass"] = 0.0       # the carrier without its planets' masses
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(derived_frequencies(physical), lin_parker_frequencies(wrong), rtol=1e-10)


def planetary_text(n: int, teeth: tuple[int, int, int]) -> str:
    text = resolve("planetary").read_text()
    zs, zr, zp = teeth
    text = text.replace("planets = 4", f"planets = {n}")
    return text.replace("teeth = { sun = 29, ring = 111, planet = 41 }",
                        f"teeth = {{ sun = {zs}, ring = {zr}, planet = {zp} }}")


@pytest.mark.parametrize("n, teeth", [(3, (30, 114, 42)), pytest.param(4, (29, 111, 41), marks=pytest.mark.slow),
                                     pytest.param(5, (29, 111, 41), marks=pytest.mark.slow)])
def test_planet_modes_have_multiplicity_n_minus_1_with_sun_ring_carrier_still(n, teeth, tmp_path):
    path = tmp_path / f"planetary{n}.toml"
    path.write_text(planetary_text(n, teeth))
    m = derive(path, dimensional=True)
    data = tomllib.loads(path.read_text())
    block = data["planetary"][0]
    _, r, _, _ = geometry(block)
    ks, kr = block["sun_mesh"]["stiffness"]["mean"], block["ring_mesh"]["stiffness"]["mean"]
    w_planet = math.sqrt((ks + kr) * r["planet"] ** 2 / block["inertia"]["planet"])
    J = linear_jacobian(m, damping=False)
    lam, vecs = la.eig(J)
    planet = [k for k in range(len(lam)) if lam[k].imag > 0 and abs(lam[k].imag - w_planet) < 1e-8 * w_planet]
    assert len(planet) == n - 1
    np.testing.assert_allclose(derived_frequencies(m), lin_parker_frequencies(data), rtol=1e-10)
    # each planet mode in absolute angles, its rigid part removed: sun and carrier (the ring is fixed) still
    eq = m.second_order
    values = {sp.Symbol(k, positive=True): v for k, v in m.params.items()} | \
             {sp.Symbol(k, real=True): v for k, v in m.params.items()}
    forms = {name: {s: complex(sp.sympify(c).subs(values)) for s, c in form} for name, form in eq.angles}
    coords = [c.symbol for c in eq.coordinates]
    inertia = {i.name: i.J.value for i in m.train.inertias}
    drive = sp.Symbol(f"theta_{m.train.drive.inertia}", real=True)
    for k in planet:
        q = dict(zip(coords, vecs[0::2, k]))
        base = {name: sum(c * q[s] for s, c in f.items() if s != drive) for name, f in forms.items()}
        u = {name: f.get(drive, 0.0) for name, f in forms.items()}
        shift = -sum(inertia[nm] * u[nm] * base[nm] for nm in base) / sum(inertia[nm] * u[nm] ** 2 for nm in base)
        theta = {name: base[name] + u[name] * shift for name in base}
        scale = max(abs(theta[f"p{j}"]) for j in range(1, n + 1))
        assert abs(theta["sun"]) < 1e-10 * scale and abs(theta["carrier"]) < 1e-10 * scale
        assert abs(sum(theta[f"p{j}"] for j in range(1, n + 1))) < 1e-10 * scale
