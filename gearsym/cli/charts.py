"""``gearsym chart`` (stability chart in two parameters) and ``gearsym basins`` (basin map over two states).

The options they share with other commands are declared in
:mod:`gearsym.cli.options`, the others here; every number and output path has
a rule of :mod:`gearsym.cli.validate` and is checked before the model is
loaded; the names that depend on the model (the chart's parameters, the
grid's states, ``--y0``) are checked once it is compiled, still before
anything is integrated. Tables are CSV with a JSON
sidecar, written atomically; Ctrl-C saves what was done (the loci traced so
far, the cells finished).
"""

from __future__ import annotations

from gearsym.cli import options as o
from gearsym.cli import validate as v
from gearsym.cli.chaos import _finish as _finish_chaos
from gearsym.io.terminal import say

MAX_GRID_AXIS = 2000
MAX_RESOLUTION = 2000   # gearsym.analysis.chart.MAX_RESOLUTION (not imported: the parser stays light)


def _grid_axis(raw) -> tuple[str, float, float, int]:
    """``STATE A B N``: a state name, two different finite numbers and a cell count >= 2."""
    name, *rest = raw
    problems = []
    if not name.isidentifier():
        problems.append(f"STATE must be a state name, not {v._shown(name)}")
    try:
        a, b = v.distinct_pair(rest[:2])
    except v.Invalid as err:
        problems += list(err.problems)
        a = b = None
    try:
        count = v.whole(2, MAX_GRID_AXIS)(rest[2])
    except v.Invalid as err:
        problems.append(f"N {err.problems[0]}")
        count = None
    if problems:
        raise v.Invalid(*problems)
    return name, a, b, count


def _grids(raw) -> list[tuple[str, float, float, int]]:
    if all(isinstance(item, tuple) for item in raw):
        return raw
    out, problems = [], []
    for k, item in enumerate(raw, start=1):
        try:
            out.append(_grid_axis(item))
        except v.Invalid as err:
            problems += [f"(axis {k}) {p}" for p in err.problems]
    if problems:
        raise v.Invalid(*problems)
    return out


def _loci(raw) -> tuple[str, ...]:
    from gearsym.analysis.chart import ALIASES, KIND_NAMES

    if isinstance(raw, tuple):
        return raw
    items = [x.strip() for x in str(raw).split(",")]
    bad = [x for x in items if x not in ALIASES]
    if bad:
        raise v.Invalid(*[f"{v._shown(x)} is not a locus kind ({KIND_NAMES})" for x in bad])
    return tuple(dict.fromkeys(items))


def _model_common(p) -> None:
    o.add(p, o.MODEL, o.OPTION, o.SET, o.STEPS, o.Y0, o.TRANSIENT_PERIODS, o.RECORD, o.LYAPUNOV_PERIODS, o.SETTLE,
          o.WORKERS, o.QUIET)


def _open(args, more=lambda system, model: []):
    """The compiled system with ``--set``; ``--y0`` and the names ``more(system, model)`` checks, all at once."""
    from gearsym.errors import UsageError
    from gearsym.build import open_model

    system, model = open_model(args.model, options=args.option, backend="c", forced=True)
    system = v.configure(system, args.set)
    problems = []
    if args.y0 is not None and len(args.y0) != system.n_state:
        problems.append(f"--y0 needs {system.n_state} numbers ({', '.join(system.state_names)}), not {len(args.y0)}")
    problems += more(system, model)
    if problems:
        raise UsageError(problems)
    return system, model


def _finish(interrupted, written, what: str, deferred, *, asked: bool, empty: str, limits=None) -> int:
    """The last lines and the exit code; an interrupted run that had nothing to save says why."""
    if interrupted is not None and asked and not written:
        if limits is not None and limits.reason is not None:
            from gearsym.cli.results import stopped

            return stopped(limits, f"{what} done", f"nothing saved ({empty})")
        say(f"gearsym: interrupted after {what}; nothing saved ({empty})", err=True)
        return interrupted.exit_code
    return _finish_chaos(interrupted, written, what, deferred, limits=limits)


# --- chart -----------------------------------------------------------------------------------------

def add_chart(sub) -> None:
    p = sub.add_parser("chart", help="stability chart: fold, period-doubling, Neimark-Sacker and grazing loci in "
                                     "two parameters, regions labelled by their motion (and impact regime)")
    _model_common(p)
    o.add(p, o.CHART_X, o.CHART_Y)
    v.option(p, "--loci", rule=_loci, default="fold,pd,ns",
             help="the locus kinds drawn: fold, pd (period doubling), ns (Neimark-Sacker), grazing (an orbit "
                  "touching a switching surface: the boundaries of impact regimes); default fold,pd,ns")
    p.add_argument("--regimes", action="store_true", help="label each region by the impact regime of every mesh as well (no-impact, "
                                "single-sided, double-sided; a gear train's impact-regime chart)")
    v.option(p, "--regime-probes", rule=v.whole(0, 100), default="0", metavar="N",
             help="with --regimes: also measure the regime at an N x N lattice of cells, so that a region holding "
                  "several regimes (a boundary that is no locus) shows them (default 0: none)")
    v.option(p, "--seeds", rule=v.whole(1, 1000), default="3",
             help="resonance curves in the first parameter, at this many values of the second, that seed the "
                  "loci (default 3)")
    o.add(p, o.SUBHARMONICS)
    v.option(p, "--resolution", rule=v.whole(8, MAX_RESOLUTION), default="160",
             help="raster cells along each axis that split the box into regions (default 160)")
    o.add(p, o.TABLE, o.FORMAT, o.PLOT, o.TIME_LIMIT)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "format"))
    v.cross(p, lambda a: [f"--x and --y vary the same parameter '{a.x[0]}'"] if a.x[0] == a.y[0] else [],
            needs=("x", "y"))
    v.cross(p, _chart_cross, needs=("steps", "subharmonics"))
    v.cross(p, lambda a: ["--regime-probes needs --regimes"] if a.regime_probes and not a.regimes else [],
            needs=("regime_probes",))
    v.cross(p, lambda a: v.swept(a, {a.x[0]: "--x", a.y[0]: "--y"}), needs=("set", "x", "y"))
    p.set_defaults(run=run_chart)


def _chart_cross(a) -> list[str]:
    return v.steps_per_orbit(a.steps, max(o.resolved(a, "subharmonics"), default=1), "the largest --subharmonics")


def run_chart(args) -> int:
    from gearsym.analysis.chart import ChartSettings, stability_chart
    from gearsym.analysis.progress import limited
    from gearsym.cli.results import DeferredSignals, model_meta, run_limits, stop_meta
    from gearsym.engine.executor import Executor
    from gearsym.engine.settings import Settings
    from gearsym.errors import Interrupted

    cs = ChartSettings(seeds=args.seeds, resolution=args.resolution, regimes=args.regimes,
                       regime_probes=args.regime_probes,
                       **o.given(args, "subharmonics", "transient", "record", "settle", "lyapunov_periods"))
    system, model = _open(args, lambda system, model: [
        f"{flag} {v._shown(name)} is not a parameter of {model.name} (parameters: {', '.join(system.param_names)})"
        for flag, (name, *_) in (("--x", args.x), ("--y", args.y)) if name not in system.param_names])
    if args.regimes:
        system.require_meshes("impact regime chart")   # before the work
    settings = Settings(steps=args.steps)
    limits = run_limits(args)

    def log(line: str) -> None:   # each step done is a line (unless --quiet), and a check of --time-limit
        if not args.quiet:
            say(line, err=True)
        limits.tick(0)

    interrupted = None
    try:
        with limited(limits):
            chart = stability_chart(system, x=args.x, y=args.y, loci=args.loci, y0=args.y0, settings=settings,
                                    chart=cs, executor=Executor(workers=args.workers), log=log)
    except Interrupted as err:
        interrupted, chart = err, err.partial
    with DeferredSignals() as deferred:
        meta = model_meta(model, args.argv, args.option) | {
            "kind": "stability chart", "params": system.params, "settings": settings.as_dict(),
            "chart": cs.as_dict(), "loci_kinds": list(args.loci)} | (
            {"meshes": list(system.mesh_names)} if args.regimes else {}) | chart.meta() | stop_meta(limits)
        from gearsym.io.atomic import write_each
        from gearsym.io.export import write_result

        writers = []
        if args.out is not None:
            writers.append(lambda: write_result(args.out, chart.columns(), chart.rows(), meta))
        if args.plot is not None and (chart.loci or chart.regions):
            from gearsym.plot.chart import plot_chart

            writers.append(lambda: [plot_chart(chart, args.plot, **o.figure(args, model.title))])
        written = write_each(writers)
        _summarise_chart(chart)   # after the files: a reader that closes standard output early loses nothing
    return _finish(interrupted, written, f"{len(chart.loci)} loci", deferred,
                   asked=args.out is not None or args.plot is not None, empty="no locus traced", limits=limits)


def _summarise_chart(chart) -> None:
    from gearsym.analysis.chart_regimes import probe_note, regime_text

    xname, yname = chart.x[0], chart.y[0]
    for L in chart.loci:
        marks = "; ".join(f"{p.label} at {xname} = {p.x:.6g}, {yname} = {p.y:.6g}" for p in L.codim2)
        say(f"locus {L.id}: {L.name}, {len(L.points)} points; ends: {L.ends[0]}; {L.ends[1]}"
              + (f"; {marks}" if marks else ""))
    if not chart.loci:
        say("no locus in the box (no seeding resonance curve met a bifurcation of the kinds asked for)")
    for r in chart.regions:
        say(f"region {r.id} ({r.cells} cells) at {xname} = {r.x:.6g}, {yname} = {r.y:.6g}: {r.label}"
            + (f"; {regime_text(chart.meshes, r.regimes)}" if r.regimes else "") + probe_note(r.regimes, r.probes))


# --- basins ----------------------------------------------------------------------------------------

def add_basins(sub) -> None:
    p = sub.add_parser("basins", help="basin map: the attractor reached from each start of a grid of two states")
    _model_common(p)
    v.option(p, "--grid", rule=_grids, nargs=4, action="append", required=True, metavar=("STATE", "A", "B", "N"),
             help="a grid axis: N starts of STATE from A to B (give it twice: horizontal, then vertical)")
    v.option(p, "--match-tol", rule=v.positive, default="1e-5",
             help="two periodic attractors are one when their cycles agree within this, relative (default 1e-5)")
    o.add(p, o.FULL_TRANSIENT, o.TABLE, o.FORMAT, o.PLOT, o.MAX_POINTS, o.TIME_LIMIT)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "format"))
    v.cross(p, _basins_cross, needs=("grid",))
    v.cross(p, lambda a: [] if a.match_tol < 1 else [f"--match-tol must be below 1, not {a.match_tol:g}"],
            needs=("match_tol",))
    p.set_defaults(run=run_basins)


def _basins_cross(a) -> list[str]:
    problems = []
    if len(a.grid) != 2:
        problems.append(f"--grid must be given twice (horizontal, then vertical axis), not {len(a.grid)} time(s)")
    elif a.grid[0][0] == a.grid[1][0]:
        problems.append(f"the two --grid axes are the same state '{a.grid[0][0]}'")
    return problems


def run_basins(args) -> int:
    from gearsym.analysis.basins import BasinSettings, basins
    from gearsym.analysis.progress import limited
    from gearsym.cli.results import DeferredSignals, model_meta, run_limits, stop_meta
    from gearsym.engine.executor import Executor
    from gearsym.engine.settings import Settings
    from gearsym.errors import Interrupted

    bs = BasinSettings(match_tol=args.match_tol, progress=not args.quiet, stop_early=not args.full_transient,
                       **o.given(args, "transient", "record", "settle", "lyapunov_periods"))
    system, model = _open(args, lambda system, model: [
        f"--grid {v._shown(name)} is not a state of {model.name} (states: {', '.join(system.state_names)})"
        for name, *_ in args.grid if name not in system.state_names])
    settings = Settings(steps=args.steps)
    interrupted = None
    limits = run_limits(args)
    try:
        with limited(limits):
            result = basins(system, grid=tuple(args.grid), y0=args.y0, settings=settings, bs=bs,
                            executor=Executor(workers=args.workers))
    except Interrupted as err:
        interrupted, result = err, err.partial
    with DeferredSignals() as deferred:
        done = int((result.index >= 0).sum())
        meta = model_meta(model, args.argv, args.option) | {
            "kind": "basin map", "params": system.params, "settings": settings.as_dict(),
            "basin_settings": {k: getattr(bs, k) for k in ("transient", "record", "lyapunov_periods", "settle",
                                                           "bound", "match_tol", "stop_early")},
        } | result.meta() | stop_meta(limits)
        from gearsym.io.atomic import write_each
        from gearsym.io.export import write_result

        writers = []
        if done and args.out is not None:
            writers.append(lambda: write_result(args.out, result.columns(), result.rows(), meta))
        if done and args.plot is not None:
            from gearsym.plot.basins import plot_basins

            params = ", ".join(f"{k} = {system.params[k]:g}" for k in ("omega",) if k in system.params)
            title = f"{model.title}: {params}" if params else model.title
            writers.append(lambda: [plot_basins(result, args.plot, **o.figure(args, title))])
        written = write_each(writers)
        for a in result.attractors:   # after the files: a reader that closes standard output early loses nothing
            where = "" if a.shooting_state is None else " shooting state " + ", ".join(
                f"{n} = {x:.8g}" for n, x in zip(system.state_names, a.shooting_state))
            say(f"{a.name}: {a.cells} of {result.index.size} cells;{where}")
    return _finish(interrupted, written, f"{done} of {result.index.size} cells", deferred,
                   asked=args.out is not None or args.plot is not None, empty="no cell finished", limits=limits)


__all__ = ["add_basins", "add_chart"]
