"""The stroboscopic runs of many points at once, in blocks of lanes (:func:`gearsym.engine.lanes.lane_flows`).

A basin map's cells and a parameter map's points each run a transient and
record stroboscopic samples, in the same integrator calls whatever the
point. :func:`periods_in_lanes` runs those calls for a block of points in one
integrator call each, with the bound checked after each call as
:func:`gearsym.analysis.transient.periods` checks it, and returns for each point
what that function returns for it alone (the same calls, so the same bits),
or the reason it stopped: a point that leaves the bound or fails does not stop
the others.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gearsym.analysis.classify import ClassifySettings
from gearsym.analysis.sweep import (RECORDING, SweepPoint, SweepSettings, failed_point, periods_per_call,
                                    point_of_samples, stopped_early, sweep_point)
from gearsym.analysis.transient import TRANSIENT, Divergent, EarlyStop, bound_problem
from gearsym.compile.system import System
from gearsym.engine.integrate import period_steps
from gearsym.engine.lanes import LANES, lane_flows
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError


TASK_BLOCKS = 4
"""Blocks of :data:`~gearsym.engine.lanes.LANES` points one executor task holds at most. The lanes of a task whose
transients stop early leave the others to fill whole blocks of the integrator's lockstep."""


def task_blocks(items: Sequence, workers: int) -> list[tuple]:
    """``items`` cut into the executor's tasks for lanes: ``LANES`` times up to :data:`TASK_BLOCKS` each, fewer
    where the tasks would be under 4 per worker.

    Examples
    --------
    >>> [len(b) for b in task_blocks(range(300), 2)]
    [32, 32, 32, 32, 32, 32, 32, 32, 32, 12]
    >>> [len(b) for b in task_blocks(range(20), 2)]
    [8, 8, 4]
    """
    blocks = max(1, min(TASK_BLOCKS, len(items) // (LANES * 4 * max(1, workers))))
    size = LANES * blocks
    return [tuple(items[a:a + size]) for a in range(0, len(items), size)]


def uses_lanes(system: System) -> bool:
    """Whether ``system``'s points run in lanes: on the C backend (the Python backend runs the scalar path)."""
    return getattr(system.library, "kind", None) == "c"


def points_in_lanes(systems: Sequence[System], starts: Sequence, *, settings: Settings, ss: SweepSettings,
                    cs: ClassifySettings) -> list[SweepPoint]:
    """:func:`~gearsym.analysis.sweep.sweep_point` (fixed start) of each system from its start, their transients
    and records run in lanes (:func:`periods_in_lanes`: the same integrator calls, so the same points), the rest
    (the exponent, the settle rule, the label) per point. Systems whose forcing periods hold different numbers of
    reference periods (:func:`~gearsym.engine.integrate.period_steps`) run in lanes of their own kind, each on its
    own grid, as the scalar path runs it."""
    # one group per kind of grid; an aperiodic system (a ratio beyond the denominator limit) has no forcing period
    # to sample at: no lane, sweep_point's failed point with the reason, as the scalar path gives
    kinds: dict[tuple[int, int] | None, list[int]] = {}
    for k, system in enumerate(systems):
        kind = None if system.period_multiple is None else (period_steps(system, settings),
                                                              periods_per_call(system, settings))
        kinds.setdefault(kind, []).append(k)
    if len(kinds) > 1 or None in kinds:
        points: list = [None] * len(systems)
        for kind, group in kinds.items():
            got = ([sweep_point(systems[k], starts[k], sweep="fixed", value=math.nan, settings=settings, ss=ss, cs=cs)
                    for k in group] if kind is None else
                   points_in_lanes([systems[k] for k in group], [starts[k] for k in group], settings=settings, ss=ss,
                                   cs=cs))
            for k, point in zip(group, got):
                points[k] = point
        return points
    per = periods_per_call(systems[0], settings)
    ends = periods_in_lanes(systems, starts, ss.transient, per=per, settings=settings, bound=ss.bound, keep=False,
                            what=TRANSIENT, stop=EarlyStop.of(ss.record, cs) if ss.stop_early else None)
    unrecorded = [k for k, end in enumerate(ends) if not isinstance(end, Exception) and end[1] is None]
    recorded = dict(zip(unrecorded, periods_in_lanes([systems[k] for k in unrecorded],
                                                     [ends[k][0] for k in unrecorded], ss.record, per=per,
                                                     settings=settings, bound=ss.bound, keep=True, what=RECORDING)))
    points = []
    for k, (system, end) in enumerate(zip(systems, ends)):
        got = recorded.get(k, end)
        points.append(failed_point(system, got, sweep="fixed", value=math.nan) if isinstance(got, Exception) else
                      stopped_early(point_of_samples(system, got[1], sweep="fixed", value=math.nan,
                                                     settings=settings, ss=ss, cs=cs), end[2], ss.transient))
    return points


def periods_in_lanes(systems: Sequence[System], starts: Sequence, count: int, *, per: int, settings: Settings,
                     bound: float, keep: bool, what: str, stop: EarlyStop | None = None
                     ) -> list[tuple[np.ndarray, np.ndarray | None, int] | Divergent | IntegrationError]:
    """Each lane's ``(state, samples, periods run)`` after ``count`` forcing periods (its own system's period), in
    calls of ``per`` periods from phase 0: with ``keep`` the samples are its state at each period's end, else
    ``None``. With ``stop`` (not with ``keep``) each lane's transient stops early by that rule, as
    :func:`~gearsym.analysis.transient.run_transient` stops it, and a stopped lane's samples are its record.
    Or why the lane stopped: a ``Divergent`` (the largest entry beyond ``bound`` after a call, said with
    ``what``, which may name ``{done}``: the periods run) or the :class:`IntegrationError` of the call."""
    if keep and stop is not None:
        raise ValueError("periods_in_lanes: keep and stop exclude each other")
    spp = period_steps(systems[0], settings) if systems else settings.steps
    if any(period_steps(s, settings) != spp for s in systems):
        raise ValueError("periods_in_lanes: the systems' forcing periods need the same grid steps")
    ys = [np.array(y, dtype=float) for y in starts]
    samples = [np.empty((count, s.n_state)) if keep else None for s in systems]
    windows = [np.empty((0, s.n_state)) for s in systems]
    out: list = [None] * len(systems)
    live = list(range(len(systems)))
    done = checked = 0
    while done < count and live:
        m = min(per, count - done)
        flows = lane_flows([systems[k] for k in live], [ys[k] for k in live],
                           [(0.0, m * systems[k].forcing_period) for k in live], steps=m * spp,
                           settings=settings, record=keep or stop is not None, record_every=spp)
        still = []
        for k, f in zip(live, flows):
            if isinstance(f, IntegrationError):
                out[k] = f
                continue
            ys[k] = f.y
            if keep or stop is not None:
                ends = f.samples[1:]
                if keep:
                    samples[k][done:done + m] = ends
                else:
                    windows[k] = stop.slide(windows[k], ends)
            if (why := bound_problem(samples[k][done:done + m] if keep else f.y, bound,
                                     what.format(done=done + m))) is not None:
                out[k] = why
                continue
            still.append(k)
        live = still
        done += m
        if stop is not None and done < count and stop.due(done, checked):
            checked = done
            live = _stop_repeating(live, systems, ys, windows, out, stop, count=count, done=done, per=per,
                                   settings=settings, bound=bound)
    for k in live:
        out[k] = (ys[k], samples[k], done)
    return out


def _stop_repeating(live: list[int], systems, ys, windows, out: list, stop: EarlyStop, *, count: int, done: int,
                    per: int, settings: Settings, bound: float) -> list[int]:
    """The lanes of ``live`` that go on. Those whose window repeats stop, as
    :func:`~gearsym.analysis.transient.stop_at` stops a run: their periods more run in lanes (grouped by how many)
    and their ``(state, record, periods run)`` put in ``out``."""
    going, stopping = [], {}
    for k in live:
        if n := stop.period(windows[k]):
            stopping.setdefault(stop.extra(count=count, done=done, n=n), []).append(k)
        else:
            going.append(k)
    for more, group in stopping.items():
        ends = (periods_in_lanes([systems[k] for k in group], [ys[k] for k in group], more, per=per,
                                 settings=settings, bound=bound, keep=True, what=stop.after_stop(done))
                if more else [(ys[k], None, 0) for k in group])
        for k, end in zip(group, ends):
            out[k] = end if isinstance(end, Exception) else (
                end[0], windows[k] if end[1] is None else stop.slide(windows[k], end[1]), done + more)
    return going


__all__ = ["TASK_BLOCKS", "periods_in_lanes", "points_in_lanes", "task_blocks", "uses_lanes"]
