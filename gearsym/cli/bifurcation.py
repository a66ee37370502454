"""The ``bifurcation`` command: a brute-force bifurcation diagram, carried (up, down, both) or fixed-start.

Its arguments are checked as the other chaos commands' are (:mod:`gearsym.cli.chaos`); an interrupted sweep
saves the points it finished, and a fixed-start diagram writes and resumes a partial table.
"""

from __future__ import annotations

from gearsym.cli import options as o
from gearsym.cli import validate as v
from gearsym.cli.chaos import ModelRef, _build, _common, _finish, _settings
from gearsym.cli.fixed_table import open_partial, point_writer
from gearsym.cli.results import partial_outputs, resume_problems
from gearsym.io.atomic import write_each
from gearsym.io.terminal import say


def add_bifurcation(sub) -> None:
    p = sub.add_parser("bifurcation", help="brute-force bifurcation diagram swept up and/or down, with motion labels")
    _common(p)
    o.add(p, o.PARAM, o.RANGE, o.PARAM_STEP)
    p.add_argument("--sweep", choices=("up", "down", "both"), default=None,
                   help="sweep direction(s) (default up); the state carries from point to point")
    o.add(p, o.TRANSIENT_PERIODS, o.RECORD, o.LYAPUNOV_PERIODS, o.SETTLE, o.MAX_PERIOD, o.FULL_TRANSIENT)
    v.option(p, "--period-tol", rule=v.fraction, default="1e-6",
             help="relative tolerance of a repeat of the Poincaré points (default 1e-6)")
    p.add_argument("--fixed-start", action="store_true",
                   help="every point from the same start state (--y0 or rest), run in parallel with --workers")
    o.add(p, o.WORKERS, o.TABLE, o.FORMAT, o.PLOT, o.UNITS, o.RESUME, o.OVERWRITE, o.MAX_POINTS, o.TIME_LIMIT)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "format"))
    v.plan(p, lambda a: partial_outputs(a) if a.fixed_start else [], needs=("out",))
    v.cross(p, _resume_cross, needs=("out",))
    v.option(p, "--ylim", rule=v.distinct_pair, nargs=2, default=None, metavar=("LO", "HI"),
             help="vertical range of the figure's diagram (default: all samples)")
    v.cross(p, _bifurcation_cross, needs=("step", "range", "record", "max_period", "workers"))
    v.cross(p, lambda a: v.swept(a, {a.param: f"--range (--param {a.param})"}), needs=("set",))
    p.set_defaults(run=run_bifurcation)


def _resume_cross(a) -> list[str]:
    """--fixed-start --out keeps a partial table, which --resume continues (gearsym.cli.fixed_table)."""
    if a.fixed_start:
        return resume_problems(a)
    return [f"{flag} needs --fixed-start (in a sweep each point starts from the one before)"
            for flag, given in (("--resume", a.resume), ("--overwrite", a.overwrite)) if given]


def _bifurcation_cross(a) -> list[str]:
    problems = []
    if a.fixed_start and a.sweep is not None:
        problems.append("--sweep has no meaning with --fixed-start (every point starts from the same state)")
    if a.workers != 1 and not a.fixed_start:
        problems.append("--workers needs --fixed-start (in a sweep each point starts from the one before)")
    problems += o.record_covers(a)
    span = abs(a.range[1] - a.range[0])
    if a.step > span:   # by the sweep's own rule, which counts the end within rounding (0.05 to 0.06 by 0.01)
        from gearsym.analysis.sweep import parameter_values

        if len(parameter_values(a.range[0], a.range[1], a.step)) < 2:
            problems.append(f"--step {a.step:g} is larger than the range {span:g}")
    elif span / a.step > 10**6:
        problems.append(f"--range and --step give {span / a.step:.3g} points, more than 1e6")
    return problems


def run_bifurcation(args) -> int:
    from gearsym.analysis.classify import ClassifySettings
    from gearsym.analysis.bifurcation import bifurcation_diagram
    from gearsym.analysis.sweep import SweepSettings
    from gearsym.analysis.progress import limited
    from gearsym.cli.results import DeferredSignals, model_meta, run_limits, settings_dict, stop_meta
    from gearsym.engine.executor import Executor
    from gearsym.errors import Interrupted, WorkerError

    model, system, coordinate = _build(args, forced=True, param=args.param, ends=args.range)
    scales = system.physical_scales() if args.units == "physical" else None   # refused before the work
    settings = _settings(args)
    ss = SweepSettings(progress=not args.quiet, stop_early=not args.full_transient,
                       **o.given(args, "transient", "record", "lyapunov_periods", "settle"))
    cs = ClassifySettings(period_tol=args.period_tol, max_period=args.max_period)
    sweep = args.sweep or "up"
    executor = Executor(workers=args.workers)
    source = ModelRef(args.model, tuple(sorted((args.option or {}).items())), system.backend)
    interrupted = None
    limits = run_limits(args)
    meta = model_meta(model, args.argv, args.option) | {
        "kind": "bifurcation diagram", "param": args.param, "range": list(args.range), "step": args.step,
        "sweep": "fixed" if args.fixed_start else sweep, "params": system.params, "settings": settings.as_dict(),
        "sweep_settings": settings_dict(ss), "classify": settings_dict(cs), "section": "forcing phase 0 (t = k T)",
        "units": args.units}
    partial, earlier = open_partial(args, system, model, meta, settings=settings, ss=ss, cs=cs) \
        if args.fixed_start else (None, [])
    resumed = {} if partial is None else {"earlier": earlier,
                                          "on_point": point_writer(partial, args.param, system, ss)}
    try:
        with limited(limits):
            table = bifurcation_diagram(system, param=args.param, start=args.range[0], stop=args.range[1],
                                        step=args.step, sweep=sweep, y0=args.y0, settings=settings, ss=ss, cs=cs,
                                        fixed_start=args.fixed_start, executor=executor, source=source, **resumed)
    except (Interrupted, WorkerError) as err:   # the points done are saved
        interrupted, table = err, err.partial
    except BaseException:
        if partial is not None:
            partial.close()
        raise
    if partial is not None and interrupted is not None:
        partial.close()   # kept for --resume
    with DeferredSignals() as deferred:
        _summarise_sweep(table)
        meta |= {"complete": interrupted is None} | stop_meta(limits)
        written = _save_sweep(table, args, meta, coordinate, model.title, scales=scales, system=system,
                              partial=partial if interrupted is None else None) if table.points else []
    if partial is not None and interrupted is not None:
        say(f"{partial.path} keeps the points done; continue with the same command and --resume", err=True)
    return _finish(interrupted, written, f"{len(table.points)} points", deferred, limits=limits)


def _save_sweep(table, args, meta, coordinate, title, *, scales=None, partial=None, system=None) -> list:
    """Write ``--out`` (through the partial table's :meth:`~gearsym.io.partial.PartialTable.finish` when there is
    one, which then removes it) and ``--plot``; with ``scales`` (``--units physical``) both in physical units (the
    partial table stays in the model's: :func:`~gearsym.cli.results.in_units`)."""
    from dataclasses import replace

    from gearsym.analysis.gear_quantities import FREQUENCY, frequency_hz
    from gearsym.cli.results import in_units
    from gearsym.io.export import write_result
    from gearsym.io.tables import MESH_COLUMNS

    physical = scales is not None and table.param == FREQUENCY

    def figure() -> list:
        from gearsym.plot.bifurcation import plot_bifurcation
        from gearsym.plot.style import axis_label

        shown = replace(table, points=tuple(replace(p, value=frequency_hz(p.value, scales)) for p in table.points)) \
            if physical else table
        return [plot_bifurcation(shown, args.plot, coordinate=coordinate,
                                 ylim=None if args.ylim is None else tuple(sorted(args.ylim)),
                                 xlabel=axis_label("f", "Hz") if physical else None, **o.figure(args, title))]

    columns, rows, extra = in_units(table.columns(), table.iter_rows(), scales, params={table.param: table.param},
                                    forces=[f"{MESH_COLUMNS[0]}_{m}" for m in table.meshes],
                                    rates=("lambda1", "lambda1_error"), system=system)
    writers = []
    if partial is not None:
        writers.append(lambda: partial.finish(list(rows), meta | extra, columns=columns))
    elif args.out is not None:
        writers.append(lambda: write_result(args.out, columns, rows, meta | extra))
    if args.plot is not None:
        writers.append(figure)
    return write_each(writers)


def _summarise_sweep(table) -> None:
    """One line per run of equal labels, per sweep: ``up: period-1 on [0.5, 0.81]; period-2 on [0.82, 1] ...``."""
    for name in ("up", "down", "fixed"):
        pts = table.sweep(name)
        if not pts:
            continue
        runs: list[list] = []
        for p in pts:
            if runs and runs[-1][0] == p.label:
                runs[-1][2] = p.value
            else:
                runs.append([p.label, p.value, p.value])
        parts = [f"{label} at {a:.6g}" if a == b else f"{label} on [{min(a, b):.6g}, {max(a, b):.6g}]"
                 for label, a, b in runs]
        say(f"{name}: " + "; ".join(parts))
