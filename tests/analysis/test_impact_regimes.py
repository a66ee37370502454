"""Impact-regime labels, separations and back contacts of periodic orbits against scipy's solve_ivp with events.

The reference (tests/scenarios.py: scipy_contacts) integrates the one-mesh equations written there (Kahraman & Singh's SDOF pair in its DTE, the file's
comment; Aihara & Sakamoto's model A, ``x'' = c1 (T - kappa f(x - e) - 2 zeta (x' - e'))`` with c1 = 1/2) one
contact region at a time, each region's smooth field until a terminal event on a region boundary, and counts the
separations (drive contact lost) and the back contacts there. Orbits near a grazing are left out of the list.
"""

from __future__ import annotations

import numpy as np
import pytest

import gearsym
from gearsym.analysis.gear_quantities import orbit_quantities, regime_of, run_quantities
from gearsym.analysis.shooting import shoot
from gearsym.errors import NoMeshError
from tests.scenarios import scipy_contacts

CASES = [
    ("kahraman_sdof", {}, [0.3, 0.5, 0.7, 0.9, 1.1, 1.5, 2.0]),
    ("kahraman_sdof", {"Fm": 0.02, "F1": 0.05}, [0.4, 0.6, 2.0]),
    # a large alternating load: back contact once a period (docs/gear-quantities.md, the regime chart)
    ("kahraman_sdof", {"F1": 0.6}, [0.7, 0.8]),
    ("kahraman_sdof", {"ka1": 0.0, "ka2": 0.0, "ka3": 0.0, "F2": 0.0, "F3": 0.0, "F1": 0.6}, [0.6, 0.7]),
    ("neither_shaft", {}, [0.4, 0.6, 0.8, 1.55, 2.0]),
    ("neither_shaft", {"eta": 0.3}, [0.75, 1.0, 1.75]),
    ("neither_shaft", {"eta": 0.6, "ea": 2.0}, [0.5, 1.0, 1.5, 2.0]),
]
ORBITS = [(name, dict(extra, omega=w)) for name, extra, ws in CASES for w in ws]


@pytest.fixture(scope="module")
def systems():
    return {name: gearsym.load_system(name) for name in ("kahraman_sdof", "neither_shaft")}


def test_the_orbits_span_the_three_regimes_and_equal_scipy(systems):
    found, kinds = [], {}
    for name, params in ORBITS:
        system = systems[name].with_params(**params)
        orbit = shoot(system)
        assert orbit.converged, (name, params)
        mesh = orbit_quantities(system, orbit).meshes[0]
        separations, back, visited, _ = scipy_contacts(name, dict(system.params), orbit.state, 0.0, orbit.period)
        assert (mesh.separations, mesh.back_contacts) == (separations, back), (name, params)
        assert mesh.regime == regime_of(visited), (name, params)
        assert sum(mesh.fractions.values()) == pytest.approx(1.0, abs=1e-12)
        found.append(mesh.regime)
        kinds.setdefault(name, set()).add(mesh.regime)
    assert kinds["kahraman_sdof"] == kinds["neither_shaft"] == {"no-impact", "single-sided", "double-sided"}
    assert len(found) >= 20
    assert {r: found.count(r) >= 3 for r in ("no-impact", "single-sided", "double-sided")} == \
        {"no-impact": True, "single-sided": True, "double-sided": True}


def test_regime_of_reads_the_visited_states():
    assert regime_of({1}) == "no-impact"
    assert regime_of({1, 0}) == "single-sided"
    assert regime_of({0}) == "single-sided"
    assert regime_of({1, 0, -1}) == "double-sided"


def test_a_model_without_meshes_has_no_regime():
    system = gearsym.load_system("tests/data/ode/mathieu.toml")
    with pytest.raises(NoMeshError, match="mathieu has no meshes .* no impact regime"):
        run_quantities(system, [0.0, 0.0], 0.0, 1.0)


def test_a_long_run_counts_every_crossing():
    # more crossings than the first attempt logs (4 per period, 1100 periods): every one is still counted
    system = gearsym.load_system("kahraman_sdof")
    orbit = shoot(system)
    one = orbit_quantities(system, orbit).meshes[0]
    assert (one.separations, one.impacts) == (2, 2)
    many = run_quantities(system, orbit.state, 0.0, 1100 * orbit.period, steps=1100 * 32).meshes[0]
    assert (many.separations, many.impacts, many.back_contacts) == (2200, 2200, 0)
    assert many.fractions["separated"] == pytest.approx(one.fractions["separated"], abs=1e-3)
