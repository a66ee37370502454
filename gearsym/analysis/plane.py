"""Parameter planes: a quantity of the long-time motion over a grid of two parameters.

Every point of the grid starts from the same state (fixed-start mode) and is
one point of a bifurcation diagram (:func:`gearsym.analysis.sweep.sweep_point`):
``transient`` forcing periods are discarded, ``record`` stroboscopic samples
(the state once per forcing period) are kept, and the point gets:

* ``period``: the motion's period in forcing periods, as the motion labels
  read it from the samples (:func:`gearsym.analysis.classify.detect_period`,
  up to ``max_period``, tolerance ``tol``); ``nan`` when there is none;
* ``lambda1``: the largest Lyapunov exponent per unit of the model's time:
  ``log |mu_max| / (n T)`` from the monodromy (saltation included) of a
  period-n orbit, otherwise from one tangent vector carried through
  ``record`` more periods with QR renormalisation
  (:mod:`gearsym.analysis.lyapunov`);
* for a gear train (a model with meshes), the mesh quantities of the motion
  (:func:`gearsym.analysis.gear_quantities.motion_quantities`): over one period
  of its orbit for a periodic motion, over the recorded window for one with no
  period (``nan`` for a failed point). ``dynamic_factor`` is the largest
  ``K_v = max W / W_static`` of the meshes, ``contact_loss`` the largest
  fraction of time out of drive contact, and ``regime`` the most severe impact
  regime, as its index in :data:`~gearsym.analysis.gear_quantities.REGIMES`
  (0 ``no-impact``, 1 ``single-sided``, 2 ``double-sided``). A model without
  meshes is refused (:class:`~gearsym.errors.NoMeshError`).

Each point also carries the motion label of :mod:`gearsym.analysis.classify`
(``period-n``, ``quasi-periodic``, ``chaotic``, ``unresolved``,
``divergent``, ``failed``), with ``nan`` as its value where there is none.
The points are independent tasks of an
:class:`~gearsym.engine.executor.Executor`, so they run in parallel and give
the same bits wherever they run; on the C backend a task is a block of
points (:func:`~gearsym.analysis.lanes.task_blocks`) whose transients and samples are
integrated in lanes (:func:`evaluate_lanes`, the same values as
:func:`evaluate`'s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields
from numbers import Integral, Real

import numpy as np

from gearsym.analysis.classify import ClassifySettings
from gearsym.analysis.gear_quantities import mesh_value
from gearsym.analysis.shooting import forcing_period_of
from gearsym.analysis.lanes import points_in_lanes, task_blocks, uses_lanes
from gearsym.analysis.sweep import SweepSettings, sweep_point
from gearsym.compile.inputs import real_problem
from gearsym.compile.system import System
from gearsym.engine.arguments import require_system
from gearsym.engine.executor import Executor
from gearsym.engine.settings import Settings
from gearsym.errors import ArgumentError, ParameterError, SettingsError

MESH_QUANTITIES = ("dynamic_factor", "contact_loss", "regime")
"""The quantities of a gear train's meshes (a model without meshes has none)."""
QUANTITIES = ("period", "lambda1", *MESH_QUANTITIES)
MAX_POINTS = 1_000_000
MAX_PERIODS = 10**8
"""Forcing periods of a transient at most (as a bifurcation diagram's)."""
MAX_RECORD = 10**6
"""Recorded periods at most (as a bifurcation diagram's)."""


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
            if (problem := real_problem(value)) is not None:
                problems.append(f"the {self.param} axis {name} {problem}")
        if isinstance(self.count, bool) or not isinstance(self.count, Integral) or not 1 <= self.count <= MAX_POINTS:
            problems.append(f"the {self.param} axis needs a whole number of points in [1, {MAX_POINTS}], "
                            f"not {self.count!r}")
        elif self.count == 1 and not problems and float(self.start) != float(self.stop):   # else stop is dropped
            problems.append(f"the {self.param} axis has one point, so its start and stop must be equal, not "
                            f"{float(self.start):g} and {float(self.stop):g}")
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
    quantity : {"period", "lambda1", "dynamic_factor", "contact_loss", "regime"}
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
    stop_early : bool
        Stop a point's transient once its last ``record`` stroboscopic samples repeat with a period up to
        ``max_period`` to a thousandth of ``tol`` (:class:`~gearsym.analysis.transient.EarlyStop`, checked once
        ``record`` periods have run, then at the end of the first call after every ``min(record, 32)`` periods;
        then run on to the phase where the whole transient ends); default on. Off:
        always the whole ``transient``. A point that never repeats runs the whole transient either way.
    """

    quantity: str = "period"
    transient: int = 500
    record: int = 100
    max_period: int = 16
    tol: float = 1e-6
    start: tuple[float, ...] | None = None
    stop_early: bool = True

    def __post_init__(self) -> None:
        problems = []
        if self.quantity not in QUANTITIES:
            problems.append(f"quantity = {self.quantity!r} is not one of {', '.join(QUANTITIES)}")
        for name, lo, hi in (("transient", 0, MAX_PERIODS), ("record", 2, MAX_RECORD), ("max_period", 1, MAX_RECORD)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Integral) or not lo <= value <= hi:
                problems.append(f"{name} must be a whole number in [{lo}, {hi}], not {value!r}")
        if not problems and self.quantity == "lambda1" and self.record < 20:
            problems.append(f"record = {self.record}: lambda1 needs at least 20 recorded periods (one per block "
                            "of its error estimate)")
        if not problems and 2 * self.max_period > self.record:
            problems.append(f"max_period = {self.max_period} needs at least twice as many recorded periods, "
                            f"not record = {self.record}")
        if isinstance(self.tol, bool) or not isinstance(self.tol, Real) or not (0 < self.tol < 1):
            problems.append(f"tol must be a number in (0, 1), not {self.tol!r}")
        if not isinstance(self.stop_early, bool):
            problems.append(f"stop_early must be True or False, not {self.stop_early!r}")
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


def plane_columns(xparam: str, yparam: str, quantity: str) -> list[str]:
    """The columns of a map's table: ``index``, ``ix``, ``iy``, the two parameters, the quantity and ``label``
    (a parameter named like another column gets ``_param``).

    Examples
    --------
    >>> plane_columns("omega", "label", "period")
    ['index', 'ix', 'iy', 'omega', 'label', 'period', 'label_param']
    """
    seen: set[str] = set()
    out = []
    for name in ["index", "ix", "iy", xparam, yparam, quantity, "label"]:
        while name in seen:
            name += "_param"
        seen.add(name)
        out.append(name)
    return out


class PlaneMap(list):
    """The points of a map (a list of :class:`PlanePoint` in grid order), with its axes and its quantity.

    ``to_frame()`` is its table, ``to_xarray()`` its grid.
    """

    def __init__(self, points=(), *, x: Axis, y: Axis, quantity: str):
        super().__init__(points)
        self.x, self.y, self.quantity = x, y, quantity

    def columns(self) -> list[str]:
        return plane_columns(self.x.param, self.y.param, self.quantity)

    def rows(self) -> list[list]:
        return [[p.index, p.ix, p.iy, p.x, p.y, p.value, p.label] for p in self]

    def to_frame(self):
        """The points as a pandas DataFrame, one row per point (:meth:`columns`). Needs pandas (the ``export``
        extra)."""
        from gearsym.io.export import table_frame

        return table_frame(self.columns(), self.rows())

    def to_xarray(self):
        """The map as an xarray Dataset on the dimensions (``y.param``, ``x.param``), their values as
        coordinates: the quantity (NaN at a point not computed) and ``label`` (empty there). Needs xarray (the
        ``export`` extra).

        Examples
        --------
        >>> grid2 = PlaneMap([PlanePoint(0, 0, 0, 1.0, 0.1, 1.0, "period-1"), PlanePoint(1, 1, 0, 2.0, 0.1, 2.0,
        ...                  "period-2")], x=Axis("omega", 1.0, 2.0, 2), y=Axis("F", 0.1, 0.1, 1), quantity="period")
        >>> ds = grid2.to_xarray()
        >>> ds["period"].sel(omega=2.0, F=0.1).item(), ds["label"].sel(omega=1.0, F=0.1).item()
        (2.0, 'period-1')
        """
        from gearsym.io.export import require

        xr = require("xarray")
        values = np.full((self.y.count, self.x.count), np.nan)
        labels = np.full((self.y.count, self.x.count), "", dtype=object)
        for p in self:
            values[p.iy, p.ix], labels[p.iy, p.ix] = p.value, p.label
        dims = (self.y.param, self.x.param)
        return xr.Dataset({self.quantity: (dims, values), "label": (dims, labels.astype(str))},
                          coords={self.y.param: self.y.values(), self.x.param: self.x.values()})


def grid(x: Axis, y: Axis) -> list[tuple[int, int, int, float, float]]:
    """``(index, ix, iy, x, y)`` of every point, ``x`` fastest: ``index = iy * x.count + ix``."""
    xs, ys = x.values(), y.values()
    return [(iy * len(xs) + ix, ix, iy, xv, yv) for iy, yv in enumerate(ys) for ix, xv in enumerate(xs)]


def evaluate(system: System, settings: Settings, plane: PlaneSettings) -> tuple[float, str]:
    """``(value, label)`` of the plane's quantity for ``system`` (its own parameters), from the fixed start.

    One fixed-start point of :func:`gearsym.analysis.sweep.sweep_point`: the
    same transient, samples, exponent and motion label as a bifurcation
    diagram's point, without the settle rule.
    """
    if system.forcing_period is None:
        forcing_period_of(system)  # an autonomous model is refused here, not labelled
    # an aperiodic point (a frequency ratio beyond the denominator limit inside the box) is labelled failed with
    # its reason by sweep_point, as a bifurcation diagram's point is
    ss, cs = _sweep_settings(plane)
    y0 = np.zeros(system.n_state) if plane.start is None else np.array(plane.start, dtype=float)
    point = sweep_point(system, y0, sweep="fixed", value=math.nan, settings=settings, ss=ss, cs=cs)
    return _value_of(point, plane)


def evaluate_lanes(systems: list[System], settings: Settings, plane: PlaneSettings) -> list[tuple[float, str]]:
    """:func:`evaluate` of each system (one compiled model, each at its own parameters), the transients and the
    recorded samples of all of them run in lanes (:func:`gearsym.analysis.lanes.points_in_lanes`: the same
    integrator calls as :func:`evaluate`'s, so the same values), the rest (the exponent, the label) per point."""
    for system in systems:
        if system.forcing_period is None:
            forcing_period_of(system)   # an autonomous model is refused, not labelled (an aperiodic point is failed)
    ss, cs = _sweep_settings(plane)
    y0 = np.zeros(systems[0].n_state) if plane.start is None else np.array(plane.start, dtype=float)
    return [_value_of(point, plane) for point in points_in_lanes(systems, [y0] * len(systems), settings=settings,
                                                                 ss=ss, cs=cs)]


def _sweep_settings(plane: PlaneSettings) -> tuple[SweepSettings, ClassifySettings]:
    ss = SweepSettings(transient=plane.transient, record=plane.record, settle=0,
                       lyapunov_periods=plane.record if plane.quantity == "lambda1" else 0,
                       mesh_quantities=plane.quantity in MESH_QUANTITIES, stop_early=plane.stop_early)
    return ss, ClassifySettings(period_tol=plane.tol, max_period=plane.max_period)


def _value_of(point, plane: PlaneSettings) -> tuple[float, str]:
    if plane.quantity == "period":
        return (float(point.motion.period) if point.motion.period else math.nan), point.label
    if plane.quantity in MESH_QUANTITIES:
        return mesh_value(point.quantities, plane.quantity), point.label
    return point.lambda1, point.label



def _points(shared: tuple, block: tuple) -> list[PlanePoint]:
    """The executor's task on the C backend: a block of grid points, in lanes."""
    system, xparam, yparam, settings, plane = shared
    values = evaluate_lanes([system.with_params(**{xparam: xv, yparam: yv}) for _, _, _, xv, yv in block], settings,
                            plane)
    return [PlanePoint(index, ix, iy, xv, yv, value, label)
            for (index, ix, iy, xv, yv), (value, label) in zip(block, values)]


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
    require_system(system)
    bad = [f"{which} must be an Axis (param, start, stop, count), not {axis!r}"[:200]
           for axis, which in ((x, "x"), (y, "y")) if not isinstance(axis, Axis)]
    if bad:
        raise ArgumentError(bad)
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
                    lanes: bool = True) -> PlaneMap:
    """Compute the plane's points, except those whose index is in ``done``; return them in grid order
    (a :class:`PlaneMap`: a list with ``to_frame()`` and ``to_xarray()``).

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
        Called with each point as soon as it is done (to write it at once); with
        several workers, in the order they finish, not in grid order.
    lanes : bool
        On the C backend, hand the executor blocks of points (:func:`~gearsym.analysis.lanes.task_blocks`), each block's
        transients and samples integrated in lanes (:func:`evaluate_lanes`); ``False``: one point per task
        (:func:`evaluate`), the scalar path. The two give the same values.

    Raises
    ------
    ParameterError
        See :func:`check_plane`.
    WorkerError
        A worker died (the message names its point) or the Dask cluster was
        lost; the points handed to ``on_point`` before are the ones done.
    """
    for value, kind in ((settings, Settings), (plane, PlaneSettings), (executor, Executor)):
        if not isinstance(value, kind):
            raise SettingsError(f"expected a {kind.__name__}, not {value!r}")
    check_plane(system, x, y)
    if plane.quantity in MESH_QUANTITIES:
        system.require_meshes(f"{plane.quantity.replace('_', ' ')} (a map of a mesh quantity)")
    if plane.start is not None and len(plane.start) != system.n_state:
        raise SettingsError(f"start must have {system.n_state} entries ({', '.join(system.state_names)}), "
                            f"not {len(plane.start)}")
    if not isinstance(lanes, bool):
        raise SettingsError(f"lanes must be True or False, not {lanes!r}")
    skip = set(done)
    items = [item for item in grid(x, y) if item[0] not in skip]
    points = []
    shared = (system, x.param, y.param, settings, plane)

    def where(i) -> str:
        return f"{x.param} = {i[3]:.6g}, {y.param} = {i[4]:.6g}"

    def one(i) -> str:
        return f"point {i[0]} ({where(i)})"
    if lanes and uses_lanes(system):   # blocks of LANES points (or a few) per task, in lanes
        blocks = task_blocks(items, executor.workers)
        arrived = (point for _, block in executor.map_unordered(_points, blocks, shared=shared, describe=lambda b: (
            one(b[0]) if len(b) == 1 else f"points {b[0][0]} to {b[-1][0]} ({where(b[0])} to {where(b[-1])})"))
                   for point in block)
    else:
        arrived = (point for _, point in executor.map_unordered(_point, items, shared=shared, describe=one))
    for point in arrived:
        if on_point is not None:
            on_point(point)
        points.append(point)
    return PlaneMap(sorted(points, key=lambda p: p.index), x=x, y=y, quantity=plane.quantity)
