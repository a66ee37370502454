"""Grazing: where an orbit just touches a switching surface, measured along the orbit.

For each switching surface ``h_k = 0`` the orbit's smallest and largest
value of ``h_k`` over one period are its signed distances to the surface from
either side (in the units of ``h_k``): an orbit on the positive side that
does not cross has ``min h_k > 0``; one that crosses has ``min h_k < 0 <
max h_k``. A grazing orbit touches the surface tangentially: one of the two
is zero. Along a resonance curve their sign changes are the grazing points,
located by the continuation core's event location
(:func:`gearsym.analysis.pathfollow.locate`) like folds and period doublings.

The extremes are read off the integrator's grid, where the state is exact to
the integrator's order (crossings inside a step are located), refined in the
two steps around the grid's extreme by the cubic Hermite interpolant of ``h``
and its rate ``dh/dt = dh/dy F + dh/dt``, both evaluated by the generated code.
"""

from __future__ import annotations

import numpy as np

from gearsym.compile.system import System
from gearsym.engine.integrate import flow, steps_for
from gearsym.engine.settings import Settings


def _hermite_extreme(h0: float, h1: float, r0: float, r1: float, dt: float) -> float | None:
    """The extreme inside ``[0, 1]`` of the cubic Hermite interpolant with values ``h0, h1`` and slopes
    ``r0 dt, r1 dt``, or ``None`` when its slope has no root there."""
    m0, m1 = r0 * dt, r1 * dt
    # p(s) = (2s^3 - 3s^2 + 1) h0 + (s^3 - 2s^2 + s) m0 + (-2s^3 + 3s^2) h1 + (s^3 - s^2) m1
    a = 6 * h0 + 3 * m0 - 6 * h1 + 3 * m1
    b = -6 * h0 - 4 * m0 + 6 * h1 - 2 * m1
    c = m0
    roots = [-c / b] if abs(a) < 1e-300 and b != 0 else (np.roots([a, b, c]) if abs(a) >= 1e-300 else [])
    best = None
    for s in roots:
        if abs(np.imag(s)) > 1e-12 or not 0.0 <= np.real(s) <= 1.0:
            continue
        s = float(np.real(s))
        p = ((2 * s**3 - 3 * s**2 + 1) * h0 + (s**3 - 2 * s**2 + s) * m0 + (-2 * s**3 + 3 * s**2) * h1
             + (s**3 - s**2) * m1)
        best = p if best is None else (min(best, p) if r0 < 0 else max(best, p))
    return best


def surface_extremes(system: System, y0, t0: float, t1: float, *, steps: int,
                     settings: Settings = Settings()) -> np.ndarray:
    """``[[min h_k, max h_k] for each surface k]`` over the run from ``(t0, y0)`` to ``t1`` (see the module).

    Raises
    ------
    IntegrationError
        The run fails.
    """
    run = flow(system, y0, t0, t1, steps=steps, settings=settings, record=True)
    times = np.linspace(t0, t1, steps + 1)
    h = system.switching_along(times, run.samples)
    dt = (t1 - t0) / steps
    rates: dict[int, np.ndarray] = {}

    def rate(i: int) -> np.ndarray:
        if i not in rates:
            t, y = times[i], run.samples[i]
            dhdy, dhdt = system.switching_gradient(t, y)
            rates[i] = dhdy @ system.rhs(t, y) + dhdt
        return rates[i]

    out = np.empty((h.shape[1], 2))
    for k in range(h.shape[1]):
        for side, pick in ((0, np.argmin), (1, np.argmax)):
            i = int(pick(h[:, k]))
            best = float(h[i, k])
            # the extreme lies within a step of the grid's: the Hermite interpolant on the two steps around it
            for a in (i - 1, i):
                if 0 <= a < steps:
                    r0, r1 = rate(a)[k], rate(a + 1)[k]
                    if (side == 0 and r0 < 0 <= r1) or (side == 1 and r0 > 0 >= r1):
                        e = _hermite_extreme(h[a, k], h[a + 1, k], r0, r1, dt)
                        if e is not None:
                            best = min(best, e) if side == 0 else max(best, e)
            out[k, side] = best
    return out


class GrazingMonitor:
    """The grazing test values of periodic orbits ``X = (y0, lam)``, one evaluation per orbit, remembered.

    ``period_of(lam)`` gives ``(system at lam, the orbit's period)``.
    """

    def __init__(self, period_of, settings: Settings):
        self.period_of, self.settings = period_of, settings
        self.memo: dict[bytes, np.ndarray] = {}

    def extremes(self, X: np.ndarray) -> np.ndarray:
        key = np.asarray(X, dtype=float).tobytes()
        if key not in self.memo:
            if len(self.memo) > 64:
                self.memo.clear()
            system, T = self.period_of(float(X[-1]))
            steps = steps_for(system, T, self.settings)   # settings.steps per reference period, as the orbit's
            self.memo[key] = surface_extremes(system, X[:-1], 0.0, T, steps=steps, settings=self.settings)
        return self.memo[key]

    def value(self, k: int, side: int):
        """The test function of surface ``k``: its smallest (``side = 0``) or largest (``1``) value on the orbit."""
        def f(point) -> float:
            return float(self.extremes(point.X)[k, side])
        return f
