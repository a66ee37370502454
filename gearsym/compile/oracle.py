"""The Python backend's integrator: an RK4 with events written from the contract in docs/engine.md.

It is not a transliteration of ``templates/c/integrate.c``. It shares the
contract (an equal-step RK4 grid; one side per switching surface and the field
of those sides; crossings located on the RK4 step map, stepped to exactly,
with the sliding check, the saltation matrix and the switch of side there;
exact steps to the known time discontinuities with one-sided stage times; the
papers' step/10 method; renormalisation of ``Phi`` at every ``r``-th grid
point; the statuses and the ``info[]`` slots of :mod:`gearsym.abi`), and
otherwise goes its own way:

* **Crossings inside a step.** A surface whose side changed over a step is
  crossed. One on the same side at both ends, whose rate along the trajectory
  turns from approaching to receding inside the step and which could have
  reached the surface at those rates (its distance at each end below twice
  the step times the rate there), is searched for its lowest point on the
  step map itself, by golden section; if that lies beyond the surface, the
  surface was crossed and recrossed.
* **Location** by Brent's method (:func:`scipy.optimize.brentq`) on the step
  map, to 1e-13 relative in time, then moved to the far side of the surface.
* **One-sided limits** at a time discontinuity: the stage next to it is
  evaluated 2**-40 (relative) inside the step.
* **Stalled time**: ten crossings in a row that do not move time on by more
  than the location tolerance. **Sliding**: the far side's rate points back
  more than 1e-10 of ``|n| |F+|``.
* **Renormalisation** by Householder QR (:func:`numpy.linalg.qr`), the signs
  of ``R``'s diagonal made positive.

So it agrees with the C integrator to rounding and location tolerance, not to
the bit, and the tests use it as an independent reference; it runs (slowly)
where no C compiler exists. It calls the generated Python module
(``model.py``) with plain lists.
"""

from __future__ import annotations

import math

import numpy as np

from gearsym.abi import Info, Opt, Status

LOCATE_RTOL = 1e-13       # location of a crossing, relative in time
INSIDE = 2.0 ** -40       # how far inside a step (relative) its stage next to a time discontinuity is evaluated
SLIDE_TOL = 1e-10         # the far side's rate that counts as pointing back, relative to |n| |F+|
STALL_CROSSINGS = 10      # crossings in a row that leave time where it was: stalled
LOWEST_ITERATIONS = 30    # golden-section steps for the lowest point of a surface inside a step
_GOLD = (math.sqrt(5.0) - 1.0) / 2.0


class _Stop(Exception):
    """The run ends with ``status`` (not OK) at ``surface`` and ``time``."""

    def __init__(self, status: Status, surface: int, time: float):
        super().__init__(status)
        self.status, self.surface, self.time = status, surface, time


def time_discontinuities(module, p: list, t0: float, t1: float) -> list[float]:
    """The known time discontinuities ``rate*t = offset + 2 pi k`` in ``[t0, t1]``, sorted; one closer to an end
    than :data:`LOCATE_RTOL` (relative) is taken at that end."""
    pairs = [0.0] * (2 * module.N_TIME_EVENTS)
    module.time_events(p, pairs)
    close = LOCATE_RTOL * max(1.0, abs(t0), abs(t1))
    found = []
    for rate, offset in zip(pairs[::2], pairs[1::2]):
        if not (rate > 0 and math.isfinite(rate) and math.isfinite(offset)):
            continue
        first = math.floor((rate * t0 - offset) / (2 * math.pi))
        for k in range(first, math.floor((rate * t1 - offset) / (2 * math.pi)) + 2):
            t = (offset + 2 * math.pi * k) / rate
            if abs(t - t0) <= close:
                t = t0
            elif abs(t - t1) <= close:
                t = t1
            if t0 <= t <= t1:
                found.append(t)
    return sorted(set(found))


class _Run:
    """One integration: the model, the sides, the counts."""

    def __init__(self, module, p, opt, n: int):
        self.m, self.p, self.n, self.ns = module, list(map(float, p)), n, module.N_SWITCHING
        self.locate = opt[Opt.MODE] == 0
        self.saltation = opt[Opt.SALTATION] != 0
        self.budget = int(opt[Opt.EVENTS_PER_STEP])
        self.grazing_tol = float(opt[Opt.GRAZING])
        self.side = [1] * self.ns
        self.evals = self.events = self.grazing = self.logged = self.step_events = self.still = 0
        self.log = None

    # --- the model ------------------------------------------------------------------------------
    def field(self, t, y, phi, own: bool = False):
        """``(F, J Phi)`` at ``(t, y)`` for the current sides (``own``: for the sides of the state itself)."""
        n = self.n
        dy, J = [0.0] * n, ([0.0] * (n * n) if phi is not None else None)
        self.m.field(float(t), y.tolist(), self.p, None if own else self.side, dy, J)
        self.evals += 1
        return np.array(dy), (np.array(J).reshape(n, n) @ phi if phi is not None else None)

    def surfaces(self, t, y) -> np.ndarray:
        out = [0.0] * self.ns
        self.m.switching(float(t), y.tolist(), self.p, out)
        return np.array(out)

    def gradients(self, t, y) -> tuple[np.ndarray, np.ndarray]:
        dhdy, dhdt = [0.0] * (self.ns * self.n), [0.0] * self.ns
        self.m.switching_jac(float(t), y.tolist(), self.p, dhdy, dhdt)
        return np.array(dhdy).reshape(self.ns, self.n), np.array(dhdt)

    def signed(self, t, y, f) -> tuple[np.ndarray, np.ndarray]:
        """``side * h`` and ``side * dh/dt`` along ``f`` at ``(t, y)``: the distance to each surface and its rate."""
        dhdy, dhdt = self.gradients(t, y)
        s = np.array(self.side, dtype=float)
        return s * self.surfaces(t, y), s * (dhdt + dhdy @ f)

    # --- steps ----------------------------------------------------------------------------------
    def rk4(self, t, h, y, phi, first, hi=0.0, own=False):
        """The classical RK4 step of size ``h`` from ``(t, y, phi)``; ``first`` = ``(F, J Phi)`` at its start, the
        last stage ``hi`` before ``t + h``."""
        f1, K1 = first
        var = phi is not None
        f2, K2 = self.field(t + h / 2, y + h / 2 * f1, phi + h / 2 * K1 if var else None, own)
        f3, K3 = self.field(t + h / 2, y + h / 2 * f2, phi + h / 2 * K2 if var else None, own)
        f4, K4 = self.field(t + h - hi, y + h * f3, phi + h * K3 if var else None, own)
        y1 = y + h / 6 * (f1 + 2 * f2 + 2 * f3 + f4)
        return y1, (phi + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4) if var else None)

    def distance(self, i, t, h, y, f0, theta) -> float:
        """``side * h_i`` on the step map at the fraction ``theta`` of the step."""
        y_theta, _ = self.rk4(t, theta * h, y, None, (f0, None))
        return self.side[i] * self.surfaces(t + theta * h, y_theta)[i]

    def root(self, i, t, h, y, f0, g0, upper) -> float:
        """The crossing of surface ``i`` in ``(0, upper]``, where its distance goes from ``g0`` >= 0 to below 0, on
        the far side of the surface."""
        from scipy.optimize import brentq

        tol = LOCATE_RTOL * max(1.0, abs(t)) / abs(h)

        def g(theta):
            return self.distance(i, t, h, y, f0, theta) if theta > 0 else max(g0, 0.0)

        if g(upper) >= 0:   # below 0 at the step's end by rounding only (its last stage sat beside a jump)
            return upper
        theta = brentq(g, 0.0, upper, xtol=tol, rtol=4 * np.finfo(float).eps, maxiter=200)
        lo, hi = theta, upper
        for _ in range(8):   # past the surface: a crossing switches the side at a point of the far side
            trial = min(hi, theta + tol)
            if g(trial) <= 0:
                return trial
            lo, tol = trial, 2 * tol
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
        return hi

    def lowest(self, i, t, h, y, f0) -> tuple[float, float]:
        """The lowest ``side * h_i`` on the step map by golden section, stopping at the first point below 0."""
        a, b = 0.0, 1.0
        c, d = b - _GOLD * (b - a), a + _GOLD * (b - a)
        gc, gd = self.distance(i, t, h, y, f0, c), self.distance(i, t, h, y, f0, d)
        for _ in range(LOWEST_ITERATIONS):
            if min(gc, gd) < 0:
                break
            if gc < gd:
                b, d, gd = d, c, gc
                c = b - _GOLD * (b - a)
                gc = self.distance(i, t, h, y, f0, c)
            else:
                a, c, gc = c, d, gd
                d = a + _GOLD * (b - a)
                gd = self.distance(i, t, h, y, f0, d)
        return (c, gc) if gc <= gd else (d, gd)

    def crossing(self, t, h, y, f0, start, end) -> tuple[int, float]:
        """The earliest surface crossed in the step and the fraction of the step where; ``(-1, 1)`` for none."""
        (g0, r0), (g1, r1) = start, end
        best, when = -1, 1.0
        for i in range(self.ns):
            if g1[i] < 0:
                theta = self.root(i, t, h, y, f0, g0[i], 1.0)
            elif self.locate and r0[i] < 0 < r1[i] and g0[i] < -2 * h * r0[i] and g1[i] < 2 * h * r1[i]:
                low, g_low = self.lowest(i, t, h, y, f0)
                if g_low >= 0:
                    continue
                theta = self.root(i, t, h, y, f0, g0[i], low)
            else:
                continue
            if best < 0 or theta < when:
                best, when = i, theta
        return best, when

    def cross(self, i, t, y, phi):
        """At the crossing of surface ``i`` at ``(t, y)``: sliding check, grazing count, saltation, new side."""
        old = self.side[i]
        dhdy, dhdt = self.gradients(t, y)
        normal = dhdy[i]
        f_minus, _ = self.field(t, y, None)
        self.side[i] = -old
        f_plus, _ = self.field(t, y, None)
        rate_minus, rate_plus = dhdt[i] + normal @ f_minus, dhdt[i] + normal @ f_plus
        if old * rate_minus < 0 and old * rate_plus > SLIDE_TOL * np.linalg.norm(normal) * np.linalg.norm(f_plus):
            self.side[i] = old
            raise _Stop(Status.SLIDING, i, t)
        if abs(rate_minus) < self.grazing_tol * np.linalg.norm(normal) * np.linalg.norm(f_minus):
            self.grazing += 1
        if phi is not None and self.saltation and rate_minus != 0:
            phi = phi + np.outer((f_plus - f_minus) / rate_minus, normal @ phi)
        self.events += 1
        self.step_events += 1
        self.write_log(t, i, y)
        return phi

    def write_log(self, t, i, y) -> None:
        if self.log is not None and self.logged < len(self.log):
            self.log[self.logged] = [t, i, self.side[i], *y]
            self.logged += 1

    def paper_step(self, t, h, y, phi):
        """Ten RK4 steps of a tenth with the field of each stage's own state; a changed side is an event."""
        for j in range(10):
            tj = t + j * h / 10
            y, phi = self.rk4(tj, h / 10, y, phi, self.field(tj, y, phi, own=True), own=True)
        h_end = self.surfaces(t + h, y)
        for i in range(self.ns):
            new = 1 if h_end[i] >= 0 else -1
            if new != self.side[i]:
                self.side[i] = new
                self.events += 1
                self.write_log(t + h, i, y)
        return y, phi


def _inside(t: float, h: float) -> float:
    """How far inside a step of size ``h`` its stage next to a time discontinuity at ``t`` is evaluated."""
    e = INSIDE * max(1.0, abs(t))
    return e if e < 0.125 * abs(h) else 0.0


def _orthonormalise(phi: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``Q`` of ``phi = Q R`` with ``R``'s diagonal positive; the logs of that diagonal into ``out``."""
    if not np.all(np.isfinite(phi)):
        out[:] = math.nan
        return phi
    q, r = np.linalg.qr(phi)
    d = np.diagonal(r)
    signs = np.where(d < 0, -1.0, 1.0)
    with np.errstate(divide="ignore"):
        out[:] = np.log(np.abs(d))
    return q * signs


def rk4(module, p, *, t0: float, t1: float, steps: int, y: np.ndarray, phi: np.ndarray | None,
        record: np.ndarray | None, logs: np.ndarray | None, event_log: np.ndarray | None, side: np.ndarray,
        opt: np.ndarray, info: np.ndarray) -> int:
    """Integrate like ``gs_rk4`` (the arguments of :data:`gearsym.abi.INTEGRATOR_ARGS`, as arrays written in place).

    Returns the status; ``info`` receives the counts, and on failure the surface and time.
    """
    run = _Run(module, p, opt, y.size)
    run.log = event_log
    n, ns = run.n, run.ns
    renorm = int(opt[Opt.RENORM])
    every = max(1, int(opt[Opt.RECORD_EVERY]))
    state = np.array(y, dtype=float)
    tangent = None if phi is None else np.array(phi, dtype=float)
    if ns and side[0] != 0:
        run.side = [1 if s > 0 else -1 for s in side[:ns]]
    elif ns:
        run.side = [1 if v >= 0 else -1 for v in run.surfaces(t0, state)]
    jumps = time_discontinuities(module, run.p, t0, t1)
    H = (t1 - t0) / steps
    if record is not None:
        record[0] = state
    status, fail_surface, fail_time = Status.OK, -1, t0
    nxt, at_jump = 0, bool(jumps and jumps[0] == t0)
    first = start = None
    try:
        for k in range(steps):
            t, t_end = t0 + k * H, (t1 if k == steps - 1 else t0 + (k + 1) * H)
            run.step_events = 0
            while t < t_end:
                while nxt < len(jumps) and jumps[nxt] <= t:
                    nxt += 1
                to_jump = nxt < len(jumps) and jumps[nxt] <= t_end
                tb = jumps[nxt] if to_jump else t_end
                h = tb - t
                lo, hi = (_inside(t, h) if at_jump else 0.0), (_inside(tb, h) if to_jump else 0.0)
                if first is None:
                    first = run.field(t + lo, state, tangent)
                if ns and start is None:
                    start = run.signed(t, state, first[0])
                y_new, phi_new = run.rk4(t, h, state, tangent, first, hi)
                if not np.all(np.isfinite(y_new)):
                    raise _Stop(Status.DIVERGED, -1, t)
                last = run.field(tb - hi, y_new, phi_new)
                end = run.signed(tb, y_new, last[0]) if ns else None
                i, theta = run.crossing(t, h, state, first[0], start, end) if ns else (-1, 1.0)
                if i >= 0 and not run.locate:
                    state, tangent = run.paper_step(t, h, state, tangent)
                    first = start = None
                    at_jump, t = to_jump, tb
                    continue
                if i >= 0:
                    ts = t + theta * h
                    state, tangent = run.rk4(t, theta * h, state, tangent, first)
                    tangent = run.cross(i, ts, state, tangent)
                    if run.step_events > run.budget:
                        raise _Stop(Status.CHATTER, i, ts)
                    run.still = run.still + 1 if ts - t <= LOCATE_RTOL * max(1.0, abs(t)) else 0
                    if run.still >= STALL_CROSSINGS:
                        raise _Stop(Status.STALLED, i, ts)
                    first = start = None
                    at_jump, t = False, ts
                    continue
                state, tangent = y_new, phi_new
                first = None if to_jump else last
                start = end
                at_jump, t = to_jump, tb
            if record is not None and (k + 1) % every == 0:
                record[(k + 1) // every] = state
            if renorm and (k + 1) % renorm == 0:
                tangent = _orthonormalise(tangent, logs[(k + 1) // renorm - 1])
                first = None   # J Phi at the start was of the old Phi
    except _Stop as stop:
        status, fail_surface, fail_time = stop.status, stop.surface, stop.time
    y[:] = state
    if phi is not None:
        phi[:] = tangent
    if ns:
        side[:ns] = run.side
    info[:] = 0
    info[[Info.STATUS, Info.EVENTS, Info.EVALS, Info.STEPS, Info.SURFACE, Info.TIME, Info.GRAZING, Info.LOGGED]] = [
        status, run.events, run.evals, steps, fail_surface, fail_time, run.grazing, run.logged]
    return int(status)
