"""The chaos commands: tables read back by csv.DictReader, sidecars, figures, JSON, errors and Ctrl-C."""

import csv
import json
from pathlib import Path

import pytest

from gearsym.analysis import lyapunov as lyapunov_module
from gearsym.analysis import bifurcation as bifurcation_module
from gearsym.cli.main import main
from tests.scenarios import ODE

GATE = str(ODE / "gate_oscillator.toml")
LORENZ = str(ODE / "lorenz.toml")
QUICK = ["--transient", "100", "--record", "8", "--max-period", "4", "--lyapunov-periods", "100"]


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_bifurcation_writes_a_table_a_sidecar_and_a_figure(tmp_path, capsys):
    out, fig = tmp_path / "b.csv", tmp_path / "b.png"
    code = main(["bifurcation", GATE, "--range", "0.5", "1.0", "--step", "0.25", "--sweep", "both", *QUICK,
                 "--out", str(out), "--plot", str(fig)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.out.splitlines() == ["up: period-1 on [0.5, 1]", "down: period-1 on [0.5, 1]"]
    rows = rows_of(out)
    assert len(rows) == 6 * 8 and {r["sweep"] for r in rows} == {"up", "down"}
    assert {r["label"] for r in rows} == {"period-1"} and {r["period"] for r in rows} == {"1"}
    assert all(float(r["lambda1"]) < 0 for r in rows)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["kind"] == "bifurcation diagram" and meta["complete"] is True and meta["sweep"] == "both"
    assert meta["rows"] == len(rows) and meta["sweep_settings"]["record"] == 8
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "point/s" not in captured.err   # standard error is not a terminal: no progress bar


def test_full_transient_gives_the_labels_and_orbits_of_the_early_stop(tmp_path, capsys):
    """The gate oscillator (switching): by default each point's transient stops on a repeating block (its reason
    says so); --full-transient runs all 400 periods; the labels agree and the orbits agree to period_tol."""
    tables = {}
    for name, extra in (("early", []), ("full", ["--full-transient"])):
        out = tmp_path / f"{name}.csv"
        args = ["bifurcation", GATE, "--range", "0.5", "1.0", "--step", "0.25", "--transient", "400", "--record",
                "8", "--max-period", "4", "--lyapunov-periods", "0", "--out", str(out), *extra]
        assert main(args) == 0, capsys.readouterr().err
        tables[name] = rows_of(out)
        assert json.loads(out.with_suffix(".json").read_text())["sweep_settings"]["stop_early"] is (name == "early")
    early, full = tables["early"], tables["full"]
    assert [r["label"] for r in early] == [r["label"] for r in full] and {r["label"] for r in full} == {"period-1"}
    assert all("transient stopped after" in r["reason"] for r in early)
    assert not any("transient stopped" in r["reason"] for r in full)
    for a, b in zip(early, full):
        assert abs(float(a["x"]) - float(b["x"])) <= 1e-6 * (1 + abs(float(b["x"])))


def test_fixed_start_on_two_workers(tmp_path, capsys):
    out = tmp_path / "f.csv"
    code = main(["bifurcation", GATE, "--range", "0.5", "1.0", "--step", "0.25", *QUICK, "--fixed-start",
                 "--workers", "2", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert {r["sweep"] for r in rows_of(out)} == {"fixed"}


@pytest.mark.parametrize("extra, message", [
    (["--workers", "2"], "--workers needs --fixed-start"),
    (["--fixed-start", "--sweep", "up"], "--sweep has no meaning with --fixed-start"),
    (["--max-period", "8", "--record", "8"], "--max-period 8 needs --record of at least 16"),
    (["--step", "5"], "--step 5 is larger than the range 0.5"),
    (["--out", "table.txt"], "the suffix must be .csv"),
    (["--coordinate", "q"], "--coordinate 'q' is not a state of gate_oscillator (states: x, v)"),
    (["--y0", "1,2,3"], "--y0 needs 2 numbers (x, v), not 3"),
    (["--period-tol", "2"], "--period-tol must be a number in (0, 1)"),
])
def test_bifurcation_refuses_bad_arguments_before_computing(tmp_path, capsys, monkeypatch, extra, message):
    monkeypatch.chdir(tmp_path)
    argv = ["bifurcation", GATE, "--range", "0.5", "1.0", "--step", "0.25", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_step_equal_to_the_range_within_rounding_gives_its_two_ends(tmp_path, capsys):
    # 0.06 - 0.05 is 0.009999999999999995 in doubles: the sweep's own rule counts the end within rounding, and the
    # command's check agrees with it (it refused this range, "--step 0.01 is larger than the range 0.01")
    out = tmp_path / "b.csv"
    cheap = ["--transient", "10", "--record", "8", "--max-period", "4", "--lyapunov-periods", "0", "--settle", "0",
             "--steps", "64"]
    assert main(["bifurcation", GATE, "--range", "0.05", "0.06", "--step", "0.01", *cheap, "--out", str(out)]) == 0, \
        capsys.readouterr().err
    assert sorted({float(r["omega"]) for r in rows_of(out)}) == pytest.approx([0.05, 0.06], rel=1e-12)
    assert main(["bifurcation", GATE, "--range", "0.05", "0.06", "--step", "0.0100001", *cheap]) == 2
    assert "--step 0.0100001 is larger than the range 0.01" in capsys.readouterr().err


def test_an_autonomous_model_has_no_bifurcation_diagram(capsys):
    assert main(["bifurcation", LORENZ, "--param", "rho", "--range", "20", "30", "--step", "5"]) == 2
    assert "no forcing period" in capsys.readouterr().err


def test_ctrl_c_saves_the_finished_points(tmp_path, capsys, monkeypatch):
    calls = []
    real = bifurcation_module.sweep_point

    def interrupted_on_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)
    monkeypatch.setattr(bifurcation_module, "sweep_point", interrupted_on_the_third)
    out = tmp_path / "x.csv"
    assert main(["bifurcation", GATE, "--range", "0.5", "1.5", "--step", "0.25", *QUICK, "--out", str(out)]) == 130
    err = capsys.readouterr().err
    side = out.with_suffix(".json")
    assert err.strip().splitlines()[-1] == f"gearsym: interrupted after 2 points; saved to {out}, {side}"
    rows = rows_of(out)
    assert {float(r["omega"]) for r in rows} == {0.5, 0.75} and len(rows) == 16
    assert json.loads(out.with_suffix(".json").read_text())["complete"] is False


def test_poincare_on_a_switching_surface_with_table_figure_and_json(tmp_path, capsys):
    out, fig = tmp_path / "p.csv", tmp_path / "p.svg"
    code = main(["poincare", GATE, "--points", "20", "--transient", "50", "--section", "surface:h_x:+",
                 "--out", str(out), "--plot", str(fig), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads(captured.out)
    assert data["section"] == "surface:h_x:+" and data["points"] == 20 and data["complete"] is True
    assert "exponents_per_period" in data["lyapunov"]
    rows = rows_of(out)
    assert list(rows[0]) == ["point", "t", "x", "v"] and len(rows) == 20
    assert all(abs(float(r["x"])) < 1e-9 and float(r["v"]) > 0 for r in rows)
    assert b"<svg" in fig.read_bytes()[:400]


def test_poincare_of_an_autonomous_flow_on_a_plane(capsys):
    assert main(["poincare", LORENZ, "--y0", "1,1,1", "--points", "10", "--transient", "10",
                 "--section", "plane:z=27:-"]) == 0
    out = capsys.readouterr().out
    assert "10 points on the section plane:z=27:-" in out and "per unit time" in out
    assert main(["poincare", LORENZ, "--y0", "1,1,1"]) == 2
    assert "no forcing phase" in capsys.readouterr().err
    assert main(["poincare", LORENZ, "--section", "surface:h"]) == 2
    assert "'h' is not a switching surface of this model (surfaces: none)" in capsys.readouterr().err


def test_lyapunov_json_keys_for_forced_and_autonomous_models(capsys):
    assert main(["lyapunov", GATE, "--transient", "20", "--duration", "40", "--spectrum", "--json"]) == 0
    forced = json.loads(capsys.readouterr().out)
    assert {"exponents_per_time", "exponents_per_period", "error", "method", "transient", "duration"} <= set(forced)
    assert forced["method"] == "tangent" and len(forced["exponents_per_time"]) == 2
    assert main(["lyapunov", LORENZ, "--y0", "1,1,1", "--transient", "5", "--duration", "40", "--interval", "0.5",
                 "--method", "two-trajectory", "--json"]) == 0
    auto = json.loads(capsys.readouterr().out)
    assert "exponents_per_period" not in auto and auto["method"] == "two-trajectory" and auto["interval"] == 0.5


def test_lyapunov_text_and_errors(capsys):
    assert main(["lyapunov", GATE, "--transient", "20", "--duration", "40", "--no-saltation"]) == 0
    out = capsys.readouterr().out
    assert "WITHOUT saltation" in out and "per forcing period" in out
    assert main(["lyapunov", GATE, "--transient", "20.5", "--duration", "40"]) == 2
    assert "must be whole numbers" in capsys.readouterr().err
    assert main(["lyapunov", GATE, "--duration", "40.5"]) == 2
    assert "duration = 40.5 is not a whole number of intervals of 1" in capsys.readouterr().err
    assert main(["lyapunov", GATE, "--method", "two-trajectory", "--spectrum"]) == 2
    assert "largest exponent only" in capsys.readouterr().err


def test_timeseries_writes_the_history_and_the_spectrum(tmp_path, capsys):
    out, spec, fig = tmp_path / "t.csv", tmp_path / "s.csv", tmp_path / "t.pdf"
    code = main(["timeseries", GATE, "--transient", "50", "--duration", "10", "--samples-per-period", "32",
                 "--out", str(out), "--spectrum-out", str(spec), "--plot", str(fig)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    history, spectrum = rows_of(out), rows_of(spec)
    assert list(history[0]) == ["t", "x", "v"] and len(history) == 321
    assert list(spectrum[0]) == ["frequency", "x", "v"] and len(spectrum) == 161
    assert [float(r["frequency"]) for r in spectrum[:3]] == [0.0, 0.1, 0.2]
    top = max(spectrum, key=lambda r: float(r["x"]))
    assert float(top["frequency"]) == 1.0          # period-1 response: its line at the forcing frequency
    assert json.loads(spec.with_suffix(".json").read_text())["frequency_unit"] == "forcing frequency"
    assert fig.read_bytes()[:5] == b"%PDF-"


# --- an interrupted map, a figure that cannot be written, problems reported together --------------

def interrupt_on_call(monkeypatch, module, name, call):
    """Make ``module.name`` raise KeyboardInterrupt on its ``call``-th use (1-based)."""
    real = getattr(module, name)
    count = [0]

    def wrapped(*args, **kwargs):
        count[0] += 1
        if count[0] == call:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapped)


def test_an_interrupted_poincare_map_saves_its_points_and_says_they_are_partial(tmp_path, capsys, monkeypatch):
    # a stroboscopic map runs CHUNK_STEPS // steps periods per call (5 here) through lyapunov.batched_flows:
    # Ctrl-C in the second call keeps the first call's five points (the transient goes through periodic_flow)
    monkeypatch.setattr(lyapunov_module, "CHUNK_STEPS", 5 * 1024)
    interrupt_on_call(monkeypatch, lyapunov_module, "flow", 2)
    out, fig = tmp_path / "p.csv", tmp_path / "p.png"
    code = main(["poincare", GATE, "--points", "50", "--transient", "10", "--out", str(out), "--plot", str(fig)])
    err = capsys.readouterr().err
    assert code == 130
    side = out.with_suffix(".json")
    assert err.strip().splitlines()[-1] == f"gearsym: interrupted after 5 section points; saved to {out}, {side}, {fig}"
    rows = rows_of(out)
    assert [r["point"] for r in rows] == ["0", "1", "2", "3", "4"]
    meta = json.loads(side.read_text())
    assert meta["complete"] is False and meta["interrupted"] is True and meta["rows"] == 5


def test_too_few_lyapunov_periods_are_refused_by_their_flag_before_the_model_is_loaded(tmp_path, capsys):
    code = main(["bifurcation", str(tmp_path / "missing.toml"), "--range", "0.5", "1", "--step", "0.25",
                 "--lyapunov-periods", "5"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and lines[0] == "gearsym: error: 2 problems:" and len(lines) == 3
    assert any("is neither a built-in" in line for line in lines)
    assert "  - --lyapunov-periods must be 0 (none) or a whole number of periods in [20, 100000000]" \
        " (one per block of the error estimate), not '5'" in lines


def test_a_bifurcation_figure_that_cannot_be_written_keeps_the_table(tmp_path, capsys, monkeypatch):
    import gearsym.plot.bifurcation as figure
    from gearsym.cli.main import main
    from gearsym.errors import OutputError

    def full_disk(*args, **kwargs):
        raise OutputError("'d.png': no space left on device")

    monkeypatch.setattr(figure, "plot_bifurcation", full_disk)
    out = tmp_path / "d.csv"
    model = Path(__file__).parents[1] / "data" / "ode" / "linear_oscillator.toml"
    code = main(["bifurcation", str(model), "--range", "0.8", "1.0", "--step", "0.1", "--transient", "20",
                 "--record", "8", "--max-period", "4", "--lyapunov-periods", "0", "--out", str(out), "--plot", str(tmp_path / "d.png")])
    err = capsys.readouterr().err
    assert code == 2 and "no space left on device" in err and f"written all the same: {out}" in err
    assert out.exists() and not (tmp_path / "d.png").exists()


def test_set_y0_and_coordinate_problems_are_reported_together(capsys):
    code = main(["poincare", "neither_shaft", "--set", "omega=-1", "--y0", "1,2,3", "--coordinate", "zz"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "3 problems" in err
    for needle in ("omega = -1.0 must be positive", "--y0 needs 2 numbers", "--coordinate 'zz' is not a state"):
        assert needle in err
