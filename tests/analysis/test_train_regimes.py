"""The impact regime of every mesh of the planetary against scipy: Newton-Euler in the bodies' angles, from the file.

The reference is written here from the model file (tests/scenarios.py: file_meshes, the force law of each of the
eight meshes along its line of action): the sun, the carrier (with its planets' masses at the centre distance) and
the four planets as free bodies, each mesh force's torque ``-arm W`` on each body it touches, the sun's torque and
the carrier's Willis load. The orbit gearsym shot is mapped to body angles (the least-norm angles that give its
five coordinates: the rigid rotation carries no mesh force) and integrated over its period by scipy's DOP853, one
contact state of all eight meshes at a time, each segment ending at a terminal event on a boundary of one mesh's
region; the separations, back contacts and contact states visited per mesh give the regimes.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gearsym
from gearsym.analysis.gear_quantities import orbit_quantities, regime_of
from gearsym.analysis.shooting import shoot
from gearsym.models import resolve
from tests.scenarios import file_meshes, planetary_geometry

CODE = {"drive": 1, "free": 0, "back": -1}


def _planetary(omega: float, ring_amplitude: float):
    data = tomllib.loads(resolve("planetary").read_text(encoding="utf-8"))
    data["planetary"][0]["ring_mesh"]["stiffness"]["terms"][0]["amplitude"] = ring_amplitude
    _, _, L, w_ref, _ = file_meshes(data)
    data["operating"]["mesh_frequency"] = omega * w_ref        # omega is the mesh frequency over omega_ref
    meshes, rows, L, w_ref, _ = file_meshes(data)
    block = data["planetary"][0]
    (zs, zr, _), _, rc, _ = planetary_geometry(block)
    inertia = block["inertia"]
    bodies = ["sun", "carrier"] + [f"p{j}" for j in range(1, block["planets"] + 1)]
    J = np.array([inertia["sun"], inertia["carrier"] + block["planets"] * inertia["planet_mass"] * rc**2]
                 + [inertia["planet"]] * block["planets"])
    T = data["drive"]["torque"]
    external = np.zeros(len(bodies))
    external[0], external[1] = T, -(1 + zr / zs) * T            # ring fixed, sun in, carrier out
    arms = np.array([[m.arms.get(b, 0.0) for b in bodies] for m in meshes])
    return meshes, rows, bodies, J, external, arms, L, w_ref


def _scipy_regimes(meshes, bodies, J, external, arms, th0, thd0, t1):
    n = len(bodies)
    b = np.array([m.b for m in meshes])

    def field(regions):
        def f(t, z):
            th, thd = z[:n], z[n:]
            d, dd = arms @ th, arms @ thd
            W = np.empty(len(meshes))
            for j, m in enumerate(meshes):
                spring = {1: d[j] - b[j], 0: 0.0, -1: d[j] + b[j]}[regions[j]]   # backlash_origin = center
                gate = 0.0 if m.gate == "contact" and regions[j] == 0 else 1.0
                W[j] = m.k * m.kappa(t) * spring + m.c * gate * dd[j]
            return np.concatenate([thd, (external - arms.T @ W) / J])
        return f

    z = np.concatenate([th0, thd0])
    d0 = arms @ th0
    regions = [1 if d >= bj else (-1 if d <= -bj else 0) for d, bj in zip(d0, b)]
    visited = [{r} for r in regions]
    separations, back = [0] * len(meshes), [0] * len(meshes)
    t = 0.0
    for _ in range(10000):
        events, what = [], []
        for j in range(len(meshes)):
            for level, direction, to in {1: [(b[j], -1, 0)], 0: [(b[j], 1, 1), (-b[j], -1, -1)],
                                         -1: [(-b[j], 1, 0)]}[regions[j]]:
                def ev(tt, zz, j=j, level=level):
                    return float(arms[j] @ zz[:n] - level)
                ev.terminal, ev.direction = True, direction
                events.append(ev)
                what.append((j, to))
        sol = solve_ivp(field(tuple(regions)), (t, t1), z, method="DOP853", rtol=1e-11, atol=1e-14, events=events)
        hits = [(sol.t_events[k][0], k) for k in range(len(events)) if len(sol.t_events[k])]
        if not hits:
            return separations, back, visited, sol.y[:, -1]
        t, k = min(hits)
        z = sol.y_events[k][0]
        j, to = what[k]
        separations[j] += regions[j] == 1 and to == 0
        back[j] += to == -1
        regions[j] = to
        visited[j].add(to)
    raise AssertionError("more than 10000 crossings in one period")


@pytest.mark.parametrize("omega", [0.7, 0.88])
def test_every_planetary_mesh_regime_equals_scipy(omega):
    # the ring-mesh stiffness variation of docs/drivetrains.md (ka1_rp = -0.2): no impact at omega = 0.7, every mesh
    # separating once a period at 0.88 (docs/gear-quantities.md, the planetary's regime chart)
    system = gearsym.load_system("planetary").with_params(ka1_rp=-0.2, omega=omega)
    orbit = shoot(system)
    assert orbit.converged
    q = orbit_quantities(system, orbit)
    meshes, rows, bodies, J, external, arms, L, w_ref = _planetary(omega, -0.2)
    names = system.state_names[0::2]
    R = np.array([[rows[q_].get(b, 0.0) for b in bodies] for q_ in names])
    X, V = orbit.state[0::2] * L, orbit.state[1::2] * L * w_ref
    th0, thd0 = np.linalg.lstsq(R, X, rcond=None)[0], np.linalg.lstsq(R, V, rcond=None)[0]
    separations, back, visited, end = _scipy_regimes(meshes, bodies, J, external, arms, th0, thd0,
                                                     orbit.period / w_ref)
    # scipy's run comes back to the orbit's coordinates (the rigid rotation aside)
    assert np.allclose(R @ end[:len(bodies)], X, rtol=0, atol=1e-6 * np.abs(X).max())
    by_name = {m.name: j for j, m in enumerate(meshes)}
    for k, mesh in enumerate(system.mesh_names):
        j = by_name[mesh]
        assert q.meshes[k].regime == regime_of(visited[j]), mesh
        assert (q.meshes[k].separations, q.meshes[k].back_contacts) == (separations[j], back[j]), mesh
    assert set(q.regimes) == {"no-impact" if omega < 0.8 else "single-sided"}
    assert math.isfinite(q.meshes[0].dynamic_factor)
