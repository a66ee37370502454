"""Run a paper's jobs (cached, in parallel), draw its composite figures and record the run."""

from __future__ import annotations

import json
import time
from pathlib import Path

from gearsym.reproduce.framework import Figure, Paper
from gearsym.reproduce.runner import cache_problem, error_path, figure_path, is_done, load, run_job

PAPER_ZETAS = "zetas"


def run_paper(paper: Paper, out: Path, *, grid: str, figures: tuple[int, ...] | None = None, workers: int = 1,
              progress=print) -> dict:
    """Compute the jobs not yet cached; return the run record (also written to ``<out>/<paper>-run.json``).

    On Ctrl-C the record says which jobs are done and the exception propagates.
    """
    from gearsym.engine.executor import Executor

    out = Path(out)
    jobs = paper.jobs(grid, figures)
    todo = [j for j in jobs.values() if not is_done(out, j)]
    for job in todo:   # a cached table that is there but cannot be used is said, then computed again
        problem = cache_problem(out, job)
        if problem is not None and not problem.endswith("is missing"):
            progress(f"  {job.id}: the cached result is not used ({problem}); computing it again")
    progress(f"{paper.key}: {len(jobs)} jobs on the {grid} grid, {len(jobs) - len(todo)} cached, "
             f"{len(todo)} to compute on {workers} worker(s)")
    # the slowest kinds first, so the workers finish together
    order = {"bifurcation": 0, "strobe": 1, "spectra": 1, "resonance": 2, "poincare": 3, "timeseries": 4}
    todo.sort(key=lambda j: order[j.kind])
    started = time.perf_counter()
    record_path = out / f"{paper.key}-run.json"
    previous = _read(record_path)
    if not any(is_done(out, j) for j in paper.jobs(grid).values()):   # no result of the earlier runs is left:
        previous = {}                                                  # their time is no cost of these results
    spent = previous.get("seconds", 0.0) if previous.get("grid") == grid else 0.0
    done = 0
    try:
        for job_id in Executor(workers=workers).map(run_job, [(j, str(out)) for j in todo]):
            done += 1
            progress(f"  done {job_id} ({done}/{len(todo)}, {time.perf_counter() - started:.0f} s)")
    finally:
        elapsed = time.perf_counter() - started
        same = previous.get("grid") == grid
        # the worker counts of every run of this grid that computed jobs: their seconds are summed
        runs = set(previous.get("workers_runs") or [previous["workers"]]) if same and "workers" in previous else set()
        if done or not runs:
            runs.add(workers)
        record = {"paper": paper.key, "grid": grid, "workers": max(runs), "workers_runs": sorted(runs),
                  "jobs": len(jobs),
                  "computed": done, "seconds": spent + elapsed,
                  "complete": all(is_done(out, j) for j in paper.jobs(grid).values()),
                  # run_job records a refused job in its error file and removes the file when the job succeeds
                  "failed": [j.id for j in todo if error_path(out, j).is_file()],
                  "figures": sorted({f.number for f in paper.figures} if figures is None else figures)}
        from gearsym.io.atomic import write_text
        from gearsym.io.folders import make_folders

        make_folders(out)

        write_text(record_path, json.dumps(record, indent=2) + "\n")
    return record


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def results_of(paper: Paper, out: Path, grid: str) -> dict:
    """Every job of the grid whose table is there, loaded (job id -> result)."""
    found = {}
    for job_id, job in paper.jobs(grid).items():
        if is_done(out, job):
            found[job_id] = load(out, job)
    return found


def figure_title(job) -> str:
    return f"{job.model}: {job.command_options()}"


def figure_files(paper: Paper, fig: Figure, out: Path, grid: str, results: dict, target: Path) -> list[Path]:
    """The figure's images under ``target`` with stable names (copied or drawn); the ones that could be made."""
    from gearsym.io.folders import make_folders
    from gearsym.reproduce import plots

    make_folders(target)   # never through a link
    made = []
    if fig.draw == "each":
        for job in fig.jobs(grid):
            if job.id in results:
                dest = target / f"{paper.key}-fig{fig.number}-{job.id}.png"
                if job.kind == "spectra":   # drawn again from the table, so a change of the figure needs no rerun
                    plots.plot_spectra(results[job.id], dest, title=figure_title(job))
                else:
                    _copy(figure_path(out, job), dest)
                made.append(dest)
        return made
    dest = target / f"{paper.key}-fig{fig.number}.png"
    if fig.draw == "family":
        from gearsym.reproduce.aihara2022 import FAMILY, KS2

        if all(j in results for j in FAMILY):
            plots.plot_family([results[j] for j in FAMILY], [f"ks2 = {k:g}" for k in KS2], dest,
                              title="Both shafts: resonance curves for three driven-shaft stiffnesses")
            made.append(dest)
        for job in fig.jobs(grid):
            if job.kind != "resonance" and job.id in results:
                extra = target / f"{paper.key}-fig{fig.number}-{job.id}.png"
                _copy(figure_path(out, job), extra)
                made.append(extra)
    elif fig.draw == "intervals":
        from gearsym.reproduce.huang2016 import PAPER_INTERVALS, ZETA_SWEEPS

        have = [(z, results[j]) for z, j in ZETA_SWEEPS if j in results]
        if have:
            plots.plot_intervals([r for _, r in have], [z for z, _ in have], dest, paper=PAPER_INTERVALS,
                                 title="Frequency intervals without a period, against zeta")
            made.append(dest)
    return made


def _copy(source: Path, dest: Path) -> None:
    """Copy a job's figure atomically (a link at ``dest`` is refused, never written through)."""
    from gearsym.errors import OutputError
    from gearsym.io.atomic import write_bytes

    try:
        data = source.read_bytes()
    except OSError as err:
        raise OutputError(f"cannot read {source}: {err.strerror or err}") from None
    write_bytes(dest, data)
