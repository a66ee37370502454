"""The Python twin of the C fixed-step RK4 integrator (``templates/c/integrate.c``).

Same algorithm, step for step: one side per switching surface and the field
evaluated for those sides; crossings found at a step's end and, through the
minimum of ``side*h`` on the step's Hermite interpolant, inside it; Illinois
location on the step map; the sliding check, the saltation matrix and the
switch of side at a crossing; the event budget and the stall check; exact
steps to the known time discontinuities with one-sided stage times; and the
papers' step/10 mode, whose sub-steps evaluate the field from each stage's
own state. It runs on the generated Python module, slowly, for
machines without a C compiler and to test the C code against.
"""

from __future__ import annotations

import math

import numpy as np

from gearsym.engine.status import DIVERGED, OK, SLIDING, CHATTER, STALLED

LOCATE_TOL = 1e-12
STALL_LIMIT = 8


def _same_time(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-14 * (1.0 + abs(a))


def instants(module, p, t0: float, t1: float) -> list[float]:
    """The known time discontinuities in ``[t0, t1]``, those within rounding of the ends snapped onto them."""
    out = [0.0] * (2 * module.N_TIME_EVENTS)
    module.time_events(p, out)
    times = []
    for e in range(module.N_TIME_EVENTS):
        rate, off = out[2 * e], out[2 * e + 1]
        if not (rate > 0 and math.isfinite(rate) and math.isfinite(off)):
            continue
        k = math.floor((rate * t0 - off) / (2 * math.pi))
        while True:
            ti = (off + 2 * math.pi * k) / rate
            ti = t0 if _same_time(ti, t0) else (t1 if _same_time(ti, t1) else ti)
            if ti > t1:
                break
            if ti >= t0:
                times.append(ti)
            k += 1
    return sorted(times)


def _nudge(t: float, h: float) -> float:
    e = 1e-13 * (1.0 + abs(t))
    return 0.0 if e > 0.25 * abs(h) else e


class _Twin:
    def __init__(self, module, p, mode: int, saltation: bool, budget: int, grazing_tol: float, log_cap: int):
        self.m, self.p = module, p
        self.n, self.ns = module.N_STATE, module.N_SWITCHING
        self.mode, self.saltation, self.budget, self.grazing_tol = mode, saltation, budget, grazing_tol
        self.side = [1] * self.ns
        self.evals = self.events = self.grazing = self.step_events = self.stalls = 0
        self.fail_surface, self.fail_time = -1, 0.0
        self.log: list[tuple] = []
        self.log_cap = log_cap
        self.renorm_logs: list[list[float]] = []

    # ---------------------------------------------------------- model calls
    def h(self, t, y) -> np.ndarray:
        out = [0.0] * self.ns
        self.m.switching(t, list(y), self.p, out)
        return np.array(out)

    def grad(self, t, y) -> tuple[np.ndarray, np.ndarray]:
        dhdy, dhdt = [0.0] * (self.ns * self.n), [0.0] * self.ns
        self.m.switching_jac(t, list(y), self.p, dhdy, dhdt)
        return np.array(dhdy).reshape(self.ns, self.n), np.array(dhdt)

    def read_sides(self, t, y) -> None:
        if self.ns:
            self.side = [1 if v >= 0 else -1 for v in self.h(t, y)]

    def field(self, t, y, phi):
        n = self.n
        dy, J = [0.0] * n, ([0.0] * (n * n) if phi is not None else None)
        self.m.field(t, list(y), self.p, self.side, dy, J)
        self.evals += 1
        return np.array(dy), (np.array(J).reshape(n, n) @ phi if phi is not None else None)

    # ---------------------------------------------------------- steps
    def step(self, k1, t, h, y, phi, lo, hi):
        """RK4 from ``(t, y, phi)``; ``k1 = (F, J phi)`` at ``(t + lo, y)``."""
        ts = (t + lo, t + 0.5 * h, t + 0.5 * h, t + h - hi)
        a = (0.0, 0.5, 0.5, 1.0)
        ks, Ks = [k1[0]], [k1[1]]
        for s in range(1, 4):
            ys = y + a[s] * h * ks[-1]
            ps = phi + a[s] * h * Ks[-1] if phi is not None else None
            k, K = self.field(ts[s], ys, ps)
            ks.append(k)
            Ks.append(K)
        y_new = y + h / 6 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])
        phi_new = phi + h / 6 * (Ks[0] + 2 * Ks[1] + 2 * Ks[2] + Ks[3]) if phi is not None else None
        return y_new, phi_new

    def g(self, i, k1, t, h, y, lo, th) -> float:
        yt, _ = self.step((k1[0], None), t, th * h, y, None, lo, 0.0)
        return self.side[i] * self.h(t + th * h, yt)[i]

    def root(self, i, k1, t, h, y, lo, a, ga, b, gb) -> float:
        ga, keep = max(ga, 0.0), 0
        for _ in range(200):
            if not (b - a) * abs(h) > LOCATE_TOL * max(1.0, abs(t)):
                break
            m = a + (b - a) * ga / (ga - gb) if ga != gb else 0.5 * (a + b)
            if not a < m < b:
                m = 0.5 * (a + b)
            gm = self.g(i, k1, t, h, y, lo, m)
            if gm == 0.0:   # on the surface: the crossing itself (regula falsi would stall on it)
                return m
            if gm > 0:
                a, ga = m, gm
                if keep == -1:
                    gb *= 0.5
                keep = -1
            else:
                b, gb = m, gm
                if keep == 1:
                    ga *= 0.5
                keep = 1
        return b

    def rate_on_interpolant(self, i, t, h, y0, f0, y1, f1, th) -> float:
        t2, t3 = th * th, th * th * th
        yt = (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + th) * h * f0 + (3 * t2 - 2 * t3) * y1 + (t3 - t2) * h * f1
        d00, d10, d11 = 6 * t2 - 6 * th, 3 * t2 - 4 * th + 1, 3 * t2 - 2 * th
        dhdy, dhdt = self.grad(t + th * h, yt)
        return self.side[i] * (dhdt[i] + dhdy[i] @ (d00 * (y0 - y1) / h + d10 * f0 + d11 * f1))

    def detect(self, k1, t, h, y, yn, f1, start, end, lo):
        (hA, dA, tA), (hB, dB, tB) = start, end
        best, best_theta = -1, 2.0
        for i in range(self.ns):
            g0, g1 = self.side[i] * hA[i], self.side[i] * hB[i]
            if g1 < 0:
                th = self.root(i, k1, t, h, y, lo, 0.0, g0, 1.0, g1)
                if th < best_theta:
                    best, best_theta = i, th
                continue
            if self.mode != 0:
                continue
            r0, r1 = tA[i] + dA[i] @ k1[0], tB[i] + dB[i] @ f1
            if not (self.side[i] * r0 < 0 < self.side[i] * r1):
                continue
            if not may_recross(g0, self.side[i] * r0, g1, self.side[i] * r1, h):
                continue
            a, b = 0.0, 1.0
            while b - a > 1e-8:
                m = 0.5 * (a + b)
                if self.rate_on_interpolant(i, t, h, y, k1[0], yn, f1, m) < 0:
                    a = m
                else:
                    b = m
            th = 0.5 * (a + b)
            if th >= best_theta:
                continue
            gm = self.g(i, k1, t, h, y, lo, th)
            if gm < 0:
                th = self.root(i, k1, t, h, y, lo, 0.0, g0, th, gm)
                if th < best_theta:
                    best, best_theta = i, th
        return best, best_theta

    def cross(self, i, t, y, phi):
        """Sliding check, grazing count, saltation and the switch of side; returns ``(status, phi)``."""
        s = self.side[i]
        dhdy, dhdt = self.grad(t, y)
        nv = dhdy[i]
        fm, _ = self.field(t, y, None)
        self.side[i] = -s
        fp, _ = self.field(t, y, None)
        rm, rp = dhdt[i] + nv @ fm, dhdt[i] + nv @ fp
        if s * rp > 1e-12 * math.sqrt((nv @ nv) * (fp @ fp)) and s * rm < 0:
            self.side[i] = s
            self.fail_surface, self.fail_time = i, t
            return SLIDING, phi
        if abs(rm) < self.grazing_tol * math.sqrt((nv @ nv) * (fm @ fm)):
            self.grazing += 1
        if phi is not None and self.saltation and abs(rm) > 1e-300:
            phi = phi + np.outer((fp - fm) / rm, nv @ phi)
        self.events += 1
        self.step_events += 1
        self.record(t, i, y)
        return OK, phi

    def record(self, t, i, y) -> None:
        if len(self.log) < self.log_cap:
            self.log.append((t, i, self.side[i], *y))

    def paper_step(self, t, h, y, phi):
        """Ten RK4 steps of a tenth, the field a plain piecewise function of each stage's own state."""
        sides = self.side
        self.side = None
        for s in range(10):
            ts = t + s * h / 10
            y, phi = self.step(self.field(ts, y, phi), ts, h / 10, y, phi, 0.0, 0.0)
        self.side = sides
        old = list(self.side)
        self.read_sides(t + h, y)
        for i in range(self.ns):
            if self.side[i] != old[i]:
                self.events += 1
                self.record(t + h, i, y)
        return y, phi

    def stalled(self, t_old, t_new, i) -> bool:
        if t_new > t_old:
            self.stalls = 0
            return False
        self.stalls += 1
        if self.stalls < STALL_LIMIT:
            return False
        self.fail_surface, self.fail_time = i, t_new
        return True


def rk4(module, p, t0, t1, nsteps, y, phi, *, mode=0, saltation=True, budget=64, grazing_tol=1e-6,
        record=False, log_cap=0, renorm=0):
    """Integrate like ``gs_rk4``.

    Returns ``(status, y, phi, samples, twin)``; ``twin`` carries the counts,
    the event log, the renormalisation logs (``twin.renorm_logs``, ``renorm``
    steps per interval) and, on failure, the surface and time.
    """
    c = _Twin(module, list(p), mode, saltation, budget, grazing_tol, log_cap)
    y = np.array(y, dtype=float)
    c.fail_time = t0
    c.read_sides(t0, y)
    times = instants(module, c.p, t0, t1)
    H = (t1 - t0) / nsteps
    samples = [y.copy()] if record else None
    nxt, at_jump, k1, start, status = 0, bool(times and times[0] == t0), None, None, OK
    total_budget = budget * nsteps
    for k in range(nsteps):
        t, tend = t0 + k * H, (t1 if k == nsteps - 1 else t0 + (k + 1) * H)
        c.step_events = 0
        while t < tend:
            while nxt < len(times) and times[nxt] <= t:
                nxt += 1
            to_jump = nxt < len(times) and times[nxt] <= tend
            tb = times[nxt] if to_jump else tend
            h = tb - t
            lo, hi = (_nudge(t, h) if at_jump else 0.0), (_nudge(tb, h) if to_jump else 0.0)
            if k1 is None:
                k1 = c.field(t + lo, y, phi)
            if c.ns and start is None:
                start = (c.h(t, y), *c.grad(t, y))
            yn, pn = c.step(k1, t, h, y, phi, lo, hi)
            if not np.all(np.isfinite(yn)):
                status, c.fail_time = DIVERGED, t
                break
            f_end = c.field(tb - hi, yn, pn)
            i, theta = -1, 2.0
            end = None
            if c.ns:
                end = (c.h(tb, yn), *c.grad(tb, yn))
                i, theta = c.detect(k1, t, h, y, yn, f_end[0], start, end, lo)
            if i >= 0 and mode == 1:
                y, phi = c.paper_step(t, h, y, phi)
                k1 = start = None
                at_jump, t = to_jump, tb
                continue
            if i >= 0:
                ts = t + theta * h
                y, phi = c.step(k1, t, theta * h, y, phi, lo, 0.0)
                status, phi = c.cross(i, ts, y, phi)
                if status != OK:
                    break
                if c.step_events > budget or c.events > total_budget:
                    status, c.fail_surface, c.fail_time = CHATTER, i, ts
                    break
                if c.stalled(t, ts, i):
                    status = STALLED
                    break
                k1 = start = None
                at_jump, t = False, ts
                continue
            y, phi = yn, pn
            k1 = None if to_jump else f_end
            start = end
            at_jump, t = to_jump, tb
        if status != OK:
            break
        if record:
            samples.append(y.copy())
        if renorm and (k + 1) % renorm == 0:
            phi = renormalise(phi, c.renorm_logs)
            k1 = None
    return status, y, phi, (np.array(samples) if record and status == OK else None), c


def may_recross(a: float, ra: float, b: float, rb: float, h: float) -> bool:
    """As ``gs_may_recross``: does the cubic Hermite of ``side*h`` from the step ends (values ``a, b``, rates
    ``ra < 0 < rb``) dip below half the nearer end's distance?"""
    ma, mb = ra * h, rb * h
    A, B = 6 * a + 3 * ma - 6 * b + 3 * mb, -6 * a - 4 * ma + 6 * b - 2 * mb
    lo, hi = 0.0, 1.0
    for _ in range(40):
        m = 0.5 * (lo + hi)
        if (A * m + B) * m + ma < 0.0:
            lo = m
        else:
            hi = m
    th = 0.5 * (lo + hi)
    t2, t3 = th * th, th * th * th
    p = a * (2 * t3 - 3 * t2 + 1) + ma * (t3 - 2 * t2 + th) + b * (3 * t2 - 2 * t3) + mb * (t3 - t2)
    return not p > 0.5 * min(a, b)


def renormalise(phi, logs: list) -> np.ndarray:
    """``phi`` with its columns orthonormalised by modified Gram-Schmidt (as ``gs_renormalise``); appends the
    logs of their norms to ``logs``."""
    phi = np.array(phi, dtype=float)
    out = []
    for j in range(phi.shape[1]):
        for i in range(j):
            phi[:, j] -= (phi[:, i] @ phi[:, j]) * phi[:, i]
        norm = math.sqrt(phi[:, j] @ phi[:, j])
        out.append(math.log(norm) if norm > 0 else -math.inf)
        if norm > 0:
            phi[:, j] /= norm
    logs.append(out)
    return phi
