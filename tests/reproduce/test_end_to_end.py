"""A toy reproduction end to end: jobs computed and cached, figures, CSV tables, the report; CLI errors."""

import csv
import json
import subprocess
import sys

import pytest

from gearsym.reproduce import measures as m
from gearsym.reproduce.framework import Figure, Job, Paper, Statement
from gearsym.reproduce.report import write_report
from gearsym.reproduce.run import run_paper
from gearsym.reproduce.runner import is_done, load, table_path

CURVE = Job("toy_curve", "resonance", "neither_shaft", settings=(("start", 1.6), ("stop", 2.0), ("subharmonics", ()),
                                                                  ("step", 0.1)))
SWEEP = Job("toy_sweep", "bifurcation", "neither_shaft",
            settings=(("param", "omega"), ("start", 1.8), ("stop", 1.9), ("step", 0.05), ("sweep", "up"),
                      ("transient", 300), ("record", 8), ("lyapunov_periods", 0), ("settle", 0)))
STROBE = Job("toy_strobe", "strobe", "neither_shaft",
             settings=(("param", "omega"), ("start", 1.8), ("stop", 1.9), ("step", 0.1), ("transient", 300),
                       ("record", 8)))
TOY = Paper(
    key="toy", citation="A toy paper", summary="One curve, one sweep.",
    figures=(Figure("toy", 1, "A curve and a sweep", "what the toy paper shows", "what we compute",
                    (CURVE, SWEEP, STROBE), (CURVE, SWEEP, STROBE)),),
    statements=(Statement("T-peak", "toy", "§1", "the amplitude peaks at 9", "9", m.peak_value("toy_curve", 1),
                          "largest amplitude", 0.5, False, ("toy_curve",)),
                Statement("T-label", "toy", "§1", "period-1 at 1.85", "period-1", m.label_at("toy_sweep", 1.85),
                          "label", 0.0, False, ("toy_sweep",))),
    findings=(), conventions="defaults")


def test_a_toy_run_writes_tables_figures_and_a_report_and_reuses_them(tmp_path):
    out = tmp_path / "out"
    record = run_paper(TOY, out, grid="quick", progress=lambda line: None)
    assert record["complete"] and record["computed"] == 3
    with open(table_path(out, SWEEP), newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted({float(r["omega"]) for r in rows}) == pytest.approx([1.8, 1.85, 1.9])
    assert {r["label"] for r in rows} == {"period-1"}      # far above the resonance: a simple orbit
    strobe = load(out, STROBE)      # the same motion from one continuous simulation per point
    assert [p.label for p in strobe.points] == ["period-1", "period-1"]
    sampled = {round(p.value, 6): p.samples[0] for p in load(out, SWEEP).points}
    assert strobe.points[0].samples[0] == pytest.approx(sampled[1.8], rel=1e-6)
    curve = load(out, CURVE)
    amplitudes = [p.amplitude for p in curve.branches[0].points]
    assert curve.branches[0].points[0].value == pytest.approx(1.6) and all(a > 0 for a in amplitudes)
    report = write_report([TOY], out, out / "reproduction.md", figures_dir=out / "figures" / "report")
    text = report.read_text()
    assert "| T-peak | §1 | the amplitude peaks at 9 | 9 |" in text
    assert f"{max(amplitudes):.5g}" in text or f"{max(amplitudes):.4g}" in text
    assert "| T-label |" in text and "period-1 | match" in text
    figures = sorted(p.name for p in (out / "figures" / "report").iterdir())
    assert figures == ["toy-fig1-toy_curve.png", "toy-fig1-toy_strobe.png", "toy-fig1-toy_sweep.png"]
    assert "(figures/report/toy-fig1-toy_curve.png)" in text
    assert "gearsym reproduce toy --figure 1 --quick" in text
    again = run_paper(TOY, out, grid="quick", progress=lambda line: None)
    assert again["computed"] == 0 and is_done(out, CURVE)


def gearsym(*args, cwd):
    return subprocess.run([sys.executable, "-m", "gearsym.cli.main", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("args, message", [
    (["reproduce", "kahraman1990"], "unknown paper 'kahraman1990' (papers: aihara2022, huang2016)"),
    (["reproduce", "aihara2022", "--figure", "11"], "--figure 11: aihara2022 has figures 2, 3, 4, 5, 6, 7, 8, 9, 10"),
    (["reproduce", "huang2016", "--figure", "x"], "--figure must be a whole number"),
    (["reproduce", "huang2016", "--workers", "0"], "--workers must be a whole number"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, message):
    proc = gearsym(*args, "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not (tmp_path / "o").exists()     # nothing computed, nothing written


def test_ctrl_c_keeps_the_finished_jobs_and_a_rerun_computes_only_the_rest(tmp_path, monkeypatch):
    import gearsym.reproduce.run as run_module

    real, calls = run_module.run_job, []

    def first_then_ctrl_c(task):
        calls.append(task[0].id)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(run_module, "run_job", first_then_ctrl_c)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_paper(TOY, out, grid="quick", progress=lambda line: None)
    record = json.loads((out / "toy-run.json").read_text())
    assert record["computed"] == 1 and not record["complete"]
    text = write_report([TOY], out, out / "reproduction.md", figures_dir=out / "figures" / "report").read_text()
    assert "not computed" in text
    monkeypatch.setattr(run_module, "run_job", real)
    again = run_paper(TOY, out, grid="quick", progress=lambda line: None)
    assert again["computed"] == 2 and again["complete"]
