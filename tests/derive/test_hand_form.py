"""The derived neither-shaft equation equals the hand form of models.md section 4.

    x'' + c1 [2 zeta g (x' - e') + kappa f(x - e)] = c1 T,
    kappa = 1 + ka sin(omega tau),  e = ea cos(omega tau + phi_e)

checked at random states in every backlash region, for both damping gates,
both backlash origins and two time scales, with random parameter values.
"""

import math

import numpy as np
import pytest

from tests.scenarios import model, numeric_rhs

C1 = {"paper": 0.5, "mesh": 1.0}


def hand_backlash(d, eta, origin):
    if origin == "center":
        return d - eta if d > eta else (d + eta if d < -eta else 0.0)
    return d if d >= 0 else (d + 2 * eta if d <= -2 * eta else 0.0)


def region_deflections(rng, eta, origin, n):
    """``n`` deflections strictly inside each region, away from its edges."""
    lo, hi = (-eta, eta) if origin == "center" else (-2 * eta, 0.0)
    return {
        "drive": hi + rng.uniform(1e-3, 5.0, n),
        "free": rng.uniform(lo + 1e-3, hi - 1e-3, n),
        "back": lo - rng.uniform(1e-3, 5.0, n),
    }


@pytest.mark.parametrize("gate", ["always", "contact"])
@pytest.mark.parametrize("origin", ["contact", "center"])
@pytest.mark.parametrize("time_scale", ["paper", "mesh"])
def test_neither_shaft_matches_hand_form(gate, origin, time_scale):
    m = model("neither_shaft", options=(("mesh_damping", gate), ("backlash_origin", origin), ("time_scale", time_scale)))
    assert m.state_names == ("x_m", "x_m_d")
    rhs = numeric_rhs(m)
    rng = np.random.default_rng(7)
    c1 = C1[time_scale]
    for trial in range(5):
        p = {"omega": rng.uniform(0.3, 2.5), "zeta": rng.uniform(0.01, 0.3), "eta": rng.uniform(0.5, 8.0),
             "ka": rng.uniform(-0.3, 0.3), "ea": rng.uniform(0.0, 2.0), "phi_e": rng.uniform(-3, 3),
             "T": rng.uniform(0.2, 2.0)}
        for region, deltas in region_deflections(rng, p["eta"], origin, 8).items():
            for d in deltas:
                tau = rng.uniform(0, 20)
                e = p["ea"] * math.cos(p["omega"] * tau + p["phi_e"])
                de = -p["ea"] * p["omega"] * math.sin(p["omega"] * tau + p["phi_e"])
                kappa = 1 + p["ka"] * math.sin(p["omega"] * tau)
                x, xd = d + e, rng.normal(scale=2.0)
                g = 0.0 if (gate == "contact" and region == "free") else 1.0
                expected = c1 * (p["T"] - 2 * p["zeta"] * g * (xd - de) - kappa * hand_backlash(d, p["eta"], origin))
                got = rhs(tau, [x, xd], p)
                assert got[0] == pytest.approx(xd, rel=1e-13)
                assert got[1] == pytest.approx(expected, rel=1e-11, abs=1e-12), (region, d)


def test_hand_form_check_can_fail():
    """The comparison above notices a wrong damping gate."""
    m = model("neither_shaft", options=(("mesh_damping", "contact"),))
    rhs = numeric_rhs(m)
    p = {"omega": 1.0, "zeta": 0.1, "eta": 7.0, "ka": 0.1, "ea": 1.0, "phi_e": 0.3, "T": 1.0}
    e = math.cos(0.3)
    inside = rhs(0.0, [e - 1.0, 0.5], p)[1]  # delta = -1: separated
    with_damping_always = 0.5 * (1.0 - 2 * 0.1 * (0.5 + math.sin(0.3)))
    assert inside != pytest.approx(with_damping_always, rel=1e-6)
