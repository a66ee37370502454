"""Many integrations of one model in one integrator call: :func:`flow` on a block of lanes.

A basin map integrates thousands of start states of one model, a parameter
map thousands of parameter points; each is an independent integration over
the same number of grid steps. :func:`lane_flows` runs a block of them
through one call of the C library's ``gs_rk4_lanes`` (:mod:`gearsym.abi`),
each lane with its own start, parameters, sides, events, tangent basis and
status, and returns for each lane exactly what
:func:`gearsym.engine.integrate.flow` returns for it alone (the same pieces,
the same options, the same bits; no event log) or the :class:`~gearsym.errors.IntegrationError`
that ``flow`` would raise for it: a lane that diverges or slides does not stop
the others. On the Python backend the lanes run one after the other through
the oracle.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gearsym.abi import Info
from gearsym.compile.system import System
from gearsym.engine.integrate import (MAX_RECORD_BYTES, Flow, _checked, _raise_for, _renormalise, _tangent,
                                      piece_steps, record_stride, run_options)
from gearsym.engine.nonfinite import check_tangent
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError, SettingsError

LANES = 8
"""Lanes per block: what the analyses hand one integrator call (and one executor task) at a time."""

_COUNTS = (("events", Info.EVENTS), ("evals", Info.EVALS), ("steps", Info.STEPS), ("grazing", Info.GRAZING),
           ("logged", Info.LOGGED))


def lane_flows(systems: Sequence[System], starts: Sequence, spans: Sequence[tuple[float, float]], *, steps: int,
               settings: Settings = Settings(), variational: bool = False, record: bool = False,
               tangents: Sequence | None = None, renormalise: int = 0, record_every: int = 1
               ) -> list[Flow | IntegrationError]:
    """:func:`~gearsym.engine.integrate.flow` of each lane ``k``: ``systems[k]`` from ``(spans[k][0], starts[k])``
    to ``spans[k][1]`` on ``steps`` grid steps, in one integrator call per piece of the span.

    Parameters
    ----------
    systems : sequence of System
        One per lane, all of the same compiled model (their parameters may differ).
    starts : sequence of array_like
        The start states.
    spans : sequence of (float, float)
        ``(t0, t1)`` of each lane.
    steps, settings, variational, record, renormalise, record_every
        As :func:`~gearsym.engine.integrate.flow`, shared by the lanes (``settings.method`` must be ``"rk4"``).
    tangents : sequence of array_like, optional
        ``Phi(t0)`` of each lane (default the identity); with ``variational``.

    Returns
    -------
    list of Flow or IntegrationError
        Per lane, what ``flow`` returns for it, or the error it raises.

    Raises
    ------
    SettingsError, ParameterError
        Bad arguments (of any lane): nothing has run.
    """
    count = len(systems)
    if not count or len(starts) != count or len(spans) != count or (tangents is not None and len(tangents) != count):
        raise SettingsError(f"lane_flows needs as many starts, spans (and tangents) as systems ({count}), at least one")
    first = systems[0]
    if any(s.library is not first.library for s in systems):
        raise SettingsError("the lanes of one block must share one compiled model (one library)")
    if settings.method != "rk4":
        raise SettingsError(f"lanes run the RK4 integrator, not method = {settings.method!r}")
    n = first.n_state
    checked = [_checked(s, y0, a, b, steps) for s, y0, (a, b) in zip(systems, starts, spans)]
    y = np.array([c[0] for c in checked])
    t0 = np.array([c[1] for c in checked])
    t1 = np.array([c[2] for c in checked])
    steps = checked[0][3]
    start = y.copy()
    phi = None
    if variational:
        phi = np.array([_tangent(None if tangents is None else tangents[k], n, True) for k in range(count)])
    elif tangents is not None:
        raise SettingsError("tangent (Phi at t0) needs variational=True")
    renorm = _renormalise(renormalise, steps, variational)
    every = record_stride(record_every, steps)
    rows = steps // every + 1
    if record and count * rows * n * 8 > MAX_RECORD_BYTES:
        raise SettingsError(f"recording {rows} grid points of {n} states in {count} lanes needs "
                            f"{count * rows * n * 8 / 2**30:.1f} GiB; record fewer steps or lanes")
    options = run_options(settings, renorm, every if record else 1)
    rec = np.empty((count, rows, n)) if record else None
    logs = np.empty((count, steps // renorm, n)) if renorm else None
    side = np.zeros((count, max(len(first.switching_names), 1)), dtype=np.intc)
    shared = all(s is first or np.array_equal(s.p, first.p) for s in systems)
    params = np.ascontiguousarray(first.p) if shared else np.array([s.p for s in systems])
    totals = [{key: 0 for key, _ in _COUNTS} for _ in range(count)]
    results: list[Flow | IntegrationError | None] = [None] * count
    live = np.arange(count)
    piece = piece_steps(renorm, every if record else 1)
    for a in range(0, steps, piece):   # the pieces of flow, with the same bounds
        b = min(a + piece, steps)
        ta = t0[live] if a == 0 else t0[live] + a * (t1[live] - t0[live]) / steps
        tb = t1[live] if b == steps else t0[live] + b * (t1[live] - t0[live]) / steps
        block = _Block(y, phi, rec, logs, side, live, a, b, renorm, every, totals)
        _, info = first.library.integrate_lanes(
            t0=np.ascontiguousarray(ta), t1=np.ascontiguousarray(tb), steps=b - a, y=block.y, p=params if shared
            else np.ascontiguousarray(params[live]), phi=block.phi, record=block.rec, logs=block.logs,
            event_log=None, side=block.side, options=options)
        block.scatter(info)
        still = []
        for j, k in enumerate(live):
            try:
                _raise_for(systems[k], int(info[j, Info.STATUS]), (t1[k] - t0[k]) / steps, variational=variational,
                           t1=float(t1[k]), time=float(info[j, Info.TIME]), surface=int(info[j, Info.SURFACE]),
                           state=y[k], surfaces=first.switching_names, budget=settings.max_events_per_step)
            except IntegrationError as err:
                results[k] = err
                continue
            still.append(k)
        live = np.array(still, dtype=int)
        if not len(live):
            break
    for k in live:
        try:
            check_tangent(systems[k], None if phi is None else phi[k], None if logs is None else logs[k], t0[k],
                          start[k], t1[k], y[k])
        except IntegrationError as err:
            results[k] = err
            continue
        tk = totals[k]
        results[k] = Flow(y[k].copy(), None if phi is None else phi[k].copy(), None if rec is None else rec[k],
                          tk["events"], tk["evals"], tk["steps"], tk["grazing"], None,
                          None if logs is None else logs[k])
    return results  # type: ignore[return-value]


class _Block:
    """The live lanes' slices of the whole arrays for one call, and their return into them afterwards. While every
    lane is live the call works on the whole arrays themselves (and on the records too when the piece is the whole
    span), with nothing to copy back."""

    def __init__(self, y, phi, rec, logs, side, live, a, b, renorm, stride, totals):
        self.whole = (y, phi, rec, logs, side)
        self.live, self.a, self.renorm, self.stride, self.totals = live, a, renorm, stride, totals
        every = len(live) == len(y)   # live is in order: every lane, in order
        span = every and a == 0 and (rec is None or b // stride + 1 == rec.shape[1]) and (
            logs is None or b // renorm == logs.shape[1])
        self.own = every, span

        def part(array):
            return array if every else np.ascontiguousarray(array[live])

        self.y = part(y)
        self.phi = None if phi is None else part(phi)
        self.side = part(side)
        self.rec = None if rec is None else rec if span else np.ascontiguousarray(
            rec[live, a // stride:b // stride + 1])
        self.logs = None if logs is None else logs if span else np.ascontiguousarray(
            logs[live, a // renorm:b // renorm])

    def scatter(self, info) -> None:
        y, phi, rec, logs, side = self.whole
        live, a = self.live, self.a
        every, span = self.own
        if not every:
            y[live] = self.y
            side[live] = self.side
            if phi is not None:
                phi[live] = self.phi
        if not span:
            if rec is not None:
                rec[live, a // self.stride:a // self.stride + self.rec.shape[1]] = self.rec
            if logs is not None:
                logs[live, a // self.renorm:a // self.renorm + self.logs.shape[1]] = self.logs
        counts = info[:, [slot for _, slot in _COUNTS]].astype(int).tolist()
        for j, k in enumerate(live):
            total = self.totals[k]
            for (key, _), value in zip(_COUNTS, counts[j]):
                total[key] += value


__all__ = ["LANES", "lane_flows"]
