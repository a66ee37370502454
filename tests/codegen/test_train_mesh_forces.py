"""The generated mesh force, DTE and contact state of every mesh of the multi-mesh trains, against the file's law.

The reference is written here from the model file alone (read with tomllib), not from gearsym's derivation:
random absolute angles and rates of every body give each mesh's displacement along its line of action (its
arms: ``ra theta_a - rb theta_b`` for a pair, the sun's, planet's and carrier's ``r_c cos(alpha)`` arms for a
planet mesh), its deflection ``delta = x - e(t)`` and the force law

    ``W = k kappa(t) f(delta) + c g(delta) delta'``

with the file's mean stiffness, stiffness harmonics at the mesh's own frequency and phase (a compound ratio, a
frequency ratio, an idler's half period, Parker & Lin's planet lags), error, damping, the damping gate of the
``mesh_damping`` option and the backlash dead zone of ``backlash_origin``. The dimensionless state and time the
compiled system is given are the physical ones over the scales computed here (the reference mesh's ``L``,
``omega_ref = sqrt(k / m_e)``); its force is compared over ``k L``, its DTE over ``L``, at random states that put
every mesh in each of its three contact regions many times, to 1e-12. The planetary's ring-planet meshes 2 to 4 are
not states of the model: their displacements come from the body angles here, so the test also checks the
generated code's dependent-coordinate relation.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import gearsym
from gearsym.models import resolve
from tests.scenarios import file_meshes, pair_file_meshes

CODE = {"drive": 1, "free": 0, "back": -1}


def _file(name: str) -> dict:
    return tomllib.loads(resolve(name).read_text(encoding="utf-8"))


def _check(system, data: dict, *, trials: int, seed: int):
    name = data["name"]
    meshes, rows, L, w_ref, k = file_meshes(data)
    bodies = sorted({n for m in meshes for n in m.arms})
    assert sorted(system.mesh_names) == sorted(m.name for m in meshes)
    order = [next(m for m in meshes if m.name == mesh) for mesh in system.mesh_names]
    names = system.state_names
    coordinates = names[0::2]
    rng = np.random.default_rng(seed)
    seen = {m.name: {"drive": 0, "free": 0, "back": 0} for m in meshes}
    radius = np.mean([abs(a) for m in meshes for a in m.arms.values()])
    for _ in range(trials):
        # every body turned at random: deflections of about two half-backlashes either way, rates of a few
        # hundredths of a m/s along the lines of action
        th = {n: rng.normal(scale=2.0 * meshes[0].b / radius) for n in bodies}
        thd = {n: rng.normal(scale=0.05 / radius) for n in bodies}
        t = rng.uniform(0.0, 2e-3)
        y = np.empty(len(names))
        for i, q in enumerate(coordinates):
            if q in rows:       # a mesh coordinate: its displacement over L, its rate over L omega_ref
                y[2 * i] = sum(a * th[n] for n, a in rows[q].items()) / L
                y[2 * i + 1] = sum(a * thd[n] for n, a in rows[q].items()) / (L * w_ref)
            else:               # a shaft twist: no part of any mesh force
                y[2 * i], y[2 * i + 1] = rng.normal(size=2)
        force, dte, contact = system.mesh_state(t * w_ref, y)
        for j, m in enumerate(order):
            W, d, region = m.force(th, thd, t)
            assert contact[j] == CODE[region], (name, m.name, region)
            assert force[j] == pytest.approx(W / (k * L), rel=1e-12, abs=1e-12), (name, m.name, region)
            assert dte[j] == pytest.approx(d / L, rel=1e-12, abs=1e-12), (name, m.name, region)
            seen[m.name][region] += 1
    for mesh, counts in seen.items():
        assert min(counts.values()) >= 10, (name, mesh, counts)


@pytest.mark.parametrize("name", ["two_stage", "idler_train", "planetary", "back_to_back"])
def test_every_mesh_force_and_dte_equal_the_file_law_in_every_region(name):
    _check(gearsym.load_system(name), _file(name), trials=150, seed=21)


@pytest.mark.slow
def test_the_damping_gate_of_contact_only_damping():
    # mesh_damping = contact: no damping force while the teeth are apart (the built-ins all damp always; this
    # compiles a model of its own, hence slow)
    data = _file("idler_train")
    data["options"]["mesh_damping"] = "contact"
    _check(gearsym.load_system("idler_train", options={"mesh_damping": "contact"}), data, trials=150, seed=5)


def test_the_reference_tells_a_wrong_phase_apart():
    # the idler's second mesh a half period out of phase (the file's phase pi) taken as in phase: told apart
    system = gearsym.load_system("idler_train")
    data = _file("idler_train")
    data["meshes"]["m2"]["stiffness"]["terms"][0]["phase"] = 0.0
    meshes, rows, L, w_ref, k = pair_file_meshes(data)
    th, thd, t = {"pinion": 1e-4, "idler": -2e-4, "gear": 3e-4}, {"pinion": 0.0, "idler": 0.0, "gear": 0.0}, 1.1e-4
    y = [sum(a * th[n] for n, a in rows[q].items()) / L if not q.endswith("_d") else 0.0
         for q in system.state_names]
    force = system.mesh_state(t * w_ref, y)[0]
    assert force[1] != pytest.approx(meshes[1].force(th, thd, t)[0] / (k * L), rel=1e-6)
