"""Atomic file writes: every file gearsym writes goes through here.

Each file is written to a temporary name in its own directory, flushed to
disk and renamed into place with :func:`os.replace`. A reader therefore sees
either the old file or the complete new one, a previous good file survives a
failed write (a full disk, a permission error, Ctrl-C), and on any error the
temporary file is removed.

:func:`write_files` writes several files as one unit: every temporary file is
complete before the first rename, so a table and its JSON sidecar are either
both new or both old unless the rename itself fails.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from gearsym.errors import OutputError

Content = str | bytes | Callable[[], str] | Iterable[str]
"""What a file is written from: its text or bytes; an iterable of text pieces,
written as they come (a large table is never held whole in memory); or a
callable returning the text, called when its turn comes (after the files
before it, so a sidecar can count the rows of the table written first)."""


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the path written.

    Raises
    ------
    OutputError
        If the file cannot be written; an existing file is left as it was.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> write_text(folder / "a.txt", "one\\n").read_text()
    'one\\n'
    """
    return write_files({path: text})[0]


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path written."""
    return write_files({path: data})[0]


def write_files(files: Mapping[str | Path, Content]) -> list[Path]:
    """Write every ``path -> content`` atomically, all temporary files before the first rename.

    Text is encoded as UTF-8 and written as is (no newline translation). A
    symbolic link is never followed: the link itself is replaced by the file
    (the command line refuses links before computing, see
    :func:`gearsym.io.paths.file_problems`), so a planted link cannot make
    gearsym overwrite another file.

    Raises
    ------
    OutputError
        Naming the file that could not be written and whether a previous file
        of that name is unchanged. No temporary file is left behind.
    """
    targets = [(_target(path), content) for path, content in files.items()]
    pending: list[tuple[str, Path]] = []
    current = None
    try:
        for target, data in targets:
            current = target
            pending.append((_write_temporary(target, data), target))
        while pending:
            tmp, target = pending[0]
            current = target
            os.replace(tmp, target)
            pending.pop(0)
    except OSError as err:
        _discard(pending)
        raise OutputError(_message(current, err)) from err
    except BaseException:
        _discard(pending)
        raise
    return [target for target, _ in targets]


def _target(path: str | Path) -> Path:
    return Path(path)


def _pieces(content: Content) -> Iterable[bytes]:
    """The bytes of ``content``, piece by piece."""
    if callable(content):
        content = content()
    if isinstance(content, (bytes, bytearray, memoryview)):
        yield bytes(content)
    elif isinstance(content, str):
        yield content.encode("utf-8")
    else:
        for piece in content:
            yield piece.encode("utf-8") if isinstance(piece, str) else bytes(piece)


def _write_temporary(target: Path, content: Content) -> str:
    """Write ``content`` to a new temporary file beside ``target``; return its name."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        try:
            for data in _pieces(content):
                _write_fd(fd, data)
            if hasattr(os, "fchmod"):
                os.fchmod(fd, _mode(target))
            os.fsync(fd)
        finally:
            os.close(fd)
    except BaseException:
        _remove(tmp)
        raise
    return tmp


def _write_fd(fd: int, data: bytes) -> None:
    """Write all of ``data`` to the open descriptor ``fd`` (the one place bytes reach a file)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _mode(target: Path) -> int:
    """The permissions of the file being replaced, or the usual ones for a new file."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _discard(pending: list[tuple[str, Path]]) -> None:
    for tmp, _ in pending:
        _remove(tmp)
    pending.clear()


def _remove(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass


def _message(target: Path | None, err: OSError) -> str:
    reason = err.strerror or str(err)
    if target is None:
        return f"cannot write: {reason}"
    kept = "the previous file is unchanged" if target.exists() else "nothing was written"
    return f"cannot write {target}: {reason} ({kept})"


def write_each(writers) -> list[Path]:
    """Run every writer (a callable returning the paths it wrote), even after one fails; return all paths.

    A command that writes a table and a figure keeps the table when the
    figure cannot be written, and says so: if any writer raises
    :class:`~gearsym.errors.OutputError`, the others still run, and one
    ``OutputError`` is raised at the end with every failure and a line naming
    the files that were written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> def bad():
    ...     raise OutputError("figure.png: no space left")
    >>> try:
    ...     write_each([lambda: [write_text(folder / "t.csv", "a\\n")], bad])
    ... except OutputError as err:
    ...     print(err.problems[-1].endswith("t.csv"))
    True
    """
    written: list[Path] = []
    problems: list[str] = []
    for writer in writers:
        try:
            written += list(writer())
        except OutputError as err:
            problems += err.problems
    if problems:
        if written:
            problems.append("written all the same: " + ", ".join(str(p) for p in written))
        raise OutputError(problems)
    return written
