"""Run a reproduction's jobs with the engine's own analyses, cache their tables, and load them back.

Each job writes ``<out>/tables/<id>-<key>.csv`` with its JSON sidecar
(:func:`gearsym.io.tables.write_table`) and its own figure
``<out>/figures/<id>-<key>.png`` (:mod:`gearsym.plot`). A job whose table,
sidecar (marked complete) and figure exist and pass :func:`is_done` (the
digests the sidecar records, the values read back) is not run again, so a
rerun reuses the results and an interrupted run resumes with the jobs not yet
done; any other cached table is computed again. Everything the report uses is
read back from the CSV files, fresh or cached (:mod:`gearsym.reproduce.readback`).

Settings of each kind (``Job.settings``):

* ``resonance``: ``start``, ``stop``, ``subharmonics`` (tuple), ``step`` (initial arclength), ``max_points``;
* ``bifurcation``: ``param``, ``start``, ``stop``, ``step``, ``sweep``, ``transient``, ``record``,
  ``lyapunov_periods``, ``settle``, ``ylim``;
* ``strobe``: ``param``, ``start``, ``stop``, ``step``, ``transient``, ``record``, ``ylim``: as ``bifurcation``, but
  each point is one continuous :func:`gearsym.simulate` run in absolute time, sampled every mesh period, and
  labelled from its samples alone (no exponent: a point without a period is ``unresolved``). A sweep along a
  frequency ratio ``rho_p`` or ``rho_e`` meets ratios of every denominator (each rational one analysed by the
  periodic tools over its own common period, one beyond the denominator limit refused with
  ``AperiodicForcingError``); the ``rho`` sweeps of Huang's sections 3.2 and 3.3 use this kind;
* ``poincare``: ``points``, ``transient``;
* ``timeseries``: ``transient``, ``duration``, ``samples_per_period``, ``points`` (of the label's map);
* ``spectra``: ``param``, ``start``, ``stop``, ``step``, ``transient``, ``duration``, ``max_frequency``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gearsym.reproduce.framework import Job
from gearsym.reproduce.readback import load  # noqa: F401 - the loader of what the jobs write

STEPS = 1024   # RK4 steps per forcing period, the papers' 1024 equal intervals (Aihara §3)


def table_path(out: Path, job: Job) -> Path:
    return Path(out) / "tables" / f"{job.stem()}.csv"


def figure_path(out: Path, job: Job) -> Path:
    return Path(out) / "figures" / f"{job.stem()}.png"


def is_done(out: Path, job: Job) -> bool:
    """The job's table, sidecar and figure exist, are whole, and belong to this job's recipe.

    The sidecar must be sealed (:func:`gearsym.io.tables.read_sidecar`: its
    own digest checks), be marked complete and carry this job's id and key
    and the model hash of the model as it derives now (a changed model file
    or default convention option); the CSV must match the digest its sidecar
    records and have its columns and row count, and every value must read
    back as this kind of job writes it (:func:`load`); the PNG must end with
    its closing chunk. A table that fails any of these (truncated, edited,
    copied from another recipe) counts as not done, so it is computed again
    rather than used.
    """
    return cache_problem(out, job) is None


PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def cache_problem(out: Path, job: Job) -> str | None:
    """Why the cached result of ``job`` in ``out`` cannot be used (``None``: it can), as one printable phrase."""
    from gearsym.errors import TableError, printable
    from gearsym.io.tables import read_sidecar, sidecar_path

    table = table_path(out, job)
    side = sidecar_path(table)
    figure = figure_path(out, job)
    for path in (table, side, figure):
        if not path.is_file():
            return f"'{path.name}' is missing"
    try:
        meta = read_sidecar(side)
    except TableError as err:
        return printable(err.problems[0].replace(str(side), side.name))
    if meta.get("complete") is not True:
        return f"'{side.name}' is not marked complete"
    if meta.get("job") != job.id or meta.get("key") != job.key():
        return f"'{side.name}' belongs to another recipe"
    try:
        now = loaded(job)[0].model_hash
    except Exception as err:   # noqa: BLE001 - a model that no longer derives: the job must run (and say why)
        return f"the model '{job.model}' does not derive now ({type(err).__name__})"
    if meta.get("hash") != now:   # the model file or a default convention option changed since
        return printable(f"it was computed from another version of '{job.model}' (model hash "
                         f"{str(meta.get('hash'))[:40]}, now {now})")
    try:
        load(out, job)
    except TableError as err:
        return printable(err.problems[0].replace(str(table), table.name))
    try:
        with open(figure, "rb") as fh:
            fh.seek(max(0, figure.stat().st_size - len(PNG_END)))
            tail = fh.read()
    except OSError:
        return f"'{figure.name}' is not readable"
    if tail != PNG_END:
        return f"'{figure.name}' is not a whole PNG image"
    return None


_SYSTEMS: dict = {}


def loaded(job: Job):
    """The compiled system of the job and what its model is (:class:`~gearsym.build.ModelInfo`), once per process
    and options, from the build layer's cache (derived only on a miss)."""
    from gearsym.build import open_model

    key = (job.model, job.options)
    if key not in _SYSTEMS:
        _SYSTEMS[key] = open_model(job.model, options=dict(job.options) or None, backend="c")
    system, info = _SYSTEMS[key]
    return info, system


def system_of(job: Job):
    """What the job's model is and its compiled system, its parameters set."""
    info, system = loaded(job)
    return info, system.with_params(**dict(job.params))


def _meta(job: Job, model, system) -> dict[str, Any]:
    return {"job": job.id, "key": job.key(), "recipe": job.recipe(), "model": model.name, "hash": model.model_hash,
            "title": model.title, "params": system.params, "complete": True,
            "options": dict(model.options)}


def run_job(task: tuple[Job, str]) -> str:
    """Compute one job unless cached; return its id. Module-level, so the executor can run it in a worker."""
    job, out = task
    out = Path(out)
    if is_done(out, job):
        return job.id
    from gearsym.errors import GearsymError, Interrupted
    from gearsym.io.atomic import write_text
    from gearsym.io.folders import make_folders

    make_folders(out, "tables", "figures")   # never through a link planted at either

    error = error_path(out, job)
    try:
        model, system = system_of(job)
        _run(job, out, model, system)
    except Interrupted:
        raise
    except GearsymError as err:   # a recipe the model refuses: recorded, and the other jobs go on
        write_text(error, str(err) + "\n")
        return f"{job.id} FAILED: {err}"
    if error.exists():
        error.unlink()
    return job.id


def error_path(out: Path, job: Job) -> Path:
    return Path(out) / "tables" / f"{job.stem()}.error.txt"


def _run(job, out, model, system) -> None:
    {"resonance": _resonance, "bifurcation": _bifurcation, "strobe": _strobe, "poincare": _poincare, "timeseries": _timeseries,
     "spectra": _spectra}[job.kind](job, out, model, system)


def _settings():
    from gearsym.engine.settings import Settings

    return Settings(steps=STEPS)


def _resonance(job, out, model, system) -> None:
    from gearsym.analysis.continuation import ContinuationSettings, resonance_curve
    from gearsym.errors import NoSolutionError
    from gearsym.io.tables import write_branches
    from gearsym.plot.resonance import plot_resonance

    cont = ContinuationSettings(subharmonics=tuple(job.get("subharmonics", (2,))), step=job.get("step", 0.02),
                                max_points=job.get("max_points", 1000))
    try:
        branches = resonance_curve(system, start=job.get("start"), stop=job.get("stop"), settings=_settings(),
                                   cont=cont)
    except NoSolutionError as err:   # no orbit to start from: an empty, complete table that says why
        branches = []
        note = str(err)
    else:
        note = ""
    meta = _meta(job, model, system) | {"kind": "resonance curve", "param": "omega", "note": note}
    write_branches(branches, table_path(out, job), system.state_names, meta)
    _plot_or_note(plot_resonance, branches, figure_path(out, job), title=f"{model.title}: {job.command_options()}")


def _plot_or_note(plot, data, path, **kw) -> None:
    if data:
        plot(data, path, **kw)
    else:
        from gearsym.plot.figures import plt, save

        fig, ax = plt.subplots(figsize=(5, 2))
        ax.text(0.5, 0.5, "no result (see the table's sidecar)", ha="center", va="center")
        ax.set_axis_off()
        save(fig, path)


def _bifurcation(job, out, model, system) -> None:
    from gearsym.analysis.bifurcation import bifurcation_diagram
    from gearsym.analysis.sweep import SweepSettings
    from gearsym.io.tables import write_table
    from gearsym.plot.bifurcation import plot_bifurcation

    ss = SweepSettings(transient=job.get("transient", 1000), record=job.get("record", 32),
                       lyapunov_periods=job.get("lyapunov_periods", 1000), settle=job.get("settle", 10000),
                       mesh_quantities=False,   # the paper's columns only
                       stop_early=False)   # the full transient, as the stored reproductions were made
    table = bifurcation_diagram(system, param=job.get("param", "omega"), start=job.get("start"),
                                stop=job.get("stop"), step=job.get("step"), sweep=job.get("sweep", "up"),
                                settings=_settings(), ss=ss)
    meta = _meta(job, model, system) | {"kind": "bifurcation diagram", "param": table.param,
                                        "section": "forcing phase 0 (t = k T)"}
    write_table(table_path(out, job), table.columns(), table.rows(), meta)
    ylim = job.get("ylim")
    plot_bifurcation(table, figure_path(out, job), title=f"{model.title}: {job.command_options()}",
                     ylim=None if ylim is None else tuple(ylim))


def _strobe(job, out, model, system) -> None:
    from gearsym.analysis.classify import ClassifySettings, Motion, classify
    from gearsym.analysis.sweep import SweepPoint, SweepTable, parameter_values
    from gearsym.engine.simulate import simulate
    from gearsym.io.tables import write_table
    from gearsym.plot.bifurcation import plot_bifurcation

    param = job.get("param", "omega")
    transient, record = job.get("transient", 300), job.get("record", 32)
    n = system.n_state
    y = np.zeros(n)
    points = []
    for value in parameter_values(job.get("start"), job.get("stop"), job.get("step")):
        at = system.with_params(**{param: float(value)})
        T = at.reference_period   # every mesh period, whatever the common period at this value
        sim = simulate(at, y, (0.0, (transient + record) * T), t_eval=T * np.arange(transient + record + 1),
                       settings=_settings())
        if not sim.success:
            points.append(SweepPoint("up", float(value), Motion("failed", 0, f"{sim.status}: {sim.message}"),
                                     np.empty((0, n)), math.nan, math.nan, T, np.full(n, math.nan)))
            y = np.zeros(n)
            continue
        samples = sim.y[:, transient + 1:].T.copy()
        points.append(SweepPoint("up", float(value), classify(samples, cs=ClassifySettings()), samples, math.nan,
                                 math.nan, T, sim.y[:, -1].copy()))
        y = sim.y[:, -1].copy()
    table = SweepTable(param, tuple(points), system.state_names)
    meta = _meta(job, model, system) | {"kind": "stroboscopic sweep (continuous simulation per point)",
                                        "param": param, "section": "every mesh period in absolute time"}
    write_table(table_path(out, job), table.columns(), table.rows(), meta)
    ylim = job.get("ylim")
    plot_bifurcation(table, figure_path(out, job), title=f"{model.title}: {job.command_options()}",
                     lyapunov_panel=False, ylim=None if ylim is None else tuple(ylim))


def _poincare(job, out, model, system) -> None:
    from gearsym.analysis.poincare import PoincareSettings, poincare
    from gearsym.io.tables import write_table
    from gearsym.plot.poincare import plot_poincare

    ps = PoincareSettings(points=job.get("points", 1000), transient=job.get("transient", 1000))
    result = poincare(system, None, settings=_settings(), ps=ps)
    rows = [[k, float(t), *[float(x) for x in y]] for k, (t, y) in enumerate(zip(result.times, result.points))]
    meta = _meta(job, model, system) | {"kind": "poincare map"} | result.as_dict() | {"complete": True}
    write_table(table_path(out, job), ["point", "t", *system.state_names], rows, meta)
    plot_poincare(result, figure_path(out, job), title=model.title, subtitle=job.command_options())


def _timeseries(job, out, model, system) -> None:
    from gearsym.analysis.poincare import PoincareSettings, poincare
    from gearsym.analysis.spectra import TimeSeriesSettings, timeseries
    from gearsym.io.tables import write_table
    from gearsym.plot.timeseries import plot_timeseries

    transient = job.get("transient", 1000)
    ts = TimeSeriesSettings(transient=transient, duration=job.get("duration", 200),
                            samples_per_period=job.get("samples_per_period", 128))
    series = timeseries(system, settings=_settings(), ts=ts)
    # the label and lambda1 of the same attractor, from its stroboscopic map (shorter than a full run)
    label = poincare(system, None, settings=_settings(),
                     ps=PoincareSettings(points=job.get("points", 300), transient=transient))
    spec = series.spectrum
    rows = [[float(f), *[float(a) for a in amp]] for f, amp in zip(spec.frequency, spec.amplitude.T)]
    u = series.y[0]
    meta = _meta(job, model, system) | {"kind": "time series spectrum", "frequency_unit": spec.unit,
                                        "response_amplitude": float((u.max() - u.min()) / 2)} | {
        "map": label.as_dict() | {"complete": True}}
    write_table(table_path(out, job), ["frequency", *system.state_names], rows, meta)
    plot_timeseries(series, figure_path(out, job), title=f"{model.title}: {job.command_options()}",
                    window=20, max_frequency=job.get("max_frequency", 3.0))


def _spectra(job, out, model, system) -> None:
    """At each value: a time series from the previous value's end state; its half peak-to-peak and spectrum."""
    from gearsym.analysis.spectra import TimeSeriesSettings, timeseries
    from gearsym.analysis.sweep import parameter_values
    from gearsym.errors import IntegrationError
    from gearsym.io.tables import write_table
    from gearsym.reproduce.plots import plot_spectra

    param = job.get("param", "omega")
    ts = TimeSeriesSettings(transient=job.get("transient", 300), duration=job.get("duration", 64),
                            samples_per_period=32)
    fmax = job.get("max_frequency", 3.0)
    rows = []
    y = None
    for value in parameter_values(job.get("start"), job.get("stop"), job.get("step")):
        at = system.with_params(**{param: float(value)})
        try:
            series = timeseries(at, y, settings=_settings(), ts=ts)
        except IntegrationError:
            rows.append([float(value), math.nan, math.nan, math.nan])
            y = None
            continue
        u = series.y[0]
        y = series.y[:, -1]
        amp = float((u.max() - u.min()) / 2)
        spec = series.spectrum
        for f, a in zip(spec.frequency, spec.amplitude[0]):
            if 0 < f <= fmax:
                rows.append([float(value), amp, float(f), float(a)])
    meta = _meta(job, model, system) | {"kind": "spectrum map", "param": param,
                                        "coordinate": system.state_names[0]}
    columns = [param, "response_amplitude", "frequency", "spectral_amplitude"]
    write_table(table_path(out, job), columns, rows, meta)
    plot_spectra(load(out, job), figure_path(out, job), title=f"{model.title}: {job.command_options()}")
