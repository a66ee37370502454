"""Bifurcation diagrams: the points of a parameter sweep, carried or from a fixed start.

In the default mode the state carries from point to point: each point
starts from the final state of the one before, so the up and down sweeps
follow different attractors where several coexist (hysteresis). A point that
diverges or fails is labelled with its reason; the sweep goes on from the
start state. In fixed-start mode every point starts from the same state, and
the points run through :class:`~gearsym.engine.executor.Executor`, in blocks of
lanes on the C backend. Each point is :func:`gearsym.analysis.sweep.sweep_point`.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from gearsym.analysis.classify import ClassifySettings, Motion
from gearsym.analysis.lyapunov import start_state
from gearsym.analysis.progress import progress_bar
from gearsym.analysis.sweep import SweepPoint, SweepSettings, SweepTable, parameter_values, sweep_point, table_meshes
from gearsym.compile.inputs import real_problem
from gearsym.compile.system import System
from gearsym.engine.arguments import require_system
from gearsym.engine.executor import Executor
from gearsym.engine.settings import Settings, check_types
from gearsym.errors import Interrupted, ParameterError, SettingsError, TypeProblem, UnforcedModelError, WorkerError

SWEEPS = ("up", "down", "both")
MAX_POINTS = 10**6


def _values(system: System, param: str, start, stop, step, sweep) -> np.ndarray:
    problems = []
    if not isinstance(param, str) or param not in system.param_names:
        problems.append(f"'{param}' is not a parameter of this model (parameters: {', '.join(system.param_names)})")
    for name, value in (("start", start), ("stop", stop), ("step", step)):
        if (problem := real_problem(value)) is not None:
            problems.append(f"{name} {problem}")
    if not problems and not step > 0:
        problems.append(f"step must be positive, not {step!r}")
    if not problems and start == stop:
        problems.append(f"the range must not be empty (start = stop = {start})")
    if not isinstance(sweep, str) or sweep not in SWEEPS:
        problems.append(f"sweep = {sweep!r} is not one of {', '.join(SWEEPS)}")
    if problems:
        raise SettingsError(problems)
    count = abs(float(stop) - float(start)) / float(step)
    if not count < MAX_POINTS:   # counted before the grid is made: a range of 2**63 is no array
        raise SettingsError(f"the range and step give {count + 1:.3g} points, more than {MAX_POINTS}")
    values = parameter_values(float(start), float(stop), float(step))
    if len(values) > MAX_POINTS:
        raise SettingsError(f"the range and step give {len(values)} points, more than {MAX_POINTS}")
    for end in (values[0], values[-1]):
        if system.with_params(**{param: float(end)}).forcing_period is None:
            raise UnforcedModelError(f"{system.name} is autonomous at {param} = {end:g}: a bifurcation diagram "
                                     "samples the state at forcing phase 0 and needs a forcing period")
    return values


@dataclass(frozen=True)
class _Task:
    """One fixed-start point, picklable: the system (or a picklable ``source()`` that rebuilds it) and the value."""

    source: object
    param: str
    value: float
    y0: tuple[float, ...]
    params: tuple[tuple[str, float], ...]
    settings: Settings
    ss: SweepSettings
    cs: ClassifySettings


_SYSTEMS: dict = {}


def _system_of(source) -> System:
    if isinstance(source, System):
        return source
    if source not in _SYSTEMS:
        _SYSTEMS[source] = source()
    return _SYSTEMS[source]


def _parameter_failed(system: System, sweep: str, value: float, err: ParameterError) -> SweepPoint:
    """The failed point of a value the model refuses (a parameter out of its domain), with the reason."""
    n = system.n_state
    return SweepPoint(sweep, value, Motion("failed", 0, f"parameter: {err}"), np.empty((0, n)), math.nan, math.nan,
                      math.nan, np.full(n, math.nan))


def fixed_start_task(task: _Task) -> SweepPoint:
    """The module-level task of fixed-start mode (run in a worker process by the executor)."""
    system = _system_of(task.source).with_params(**dict(task.params))
    try:
        at = system.with_params(**{task.param: task.value})
    except ParameterError as err:
        return _parameter_failed(system, "fixed", task.value, err)
    return sweep_point(at, np.array(task.y0), sweep="fixed", value=task.value, settings=task.settings, ss=task.ss,
                       cs=task.cs)


def fixed_start_block(tasks: tuple[_Task, ...]) -> list[SweepPoint]:
    """:func:`fixed_start_task` of each of a block of tasks (one model, one start, the same settings), their
    transients and records in lanes (:func:`gearsym.analysis.lanes.points_in_lanes`, the same integrator calls,
    so the same points)."""
    from gearsym.analysis.lanes import points_in_lanes

    first = tasks[0]
    system = _system_of(first.source).with_params(**dict(first.params))
    out: list[SweepPoint | None] = [None] * len(tasks)
    ready = []
    for k, task in enumerate(tasks):
        try:
            ready.append((k, system.with_params(**{task.param: task.value})))
        except ParameterError:
            out[k] = fixed_start_task(task)   # its failed point, with the reason
    if ready:
        points = points_in_lanes([at for _, at in ready], [np.array(first.y0)] * len(ready),
                                 settings=first.settings, ss=first.ss, cs=first.cs)
        for (k, _), point in zip(ready, points):
            out[k] = replace(point, value=tasks[k].value)
    return out  # type: ignore[return-value]


def _fixed_points(system: System, tasks: list[_Task], executor: Executor, lanes: bool,
                  param: str) -> Iterator[tuple[int, SweepPoint]]:
    """``(task number, point)`` of each task as they finish: in blocks of lanes on the C backend (unless
    ``lanes`` is off), else one task each."""
    from gearsym.analysis.lanes import task_blocks, uses_lanes

    if not (lanes and uses_lanes(system)):
        yield from executor.map_unordered(fixed_start_task, tasks, describe=lambda t: f"{param} = {t.value:.6g}")
        return
    blocks = task_blocks(tasks, executor.workers)
    starts = [0]
    for b in blocks:
        starts.append(starts[-1] + len(b))
    for j, points in executor.map_unordered(fixed_start_block, blocks, describe=lambda b: (
            f"{param} = {b[0].value:.6g}" if len(b) == 1 else f"{param} = {b[0].value:.6g} to {b[-1].value:.6g}")):
        for i, point in enumerate(points):
            yield starts[j] + i, point


def _earlier_points(earlier: Sequence[SweepPoint], values: np.ndarray) -> dict[int, SweepPoint]:
    """``earlier`` by their places among ``values`` (the exact value); a point at no value, or twice, is refused."""
    places = {float(v): k for k, v in enumerate(values)}
    kept: dict[int, SweepPoint] = {}
    problems = []
    for point in earlier:
        k = places.get(point.value) if isinstance(point, SweepPoint) and point.sweep == "fixed" else None
        if k is None:
            problems.append(f"an earlier point is not a fixed-start point of this range: {point!r}"[:200])
        elif k in kept:
            problems.append(f"two earlier points at {point.value!r}")
        else:
            kept[k] = point
    if problems:
        raise SettingsError(problems)
    return kept


def _picklable(value) -> bool:
    try:
        pickle.dumps(value)
    except Exception:  # noqa: BLE001 - any failure to pickle means "no"
        return False
    return True


def bifurcation_diagram(system: System, *, param: str = "omega", start: float, stop: float, step: float,
                        sweep: str = "up", y0=None, settings: Settings = Settings(),
                        ss: SweepSettings = SweepSettings(),
                        cs: ClassifySettings = ClassifySettings(), fixed_start: bool = False,
                        executor: Executor | None = None, source: Callable[[], System] | None = None,
                        earlier: Sequence[SweepPoint] = (),
                        on_point: Callable[[SweepPoint], None] | None = None, lanes: bool = True) -> SweepTable:
    """Sweep ``param`` over ``[start, stop]`` in steps of ``step`` and label the motion at every value.

    Parameters
    ----------
    system : System
    param, start, stop, step
        The swept parameter, its range (either order) and step.
    sweep : {"up", "down", "both"}
        Increasing values, decreasing values, or both (each sweep starts from ``y0``).
    y0 : array_like, optional
        Start state (rest when ``None``); also the restart after a divergent or failed point.
    settings : Settings
    ss : SweepSettings
    cs : ClassifySettings
    fixed_start : bool
        Every point from ``y0``, through ``executor`` (``sweep`` is then ignored and
        each point's sweep is ``"fixed"``).
    executor : Executor, optional
        Where fixed-start points run (default: this process).
    source : callable, optional
        A picklable zero-argument callable that rebuilds ``system`` in a worker
        process, for an executor with several workers when ``system`` itself
        does not pickle.
    earlier : sequence of SweepPoint
        Fixed-start mode: points already computed (a resumed run), each at
        one of the values, which are not computed again; the table holds
        them in their places.
    on_point : callable, optional
        Fixed-start mode: called with each point as it is computed (not with
        ``earlier``), in the order they finish.
    lanes : bool
        Fixed-start mode on the C backend: hand the executor blocks of points
        (:func:`~gearsym.analysis.lanes.task_blocks`), each block's transients and
        records integrated in lanes (:func:`fixed_start_block`); ``False``: one
        point per task (:func:`fixed_start_task`), the scalar path. The two give
        the same points.

    Raises
    ------
    Interrupted
        Ctrl-C; ``partial`` holds the :class:`SweepTable` of the points finished.
    WorkerError
        A worker process died (fixed-start mode); ``partial`` as for ``Interrupted``.

    Examples
    --------
    >>> import gearsym
    >>> s = gearsym.load_system("tests/data/ode/linear_oscillator.toml", backend="c")
    >>> table = bifurcation_diagram(s, start=0.8, stop=1.0, step=0.1, ss=SweepSettings(transient=300, record=4))
    >>> [(round(p.value, 6), p.label) for p in table.points]
    [(0.8, 'period-1'), (0.9, 'period-1'), (1.0, 'period-1')]
    """
    require_system(system)
    problems: list[str] = []
    check_types(problems, [("settings", settings, Settings), ("ss", ss, SweepSettings),
                           ("cs", cs, ClassifySettings), ("executor", executor, (Executor, None))])
    if not isinstance(fixed_start, bool):
        problems.append(TypeProblem(f"fixed_start must be True or False, not {fixed_start!r}"[:120]))
    if source is not None and not callable(source):
        problems.append(TypeProblem(f"source must be a function that returns the System, not {source!r}"[:120]))
    if not isinstance(lanes, bool):
        problems.append(TypeProblem(f"lanes must be True or False, not {lanes!r}"[:120]))
    if (earlier or on_point is not None) and not fixed_start:
        problems.append("earlier and on_point are for fixed-start mode (in a sweep each point starts from the one "
                        "before)")
    if problems:
        raise SettingsError(problems)
    values = _values(system, param, start, stop, step, sweep)
    kept = _earlier_points(earlier, values)
    y_start = start_state(system, y0)
    done: list[SweepPoint] = []
    if fixed_start:
        runs = [("fixed", values)]
    else:
        runs = [(name, values if name == "up" else values[::-1]) for name in ("up", "down")
                if sweep in (name, "both")]
    total = sum(len(v) for _, v in runs)

    def table(complete: bool) -> SweepTable:
        return SweepTable(param, tuple(done), system.state_names, complete, ss, table_meshes(system, ss))

    try:
        with progress_bar(total - len(kept), enabled=ss.progress, desc=runs[0][0]) as bar:
            if fixed_start:
                executor = executor or Executor()
                carrier = system if executor.workers == 1 or _picklable(system) else source
                if carrier is None or not _picklable(carrier) and executor.workers > 1:
                    raise SettingsError("fixed-start mode on several workers needs a System that pickles, or a "
                                        "picklable source() that rebuilds it")
                base = tuple(sorted(system.params.items()))
                places = [k for k in range(len(values)) if k not in kept]
                tasks = [_Task(carrier, param, float(values[k]), tuple(y_start), base, settings, ss, cs)
                         for k in places]
                arrived: dict[int, SweepPoint] = dict(kept)
                try:   # as the points finish, so that a stop keeps every point done
                    for k, point in _fixed_points(system, tasks, executor, lanes, param):
                        arrived[places[k]] = point
                        if on_point is not None:
                            on_point(point)
                        bar.update()
                finally:
                    done.extend(arrived[k] for k in sorted(arrived))
            else:
                for name, vals in runs:
                    bar.set_description_str(name)
                    y = y_start.copy()
                    for v in vals:
                        try:
                            at = system.with_params(**{param: float(v)})
                        except ParameterError as err:
                            point = _parameter_failed(system, name, float(v), err)
                        else:
                            point = sweep_point(at, y, sweep=name, value=float(v), settings=settings, ss=ss, cs=cs)
                        done.append(point)
                        y = point.final_state if np.all(np.isfinite(point.final_state)) else y_start.copy()
                        bar.update()
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted: {len(done)} of {total} points done", partial=table(False)) from None
    except WorkerError as err:   # a worker died: the points done so far go with the error
        raise WorkerError(err.problems, partial=table(False)) from None
    return table(True)


__all__ = ["SWEEPS", "bifurcation_diagram", "fixed_start_block", "fixed_start_task"]
