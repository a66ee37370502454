"""Physical units (Hz, s, um, N) against the dimensionless run times scales computed here from the model file,
and the dynamic factor against the closed form of the linear mesh."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.analysis.gear_quantities import orbit_quantities
from gearsym.analysis.shooting import shoot
from gearsym.engine.settings import Settings
from gearsym.errors import PhysicalUnitsError

BUILTIN = Path(gearsym.__file__).resolve().parent / "models" / "builtin"


def _value(x):
    return x["value"] if isinstance(x, dict) else x


def _scales(name: str) -> dict:
    """The scales of a one-mesh file, computed here: 1/omega_ref [s], L [m], k L [N]."""
    f = tomllib.loads((BUILTIN / f"{name}.toml").read_text(encoding="utf-8"))
    mesh = f["meshes"]["m"]
    I1, I2 = _value(f["inertias"]["g1"]["J"]), _value(f["inertias"]["g2"]["J"])
    r1, r2 = _value(mesh["ra"]), _value(mesh["rb"])
    k, b, T = _value(mesh["stiffness"]["mean"]), _value(mesh["backlash"]), _value(f["drive"]["torque"])
    m_e = I1 * I2 / (I1 * r2**2 + I2 * r1**2)
    c1 = {"mesh": 1.0, "paper": 0.5}[f["options"]["time_scale"]]
    L = {"half_backlash": b, "static_deflection": T / (k * r1)}[f["options"]["length_scale"]]
    return {"time": 1 / math.sqrt(k / (c1 * m_e)), "length": L, "force": k * L,
            "mesh_frequency": _value(f["operating"]["mesh_frequency"])}


def _periodic(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gearsym.cli.main", "periodic", *args], capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("name", ["kahraman_sdof", "neither_shaft"])
def test_a_physical_run_is_the_dimensionless_run_times_the_scales(name):
    plain, physical = _periodic(name, "--json"), _periodic(name, "--json", "--units", "physical")
    assert plain.returncode == 0 and physical.returncode == 0, plain.stderr + physical.stderr
    a, b = json.loads(plain.stdout), json.loads(physical.stdout)
    sc = _scales(name)
    assert b["physical"]["scales"]["time"] == pytest.approx(sc["time"], rel=1e-12)
    assert b["physical"]["scales"]["length"] == pytest.approx(sc["length"], rel=1e-12)
    assert b["physical"]["scales"]["force"] == pytest.approx(sc["force"], rel=1e-12)
    # the file's mesh frequency is omega times omega_ref
    assert b["physical"]["omega_hz"] == pytest.approx(sc["mesh_frequency"] / (2 * math.pi), rel=1e-12)
    assert b["physical"]["period_s"] == pytest.approx(a["period"] * sc["time"], rel=1e-12)
    # the orbit's own fields stay in the model's units (they read back as the orbit), and field_units says so;
    # the span the mesh quantities are over is in s in the physical block
    assert b["period"] == a["period"] and b["mesh_span"] == a["mesh_span"]
    for key in ("period", "state", "params", "monodromy", "mesh_span"):
        assert a["field_units"][key] == b["field_units"][key] == "model", key
    assert a["field_units"]["meshes"] == "model" and b["field_units"]["meshes"].startswith("physical")
    assert b["physical"]["mesh_span_s"] == pytest.approx([t * sc["time"] for t in a["mesh_span"]], rel=1e-12)
    m, p = a["meshes"][0], b["meshes"][0]
    assert p["units"] == {"force": "N", "dte": "um", "impact_velocity": "m/s"}
    for key in ("max_force", "min_force", "static_force"):
        assert p[key] == pytest.approx(m[key] * sc["force"], rel=1e-12)
    for key in ("max_dte", "min_dte"):
        assert p[key] == pytest.approx(m[key] * sc["length"] * 1e6, rel=1e-12)
    assert p["impact_velocities"] == pytest.approx([v * sc["length"] / sc["time"] for v in m["impact_velocities"]],
                                                   rel=1e-12)
    for key in ("regime", "separations", "back_contacts", "impacts", "fractions", "dynamic_factor"):
        assert p[key] == m[key]


def test_physical_units_of_a_model_without_physical_parameters_name_what_is_missing():
    out = _periodic("tests/data/ode/mathieu.toml", "--units", "physical")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert "no physical parameters (no masses, mesh stiffness or length scale)" in lines[0]
    with pytest.raises(PhysicalUnitsError, match="mathieu is a model written as equations"):
        gearsym.load_system("tests/data/ode/mathieu.toml").physical_scales()


@pytest.mark.parametrize("omega", [0.05, 0.1, 0.2, 0.3])
def test_the_dynamic_factor_of_the_linear_mesh_is_its_closed_form(omega):
    # neither_shaft with constant stiffness (ka = 0) and the teeth always in contact is linear: with c1 = 1/2,
    #   delta'' + zeta delta' + delta / 2 = T / 2 + ea omega^2 cos(omega t + phi_e),
    # and the mesh force W = delta + 2 zeta delta' peaks at T + ea omega^2 |1 + 2 i zeta omega| / |1/2 - omega^2 +
    # i zeta omega|; K_v -> 1 + 2 ea omega^2 / T as omega -> 0
    system = gearsym.load_system("neither_shaft").with_params(ka=0.0, omega=omega)
    p = system.params
    settings = Settings(steps=4096)
    mesh = orbit_quantities(system, shoot(system, settings=settings), settings=settings).meshes[0]
    assert mesh.regime == "no-impact"
    w, z = omega, p["zeta"]
    closed = 1 + p["ea"] * w**2 * abs(1 + 2j * z * w) / abs(0.5 - w**2 + 1j * z * w) / p["T"]
    assert mesh.dynamic_factor == pytest.approx(closed, rel=1e-9)
    assert (mesh.dynamic_factor - 1) / (2 * p["ea"] * w**2 / p["T"]) == pytest.approx(1.0, abs=3 * w)


# --- rpm of the member the model file names (operating.rpm_of) -------------------------------------------------

def test_rpm_is_the_shaft_speed_of_the_member_the_file_names():
    import pickle

    from gearsym.analysis.gear_quantities import frequency_rpm
    from tests.scenarios import gear

    f = tomllib.loads((BUILTIN / "idler_train.toml").read_text(encoding="utf-8"))
    assert f["operating"]["rpm_of"] == "pinion" and f["meshes"]["m1"]["a"] == "pinion"
    # the pinion's speed is the mesh frequency over its teeth: 1.4137e4 / 45 rad/s, the file's "3000 rpm"
    expected = f["operating"]["mesh_frequency"] / f["meshes"]["m1"]["teeth_a"] * 60 / (2 * math.pi)
    system = gear("idler_train")
    scales = system.physical_scales()
    assert system.rpm_of == "pinion"
    assert frequency_rpm(system.params["omega"], scales) == pytest.approx(expected, rel=1e-12)
    faster = system.with_params(omega=1.25 * system.params["omega"])
    assert frequency_rpm(faster.params["omega"], faster.physical_scales()) == pytest.approx(1.25 * expected,
                                                                                            rel=1e-12)
    assert pickle.loads(pickle.dumps(system)).rpm_of == "pinion"
    assert frequency_rpm(1.0, _scales("kahraman_sdof")) is None   # a file that names no member has no rpm
    # Huang & Xiong's pair: the driving pinion p of 45 teeth
    f = tomllib.loads((BUILTIN / "micro_segment.toml").read_text(encoding="utf-8"))
    assert f["operating"]["rpm_of"] == "p" == f["meshes"]["m"]["a"] and f["meshes"]["m"]["teeth_a"] == 45
    pair = gear("micro_segment")
    expected = f["operating"]["mesh_frequency"]["value"] / 45 * 60 / (2 * math.pi)
    assert frequency_rpm(pair.params["omega"], pair.physical_scales()) == pytest.approx(expected, rel=1e-12)


def _with_operating(name: str, **extra) -> str:
    text = (BUILTIN / f"{name}.toml").read_text(encoding="utf-8")
    head, _, _ = text.partition("[operating]")
    f = tomllib.loads(text)
    keys = f["operating"] | extra
    def shown(v):   # TOML: an inline table, or a JSON string or number (the same spelling)
        return "{ " + ", ".join(f"{k} = {shown(x)}" for k, x in v.items()) + " }" if isinstance(v, dict) else \
            json.dumps(v)
    return head + "[operating]\n" + "".join(f"{k} = {shown(v)}\n" for k, v in keys.items())


@pytest.mark.parametrize("name, extra, message", [
    ("idler_train", {"rpm_of": "shaft9"}, "operating.rpm_of: 'shaft9' is not an inertia of this train"),
    ("idler_train", {"rpm_of": 3}, "operating.rpm_of: must be a string"),
    ("planetary", {"rpm_of": "ring"}, "operating.rpm_of: 'ring' is the fixed member of the planetary set "
                                      "'planetary': it does not turn, so it has no shaft speed "
                                      "(name a member that turns: sun, carrier, p1, p2, p3, p4)"),
    ("kahraman_sdof", {"rpm_of": "g1"}, "operating.rpm_of: the speed of 'g1' follows from the mesh frequency "
                                        "through the teeth of the first mesh 'm': give its teeth_a or teeth_b"),
])
def test_a_bad_rpm_member_is_one_line_and_exit_2(tmp_path, capsys, name, extra, message):
    from gearsym.cli.main import main
    from gearsym.errors import ModelFileError
    from gearsym.models.loader import train_from_table

    text = _with_operating(name, **extra)
    with pytest.raises(ModelFileError, match=re.escape(message)):
        train_from_table(tomllib.loads(text))
    path = tmp_path / "model.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["periodic", str(path), "--units", "physical"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
