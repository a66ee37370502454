"""A partial table is never replaced without a word: ``--resume`` continues it, ``--overwrite`` discards it.

Without either, ``map --out X.csv`` refuses to start when ``X.partial.csv``
is there (exit 2, one line naming both flags), before the model is loaded or
a point computed, and leaves both partial files as they were.
"""

from __future__ import annotations

import json
import os

import pytest

import gearsym.build
from gearsym.cli.main import main
from gearsym.errors import OutputError
from gearsym.io.partial import PartialTable, partial_path
from gearsym.io.tables import sidecar_path
from tests.scenarios import TINY_MAP, count_points, interrupted_map, time_limit


@pytest.fixture(autouse=True)
def _limit():
    with time_limit(120):
        yield


@pytest.fixture
def stopped(tmp_path, monkeypatch):
    """``plane.csv`` of a map stopped after 3 of its 6 points: its partial table is there."""
    out = tmp_path / "plane.csv"
    assert interrupted_map(monkeypatch, [*TINY_MAP, "--out", str(out)], after=3) == 130
    assert len(partial_path(out).read_bytes().splitlines()) == 1 + 3
    return out


def _files(out):
    partial = partial_path(out)
    return partial.read_bytes(), sidecar_path(partial).read_bytes()


def _no_work(monkeypatch):
    monkeypatch.setattr(gearsym.build, "open_model", lambda *a, **k: pytest.fail("the model was loaded"))
    count_points(monkeypatch, [], fail=True)


def _one_error(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert captured.out == "" and len(lines) == 1 and "Traceback" not in captured.err
    return lines[0]


@pytest.mark.parametrize("changed", [[], ["--record", "12"]], ids=["same run", "other settings"])
def test_a_rerun_without_resume_refuses_to_replace_the_partial_table(stopped, monkeypatch, capsys, changed):
    before = _files(stopped)
    _no_work(monkeypatch)
    capsys.readouterr()
    assert main([*TINY_MAP, *changed, "--out", str(stopped)]) == 2
    line = _one_error(capsys)
    assert line == (f"gearsym: error: --out: '{partial_path(stopped)}' holds the points of an unfinished run of this "
                    "table; continue it with --resume, or discard it and start afresh with --overwrite")
    assert _files(stopped) == before and not stopped.exists()


def test_overwrite_discards_the_partial_table_and_computes_every_point(stopped, tmp_path, monkeypatch, capsys):
    reference = tmp_path / "reference.csv"
    assert main([*TINY_MAP, "--out", str(reference)]) == 0
    calls = []
    count_points(monkeypatch, calls)
    assert main([*TINY_MAP, "--out", str(stopped), "--overwrite"]) == 0
    assert sorted(calls) == list(range(6))
    assert stopped.read_bytes() == reference.read_bytes()
    assert not partial_path(stopped).exists() and not sidecar_path(partial_path(stopped)).exists()


@pytest.mark.parametrize("flags, message", [
    (["--resume", "--overwrite"], "give --resume (continue the partial table) or --overwrite (discard it), not both"),
    (["--overwrite", "--no-out"], "--overwrite needs --out (the partial table to replace)"),
])
def test_overwrite_with_resume_or_without_out_is_a_usage_error(stopped, monkeypatch, capsys, flags, message):
    before = _files(stopped)
    _no_work(monkeypatch)
    argv = [*TINY_MAP, *[f for f in flags if f != "--no-out"]]
    if "--no-out" not in flags:
        argv += ["--out", str(stopped)]
    capsys.readouterr()
    assert main(argv) == 2
    assert _one_error(capsys) == f"gearsym: error: {message}"
    assert _files(stopped) == before


def test_a_lone_partial_sidecar_holds_no_points_and_does_not_block(tmp_path, capsys):
    out = tmp_path / "plane.csv"
    sidecar_path(partial_path(out)).write_text(json.dumps({"complete": False}))
    assert main([*TINY_MAP, "--out", str(out)]) == 0
    assert out.exists() and not sidecar_path(partial_path(out)).exists()


def test_the_library_refuses_to_replace_a_partial_table_unless_told(tmp_path):
    table = PartialTable(tmp_path / "t.csv", ["a", "b"], {"run": 1})
    table.start({}, keep=False)
    table.append([1, 2.5])
    table.close()
    kept = table.path.read_bytes()
    again = PartialTable(tmp_path / "t.csv", ["a", "b"], {"run": 1})
    with pytest.raises(OutputError, match=r"t\.partial\.csv holds the rows of an unfinished run: continue it with "
                                          r"--resume, or discard it and start afresh with --overwrite"):
        again.start({}, keep=False)
    assert table.path.read_bytes() == kept
    again.start({}, keep=False, overwrite=True)
    again.close()
    assert again.path.read_bytes() == b"a,b,row_sha256\n"


def test_a_resumed_partial_table_that_is_a_hard_link_writes_its_rows_to_a_file_of_its_own(tmp_path):
    """X.partial.csv hard-linked to another file: appending on --resume wrote the new rows into that file too."""
    table = PartialTable(tmp_path / "t.csv", ["a", "b"], {"run": 1})
    table.start({}, keep=False)
    table.append([1, 2.5])
    table.close()
    other = tmp_path / "precious.csv"
    os.link(table.path, other)
    kept = other.read_bytes()
    again = PartialTable(tmp_path / "t.csv", ["a", "b"], {"run": 1})
    assert [r["a"] for r in again.resume(max_rows=10).rows] == ["1"]
    again.start({}, keep=True)
    again.append([2, 3.5])
    again.close()
    assert other.read_bytes() == kept and os.stat(other).st_nlink == 1
    assert again.path.read_bytes() == kept + again.line([2, 3.5])


def test_a_partial_table_from_before_a_setting_existed_is_refused_by_name(tmp_path):
    """A definition key the table's sidecar does not have (written by a gearsym without that setting) is named as
    missing there, not shown as null, and the advice is to start afresh; a changed value keeps its own words."""
    from gearsym.errors import ResumeError

    old = PartialTable(tmp_path / "t.csv", ["a", "b"], {"plane": {"record": 20}})
    old.start({}, keep=False)
    old.append([1, 2.5])
    old.close()
    newer = PartialTable(tmp_path / "t.csv", ["a", "b"], {"plane": {"record": 20, "stop_early": True}})
    with pytest.raises(ResumeError, match=r"it was made by another run \(plane\.stop_early is not recorded there "
                                          r"\(a table from a gearsym without that setting\), true now\); start "
                                          r"afresh with --overwrite$"):
        newer.resume(max_rows=10)
    changed = PartialTable(tmp_path / "t.csv", ["a", "b"], {"plane": {"record": 24}})
    with pytest.raises(ResumeError, match=r"\(plane\.record: 20 there, 24 now\); continue with that run's settings, "
                                          r"or start afresh with --overwrite$"):
        changed.resume(max_rows=10)
