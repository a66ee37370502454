"""``--units physical`` in the tables of resonance, bifurcation and map: each physical column equals the
dimensionless run's column times the scales computed here from the model file (not by gearsym), and a model
without physical parameters is refused before anything is written."""

from __future__ import annotations

import json
import math
import tomllib

import pytest

from gearsym.cli.main import main
from gearsym.io.tables import read_table
from tests.analysis.test_physical_units import BUILTIN, _scales, _value
from tests.scenarios import TINY_MAP

BIFURCATION = ["bifurcation", "kahraman_sdof", "--param", "omega", "--range", "0.8", "0.9", "--step", "0.05",
               "--transient", "5", "--record", "8", "--max-period", "4", "--steps", "64", "--quiet"]
RESONANCE = ["resonance", "kahraman_sdof", "--range", "0.85", "0.87", "--mesh-quantities", "--steps", "64",
             "--subharmonics", "", "--quiet"]


def _both(tmp_path, command: list[str]) -> tuple[list[dict], list[dict], dict]:
    """The rows of the command's table in the model's units and in physical ones, and the physical sidecar."""
    plain, physical = tmp_path / "plain.csv", tmp_path / "physical.csv"
    assert main([*command, "--out", str(plain)]) == 0
    assert main([*command, "--out", str(physical), "--units", "physical"]) == 0
    a, _ = read_table(plain)
    b, _ = read_table(physical)
    return a, b, json.loads(physical.with_suffix(".json").read_text(encoding="utf-8"))


def _check(a, b, meta, sc, *, hz=(), forces=(), rates=()):
    assert len(a) == len(b) > 0
    units = meta["column_units"]
    assert meta["units"] == "physical" and set(units) == set(b[0])
    for col in hz:
        assert units[f"{col}_hz"] == "Hz"
    for col in forces:
        assert units[col] == "N"
    for col in rates:
        assert units[col] == "1/s"
    for ra, rb in zip(a, b):
        for col, value in ra.items():   # every model column is kept; only the force and rate ones are scaled
            if col in forces or col in rates:
                assert float(rb[col]) == pytest.approx(float(value) * {**dict.fromkeys(forces, sc["force"]),
                                                                       **dict.fromkeys(rates, 1 / sc["time"])}[col],
                                                       rel=1e-12, nan_ok=True)
            else:
                assert rb[col] == value
        for col in hz:
            assert float(rb[f"{col}_hz"]) == pytest.approx(float(ra[col]) / sc["time"] / (2 * math.pi), rel=1e-12)
    assert "omega_rpm" not in b[0]   # kahraman_sdof names no rpm_of


@pytest.mark.parametrize("mode", [[], pytest.param(["--fixed-start"], marks=pytest.mark.slow)])   # a sweep, and a fixed start's partial table finished
def test_a_physical_bifurcation_table_is_the_dimensionless_one_times_the_scales(tmp_path, mode):
    a, b, meta = _both(tmp_path, [*BIFURCATION, *mode])
    _check(a, b, meta, _scales("kahraman_sdof"), hz=("omega",), forces=("max_force_m",),
           rates=("lambda1", "lambda1_error"))
    assert list(b[0])[:3] == ["sweep", "omega", "omega_hz"]


def test_a_physical_map_is_the_dimensionless_one_times_the_scales(tmp_path):
    command = [*TINY_MAP, "--quantity", "lambda1", "--record", "20", "--quiet"]
    a, b, meta = _both(tmp_path, command)
    _check(a, b, meta, _scales("kahraman_sdof"), hz=("omega",), rates=("lambda1",))


@pytest.mark.parametrize("command", [
    ["map", "kahraman_sdof", "--x", "zeta", "0.05", "0.1", "2", "--y", "Fm", "0.1", "0.1", "1", "--transient", "2",
     "--record", "8", "--max-period", "4", "--steps", "64", "--quiet"],
    ["bifurcation", "kahraman_sdof", "--param", "zeta", "--range", "0.05", "0.1", "--step", "0.05", "--transient",
     "2", "--record", "8", "--max-period", "4", "--lyapunov-periods", "0", "--settle", "0", "--steps", "64",
     "--quiet"],
])
def test_a_physical_table_that_varies_no_frequency_gives_its_fixed_frequency_in_the_sidecar(tmp_path, command):
    # omega is no column, so there is no omega_hz column; the sidecar's physical block gives the run's fixed omega
    # in Hz, as periodic --json does, and says why there is no rpm
    out = tmp_path / "t.csv"
    assert main([*command, "--set", "omega=0.8", "--units", "physical", "--out", str(out)]) == 0
    rows, _ = read_table(out)
    assert rows and not any(c.startswith("omega") for c in rows[0])
    physical = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))["physical"]
    sc = _scales("kahraman_sdof")
    assert physical["omega"] == 0.8
    assert physical["omega_hz"] == pytest.approx(0.8 / sc["time"] / (2 * math.pi), rel=1e-12)
    assert "omega_rpm" not in physical and "operating.rpm_of" in physical["rpm_missing"]


@pytest.mark.slow   # a continuation, and a second model: seconds each
def test_a_physical_resonance_curve_is_the_dimensionless_one_times_the_scales(tmp_path):
    a, b, meta = _both(tmp_path, RESONANCE)
    _check(a, b, meta, _scales("kahraman_sdof"), hz=("omega",), forces=("max_force_m",))


@pytest.mark.slow   # a continuation, and a second model: seconds each
def test_the_rpm_column_is_the_shaft_speed_of_the_member_the_file_names(tmp_path):
    from tests.scenarios import gear

    f = tomllib.loads((BUILTIN / "idler_train.toml").read_text(encoding="utf-8"))
    assert f["operating"]["rpm_of"] == "pinion" and f["meshes"]["m1"]["a"] == "pinion"
    # at the file's own omega the mesh turns at its mesh_frequency [rad/s]; the pinion once per teeth_a mesh periods
    omega_file = gear("idler_train").params["omega"]
    rpm_per_omega = f["operating"]["mesh_frequency"] / f["meshes"]["m1"]["teeth_a"] * 60 / (2 * math.pi) / omega_file
    hz_per_omega = f["operating"]["mesh_frequency"] / (2 * math.pi) / omega_file
    out = tmp_path / "m.csv"
    assert main(["map", "idler_train", "--x", "omega", "0.2", "0.3", "2", "--y", "zeta", "0.06", "0.06", "1",
                 "--transient", "2", "--record", "8", "--max-period", "4", "--steps", "64", "--quiet",
                 "--out", str(out), "--units", "physical"]) == 0
    rows, _ = read_table(out)
    assert [float(r["omega"]) for r in rows] == [0.2, 0.3]
    for row in rows:
        assert float(row["omega_hz"]) == pytest.approx(float(row["omega"]) * hz_per_omega, rel=1e-12)
        assert float(row["omega_rpm"]) == pytest.approx(float(row["omega"]) * rpm_per_omega, rel=1e-12)
    assert json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))["column_units"]["omega_rpm"] == "rpm"


ODE = "tests/data/ode/mathieu.toml"


@pytest.mark.parametrize("command", [
    ["bifurcation", ODE, "--param", "a", "--range", "1", "1.1", "--step", "0.05", "--quiet"],
    ["resonance", ODE, "--param", "a", "--range", "1", "1.1", "--quiet"],
    ["map", ODE, "--x", "a", "1", "1.1", "2", "--y", "q", "0.1", "0.2", "2", "--quiet"],
])
def test_physical_units_of_a_model_without_physical_parameters_are_refused_before_anything_is_written(
        tmp_path, capsys, command):
    code = main([*command, "--out", str(tmp_path / "t.csv"), "--plot", str(tmp_path / "t.png"), "--units",
                 "physical"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and "no physical parameters (no masses, mesh stiffness or length scale)" in err[0], err
    assert "Traceback" not in err[0] and not any(tmp_path.iterdir())


def test_table_in_units_adds_hz_and_rpm_after_the_frequency_and_scales_forces_and_rates_in_place():
    from gearsym.analysis.gear_quantities import table_in_units

    scales = {"time": 0.25, "length": 1e-4, "force": 40.0, "rpm": 3.0}
    columns, rows, units = table_in_units(["omega", "x", "max_force_m", "lambda1"],
                                          [[2.0, 7.0, 1.5, -0.5], [None, 7.0, None, float("nan")]], scales,
                                          frequencies=["omega"], forces=["max_force_m"], rates=["lambda1"])
    assert columns == ["omega", "omega_hz", "omega_rpm", "x", "max_force_m", "lambda1"]
    first, second = list(rows)
    assert first == pytest.approx([2.0, 2.0 / 0.25 / (2 * math.pi), 6.0, 7.0, 60.0, -2.0], rel=1e-15)
    assert second[:5] == [None, None, None, 7.0, None] and math.isnan(second[5])   # empty cells stay empty
    assert units == {"omega": "model", "omega_hz": "Hz", "omega_rpm": "rpm", "x": "model", "max_force_m": "N",
                     "lambda1": "1/s"}
    columns, _, units = table_in_units(["omega"], [], {"time": 1.0, "length": 1.0, "force": 1.0},
                                       frequencies=["omega"])
    assert columns == ["omega", "omega_hz"] and "omega_rpm" not in units   # no rpm_of, no rpm column
