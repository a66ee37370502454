"""Reading a cache file without trusting what is at its path, and moving a damaged one aside.

Anything can appear at a cache path: a named pipe (reading it waits for a
writer for ever), a directory (every rename onto it fails), a socket, a
device, a symbolic link, or a sparse file of many gigabytes. :func:`read_entry`
looks before it reads: ``lstat`` the path, refuse anything but a regular
file of this user, writable by no one else, within a stated size; open it
with ``O_NOFOLLOW | O_NONBLOCK`` (so neither a link swapped in since nor a
pipe can catch it), ``fstat`` the open descriptor and check that it is the
file just inspected; then read it in pieces of :data:`CHUNK` bytes, never
more than the size it had. A file that grows meanwhile is refused.

An entry that is not a regular file, or is over its size limit, is
*damaged*: it cannot be replaced by a rename, or must not be read. The cache
moves it aside (:func:`move_aside`) under a quarantine name,
``.<key>.quarantined-<unix time>-<token><suffix>``, which nothing ever reads
and which :func:`remove_quarantined` deletes an hour later, then rebuilds.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
import stat
import time
from pathlib import Path

from gearsym.errors import CompileError
from gearsym.io import terminal

CHUNK = 1 << 20
"""Bytes read at a time."""
LOCK_LIMIT = 1 << 20
"""A lock file is empty; a regular file larger than this many bytes there is moved aside."""

_FLAGS = (os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
          | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0))
QUARANTINED = re.compile(r"\.(?P<key>[0-9A-Za-z_-]+)\.quarantined-(?P<time>[0-9]{1,12})-[0-9a-f]+\.[0-9a-z.]+")
"""The name of an entry moved aside."""


def say(line: str) -> None:
    """Print one ``gearsym:`` line on stderr."""
    terminal.say(f"gearsym: {line}", err=True)


class BadEntry(Exception):
    """A cache file that must not be used.

    Attributes
    ----------
    reason : str
        Reads after the file's name ("is a directory").
    damaged : bool
        It must be moved aside (not a regular file, or too large), rather
        than simply replaced.
    """

    def __init__(self, reason: str, *, damaged: bool):
        super().__init__(reason)
        self.reason = reason
        self.damaged = damaged


def kind_of(mode: int) -> str | None:
    """What a file that is not a regular file is ("a directory", ...), or ``None`` for a regular file."""
    if stat.S_ISREG(mode):
        return None
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISLNK, "a symbolic link"),
                       (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return f"not a regular file (mode {stat.S_IFMT(mode):#o})"


def inspect_entry(info: os.stat_result, *, limit: int) -> BadEntry | None:
    """Why a file with status ``info`` must not be read, or ``None``."""
    kind = kind_of(info.st_mode)
    if kind is not None:
        return BadEntry(f"is {kind}, not a regular file", damaged=True)
    if info.st_size > limit:
        return BadEntry(f"is implausibly large ({info.st_size} bytes, more than the limit of {limit})",
                        damaged=True)
    if hasattr(os, "getuid"):
        if info.st_uid != os.getuid():
            return BadEntry(f"belongs to another user (uid {info.st_uid})", damaged=False)
        if info.st_mode & 0o022:
            return BadEntry("can be written by other users", damaged=False)
    return None


def read_entry(path: Path, *, limit: int) -> bytes:
    """The bytes of the cache file ``path``, checked to be a regular file of at most ``limit`` bytes first.

    Raises
    ------
    FileNotFoundError
        Nothing is at ``path``.
    BadEntry
        Something is, but it must not be read (see :func:`inspect_entry`),
        it cannot be opened or read, or it changed while it was read.
    """
    try:
        before = os.lstat(path)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise BadEntry(f"cannot be inspected ({exc.strerror or exc})", damaged=False) from None
    problem = inspect_entry(before, limit=limit)
    if problem is not None:
        raise problem
    try:
        fd = os.open(path, _FLAGS)
    except FileNotFoundError:
        raise
    except OSError as exc:  # ELOOP: a link swapped in since; ENXIO: a socket; ...
        raise BadEntry(f"cannot be opened ({exc.strerror or exc})", damaged=False) from None
    try:
        info = os.fstat(fd)
        problem = inspect_entry(info, limit=limit)
        if problem is not None:
            raise problem
        if os.name == "posix" and (info.st_dev, info.st_ino) != (before.st_dev, before.st_ino):
            raise BadEntry("was replaced while it was opened", damaged=False)
        pieces, total = [], 0
        while True:
            piece = os.read(fd, min(CHUNK, info.st_size - total + 1))
            if not piece:
                break
            total += len(piece)
            if total > info.st_size:
                raise BadEntry("grew while it was read", damaged=False)
            pieces.append(piece)
    except OSError as exc:
        raise BadEntry(f"cannot be read ({exc.strerror or exc})", damaged=False) from None
    finally:
        os.close(fd)
    return b"".join(pieces)


def damage(path: Path, *, limit: int) -> str | None:
    """Why what is at ``path`` must be moved aside before it can be replaced, or ``None`` (also if nothing is there)."""
    try:
        info = os.lstat(path)
    except OSError:
        return None
    problem = inspect_entry(info, limit=limit)
    return problem.reason if problem is not None and problem.damaged else None


def move_aside(path: Path, key: str) -> Path:
    """Rename ``path`` to a fresh quarantine name beside it; return that name.

    Raises
    ------
    OSError
        The rename failed.
    """
    suffix = path.name[len(key):] if path.name.startswith(key) else path.suffix
    target = path.with_name(f".{key}.quarantined-{int(time.time())}-{secrets.token_hex(4)}{suffix}")
    os.rename(path, target)
    return target


def remove_quarantined(root: Path, *, max_age: float, entries: list[os.DirEntry] | None = None) -> list[Path]:
    """Delete the entries moved aside in ``root`` more than ``max_age`` seconds ago; return those deleted.

    Nothing ever opens a quarantined entry, so no lock is needed. A directory
    is removed with its contents (``shutil.rmtree`` does not follow links);
    anything else is unlinked. ``entries``: ``root``'s entries as the caller
    has just listed them (at least every one whose name begins with ``.``),
    so that the directory is read once.
    """
    removed = []
    now = time.time()
    if entries is None:
        try:
            entries = list(os.scandir(root))
        except OSError:
            return []
    for entry in entries:
        match = QUARANTINED.fullmatch(entry.name)
        if not match or now - int(match["time"]) <= max_age:
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


def heal(what: str, path: Path, problem: str, damaged: list[tuple[Path, str]], key: str) -> None:
    """Say why the entry ``path`` of ``key`` is rebuilt (one line on stderr), moving its ``damaged`` parts aside.

    Raises
    ------
    CompileError
        A damaged part cannot be moved aside.
    """
    moved = []
    for part, _ in damaged:
        try:
            target = move_aside(part, key).name
            moved.append(f"it aside as {target}" if part == path else f"{part.name} aside as {target}")
        except FileNotFoundError:
            continue  # gone since it was inspected
        except OSError as exc:
            raise CompileError(f"the {what} {path} {problem}, and {part} cannot be moved aside "
                               f"({exc.strerror or exc}); remove it by hand") from None
    aside = f"; moved {' and '.join(moved)}" if moved else ""
    say(f"the {what} {path} {problem}{aside}; rebuilding it")


def lock_path(root: Path, name: str, key: str) -> Path:
    """The lock file ``root/name`` of ``key``, with anything but a regular file there moved aside first.

    ``filelock`` opens the path to lock it: a directory or socket there fails
    every run, and an older ``filelock`` follows a symbolic link and truncates
    its target.

    Raises
    ------
    CompileError
        It is damaged and cannot be moved aside.
    """
    path = root / name
    why = damage(path, limit=LOCK_LIMIT)
    if why is not None:
        try:
            target = move_aside(path, key)
        except FileNotFoundError:
            return path
        except OSError as exc:
            raise CompileError(f"the lock file {path} {why}, and it cannot be moved aside "
                               f"({exc.strerror or exc}); remove it by hand") from None
        say(f"the lock file {path} {why}; moved it aside as {target.name}")
    return path
