"""What ``gearsym reproduce`` reads from and writes to ``--out``: cached tables, the report, progress, Ctrl-C.

A cached table in ``--out`` that is truncated, edited or belongs to another
recipe must never be used as a result; an ``--out`` that cannot be used is a
user error (exit 2, one line, no traceback) found before any job runs.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

import gearsym

from gearsym.cli.main import main
from gearsym.io.tables import sidecar_path, write_table
from gearsym.reproduce.framework import Job
from gearsym.reproduce.runner import figure_path, is_done, table_path

JOB = Job("probe_map", "poincare", "neither_shaft", settings=(("points", 5), ("transient", 3)))
COLUMNS = ["point", "t", "x", "v"]
ROWS = [[k, float(k), 0.5 * k, -0.25 * k] for k in range(40)]


def _cache(out: Path, job: Job = JOB) -> None:
    """A whole cached result of ``job``: table, sidecar (complete, its id and key) and a real PNG."""
    from gearsym.plot.figures import plt, save

    table = table_path(out, job)
    table.parent.mkdir(parents=True)
    write_table(table, COLUMNS, ROWS, {"job": job.id, "key": job.key(), "complete": True,
                                       "hash": gearsym.derive(job.model).model_hash})
    figure_path(out, job).parent.mkdir(parents=True)
    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    save(fig, figure_path(out, job))


def test_a_whole_cached_result_is_used(tmp_path):
    _cache(tmp_path)
    assert is_done(tmp_path, JOB)


def _truncate_table(out):
    table = table_path(out, JOB)
    lines = table.read_text(encoding="utf-8").splitlines(keepends=True)
    table.write_text("".join(lines[:len(lines) // 2]), encoding="utf-8")


def _garbage_table(out):
    table_path(out, JOB).write_text("a,b\n", encoding="utf-8")


def _other_key(out):
    side = sidecar_path(table_path(out, JOB))
    meta = json.loads(side.read_text(encoding="utf-8"))
    side.write_text(json.dumps(meta | {"key": "000000000000"}), encoding="utf-8")


def _other_job(out):
    side = sidecar_path(table_path(out, JOB))
    meta = json.loads(side.read_text(encoding="utf-8"))
    side.write_text(json.dumps(meta | {"job": "another_job"}), encoding="utf-8")


def _other_model_hash(out):
    """As if the model file or a default convention option changed after the table was computed."""
    side = sidecar_path(table_path(out, JOB))
    meta = json.loads(side.read_text(encoding="utf-8"))
    side.write_text(json.dumps(meta | {"hash": "0" * 16}), encoding="utf-8")


def _truncate_figure(out):
    png = figure_path(out, JOB)
    data = png.read_bytes()
    png.write_bytes(data[:len(data) // 2])


def _complete_as_text(out):
    side = sidecar_path(table_path(out, JOB))
    meta = json.loads(side.read_text(encoding="utf-8"))
    side.write_text(json.dumps(meta | {"complete": "no"}), encoding="utf-8")


@pytest.mark.parametrize("damage", [_truncate_table, _garbage_table, _other_key, _other_job, _other_model_hash,
                                    _truncate_figure,
                                    _complete_as_text])
def test_a_damaged_or_foreign_cached_result_is_not_used(tmp_path, damage):
    _cache(tmp_path)
    damage(tmp_path)
    assert not is_done(tmp_path, JOB)


def test_run_paper_says_that_it_computes_a_damaged_table_again(tmp_path):
    """The progress names the job whose cached table is refused, and the run record counts it as to compute."""
    from gearsym.reproduce import paper
    from gearsym.reproduce.run import run_paper

    the_paper = paper("aihara2022")
    job = the_paper.jobs("quick", (3,))["neither_bifurcation"]
    _cache(tmp_path, job)
    _garbage_table_of = table_path(tmp_path, job)
    _garbage_table_of.write_text("a,b\n", encoding="utf-8")
    said = []

    class Stop(Exception):
        pass

    def progress(line):
        said.append(line)
        if line.startswith("aihara2022:"):
            raise Stop   # stop before the job is computed: only what was said matters here

    with pytest.raises(Stop):
        run_paper(the_paper, tmp_path, grid="quick", figures=(3,), progress=progress)
    assert any("neither_bifurcation: the cached result is not used" in s for s in said)
    assert "1 to compute" in said[-1]


def _cli(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="symbolic links")
def test_out_that_is_a_dangling_symlink_is_a_user_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")
    code, out, err = _cli(["reproduce", "aihara2022", "--quick", "--figure", "3", "--out", "dangling"], capsys)
    assert code == 2
    assert out == ""
    assert err.strip().splitlines() == ["gearsym: error: --out 'dangling': is a symbolic link to a path that "
                                        "does not exist"]
    assert not (tmp_path / "nowhere").exists()


def test_empty_out_is_a_user_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(["reproduce", "aihara2022", "--quick", "--figure", "3", "--out", ""], capsys)
    assert code == 2
    assert err.strip().splitlines() == ["gearsym: error: --out must name a directory, not ''"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc refuses new folders on Linux only")
def test_out_where_no_folder_can_be_made_is_a_user_error_before_any_job(tmp_path, capsys, monkeypatch):
    """Permission bits say nothing of /proc (or a read-only mount): the folder is made before the jobs run."""
    import gearsym.reproduce.run as run

    monkeypatch.setattr(run, "run_paper", lambda *a, **k: pytest.fail("a job ran"))
    code, out, err = _cli(["reproduce", "aihara2022", "--quick", "--figure", "3", "--out",
                           "/proc/gearsym-probe/out"], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("gearsym: error: --out '/proc/gearsym-probe/out': cannot write there: ")


class _ClosedPipe:
    """Standard error whose reader went away: every write fails with EPIPE."""

    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        raise BrokenPipeError(32, "Broken pipe")


def test_a_closed_progress_pipe_neither_stops_the_run_nor_skips_the_report(tmp_path, monkeypatch):
    """``gearsym reproduce ... 2>&1 | head -1``: the jobs after the reader left still run and the report is written."""
    import gearsym.reproduce.run as run

    calls = []

    def fake_run_paper(paper, out, *, grid, figures, workers, progress):
        for k in range(3):
            progress(f"  done job{k}")
            calls.append(k)
        return {}

    monkeypatch.setattr(run, "run_paper", fake_run_paper)
    monkeypatch.setattr(sys, "stderr", _ClosedPipe())
    code = main(["reproduce", "aihara2022", "--quick", "--figure", "3", "--out", str(tmp_path / "o")])
    assert code == 0
    assert calls == [0, 1, 2]
    assert (tmp_path / "o" / "reproduction.md").is_file()


def test_the_report_in_out_has_no_links_that_do_not_resolve(tmp_path):
    """``DIR/reproduction.md`` sits outside docs/: every relative link in it must point at a file there."""
    import re

    from gearsym.reproduce import PAPER_KEYS, paper
    from gearsym.reproduce.report import write_report

    report = write_report([paper(k) for k in PAPER_KEYS], tmp_path, tmp_path / "reproduction.md",
                          figures_dir=tmp_path / "figures" / "report")
    text = report.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert [t for t in targets if not (tmp_path / t).is_file()] == []
    assert "`docs/cli.md`" in text


def test_the_report_in_docs_keeps_its_links(tmp_path):
    from gearsym.reproduce import PAPER_KEYS, paper
    from gearsym.reproduce.report import write_report

    for page in ("cli.md", "models.md"):
        (tmp_path / page).write_text("# page\n", encoding="utf-8")
    report = write_report([paper(k) for k in PAPER_KEYS], tmp_path / "out", tmp_path / "reproduction.md",
                          figures_dir=tmp_path / "figures")
    text = report.read_text(encoding="utf-8")
    assert "[cli.md](cli.md)" in text
    assert "[models.md](models.md#why-the-built-in-defaults-are-what-they-are)" in text


class OneJob:
    """An executor that reports the first job done without computing it (only the run record matters)."""

    def __init__(self, *, workers):
        pass

    def map(self, fn, tasks):
        yield tasks[0][0].id


def test_the_measured_time_names_every_worker_count_it_sums(tmp_path, monkeypatch):
    """A run on 2 workers, then one on 1 worker: the summed time is not "on 1 worker(s)"."""
    import gearsym.engine.executor as executor
    import gearsym.reproduce.run as run_module
    from gearsym.reproduce import paper
    from gearsym.reproduce.report import paper_section
    from gearsym.reproduce.run import run_paper

    monkeypatch.setattr(executor, "Executor", OneJob)
    the_paper = paper("aihara2022")
    earlier = next(j for j in the_paper.jobs("quick").values() if j.id not in the_paper.jobs("quick", (3,)))
    monkeypatch.setattr(run_module, "is_done", lambda out, job: job.id == earlier.id)   # a result of the first run
    record = tmp_path / "aihara2022-run.json"
    record.write_text(json.dumps({"paper": "aihara2022", "grid": "quick", "workers": 2, "jobs": 14,
                                  "computed": 13, "seconds": 600.0, "complete": False}), encoding="utf-8")
    got = run_paper(the_paper, tmp_path, grid="quick", figures=(3,), workers=1, progress=lambda line: None)
    monkeypatch.undo()   # the report reads only what is there
    assert got["workers_runs"] == [1, 2]
    assert got["seconds"] >= 600.0
    text = "\n".join(paper_section(the_paper, tmp_path, figures_dir=tmp_path / "f", link_base=tmp_path))
    assert "of computation on 1 and 2 worker(s)" in text


def test_a_run_that_finds_none_of_its_grid_cached_counts_its_time_afresh(tmp_path, monkeypatch):
    """The earlier runs' results are gone (a changed model recomputes every job): their time is no cost of these."""
    import gearsym.engine.executor as executor
    from gearsym.reproduce import paper
    from gearsym.reproduce.run import run_paper

    monkeypatch.setattr(executor, "Executor", OneJob)
    record = tmp_path / "aihara2022-run.json"
    record.write_text(json.dumps({"paper": "aihara2022", "grid": "quick", "workers": 2, "jobs": 14,
                                  "computed": 14, "seconds": 600.0, "complete": True}), encoding="utf-8")
    got = run_paper(paper("aihara2022"), tmp_path, grid="quick", figures=(3,), workers=1, progress=lambda line: None)
    assert got["workers_runs"] == [1]
    assert got["seconds"] < 60.0


def test_doc_refuses_a_folder_that_is_not_the_gearsym_repository(tmp_path, monkeypatch, capsys):
    from gearsym.cli.main import main

    (tmp_path / "docs" / "figures" / "reproduction").mkdir(parents=True)   # another project with a docs/ folder
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "aihara2022", "--figure", "2", "--doc", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "run it from the root of the gearsym repository" in err and "Traceback" not in err
    assert not (tmp_path / "docs" / "reproduction.md").exists()


def test_an_interrupted_reproduce_says_so_once_and_keeps_the_report(tmp_path, capsys, monkeypatch):
    import gearsym.reproduce.run as run_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_module, "run_paper", interrupted)
    out = tmp_path / "out"
    code = main(["reproduce", "aihara2022", "--quick", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 130 and "Traceback" not in err
    lines = [line for line in err.splitlines() if "interrupted" in line]
    assert len(lines) == 1 and lines[0].startswith("gearsym: interrupted; the finished jobs are kept in")
    assert (out / "reproduction.md").is_file()


def test_a_job_whose_output_cannot_be_written_makes_the_run_exit_2(tmp_path, capsys, monkeypatch):
    """A FIFO or a folder at a job's figure path: the job is recorded as failed, the others and the report go on,
    and the exit code says the run is not complete (it was 0, and a script took the figure as reproduced)."""
    import gearsym.reproduce.runner as runner
    from gearsym.errors import OutputError

    def unwritable(job, out, model, system):
        raise OutputError(f"cannot write {job.id}.png: it exists and is not a regular file (nothing was written)")

    monkeypatch.setattr(runner, "system_of", lambda job: (None, None))
    monkeypatch.setattr(runner, "_run", unwritable)
    code = main(["reproduce", "aihara2022", "--quick", "--figure", "3", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    last = err.strip().splitlines()[-1]
    assert last.startswith("gearsym: error: ") and "job(s) failed" in last and "the report says why" in last
    assert (tmp_path / "o" / "reproduction.md").is_file()
    record = json.loads((tmp_path / "o" / "aihara2022-run.json").read_text(encoding="utf-8"))
    assert record["failed"] and not record["complete"]
