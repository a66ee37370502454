"""Parameter planes: a quantity of the long-time motion over a grid of two parameters.

Every point of the grid starts from the same state (fixed-start mode), runs
``transient`` forcing periods, then ``record`` more, and gives:

* ``period``: the motion's period in forcing periods, read from the
  stroboscopic samples (the state once per forcing period) after the
  transient: the smallest ``p <= max_period`` with ``y[k + p] = y[k]`` for
  every recorded ``k``, within ``tol`` relative to the size of the samples.
  No such ``p``: ``nan``, labelled ``aperiodic`` (quasi-periodic, chaotic,
  or still settling);
* ``lambda1``: the largest Lyapunov exponent, per unit of the model's time,
  from one tangent vector carried through the recorded periods with the
  monodromy of each period (saltation included) and renormalised after each
  one: ``lambda1 = sum(log |Phi_k v_k|) / (record * T)``.

Each point also carries a motion label: ``period-p``, ``aperiodic``, or the
status of an integration that failed there (``diverged``, ``sliding``,
``chattering``, ...), with ``nan`` as its value. The points are independent
tasks of an :class:`~gearsym.engine.executor.Executor`, so they run in
parallel and give the same bits wherever they run.

These minimal routines stand in until ``gearsym/analysis/classify.py`` (motion
labels) and ``gearsym/analysis/lyapunov.py`` exist; the plane should then use
them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields
from numbers import Integral, Real

import numpy as np

from gearsym.analysis.shooting import forcing_period_of
from gearsym.compile.system import System
from gearsym.engine.executor import Executor
from gearsym.engine.integrate import flow
from gearsym.engine.settings import Settings
from gearsym.errors import IntegrationError, ParameterError, SettingsError

QUANTITIES = ("period", "lambda1")
MAX_POINTS = 1_000_000
MAX_PERIODS = 10**7


@dataclass(frozen=True)
class Axis:
    """One axis of a plane: ``count`` equally spaced values of ``param`` from ``start`` to ``stop``.

    Examples
    --------
    >>> Axis("omega", 1.0, 2.0, 3).values()
    [1.0, 1.5, 2.0]
    """

    param: str
    start: float
    stop: float
    count: int

    def __post_init__(self) -> None:
        problems = []
        if not isinstance(self.param, str) or not self.param:
            problems.append(f"an axis names a parameter, not {self.param!r}")
        for name in ("start", "stop"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                problems.append(f"the {self.param} axis {name} must be a finite number, not {value!r}")
        if isinstance(self.count, bool) or not isinstance(self.count, Integral) or not 1 <= self.count <= MAX_POINTS:
            problems.append(f"the {self.param} axis needs a whole number of points in [1, {MAX_POINTS}], "
                            f"not {self.count!r}")
        if problems:
            raise SettingsError(problems)

    def values(self) -> list[float]:
        """The axis values (``start`` alone for one point); exact ends."""
        if self.count == 1:
            return [float(self.start)]
        values = [float(v) for v in np.linspace(self.start, self.stop, self.count)]
        values[-1] = float(self.stop)
        return values


@dataclass(frozen=True)
class PlaneSettings:
    """What each point computes, and how long it runs.

    Attributes
    ----------
    quantity : {"period", "lambda1"}
    transient : int
        Forcing periods run before anything is recorded.
    record : int
        Forcing periods recorded (stroboscopic samples; tangent dynamics for ``lambda1``).
    max_period : int
        The longest period (in forcing periods) recognised.
    tol : float
        Relative tolerance of the period test.
    start : tuple of float or None
        The state every point starts from; default the zero state.
    """

    quantity: str = "period"
    transient: int = 500
    record: int = 100
    max_period: int = 16
    tol: float = 1e-6
    start: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        problems = []
        if self.quantity not in QUANTITIES:
            problems.append(f"quantity = {self.quantity!r} is not one of {', '.join(QUANTITIES)}")
        for name, lo in (("transient", 0), ("record", 1), ("max_period", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Integral) or not lo <= value <= MAX_PERIODS:
                problems.append(f"{name} must be a whole number in [{lo}, {MAX_PERIODS}], not {value!r}")
        if not problems and self.max_period > self.record:
            problems.append(f"max_period = {self.max_period} needs at least as many recorded periods, "
                            f"not record = {self.record}")
        if isinstance(self.tol, bool) or not isinstance(self.tol, Real) or not (0 < self.tol < 1):
            problems.append(f"tol must be a number in (0, 1), not {self.tol!r}")
        if self.start is not None:
            try:
                values = tuple(float(v) for v in self.start)
            except (TypeError, ValueError):
                values = None
            if values is None or not all(math.isfinite(v) for v in values):
                problems.append(f"start must be finite numbers, not {self.start!r}")
            else:
                object.__setattr__(self, "start", values)
        if problems:
            raise SettingsError(problems)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class PlanePoint:
    """One computed point: its place in the grid, its parameter values, the quantity and the motion label."""

    index: int
    ix: int
    iy: int
    x: float
    y: float
    value: float
    label: str


def grid(x: Axis, y: Axis) -> list[tuple[int, int, int, float, float]]:
    """``(index, ix, iy, x, y)`` of every point, ``x`` fastest: ``index = iy * x.count + ix``."""
    xs, ys = x.values(), y.values()
    return [(iy * len(xs) + ix, ix, iy, xv, yv) for iy, yv in enumerate(ys) for ix, xv in enumerate(xs)]


def stroboscopic_period(samples: np.ndarray, *, max_period: int, tol: float) -> int | None:
    """The smallest ``p <= max_period`` with ``samples[k + p] == samples[k]`` within ``tol``, else ``None``.

    Examples
    --------
    >>> s = np.array([[1.0], [2.0], [1.0], [2.0], [1.0]])
    >>> stroboscopic_period(s, max_period=3, tol=1e-9)
    2
    """
    samples = np.asarray(samples, dtype=float)
    scale = 1.0 + float(np.max(np.abs(samples))) if samples.size else 1.0
    for p in range(1, min(max_period, len(samples) - 1) + 1):
        if float(np.max(np.abs(samples[p:] - samples[:-p]))) <= tol * scale:
            return p
    return None


def evaluate(system: System, settings: Settings, plane: PlaneSettings) -> tuple[float, str]:
    """``(value, label)`` of the plane's quantity for ``system`` (its own parameters), from the fixed start."""
    T = forcing_period_of(system)
    n = system.n_state
    y = np.zeros(n) if plane.start is None else np.array(plane.start, dtype=float)
    steps = settings.steps
    try:
        if plane.transient:
            y = flow(system, y, 0.0, plane.transient * T, steps=plane.transient * steps, settings=settings).y
        if plane.quantity == "period":
            out = flow(system, y, 0.0, plane.record * T, steps=plane.record * steps, settings=settings, record=True)
            strobe = out.samples[::steps]
            lyapunov = None
        else:
            strobe, lyapunov = _tangent_periods(system, y, T, settings, plane.record)
    except IntegrationError as err:
        return math.nan, err.status or "failed"
    p = stroboscopic_period(strobe, max_period=plane.max_period, tol=plane.tol)
    label = "aperiodic" if p is None else f"period-{p}"
    if plane.quantity == "period":
        return (math.nan if p is None else float(p)), label
    return lyapunov, label


def _tangent_periods(system: System, y: np.ndarray, T: float, settings: Settings,
                     record: int) -> tuple[np.ndarray, float]:
    """Stroboscopic samples and ``lambda1`` over ``record`` periods: one tangent vector, renormalised each period."""
    n = system.n_state
    v = np.ones(n) / math.sqrt(n)
    strobe = np.empty((record + 1, n))
    strobe[0] = y
    total = 0.0
    for k in range(record):
        out = flow(system, y, 0.0, T, steps=settings.steps, settings=settings, variational=True)
        y = out.y
        strobe[k + 1] = y
        v = out.monodromy @ v
        size = float(np.linalg.norm(v))
        if not (math.isfinite(size) and size > 0):
            return strobe, math.nan
        total += math.log(size)
        v /= size
    return strobe, total / (record * T)


def _point(shared: tuple, item: tuple) -> PlanePoint:
    """The executor's task: one grid point."""
    system, xparam, yparam, settings, plane = shared
    index, ix, iy, xv, yv = item
    value, label = evaluate(system.with_params(**{xparam: xv, yparam: yv}), settings, plane)
    return PlanePoint(index, ix, iy, xv, yv, value, label)


def check_plane(system: System, x: Axis, y: Axis) -> None:
    """Every problem of the plane before computing: unknown or repeated parameters, ends outside their domains.

    Raises
    ------
    ParameterError
        One line per problem.
    """
    problems = []
    if x.param == y.param:
        problems.append(f"the two axes vary the same parameter '{x.param}'")
    for axis, which in ((x, "--x"), (y, "--y")):
        if axis.param not in system.param_names:
            problems.append(f"{which} '{axis.param}' is not a parameter of this model "
                            f"(parameters: {', '.join(system.param_names)})")
    if problems:
        raise ParameterError(problems)
    for xv in (x.start, x.stop):
        for yv in (y.start, y.stop):
            try:
                at = system.with_params(**{x.param: xv, y.param: yv})
            except ParameterError as err:
                problems += [f"at {x.param} = {xv:g}, {y.param} = {yv:g}: {p}" for p in err.problems]
                continue
            if at.forcing_period is None:
                problems.append(f"at {x.param} = {xv:g}, {y.param} = {yv:g}: the model has no forcing period; "
                                "a plane samples the motion once per forcing period")
    if problems:
        raise ParameterError(list(dict.fromkeys(problems)))


def parameter_plane(system: System, x: Axis, y: Axis, *, settings: Settings = Settings(),
                    plane: PlaneSettings = PlaneSettings(), executor: Executor = Executor(),
                    done: Iterable[int] = (), on_point: Callable[[PlanePoint], None] | None = None,
                    ) -> list[PlanePoint]:
    """Compute the plane's points, except those whose index is in ``done``; return them in grid order.

    Parameters
    ----------
    system : System
        The model; its other parameters stay as they are.
    x, y : Axis
    settings : Settings
        Integration settings (``steps`` per forcing period).
    plane : PlaneSettings
    executor : Executor
        Where the points run.
    done : iterable of int
        Indices already computed (a resumed run): skipped.
    on_point : callable, optional
        Called with each point as it arrives, in grid order (to write it at once).

    Raises
    ------
    ParameterError
        See :func:`check_plane`.
    """
    for value, kind in ((settings, Settings), (plane, PlaneSettings), (executor, Executor)):
        if not isinstance(value, kind):
            raise SettingsError(f"expected a {kind.__name__}, not {value!r}")
    check_plane(system, x, y)
    if plane.start is not None and len(plane.start) != system.n_state:
        raise SettingsError(f"start must have {system.n_state} entries ({', '.join(system.state_names)}), "
                            f"not {len(plane.start)}")
    skip = set(done)
    items = [item for item in grid(x, y) if item[0] not in skip]
    points = []
    for point in executor.map(_point, items, shared=(system, x.param, y.param, settings, plane)):
        if on_point is not None:
            on_point(point)
        points.append(point)
    return points
