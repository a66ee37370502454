"""Checks on output paths, made before any computation so a typo never costs a result.

:func:`file_problems` and :func:`directory_problems` return the problems of
one path as short phrases (empty when the path can be written); the command
line prefixes each with the option it came from and reports them all at once.
:func:`require_file` raises :class:`~gearsym.errors.OutputError` for library use.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from gearsym.errors import OutputError

CSV = (".csv",)
JSON = (".json",)
PLOT = (".png", ".svg", ".pdf")
MARKDOWN = (".md",)


def file_problems(path: str | Path, *, suffixes: Sequence[str]) -> list[str]:
    """What stops ``path`` from being written as a file with one of ``suffixes``.

    The path must not be a directory or another non-regular file, must end in
    one of ``suffixes`` (case-insensitive), and its parent must be an existing
    directory that this process may write; an existing file must be writable.

    Examples
    --------
    >>> file_problems("curve.txt", suffixes=(".csv",))
    ["the suffix must be .csv, not '.txt'"]
    >>> file_problems("no/such/folder/curve.csv", suffixes=(".csv",))
    ["the folder 'no/such/folder' does not exist"]
    """
    path = Path(path)
    problems: list[str] = []
    try:
        if path.is_symlink():
            return ["is a symbolic link; give the path of the file itself (gearsym never writes through links)"]
        if path.is_dir():
            return ["is a directory"]
        path.exists()
    except OSError as err:
        return [_os_problem(err)]
    if path.suffix.lower() not in suffixes:
        allowed = ", ".join(suffixes[:-1]) + (" or " if len(suffixes) > 1 else "") + suffixes[-1]
        problems.append(f"the suffix must be {allowed}, not '{path.suffix}'" if path.suffix
                        else f"the name needs the suffix {allowed}")
    if path.exists():
        target = Path(os.path.realpath(path))
        if not target.is_file():
            problems.append("exists and is not a regular file")
        elif not os.access(target, os.W_OK):
            problems.append("exists and is read-only")
        parent = target.parent
    else:
        parent = path.parent
    problems += _folder_problems(parent)
    return problems


def directory_problems(path: str | Path) -> list[str]:
    """What stops ``path`` from being used (and made, with its parents) as an output directory.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "f.txt"
    >>> _ = f.write_text("x")
    >>> directory_problems(f)
    ['is an existing file, not a directory']
    """
    path = Path(path)
    try:
        path.exists()
    except OSError as err:
        return [_os_problem(err)]
    if path.exists() and not path.is_dir():
        return ["is an existing file, not a directory"]
    if path.is_dir():
        return [] if _writable(path) else ["the directory is not writable"]
    for ancestor in path.parents:
        if ancestor.is_dir():
            return [] if _writable(ancestor) else [f"cannot create it: '{ancestor}' is not writable"]
        if ancestor.exists():
            return [f"cannot create it: '{ancestor}' is a file, not a directory"]
    return []  # pragma: no cover - the root always exists


def require_file(path: str | Path, *, suffixes: Sequence[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it can be written, else raise :class:`OutputError`."""
    problems = file_problems(path, suffixes=suffixes)
    if problems:
        raise OutputError([f"'{path}': {p}" for p in problems])
    return Path(path)


def _folder_problems(folder: Path) -> list[str]:
    if folder.is_dir():
        return [] if _writable(folder) else [f"the folder '{folder}' is not writable"]
    if folder.exists():
        return [f"'{folder}' is not a directory"]
    return [f"the folder '{folder}' does not exist"]


def _os_problem(err: OSError) -> str:
    """A path the file system itself refuses to look at (a name too long, a loop of links, ...)."""
    import errno

    if err.errno == errno.ENAMETOOLONG:
        return "has a name too long for the file system"
    return f"cannot be used ({err.strerror or err})"


def _writable(folder: Path) -> bool:
    return os.access(folder, os.W_OK | os.X_OK)
