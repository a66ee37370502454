"""gearsym map: the table, the figure, usage errors, and a run killed with SIGKILL that resumes to the same table."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gearsym.analysis.plane import Axis, PlaneSettings, parameter_plane
from gearsym.cli.main import main
from gearsym.engine.settings import Settings
from gearsym.io.partial import partial_path
from gearsym.build import load_system
from tests.scenarios import count_points, interrupted_map

ROOT = Path(__file__).parents[2]
SMALL = ["map", "neither_shaft", "--x", "omega", "1.0", "2.2", "4", "--y", "zeta", "0.05", "0.15", "2",
         "--transient", "80", "--record", "20", "--max-period", "4"]


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def counting(monkeypatch):
    calls = []
    count_points(monkeypatch, calls)
    return calls


def test_the_table_and_the_figure(tmp_path, capsys):
    out, fig = tmp_path / "plane.csv", tmp_path / "plane.png"
    assert main([*SMALL, "--quantity", "lambda1", "--out", str(out), "--plot", str(fig)]) == 0
    rows = rows_of(out)
    assert list(rows[0]) == ["index", "ix", "iy", "omega", "zeta", "lambda1", "label"]
    assert [int(r["index"]) for r in rows] == list(range(8))
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["complete"] is True and meta["kind"] == "parameter plane" and meta["rows"] == 8
    assert meta["x"] == {"param": "omega", "start": 1.0, "stop": 2.2, "count": 4}
    assert fig.stat().st_size > 1000 and fig.read_bytes()[:4] == b"\x89PNG"
    assert not partial_path(out).exists() and not partial_path(out).with_suffix(".json").exists()
    # the same points as the Python API computes
    system = load_system("neither_shaft")
    points = parameter_plane(system, Axis("omega", 1.0, 2.2, 4), Axis("zeta", 0.05, 0.15, 2),
                             plane=PlaneSettings(quantity="lambda1", transient=80, record=20, max_period=4))
    assert [(float(r["omega"]), float(r["zeta"]), r["lambda1"], r["label"]) for r in rows] == \
        [(p.x, p.y, repr(p.value), p.label) for p in points]
    printed = capsys.readouterr().out
    assert printed.startswith("8 points over omega in [1, 2.2] x zeta in [0.05, 0.15]; lambda1:")


def test_two_workers_write_the_same_table(tmp_path):
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    assert main([*SMALL, "--out", str(one)]) == 0
    assert main([*SMALL, "--out", str(two), "--workers", "2"]) == 0
    assert one.read_bytes() == two.read_bytes()


@pytest.mark.parametrize("extra, line", [
    (["--resume"], "--resume needs --out (the table to resume)"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "give --workers (local processes) or --scheduler"),
    (["--max-period", "20"], "--max-period 20 needs --record of at least 40 (each repeat is seen twice), not 20"),
    (["--workers", "0"], "--workers must be a whole number in [1, 256], not '0'"),
])
def test_usage_errors_are_one_line_each(tmp_path, capsys, extra, line):
    assert main([*SMALL, *extra]) == 2
    err = capsys.readouterr().err
    assert line in err and "Traceback" not in err


def test_bad_axes_are_reported_together(capsys):
    code = main(["map", "neither_shaft", "--x", "omega", "1", "1", "4", "--y", "omega", "a", "2", "0"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--x A and B must differ for 4 points, not both 1" in err
    assert "--y A must be a number, not 'a'" in err and "--y N must be a whole number in [1, 10000], not '0'" in err
    assert main(["map", "neither_shaft", "--x", "omega", "1", "2", "3", "--y", "zeta", "-1", "0.2", "2"]) == 2
    assert "zeta = -1.0 must not be negative" in capsys.readouterr().err


# A plane that takes a few seconds, so that a kill lands in the middle of it.
SLOW = ["map", "neither_shaft", "--x", "omega", "0.8", "2.4", "4", "--y", "zeta", "0.05", "0.15", "3",
        "--transient", "1500", "--record", "30", "--max-period", "8"]


def test_a_run_killed_with_sigkill_resumes_without_recomputing(tmp_path, monkeypatch, capsys):
    reference = tmp_path / "reference.csv"
    assert main([*SLOW, "--out", str(reference)]) == 0
    out = tmp_path / "plane.csv"
    partial = partial_path(out)
    proc = subprocess.Popen([sys.executable, "-m", "gearsym.cli.main", *SLOW, "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if partial.exists() and len(partial.read_bytes().splitlines()) >= 1 + 4:
                break
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    finished = len(rows_of(partial))
    assert 4 <= finished < 12 and not out.exists()
    calls = counting(monkeypatch)
    capsys.readouterr()
    assert main([*SLOW, "--out", str(out), "--resume"]) == 0
    assert f"resuming {partial}: {finished} of 12 points already done" in capsys.readouterr().err
    assert sorted(calls) == list(range(finished, 12))
    assert out.read_bytes() == reference.read_bytes()
    assert not partial.exists()
    # once complete, --resume computes nothing
    calls.clear()
    assert main([*SLOW, "--out", str(out), "--resume"]) == 0
    assert calls == [] and "is already complete" in capsys.readouterr().err
    assert out.read_bytes() == reference.read_bytes()


def test_a_torn_last_line_is_recomputed(tmp_path, monkeypatch, capsys):
    reference = tmp_path / "reference.csv"
    assert main([*SMALL, "--out", str(reference)]) == 0
    out = tmp_path / "plane.csv"
    assert interrupted_map(monkeypatch, [*SMALL, "--out", str(out)], after=4) == 130
    partial = partial_path(out)
    lines = partial.read_bytes().splitlines(keepends=True)
    assert len(lines) == 1 + 4
    partial.write_bytes(b"".join(lines[:4]) + lines[4][:9])  # header, three rows and a torn fourth
    calls = counting(monkeypatch)
    capsys.readouterr()
    assert main([*SMALL, "--out", str(out), "--resume"]) == 0
    assert sorted(calls) == list(range(3, 8))
    assert out.read_bytes() == reference.read_bytes()
    assert "failed the check" not in capsys.readouterr().err   # a torn line is no edit


def test_a_partial_table_of_another_run_is_refused(tmp_path, monkeypatch, capsys):
    out = tmp_path / "plane.csv"
    assert interrupted_map(monkeypatch, [*SMALL, "--out", str(out)], after=2) == 130
    partial = partial_path(out)
    before = partial.read_bytes(), partial.with_suffix(".json").read_bytes()
    capsys.readouterr()
    assert main([*SMALL[:-4], "--record", "24", "--max-period", "4", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"cannot resume from {partial}: it was made by another run" in err
    assert "(plane.record: 20 there, 24 now)" in err and "Traceback" not in err   # the setting, not its table
    assert len(err.strip().splitlines()) == 1
    assert "--overwrite" in err
    assert (partial.read_bytes(), partial.with_suffix(".json").read_bytes()) == before  # left as it was


def test_settings_of_the_api_reach_the_points():
    system = load_system("neither_shaft")
    a = parameter_plane(system, Axis("omega", 2.0, 2.2, 2), Axis("zeta", 0.1, 0.1, 1), settings=Settings(steps=256),
                        plane=PlaneSettings(transient=40, record=20, max_period=2, quantity="lambda1"))
    b = parameter_plane(system, Axis("omega", 2.0, 2.2, 2), Axis("zeta", 0.1, 0.1, 1), settings=Settings(steps=512),
                        plane=PlaneSettings(transient=40, record=20, max_period=2, quantity="lambda1"))
    assert [p.value for p in a] != [p.value for p in b]
