"""The periodic commands on two_stage at its common period, and a ratio beyond the denominator limit refused.

The refusal: one clear line, exit 2, nothing written, an existing output file left as it was.
"""

from __future__ import annotations

import json

import pytest

from gearsym.cli.main import main

AWKWARD = ["--set", "rho_m2=0.1234567891"]
LIMIT = "rho_m2 = 0.1234567891 is beyond the denominator limit 100"


def test_periodic_two_stage_finds_an_orbit_of_five_mesh_periods(capsys):
    assert main(["periodic", "two_stage", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["converged"] and data["multiple"] == 1
    import math

    omega = data["params"]["omega"]
    assert data["period"] == pytest.approx(5 * 2 * math.pi / omega, rel=1e-14)


@pytest.mark.slow
def test_poincare_and_lyapunov_and_bifurcation_run_on_two_stage(tmp_path, capsys):
    out = tmp_path / "p.csv"
    assert main(["poincare", "two_stage", "--points", "8", "--transient", "20", "--out", str(out), "--quiet"]) == 0
    rows = out.read_text().strip().splitlines()
    assert len(rows) >= 9
    capsys.readouterr()
    assert main(["lyapunov", "two_stage", "--transient", "10", "--duration", "20", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    import math

    T = data["period"]
    assert T == pytest.approx(5 * 2 * math.pi / data["params"]["omega"], rel=1e-14) if "params" in data else True
    # independently: the Floquet exponent of the stable orbit, log|mu_max| / T from shooting
    assert main(["periodic", "two_stage", "--json"]) == 0
    orbit = json.loads(capsys.readouterr().out)
    assert orbit["period"] == pytest.approx(T, rel=1e-14)
    floquet = max(math.log(math.hypot(*z)) for z in orbit["multipliers"]) / T
    assert abs(data["exponents_per_time"][0] - floquet) <= 3 * data["error"][0] + 1e-4   # the periodic orbit at the defaults is stable
    table = tmp_path / "b.csv"
    assert main(["bifurcation", "two_stage", "--range", "0.9", "1.0", "--step", "0.05", "--transient", "20",
                 "--record", "8", "--max-period", "4", "--lyapunov-periods", "0", "--out", str(table), "--quiet"]) == 0
    assert "period-1" in table.read_text()


COMMANDS = [
    ["periodic", "two_stage"],
    ["resonance", "two_stage", "--range", "0.9", "1.0"],
    ["poincare", "two_stage", "--points", "4"],
    ["bifurcation", "two_stage", "--range", "0.9", "1.0", "--step", "0.05"],
    ["map", "two_stage", "--x", "omega", "0.9", "1.0", "2", "--y", "zeta", "0.05", "0.06", "2"],
    ["chart", "two_stage", "--x", "omega", "0.9", "1.0", "--y", "zeta", "0.05", "0.06"],
    ["basins", "two_stage", "--grid", "x_m1", "0", "1", "2", "--grid", "x_m1_d", "0", "1", "2"],
]


@pytest.mark.parametrize("argv", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_a_ratio_beyond_the_denominator_limit_is_refused_by_every_periodic_command(argv, tmp_path, capsys):
    out = tmp_path / "kept.csv"
    out.write_text("earlier results\n")
    writes = argv[0] != "periodic"
    code = main([*argv, *AWKWARD, *(["--out", str(out), "--overwrite"] if argv[0] == "map" else
                                    ["--out", str(out)] if writes else [])])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and LIMIT in lines[0], err
    assert "Traceback" not in err
    assert out.read_text() == "earlier results\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.csv"]


def test_lyapunov_runs_an_aperiodic_train_in_absolute_time(capsys):
    assert main(["lyapunov", "two_stage", *AWKWARD, "--transient", "2", "--duration", "20", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["unit"] == "reference periods (aperiodic forcing, absolute time)"


def test_resonance_along_a_frequency_ratio_is_refused(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["resonance", "two_stage", "--param", "rho_m2", "--range", "0.4", "0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "'rho_m2' sets the frequency ratio rho_m2" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
