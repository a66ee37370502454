"""The chaos commands ``poincare``, ``lyapunov`` and ``timeseries``, and what they share with ``bifurcation``
(:mod:`gearsym.cli.bifurcation`).

The options they share with other commands are declared in
:mod:`gearsym.cli.options`, the others here; every number and output path has
a rule of :mod:`gearsym.cli.validate` and is checked before the model is
derived; names that depend on the model (``--coordinate``, ``--section``,
``--y0``) are checked once it is compiled, still before anything is
integrated. Tables are CSV with a JSON sidecar,
written atomically; an interrupted sweep saves the points it finished.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from gearsym.cli import options as o
from gearsym.cli import validate as v
from gearsym.io.atomic import write_each
from gearsym.io.terminal import say


# --- rules local to these commands -----------------------------------------------------------------

def _separation(raw) -> float:
    """``--separation``: within :class:`~gearsym.analysis.lyapunov.LyapunovSettings`' bounds [1e-12, 0.01)."""
    value = v.number(raw)
    if not 1e-12 <= value < 1e-2:   # gearsym.analysis.lyapunov.MIN_SEPARATION (not imported: the parser stays light)
        raise v.Invalid(f"must be a number in [1e-12, 0.01), not {v._shown(raw)}")
    return value


# --- arguments shared by the four commands ---------------------------------------------------------

def _common(p: argparse.ArgumentParser, *, coordinate: bool = True) -> None:
    o.add(p, o.MODEL, o.OPTION, o.SET, o.STEPS, o.Y0, *([o.COORDINATE] if coordinate else []), o.QUIET)


def _build(args, *, forced: bool, param: str | None = None, ends=()):
    """The compiled system with ``--set`` applied, and ``--y0``/``--coordinate`` checked against it."""
    from gearsym.build import open_model
    from gearsym.errors import ParameterError, UsageError

    system, model = open_model(args.model, options=args.option, backend="c", forced=forced)
    problems: list[str] = []
    try:
        system = v.configure(system, args.set, param=param, ends=ends) if forced else system.with_params(**args.set)
    except ParameterError as err:   # reported together with the problems below
        problems += err.problems
    if args.y0 is not None and len(args.y0) != system.n_state:
        problems.append(f"--y0 needs {system.n_state} numbers ({', '.join(system.state_names)}), not {len(args.y0)}")
    coordinate = 0
    name = getattr(args, "coordinate", None)
    if name is not None:
        if name not in system.state_names:
            problems.append(f"--coordinate {v._shown(name)} is not a state of {model.name} "
                            f"(states: {', '.join(system.state_names)})")
        else:
            coordinate = system.state_names.index(name)
    if problems:
        raise UsageError(problems)
    return model, system, coordinate


def _settings(args):
    from gearsym.engine.settings import Settings

    return Settings(steps=args.steps, **({"saltation": False} if getattr(args, "no_saltation", False) else {}))


def _params_text(system, names=("omega",)) -> str:
    shown = [f"{k} = {system.params[k]:g}" for k in names if k in system.params]
    return ", ".join(shown)


@dataclass(frozen=True)
class ModelRef:
    """A picklable recipe for a compiled system: the model name or path, its options and the backend.

    Fixed-start sweeps on several workers rebuild the system from it in each
    worker process (from the manifest cache; once per process by the sweep).
    """

    model: str
    options: tuple[tuple[str, str], ...] = ()
    backend: str = "c"

    def __call__(self):
        from gearsym.build import load_system

        return load_system(self.model, options=dict(self.options) or None, backend=self.backend)


def _finish(interrupted, written, what: str, deferred, *, limits=None) -> int:
    """The last lines of a command whose result may be partial: ``interrupted`` is the
    :class:`~gearsym.errors.Interrupted` or :class:`~gearsym.errors.WorkerError` that cut it short, if any;
    ``limits`` (:class:`~gearsym.analysis.progress.Limits`) says whether ``--max-points`` or ``--time-limit``
    did (exit code 5)."""
    from gearsym.cli.results import stopped
    from gearsym.errors import Interrupted

    if interrupted is not None:
        where = f"saved to {', '.join(str(p) for p in written)}" if written else "nothing saved (no --out or --plot)"
        if isinstance(interrupted, Interrupted) and limits is not None and limits.reason is not None:
            return stopped(limits, f"{what} done", where)
        if isinstance(interrupted, Interrupted):
            say(f"gearsym: interrupted after {what}; {where}", err=True)
        else:
            say(f"gearsym: error: {interrupted.problems[0]}; {what} done, {where}", err=True)
        return interrupted.exit_code
    for path in written:
        say(f"wrote {path}", err=True)
    if deferred.received:
        raise KeyboardInterrupt
    return 0


# --- poincare --------------------------------------------------------------------------------------

def add_poincare(sub) -> None:
    p = sub.add_parser("poincare", help="Poincaré map (stroboscopic, switching surface or hyperplane) with lambda1")
    _common(p)
    v.option(p, "--points", rule=v.whole(1, 10**7), default="500", help="section points (default 500)")
    o.add(p, o.TRANSIENT)
    p.add_argument("--section", default="phase", metavar="SECTION",
                   help="phase (default, forcing phase 0), phase:RAD, surface:NAME[:+|:-] (a switching surface), "
                        "or plane:STATE=VALUE[:+|:-|:both]")
    o.add(p, o.POINCARE_INTERVAL)
    v.option(p, "--max-duration", rule=v.positive, default="100000",
             help="give up after this many periods (model time) without enough crossings (default 100000)")
    p.add_argument("--no-lyapunov", action="store_true", help="skip the largest exponent")
    o.add(p, o.JSON, o.TABLE, o.FORMAT, o.PLOT, o.TIME_LIMIT)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "format"))
    p.set_defaults(run=run_poincare)


def run_poincare(args) -> int:
    from gearsym.analysis.poincare import PoincareSettings, parse_section, poincare
    from gearsym.analysis.progress import limited
    from gearsym.cli.results import DeferredSignals, model_meta, run_limits, stop_meta
    from gearsym.errors import Interrupted
    from gearsym.io.export import write_result
    from gearsym.io.tables import dumps
    from gearsym.plot.poincare import exponent_text

    model, system, coordinate = _build(args, forced=False)
    section = parse_section(args.section, state_names=system.state_names, surfaces=system.switching_names)
    ps = PoincareSettings(points=args.points, transient=args.transient, lyapunov=not args.no_lyapunov,
                          interval=args.interval, max_duration=args.max_duration, progress=not args.quiet)
    settings = _settings(args)
    interrupted = None
    limits = run_limits(args)
    try:
        with limited(limits):
            result = poincare(system, args.y0, section=section, settings=settings, ps=ps)
    except Interrupted as err:
        interrupted, result = err, err.partial
    with DeferredSignals() as deferred:
        summary = result.as_dict() | {"model": model.name, "hash": model.model_hash}
        if interrupted is not None:
            summary["interrupted"] = True
        if args.json:
            say(dumps(summary))
        else:
            short = ((" (stopped)" if limits.reason else " (interrupted)") if interrupted is not None
                     else f" (fewer than {args.points} within --max-duration)")
            say(f"{model.name}: {len(result.points)} points on the section {section}"
                + ("" if result.complete else short))
            if result.motion is not None:
                say(f"motion: {result.motion.label} ({result.motion.reason})")
            if result.lyapunov is not None:
                if result.lyapunov.note:
                    say(result.lyapunov.note)
                say(exponent_text(result.lyapunov).replace("$\\lambda_1$", "lambda1"))
        written = []
        meta = model_meta(model, args.argv, args.option) | {"kind": "poincare map", "params": system.params,
                                                            "settings": settings.as_dict()} | result.as_dict()
        if interrupted is not None:
            meta["interrupted"] = True
        meta |= stop_meta(limits)
        writers = []
        if args.out is not None:
            writers.append(lambda: write_result(args.out, result.columns(), result.rows(), meta))
        if args.plot is not None:
            from gearsym.plot.poincare import plot_poincare

            # --title replaces both lines of the model's title (the model and the values drawn at)
            subtitle = _params_text(system) if args.title is None else ""
            writers.append(lambda: [plot_poincare(result, args.plot, coordinate=coordinate, subtitle=subtitle,
                                                  **o.figure(args, model.title))])
        written = write_each(writers)
    code = _finish(interrupted, written, f"{len(result.points)} section points", deferred, limits=limits)
    if interrupted is None and not result.complete:
        say(f"gearsym: error: only {len(result.points)} of {args.points} section points within "
            f"--max-duration {args.max_duration:g}", err=True)
        return 3
    return code


# --- lyapunov --------------------------------------------------------------------------------------

def add_lyapunov(sub) -> None:
    p = sub.add_parser("lyapunov",
                       help="Lyapunov exponents: tangent dynamics with saltation and QR, or two trajectories")
    _common(p, coordinate=False)
    p.add_argument("--spectrum", action="store_true", help="all exponents (default: the largest)")
    o.add(p, o.TRANSIENT, o.LYAPUNOV_DURATION, o.LYAPUNOV_INTERVAL)
    p.add_argument("--method", choices=("tangent", "two-trajectory"), default="tangent",
                   help="tangent dynamics with saltation (default), or the two-trajectory cross-check")
    v.option(p, "--blocks", rule=v.whole(2, 10**6), default="20", help="blocks of the error estimate (default 20)")
    v.option(p, "--separation", rule=_separation, default="1e-8",
             help="relative start distance of the two-trajectory method, in [1e-12, 0.01) (default 1e-8)")
    p.add_argument("--no-saltation", action="store_true",
                   help="drop the saltation matrices from the tangent dynamics (to see what they change)")
    o.add(p, o.JSON)
    p.set_defaults(run=run_lyapunov)


def run_lyapunov(args) -> int:
    from gearsym.analysis.lyapunov import LyapunovSettings, lyapunov
    from gearsym.io.tables import dumps

    lyap = LyapunovSettings(transient=args.transient, duration=args.duration, interval=args.interval,
                            spectrum=args.spectrum, method=args.method, blocks=args.blocks,
                            separation=args.separation, progress=not args.quiet)
    model, system, _ = _build(args, forced=False)
    result = lyapunov(system, args.y0, settings=_settings(args), lyap=lyap)
    if args.json:
        say(dumps(result.as_dict() | {"model": model.name, "hash": model.model_hash}))
        return 0
    say(f"{model.name}: {args.method} method, transient {result.transient:g}, duration {result.duration:g} "
          f"({result.unit}), renormalised every {result.interval:g}"
          + (" (chosen)" if result.interval_chosen and args.method == "tangent" else "")
          + ("" if result.saltation else ", WITHOUT saltation"))
    if result.note:
        say(result.note + ("; give --y0 to start elsewhere" if result.from_start else ""))
    for k, (lam, err) in enumerate(zip(result.exponents_per_time, result.error), start=1):
        line = f"lambda{k} = {lam:.6g} +- {err:.2g} per unit time"
        if result.exponents_per_period is not None:
            line += (f" = {result.exponents_per_period[k - 1]:.6g} +- {result.error_per_period[k - 1]:.2g} "
                     "per forcing period")
        say(line)
    if args.spectrum:
        say(f"sum = {float(sum(result.exponents_per_time)):.10g} per unit time")
    return 0


# --- timeseries ------------------------------------------------------------------------------------

def add_timeseries(sub) -> None:
    p = sub.add_parser("timeseries", help="time history, phase portrait, Poincaré points and FFT spectrum")
    _common(p)
    o.add(p, o.TRANSIENT, o.TIMESERIES_DURATION)
    v.option(p, "--samples-per-period", rule=v.whole(2, 2**20), default="128",
             help="output samples per forcing period, per unit time if autonomous (default 128)")
    v.option(p, "--window", rule=v.positive, default="20",
             help="periods (model time) shown in the time-history panel (default 20)")
    v.option(p, "--max-frequency", rule=v.positive, default="5",
             help="upper limit of the spectrum panel, in forcing frequencies (default 5)")
    o.add(p, o.TABLE, o.FORMAT)
    v.option(p, "--spectrum-out", rule=o.TABLE.rule, default=None,
             help="table of the amplitude spectrum (frequency, every state and, for a gear train, every mesh "
                  "force): X.csv, or X.mat with --format mat")
    o.add(p, o.PLOT, o.UNITS)
    o.add_figure(p)
    v.cross(p, o.format_agrees, needs=("out", "spectrum_out", "format"))
    p.set_defaults(run=run_timeseries)


def run_timeseries(args) -> int:
    from gearsym.analysis.spectra import TimeSeriesSettings, timeseries
    from gearsym.cli.results import DeferredSignals, model_meta
    from gearsym.io.export import write_result

    ts = TimeSeriesSettings(transient=args.transient, duration=args.duration,
                            samples_per_period=args.samples_per_period)
    model, system, coordinate = _build(args, forced=False)
    scales = system.physical_scales() if args.units == "physical" else None   # refused before the work
    settings = _settings(args)
    series = timeseries(system, args.y0, settings=settings, ts=ts)
    shown = series if scales is None else series.in_seconds(scales)   # s, Hz, N and um; the states as they are
    with DeferredSignals() as deferred:
        spec = shown.spectrum
        name = system.state_names[coordinate]
        force_unit, dte_unit = ("N", "um") if scales is not None else ("model", "model")
        peaks = sorted(range(1, len(spec.frequency)), key=lambda k: -spec.amplitude[coordinate, k])[:5]
        say(f"{model.name}: {len(series.t)} samples over {args.duration:g} "
              f"{'reference periods' if series.period else 'time units'}, {len(series.events)} switching crossings, "
              f"{len(series.poincare)} Poincaré points")
        if series.spectrum_span is not None and series.spectrum_span < args.duration:
            say(f"the spectra are over the last {series.spectrum_span:g} reference periods: whole common periods "
                f"of {system.period_multiple} reference periods, so that their lines are exact")
        say(f"largest spectral lines of {name} ({spec.unit}): "
              + ", ".join(f"{spec.frequency[k]:.4g} ({spec.amplitude[coordinate, k]:.4g})" for k in sorted(peaks)))
        forces = shown.force_spectrum
        for j, mesh in enumerate(shown.mesh_names):
            top = sorted(sorted(range(1, len(forces.frequency)), key=lambda k: -forces.amplitude[j, k])[:5])
            say(f"largest spectral lines of the force of mesh {mesh} ({forces.unit}; {force_unit}): "
                + ", ".join(f"{forces.frequency[k]:.4g} ({forces.amplitude[j, k]:.4g})" for k in top))
        force_columns = [f"force_{m}" for m in shown.mesh_names]
        dte_columns = [f"dte_{m}" for m in shown.mesh_names]
        meta = model_meta(model, args.argv, args.option) | {
            "kind": "time series", "params": system.params, "settings": settings.as_dict(),
            "transient": args.transient, "duration": args.duration, "samples_per_period": args.samples_per_period,
            "period": shown.period, "units": args.units, "column_units": {
                "t": shown.time_unit or "model", **{s: "model" for s in system.state_names},
                **{c: force_unit for c in force_columns}, **{c: dte_unit for c in dte_columns}}}
        if scales is not None:
            from gearsym.analysis.gear_quantities import physical_frequency

            meta["physical"] = {"scales": scales} | physical_frequency(system, scales)
            if "omega_rpm" in meta["physical"]:
                say(f"mesh frequency {meta['physical']['omega_hz']:.6g} Hz: {meta['physical']['omega_rpm']:.6g} rpm "
                    f"of {system.rpm_of}")
        writers = []
        if args.out is not None:
            history = ([float(shown.t[k]), *[float(x) for x in shown.y[:, k]],
                        *([] if shown.forces is None else [*map(float, shown.forces[:, k]),
                                                           *map(float, shown.dtes[:, k])])]
                       for k in range(len(shown.t)))
            writers.append(lambda: write_result(args.out, ["t", *system.state_names, *force_columns, *dte_columns],
                                                history, meta))
        if args.spectrum_out is not None:
            lines = ([float(spec.frequency[k]), *[float(a) for a in spec.amplitude[:, k]],
                      *([] if forces is None else map(float, forces.amplitude[:, k]))] for k in range(len(spec.frequency)))
            writers.append(lambda: write_result(
                args.spectrum_out, ["frequency", *system.state_names, *force_columns], lines,
                meta | {"kind": "amplitude spectrum", "frequency_unit": spec.unit, "mean_removed": True,
                        "spectrum_span": series.spectrum_span,
                        "window": "rectangular", "column_units": {
                            "frequency": spec.unit, **{s: "model" for s in system.state_names},
                            **{c: force_unit for c in force_columns}}}))
        if args.plot is not None:
            from gearsym.plot.timeseries import plot_timeseries

            title = f"{model.title}: {_params_text(system)}" if _params_text(system) else model.title
            top_frequency = args.max_frequency * (spec.frequency[1] / series.spectrum.frequency[1])   # in Hz, too
            writers.append(lambda: [plot_timeseries(shown, args.plot, coordinate=coordinate, window=args.window,
                                                    max_frequency=top_frequency, **o.figure(args, title))])
        written = write_each(writers)
    return _finish(None, written, "", deferred)


__all__ = ["ModelRef", "add_bifurcation", "add_lyapunov", "add_poincare", "add_timeseries"]
