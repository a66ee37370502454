"""Damaged cache entries: a pipe, a directory, a socket, a link or a huge sparse file at any path the cache uses.

Before: a FIFO at ``<key>.so``, ``<key>.sha256`` or ``<key>.manifest.json``
hung ``gearsym periodic`` without a word, a 4 GiB sparse library was read
whole (4.2 GB resident) before being called implausibly large, and a
directory at any of these paths failed every run with exit 2. Now each is
refused before a byte is read, moved aside under a quarantine name with one
line on stderr, and rebuilt; the next run is a silent hit.

The in-process matrix drives the cache itself (a "build" that writes the
bytes of a library the real compiler made once for the module, so it costs
no compiler run); the command-line tests run ``gearsym periodic`` on the
linear oscillator, whose periodic orbit is known in closed form, and compare
with a run on a fresh cache. Everything that could block runs under an
alarm or a subprocess timeout.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import gearsym
from gearsym.compile import cache, entries, manifest as mf, verify
from gearsym.compile.cc import find_compiler
from gearsym.compile.library import c_build_plan, library_exports
from gearsym.build.manifests import manifest_of

ROOT = Path(__file__).parents[2]
OSCILLATOR = ROOT / "tests" / "data" / "ode" / "linear_oscillator.toml"
ZETA, OMEGA = 0.1, 1.2  # the file's parameters
KINDS = ["fifo", "directory", "symlink", "socket", "sparse"]
ALL_KINDS = [*KINDS, "device"]  # a character device needs root to make (CI runs as root)
HUGE = 5 << 30  # a sparse file of 5 GiB: no disk, but far over every limit
pytestmark = pytest.mark.skipif(os.name != "posix", reason="FIFOs, sockets and sparse files are POSIX")


@pytest.fixture(autouse=True)
def alarm():
    """Fail, rather than hang, if anything blocks (a FIFO opened for reading waits for a writer)."""
    def expired(signum, frame):
        raise TimeoutError("the cache blocked on a damaged entry")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(600)   # a hang guard, not a time limit: each test runs gearsym twice, slow on a loaded machine
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def plant(path: Path, kind: str, *, decoy: Path) -> None:
    """Put a ``kind`` of damage at ``path`` (which must not exist); ``decoy`` is a sound file a link points to."""
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "directory":
        path.mkdir()
        (path / "inside").write_text("a user's file\n")
    elif kind == "symlink":
        path.symlink_to(decoy)
    elif kind == "socket":  # bound at a short path (AF_UNIX paths are short), then renamed into place
        short = Path(tempfile.mkdtemp(prefix="gs-"))
        with socket.socket(socket.AF_UNIX) as server:
            server.bind(str(short / "s"))
        os.rename(short / "s", path)  # the socket file stays
        short.rmdir()
    elif kind == "sparse":
        with open(path, "wb") as handle:
            handle.truncate(HUGE)
    elif kind == "device":  # /dev/zero's numbers: reading it never ends
        try:
            os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 5))
        except PermissionError:
            pytest.skip("making a device node needs root")
    else:
        raise ValueError(kind)


def kind_at(path: Path) -> str:
    mode = os.lstat(path).st_mode
    return {stat.S_IFIFO: "fifo", stat.S_IFDIR: "directory", stat.S_IFLNK: "symlink", stat.S_IFSOCK: "socket",
            stat.S_IFREG: "sparse", stat.S_IFCHR: "device"}[stat.S_IFMT(mode)]


def quarantined(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if entries.QUARANTINED.fullmatch(p.name))


# --- the cache itself, every path and every kind ---------------------------------------------------------------

@pytest.fixture(scope="module")
def derived():
    return gearsym.derive(str(OSCILLATOR))


@pytest.fixture(scope="module")
def good_library(derived, tmp_path_factory):
    """The bytes of the oscillator's library as the real compiler builds it, with its key and exports."""
    if find_compiler() is None:
        pytest.fail("these tests need a C compiler (CI has one)")
    plan = c_build_plan(gearsym.generate(derived).c_source)
    verified, built = cache.cached_library(plan.key, plan.build, builder=plan.builder,
                                           directory=tmp_path_factory.mktemp("built"),
                                           exports=library_exports(derived.name))
    assert built
    return plan.key, verified.data, library_exports(derived.name)


@pytest.fixture
def store(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(root))
    root.mkdir(mode=0o700)
    return root


def _library(root, good_library, builds):
    key, data, exports = good_library

    def build(target: Path) -> None:
        builds.append(target)
        target.write_bytes(data)

    return cache.cached_library(key, build, directory=root, exports=exports)


LIBRARY_PATHS = {"library": "{key}.so", "checksum": "{key}.sha256", "lock": "{key}.lock"}


@pytest.mark.parametrize("kind", ALL_KINDS)
@pytest.mark.parametrize("part", list(LIBRARY_PATHS))
def test_a_damaged_library_entry_is_moved_aside_and_rebuilt(store, good_library, capsys, part, kind):
    key, data, _ = good_library
    builds: list[Path] = []
    _library(store, good_library, builds)
    assert len(builds) == 1
    capsys.readouterr()
    path = store / LIBRARY_PATHS[part].format(key=key)
    decoy = store.parent / "decoy"
    shutil.copyfile(path if path.exists() else store / f"{key}.so", decoy)  # a sound copy: a link is refused anyway
    path.unlink()
    if part == "lock":
        (store / f"{key}.so").unlink()  # the lock is taken only to build
    plant(path, kind, decoy=decoy)

    verified, built = _library(store, good_library, builds)

    err = capsys.readouterr().err
    assert built and len(builds) == 2
    assert verified.data == data and verified.digest == verify.digest(data)
    assert err.count("\n") == 1 and str(path.name) in err and f"aside as .{key}.quarantined-" in err, err
    assert (stat.S_ISREG(os.lstat(path).st_mode) or part == "lock" and not path.exists())
    assert verify.library_problem(store / f"{key}.so", checksum=(store / f"{key}.sha256").read_text(),
                                  exports=good_library[2]) is None
    moved = quarantined(store)
    assert len(moved) == 1 and kind_at(moved[0]) == kind, "the damaged entry is kept aside, as it was"

    again, built = _library(store, good_library, builds)  # the next run: a silent hit
    assert not built and len(builds) == 2 and again.data == data and capsys.readouterr().err == ""

    assert cache.clean_stale_files(store) == [] and os.path.lexists(moved[0]), "kept for an hour"
    assert cache.clean_stale_files(store, max_age=-1) == moved and not os.path.lexists(moved[0])
    assert not (store.parent / "decoy").is_symlink() and (store.parent / "decoy").exists(), "a link's target is kept"


@pytest.fixture(scope="module")
def good_manifest(derived):
    key = "0123456789abcdef0123456789abcdef"
    return manifest_of(derived, key=key, source=str(OSCILLATOR))


MANIFEST_PATHS = {"manifest": "{key}.manifest.json", "lock": "{key}.manifest.lock"}


@pytest.mark.parametrize("kind", ALL_KINDS)
@pytest.mark.parametrize("part", list(MANIFEST_PATHS))
def test_a_damaged_manifest_entry_is_moved_aside_and_rebuilt(store, good_manifest, capsys, part, kind):
    key = good_manifest.key
    made = []

    def make():
        made.append(1)
        return good_manifest

    mf.cached_manifest(key, make, directory=store)
    path = store / MANIFEST_PATHS[part].format(key=key)
    decoy = store.parent / "decoy"
    shutil.copyfile(store / f"{key}.manifest.json", decoy)
    (store / f"{key}.manifest.json").unlink()
    if part == "lock":
        path.unlink()
    plant(path, kind, decoy=decoy)
    capsys.readouterr()

    found, derived_again = mf.cached_manifest(key, make, directory=store)

    err = capsys.readouterr().err
    assert derived_again and len(made) == 2 and found == good_manifest
    assert err.count("\n") == 1 and path.name in err and f"aside as .{key}.quarantined-" in err, err
    assert mf.read_manifest(key, directory=store) == good_manifest
    moved = quarantined(store)
    assert len(moved) == 1 and kind_at(moved[0]) == kind
    again, derived_again = mf.cached_manifest(key, make, directory=store)
    assert not derived_again and again == good_manifest and capsys.readouterr().err == ""


def test_a_file_that_grows_while_it_is_read_is_refused(tmp_path, monkeypatch):
    target = tmp_path / "entry"
    target.write_bytes(b"x" * 100)
    real_read = os.read

    def growing(fd, n):
        with open(target, "ab") as handle:
            handle.write(b"y" * 50)
        return real_read(fd, n)

    monkeypatch.setattr(entries.os, "read", growing)
    with pytest.raises(entries.BadEntry, match="grew while it was read"):
        entries.read_entry(target, limit=1000)


@pytest.mark.parametrize("reader", ["library", "checksum", "manifest"])
def test_the_size_limit_is_checked_before_a_single_byte_is_read(tmp_path, monkeypatch, reader):
    huge = tmp_path / "huge"
    with open(huge, "wb") as handle:
        handle.truncate(HUGE)
    reads = []
    monkeypatch.setattr(entries.os, "read", lambda fd, n: reads.append(n) or b"")
    limit = {"library": verify.MAX_SIZE, "checksum": verify.CHECKSUM_LIMIT, "manifest": mf.MANIFEST_LIMIT}[reader]
    with pytest.raises(entries.BadEntry, match=f"is implausibly large \\({HUGE} bytes, more than the limit of {limit}"):
        entries.read_entry(huge, limit=limit)
    assert reads == [], "nothing was read"


def test_limits_are_stated_and_sane():
    assert verify.MAX_SIZE == 256 << 20 and verify.CHECKSUM_LIMIT == 4096 and mf.MANIFEST_LIMIT == 64 << 20
    assert entries.CHUNK == 1 << 20


def test_an_entry_that_cannot_be_moved_aside_is_one_clear_error(store, good_library, monkeypatch):
    key, _, _ = good_library
    (store / f"{key}.so").mkdir()

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(entries.os, "rename", refuse)
    with pytest.raises(gearsym.errors.CompileError,
                       match=rf"{key}\.so is a directory, not a regular file, and .*{key}\.so cannot be moved aside "
                             r"\(Permission denied\); remove it by hand"):
        _library(store, good_library, [])


# --- the command line: the orbit is right, one line is said, the next run heals ----------------------------------

def _env(xdg: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "GEARSYM_CACHE_DIR"}   # $CC: the suite's compiler
    return env | {"XDG_CACHE_HOME": str(xdg), "COLUMNS": "400"}


def run_periodic(xdg: Path, *, rusage: bool = False):
    """``gearsym periodic`` on the oscillator; with ``rusage``, also the command's peak resident size in bytes."""
    cmd = [sys.executable, "-c", "import sys; from gearsym.cli.main import main; sys.exit(main())", "periodic",
           str(OSCILLATOR), "--json"]
    if rusage:
        cmd = [sys.executable, "-c", "import resource, subprocess, sys; p = subprocess.run(sys.argv[1:]); "
               "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); sys.exit(p.returncode)",
               *cmd]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=_env(xdg), cwd=ROOT)
    return out


def orbit(out) -> tuple[float, ...]:
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    return (*data["state"], data["period"])


@pytest.fixture(scope="module")
def fresh_run(tmp_path_factory):
    """A run on an empty cache: the reference orbit, and the cache it leaves behind."""
    xdg = tmp_path_factory.mktemp("xdg")
    found = orbit(run_periodic(xdg))
    denominator = (1 - OMEGA**2) ** 2 + (2 * ZETA * OMEGA) ** 2  # the forced response, in closed form
    exact = ((1 - OMEGA**2) / denominator, 2 * ZETA * OMEGA**2 / denominator, 2 * math.pi / OMEGA)
    assert found == pytest.approx(exact, rel=1e-9)
    return found, xdg / "gearsym"


def _damaged_copy(fresh_run, tmp_path, parts, kind):
    """A copy of the fresh run's cache with ``kind`` planted at each of ``parts``; and the paths planted."""
    xdg = tmp_path / "xdg"
    root = xdg / "gearsym"
    shutil.copytree(fresh_run[1], root, symlinks=True)
    key = next(root.glob("*.so")).stem
    mkey = next(root.glob("*.manifest.json")).name[: -len(".manifest.json")]
    names = {"library": f"{key}.so", "checksum": f"{key}.sha256", "manifest": f"{mkey}.manifest.json",
             "lock": f"{key}.lock", "manifest lock": f"{mkey}.manifest.lock"}
    decoy = tmp_path / "decoy"
    shutil.copyfile(root / f"{key}.so", decoy)
    if "lock" in parts and "library" not in parts:
        (root / names["library"]).unlink()  # a lock is taken only to build
    if "manifest lock" in parts and "manifest" not in parts:
        (root / names["manifest"]).unlink()
    paths = []
    for part in parts:
        path = root / names[part]
        if path.exists():
            path.unlink()
        plant(path, kind, decoy=decoy)
        paths.append(path)
    return xdg, paths


def _heals(fresh_run, tmp_path, parts, kind):
    xdg, paths = _damaged_copy(fresh_run, tmp_path, parts, kind)
    first = run_periodic(xdg)
    assert orbit(first) == fresh_run[0], "the same orbit as on a fresh cache"
    lines = first.stderr.splitlines()
    expected = (("library" in parts or "checksum" in parts) + ("manifest" in parts)  # one line per entry
                + sum(part.endswith("lock") for part in parts))  # and per lock file
    assert len(lines) == expected and "Traceback" not in first.stderr, first.stderr
    for path in paths:  # each damaged path is named, with where it was moved
        assert any(path.name in line and "aside as ." in line for line in lines), (path.name, first.stderr)
    second = run_periodic(xdg)
    assert orbit(second) == fresh_run[0] and second.stderr == "", "the next run is a silent hit"


PARTS = ("library", "checksum", "manifest", "lock", "manifest lock")
FAST = [(("library", "checksum", "manifest"), "fifo"), (PARTS, "directory")]
REST = [((part,), kind) for part in PARTS for kind in KINDS]


@pytest.mark.parametrize("parts, kind", FAST, ids=["fifo-at-each-entry", "directory-at-every-path"])
def test_periodic_heals_a_damaged_cache(fresh_run, tmp_path, parts, kind):
    """The findings as they were met: a FIFO hung the command; a directory failed every run with exit 2."""
    _heals(fresh_run, tmp_path, parts, kind)


@pytest.mark.slow
@pytest.mark.parametrize("parts, kind", REST, ids=[f"{p[0]}-{k}" for p, k in REST])
def test_periodic_heals_every_damage_at_every_path(fresh_run, tmp_path, parts, kind):
    _heals(fresh_run, tmp_path, parts, kind)


def test_a_huge_sparse_library_is_neither_read_nor_held_in_memory(fresh_run, tmp_path):
    """Before: 4.2 GB resident and 34 s for a 4 GiB sparse library. Now the size is refused from ``fstat``."""
    xdg, _ = _damaged_copy(fresh_run, tmp_path, ("library",), "sparse")
    out = run_periodic(xdg, rusage=True)
    *said, peak_kib = out.stderr.splitlines()
    assert orbit(out) == fresh_run[0]
    assert len(said) == 1 and f"is implausibly large ({HUGE} bytes" in said[0]
    assert int(peak_kib) * 1024 < 1 << 30, f"the command peaked at {int(peak_kib) // 1024} MiB"
