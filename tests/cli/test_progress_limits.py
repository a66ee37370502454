"""Progress of every long command under ``GEARSYM_PROGRESS=lines``; ``--max-points`` and ``--time-limit``; ``--format mat``.

Progress: each long command runs twice, small, with and without
``GEARSYM_PROGRESS=lines``; its progress lines must appear on standard error
with it, and standard output must be the same both times (progress never goes
to standard output).

Limits: a run stopped by ``--max-points`` or ``--time-limit`` saves the points
done (read back and counted), prints ``gearsym: stopped: REASON; ...`` as its
last line and exits with 5 (docs/cli.md, "Exit codes").
"""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from gearsym.cli.main import main
from gearsym.errors import LimitReached
from tests.scenarios import ODE

DUFFING = str(ODE / "duffing.toml")
SHORT = ["--transient", "20", "--record", "4", "--max-period", "2"]
COMMANDS = {
    "resonance": (["resonance", DUFFING, "--range", "1.2", "1.3"], r"^  branch 0 \(1T\): omega = [0-9.]+, \d+ points"),
    "bifurcation": (["bifurcation", DUFFING, "--range", "1.0", "1.2", "--step", "0.1", *SHORT,
                     "--lyapunov-periods", "0"], r"^up: 2 of 3 points \(66%\)$"),
    "map": (["map", DUFFING, "--x", "omega", "1.0", "1.2", "3", "--y", "F", "0.2", "0.3", "2", *SHORT],
            r"^  3 of 6 points, "),
    "basins": (["basins", DUFFING, "--set", "omega=1.4", "--grid", "x", "-2", "2", "3", "--grid", "xd", "-2", "2", "2",
                *SHORT[:4], "--settle", "0", "--lyapunov-periods", "0"], r"^basins: 3 of 6 cells \(50%\)$"),
    "poincare": (["poincare", DUFFING, "--points", "5", "--transient", "10", "--no-lyapunov"],
                 r"^poincare: 5 of 5 points \(100%\)$"),
    "lyapunov": (["lyapunov", DUFFING, "--transient", "10", "--duration", "40"],
                 r"^lyapunov: 40 of 40 intervals \(100%\)$"),
    "chart": (["chart", DUFFING, "--x", "omega", "0.8", "2.2", "--y", "F", "0.2", "0.4", "--loci", "fold", "--seeds",
               "1", "--subharmonics", "", "--resolution", "20", *SHORT[:4], "--lyapunov-periods", "0"],
              r"^resonance curve at F = 0\.3: "),
}


def run(argv, capsys, monkeypatch, *, lines: bool):
    if lines:
        monkeypatch.setenv("GEARSYM_PROGRESS", "lines")
    else:
        monkeypatch.delenv("GEARSYM_PROGRESS", raising=False)
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_long_command_writes_progress_lines_to_standard_error_only(name, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    argv, pattern = COMMANDS[name]
    code, out, err = run(argv, capsys, monkeypatch, lines=True)
    assert code == 0, err
    assert any(re.search(pattern, line) for line in err.splitlines()), err
    code2, out2, err2 = run(argv, capsys, monkeypatch, lines=False)
    assert code2 == 0, err2
    assert out2 == out and out.strip()
    if name not in ("chart", "map"):   # these two write plain step lines in any case; the others only with lines
        assert not any(re.search(pattern, line) for line in err2.splitlines()), err2


def test_reproduce_writes_its_job_lines_to_standard_error(tmp_path, capsys, monkeypatch):
    """A real reproduction, small: the command runs a one-job paper (a short resonance curve of neither_shaft)
    through run_paper, the executor, the job and the report, as it runs the seed papers' (whose smallest figure
    takes far longer than a unit test may: tests/reproduce runs their parts)."""
    from dataclasses import replace

    import gearsym.reproduce as reproduce
    from gearsym.reproduce.framework import Figure, Job, Paper

    curve = Job("toy_curve", "resonance", "neither_shaft",
                settings=(("start", 1.6), ("stop", 2.0), ("subharmonics", ()), ("step", 0.1)))
    toy = Paper(key="aihara2022", citation="A toy paper", summary="One curve.", statements=(), findings=(),
                figures=(Figure("toy", 1, "A curve", "what the toy paper shows", "what we compute", (curve,),
                                (curve,)),), conventions="defaults")
    monkeypatch.setattr(reproduce, "PAPER_KEYS", ("aihara2022",))
    monkeypatch.setattr(reproduce, "paper", lambda key: replace(toy, key=key))
    outputs = []
    for k, lines in enumerate((True, False)):
        out = tmp_path / f"o{k}"
        code, stdout, err = run(["reproduce", "aihara2022", "--quick", "--figure", "1", "--out", str(out)], capsys,
                                monkeypatch, lines=lines)
        assert code == 0, err
        assert "aihara2022: 1 jobs on the quick grid, 0 cached, 1 to compute on 1 worker(s)" in err.splitlines()
        assert [line for line in err.splitlines() if "done" in line] == [
            next(line for line in err.splitlines() if re.fullmatch(r"  done toy_curve \(1/1, \d+ s\)", line))]
        assert "done" not in stdout
        assert len(list((out / "tables").glob("toy_curve-*.csv"))) == 1 and (out / "reproduction.md").is_file()
        outputs.append(stdout)
    assert outputs[0] == outputs[1]


def test_demo_shows_its_continuation_progress(tmp_path, capsys, monkeypatch):
    import gearsym.analysis.continuation as continuation

    real = continuation.resonance_curve

    def narrow(system, *, start, stop, cont, progress=None):   # the demo's curve over a short range: a fast test
        return real(system, start=1.2, stop=1.25, cont=continuation.ContinuationSettings(), progress=progress)

    monkeypatch.setattr(continuation, "resonance_curve", narrow)
    code, out, err = run(["demo", "--out", str(tmp_path / "d")], capsys, monkeypatch, lines=True)
    assert code == 0, err
    assert re.search(r"^  branch 0 \(1T\): omega = [0-9.]+, \d+ points$", err, re.M), err
    code, out2, err2 = run(["demo", "--out", str(tmp_path / "d")], capsys, monkeypatch, lines=False)
    assert code == 0, err2
    assert out2 == out and "branch 0 (1T): omega" not in out   # progress never on standard output
    assert not re.search(r"^  branch 0 \(1T\): omega = ", err2, re.M)   # and without the variable, none off a terminal


# --- --max-points and --time-limit -------------------------------------------------------------------

def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def last_line(err: str) -> str:
    return err.strip().splitlines()[-1]


def test_resonance_stops_at_max_points_with_the_curve_saved(tmp_path, capsys, monkeypatch):
    out = tmp_path / "c.csv"
    code, _, err = run(["resonance", DUFFING, "--range", "1.0", "1.6", "--max-points", "3", "--out", str(out)],
                       capsys, monkeypatch, lines=False)
    assert code == LimitReached.exit_code == 5, err
    match = re.fullmatch(r"gearsym: stopped: reached --max-points 3; (\d+) points on 1 branch\(es\); "
                         r"saved to .*c\.csv, .*c\.json", last_line(err))
    assert match, err
    rows = rows_of(out)
    assert len(rows) == int(match.group(1)) >= 3   # the start and the three steps after it
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["complete"] is False and meta["stopped"] == "reached --max-points 3"
    assert max(float(r["omega"]) for r in rows) < 1.6


def test_bifurcation_stops_at_max_points(tmp_path, capsys, monkeypatch):
    out = tmp_path / "b.csv"
    code, _, err = run([*COMMANDS["bifurcation"][0], "--max-points", "2", "--out", str(out)], capsys, monkeypatch,
                       lines=False)
    assert code == 5, err
    assert re.fullmatch(r"gearsym: stopped: reached --max-points 2; 2 points done; saved to .*b\.csv, .*b\.json",
                        last_line(err)), err
    rows = rows_of(out)
    assert sorted({float(r["omega"]) for r in rows}) == [1.0, 1.1] and len(rows) == 2 * 4
    assert json.loads(out.with_suffix(".json").read_text())["complete"] is False


def test_a_map_stopped_at_max_points_keeps_its_partial_table_and_resumes(tmp_path, capsys, monkeypatch):
    out = tmp_path / "m.mat"
    argv = [*COMMANDS["map"][0], "--out", str(out), "--format", "mat"]
    code, _, err = run([*argv, "--max-points", "4"], capsys, monkeypatch, lines=False)
    assert code == 5, err
    assert re.fullmatch(r"gearsym: stopped: reached --max-points 4; 4 of 6 points; 4 points kept in "
                        r".*m\.partial\.csv; continue with the same command and --resume", last_line(err)), err
    assert not out.exists()
    partial = (tmp_path / "m.partial.csv").read_text().splitlines()
    assert len(partial) == 1 + 4   # the header and one line per point done
    code, _, err = run([*argv, "--resume"], capsys, monkeypatch, lines=False)
    assert code == 0, err
    assert "4 of 6 points already done" in err
    from scipy.io import loadmat

    data = loadmat(out)
    assert sorted(data["index"].ravel().tolist()) == list(range(6))
    assert not (tmp_path / "m.partial.csv").exists()


def test_basins_stop_at_max_points(tmp_path, capsys, monkeypatch):
    out = tmp_path / "basins.csv"
    code, _, err = run([*COMMANDS["basins"][0], "--max-points", "2", "--out", str(out)], capsys, monkeypatch,
                       lines=False)
    assert code == 5, err
    assert last_line(err).startswith("gearsym: stopped: reached --max-points 2; 2 of 6 cells done; saved to ")
    attractors = [int(r["attractor"]) for r in rows_of(out)]
    assert sum(a >= 0 for a in attractors) == 2 and attractors.count(-1) == 4


@pytest.mark.parametrize("name", ["bifurcation", "poincare", "resonance"])
def test_a_time_limit_stops_at_the_first_point_after_it(name, tmp_path, capsys, monkeypatch):
    out = tmp_path / "t.csv"
    argv = [a for a in COMMANDS[name][0]]
    code, _, err = run([*argv, "--time-limit", "1e-9", "--out", str(out)], capsys, monkeypatch, lines=False)
    assert code == 5, err
    assert re.match(r"gearsym: stopped: reached --time-limit 1e-09 s \(after [0-9.e+-]+ s\); ", last_line(err)), err
    assert len(rows_of(out)) >= 1
    assert json.loads(out.with_suffix(".json").read_text())["stopped"].startswith("reached --time-limit")


def test_a_chart_stopped_before_any_locus_saves_its_empty_table(tmp_path, capsys, monkeypatch):
    out = tmp_path / "chart.csv"
    code, _, err = run([*COMMANDS["chart"][0], "--time-limit", "1e-9", "--out", str(out)], capsys, monkeypatch,
                       lines=False)
    assert code == 5, err
    assert re.fullmatch(r"gearsym: stopped: reached --time-limit 1e-09 s \(after .* s\); 0 loci done; "
                        r"saved to .*chart\.csv, .*chart\.json", last_line(err)), err
    assert rows_of(out) == [] and json.loads(out.with_suffix(".json").read_text())["complete"] is False


@pytest.mark.parametrize("argv, message", [
    (["--max-points", "0"], "--max-points must be a whole number"),
    (["--time-limit", "-1"], "--time-limit must be"),
    (["--format", "mat", "--out", "x.csv"], "--out 'x.csv': --format mat writes a .mat file; name it 'x.mat'"),
    (["--out", "x.mat"], "--out 'x.mat': --format csv writes a .csv file; name it 'x.csv'"),
])
def test_bad_limits_and_formats_are_refused_before_computing(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run([*COMMANDS["bifurcation"][0], *argv], capsys, monkeypatch, lines=False)
    assert code == 2 and message in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["resonance", "bifurcation", "poincare", "basins"])
def test_format_mat_holds_the_same_numbers_as_the_csv_table(name, tmp_path, capsys, monkeypatch):
    from scipy.io import loadmat

    argv = COMMANDS[name][0]
    code, _, err = run([*argv, "--out", str(tmp_path / "t.csv")], capsys, monkeypatch, lines=False)
    assert code == 0, err
    code, _, err = run([*argv, "--out", str(tmp_path / "t.mat"), "--format", "mat"], capsys, monkeypatch, lines=False)
    assert code == 0, err
    rows, data = rows_of(tmp_path / "t.csv"), loadmat(tmp_path / "t.mat")
    columns = [str(c[0]) for c in data["columns"].ravel()]
    variables = [str(c[0]) for c in data["variables"].ravel()]
    assert columns == list(rows[0])
    for column, var in zip(columns, variables):
        values = data[var].ravel()
        if values.dtype == object:
            assert [str(v[0]) if v.size else "" for v in values] == [r[column] for r in rows]
        else:
            expected = np.array([float(r[column]) if r[column] != "" else np.nan for r in rows])
            assert np.array_equal(values, expected, equal_nan=True), column
    meta = json.loads(str(data["meta"][0]))
    assert meta["rows"] == len(rows) and meta["command"][1] == name
