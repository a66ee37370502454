"""Shared test scenarios: published parameter sets and numeric views of derived models.

Many tests use these. Values come from the source papers (via
``../shared/spec/models.md``), never from gearsym itself.
"""

from __future__ import annotations

import math
from fractions import Fraction
from collections.abc import Callable
import signal
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from gearsym import load_system

if TYPE_CHECKING:   # sympy and the derivation are imported when first used: collecting a test file is cheap
    from gearsym.derive.pipeline import DerivedModel

BUILTINS = ("neither_shaft", "one_shaft", "both_shafts", "micro_segment", "kahraman_sdof", "two_stage")
DRIVETRAINS = ("idler_train", "planetary", "back_to_back")
"""The built-in drivetrains of issue 20 (gears in several meshes, a planetary set, a closed loop)."""

# Aihara & Sakamoto (2022), section 4 of models.md.
AIHARA_NEITHER = {"zeta": 0.1, "eta": 7.0, "ka": 0.1, "ea": 1.0, "phi_e": math.pi / 2, "T": 1.0}
AIHARA_ONE = AIHARA_NEITHER | {"ks2": 0.1, "zeta_s2": 0.1, "I_L": 20.0, "mu": 0.5}
AIHARA_BOTH = AIHARA_ONE | {"ks1": 0.1, "zeta_s1": 0.1, "I_D": 20.0}
AIHARA_SETS = {"neither_shaft": AIHARA_NEITHER, "one_shaft": AIHARA_ONE, "both_shafts": AIHARA_BOTH}

# Kahraman-Singh SDOF, section 5.
KAHRAMAN = {"zeta": 0.05, "Fm": 0.1, "F1": 0.01, "F2": 0.004, "F3": 0.002,
            "ka1": -0.2, "ka2": -0.1, "ka3": -0.05, "omega": 0.5}

# Huang & Xiong (2016), Tables 1 and 2.
HUANG_TABLE2_KA = [-6.541e-1, -6.419e-1, -2.142e-1, -6.351e-2, -4.607e-2, 1.491e-2, 1.028e-2, 8.566e-3]
HUANG_TABLE2_KB = [-2.101e-4, -2.997e-4, -1.55e-4, -6.556e-05, -6.824e-05, 2.454e-06, 1.405e-05, -7.323e-07]
HUANG_KM = 8.622          # N/um per mm of face width
HUANG_DM_MM = -0.01078    # mm
HUANG = {"teeth": 45, "module": 2e-3, "face_mm": 20.0, "J": 9.988e-4, "b": 20e-6, "P": 200e3,
         "pressure_angle_deg": 20.0, "eps_geometric": 1.736}


@lru_cache(maxsize=None)
def model(name: str, dimensional: bool = False, options: tuple = ()) -> DerivedModel:
    """A derived built-in model, cached across tests (derivation is the slow part)."""
    from gearsym.derive.pipeline import derive

    return derive(name, options=dict(options) or None, dimensional=dimensional)


class Numeric:
    """Numeric views of a derived model by lambdify (tests only; the engine never does this).

    Excitations are evaluated on their own (profile coefficients once per
    parameter set) and passed to the right-hand side as values, which keeps
    the lambdified expressions small.
    """

    def __init__(self, m: DerivedModel):
        import sympy as sp

        eq = m.equations
        self.model = m
        self.constants = [e for e in eq.excitations if e.kind == "profile_coefficient"]
        self.timed = [e for e in eq.excitations if e.kind != "profile_coefficient"]
        csyms = [c.symbol for c in self.constants]
        self._const = sp.lambdify((eq.params,), [c.definition for c in self.constants], modules="numpy")
        self._timed = sp.lambdify((eq.time, eq.params, csyms), [e.definition for e in self.timed], modules="numpy")
        self._cache: dict = {}

    def _p(self, params):
        return [params[s.name] for s in self.model.equations.params]

    def excitations(self, t, params) -> dict[str, float]:
        p = self._p(params)
        consts = list(np.atleast_1d(self._const(p))) if self.constants else []
        values = self._timed(t, p, consts) if self.timed else []
        return {e.symbol.name: float(v) for e, v in zip(self.timed, values)}

    def _function(self, key, exprs):
        if key not in self._cache:
            eq = self.model.equations
            args = (eq.time, eq.states, eq.params, [e.symbol for e in self.timed])
            import sympy as sp

            self._cache[key] = sp.lambdify(args, exprs, modules="numpy")
        return self._cache[key]

    def rhs(self, region: tuple[str, ...] | None = None):
        eq = self.model.equations
        if region is None:
            exprs = self.model.rhs_piecewise
        else:
            exprs = next(r for r in self.model.regions if r.regions == region).rhs
        fn = self._function(("rhs", region), list(exprs))

        def call(t, y, params):
            ex = self.excitations(t, params)
            return np.array(fn(t, list(y), self._p(params), [ex[e.symbol.name] for e in self.timed]), dtype=float)

        return call

    def jacobian(self, region: tuple[str, ...]):
        system = next(r for r in self.model.regions if r.regions == region)
        fn = self._function(("jac", region), system.jacobian)

        def call(t, y, params):
            ex = self.excitations(t, params)
            return np.array(fn(t, list(y), self._p(params), [ex[e.symbol.name] for e in self.timed]), dtype=float)

        return call


_NUMERIC: dict[int, Numeric] = {}


def numeric(m: DerivedModel) -> Numeric:
    if id(m) not in _NUMERIC:
        _NUMERIC[id(m)] = Numeric(m)
    return _NUMERIC[id(m)]


def numeric_rhs(m: DerivedModel, region: tuple[str, ...] | None = None):
    """``F(t, y, params)`` of the derived equations, piecewise or in one region."""
    return numeric(m).rhs(region)


def numeric_jacobian(m: DerivedModel, region: tuple[str, ...]):
    """The derived region Jacobian as ``J(t, y, params)``."""
    return numeric(m).jacobian(region)


def excitation_values(m: DerivedModel, t: float, params: dict[str, float]) -> dict[str, float]:
    """Every time-dependent excitation's value at time ``t``."""
    return numeric(m).excitations(t, params)


# ---------------------------------------------------------------- independent references for hybrid systems
#
# Written with scipy alone (never the generated code): each field is numpy in
# the test, each switching function a plain callable, and the integration is
# scipy's DOP853 restarted at every event located by scipy itself.

def piecewise_flow(field, surfaces, y0, t0, t1, *, rtol=1e-12, atol=1e-12):
    """Integrate ``y' = field(t, y, sides)`` from ``(t0, y0)`` to ``t1``, switching sides at scipy-located events.

    ``surfaces`` are callables ``h_k(t, y)``; ``sides`` is a tuple of +1/-1,
    read from the start state. Returns ``(y(t1), events)`` with ``events`` a
    list of ``(time, surface, new side)``.
    """
    from scipy.integrate import solve_ivp

    y = np.array(y0, dtype=float)
    sides = [1 if h(t0, y) >= 0 else -1 for h in surfaces]
    t, events = float(t0), []
    while t < t1:
        evs = []
        for k, h in enumerate(surfaces):
            def ev(tt, yy, h=h):
                return h(tt, yy)
            ev.terminal = True
            ev.direction = -sides[k]   # the crossing away from the current side
            evs.append(ev)
        frozen = tuple(sides)
        sol = solve_ivp(lambda tt, yy: field(tt, yy, frozen), (t, t1), y, method="DOP853", rtol=rtol, atol=atol,
                        events=evs)
        if sol.status == 1:
            k = next(k for k, te in enumerate(sol.t_events) if len(te))
            t, y = float(sol.t_events[k][0]), sol.y_events[k][0].copy()
            sides[k] = -sides[k]
            events.append((t, k, sides[k]))
        else:
            t, y = t1, sol.y[:, -1].copy()
    return y, events


def fd_monodromy(period_map, y0, eps=1e-5):
    """Central finite-difference Jacobian of ``period_map`` at ``y0``."""
    y0 = np.asarray(y0, dtype=float)
    cols = []
    for j in range(len(y0)):
        e = np.zeros_like(y0)
        e[j] = eps
        cols.append((period_map(y0 + e) - period_map(y0 - e)) / (2 * eps))
    return np.array(cols).T


def reference_orbit(field, surfaces, T, guess):
    """The periodic orbit of period ``T`` and its multipliers, from the scipy reference alone."""
    from scipy.optimize import fsolve

    def P(y):
        return piecewise_flow(field, surfaces, y, 0.0, T)[0]

    y = fsolve(lambda y: P(y) - y, guess, xtol=1e-12)
    lam = np.linalg.eigvals(fd_monodromy(P, y))
    return y, lam[np.argsort(-np.abs(lam), kind="stable")]


def gate_reference(params, **changes):
    """``gate_oscillator`` (tests/data/ode) written again in numpy: ``(field, surfaces)`` at ``params`` (a model's
    ``params``, with ``changes``), for :func:`piecewise_flow` and :func:`reference_orbit`.

    x'' = -x - c [x > 0] x' + F cos(omega t); the one surface is h = x.
    """
    p = dict(params) | changes
    c, F, omega = p["c"], p["F"], p["omega"]
    return (lambda t, y, s: np.array([y[1], -y[0] - (c * y[1] if s[0] > 0 else 0.0) + F * np.cos(omega * t)]),
            [lambda t, y: y[0]])


def gate_flow(params, y0, t0, t1, **tolerances):
    """The gate oscillator at ``params`` from ``(t0, y0)`` to ``t1`` by scipy alone (:func:`piecewise_flow`):
    ``(y(t1), events)``."""
    return piecewise_flow(*gate_reference(params), y0, t0, t1, **tolerances)


def deadzone_field(zeta, b, Fm, F, omega):
    """``deadzone_oscillator``: x'' = Fm + F cos(omega t) - 2 zeta x' - dz(x), dz the centred dead zone."""
    def field(t, y, s):
        dz = y[0] - b if s[0] > 0 else (y[0] + b if s[1] < 0 else 0.0)
        return np.array([y[1], Fm + F * np.cos(omega * t) - 2 * zeta * y[1] - dz])
    return field


# --- surfaces across which the field's normal component jumps (the saltation's denominator is tested) ---------
#
# Each is a model text with its field and surfaces written again in numpy, for piecewise_flow. On a surface
# that depends on positions only, n.F- = n.F+ and a saltation matrix that divides by the wrong side's
# normal velocity still gives the right monodromy; on these it does not. Each case is forced hard enough that
# the motion crosses (never slides), and its orbit crosses its surface twice per period.

SALTATION_CASES: dict[str, tuple[str, Callable, list[Callable]]] = {}


def _saltation_case(name: str, text: str, field: Callable, surfaces: list[Callable]) -> None:
    SALTATION_CASES[name] = (text, field, surfaces)


def _params(text: str) -> dict[str, float]:
    import tomllib
    return {k: float(v) for k, v in tomllib.loads(text)["parameters"].items()}


_COULOMB_SLIP = """kind = "ode"
name = "coulomb_slip"
title = "Forced oscillator with Coulomb friction, forced hard enough never to stick"
states = ["x", "v"]
period = "2*pi/omega"

[parameters]
zeta = 0.05
mu = 0.2
F = 1.5
omega = 1.3

[equations]
x = "v"
v = "-x - 2*zeta*v - mu*sign(v) + F*cos(omega*t)"

[switching]
h_v = "v"
"""
_p = _params(_COULOMB_SLIP)
_saltation_case("coulomb_slip", _COULOMB_SLIP,   # a velocity surface: n.F jumps by 2 mu
                lambda t, y, s, p=_p: np.array([y[1], -y[0] - 2 * p["zeta"] * y[1] - p["mu"] * s[0]
                                                + p["F"] * np.cos(p["omega"] * t)]),
                [lambda t, y: y[1]])

_MOVING_STOP = """kind = "ode"
name = "moving_stop"
title = "Forced oscillator against a damped stop that moves harmonically"
states = ["x", "v"]
period = "2*pi/omega"

[parameters]
zeta = 0.05
k = 4.0
cs = 0.5
a = 0.3
b = 0.5
F = 0.6
omega = 1.2

[equations]
x = "v"
v = "-x - 2*zeta*v - step(x - a*cos(omega*t) - b)*(k*(x - a*cos(omega*t) - b) + cs*(v + a*omega*sin(omega*t))) + F*cos(omega*t)"

[switching]
h_stop = "x - a*cos(omega*t) - b"
"""
_p = _params(_MOVING_STOP)


def _moving_stop_field(t, y, s, p=_p):
    gap = y[0] - p["a"] * np.cos(p["omega"] * t) - p["b"]
    rate = y[1] + p["a"] * p["omega"] * np.sin(p["omega"] * t)
    stop = p["k"] * gap + p["cs"] * rate if s[0] > 0 else 0.0
    return np.array([y[1], -y[0] - 2 * p["zeta"] * y[1] - stop + p["F"] * np.cos(p["omega"] * t)])


_saltation_case("moving_stop", _MOVING_STOP, _moving_stop_field,   # dh/dt != 0 enters the denominator
                [lambda t, y, p=_p: y[0] - p["a"] * np.cos(p["omega"] * t) - p["b"]])

_RELAY = """kind = "ode"
name = "relay"
title = "A forced first-order system under relay feedback"
states = ["x", "z"]
period = "2*pi/omega"

[parameters]
a = 0.1
b = 0.2
g = 0.3
F = 2.0
omega = 1.0

[equations]
x = "-a*x + z - g*sign(x) + F*cos(omega*t)"
z = "-b*z - x"

[switching]
h_x = "x"
"""
_p = _params(_RELAY)
_saltation_case("relay", _RELAY,   # first order: the relay's jump is in the normal component itself
                lambda t, y, s, p=_p: np.array([-p["a"] * y[0] + y[1] - p["g"] * s[0] + p["F"] * np.cos(p["omega"] * t),
                                                -p["b"] * y[1] - y[0]]),
                [lambda t, y: y[0]])

_OBLIQUE_STOP = """kind = "ode"
name = "oblique_stop"
title = "Forced oscillator with a damped stop on the combination x + c v"
states = ["x", "v"]
period = "2*pi/omega"

[parameters]
zeta = 0.05
k = 3.0
cs = 0.5
c = 0.4
d = 0.4
F = 0.5
omega = 1.1

[equations]
x = "v"
v = "-x - 2*zeta*v - step(x + c*v - d)*(k*(x + c*v - d) + cs*v) + F*cos(omega*t)"

[switching]
h_s = "x + c*v - d"
"""
_p = _params(_OBLIQUE_STOP)


def _oblique_stop_field(t, y, s, p=_p):
    stop = p["k"] * (y[0] + p["c"] * y[1] - p["d"]) + p["cs"] * y[1] if s[0] > 0 else 0.0
    return np.array([y[1], -y[0] - 2 * p["zeta"] * y[1] - stop + p["F"] * np.cos(p["omega"] * t)])


_saltation_case("oblique_stop", _OBLIQUE_STOP, _oblique_stop_field,   # a normal (1, c) on two states
                [lambda t, y, p=_p: y[0] + p["c"] * y[1] - p["d"]])
del _p


# --- compiled systems shared by the chaos-tool tests (derivation and compilation are the slow part) ---

ODE = Path(__file__).parent / "data" / "ode"


@lru_cache(maxsize=None)
def ode(name: str):
    """A compiled ``tests/data/ode/<name>.toml`` model (C backend)."""
    return load_system(ODE / f"{name}.toml", backend="c")


@lru_cache(maxsize=None)
def gear(name: str, options: tuple = ()):
    """A compiled built-in gear model with convention ``options`` (C backend)."""
    return load_system(name, options=dict(options) or None, backend="c")


# A parameter plane small and cheap enough for the tests of its table (3 x 2 points, under a second).
TINY_MAP = ["map", "kahraman_sdof", "--x", "omega", "0.8", "1.2", "3", "--y", "zeta", "0.05", "0.1", "2",
            "--transient", "20", "--record", "8", "--max-period", "4", "--steps", "64"]


def _ctrl_c_as_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


INTERRUPTIBLE = {"preexec_fn": _ctrl_c_as_default}
"""``subprocess.Popen`` keywords for a child that a test interrupts with SIGINT: a shell without job control
starts background jobs with SIGINT ignored, the child inherits that, and Python then keeps it ignored (no
KeyboardInterrupt ever comes). The child starts with the default action, so Python installs its handler."""


def count_points(patch, calls: list[int], *, after: int | None = None, fail: bool = False) -> None:
    """Count (in ``calls``) the points a map computes, through its one-point task and its block task (lanes) alike,
    the blocks made of one lane each (so that a stop falls between any two points); with ``after``, stop as by
    Ctrl-C once that many are done; with ``fail``, fail the test if any is computed."""
    from gearsym.analysis import plane

    real_point, real_points = plane._point, plane._points

    def allowed(items):
        if fail:
            import pytest

            pytest.fail("a point was computed")
        if after is not None and len(calls) >= after:
            raise KeyboardInterrupt
        calls.extend(item[0] for item in items)
        return items

    patch.setattr(plane, "task_blocks", lambda items, workers: [(item,) for item in items])
    patch.setattr(plane, "_point", lambda shared, item: real_point(shared, allowed([item])[0]))
    patch.setattr(plane, "_points", lambda shared, block: real_points(shared, allowed(block)))


def interrupted_map(monkeypatch, argv, *, after: int) -> int:
    """``gearsym`` ``argv`` (a map) stopped as by Ctrl-C once ``after`` points are done; its exit code.

    The partial table it leaves is the one a real run leaves (its own writer,
    its own digests), not a copy made by the test.
    """
    from gearsym.cli.main import main

    with monkeypatch.context() as patch:
        count_points(patch, [], after=after)
        return main(list(argv))


@contextmanager
def time_limit(seconds: int):
    """Fail (``TimeoutError``) instead of hanging when the block runs longer than ``seconds`` (SIGALRM)."""
    def expire(signum, frame):
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def chain_text(n: int, *, forced: bool = True, amplitude: float = 0.1) -> str:
    """A model file: ``n`` inertias in a row, one mesh (g1, g2) and a shaft between every other neighbour.

    The drive ``D`` turns the pinion ``g1`` through a shaft, and shafts run on
    from the gear ``g2`` to the load ``L``. ``forced`` gives the mesh one
    stiffness harmonic of ``amplitude``; without it the train is autonomous.
    """
    names = ["D", "g1", "g2"] + [f"c{k}" for k in range(1, n - 3)] + ["L"]
    out = [f'name = "chain{n}"']
    for name in names:
        out += [f"[inertias.{name}]", "J = 1.0e-3"]
    for k, (a, b) in enumerate([("D", "g1")] + list(zip(names[2:-1], names[3:]))):
        out += [f"[shafts.s{k}]", f'a = "{a}"', f'b = "{b}"', "K = 2.5e4", "C = 0.5"]
    out += ["[meshes.m]", 'a = "g1"', 'b = "g2"', "ra = 0.05", "rb = 0.05", "damping = 600.0", "backlash = 7.0e-5",
            "[meshes.m.stiffness]", 'form = "harmonic"', "mean = 1.0e8"]
    if forced:
        out += [f'terms = [{{ order = 1, kind = "sin", amplitude = {amplitude!r} }}]']
    out += ["[drive]", 'inertia = "D"', "torque = 50.0", "[load]", 'inertia = "L"',
            "[operating]", "mesh_frequency = 3.0e4"]
    return "\n".join(out) + "\n"


# --- small models of the Lyapunov tests, whose exponents are known in closed form ---------------------------

HOPF_FAST = """kind = "ode"
name = "hopf_fast"
title = "A stable limit cycle r = 1 (Hopf normal form) beside a fast decay z' = -mu z"
states = ["x", "y", "z"]

[parameters]
omega = 1.0
mu = 30.0

[equations]
x = "x - omega*y - x*(x**2 + y**2)"
y = "omega*x + y - y*(x**2 + y**2)"
z = "-mu*z"
"""
"""On the cycle the exponents are 0 (along the flow), -2 (d/dr of r (1 - r^2) at r = 1) and -mu: the logs of
one interval of length d spread by mu d, and the exponents sum to the divergence on the cycle, -2 - mu."""

STOP_OSCILLATOR = """kind = "ode"
name = "stop_oscillator"
title = "A damped oscillator pushed by a constant force f against a one-sided stop at x = b"
states = ["x", "v"]

[parameters]
zeta = 0.1
k = 3.0
b = 0.3
f = 0.2

[equations]
x = "v"
v = "f - 2*zeta*v - x - k*step(x - b)*(x - b)"

[switching]
h_stop = "x - b"
"""
"""Autonomous, with a switching surface: for f < b the equilibrium (f, 0) lies off the stop, with the Jacobian
[[0, 1], [-1, -2 zeta]]; for b = f it lies on the surface, where the stop's side has [[0, 1], [-1 - k, -2 zeta]]."""


def text_model(text: str, folder: Path):
    """The model file ``text`` written into ``folder`` and compiled (C backend)."""
    path = folder / "model.toml"
    path.write_text(text)
    return load_system(path, backend="c")


# ---------------------------------------------------------------- Newton-Euler reference for gear trains
#
# Written from the free-body diagrams alone, never from gearsym's derivation: each body's angular
# acceleration is the sum of the torques on it over its inertia; a mesh force acts along the line of
# action at the base circles, a shaft twists between its ends, and a planet's pin carries the mesh
# forces' tangential components to the carrier. The test builds the bodies and elements from the raw
# model file (its own geometry, phasing and load ratios) and maps the absolute accelerations onto the
# coordinates the derivation chose.

def backlash_value(d: float, b: float, origin: str) -> float:
    """The backlash function f(delta) with half-backlash ``b`` (models.md 1.3)."""
    if origin == "center":
        return d - b if d > b else (d + b if d < -b else 0.0)
    return d if d >= 0 else (d + 2 * b if d <= -2 * b else 0.0)


def contact_region(d: float, b: float, origin: str) -> str:
    lo, hi = (-b, b) if origin == "center" else (-2 * b, 0.0)
    return "drive" if d >= hi else ("back" if d <= lo else "free")


class NEMesh:
    """A mesh: deflection ``sum coefficient*theta - e(t)``, force ``k(t) f(delta) + c g(delta) delta'``.

    ``torque_arms`` give, for each body, the moment arm of the mesh force on it (a torque
    ``-arm*F``): for a pair ``{a: ra, b: -rb}``, for a planet mesh the sun's (or ring's) base
    radius, the planet's, and the carrier's ``r_c cos(alpha)`` taken from the pressure angle.
    """

    def __init__(self, name, row, arms, k, c, b, origin, gate, stiffness=None, error=None):
        self.name, self.row, self.arms = name, row, arms
        self.k, self.c, self.b, self.origin, self.gate = k, c, b, origin, gate
        self.stiffness = stiffness or (lambda t: 1.0)
        self.error = error or (lambda t: (0.0, 0.0))

    def deflection(self, th, thd, t):
        e, de = self.error(t)
        return (sum(c * th[n] for n, c in self.row.items()) - e,
                sum(c * thd[n] for n, c in self.row.items()) - de)

    def torques(self, th, thd, t):
        d, dd = self.deflection(th, thd, t)
        gate = 0.0 if (self.gate == "contact" and contact_region(d, self.b, self.origin) == "free") else 1.0
        force = self.k * self.stiffness(t) * backlash_value(d, self.b, self.origin) + self.c * gate * dd
        return {n: -arm * force for n, arm in self.arms.items()}


class NEShaft:
    """A shaft (or, with ``b=None``, a support to the ground) with spring K, damper C and a preload twist."""

    def __init__(self, name, a, b, K, C, preload=0.0):
        self.name, self.a, self.b, self.K, self.C, self.preload = name, a, b, K, C, preload

    def torques(self, th, thd, t):
        twist = th[self.a] - (th[self.b] if self.b else 0.0) - self.preload
        rate = thd[self.a] - (thd[self.b] if self.b else 0.0)
        tau = self.K * twist + self.C * rate
        return {self.a: -tau} | ({self.b: tau} if self.b else {})


class NewtonEuler:
    """Accelerations of every body from the torques on it, mapped onto a derived model's coordinates.

    ``inertia[name]`` is each body's inertia (a carrier's with its planets' masses added by the test),
    ``external(t)`` the drive and load torques, ``rows[coordinate]`` each model coordinate as
    ``{body: coefficient}``.
    """

    def __init__(self, inertia, elements, external, rows):
        self.inertia, self.elements, self.external, self.rows = inertia, elements, external, rows

    def accelerations(self, th, thd, t):
        total = {n: 0.0 for n in self.inertia}
        for el in self.elements:
            for n, tau in el.torques(th, thd, t).items():
                total[n] += tau
        for n, tau in self.external(t).items():
            total[n] += tau
        return {n: total[n] / self.inertia[n] for n in self.inertia}

    def coordinate_accelerations(self, names, th, thd, t):
        """``(q'', scale)``: each coordinate's acceleration and the sum of magnitudes that formed it."""
        acc = self.accelerations(th, thd, t)
        out, scale = [], []
        for q in names:
            parts = [c * acc[n] for n, c in self.rows[q].items()]
            out.append(sum(parts))
            scale.append(sum(abs(p) for p in parts))
        return np.array(out), np.array(scale)

    def state(self, names, th, thd):
        """The model's state ``[q, q', ...]`` of the absolute angles and rates."""
        out = []
        for q in names:
            out += [sum(c * th[n] for n, c in self.rows[q].items()), sum(c * thd[n] for n, c in self.rows[q].items())]
        return np.array(out)


def shaft_row(model: DerivedModel, shaft: str) -> dict[str, float]:
    """A shaft coordinate's orientation as the derivation states it: ``theta_up - theta_down`` (or a support's ``theta_a``)."""
    text = next(c.text for c in model.second_order.coordinates + model.second_order.dependent
                if c.element == shaft and c.kind == "shaft")
    parts = text.split(":", 1)[1].replace("theta_", "").split(" - ")
    return {parts[0].strip(): 1.0} if len(parts) == 1 else {parts[0].strip(): 1.0, parts[1].strip(): -1.0}


def newton_euler_check(model: DerivedModel, ne: NewtonEuler, sample, *, trials: int, rng, rel: float = 1e-12):
    """Compare the derived accelerations with Newton-Euler at ``trials`` random states; the regions met per mesh.

    ``sample(rng)`` returns ``(theta, theta_dot, t)`` for every body. Returns ``{mesh: set of regions}``.
    """
    eq = model.second_order
    names = [c.symbol.name for c in eq.coordinates]
    rhs = numeric_rhs(model)
    params = model.params
    seen: dict[str, set] = {}
    meshes = [el for el in ne.elements if isinstance(el, NEMesh)]
    for _ in range(trials):
        th, thd, t = sample(rng)
        y = ne.state(names, th, thd)
        expected, scale = ne.coordinate_accelerations(names, th, thd, t)
        got = rhs(t, y, params)
        np.testing.assert_allclose(got[0::2], y[1::2], rtol=1e-14, atol=0)
        err = np.abs(got[1::2] - expected)
        assert np.all(err <= rel * scale), (err / scale, names)
        for m in meshes:
            d, _ = m.deflection(th, thd, t)
            seen.setdefault(m.name, set()).add(contact_region(d, m.b, m.origin))
    return seen


def _value(x):
    return x["value"] if isinstance(x, dict) else x


def pair_radii(mesh: dict) -> tuple[float, float]:
    """A file mesh's base radii, given or from its geometry: ``m z cos(alpha)/2``."""
    if "ra" in mesh:
        return _value(mesh["ra"]), _value(mesh["rb"])
    g = mesh["geometry"]
    alpha = math.radians(g["pressure_angle"])
    return (0.5 * g["module"] * mesh["teeth_a"] * math.cos(alpha), 0.5 * g["module"] * mesh["teeth_b"] * math.cos(alpha))


def tree_speeds(data: dict, drive: str) -> dict[str, float]:
    """Each body's speed when the drive turns at 1, walking shafts (same speed) and meshes (ra u_a = rb u_b)."""
    links = [(s["a"], s["b"], 1.0) for s in data.get("shafts", {}).values() if "b" in s]
    for m in data.get("meshes", {}).values():
        ra, rb = pair_radii(m)
        links.append((m["a"], m["b"], ra / rb))
    speeds, frontier = {drive: 1.0}, [drive]
    while frontier:
        here = frontier.pop()
        for a, b, ratio in links:
            if a == here and b not in speeds:
                speeds[b] = speeds[a] * ratio
                frontier.append(b)
            elif b == here and a not in speeds:
                speeds[a] = speeds[b] / ratio
                frontier.append(a)
    return speeds


def harmonic_series(terms, omega):
    """``1 + sum amp cos(order omega t + phase)`` (or sin) of a file's stiffness terms."""
    parsed = [(t["order"], t.get("kind", "cos"), _value(t["amplitude"]), _value(t.get("phase", 0.0))) for t in terms]

    def k(t):
        return 1.0 + sum(a * (math.cos(r * omega * t + p) if kind == "cos" else math.sin(r * omega * t + p))
                         for r, kind, a, p in parsed)
    return k


def error_series(error, omega):
    """``(e(t), e'(t))`` of a file's error terms ``e_r cos(r omega_e t + phi_r)``."""
    we = omega * (_value(error.get("ratio", 1.0)) if error.get("frequency") == "ratio" else 1.0)
    parsed = [(t["order"], _value(t["amplitude"]), _value(t.get("phase", 0.0))) for t in error.get("terms", [])]

    def e(t):
        return (sum(a * math.cos(r * we * t + p) for r, a, p in parsed),
                -sum(a * r * we * math.sin(r * we * t + p) for r, a, p in parsed))
    return e


def pair_train_newton_euler(data: dict, model: DerivedModel) -> NewtonEuler:
    """The Newton-Euler reference of a train of shafts and pair meshes written in a model file ``data``."""
    opts = data.get("options", {})
    origin, gate = opts.get("backlash_origin", "center"), opts.get("mesh_damping", "always")
    drive = data["drive"]["inertia"]
    speeds = tree_speeds(data, drive)
    omega_m = _value(data["operating"]["mesh_frequency"])
    first = model.train.meshes[0].name      # the reference mesh: its frequency is omega_m
    ref = data["meshes"][first]
    f_ref = ref["teeth_a"] * abs(speeds[ref["a"]]) if "teeth_a" in ref else None
    elements = []
    rows = {}
    for name, m in data["meshes"].items():
        ra, rb = pair_radii(m)
        if name == first:
            w = omega_m
        elif "frequency_ratio" in m:
            w = omega_m * _value(m["frequency_ratio"])
        else:
            w = omega_m * m["teeth_a"] * abs(speeds[m["a"]]) / f_ref
        st = m["stiffness"]
        row = {m["a"]: ra, m["b"]: -rb}
        elements.append(NEMesh(name, row, row, _value(st["mean"]), _value(m["damping"]), _value(m["backlash"]),
                               origin, m.get("damping_gate", gate), harmonic_series(st.get("terms", []), w),
                               error_series(m["error"], w) if "error" in m else None))
        rows[f"x_{name}"] = row
    for name, s in data.get("shafts", {}).items():
        elements.append(NEShaft(name, s["a"], s.get("b"), _value(s["K"]), _value(s["C"]), _value(s.get("preload", 0.0))))
        rows[f"Theta_{name}"] = shaft_row(model, name)
    mean = _value(data["drive"].get("torque", 0.0))
    fluct = data["drive"].get("fluctuation")
    load = data.get("load", {})
    shares = {k: _value(v) for k, v in load.get("shares", {}).items()} or ({load["inertia"]: 1.0} if load else {})

    def external(t):
        torque = mean
        if fluct:
            wp = _value(fluct["ratio"]) * omega_m
            torque += sum(_value(x["amplitude"]) * math.cos(x["order"] * wp * t + _value(x.get("phase", 0.0)))
                          for x in fluct["terms"])
        out = {drive: torque}
        for ld, share in shares.items():
            out[ld] = out.get(ld, 0.0) - share * mean / speeds[ld]      # power balance: T_L omega_L = s T_D omega_D
        return out

    inertia = {n: _value(e["J"]) for n, e in data["inertias"].items()}
    return NewtonEuler(inertia, elements, external, rows)


def planetary_geometry(block):
    """A planetary block's teeth, base radii, the planets' centre distance and the pressure angle."""
    zs, zr, zp = block["teeth"]["sun"], block["teeth"]["ring"], block["teeth"]["planet"]
    m, alpha = block["module"], math.radians(block["pressure_angle"])
    r = {"sun": 0.5 * m * zs * math.cos(alpha), "ring": 0.5 * m * zr * math.cos(alpha),
         "planet": 0.5 * m * zp * math.cos(alpha)}
    rc = 0.5 * m * (zs + zp)        # the planets' centre distance, at the generating pressure angle
    return (zs, zr, zp), r, rc, alpha


def parker_lin_lags(block):
    """Parker & Lin (2004): gamma_sn = frac(Z_s psi_n/2pi), gamma_rn = frac(gamma_rs - Z_r psi_n/2pi)."""
    (zs, zr, _), _, _, _ = planetary_geometry(block)
    n = block["planets"]
    psi = [Fraction(360 * j, n) for j in range(n)]
    gamma_rs = Fraction(str(block.get("ring_phase", 0.0)))
    return ([(zs * p / 360) % 1 for p in psi], [(gamma_rs - zr * p / 360) % 1 for p in psi])


def one_mesh_law(name: str, p: dict):
    """(field of a region, surfaces (drive, back)) of a one-mesh model's equations, written here: Kahraman & Singh's
    SDOF pair in its DTE (the file's comment), Aihara & Sakamoto's model A (``x'' = c1 (T - kappa f(x - e) - 2 zeta
    (x' - e'))``, c1 = 1/2)."""
    w = p["omega"]
    if name == "kahraman_sdof":
        def kappa(t):
            return 1 + p["ka1"] * math.cos(w * t) + p["ka2"] * math.cos(2 * w * t) + p["ka3"] * math.cos(3 * w * t)

        def forcing(t):
            return sum(p[f"F{j}"] * (j * w) ** 2 * math.cos(j * w * t + p[f"phi_e{j}"]) for j in (1, 2, 3))

        def field(region):
            def f(t, y):
                u, v = y
                spring = {1: u - 1, 0: 0.0, -1: u + 1}[region]
                return [v, p["Fm"] + forcing(t) - kappa(t) * spring - 2 * p["zeta"] * v]
            return f

        return field, (lambda t, y: y[0] - 1, lambda t, y: y[0] + 1)

    def e(t):
        return p["ea"] * math.cos(w * t + p["phi_e"])

    def de(t):
        return -p["ea"] * w * math.sin(w * t + p["phi_e"])

    def field(region):
        def f(t, y):
            x, v = y
            d = x - e(t)
            spring = {1: d, 0: 0.0, -1: d + 2 * p["eta"]}[region]
            return [v, 0.5 * (p["T"] - (1 + p["ka"] * math.sin(w * t)) * spring - 2 * p["zeta"] * (v - de(t)))]
        return f

    return field, (lambda t, y: y[0] - e(t), lambda t, y: y[0] - e(t) + 2 * p["eta"])


def scipy_contacts(name: str, p: dict, y0, t0: float, t1: float, *, max_events: int = 100000):
    """``(separations, back contacts, contact states visited, end state)`` of the one-mesh model ``name``
    (``kahraman_sdof`` or ``neither_shaft``) at parameters ``p`` from ``(t0, y0)`` to ``t1``: scipy's DOP853, one
    contact region at a time, each region's field until a terminal event on one of its boundaries."""
    from scipy.integrate import solve_ivp

    field, (h_drive, h_back) = one_mesh_law(name, p)
    y = np.array(y0, dtype=float)
    t, T = float(t0), float(t1)
    region = 1 if h_drive(t, y) >= 0 else (-1 if h_back(t, y) < 0 else 0)
    separations = back = 0
    visited = {region}
    for _ in range(max_events):
        events = []
        if region == 1:
            events.append(("separation", h_drive, -1))
        elif region == 0:
            events += [("drive", h_drive, 1), ("back", h_back, -1)]
        else:
            events.append(("leave back", h_back, 1))
        fns = []
        for _, h, direction in events:
            def fn(tt, yy, h=h):
                return h(tt, yy)
            fn.terminal, fn.direction = True, direction
            fns.append(fn)
        sol = solve_ivp(field(region), (t, T), y, method="DOP853", rtol=1e-11, atol=1e-12, events=fns)
        hit = [(sol.t_events[k][0], k) for k in range(len(fns)) if len(sol.t_events[k])]
        if not hit:
            y = sol.y[:, -1]
            break
        t, k = min(hit)
        y = sol.y_events[k][0]
        kind = events[k][0]
        if kind == "separation":
            separations, region = separations + 1, 0
        elif kind == "drive":
            region = 1
        elif kind == "back":
            back, region = back + 1, -1
        else:
            region = 0
        visited.add(region)
    return separations, back, visited, y


class FileMesh:
    """One mesh of the reference: arms (body -> coefficient), mean stiffness, damping, half-backlash, the
    stiffness shape ``kappa(t)`` and the error ``(e(t), e'(t))``."""

    def __init__(self, name, arms, k, c, b, origin, gate, kappa, error=None):
        self.name, self.arms, self.k, self.c, self.b = name, arms, k, c, b
        self.origin, self.gate, self.kappa = origin, gate, kappa
        self.error = error or (lambda t: (0.0, 0.0))

    def deflection(self, th, thd, t):
        e, de = self.error(t)
        return (sum(a * th[n] for n, a in self.arms.items()) - e, sum(a * thd[n] for n, a in self.arms.items()) - de)

    def force(self, th, thd, t):
        d, dd = self.deflection(th, thd, t)
        region = contact_region(d, self.b, self.origin)
        gate = 0.0 if self.gate == "contact" and region == "free" else 1.0
        return self.k * self.kappa(t) * backlash_value(d, self.b, self.origin) + self.c * gate * dd, d, region


def pair_file_meshes(data: dict):
    """(meshes, coordinate rows, L, omega_ref, k_ref) of a train of pair meshes, from its file."""
    opts = data.get("options", {})
    origin, gate = opts.get("backlash_origin", "center"), opts.get("mesh_damping", "always")
    speeds = tree_speeds(data, data["drive"]["inertia"])
    w_m = _value(data["operating"]["mesh_frequency"])
    names = list(data["meshes"])
    ref = data["meshes"][names[0]]               # the file's first mesh is the reference (its frequency is w_m)
    meshes, rows = [], {}
    for name, m in data["meshes"].items():
        ra, rb = pair_radii(m)
        if name == names[0]:
            w = w_m
        elif "frequency_ratio" in m:
            w = w_m * _value(m["frequency_ratio"])
        else:                                    # teeth times speed: the meshing frequency of the gears' speeds
            w = w_m * m["teeth_a"] * abs(speeds[m["a"]]) / (ref["teeth_a"] * abs(speeds[ref["a"]]))
        arms = {m["a"]: ra, m["b"]: -rb}
        st = m["stiffness"]
        meshes.append(FileMesh(name, arms, _value(st["mean"]), _value(m["damping"]), _value(m["backlash"]), origin,
                           m.get("damping_gate", gate), harmonic_series(st.get("terms", []), w),
                           error_series(m["error"], w) if "error" in m else None))
        rows[f"x_{name}"] = arms
    ra, rb = pair_radii(ref)
    Ja, Jb = _value(data["inertias"][ref["a"]]["J"]), _value(data["inertias"][ref["b"]]["J"])
    k = _value(ref["stiffness"]["mean"])
    m_e = Ja * Jb / (Ja * rb**2 + Jb * ra**2)
    L = {"half_backlash": _value(ref["backlash"]),
         "static_deflection": _value(data["drive"]["torque"]) / (k * ra)}[opts["length_scale"]]
    return meshes, rows, L, math.sqrt(k / m_e), k


def planetary_file_meshes(data: dict):
    """(meshes, coordinate rows, L, omega_ref, k_ref) of the planetary file (ring fixed, sun in, carrier out)."""
    block = data["planetary"][0]
    _, r, rc, alpha = planetary_geometry(block)
    n = block["planets"]
    w_m = data["operating"]["mesh_frequency"]
    origin = data["options"].get("backlash_origin", "center")
    gate = data["options"].get("mesh_damping", "always")
    lag_s, lag_r = parker_lin_lags(block)
    meshes, rows = [], {}
    for kind, lags, tmpl in (("sp", lag_s, block["sun_mesh"]), ("rp", lag_r, block["ring_mesh"])):
        st = tmpl["stiffness"]
        for j in range(1, n + 1):
            planet = f"p{j}"
            arms = ({"sun": r["sun"], planet: r["planet"], "carrier": -rc * math.cos(alpha)} if kind == "sp"
                    else {planet: -r["planet"], "carrier": -rc * math.cos(alpha)})
            lag = 2 * math.pi * float(lags[j - 1])

            def kappa(t, lag=lag, terms=st["terms"]):
                return 1.0 + sum(x["amplitude"] * (math.cos if x.get("kind", "cos") == "cos" else math.sin)(
                    x["order"] * (w_m * t - lag) + x.get("phase", 0.0)) for x in terms)

            meshes.append(FileMesh(f"{kind}{j}", arms, st["mean"], tmpl["damping"], tmpl["backlash"], origin, gate, kappa))
            rows[f"x_{kind}{j}"] = arms
    inertia = block["inertia"]
    m_s, m_p = inertia["sun"] / r["sun"] ** 2, inertia["planet"] / r["planet"] ** 2   # in u = r theta
    k = block["sun_mesh"]["stiffness"]["mean"]
    L = block["sun_mesh"]["backlash"]             # length_scale = half_backlash
    assert data["options"]["length_scale"] == "half_backlash" and data["options"]["time_scale"] == "mesh"
    return meshes, rows, L, math.sqrt(k / (m_s * m_p / (m_s + m_p))), k


def file_meshes(data: dict):
    """``(meshes, coordinate rows, L, omega_ref, k_ref)`` of a train's model file (``tomllib``-read): each mesh's
    force law (:class:`FileMesh`), each mesh coordinate as ``{body: coefficient}``, the length scale, the time
    scale's frequency and the reference mesh's stiffness, all from the file (a pair train or one planetary set,
    ``time_scale = mesh``)."""
    if "planetary" in data:
        return planetary_file_meshes(data)
    assert data["options"].get("time_scale", "mesh") == "mesh"
    return pair_file_meshes(data)
