"""load_system: a hit is the system a miss gave, built without deriving; a miss derives once."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gearsym.compile import manifest as mf
from gearsym.derive.pipeline import derive
from gearsym.engine.integrate import flow
from gearsym.errors import OptionError, ParameterError, UnknownModelError
from gearsym.build import load_system, open_model

ROOT = Path(__file__).parents[2]
DUFFING = ROOT / "tests/data/ode/duffing.toml"


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(root))
    return root


def same_system(a, b):
    assert (a.name, a.model_hash, a.state_names, a.param_names, a.switching_names, a.forced) == \
        (b.name, b.model_hash, b.state_names, b.param_names, b.switching_names, b.forced)
    assert list(a.params.items()) == list(b.params.items())
    assert np.array_equal(a.p, b.p)
    rng = np.random.default_rng(3)
    for _ in range(5):
        t, y = float(rng.uniform(0, 10)), rng.normal(size=a.n_state) * 3
        assert np.array_equal(a.rhs(t, y), b.rhs(t, y))
        assert np.array_equal(a.jacobian(t, y), b.jacobian(t, y))
        assert np.array_equal(a.switching(t, y), b.switching(t, y))
    assert a.forcing_period == b.forcing_period


def field_reference(model: str):
    """``F(t, y, params)`` of the model written independently of the generated code: the derived equations
    evaluated by sympy's lambdify (gear trains), or Duffing's equation typed here."""
    if model == str(DUFFING):
        def duffing(t, y, p):
            x, xd = y
            return np.array([xd, -2 * p["zeta"] * xd - p["alpha"] * x - p["beta"] * x**3
                             + p["F"] * np.cos(p["omega"] * t)])
        return duffing
    from tests.scenarios import numeric_rhs

    return numeric_rhs(derive(model))


@pytest.mark.parametrize("model, params", [("neither_shaft", {"omega": 1.3}), (str(DUFFING), {"F": 0.5}),
                                           ("two_stage", None)])
@pytest.mark.parametrize("backend", ["c", "python"])
def test_a_hit_is_the_system_a_miss_gave_and_both_are_the_derived_equations(cache, model, params, backend):
    first, info = open_model(model, backend=backend, params=params)
    again, info_again = open_model(model, backend=backend, params=params)
    assert (info.derived, info_again.derived) == (True, False)
    assert info.key == info_again.key and (cache / f"{info.key}{mf.SUFFIX}").is_file()
    assert again.backend == backend
    same_system(again, first)
    reference = field_reference(model)
    rng = np.random.default_rng(5)
    for _ in range(5):
        t, y = float(rng.uniform(0, 10)), rng.normal(size=again.n_state)
        np.testing.assert_allclose(again.rhs(t, y), reference(t, y, again.params), rtol=1e-12, atol=1e-12)
    if again.forced and backend == "c":
        y0 = np.zeros(again.n_state)
        T = again.forcing_period
        a = flow(again, y0, 0.0, 3 * T, steps=768, variational=True)
        b = flow(first, y0, 0.0, 3 * T, steps=768, variational=True)
        assert np.array_equal(a.y, b.y) and np.array_equal(a.monodromy, b.monodromy)


def test_parameter_changes_are_refused_as_before(cache):
    reference = load_system(derive("neither_shaft"))   # built from the derived model, not from the file
    system = load_system("neither_shaft")
    for change in ({"zeta": -0.5}, {"eta": 0.0, "zeta": -1.0}, {"omega": 0.0}, {"nope": 1.0}, {"omega": "x"}):
        with pytest.raises(ParameterError) as expected:
            reference.with_params(**change)
        with pytest.raises(ParameterError) as got:
            system.with_params(**change)
        assert got.value.problems == expected.value.problems
    ode = load_system(DUFFING)
    with pytest.raises(ParameterError, match=r"^the forcing period 2\*pi/omega is undefined at these parameters"):
        ode.with_params(omega=0.0)
    with pytest.raises(ParameterError, match=r"^the forcing period 2\*pi/omega is -3\.14159 at these parameters"):
        ode.with_params(omega=-2.0)


def test_bad_requests_raise_what_derive_raises(cache):
    cases = [("neither_shaft", {"options": {"mesh_coordinate": "sideways"}}),
             ("neither_shaft", {"options": {"no_such_option": 1}}),
             (str(DUFFING), {"options": {"time_scale": "gear"}}),
             (str(DUFFING), {"dimensional": True}),
             ("neither_shaft", {"dimensional": "yes"})]
    for model, kwargs in cases:
        with pytest.raises(OptionError) as expected:
            derive(model, **kwargs)
        with pytest.raises(OptionError) as got:
            load_system(model, **kwargs)
        assert str(got.value) == str(expected.value)
    with pytest.raises(UnknownModelError, match="neither a built-in model"):
        load_system("no_such_model")
    with pytest.raises(ParameterError, match="backend must be 'c' or 'python'"):
        load_system("neither_shaft", backend="fortran")


def test_the_key_follows_what_determines_the_code(cache, tmp_path):
    path = tmp_path / "pair.toml"
    text = (ROOT / "gearsym/models/builtin/neither_shaft.toml").read_text()
    path.write_text(text)
    base = open_model(path)[1].key
    assert open_model(path)[1].key == base
    assert open_model(path, options={"mesh_damping": "contact"})[1].key != base
    assert open_model(path, dimensional=True)[1].key != base
    path.write_text(text.replace("value = 0.1, symbol", "value = 0.2, symbol"))  # the stiffness term
    changed, info = open_model(path)
    assert info.key != base and info.derived and changed.params["ka"] == pytest.approx(0.2)
    path.write_text(text + "\n# a comment changes the bytes, so the key, not the model\n")
    assert open_model(path)[1].key != base


def test_the_generator_fingerprint_covers_the_templates(tmp_path, monkeypatch):
    import shutil

    from gearsym import paths

    copy = tmp_path / "templates"
    shutil.copytree(paths.templates_dir(), copy)
    mf.generator_fingerprint.cache_clear()
    original = mf.generator_fingerprint()
    monkeypatch.setattr(paths, "templates_dir", lambda: copy)
    mf.generator_fingerprint.cache_clear()
    try:
        assert mf.generator_fingerprint() == original
        (copy / "c" / "integrate.c").write_text((copy / "c" / "integrate.c").read_text() + "\n/* changed */\n")
        mf.generator_fingerprint.cache_clear()
        assert mf.generator_fingerprint() != original
    finally:
        monkeypatch.undo()
        mf.generator_fingerprint.cache_clear()


def test_installed_versions_are_read_as_importlib_metadata_reads_them(tmp_path, monkeypatch):
    """The fingerprint's sympy and jinja2 versions, read without importing importlib.metadata, are its answers."""
    from importlib import metadata

    info = tmp_path / "My_Pkg-1.2.3.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-pkg\nVersion: 1.2.3\n\nVersion: 9 (the body)\n")
    (tmp_path / "other.pkg-0.5.egg-info").write_text("Metadata-Version: 1.1\nName: other.pkg\nVERSION: 0.5rc1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("sympy", "jinja2", "numpy", "Jinja2", "my.pkg", "MY_PKG", "other-pkg"):
        assert mf.installed_version(name) == metadata.version(name), name
    assert mf.installed_version("my-pkg") == "1.2.3" and mf.installed_version("other_pkg") == "0.5rc1"
    with pytest.raises(metadata.PackageNotFoundError):
        metadata.version("no-such-distribution")
    assert mf.installed_version("no-such-distribution") == "absent"


def test_the_fingerprint_lists_the_files_rglob_lists(tmp_path):
    root = tmp_path / "pkg"
    for name in ("a/b.py", "a/__pycache__/c.py", "a-b/x.py", "a/z/deep.py", ".hidden.py", "d.txt", "e.py/f.py"):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(name)
    (root / "link").symlink_to(root / "a", target_is_directory=True)   # not followed
    (root / "file-link.py").symlink_to(root / "a" / "b.py")            # a file
    (root / "dangling.py").symlink_to(root / "nowhere.py")             # not a file
    for suffix in ("", ".py"):
        expected = [p.relative_to(root).as_posix() for p in sorted(root.rglob("*" + suffix))
                    if p.is_file() and "__pycache__" not in p.parts]
        assert mf._source_files(root, suffix=suffix) == expected and len(expected) >= 6


def test_the_platform_in_a_library_key_names_the_system_and_the_c_library():
    import platform

    from gearsym.compile.cache import platform_tag

    tag = platform_tag()
    assert tag.startswith(f"{platform.system()}-{platform.release()}-{platform.machine()}-")
    name, version = platform.libc_ver()   # read from the interpreter's binary
    if name == "glibc":
        assert tag.endswith(f"-glibc {version}")


@pytest.mark.parametrize("damage, says", [
    (lambda text: text[: len(text) // 2], "is not a readable manifest (truncated or altered)"),
    (lambda text: text.replace('"omega"', '"OMEGA"', 1), "does not match its recorded SHA-256"),
    (lambda text: "", "is not a readable manifest (truncated or altered)"),
    (lambda text: json.dumps({"sha256": mf._body_digest(json.loads(text)["manifest"] | {"schema": 99}),
                              "manifest": json.loads(text)["manifest"] | {"schema": 99}}), "has schema 99, not 1"),
])
def test_a_damaged_manifest_is_rebuilt(cache, capsys, damage, says):
    _, info = open_model("neither_shaft")
    path = cache / f"{info.key}{mf.SUFFIX}"
    path.write_text(damage(path.read_text()))
    capsys.readouterr()
    system, again = open_model("neither_shaft")
    err = capsys.readouterr().err
    assert again.derived and f"the cached manifest {path} {says}; rebuilding it" in err
    assert err.count("\n") == 1
    same_system(system, load_system(derive("neither_shaft")))
    assert mf.read_manifest(info.key) is not None


def test_a_manifest_filed_under_another_key_is_not_used(cache, capsys):
    _, info = open_model("neither_shaft")
    _, other = open_model("kahraman_sdof")
    (cache / f"{info.key}{mf.SUFFIX}").write_text((cache / f"{other.key}{mf.SUFFIX}").read_text())
    system, again = open_model("neither_shaft")
    assert again.derived and system.name == "neither_shaft"
    assert "holds the key" in capsys.readouterr().err


def test_a_hit_loads_no_symbolic_stack(cache):
    open_model("neither_shaft")
    open_model(DUFFING)
    code = ("import sys, gearsym\n"
            "from gearsym.engine.integrate import flow\n"
            "for m in ('neither_shaft', sys.argv[1]):\n"
            "    s = gearsym.load_system(m)\n"
            "    flow(s, [0.0] * s.n_state, 0.0, s.forcing_period, steps=64)\n"
            "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in ('sympy', 'jinja2') or "
            "m.startswith(('gearsym.derive', 'gearsym.codegen')))))")
    out = subprocess.run([sys.executable, "-c", code, str(DUFFING)], capture_output=True, text=True, check=True,
                         env=dict(os.environ, GEARSYM_CACHE_DIR=str(cache)), cwd=ROOT)
    assert out.stdout.strip() == "", out.stdout
    # and the check can fail: a miss does derive
    out = subprocess.run([sys.executable, "-c", code, str(DUFFING)], capture_output=True, text=True, check=True,
                         env=dict(os.environ, GEARSYM_CACHE_DIR=str(cache / "fresh")), cwd=ROOT)
    assert "sympy" in out.stdout.split()
