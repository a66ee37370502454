"""The on-disk cache of compiled libraries, and how it heals.

Location: ``$GEARSYM_CACHE_DIR``, else the platform's user cache directory
(``platformdirs``: ``$XDG_CACHE_HOME/gearsym`` or ``~/.cache/gearsym`` on
Linux). A directory that cannot be used (read-only, a file in the way, a
parent that cannot be created) is replaced by a private temporary one, with
one warning naming both.

A library is stored under a key that hashes the source, the compiler and its
version, the flags, the platform, the ABI version and the gearsym version,
with its SHA-256 beside it. Every cache file is read safely
(:mod:`gearsym.compile.entries`: a regular file within a size limit, checked
before a byte is read) and a library is checked before it is handed out
(:func:`gearsym.compile.verify.inspect_library`: size, checksum, format
header, what the loader would run); what is handed out is the checked bytes
themselves, which are all that is ever loaded. An entry that fails is
rebuilt with one line on stderr saying why; one that is not a regular file,
or too large, is first moved aside. A build's output is checked the same way
before it is cached, so a compiler that "succeeds" without writing a sound
library is a :class:`~gearsym.errors.CompileError` and leaves nothing behind.

Builds run under a per-key ``filelock`` (portable, no ``fcntl``), write to a
temporary file in the cache directory and are renamed into place, so parallel
workers never see half a library. Waiting on a lock for more than a second
says so; waiting longer than the lock timeout (``$GEARSYM_LOCK_TIMEOUT``
seconds, default 600) is a ``CompileError``. Temporary files left by a
process killed mid-build, and entries moved aside, are removed once they are
an hour old. Nothing ever changes the working directory.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import re
import stat
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from gearsym._version import __version__
from gearsym.abi import ABI_VERSION
from gearsym.compile.entries import QUARANTINED, BadEntry, heal, lock_path, read_entry, remove_quarantined, say
from gearsym.compile.verify import MAX_SIZE, Verified, bytes_problem, digest, inspect_library, \
    trust_problem
from gearsym.errors import CompileError, SettingsError

DEFAULT_LOCK_TIMEOUT = 600.0
"""Seconds to wait for another process's build before giving up."""
WAIT_NOTICE = 1.0
"""Seconds of waiting on a lock before saying so."""
STALE_AGE = 3600.0
"""Seconds after which an orphaned temporary file, or an entry moved aside, may be removed."""

_KEY = re.compile(r"[0-9A-Za-z_-]+")
_TEMPORARY = re.compile(r"\.(?P<key>[0-9A-Za-z_-]+)\..+\.(so|sha256|json)")

_resolved: dict[Path, Path] = {}
_swept: set[Path] = set()


def cache_dir() -> Path:
    """The configured cache directory: ``$GEARSYM_CACHE_DIR``, else the user cache directory.

    The user cache directory comes from ``platformdirs`` (on Linux it honours
    ``$XDG_CACHE_HOME``). Whether it is usable is :func:`usable_cache_dir`'s concern.
    """
    env = os.environ.get("GEARSYM_CACHE_DIR")
    if env:
        return Path(env).expanduser().absolute()
    import platformdirs   # here: with GEARSYM_CACHE_DIR set it is not needed

    return Path(platformdirs.user_cache_dir("gearsym", appauthor=False))


def directory_problem(directory: Path) -> str | None:
    """Why ``directory`` cannot hold the cache (creating it if needed), or ``None``.

    Besides being a writable directory, it must be this user's alone
    (:func:`~gearsym.compile.verify.trust_problem`): another user who can write
    there could plant a library that runs code when it is loaded.
    """
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    except FileExistsError:
        return "is not a directory (a file is in the way)"
    except OSError as exc:
        return f"cannot be created ({exc.strerror or exc})"
    trust = trust_problem(directory)
    if trust:
        return trust
    try:
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return f"is not writable ({exc.strerror or exc})"
    return None


def _private(directory: Path) -> bool:
    """Whether ``directory`` is (or now is) a directory only this user can write to."""
    try:
        directory.mkdir(mode=0o700, exist_ok=True)
        info = os.lstat(directory)
    except OSError:
        return False
    if not stat.S_ISDIR(info.st_mode):  # lstat: a symlink is refused too
        return False
    if hasattr(os, "getuid") and (info.st_uid != os.getuid() or info.st_mode & 0o022):
        return False
    return directory_problem(directory) is None


def _fallback_dir() -> Path:
    """A temporary cache directory private to this user (reused across runs when it is safe)."""
    tag = str(os.getuid()) if hasattr(os, "getuid") else re.sub(r"\W", "_", os.environ.get("USERNAME", "user"))
    candidate = Path(tempfile.gettempdir()) / f"gearsym-cache-{tag}"
    if _private(candidate):
        return candidate
    return Path(tempfile.mkdtemp(prefix="gearsym-cache-"))


def usable_cache_dir(directory: Path | None = None) -> Path:
    """``directory`` (default :func:`cache_dir`) if it can hold the cache, else a temporary one.

    The fallback is announced once per process with one line on stderr that
    names both directories.
    """
    wanted = Path(directory) if directory is not None else cache_dir()
    if wanted in _resolved:
        return _resolved[wanted]
    problem = directory_problem(wanted)
    if problem is None:
        chosen = wanted
    else:
        try:
            chosen = _fallback_dir()
        except OSError as exc:
            raise CompileError(f"the cache directory {wanted} {problem}, and no temporary directory can be made "
                               f"({exc.strerror or exc}); set GEARSYM_CACHE_DIR to a writable directory") from None
        say(f"the cache directory {wanted} {problem}; using {chosen} instead "
            "(set GEARSYM_CACHE_DIR to choose another)")
    _resolved[wanted] = chosen
    return chosen


def resolve_lock_timeout(value: float | None = None) -> float:
    """The lock timeout in seconds: ``value``, else ``$GEARSYM_LOCK_TIMEOUT``, else 600."""
    source, raw = ("lock_timeout", value) if value is not None else \
        ("GEARSYM_LOCK_TIMEOUT", os.environ.get("GEARSYM_LOCK_TIMEOUT") or None)
    if raw is None:
        return DEFAULT_LOCK_TIMEOUT
    try:
        seconds = float(raw)
    except (TypeError, ValueError):
        seconds = math.nan
    if not (math.isfinite(seconds) and seconds > 0):
        raise SettingsError(f"{source} must be a positive number of seconds, not {raw!r}")
    return seconds


def platform_tag() -> str:
    """The platform as a cache key holds it: the system, its release, the machine and the C library.

    ``platform.platform()`` says as much, but runs ``uname -p`` in a subprocess and reads the interpreter's
    binary for the C library's version, some 10 ms of every command's start; ``confstr`` asks the C library.
    """
    try:
        libc = os.confstr("CS_GNU_LIBC_VERSION") or ""
    except (AttributeError, ValueError, OSError):   # not glibc (macOS, musl, Windows)
        libc = ""
    return "-".join([platform.system(), platform.release(), platform.machine(), libc])


def cache_key(source: str, compiler: str, compiler_version: str, flags: list[str]) -> str:
    """The 32-hex-digit cache key of a build."""
    parts = [source, compiler, compiler_version, " ".join(flags), platform_tag(), platform.machine(),
             __version__, str(ABI_VERSION)]
    return digest("\0".join(parts).encode())[:32]


@contextlib.contextmanager
def _locked(path: Path, timeout: float) -> Iterator[None]:
    import filelock   # here, not at the top: a cache hit takes no lock, and importing filelock costs 20 ms

    lock = filelock.FileLock(str(path))
    try:
        try:
            lock.acquire(timeout=min(WAIT_NOTICE, timeout))
        except filelock.Timeout:
            if timeout <= WAIT_NOTICE:
                raise
            say(f"waiting for the lock {path} (another process is building the same library)")
            lock.acquire(timeout=timeout - WAIT_NOTICE)
    except filelock.Timeout:
        raise CompileError(f"gave up after {timeout:g} s waiting for the lock {path}, held by another process "
                           "building the same library (set GEARSYM_LOCK_TIMEOUT to wait longer)") from None
    except OSError as exc:
        raise CompileError(f"cannot take the lock {path} ({exc.strerror or exc})") from None
    try:
        yield
    finally:
        lock.release()


def _remove(paths: list[Path]) -> list[Path]:
    removed = []
    for path in paths:
        with contextlib.suppress(OSError):
            path.unlink()
            removed.append(path)
    return removed


def clean_stale_files(root: Path, *, max_age: float = STALE_AGE, held: str | None = None) -> list[Path]:
    """Remove temporary build files older than ``max_age`` seconds; return those removed.

    These (``.<key>.*.so``, ``.<key>.*.sha256``, ``.<key>.*.json``) are left by a process killed
    during a build. A key's files are removed only while this process holds
    that key's lock (``held``, or taken here without waiting), so a build in
    progress elsewhere is never disturbed. Entries moved aside
    (:func:`~gearsym.compile.entries.move_aside`) are removed too, once
    ``max_age`` has passed since they were moved.
    """
    now = time.time()
    stale: dict[str, list[Path]] = {}
    try:
        entries = [e for e in os.scandir(root) if e.name.startswith(".")]  # both kinds of name begin with "."
    except OSError:
        return []
    for entry in entries:
        match = None if QUARANTINED.fullmatch(entry.name) else _TEMPORARY.fullmatch(entry.name)
        if not match:
            continue
        with contextlib.suppress(OSError):
            if now - entry.stat(follow_symlinks=False).st_mtime > max_age:
                stale.setdefault(match["key"], []).append(Path(entry.path))
    removed = remove_quarantined(root, max_age=max_age, entries=entries)
    if not stale:
        return removed
    import filelock

    for key, paths in stale.items():
        if key == held:
            removed += _remove(paths)
            continue
        lock = filelock.FileLock(str(root / f"{key}.lock"))
        try:
            lock.acquire(timeout=0)
        except (filelock.Timeout, OSError):
            continue  # a live process is building this key
        try:
            removed += _remove(paths)
        finally:
            lock.release()
    return removed


def _build(key: str, root: Path, build: Callable[[Path], None], builder: str,
           exports: tuple[str, ...]) -> Verified:
    """Build ``key`` into a private temporary file, check it, and rename it into place with its checksum.

    Returns the checked bytes as read from the temporary file, before any
    other process could see it: those are what this process loads.
    """
    library, checksum = root / f"{key}.so", root / f"{key}.sha256"
    temporaries: list[Path] = []
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".so", dir=root)
        os.close(fd)
        temporaries.append(Path(tmp))
        build(Path(tmp))
        with contextlib.suppress(OSError):  # this user's alone, whatever the umask (see trust_problem)
            os.chmod(tmp, 0o755)
        try:
            data = read_entry(Path(tmp), limit=MAX_SIZE)
        except FileNotFoundError:
            data, problem = b"", "is missing"
        except BadEntry as bad:
            data, problem = b"", bad.reason
        else:
            problem = bytes_problem(data, exports=exports)
        if problem is not None:
            raise CompileError(f"{builder} reported success, but its output {problem}; nothing was cached")
        fd, tmp_sum = tempfile.mkstemp(prefix=f".{key}.", suffix=".sha256", dir=root)
        temporaries.append(Path(tmp_sum))
        with os.fdopen(fd, "w", encoding="ascii") as handle:
            handle.write(digest(data) + "\n")
        os.replace(tmp, library)
        os.replace(tmp_sum, checksum)
    except OSError as exc:
        raise CompileError(f"cannot write the library into the cache directory {root} "
                           f"({exc.strerror or exc})") from None
    finally:
        _remove([p for p in temporaries if p.exists()])
    return Verified(library, data, digest(data))


def cached_library(
    key: str,
    build: Callable[[Path], None],
    *,
    directory: Path | None = None,
    lock_timeout: float | None = None,
    builder: str = "the build",
    reject: str | None = None,
    exports: tuple[str, ...] = (),
) -> tuple[Verified, bool]:
    """Return a verified library for ``key``, building it if needed.

    Parameters
    ----------
    key : str
        The cache key (letters, digits, ``_`` and ``-``), see :func:`cache_key`.
    build : callable
        ``build(target)`` must write a complete library at ``target``.
    directory : Path, optional
        The cache directory; default :func:`cache_dir` (or its fallback).
    lock_timeout : float, optional
        Seconds to wait for another process's build; default :func:`resolve_lock_timeout`.
    builder : str
        Names the builder in error messages ("the C compiler /usr/bin/cc").
    reject : str, optional
        The SHA-256 of a library found bad after loading: an entry with these
        bytes is rebuilt (unless another process has already replaced it).
    exports : tuple of str
        The functions the library must export (checked before it is loaded,
        :func:`~gearsym.compile.verify.loader_problem`).

    Returns
    -------
    (Verified, bool)
        The library (its path, and the checked bytes to load) and whether ``build`` ran.

    Raises
    ------
    CompileError
        The build failed or wrote no sound library, the lock timed out, the
        cache cannot be written, or a damaged entry cannot be moved aside.
    """
    if not _KEY.fullmatch(key):
        raise ValueError(f"a cache key is letters, digits, '_' and '-', not {key!r}")
    timeout = resolve_lock_timeout(lock_timeout)
    root = usable_cache_dir(directory)
    library, checksum = root / f"{key}.so", root / f"{key}.sha256"
    if root not in _swept:
        _swept.add(root)
        clean_stale_files(root)
    found = inspect_library(library, checksum, exports=exports)
    if found.verified is not None and (reject is None or found.found != reject):
        return found.verified, False
    try:
        root.mkdir(parents=True, exist_ok=True)  # it may have been removed since it was checked
    except OSError as exc:
        raise CompileError(f"the cache directory {root} cannot be created ({exc.strerror or exc})") from None
    with _locked(lock_path(root, f"{key}.lock", key), timeout):
        found = inspect_library(library, checksum, exports=exports)  # another process may have built it meanwhile
        if found.verified is not None and (reject is None or found.found != reject):
            return found.verified, False
        if found.verified is None and (found.problem != "is missing" or found.damaged):
            heal("cached library", library, found.problem or "", found.damaged, key)
        clean_stale_files(root, held=key)
        return _build(key, root, build, builder, exports), True
