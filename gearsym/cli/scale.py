"""``gearsym map``: a quantity of the long-time motion over a grid of two parameters.

The points run on an :class:`~gearsym.engine.executor.Executor` (``--workers N``
local processes, or ``--scheduler ADDRESS`` for a Dask cluster). With
``--out X.csv`` each finished point is written at once to ``X.partial.csv``
(:mod:`gearsym.io.partial`), so a run that is killed, however hard, keeps its
points, and ``--resume`` computes only the missing ones: every row read back
must pass its digest and :class:`_Rows` (a row that fails is dropped, said,
and computed again). A partial table is never replaced without ``--resume``
or ``--overwrite``. The complete table is then written as ``X.csv`` (one row
per point, in grid order) with its JSON sidecar, and the partial files are
removed.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

from gearsym.analysis.progress import ProgressLine as _Progress
from gearsym.cli import options as o
from gearsym.cli import validate as v
from gearsym.cli.results import partial_outputs, resume_problems
from gearsym.io.terminal import say

MESH_QUANTITIES = ("dynamic_factor", "contact_loss", "regime")
"""The map quantities of a gear train's meshes (gearsym.analysis.plane.MESH_QUANTITIES; not imported: the parser
stays light)."""
MAX_GRID = 1_000_000
"""Points of a map."""
MAX_SPAN_STEPS = 2**31 - 1


def _cross(args) -> list[str]:
    problems = []
    if args.x[0] == args.y[0]:
        problems.append(f"--x and --y vary the same parameter '{args.x[0]}'")
    if args.x[3] * args.y[3] > MAX_GRID:
        problems.append(f"--x and --y make {args.x[3] * args.y[3]} points, more than {MAX_GRID}")
    problems += o.record_covers(args)
    record = o.resolved(args, "record")
    if args.quantity == "lambda1" and record < 20:
        problems.append(f"--record {record}: --quantity lambda1 needs at least 20 recorded periods")
    for option, periods in (("--transient", o.resolved(args, "transient")), ("--record", record)):
        if periods * args.steps > MAX_SPAN_STEPS:
            problems.append(f"{option} * --steps = {periods * args.steps} RK4 steps in one run, more than {MAX_SPAN_STEPS}")
    if args.scheduler is not None and args.workers != 1:
        problems.append("give --workers (local processes) or --scheduler (a Dask cluster), not both")
    return problems + resume_problems(args)


def add_map(sub) -> None:
    p = sub.add_parser("map", help="a quantity of the long-time motion over two parameters: heat map and motion labels")
    o.add(p, o.MODEL, o.OPTION, o.MAP_X, o.MAP_Y)
    p.add_argument("--quantity", choices=("period", "lambda1", *MESH_QUANTITIES), default="period",
                   help="period: the motion's period in forcing periods (stroboscopic samples); "
                        "lambda1: the largest Lyapunov exponent; a gear train's dynamic_factor (the largest K_v "
                        "of its meshes), contact_loss (the largest fraction of time out of drive contact) or "
                        "regime (the most severe impact regime: 0 no-impact, 1 single-sided, 2 double-sided), "
                        "over the orbit's period, or the recorded window for a motion with no period "
                        "(default period)")
    o.add(p, o.SET, o.STEPS, o.TRANSIENT_PERIODS, o.RECORD, o.MAX_PERIOD, o.FULL_TRANSIENT, o.WORKERS, o.SCHEDULER,
          o.TABLE, o.FORMAT, o.PLOT, o.UNITS, o.RESUME, o.OVERWRITE, o.MAX_POINTS, o.TIME_LIMIT, o.QUIET)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "format"))
    v.cross(p, lambda a: v.swept(a, {a.x[0]: "--x", a.y[0]: "--y"}), needs=("set", "x", "y"))
    v.plan(p, partial_outputs, needs=("out",))
    v.cross(p, _cross, needs=("x", "y", "steps", "transient", "record", "max_period", "workers", "out"))
    p.set_defaults(run=run_map)


def _columns(xparam: str, yparam: str, quantity: str) -> list[str]:
    from gearsym.analysis.plane import plane_columns

    return plane_columns(xparam, yparam, quantity)


class _Rows:
    """The check of each row read back from a map's table, and the points of the rows that pass it.

    A row must be a point of this grid (its index, place and exact parameter
    values), not one already read, with a motion label the map can give and a
    value that fits it: for ``period``, the label's period (a whole number
    from 1 to ``max_period``) or ``nan`` for a label without one; for
    ``regime`` 0, 1 or 2 and for ``contact_loss`` a fraction in [0, 1] (``nan``
    for a point labelled ``divergent`` or ``failed``, which has no motion to
    measure, as for ``dynamic_factor``); for ``lambda1`` and
    ``dynamic_factor``, a finite number or ``nan``.
    """

    def __init__(self, x, y, quantity: str, max_period: int):
        from gearsym.analysis.plane import grid

        self.cells = {item[0]: item for item in grid(x, y)}
        self.quantity, self.max_period = quantity, max_period
        self.points: list = []
        self.seen: set[int] = set()

    def __call__(self, row: dict[str, str]) -> str | None:
        from gearsym.analysis.classify import FAILURES, label_period
        from gearsym.analysis.plane import PlanePoint

        values = list(row.values())
        try:
            index, ix, iy = (int(values[k]) for k in range(3))
            xv, yv, value = (float(values[k]) for k in range(3, 6))
        except (ValueError, TypeError, IndexError):
            return "is not a point of a map"
        if self.cells.get(index) != (index, ix, iy, xv, yv):
            return f"is not point {index} of this grid"
        if index in self.seen:
            return f"repeats point {index}"
        label = values[6]
        n = label_period(label, max_period=self.max_period)
        if n is None:
            return f"has '{label[:40]}', not a motion label"
        if self.quantity == "period":
            fits = (n == 0 and math.isnan(value)) or (n > 0 and value == n)
        elif label in FAILURES and self.quantity in MESH_QUANTITIES:   # no motion to measure
            fits = math.isnan(value)
        elif self.quantity == "regime":
            fits = value in (0.0, 1.0, 2.0)
        elif self.quantity == "contact_loss":
            fits = 0.0 <= value <= 1.0
        else:   # lambda1, dynamic_factor (nan without a static mesh force; all on the back side, K_v < 0)
            fits = math.isfinite(value) or math.isnan(value)
        if not fits:
            return f"has {self.quantity} {values[5][:40]}, which is not a value for '{label}'"
        self.seen.add(index)
        self.points.append(PlanePoint(index, ix, iy, xv, yv, value, label))
        return None


def _complete_table(out: Path, columns, definition, rows_check: _Rows, total: int):
    """The points of an earlier complete ``--out`` table of this very run, or ``None`` (and why not, printed)."""
    from gearsym.errors import TableError
    from gearsym.io.partial import _same
    from gearsym.io.tables import read_table

    if not out.exists() or out.suffix.lower() != ".csv":   # a .mat table is not read back: computed afresh
        return None
    try:
        rows, meta = read_table(out)
    except TableError as err:
        say(f"{err.problems[0]}: not reused", err=True)
        return None
    if not (meta.get("complete") is True and _same(meta.get("definition"), definition)
            and meta.get("columns") == columns and len(rows) == total):
        return None   # another run's table: computed afresh, as without --resume
    for number, row in enumerate(rows, start=2):
        why = rows_check(row)
        if why is not None:
            say(f"{out} is not reused: line {number} {why}", err=True)
            return None
    return rows_check.points


def run_map(args) -> int:
    from gearsym.engine.executor import Executor

    executor = Executor(workers=args.workers, scheduler=args.scheduler)
    with executor.open():   # a Dask scheduler is reached, and has a worker, before the model loads
        return _map(args, executor)


def _map(args, executor) -> int:
    from gearsym.analysis.plane import Axis, PlaneSettings, check_plane, grid, parameter_plane
    from gearsym.analysis.progress import limited
    from gearsym.cli.results import DeferredSignals, model_meta, run_limits, stopped
    from gearsym.engine.settings import Settings
    from gearsym.errors import Interrupted, WorkerError
    from gearsym.io.partial import PartialTable
    from gearsym.build import open_model

    system, model = open_model(args.model, options=args.option, backend="c", forced=True)
    system = v.configure(system, args.set)
    x, y = Axis(*args.x), Axis(*args.y)
    check_plane(system, x, y)
    if args.quantity in MESH_QUANTITIES:   # before the work, and before a partial table is written
        system.require_meshes(f"{args.quantity.replace('_', ' ')} (a map of a mesh quantity)")
    scales = system.physical_scales() if args.units == "physical" else None   # refused before the work
    settings = Settings(steps=args.steps)
    plane = PlaneSettings(quantity=args.quantity, max_period=args.max_period, stop_early=not args.full_transient,
                          **o.given(args, "transient", "record"))
    columns = _columns(x.param, y.param, args.quantity)
    total = x.count * y.count
    definition = {"model": model.name, "hash": model.model_hash, "options": model.options, "params": system.params,
                  "x": list(args.x), "y": list(args.y), "quantity": args.quantity, "settings": settings.as_dict(),
                  "plane": plane.as_dict()}
    meta = model_meta(model, args.argv, args.option) | {
        "kind": "parameter plane", "x": {"param": x.param, "start": x.start, "stop": x.stop, "count": x.count},
        "y": {"param": y.param, "start": y.start, "stop": y.stop, "count": y.count}, "quantity": args.quantity,
        "params": system.params, "settings": settings.as_dict(), "plane": plane.as_dict(), "ran_on": executor.where,
        "units": args.units}

    table = PartialTable(args.out, columns, definition) if args.out is not None else None
    earlier: list = []
    resumed = False
    if args.resume:
        check = _Rows(x, y, args.quantity, args.max_period)
        found = table.resume(max_rows=total, check=check)
        if found is not None:
            earlier, resumed = check.points, True
            notice = found.notice(table.path)
            if notice is not None:
                say(notice, err=True)
            say(f"resuming {table.path}: {len(earlier)} of {total} points already done", err=True)
        else:
            complete = None if scales is not None else _complete_table(   # a physical table is not read back
                args.out, columns, definition, _Rows(x, y, args.quantity, args.max_period), total)
            if complete is not None:
                say(f"{args.out} is already complete ({total} points); nothing to compute", err=True)
                return _report(complete, x, y, args, model, system, table=None, meta=meta, scales=scales)
            say(f"no partial table {table.path}; computing every point", err=True)
    if table is not None:
        table.start(meta, keep=resumed, overwrite=args.overwrite)
    progress = _Progress(total, len(earlier), executor.where, quiet=args.quiet)

    def arrived(point) -> None:
        if table is not None:
            table.append(_row(point))
        progress.tick()

    limits = run_limits(args)
    try:
        with limited(limits):
            fresh = parameter_plane(system, x, y, settings=settings, plane=plane, executor=executor,
                                    done={p.index for p in earlier}, on_point=arrived)
    except (KeyboardInterrupt, Interrupted):
        if table is not None:
            table.close()
        with DeferredSignals():
            done = progress.done
            where = (f"{done} points kept in {table.path}; continue with the same command and --resume"
                     if table is not None else "nothing saved (no --out)")
            if limits.reason is not None:
                return stopped(limits, f"{done} of {total} points", where)
            say(f"\ngearsym: interrupted after {done} of {total} points; {where}", err=True)
        return Interrupted.exit_code
    except WorkerError as err:
        if table is not None:
            table.close()
        kept = (f"{progress.done} of {total} points kept in {table.path}; continue with the same command "
                "and --resume" if table is not None else f"{progress.done} of {total} points done, none saved (no --out)")
        raise WorkerError(f"{err.problems[0]}; {kept}") from None
    except BaseException:
        if table is not None:
            table.close()
        raise
    points = sorted(earlier + fresh, key=lambda p: p.index)
    if [p.index for p in points] != [item[0] for item in grid(x, y)]:  # pragma: no cover - a gearsym bug
        raise RuntimeError("the map's points do not cover its grid once each")
    return _report(points, x, y, args, model, system, table=table, meta=meta, scales=scales)


def _row(point) -> list:
    return [point.index, point.ix, point.iy, point.x, point.y, point.value, point.label]


def _report(points, x, y, args, model, system, *, table, meta, scales=None) -> int:
    """Write the complete table and the figure; with ``scales`` (``--units physical``) both in physical units (the
    partial table stays in the model's: :func:`~gearsym.cli.results.in_units`)."""
    from gearsym.cli.results import DeferredSignals, in_units
    from gearsym.io.atomic import write_each

    written: list[Path] = []
    with DeferredSignals() as deferred:
        writers = []
        if table is not None:
            model_columns = list(table.columns)
            columns, rows, extra = in_units(model_columns, [_row(p) for p in points], scales,
                                            params={model_columns[3]: x.param, model_columns[4]: y.param},
                                            rates=[model_columns[5]] if args.quantity == "lambda1" else [],
                                            system=system)
            writers.append(lambda: table.finish(list(rows), meta | extra | {"complete": True}, columns=columns))
        if args.plot is not None:
            writers.append(lambda: [_plot(points, x, y, args, model, scales)])
        written += write_each(writers)
        _summary(points, args.quantity, x, y)
    for path in written:
        say(f"wrote {path}", err=True)
    if deferred.received:
        raise KeyboardInterrupt
    return 0


def _plot(points, x, y, args, model, scales=None) -> Path:
    import numpy as np

    from gearsym.analysis.gear_quantities import FREQUENCY, frequency_hz
    from gearsym.plot.plane import plot_plane
    from gearsym.plot.style import axis_label

    rate = 1.0 if scales is None or args.quantity != "lambda1" else 1.0 / scales["time"]
    values = np.full((y.count, x.count), np.nan)
    labels = [[""] * x.count for _ in range(y.count)]
    for p in points:
        values[p.iy, p.ix] = p.value * rate
        labels[p.iy][p.ix] = p.label

    def axis(a):   # the values and the label of an axis: the frequency in Hz with physical units
        if scales is None or a.param != FREQUENCY:
            return list(a.values()), None
        return [frequency_hz(v, scales) for v in a.values()], axis_label("f", "Hz")

    (xs, xlabel), (ys, ylabel) = axis(x), axis(y)
    return plot_plane(xs, ys, values, labels, args.plot, xparam=x.param, yparam=y.param, quantity=args.quantity,
                      xlabel=xlabel, ylabel=ylabel, value_unit="1/s" if rate != 1.0 else "", **o.figure(args, model.title))


def _summary(points, quantity: str, x, y) -> None:
    counts = Counter(p.label for p in points)
    finite = [p.value for p in points if math.isfinite(p.value)]
    span = f"{min(finite):.6g} to {max(finite):.6g}" if finite else "no finite value"
    say(f"{len(points)} points over {x.param} in [{x.start:g}, {x.stop:g}] x {y.param} in "
        f"[{y.start:g}, {y.stop:g}]; {quantity}: {span}")
    for label, count in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        say(f"  {label}: {count}")
