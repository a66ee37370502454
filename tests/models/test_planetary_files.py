"""The ``[[planetary]]`` block of a model file: what it expands into, and its other arrangements.

Compared against values computed here from the block's own numbers: the
carrier's inertia with the planets' masses, the speeds of Willis's relation,
Parker & Lin's phases (with the sign of the sun's turning relative to the
carrier), the symbols and groups a template's meshes share and those a mesh
overrides.
"""

import math
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg as la
import sympy as sp

from gearsym.derive.blocks import substitute_laws
from gearsym.derive.pipeline import derive
from gearsym.errors import ModelFileError
from gearsym.models import load_train, resolve

BASE = resolve("planetary").read_text()


def write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def named(text, name="A"):
    return (text.replace("[[planetary]]\n", f"[[planetary]]\nname = \"{name}\"\n")
                .replace('inertia = "sun"', f'inertia = "{name}_sun"').replace('inertia = "carrier"', f'inertia = "{name}_carrier"'))


def test_a_named_block_prefixes_its_members_meshes_and_symbols(tmp_path):
    train = load_train(write(tmp_path, named(BASE)))
    names = [i.name for i in train.inertias]
    assert names[0] == "A_sun" and set(names) == {"A_sun", "A_carrier", "A_p1", "A_p2", "A_p3", "A_p4"}
    assert [m.name for m in train.meshes] == [f"A_sp{j}" for j in range(1, 5)] + [f"A_rp{j}" for j in range(1, 5)]
    assert {i.J.symbol for i in train.inertias if i.name.startswith("A_p")} == {"J_A_planet"}
    assert {m.damping.symbol for m in train.meshes if m.kind == "ring_planet"} == {"c_A_rp"}


def test_the_carrier_carries_the_planets_masses(tmp_path):
    train = load_train(resolve("planetary"))
    block = train.planetaries[0]
    rc = dict(block.radii)["carrier"]
    assert rc == pytest.approx(0.5 * 2.5e-3 * (29 + 41), rel=1e-15)
    assert train.inertia("carrier").J.value == pytest.approx(4.815781250000001e-2 + 4 * 0.66 * rc**2, rel=1e-15)


def test_template_quantities_share_one_group_and_an_override_has_its_own(tmp_path):
    text = BASE.replace("[drive]", "[planetary.meshes.rp3]\nbacklash = 2.0e-5\n\n[drive]")
    m = derive(write(tmp_path, text))
    names = m.param_names
    assert "eta_rp" in names and "eta_rp3" in names and "zeta_rp" in names
    assert m.params["eta_rp3"] == pytest.approx(2.0, rel=1e-12) and m.params["eta_rp"] == pytest.approx(1.0, rel=1e-12)
    assert not any(n.startswith(("zeta_sp", "eta_sp", "kr_sp")) for n in names), "sun-planet meshes share the first's"


def _speeds(train):
    """Willis's relation from the block's base radii: r_s (w_s - w_c) = -r_r (w_r - w_c), held member at rest."""
    return dict(train.planetaries[0].radii)


@pytest.mark.parametrize("held, inp, out, ratio", [
    ("ring", "sun", "carrier", lambda zs, zr: 1 + zr / zs),
    ("carrier", "sun", "ring", lambda zs, zr: -zr / zs),          # star: the ring turns the other way
    ("sun", "ring", "carrier", lambda zs, zr: (zs + zr) / zr),
])
def test_other_arrangements_derive_with_willis_ratios(tmp_path, held, inp, out, ratio):
    text = BASE.replace('fixed = "ring"', f'fixed = "{held}"').replace('input = "sun"', f'input = "{inp}"')
    text = text.replace('output = "carrier"', f'output = "{out}"')
    text = text.replace('inertia = "sun"', f'inertia = "{inp}"').replace('inertia = "carrier"', f'inertia = "{out}"')
    inertia = {"sun": 4.236761124239959e-4, "ring": 2.0e-2, "carrier": 4.815781250000001e-2}
    lines = "\n".join(f"{r} = {v!r}" for r, v in inertia.items() if r != held)
    text = text.replace("sun = 4.236761124239959e-4\ncarrier = 4.815781250000001e-2\n", lines + "\n")
    m = derive(write(tmp_path, text), dimensional=True)
    assert m.train.meshes[0].a is not None, "the first mesh, which sets the scales, turns at both ends"
    got = float(m.lagrange.ratio.subs(m.lagrange.catalogue.values))
    assert got == pytest.approx(ratio(29, 111), rel=1e-12)
    # the sun-planet lags change sign when the sun turns backwards relative to the carrier
    rs, rr = dict(m.train.planetaries[0].radii)["sun"], dict(m.train.planetaries[0].radii)["ring"]
    w = {held: 0.0, inp: 1.0}
    if "carrier" not in w:
        w["carrier"] = (rs * w["sun"] + rr * w["ring"]) / (rs + rr)
    elif "sun" not in w:
        w["sun"] = w["carrier"] - rr * (w["ring"] - w["carrier"]) / rs
    sense = 1 if w["sun"] - w["carrier"] > 0 else -1
    lags = dict(m.train.planetaries[0].phases)
    assert lags["sp2"] == Fraction(sense * 29 * 90, 360) % 1
    assert lags["rp2"] == Fraction(-sense * 111 * 90, 360) % 1


def test_a_support_stiffness_holds_the_ring_with_no_zero_eigenvalue(tmp_path):
    text = BASE.replace('fixed = "ring"', 'support = { member = "ring", K = 5.0e6, C = 0.0 }')
    text = text.replace("carrier = 4.815781250000001e-2\n", "carrier = 4.815781250000001e-2\nring = 2.0e-2\n")
    m = derive(write(tmp_path, text), dimensional=True)
    eq = m.second_order
    assert [c.symbol.name for c in eq.coordinates][-1] == "Theta_ring_support"
    assert len(eq.coordinates) == 6          # sun, ring, carrier and 4 planets: 7 bodies, one rigid rotation
    region = {}
    for law in m.equations.laws:
        region |= law.in_region("drive")
    F = sp.Matrix([sp.expand(substitute_laws(f, region)) for f in m.equations.rhs])
    subs = {p: m.params[p.name] for p in m.equations.params} | {e.symbol: 1.0 for e in m.equations.excitations}
    lam = la.eigvals(np.array(F.jacobian(sp.Matrix(m.equations.states)).subs(subs), dtype=float))
    assert np.min(np.abs(lam)) > 1e-6 * np.max(np.abs(lam)), "no zero eigenvalue"


def test_base_radii_must_share_one_base_pitch(tmp_path):
    text = BASE.replace("module = 2.5e-3\npressure_angle = 24.6",
                        "base_radius = { sun = 0.03296, ring = 0.12616, planet = 0.0470 }\ncarrier_radius = 0.0875")
    with pytest.raises(ModelFileError, match=r"planetary\[0\]\.base_radius: the sun, ring and planet must share one "
                                             r"base pitch"):
        load_train(write(tmp_path, text))


@pytest.mark.slow
def test_base_radii_and_carrier_radius_give_the_same_model(tmp_path):
    alpha = math.radians(24.6)
    r = {k: 0.5 * 2.5e-3 * z * math.cos(alpha) for k, z in (("sun", 29), ("ring", 111), ("planet", 41))}
    text = BASE.replace("module = 2.5e-3\npressure_angle = 24.6",
                        f"base_radius = {{ sun = {r['sun']!r}, ring = {r['ring']!r}, planet = {r['planet']!r} }}\n"
                        f"carrier_radius = {0.5 * 2.5e-3 * 70!r}")
    a, b = derive(write(tmp_path, text)), derive("planetary")
    assert a.state_names == b.state_names
    for name, value in b.params.items():
        assert a.params[name] == pytest.approx(value, rel=1e-14), name
