"""gearsym bifurcation --fixed-start --out keeps a partial table; --resume computes only the missing points and
writes the table an uninterrupted run writes, byte for byte; a row changed in the partial table is computed again."""

import csv
import math

import numpy as np
import pytest

from gearsym.analysis import bifurcation as bifurcation_module
from gearsym.analysis.classify import Motion
from gearsym.analysis.sweep import SweepPoint, SweepTable, parameter_values
from gearsym.build import load_system
from gearsym.cli.fixed_table import FixedRows
from gearsym.cli.main import main
from gearsym.io.partial import partial_path
from gearsym.io.tables import cell
from tests.scenarios import ODE

GATE = str(ODE / "gate_oscillator.toml")
RUN = ["bifurcation", GATE, "--range", "0.5", "1.1", "--step", "0.1", "--fixed-start", "--transient", "60",
       "--record", "6", "--max-period", "3", "--lyapunov-periods", "0", "--settle", "0", "--quiet"]
VALUES = [float(v) for v in parameter_values(0.5, 1.1, 0.1)]   # 7 points


@pytest.fixture()
def computed(monkeypatch):
    """The values whose points are computed (the fixed-start tasks of this process: one point, or a block of them
    in lanes)."""
    calls = []
    real, real_block = bifurcation_module.fixed_start_task, bifurcation_module.fixed_start_block

    def task(t):
        calls.append(t.value)
        return real(t)

    def block(ts):
        calls.extend(t.value for t in ts)
        return real_block(ts)

    monkeypatch.setattr(bifurcation_module, "fixed_start_task", task)
    monkeypatch.setattr(bifurcation_module, "fixed_start_block", block)
    return calls


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference") / "ref.csv"
    assert main([*RUN, "--out", str(out)]) == 0
    return out.read_bytes()


def stopped(tmp_path, points=3):
    """A run stopped after ``points`` points (by --max-points: its own writer leaves the partial table)."""
    out = tmp_path / "d.csv"
    assert main([*RUN, "--out", str(out), "--max-points", str(points)]) == 5
    assert partial_path(out).exists()
    return out


def test_a_resumed_run_writes_the_table_of_an_uninterrupted_one(tmp_path, reference, computed, capsys):
    out = stopped(tmp_path)
    done = sorted({float(r["omega"]) for r in rows_of(partial_path(out))})
    assert len(done) == 3 and len(rows_of(partial_path(out))) == 3 * 6
    computed.clear()
    capsys.readouterr()
    assert main([*RUN, "--out", str(out), "--resume"]) == 0
    assert f"resuming {partial_path(out)}: 3 of 7 points already done" in capsys.readouterr().err
    assert sorted(computed) == sorted(v for v in VALUES if v not in done)   # only the missing points
    assert out.read_bytes() == reference
    assert not partial_path(out).exists() and not partial_path(out).with_suffix(".json").exists()


def test_a_changed_row_of_the_partial_table_is_computed_again(tmp_path, reference, computed, capsys):
    out = stopped(tmp_path)
    partial = partial_path(out)
    lines = partial.read_bytes().splitlines(keepends=True)
    first = rows_of(partial)[0]["omega"]
    lines[2] = lines[2].replace(b",period-1,", b",period-2,", 1)   # the second sample of the first point
    partial.write_bytes(b"".join(lines))
    computed.clear()
    capsys.readouterr()
    assert main([*RUN, "--out", str(out), "--resume"]) == 0
    err = capsys.readouterr().err
    assert "1 row failed the check of what was written" in err and "does not match its digest" in err
    assert f"the partial table's point at omega = {first} has samples 0, 2, 3, 4, 5" in err
    assert float(first) in computed and len(computed) == 5
    assert out.read_bytes() == reference


def test_a_partial_table_is_neither_replaced_nor_resumed_by_another_run(tmp_path, capsys):
    out = stopped(tmp_path, points=2)
    partial = partial_path(out)
    before = partial.read_bytes()
    capsys.readouterr()
    assert main([*RUN, "--out", str(out)]) == 2
    assert "holds the points of an unfinished run of this table; continue it with --resume" in \
        capsys.readouterr().err
    other = [*RUN[:-9], "--record", "8", *RUN[-7:]]   # another --record
    assert main([*other, "--out", str(out), "--resume"]) == 2
    assert f"cannot resume from {partial}: it was made by another run" in capsys.readouterr().err
    assert partial.read_bytes() == before


@pytest.mark.parametrize("extra, line", [
    (["--resume"], "--resume needs --out (the table to resume)"),
    (["--out", "x.csv", "--resume", "--overwrite"], "give --resume (continue the partial table) or --overwrite"),
])
def test_resume_usage_errors(tmp_path, monkeypatch, capsys, extra, line):
    monkeypatch.chdir(tmp_path)
    assert main([*RUN, *extra]) == 2
    assert line in capsys.readouterr().err
    sweep = [a for a in RUN if a != "--fixed-start"]
    assert main([*sweep, "--out", "y.csv", "--resume"]) == 2
    assert "--resume needs --fixed-start" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_the_rows_of_every_kind_of_point_make_the_same_point_again():
    """A periodic point's samples and a failed point's single row, as the table writes them, read back to points
    whose rows are the same text; a point with a sample missing is not whole."""
    system = load_system(GATE)
    n = system.n_state
    T = system.with_params(omega=0.6).forcing_period
    samples = np.array([[0.1 * k + 1 / 3, -2.0 / 7 - k] for k in range(4)])
    points = [SweepPoint("fixed", 0.6, Motion("period-1", 1, "repeats, with a, comma"), samples, -0.25, math.nan,
                         T, samples[-1]),
              SweepPoint("fixed", 0.7, Motion("failed", 0, "parameter: no"), np.empty((0, n)), math.nan, math.nan,
                         math.nan, np.full(n, math.nan))]
    table = SweepTable("omega", tuple(points), system.state_names)
    text = [[cell(v) for v in row] for row in table.iter_rows()]
    check = FixedRows(system, "omega", [0.5, 0.6, 0.7], record=4, max_period=4)
    assert [check(dict(zip(table.columns(), row))) for row in text] == [None] * 5
    again = SweepTable("omega", tuple(check.points()), system.state_names)
    assert [[cell(v) for v in row] for row in again.iter_rows()] == text
    lacking = FixedRows(system, "omega", [0.5, 0.6, 0.7], record=4, max_period=4)
    for row in text[:2] + text[3:]:
        assert lacking(dict(zip(table.columns(), row))) is None
    assert [p.value for p in lacking.points()] == [0.7]   # 0.6 lacks its sample 2
    wrong = dict(zip(table.columns(), text[0])) | {"omega": "0.65"}
    assert FixedRows(system, "omega", [0.6], record=4, max_period=4)(wrong).startswith("has omega = 0.65")


def test_earlier_points_are_for_fixed_start_and_must_be_values_of_the_range():
    from gearsym.analysis.bifurcation import bifurcation_diagram
    from gearsym.analysis.sweep import SweepSettings
    from gearsym.errors import SettingsError

    system = load_system(GATE)
    quick = SweepSettings(transient=20, record=4, lyapunov_periods=0, settle=0)
    first = bifurcation_diagram(system, start=0.5, stop=0.7, step=0.1, ss=quick, fixed_start=True)
    again = bifurcation_diagram(system, start=0.5, stop=0.7, step=0.1, ss=quick, fixed_start=True,
                                earlier=first.points[1:2])
    assert [[cell(v) for v in r] for r in again.iter_rows()] == [[cell(v) for v in r] for r in first.iter_rows()]
    assert again.points[1] is first.points[1]   # kept, not computed again
    with pytest.raises(SettingsError, match="earlier and on_point are for fixed-start mode"):
        bifurcation_diagram(system, start=0.5, stop=0.7, step=0.1, ss=quick, earlier=first.points[:1])
    moved = SweepPoint("fixed", 0.55, *[getattr(first.points[0], f) for f in
                                        ("motion", "samples", "lambda1", "lambda1_error", "period", "final_state")])
    with pytest.raises(SettingsError, match="an earlier point is not a fixed-start point of this range"):
        bifurcation_diagram(system, start=0.5, stop=0.7, step=0.1, ss=quick, fixed_start=True, earlier=[moved])
    with pytest.raises(SettingsError, match="two earlier points at 0.5"):
        bifurcation_diagram(system, start=0.5, stop=0.7, step=0.1, ss=quick, fixed_start=True,
                            earlier=first.points[:1] * 2)


def test_a_gear_train_resumes_with_its_mesh_quantities(tmp_path, computed, capsys):
    """A gear train's table has each mesh's max force, K_v, contact loss and regime: the partial table keeps them,
    and the resumed table is the uninterrupted one, byte for byte."""
    run = ["bifurcation", "kahraman_sdof", "--range", "0.8", "1.2", "--step", "0.1", "--fixed-start", "--transient",
           "40", "--record", "4", "--max-period", "2", "--lyapunov-periods", "0", "--settle", "0", "--steps", "128",
           "--quiet"]
    reference = tmp_path / "ref.csv"
    assert main([*run, "--out", str(reference)]) == 0
    header = rows_of(reference)[0]
    assert {"max_force_m", "K_v_m", "contact_loss_m", "regime_m", "quantities_over"} <= set(header)
    out = tmp_path / "d.csv"
    assert main([*run, "--out", str(out), "--max-points", "2"]) == 5
    assert len(rows_of(partial_path(out))) == 2 * 4 and "regime_m" in rows_of(partial_path(out))[0]
    computed.clear()
    assert main([*run, "--out", str(out), "--resume"]) == 0
    assert "2 of 5 points already done" in capsys.readouterr().err and len(computed) == 3
    assert out.read_bytes() == reference.read_bytes()


@pytest.mark.parametrize("column, value", [("contact_loss_m", "nan"), ("contact_loss_m", "1.5"),
                                           ("max_force_m", "inf"), ("K_v_m", "-inf"), ("regime_m", "banana")])
def test_a_mesh_value_no_diagram_can_hold_is_not_read_back(column, value):
    """Every row of a point changed alike (so the point stays whole): a value outside its range is refused."""
    system = load_system("kahraman_sdof", backend="c")
    check = FixedRows(system, "omega", [0.8], record=1, max_period=2, meshes=("m",))
    good = {"sweep": "fixed", "omega": repr(0.8), "sample": "0", **{s: "0.5" for s in system.state_names},
            "label": "period-1", "period": "1", "lambda1": "-0.1", "lambda1_per_period": repr(-0.1 * system.with_params(
                omega=0.8).forcing_period), "lambda1_error": "0.0", "reason": "", "max_force_m": "0.3",
            "K_v_m": "2.5", "contact_loss_m": "0.25", "regime_m": "single-sided", "quantities_over": "orbit (1 T)"}
    assert check(dict(good)) is None
    assert check(good | {column: value}) == "has mesh quantities out of their ranges (or not numbers and a regime)"
