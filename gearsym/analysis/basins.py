"""Basins of attraction: which attractor each start on a grid of two states reaches.

Every cell of the grid is a start state: the two grid states take the
cell's values, every other state its value in ``y0`` (rest, zeros, by
default). Each start is integrated for ``transient`` forcing periods, then
``record`` stroboscopic samples (at forcing phase 0) are taken and the motion
is labelled (:func:`gearsym.analysis.sweep.sweep_point`, which uses
:func:`gearsym.analysis.classify.classify` and the Lyapunov exponent for a
motion with no period).

A periodic motion of period ``n`` is then identified by shooting from the
end state (:func:`gearsym.analysis.shooting.shoot`, ``multiple = n``): the
orbit's *cycle* is its ``n`` stroboscopic points ``y*, phi_T(y*), ...,
phi_{(n-1)T}(y*)``. Two cells reach the same periodic attractor when their
cycles agree, point by point up to a cyclic shift (the same orbit seen from
another of its points), within ``match_tol (1 + max |cycle|)``. If shooting
does not converge, the recorded samples' last ``n`` points are the cycle.
Chaotic motion, divergence and each other label (``quasi-periodic``,
``unresolved``, ``failed``) are classes of their own.

The cells run through :class:`~gearsym.engine.executor.Executor` (in chunks
of cells per task), so several worker processes share the grid. On the C
backend each task is a block of cells (:func:`~gearsym.analysis.lanes.task_blocks`) whose
transients and samples are integrated in lanes (:func:`settle_lanes`, in the
same integrator calls as :func:`settle`'s, so the same map); ``lanes=False``
runs one :func:`settle` per task.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from gearsym.analysis.classify import ClassifySettings
from gearsym.analysis.lyapunov import start_state
from gearsym.analysis.plane import Axis
from gearsym.analysis.progress import progress_bar
from gearsym.analysis.shooting import ShootingSettings, forcing_period_of, shoot
from gearsym.analysis.lanes import points_in_lanes, task_blocks, uses_lanes
from gearsym.analysis.sweep import SweepSettings, sweep_point
from gearsym.compile.system import System
from gearsym.engine.arguments import require_system
from gearsym.engine.executor import Executor
from gearsym.engine.integrate import flow, steps_for
from gearsym.engine.settings import Settings, check_fields, check_types
from gearsym.errors import IntegrationError, Interrupted, ParameterError, SettingsError

MAX_CELLS = 1_000_000


@dataclass(frozen=True)
class BasinSettings:
    """Per-cell work of a basin map and the matching tolerance (validated).

    Attributes
    ----------
    transient : int
        Forcing periods integrated from each start before recording (default 300).
    record : int
        Stroboscopic samples recorded and classified (default 32).
    lyapunov_periods : int
        Periods of tangent dynamics for a motion with no period (0: none; such a cell is ``unresolved``).
    settle : int
        Forcing periods, at most, that a motion with neither a period nor chaos is integrated further.
    bound : float
        A state whose largest entry exceeds this is ``divergent``.
    match_tol : float
        Two cycles are the same attractor when they agree within ``match_tol (1 + max |cycle|)``.
    stop_early : bool
        Stop a start's transient once its last ``record`` stroboscopic samples repeat with a period up to the
        classifier's ``max_period`` to a thousandth of its ``period_tol``
        (:class:`~gearsym.analysis.transient.EarlyStop`, checked once ``record`` periods have run, then at
        the end of the first call after every ``min(record, 32)`` periods; then run on to the phase where the
        whole transient ends); default on. Off: always the whole ``transient``.
    progress : bool
        A progress bar on a terminal.
    """

    transient: int = 300
    record: int = 32
    lyapunov_periods: int = 300
    settle: int = 1000
    bound: float = 1e6
    match_tol: float = 1e-5
    stop_early: bool = True
    progress: bool = False

    def __post_init__(self) -> None:
        problems: list[str] = []
        check_fields(problems, {f.name: getattr(self, f.name) for f in fields(self)}, {
            "transient": ("whole", 0, 10**8), "record": ("whole", 2, 10**6), "lyapunov_periods": ("whole", 0, 10**8),
            "settle": ("whole", 0, 10**8), "bound": ("positive",), "match_tol": ("positive", 1.0),
            "stop_early": ("flag",), "progress": ("flag",)})
        if isinstance(self.lyapunov_periods, int) and 0 < self.lyapunov_periods < 20:
            problems.append(f"lyapunov_periods = {self.lyapunov_periods}: at least 20, or 0 for none")
        if problems:
            raise SettingsError(problems)

    def sweep(self) -> SweepSettings:
        """The per-start work as a fixed-start sweep point's settings."""
        return SweepSettings(transient=self.transient, record=self.record, lyapunov_periods=self.lyapunov_periods,
                             settle=self.settle, bound=self.bound, mesh_quantities=False,
                             stop_early=self.stop_early)


@dataclass(frozen=True)
class Outcome:
    """Where one start went: the motion label and period, its end state, and the cycle when periodic.

    ``shooting_state`` is the converged shooting state (``None`` when the
    motion is not periodic or shooting failed); ``cycle`` the orbit's ``n``
    stroboscopic points (from shooting, else from the samples).
    """

    label: str
    period: int
    reason: str
    end_state: np.ndarray = field(repr=False)
    shooting_state: np.ndarray | None = field(default=None, repr=False)
    cycle: np.ndarray | None = field(default=None, repr=False)
    stable: bool | None = None


@dataclass(frozen=True)
class Attractor:
    """One attractor of a basin map.

    Attributes
    ----------
    index : int
        Its number in the map (``BasinMap.index`` holds these).
    label : str
        ``period-n``, ``chaotic``, ``divergent``, ``quasi-periodic``, ``unresolved`` or ``failed``.
    period : int
        ``n`` for a periodic attractor, else 0.
    state : ndarray
        A representative state, of the first cell that reached it: its shooting state when a periodic orbit was
        shot (a point of the attractor), else its end state.
    shooting_state : ndarray or None
        The shooting state at forcing phase 0 (periodic and converged only).
    cycle : ndarray or None
        The ``n`` stroboscopic points of a periodic attractor, shape ``(n, n_state)``.
    stable : bool or None
        Floquet stability of the shot orbit.
    cells : int
        How many cells reach it.
    """

    index: int
    label: str
    period: int
    state: np.ndarray = field(repr=False)
    shooting_state: np.ndarray | None = field(default=None, repr=False)
    cycle: np.ndarray | None = field(default=None, repr=False)
    stable: bool | None = None
    cells: int = 0

    @property
    def name(self) -> str:
        """``A1: period-2 (stable)`` and the like, for legends and summaries."""
        extra = {True: " (stable)", False: " (unstable)", None: ""}[self.stable]
        return f"A{self.index}: {self.label}{extra}"


@dataclass(frozen=True)
class BasinMap:
    """A basin map: the grid, the attractor index of every cell, and the attractors.

    ``index[iy, ix]`` is the attractor reached from the start with
    ``names[0] = xs[ix]``, ``names[1] = ys[iy]`` (``-1``: not computed, after
    an interruption).
    """

    names: tuple[str, str]
    xs: np.ndarray
    ys: np.ndarray
    index: np.ndarray
    attractors: tuple[Attractor, ...]
    base: np.ndarray
    state_names: tuple[str, ...]
    match_tol: float
    complete: bool = True
    reasons: np.ndarray | None = field(default=None, repr=False)
    """Why each cell got its label (``Outcome.reason``; ``""`` where not computed), shaped like ``index``."""

    def cell_of(self, state) -> tuple[int, int]:
        """``(ix, iy)`` of the cell whose centre is nearest to ``state``'s two grid states."""
        i, j = (self.state_names.index(n) for n in self.names)
        state = np.asarray(state, dtype=float)
        return int(np.argmin(np.abs(self.xs - state[i]))), int(np.argmin(np.abs(self.ys - state[j])))

    def which(self, outcome: Outcome) -> int | None:
        """The index of the attractor that ``outcome`` reached, or ``None`` if it is none of them."""
        for a in self.attractors:
            if _same(a, outcome, self.match_tol):
                return a.index
        return None

    def columns(self) -> list[str]:
        return ["ix", "iy", *self.names, "attractor", "label", "period", "reason"]

    def rows(self) -> list[list]:
        out = []
        by_index = {a.index: a for a in self.attractors}
        for iy, yv in enumerate(self.ys):
            for ix, xv in enumerate(self.xs):
                k = int(self.index[iy, ix])
                a = by_index.get(k)
                reason = "" if self.reasons is None else str(self.reasons[iy, ix])
                out.append([ix, iy, float(xv), float(yv), k, "" if a is None else a.label, 0 if a is None else a.period,
                            reason])
        return out

    def to_frame(self):
        """The map as a pandas DataFrame, one row per cell (:meth:`columns`: ``ix``, ``iy``, the two states,
        ``attractor``, ``label``, ``period``). Needs pandas (the ``export`` extra)."""
        from gearsym.io.export import table_frame

        return table_frame(self.columns(), self.rows())

    def to_xarray(self):
        """The map as an xarray Dataset on the dimensions (``names[1]``, ``names[0]``), the start values as
        coordinates: ``attractor`` (-1 for a cell not computed), ``label`` and ``period`` of each cell. Needs
        xarray (the ``export`` extra).

        Examples
        --------
        >>> a = Attractor(0, "period-2", 2, np.zeros(2), cells=3)
        >>> m = BasinMap(("x", "v"), np.array([-1.0, 0.0, 1.0]), np.array([0.5, 1.5]),
        ...              np.array([[0, 0, -1], [0, -1, -1]]), (a,), np.zeros(2), ("x", "v"), 1e-5, False)
        >>> ds = m.to_xarray()
        >>> ds["label"].sel(x=-1.0, v=1.5).item(), int(ds["attractor"].sel(x=1.0, v=0.5))
        ('period-2', -1)
        """
        from gearsym.io.export import require

        xr = require("xarray")
        by_index = {a.index: a for a in self.attractors}
        labels = np.array([[by_index[k].label if k in by_index else "" for k in row] for row in self.index.tolist()],
                          dtype=str).reshape(self.index.shape)
        periods = np.array([[by_index[k].period if k in by_index else 0 for k in row] for row in self.index.tolist()],
                           dtype=int).reshape(self.index.shape)
        dims = (self.names[1], self.names[0])
        return xr.Dataset({"attractor": (dims, self.index), "label": (dims, labels), "period": (dims, periods)},
                          coords={self.names[1]: self.ys, self.names[0]: self.xs})

    def meta(self) -> dict:
        """The attractors and the grid, for a table's sidecar."""
        def vec(v):
            return None if v is None else [float(x) for x in np.ravel(v)]
        return {"grid": {n: {"start": float(v[0]), "stop": float(v[-1]), "count": len(v)}
                         for n, v in zip(self.names, (self.xs, self.ys))},
                "base_state": vec(self.base), "state_names": list(self.state_names), "match_tol": self.match_tol,
                "complete": self.complete,
                "attractors": [{"index": a.index, "label": a.label, "period": a.period, "cells": a.cells,
                                "stable": a.stable, "state": vec(a.state), "shooting_state": vec(a.shooting_state),
                                "cycle": None if a.cycle is None else [vec(p) for p in a.cycle]}
                               for a in self.attractors]}


def _cycle_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest max-norm distance between two cycles of equal length over the cyclic shifts of ``b``."""
    return min(float(np.max(np.abs(a - np.roll(b, k, axis=0)))) for k in range(len(b)))


def _same(a: Attractor, o: Outcome, tol: float) -> bool:
    if a.label != o.label or a.period != o.period:
        return False
    if a.cycle is None or o.cycle is None:
        return a.period == 0   # the non-periodic classes: one each
    scale = 1.0 + max(float(np.max(np.abs(a.cycle))), float(np.max(np.abs(o.cycle))))
    return _cycle_distance(a.cycle, o.cycle) <= tol * scale


def cycle_of(system: System, state, period: int, settings: Settings) -> np.ndarray:
    """The ``period`` stroboscopic points of the orbit through ``state`` (one forcing period apart)."""
    T = forcing_period_of(system)
    points = [np.array(state, dtype=float)]
    for _ in range(period - 1):
        points.append(flow(system, points[-1], 0.0, T, steps=steps_for(system, T, settings), settings=settings).y)
    return np.array(points)


def minimal_period(cycle: np.ndarray, tol: float) -> int:
    """The smallest ``d`` dividing ``len(cycle)`` such that the cycle repeats every ``d`` points within
    ``tol (1 + max |cycle|)``.

    Examples
    --------
    >>> minimal_period(np.array([[1.0, 0.0], [2.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), 1e-9)
    2
    """
    n = len(cycle)
    scale = tol * (1.0 + float(np.max(np.abs(cycle))))
    for d in range(1, n):
        if n % d == 0 and float(np.max(np.abs(cycle - np.roll(cycle, d, axis=0)))) <= scale:
            return d
    return n


def settle(system: System, y0, *, settings: Settings = Settings(), bs: BasinSettings = BasinSettings(),
           cs: ClassifySettings = ClassifySettings()) -> Outcome:
    """Where the start ``y0`` goes: integrate, classify and, if periodic, shoot from the end state.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> o = settle(s, [1.0, 0.0], bs=BasinSettings(transient=200, record=4))
    >>> o.label, o.period, o.stable
    ('period-1', 1, True)
    """
    point = sweep_point(system, start_state(system, y0), sweep="fixed", value=math.nan, settings=settings,
                        ss=bs.sweep(), cs=cs)
    return _outcome_of(system, point, settings, bs)


def settle_lanes(system: System | Sequence[System], starts, *, settings: Settings = Settings(),
                 bs: BasinSettings = BasinSettings(), cs: ClassifySettings = ClassifySettings()) -> list[Outcome]:
    """:func:`settle` of each start, the transients and the recorded samples of all of them run in lanes
    (:func:`gearsym.analysis.lanes.points_in_lanes`, the same integrator calls as :func:`settle`'s, so the same
    outcomes), the rest (the motion's label, the shooting) per start. ``system`` may be one system per start
    (one compiled model at several parameter points: a chart's regions).

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> [o.label for o in settle_lanes(s, [[1.0, 0.0], [0.0, 2.0]], bs=BasinSettings(transient=200, record=4))]
    ['period-1', 'period-1']
    """
    systems = list(system) if isinstance(system, Sequence) else [system] * len(starts)
    if len(systems) != len(starts):
        raise SettingsError(f"settle_lanes needs one system per start ({len(starts)}), not {len(systems)}")
    points = points_in_lanes(systems, [start_state(s, y0) for s, y0 in zip(systems, starts)], settings=settings,
                             ss=bs.sweep(), cs=cs)
    return [_outcome_of(s, point, settings, bs) for s, point in zip(systems, points)]


def _outcome_of(system: System, point, settings: Settings, bs: BasinSettings) -> Outcome:
    """Where a start went from its labelled point: shooting from its end state when periodic."""
    motion = point.motion
    n = motion.period if motion.label.startswith("period-") else 0
    if not n:
        return Outcome(motion.label, 0, motion.reason, point.final_state)
    orbit = shoot(system, point.final_state, multiple=n, settings=settings, shooting=ShootingSettings(),
                  amplitude=False)
    if orbit.converged and np.linalg.norm(orbit.state - point.final_state) <= 1e-3 * (
            1 + np.linalg.norm(point.final_state)):
        try:
            cycle = cycle_of(system, orbit.state, n, settings)
        except IntegrationError:
            cycle = None
        if cycle is not None:
            d = minimal_period(cycle, bs.match_tol)
            if d < n:   # the samples had not settled: the orbit shot is of a shorter period
                return Outcome(f"period-{d}", d, f"{motion.reason}; the orbit shot from the end state has period "
                               f"{d}", point.final_state, orbit.state, cycle[:d], orbit.stable)
            return Outcome(motion.label, n, motion.reason, point.final_state, orbit.state, cycle, orbit.stable)
    return Outcome(motion.label, n, f"{motion.reason}; shooting from the end state: {orbit.reason}",
                   point.final_state, None, point.samples[-n:], None)


def _cell(shared: tuple, item: tuple) -> Outcome:
    """The executor's task: one start."""
    system, settings, bs, cs, base, i, j = shared
    _, xv, yv = item
    y0 = np.array(base, dtype=float)
    y0[i], y0[j] = xv, yv
    return settle(system, y0, settings=settings, bs=bs, cs=cs)


def _block(shared: tuple, block: tuple) -> list[Outcome]:
    """The executor's task on the C backend: a block of starts, in lanes."""
    system, settings, bs, cs, base, i, j = shared
    starts = []
    for _, xv, yv in block:
        y0 = np.array(base, dtype=float)
        y0[i], y0[j] = xv, yv
        starts.append(y0)
    return settle_lanes(system, starts, settings=settings, bs=bs, cs=cs)


def _axis(system: System, spec, which: str, problems: list[str]) -> Axis | None:
    try:
        name, a, b, count = spec
    except (TypeError, ValueError):
        problems.append(f"{which} must be (state, start, stop, count), not {spec!r}")
        return None
    if name not in system.state_names:
        problems.append(f"{which}: {name!r} is not a state of this model (states: {', '.join(system.state_names)})")
    try:
        axis = Axis(str(name), a, b, count)
    except SettingsError as err:
        problems += [f"{which}: {p}" for p in err.problems]
        return None
    if axis.count > 1 and axis.start == axis.stop:
        problems.append(f"{which}: start and stop must differ for {axis.count} cells")
    return axis


def basins(system: System, *, grid: Sequence, y0=None, settings: Settings = Settings(),
           bs: BasinSettings = BasinSettings(), cs: ClassifySettings = ClassifySettings(),
           executor: Executor | None = None, on_cell: Callable[[int, Outcome], None] | None = None,
           lanes: bool = True) -> BasinMap:
    """The basin map of ``system`` (at its own parameters) over a grid of two states.

    Parameters
    ----------
    system : System
        A forced model.
    grid : ((str, float, float, int), (str, float, float, int))
        ``(state, start, stop, count)`` for the horizontal and the vertical axis.
    y0 : array_like, optional
        The values of the other states (rest, zeros, by default); its entries
        for the two grid states are ignored.
    settings, bs, cs
        Integration, per-cell work and matching, and the motion labels' tolerances.
    executor : Executor, optional
        Where the cells run (default: this process).
    on_cell : callable, optional
        Called with ``(cell number, outcome)`` as each cell arrives, in grid order.
    lanes : bool
        On the C backend, hand the executor blocks of starts (:func:`~gearsym.analysis.lanes.task_blocks`), each block's
        transients and samples integrated in lanes (:func:`settle_lanes`); ``False``: one start per task
        (:func:`settle`), the scalar path. The two give the same map.

    Raises
    ------
    Interrupted
        Ctrl-C: ``partial`` holds the map of the cells finished (the others ``-1``).

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> m = basins(s, grid=(("x", -1, 1, 2), ("xd", -1, 1, 2)), bs=BasinSettings(transient=200, record=4))
    >>> [a.name for a in m.attractors], m.index.tolist()
    (['A0: period-1 (stable)'], [[0, 0], [0, 0]])
    """
    require_system(system)
    forcing_period_of(system)
    problems: list[str] = []
    check_types(problems, [("settings", settings, Settings), ("bs", bs, BasinSettings),
                           ("cs", cs, ClassifySettings), ("executor", executor, (Executor, None))])
    if not isinstance(lanes, bool):
        problems.append(f"lanes must be True or False, not {lanes!r}")
    if on_cell is not None and not callable(on_cell):
        problems.append(f"on_cell must be a function of (cell number, outcome), not {on_cell!r}")
    x = y = None
    if isinstance(grid, (str, bytes)) or not isinstance(grid, Sequence) or len(grid) != 2:
        problems.append(f"grid must be two (state, start, stop, count) axes, not {grid!r}")
    else:
        x, y = (_axis(system, spec, which, problems) for spec, which in zip(grid, ("the first grid axis",
                                                                                    "the second grid axis")))
    if x is not None and y is not None:
        if x.param == y.param:
            problems.append(f"the two grid axes are the same state {x.param!r}")
        elif x.count * y.count > MAX_CELLS:
            problems.append(f"the grid has {x.count * y.count} cells, more than {MAX_CELLS}")
    try:
        base = start_state(system, y0)
    except ParameterError as err:
        problems += [f"y0: {p}" for p in err.problems]
    if problems:
        raise SettingsError(problems)
    i, j = system.state_names.index(x.param), system.state_names.index(y.param)
    xs, ys = np.array(x.values()), np.array(y.values())
    items = [(iy * len(xs) + ix, float(xv), float(yv)) for iy, yv in enumerate(ys) for ix, xv in enumerate(xs)]
    index = np.full((len(ys), len(xs)), -1, dtype=int)
    reasons = np.full((len(ys), len(xs)), "", dtype=object)
    found: list[Attractor] = []
    executor = executor or Executor()

    def value(complete: bool) -> BasinMap:
        return BasinMap((x.param, y.param), xs, ys, index.copy(), tuple(found), base, system.state_names,
                        bs.match_tol, complete, reasons.copy())

    try:
        with progress_bar(len(items), enabled=bs.progress, desc="basins", unit="cell") as bar:
            shared = (system, settings, bs, cs, tuple(base), i, j)
            if lanes and uses_lanes(system):   # blocks of LANES starts (or a few) per task, in lanes
                blocks = task_blocks(items, executor.workers)
                arrived = (pair for block, outcomes in zip(blocks, executor.map(_block, blocks, shared=shared))
                           for pair in zip(outcomes, block))
            else:
                arrived = zip(executor.map(_cell, items, shared=shared), items)
            for outcome, (k, _, _) in arrived:   # read to its end
                index.flat[k] = _assign(found, outcome, bs.match_tol)
                reasons.flat[k] = outcome.reason
                if on_cell is not None:
                    on_cell(k, outcome)
                bar.update()
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted: {int(np.sum(index >= 0))} of {len(items)} cells done",
                          partial=value(False)) from None
    return value(True)


def _assign(found: list[Attractor], outcome: Outcome, tol: float) -> int:
    """The index of the attractor ``outcome`` reached; a new one is appended to ``found``."""
    for k, a in enumerate(found):
        if _same(a, outcome, tol):
            found[k] = Attractor(a.index, a.label, a.period, a.state, a.shooting_state, a.cycle, a.stable,
                                 a.cells + 1)
            return a.index
    on = outcome.end_state if outcome.shooting_state is None else outcome.shooting_state   # on the attractor
    found.append(Attractor(len(found), outcome.label, outcome.period, on, outcome.shooting_state,
                           outcome.cycle, outcome.stable, 1))
    return len(found) - 1


__all__ = ["Attractor", "BasinMap", "BasinSettings", "Outcome", "basins", "cycle_of", "minimal_period", "settle",
           "settle_lanes"]
