"""The command line, run as a user runs it."""

import json
import subprocess
import sys

import pytest

from tests.scenarios import BUILTINS


def gearsym(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "gearsym.cli.main", *args], capture_output=True, text=True, cwd=cwd)


def test_models_lists_every_builtin_and_its_file():
    proc = gearsym("models")
    assert proc.returncode == 0
    for name in BUILTINS:
        assert name in proc.stdout
        assert f"builtin/{name}.toml" in proc.stdout.replace("\\", "/")


def test_derive_json_carries_states_parameters_and_groups():
    proc = gearsym("derive", "one_shaft", "--format", "json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert [s["name"] for s in data["state"]] == ["x_m", "x_m_d", "Theta_s2", "Theta_s2_d"]
    assert data["parameters"]["ks2"] == pytest.approx(0.1)
    groups = {g["name"]: g for g in data["groups"]}
    assert groups["ks2"]["definition"] == "K_s2/(k_av*r2**2)" and groups["ks2"]["appears"]
    assert groups["i"]["appears"] is False
    assert data["options"]["time_scale"] == "paper"


def test_derive_options_and_dimensional():
    proc = gearsym("derive", "neither_shaft", "--dimensional", "--option", "mesh_coordinate=dte", "--format", "json")
    data = json.loads(proc.stdout)
    assert data["dimensional"] is True and data["time"] == "t"
    assert [s["name"] for s in data["state"]] == ["u_m", "u_m_d"]
    assert "k_av" in data["parameters"]


def test_derive_latex_and_text():
    latex = gearsym("derive", "kahraman_sdof", "--format", "latex").stdout
    assert latex.startswith(r"$\displaystyle \begin{aligned}") and r"u_{m}''" in latex
    text = gearsym("derive", "kahraman_sdof").stdout
    assert "Equations of motion:" in text and "Switching functions" in text


@pytest.mark.parametrize("args, message", [
    (("derive", "no_such_model"), "is neither a built-in model"),
    (("derive", "neither_shaft", "--option", "warp=9"), "'warp' is not an option"),
    (("derive", "neither_shaft", "--option", "mesh_damping"), "is not of the form key=value"),
    (("derive", "neither_shaft", "--option", "mesh_damping=sometimes"), "'mesh_damping' = 'sometimes'"),
])
def test_bad_input_exits_2_with_one_clear_line(args, message):
    proc = gearsym(*args)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_demo_writes_its_outputs(tmp_path):
    proc = gearsym("demo", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "gearsym-out"
    data = json.loads((out / "neither_shaft.json").read_text())
    assert data["model"] == "neither_shaft"
    assert (out / "neither_shaft.tex").read_text().startswith("$")
    assert "x_m''" in (out / "neither_shaft.txt").read_text()
    assert (out / "neither_shaft_resonance.png").stat().st_size > 10_000
    assert (out / "generated" / "neither_shaft" / "model.c").is_file()


def test_jupyter_and_terminal_display():
    import gearsym

    model = gearsym.load_model("neither_shaft")
    latex = model._repr_latex_()
    assert latex.startswith("$") and latex.endswith("$") and r"\begin{aligned}" in latex
    assert latex.count(r"\begin{cases}") == 1  # the backlash function; the gate is always 1
    assert str(model).startswith("neither_shaft:")
