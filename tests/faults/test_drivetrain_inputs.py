"""Bad drivetrains: one clear line each, exit code 2, no traceback and nothing written.

Each case edits a good file (the built-in back-to-back rig, planetary set or
idler train) in one place and runs ``gearsym timeseries FILE --out ...``
through the command line's entry point; the output file must not appear.
"""

import re
import warnings
from fractions import Fraction

import pytest

from gearsym.cli.main import main
from gearsym.errors import ModelFileError, ModelFileWarning
from gearsym.models import load_train, resolve

RIG = resolve("back_to_back").read_text()
PLANETARY = resolve("planetary").read_text()
IDLER = resolve("idler_train").read_text()


def edited(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


CASES = {
    # a loop whose ratios do not close: the test box has a 25-tooth gear, the slave box a 24-tooth one
    "loop-ratios": (edited(RIG, "teeth_a = 24\nteeth_b = 16", "teeth_a = 25\nteeth_b = 16"),
                    r"the loop sB, m1, sA, m2 does not close: its gear ratios multiply to (1\.04166666667|0\.96) around it"),
    "loop-odd": (edited(RIG, '[meshes.m1]\na = "G1"', '[meshes.m1]\ninternal = true\na = "G1"'),
                 r"the loop sB, m1, sA, m2 has 1 external mesh: each reverses the sense of rotation"),
    "overlapping-planets": (edited(PLANETARY, "planets = 4", "angles = [0.0, 10.0, 180.0, 270.0]"),
                            r"planets p1 and p2 at 0 and 10 degrees overlap: their centres are 15\.25\d* mm apart, "
                            r"less than a planet's tip diameter 107\.5 mm"),
    "same-angle": (edited(PLANETARY, "planets = 4", "angles = [0.0, 90.0, 450.0, 270.0]"),
                   r"planets p2 and p3 at 90 and 450 degrees overlap: their centres are 0 mm apart"),   # as written
    # a block that cannot be built has members not known yet: its own problem is the one line, not also rpm_of's
    "rpm-of-a-block-with-problems": (edited(edited(PLANETARY, "planets = 4", "angles = [0.0, 10.0, 180.0, 270.0]"),
                                            "[operating]", '[operating]\nrpm_of = "sun"'),
                                     r"planets p1 and p2 at 0 and 10 degrees overlap: their centres are 15\.25\d* mm "
                                     r"apart, less than a planet's tip diameter 107\.5 mm$"),
    "nonfinite-phase": (edited(IDLER, "amplitude = -0.2, phase = 3.141592653589793", "amplitude = -0.2, phase = nan"),
                        r"meshes\.m2\.stiffness\.terms\[0\]\.phase: must be a finite number, not nan"),
    # 1e20 added in doubles to the mesh angle swallowed it: the stiffness term was a constant, the orbit another
    "huge-phase": (edited(IDLER, "amplitude = -0.2, phase = 3.141592653589793", "amplitude = -0.2, phase = 1e20"),
                   r"meshes\.m2\.stiffness\.terms\[0\]\.phase: 1e\+20 must be at most 1e\+06 radians in magnitude"),
    "infinite-ring-phase": (edited(PLANETARY, "ring_phase = 0.0", "ring_phase = inf"),
                            r"planetary\[0\]\.ring_phase: must be a finite number, not inf"),
    "nonfinite-planet-angle": (edited(PLANETARY, "planets = 4", "angles = [0.0, 90.0, inf, 270.0]"),
                               r"planetary\[0\]\.angles\[2\]: must be a finite number, not inf"),
    "nonfinite-mesh-phase": (edited(PLANETARY, '[planetary.sun_mesh]\ndamping = 1090.64\nbacklash = 1.0e-5\n'
                                               'stiffness = { form = "harmonic", mean = 5.0e8, terms = [{ order = 1, '
                                               'kind = "cos", amplitude = 0.2 }] }',
                                    '[planetary.sun_mesh]\ndamping = 1090.64\nbacklash = 1.0e-5\n'
                                    'stiffness = { form = "harmonic", mean = 5.0e8, terms = [{ order = 1, '
                                    'kind = "cos", amplitude = 0.2, phase = -inf }] }'),
                             r"planetary\[0\]\.sun_mesh\.stiffness\.terms\[0\]\.phase: must be a finite number, "
                             r"not -inf"),
    # a mesh of the [meshes] table named as one of the block's (it was no error; the derivation then failed
    # with "nondimensionalisation left physical symbols: L_ref")
    "mesh-named-as-a-block-mesh": (edited(PLANETARY, "[drive]", '[inertias.X]\nJ = 1e-3\n[meshes.sp1]\na = "carrier"\n'
                                                                'b = "X"\nra = 0.03\nrb = 0.03\ndamping = 1.0\n'
                                                                'backlash = 1e-5\nfrequency_ratio = 1.0\n'
                                                                'stiffness = { form = "harmonic", mean = 1e8 }\n\n'
                                                                '[drive]'),
                                   r"the name 'sp1' is used by more than one element$"),
    # a planet in no mesh: an inertia beside the block, or a block without planets
    "planet-outside-block": (edited(PLANETARY, "[drive]", "[inertias.p5]\nJ = 1.3e-3\n\n[drive]"),
                             r"the train is disconnected: p5 cannot be reached from the drive inertia 'sun'"),
    "mesh-of-no-planet": (edited(PLANETARY, "[drive]", "[planetary.meshes.sp5]\nbacklash = 2.0e-5\n\n[drive]"),
                          r"planetary\[0\]\.meshes\.sp5: names no mesh of this block \(its meshes: sp1 to sp4"),
    "no-planets": (edited(PLANETARY, "planets = 4", "planets = 0"),
                   r"planetary\[0\]\.planets: must be a whole number from 1 to 64, not 0"),
    "no-planet-angles": (edited(PLANETARY, "planets = 4", "angles = []"),
                         r"planetary\[0\]\.angles: needs at least one planet angle"),
    "fixed-input": (edited(PLANETARY, 'fixed = "ring"', 'fixed = "sun"'),
                    r"planetary\[0\]\.input: the sun is the fixed member, so it cannot be the input"),
    "supported-output": (edited(edited(PLANETARY, 'fixed = "ring"', 'support = { member = "carrier", K = 1e6, C = 0.0 }'),
                                "[planetary.inertia]", "[planetary.inertia]\nring = 2.0e-2"),
                         r"planetary\[0\]\.output: the carrier is the member held by its support, so it cannot be"),
    "no-fixed-member": (edited(PLANETARY, 'fixed = "ring"\n', ''),
                        r"planetary\[0\]\.fixed: give the member held still .* a differential that turns two "
                        r"independent ways"),
    "equal-spacing": (edited(PLANETARY, "planets = 4", "planets = 3"),
                      r"planetary\[0\]\.planets: 3 equally spaced planets cannot mesh with both sun and ring: "
                      r"\(Z_s \+ Z_r\)/N = 140/3 is not a whole number"),
    "ring-teeth": (edited(PLANETARY, "ring = 111", "ring = 115"),
                   r"a ring of 115 teeth does not fit standard gears: .* needs Z_s \+ 2 Z_p = 111"),
    "joined-to-fixed": (edited(PLANETARY, "[drive]", '[inertias.H]\nJ = 1.0\n[shafts.h]\na = "ring"\nb = "H"\n'
                                                     'K = 1.0e4\nC = 0.0\n\n[drive]'),
                        r"shafts\.h\.a: names 'ring', the fixed member of the planetary set 'planetary'"),
    "joined-to-planet": (edited(PLANETARY, "[drive]", '[inertias.H]\nJ = 1.0\n[shafts.h]\na = "p2"\nb = "H"\n'
                                                      'K = 1.0e4\nC = 0.0\n\n[drive]'),
                         r"shafts\.h: joins 'p2', the planet of the planetary set 'planetary'; only its input"),
    "shares": (edited(RIG.replace("torque = 0.0", "torque = 10.0"), "[operating]",
                      '[load]\nshares = { G1 = 0.7, P1 = 0.4 }\n\n[operating]'),
               r"load\.shares: the power shares sum to 1\.1; they must sum to 1"),
    "frequency-ratio": (edited(IDLER, "teeth_b = 45\ngeometry = { module = 2.0e-3, pressure_angle = 20.0 }\n"
                                      "damping = 832.8\nbacklash = 2.0e-5\n\n[meshes.m2.stiffness]",
                               "teeth_b = 45\ngeometry = { module = 2.0e-3, pressure_angle = 20.0 }\n"
                               "damping = 832.8\nbacklash = 2.0e-5\nfrequency_ratio = 0.5\n\n[meshes.m2.stiffness]"),
                        r"meshes\.m2\.frequency_ratio: 0\.5 does not match the teeth: the gears' speeds give 1"),
    "idle-static-deflection": (edited(RIG, 'length_scale = "half_backlash"', 'length_scale = "static_deflection"'),
                               r"length_scale = static_deflection needs a mean drive torque; with torque = 0"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_drivetrain(name, tmp_path, capsys):
    text, pattern = CASES[name]
    path = tmp_path / "train.toml"
    path.write_text(text)
    out = tmp_path / "series.csv"
    code = main(["timeseries", str(path), "--out", str(out), "--quiet"])
    stdout, err = capsys.readouterr()
    assert code == 2, err
    assert "Traceback" not in err and stdout == ""
    assert len(err.splitlines()) == 1, err
    assert re.search(pattern, err), err
    assert not out.exists()


def test_unequal_angles_that_cannot_be_assembled_are_a_warning(tmp_path):
    """Angles given on purpose may not fit the teeth exactly: one warning, and the phases follow the angles."""
    path = tmp_path / "unequal.toml"
    path.write_text(edited(PLANETARY, "planets = 4", "angles = [0.0, 95.0, 180.0, 270.0]"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        train = load_train(path)
    lines = [str(w.message) for w in caught if issubclass(w.category, ModelFileWarning)]
    assert len(lines) == 1 and re.search(r"planet p2 at 95 degrees cannot mesh with both sun and ring", lines[0])
    phases = dict(train.planetaries[0].phases)
    assert phases["sp2"] == Fraction(29 * 95, 360) % 1 and phases["rp2"] == Fraction(-111 * 95, 360) % 1


def test_every_case_is_a_model_file_error(tmp_path):
    """The same files through the Python API: a ModelFileError, not a crash."""
    for name, (text, pattern) in CASES.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        with pytest.raises(ModelFileError, match=pattern):
            load_train(path)


def test_a_phase_set_beyond_the_limit_is_refused_like_one_in_the_file(capsys):
    """--set phi_ka1_m2=1e20 reaches the same domain rule as the file's value (the group's domain "phase")."""
    assert main(["periodic", "idler_train", "--set", "phi_ka1_m2=1e20", "--steps", "64"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("gearsym: error: phi_ka1_m2 = 1e+20 must be at most 1e+06 radians in magnitude: added in doubles "
                   "to the angle it shifts, a larger phase loses that angle; give it modulo 2 pi (phase of stiffness "
                   "cos term 1 of mesh m2)")
