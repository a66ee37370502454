"""Each mesh's force is named once in the generated field, and the field is still the derived equations.

The split ``F_i = R_i + sum_j a_ij P_j`` is checked against the unsplit
expressions evaluated at random points, and the drivetrains' compiled fields
against their derived equations evaluated by sympy's lambdify
(:func:`tests.scenarios.numeric_rhs`, not the generated code), at random
states that fall in every region of their meshes.
"""

import numpy as np
import pytest
import sympy as sp

from gearsym.codegen.mesh_terms import name_mesh_terms

t = sp.Symbol("t", real=True)
x1, v1, x2, v2 = sp.symbols("x1 v1 x2 v2", real=True)
k, c, m, T, I = sp.symbols("k c m T I", real=True, positive=True)
kap1, kap2 = sp.symbols("kappa1 kappa2", real=True)
f1, g1, f2, g2 = sp.symbols("_f_a _g_a _f_b _g_b", real=True)
MESHES = [("a", (f1, g1)), ("b", (f2, g2))]
CONSTANTS = {k, c, m, T, I}


def two_meshes():
    """A three-body chain in relative coordinates: mesh ``a`` in both equations, ``b`` in the second only."""
    Pa = k * kap1 * f1 + c * g1 * (v1 - v2)
    Pb = (k + c) * kap2 * f2 + sp.sqrt(k / (1 + m)) * g2 * v2
    return [v1, T / m - Pa * (1 / m + 1 / I) + Pb / I, v2, Pa * (I + 1) / (m * I) - Pb * (1 + m) / (m * I)]


def values(rng):
    return {s: rng.uniform(0.3, 2.0) for s in (x1, v1, x2, v2, k, c, m, T, I, kap1, kap2, f1, g1, f2, g2)}


def same(a, b, rng):
    for _ in range(5):
        point = values(rng)
        assert float(a.xreplace(point)) == pytest.approx(float(b.xreplace(point)), rel=1e-13, abs=1e-13)


def test_each_mesh_is_named_once_and_the_split_is_the_field():
    fields = two_meshes()
    new, forces = name_mesh_terms(fields, MESHES, CONSTANTS, t)
    assert [s.name for s, _ in forces] == ["_force_a", "_force_b"]
    for s, force in forces:   # each force holds its own mesh's scalars only, and no other equation's terms
        own = set(dict(MESHES)[s.name[len("_force_"):]])
        assert force.free_symbols & {f1, g1, f2, g2} == own
    for field, split in zip(fields, new):
        assert not split.free_symbols & {f1, g1, f2, g2}   # the equations hold the forces, not the laws
        same(split.xreplace(dict(forces)), field, np.random.default_rng(3))


def test_a_mesh_that_does_not_split_stays_written_out():
    fields = two_meshes()
    fields[1] += k * f2**2          # mesh b enters nonlinearly in one equation: not c * P_b there
    fields[3] += c * f1 * g1 * v1   # and mesh a holds another product in the other
    new, forces = name_mesh_terms(fields, MESHES, CONSTANTS, t)
    assert forces == []
    for field, split in zip(fields, new):
        same(split, field, np.random.default_rng(4))
    fields = two_meshes()
    fields[1] += f1 * f2            # one product of two meshes' scalars: neither splits
    assert name_mesh_terms(fields, MESHES, CONSTANTS, t)[1] == []


def test_a_force_in_time_outside_the_excitations_is_not_named():
    fields = [v1, -(k * f1 + c * sp.cos(t) * g1 * v1) / m]
    new, forces = name_mesh_terms(fields, MESHES[:1], CONSTANTS, t)
    assert forces == [] and new == fields


def test_an_ode_model_has_no_mesh_and_is_unchanged():
    fields = [v1, -x1 - x1**3 + sp.cos(t)]
    new, forces = name_mesh_terms(fields, [], CONSTANTS, t)
    assert new == fields and forces == []


@pytest.mark.parametrize("name, named", [("idler_train", 1), pytest.param("planetary", 8, marks=pytest.mark.slow), ("back_to_back", 2)])
def test_the_drivetrains_generated_field_is_the_derived_equations(name, named, tmp_path, monkeypatch):
    from pathlib import Path

    from gearsym.build import load_system
    from gearsym.derive.pipeline import derive
    from tests.scenarios import numeric_rhs

    source = (Path(__file__).parents[2] / "generated" / name / "model.c").read_text()
    assert source.count("const double _force_") == named   # idler_train's m2 has sqrt coefficients cancel cannot match
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(tmp_path))
    system = load_system(name)
    reference = numeric_rhs(derive(name))
    rng = np.random.default_rng(17)
    sides = []
    for _ in range(24):
        t0, y = float(rng.uniform(0, 10)), rng.normal(scale=3.0, size=system.n_state)
        sides.append(np.sign(system.switching(t0, y)))
        np.testing.assert_allclose(system.rhs(t0, y), reference(t0, y, system.params), rtol=1e-11, atol=1e-11)
    sides = np.array(sides)
    assert (sides > 0).any(axis=0).all() and (sides < 0).any(axis=0).all()   # each surface seen from both sides
