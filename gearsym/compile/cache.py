"""The on-disk cache of compiled libraries.

A library is stored under a key that hashes the source, the compiler and its
version, the flags, the platform and the gearsym version. Builds write to a
temporary file in the cache directory and are renamed into place, under an
exclusive lock, so parallel workers never see half a library. Beside each
library sits its SHA-256; a library whose bytes do not match (truncated,
corrupted) is rebuilt. Nothing ever changes the working directory.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import platform
import tempfile
from collections.abc import Callable
from pathlib import Path

from gearsym._version import __version__


def cache_dir() -> Path:
    """``$GEARSYM_CACHE_DIR``, else ``$XDG_CACHE_HOME/gearsym``, else ``~/.cache/gearsym``."""
    env = os.environ.get("GEARSYM_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gearsym"


def cache_key(source: str, compiler: str, compiler_version: str, flags: list[str]) -> str:
    parts = [source, compiler, compiler_version, " ".join(flags), platform.platform(), platform.machine(), __version__]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:32]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@contextlib.contextmanager
def _locked(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def cached_library(key: str, build: Callable[[Path], None], *, directory: Path | None = None) -> tuple[Path, bool]:
    """Return the path of the library for ``key``, building it if needed.

    ``build(target)`` must write a complete library at ``target``. Returns
    ``(path, built)`` where ``built`` says whether the compiler ran.
    """
    root = directory or cache_dir()
    library = root / f"{key}.so"
    checksum = root / f"{key}.sha256"

    def valid() -> bool:
        return library.is_file() and checksum.is_file() and checksum.read_text().strip() == _digest(library)

    if valid():
        return library, False
    with _locked(root / f"{key}.lock"):
        if valid():  # another process built it while we waited
            return library, False
        fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".so", dir=root)
        os.close(fd)
        tmp_path = Path(tmp)
        try:
            build(tmp_path)
            digest = _digest(tmp_path)
            os.replace(tmp_path, library)
            fd, tmp_sum = tempfile.mkstemp(prefix=f".{key}.", suffix=".sha256", dir=root)
            with os.fdopen(fd, "w") as handle:
                handle.write(digest + "\n")
            os.replace(tmp_sum, checksum)
        finally:
            tmp_path.unlink(missing_ok=True)
    return library, True
