"""Deliberately bad model files: each gives the expected message, all at once, and no traceback."""

import subprocess
import sys
from pathlib import Path

import pytest

from gearsym.derive.pipeline import derive
from gearsym.errors import GearsymError, ModelFileError, OptionError
from gearsym.models import load_train

BAD = Path(__file__).parents[1] / "data" / "bad"

EXPECTED = {
    "unknown_key": [r"colour: unknown key"],
    "unknown_mesh_key": [r"meshes\.m\.wobble: unknown key"],
    "dangling_name": [r"shafts\.s\.b: names the missing inertia 'ghost'"],
    "disconnected": [r"the train is disconnected: iso cannot be reached"],
    "nonpositive_inertia": [r"inertias\.g2\.J: must be positive, not 0\.0"],
    "negative_stiffness": [r"shafts\.s\.K: must be positive, not -25000\.0"],
    "injected_name": [r"inertias\.x; import os: 'x; import os' is not a valid name",
                      r"shafts\.s\.b: 'x; import os' is not a valid name"],
    "injected_symbol": [r"inertias\.L\.J\.symbol: \"__import__\('os'\)\" is not a valid name"],
    "reserved_symbol": [r"inertias\.L\.J\.symbol: 'sin' is reserved"],
    "closed_loop": [r"the loop s, s_extra, m has 1 external mesh: each reverses the sense of rotation"],
    "not_toml": [r"not valid TOML: .*line 23"],
    "bad_option": [r"'time_scale' = 'warp' is not accepted", r"'mesh_damping' = 'sometimes' is not accepted"],
    "string_number": [r"inertias\.L\.J: must be a finite number, not '0\.02'"],
    "reversed_mesh": [r"gear a \('g2'\) must be the drive-side gear"],
    "unknown_rename": [r"names\.zzz: no group of this train has that default name"],
    "rename_clash": [r"'x_m' is also a state or excitation name"],
    "many_problems": [r"5 problems", r"colour: unknown key", r"name: 'x; import os' is not a valid name",
                      r"inertias\.g2\.J: must be positive, not -1\.0",
                      r"meshes\.m\.stiffness\.mean: must be positive, not 0\.0",
                      r"shafts\.s\.b: names the missing inertia 'ghost'"],
}


def test_every_bad_file_has_an_expectation():
    assert {p.stem for p in BAD.glob("*.toml")} == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_file_message(name):
    with pytest.raises(GearsymError) as info:
        derive(BAD / f"{name}.toml")
    for pattern in EXPECTED[name]:
        assert info.match(pattern), (pattern, str(info.value))


def test_every_problem_on_its_own_line():
    with pytest.raises(ModelFileError) as info:
        load_train(BAD / "many_problems.toml")
    assert len(info.value.problems) == 5
    lines = str(info.value).splitlines()
    assert len(lines) == 6 and all(line.startswith("  - ") for line in lines[1:])


def test_an_inertia_whose_name_is_refused_is_not_also_reported_missing():
    # 'x; import os' is refused at its table and where the shaft names it; it is no missing inertia ('L' is)
    with pytest.raises(ModelFileError) as info:
        load_train(BAD / "injected_name.toml")
    assert list(info.value.problems) == [
        "inertias.x; import os: 'x; import os' is not a valid name (use a letter, then letters, digits or '_', at "
        "most 63 characters)",
        "shafts.s.b: 'x; import os' is not a valid name (use a letter, then letters, digits or '_', at most 63 "
        "characters)",
        "load: names the missing inertia 'L'"]


def test_good_file_loads():
    train = load_train(BAD.parent / "good_pair.toml")
    assert [i.name for i in train.inertias] == ["g1", "g2", "L"]


@pytest.mark.parametrize("name", ["injected_name", "many_problems", "not_toml"])
def test_cli_exit_code_and_no_traceback(name):
    proc = subprocess.run([sys.executable, "-m", "gearsym.cli.main", "derive", str(BAD / f"{name}.toml")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("gearsym: error: ")
    assert proc.stdout == ""


def test_option_override_errors_are_gathered():
    with pytest.raises(OptionError, match=r"(?s)'foo' is not an option.*'time_scale' = 'bar' is not accepted"):
        load_train("neither_shaft", options={"foo": "1", "time_scale": "bar"})


def test_numeric_option_strings_are_accepted():
    train = load_train("neither_shaft", options={"time_scale": "0.25", "profile_harmonics": "4"})
    assert train.options.time_scale == 0.25 and train.options.profile_harmonics == 4
    with pytest.raises(OptionError, match="profile_harmonics"):
        load_train("neither_shaft", options={"profile_harmonics": "2.5"})
