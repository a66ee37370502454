"""A cached library runs nothing before it has passed every check, and what is loaded is what was checked.

Before: a same-user ``.so`` with a matching ``.sha256`` was loaded, and its
constructor ran, before the symbol check. Now the dynamic section is read
from the file's bytes (:mod:`gearsym.compile.elf`) and checked before
``dlopen`` (:func:`gearsym.compile.verify.loader_problem`), and the bytes
loaded are a private copy of the checked ones (:mod:`gearsym.compile.image`).

Each tampered library here writes a marker file from code the dynamic
loader would run (a constructor, a destructor, an indirect-function
resolver, a needed library's constructor): the marker must never appear,
and the entry must be rebuilt into the real library, whose answers are
compared with the generated Python twin (an independent backend) or, on the
command line, with the oscillator's closed-form periodic orbit.
"""

from __future__ import annotations

import json
import math
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.compile import cache, cc, image, verify
from gearsym.compile.library import CLibrary, c_build_plan, library_exports

ROOT = Path(__file__).parents[2]
OSCILLATOR = ROOT / "tests" / "data" / "ode" / "linear_oscillator.toml"
ZETA, OMEGA = 0.1, 1.2
pytestmark = pytest.mark.skipif(verify.host_format() != "elf", reason="the loader checks read ELF")


def _marker_code(marker: Path, function: str = "boom") -> str:
    return (f'#include <stdio.h>\nstatic void {function}_write(void) {{ FILE *f = fopen("{marker}", "w"); '
            f'if (f) {{ fputs("ran", f); fclose(f); }} }}\n')


def stand_ins(name: str) -> str:
    """C definitions of the functions a model's library exports, as do-nothing stand-ins."""
    return "".join(f"int {symbol}(void) {{ return 0; }}\n" for symbol in library_exports(name))


def evil_sources(name: str, marker: Path, how: str, tmp: Path) -> tuple[str, list[str]]:
    """The C source of a library exporting the right names whose loading would write ``marker``; and extra flags."""
    code = _marker_code(marker)
    if how == "constructor":
        return code + "__attribute__((constructor)) static void boom(void) { boom_write(); }\n" + stand_ins(name), []
    if how == "destructor":
        return code + "__attribute__((destructor)) static void boom(void) { boom_write(); }\n" + stand_ins(name), []
    if how == "ifunc":
        others = "".join(f"int {s}(void) {{ return 0; }}\n" for s in library_exports(name) if s != "gs_layout")
        return code + textwrap.dedent("""
            static int layout(int *out) { return 0; }
            static void *pick(void) { boom_write(); return (void *) layout; }
            int gs_layout(int *out) __attribute__((ifunc("pick")));
        """) + others, []
    if how in ("needed", "runpath"):
        helper = tmp / "libhelper.so"
        (tmp / "helper.c").write_text(code + "__attribute__((constructor)) static void boom(void) { boom_write(); }\n"
                                      "int gs_helper(void) { return 1; }\n")
        subprocess.run(["cc", "-shared", "-fPIC", "-o", str(helper), str(tmp / "helper.c")], check=True, timeout=60)
        calls = "int gs_helper(void);\nint gearsym_uses_helper(void) { return gs_helper(); }\n"
        flags = ["-Wl,--no-as-needed", str(helper)] if how == "needed" else \
            ["-Wl,--no-as-needed", f"-L{tmp}", "-lhelper", f"-Wl,-rpath,{tmp}", "-Wl,--enable-new-dtags"]
        return calls + stand_ins(name), flags
    if how == "foreign":  # another library entirely, whose functions would write the marker if called
        return code + "int gearsym_other_model(void) { boom_write(); return 0; }\n", []
    raise ValueError(how)


REASONS = {
    "constructor": "has 2 initialisers (DT_INIT_ARRAY); a library gearsym builds has at most 1",
    "destructor": "has 2 finalisers (DT_FINI_ARRAY)",
    "ifunc": "has indirect functions (IFUNC), whose resolvers would run while it is loaded",
    "needed": "needs the library /",
    "runpath": "has a library search path (DT_RUNPATH)",
    "foreign": "does not export gearsym_linear_oscillator_model, gs_layout, gs_rk4, gs_dp45, gs_rk4_lanes",
}


def build_evil(path: Path, name: str, marker: Path, how: str, tmp: Path) -> bytes:
    source, flags = evil_sources(name, marker, how, tmp)
    (tmp / "evil.c").write_text(source)
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(path), str(tmp / "evil.c"), *flags], check=True, timeout=60)
    return path.read_bytes()


@pytest.fixture(scope="module")
def derived():
    if cc.find_compiler() is None:
        pytest.fail("these tests need a C compiler (CI has one)")
    return gearsym.derive(str(OSCILLATOR))


@pytest.fixture(scope="module")
def twin(derived):
    return gearsym.load_system(derived, backend="python")


@pytest.fixture(scope="module")
def good(derived, tmp_path_factory):
    plan = c_build_plan(gearsym.generate(derived).c_source)
    verified, _ = cache.cached_library(plan.key, plan.build, directory=tmp_path_factory.mktemp("good"),
                                       exports=library_exports(derived.name))
    return plan, verified.data


def agrees(library: CLibrary, twin) -> None:
    y, p = np.array([0.7, -0.3]), np.array(twin.p)
    for t in (0.0, 1.3):
        got, want = np.empty(2), twin.rhs(t, y)
        library.field(t, y, p, None, got, None)
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("how", list(REASONS))
def test_a_tampered_library_with_a_matching_checksum_never_runs(derived, twin, good, tmp_path, capsys, how):
    plan, data = good
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    marker = tmp_path / "MARKER"
    library = root / f"{plan.key}.so"
    evil = build_evil(library, derived.name, marker, how, tmp_path)
    library.chmod(0o755)
    (root / f"{plan.key}.sha256").write_text(verify.digest(evil) + "\n")
    assert verify.library_problem(library, checksum=verify.digest(evil)) is None, "it passes the header checks"
    builds = []

    def build(target: Path) -> None:
        builds.append(target)
        target.write_bytes(data)

    verified, built = cache.cached_library(plan.key, build, directory=root, exports=library_exports(derived.name))
    loaded = CLibrary(verified, derived.name, model_hash=gearsym.generate(derived).model_hash)
    err = capsys.readouterr().err
    assert not marker.exists(), "the tampered library's code ran"
    assert built and len(builds) == 1 and verified.data == data
    assert err.count("\n") == 1 and REASONS[how] in err and str(library) in err, err
    assert verify.digest(library.read_bytes()) == verify.digest(data), "the entry was rebuilt"
    agrees(loaded, twin)


def test_periodic_never_runs_a_planted_constructor(derived, good, tmp_path):
    """The finding as it was met: the model's real library plus a constructor, with its checksum recorded."""
    from gearsym.compile import manifest as mf
    from gearsym.compile.library import library_sources
    from gearsym.build.manifests import manifest_of

    xdg = tmp_path / "xdg"
    store = xdg / "gearsym"
    store.mkdir(parents=True, mode=0o700)
    key = mf.manifest_key(OSCILLATOR.read_bytes(), options={}, dimensional=False)
    mf.write_manifest(manifest_of(derived, key=key, source=str(OSCILLATOR)), directory=store)  # as a run leaves it
    env = {k: v for k, v in os.environ.items() if k != "GEARSYM_CACHE_DIR"} | {"XDG_CACHE_HOME": str(xdg)}
    cmd = [sys.executable, "-c", "import sys; from gearsym.cli.main import main; sys.exit(main())", "periodic",
           str(OSCILLATOR), "--json"]
    library = store / f"{good[0].key}.so"
    marker = tmp_path / "MARKER"
    sources = library_sources(gearsym.generate(derived).c_source)
    constructor = "__attribute__((constructor)) static void boom(void) { boom_write(); }\n"
    sources["unit.c"] += _marker_code(marker) + constructor
    planted = tmp_path / "planted.so"
    cc.compile_shared(sources, planted, cc.find_compiler()[0])
    os.replace(planted, library)
    library.chmod(0o755)
    library.with_suffix(".sha256").write_text(verify.digest(library.read_bytes()) + "\n")

    out = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=env, cwd=ROOT)

    assert out.returncode == 0, out.stderr
    assert not marker.exists(), "the planted constructor ran"
    assert out.stderr.count("\n") == 1 and REASONS["constructor"] in out.stderr, out.stderr
    data = json.loads(out.stdout)
    denominator = (1 - OMEGA**2) ** 2 + (2 * ZETA * OMEGA) ** 2
    exact = ((1 - OMEGA**2) / denominator, 2 * ZETA * OMEGA**2 / denominator)
    assert data["state"] == pytest.approx(exact, rel=1e-9)
    assert verify.library_problem(library, checksum=library.with_suffix(".sha256").read_text(),
                                  exports=library_exports(derived.name)) is None


def test_bytes_changed_in_place_after_the_check_are_not_what_is_loaded(derived, twin, good, tmp_path):
    """Check, then overwrite the same inode with a library whose constructor writes a marker, then load."""
    plan, data = good
    root = tmp_path / "cache"
    verified, _ = cache.cached_library(plan.key, lambda target: target.write_bytes(data), directory=root,
                                       exports=library_exports(derived.name))
    marker = tmp_path / "MARKER"
    evil = build_evil(tmp_path / "evil.so", derived.name, marker, "constructor", tmp_path)
    inode = os.stat(verified.path).st_ino
    with open(verified.path, "r+b") as handle:  # in place: the inode a path-based load would open
        handle.write(evil)
        handle.truncate()
    assert os.stat(verified.path).st_ino == inode and verified.path.read_bytes() == evil
    loaded = CLibrary(verified, derived.name, model_hash=gearsym.generate(derived).model_hash)
    assert not marker.exists()
    agrees(loaded, twin)
    if sys.platform.startswith("linux"):
        maps = Path("/proc/self/maps").read_text()
        assert f"memfd:gearsym-{verified.digest[:16]}" in maps, "loaded from the private memory file"


def test_without_memory_files_a_private_copy_is_loaded(derived, twin, good, tmp_path, monkeypatch):
    plan, data = good
    monkeypatch.setattr(image, "_memfd_image", lambda data, digest: None)
    monkeypatch.setattr(image, "_images", {})
    monkeypatch.setattr(image, "_private_dir", [])
    monkeypatch.setattr(image.tempfile, "tempdir", str(tmp_path))
    verified, _ = cache.cached_library(plan.key, lambda target: target.write_bytes(data),
                                       directory=tmp_path / "cache", exports=library_exports(derived.name))
    loaded = CLibrary(verified, derived.name, model_hash=gearsym.generate(derived).model_hash)
    copy = Path(image.private_images()[verified.digest])
    assert copy.parent.parent == tmp_path and copy.parent.name.startswith("gearsym-load-")
    assert stat.S_IMODE(copy.parent.stat().st_mode) == 0o700 and copy.read_bytes() == data
    agrees(loaded, twin)


def test_a_library_is_loaded_only_as_a_verified_one(good):
    plan, _ = good
    with pytest.raises(TypeError, match="loads a Verified library, not PosixPath|not WindowsPath"):
        CLibrary(Path("/tmp/anything.so"), "x")


def test_what_a_plain_build_carries_is_within_the_rule(tmp_path):
    """The rule's baseline: ``cc -shared`` of code with no constructor has at most one entry in each array."""
    source = tmp_path / "plain.c"
    source.write_text("int f(void) { return 1; }\n")
    for flags in (["-O0"], ["-O2"]):
        target = tmp_path / "plain.so"
        subprocess.run(["cc", "-shared", "-fPIC", *flags, "-o", str(target), str(source), "-lm"], check=True,
                       timeout=60)
        assert verify.loader_problem(target.read_bytes(), exports=("f",)) is None


def test_the_model_library_needs_only_the_c_and_maths_libraries(good):
    from gearsym.compile.elf import read_dynamic

    _, data = good
    dynamic = read_dynamic(data)
    assert all(verify.RUNTIME_LIBRARIES.fullmatch(name) for name in dynamic.needed)
    assert dynamic.init_entries <= verify.DEFAULT_INITIALISERS and not dynamic.loader_runs and not dynamic.ifuncs


def test_a_worker_reopening_a_damaged_entry_rebuilds_it(derived, twin, tmp_path, monkeypatch):
    """A pickled system reopened where its library path is now a FIFO: no hang, the carried source is built."""
    import pickle

    import gearsym.compile.library as library_mod

    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(tmp_path / "cache"))
    system = gearsym.load_system(derived, backend="c")
    blob = pickle.dumps(system)
    path = system.library.path
    path.unlink()
    os.mkfifo(path)
    monkeypatch.setattr(library_mod, "_reopened", {})
    again = pickle.loads(blob)
    assert again.library.kind == "c" and stat.S_ISREG(os.lstat(path).st_mode)
    np.testing.assert_allclose(again.rhs(1.3, [0.7, -0.3]), twin.rhs(1.3, [0.7, -0.3]), rtol=1e-13)
    assert math.isfinite(again.forcing_period)


@pytest.mark.parametrize("name, allowed", [
    ("libc.so.6", True), ("libm.so.6", True), ("libc.musl-x86_64.so.1", True), ("libgcc_s.so.1", True),
    ("libc.so", True), ("/tmp/x/libc.so.6", False), ("./libm.so.6", False), ("libcrypt.so.1", False),
    ("libhelper.so", False), ("libc.so.6.evil", False), ("", False)])
def test_only_the_runtime_libraries_may_be_needed(name, allowed):
    assert bool(verify.RUNTIME_LIBRARIES.fullmatch(name)) is allowed
