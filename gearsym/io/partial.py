"""Tables written as they are computed, and resumed after a kill.

A long sweep writes each finished row to ``X.partial.csv`` at once (one
``write`` per row on a file opened for appending, ``fsync`` at least every
:data:`SYNC_SECONDS`), beside ``X.partial.json``, which names the run (the
model, the grid, the settings). A process killed at any moment, even with
SIGKILL, leaves every row it finished; a kill in the middle of a ``write``
leaves at most a torn last line, which :meth:`PartialTable.resume` drops. When
the run completes, the whole table is written atomically as ``X.csv`` with
its sidecar ``X.json`` (:func:`gearsym.io.tables.write_table`), rows in their
final order, and the partial files are removed. So ``X.csv`` is either a
previous complete result or the new complete one, never half of one.

Tamper evidence. Each line of the partial table ends with one more field,
``row_sha256``: the SHA-256 digest of the line's own bytes before it, keyed
by the run (a random salt, the run's definition and the columns, all in the
sealed sidecar, :func:`gearsym.io.tables.sealed`). A line and its digest go
out in the same ``write``, so a kill never leaves an honest row without its
digest: a complete line either checks or was changed after it was written.
On resume, a line that does not check (an edited value, a line too long, a
digest that is not the run's), or whose values the caller's check refuses
(:meth:`PartialTable.resume`'s ``check``), is dropped and computed again; the
file is rewritten atomically without it before the run goes on. The digests
show edits, not forgery: whoever can read the sidecar can compute them.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gearsym.errors import OutputError, ResumeError, TableError, printable
from gearsym.io.atomic import write_files
from gearsym.io.tables import (dumps, json_safe, open_regular, parse_rows, read_sidecar, sealed, sidecar_path,
                               table_text)

SYNC_SECONDS = 1.0
"""Longest time between two ``fsync`` calls of a partial table."""
DIGEST_COLUMN = "row_sha256"
"""The last column of a partial table: each row's digest (64 hex digits)."""
LINE_LIMIT = 4096
"""The longest line (bytes, line end included) of a partial table; a longer one is dropped unread."""
_TAIL = re.compile(rb",[0-9a-f]{64}\n\Z")
AFRESH = "start afresh with --overwrite"


def partial_path(final: str | Path) -> Path:
    """The partial table of ``X.csv`` (or ``X.mat``): ``X.partial.csv``, a CSV whatever the final table's format.

    Examples
    --------
    >>> str(partial_path("runs/plane.csv")), str(partial_path("runs/plane.mat"))
    ('runs/plane.partial.csv', 'runs/plane.partial.csv')
    """
    final = Path(final)
    return final.with_name(f"{final.stem}.partial.csv")


def _same(a: Any, b: Any) -> bool:
    return json.dumps(json_safe(a), sort_keys=True) == json.dumps(json_safe(b), sort_keys=True)


_ABSENT = object()
"""A key one definition has and the other has not (a table written before a setting existed)."""


def _differences(there: Any, now: Any, path: str = "") -> list[tuple[str, Any, Any]]:
    """``(key, there, now)`` of each leaf in which two definitions differ (``_ABSENT`` for a key one of them does
    not have); a key under a table is dotted (``sweep_settings.record``), so a changed setting is named, not the
    whole table it sits in."""
    if isinstance(there, dict) and isinstance(now, dict):
        return [d for k in sorted(set(there) | set(now), key=str)
                for d in _differences(there.get(k, _ABSENT), now.get(k, _ABSENT), f"{path}.{k}" if path else str(k))]
    if there is _ABSENT or now is _ABSENT:
        return [(path, there, now)]
    return [] if _same(there, now) else [(path, there, now)]


def _difference_text(key: str, there: Any, now: Any) -> str:
    if there is _ABSENT:
        return (f"{key} is not recorded there (a table from a gearsym without that setting), "
                f"{dumps(now, indent=None)[:200]} now")
    if now is _ABSENT:
        return f"{key}: {dumps(there, indent=None)[:200]} there, no such setting now"
    return f"{key}: {dumps(there, indent=None)[:200]} there, {dumps(now, indent=None)[:200]} now"


@dataclass
class Resumed:
    """What :meth:`PartialTable.resume` kept: the rows that check, and why each other line was dropped.

    Attributes
    ----------
    rows : list of dict
        The kept rows (column -> text), in file order.
    dropped : list of (int, str)
        ``(line number, reason)`` of every line that failed a check (computed again).
    torn : bool
        The last line had no line end (a kill in the middle of its write): dropped, as documented.
    """

    rows: list[dict[str, str]] = field(default_factory=list)
    dropped: list[tuple[int, str]] = field(default_factory=list)
    torn: bool = False

    def notice(self, path: str | Path) -> str | None:
        """One printable line naming the dropped lines (at most three reasons), or ``None`` if none was dropped."""
        if not self.dropped:
            return None
        shown = "; ".join(f"line {n}: {why}" for n, why in self.dropped[:3])
        more = f"; and {len(self.dropped) - 3} more" if len(self.dropped) > 3 else ""
        count = len(self.dropped)
        return printable(f"{path}: {count} row{'s' if count > 1 else ''} failed the check of what was written "
                         f"and {'are' if count > 1 else 'is'} computed again ({shown}{more})")


class PartialTable:
    """The partial table of a final table ``final`` (see the module docstring).

    Parameters
    ----------
    final : Path
        The complete table's path ``X.csv``.
    columns : sequence of str
    definition : mapping
        What identifies the run: a resumed run must have the same (JSON-equal).
    line_limit : int
        The longest line (bytes) a row of this table can take.
    """

    def __init__(self, final: str | Path, columns: Sequence[str], definition: Mapping[str, Any], *,
                 line_limit: int = LINE_LIMIT):
        self.final = Path(final)
        self.path = partial_path(final)
        self.sidecar = sidecar_path(self.path)
        self.columns = list(columns)
        self.definition = dict(definition)
        self.line_limit = line_limit
        self._key: bytes | None = None
        self._fd: int | None = None
        self._synced = 0.0

    def _run_key(self, salt: str) -> bytes:
        body = json.dumps({"salt": salt, "definition": json_safe(self.definition), "columns": self.columns},
                          sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(body.encode("utf-8")).hexdigest().encode("ascii")

    def _digest(self, data: bytes) -> str:
        return hashlib.sha256(self._key + b"\n" + data).hexdigest()

    def _header(self) -> bytes:
        return table_text([*self.columns, DIGEST_COLUMN], []).encode("utf-8")

    # --- reading

    def resume(self, *, max_rows: int, check: Callable[[dict[str, str]], str | None] | None = None
               ) -> Resumed | None:
        """The rows finished by an earlier run of the same definition, or ``None`` if there is no partial table.

        Each line must end with its digest (see the module docstring), be at
        most ``line_limit`` bytes of printable UTF-8 text with one field per
        column, and pass ``check`` (the row -> ``None``, or why it cannot be
        used). A line that fails is dropped (:attr:`Resumed.dropped`), as is a
        torn last line, and the file is rewritten atomically without them.

        Parameters
        ----------
        max_rows : int
            The rows the run has in all: a file larger than that many lines
            of ``line_limit`` bytes is refused unread.
        check : callable, optional

        Raises
        ------
        ResumeError
            The partial table belongs to another run (its sidecar's
            definition differs, naming each difference), its sidecar or its
            header is not what gearsym writes, or it is too large.
        """
        if not self.path.exists():
            return None
        try:
            meta = read_sidecar(self.sidecar)
        except TableError as err:
            raise ResumeError([f"cannot resume from {self.path}: {p}; {AFRESH}" for p in err.problems]) from None
        found = meta.get("definition", {})
        found = found if isinstance(found, dict) else {}
        differ = _differences(found, self.definition)
        if differ:
            raise ResumeError([f"cannot resume from {self.path}: it was made by another run "
                               f"({_difference_text(k, there, now)}); "
                               + (AFRESH if there is _ABSENT or now is _ABSENT
                                  else f"continue with that run's settings, or {AFRESH}")
                               for k, there, now in differ])
        salt = meta.get("row_salt")
        if not isinstance(salt, str) or not re.fullmatch(r"[0-9a-f]{32}", salt):
            raise ResumeError(f"cannot resume from {self.path}: its sidecar {self.sidecar} records no row digest "
                              f"key (written by an older gearsym?); {AFRESH}")
        self._key = self._run_key(salt)
        try:
            fh = open_regular(self.path, limit=(max_rows + 1) * self.line_limit)
        except TableError as err:
            raise ResumeError([f"cannot resume from {self.path}: it {p}; {AFRESH}" for p in err.problems]) from None
        header = self._header()
        with fh:
            first = fh.readline(len(header))
            if first != header:
                shown = first.split(b"\n", 1)[0][:200].decode("utf-8", "replace")
                raise ResumeError(f"cannot resume from {self.path}: its header is '{shown}', not "
                                  f"'{header.decode().strip()}'; {AFRESH}")
            result, kept = self._lines(fh, check)
        if result.dropped or result.torn:
            write_files({self.path: [header, *kept]})
        return result

    def _lines(self, fh, check) -> tuple[Resumed, list[bytes]]:
        """Check every line after the header; the result and the kept lines' bytes."""
        result, kept = Resumed(), []
        number = 1
        while True:
            line = fh.readline(self.line_limit + 1)
            if not line:
                break
            number += 1
            if not line.endswith(b"\n"):
                if len(line) <= self.line_limit:  # the end of the file: a line torn by a kill mid-write
                    result.torn = True
                    break
                while line and not line.endswith(b"\n"):  # skip the rest of an overlong line unread
                    line = fh.readline(65536)
                result.dropped.append((number, f"is longer than {self.line_limit} bytes"))
                continue
            if len(line) > self.line_limit:
                result.dropped.append((number, f"is longer than {self.line_limit} bytes"))
                continue
            why, fields = self._problem(line)
            row = None if fields is None else dict(zip(self.columns, fields))
            if why is None and check is not None:
                why = check(row)
            if why is not None:
                result.dropped.append((number, why))
                continue
            result.rows.append(row)
            kept.append(line)
        return result, kept

    def _problem(self, line: bytes) -> tuple[str | None, list[str] | None]:
        """Why the line (line end included) is not a row this run wrote (``None``: it is), and its fields."""
        if not _TAIL.search(line):
            return f"does not end with its digest ({DIGEST_COLUMN})", None
        body = line[:-66]
        if self._digest(body) != line[-65:-1].decode("ascii"):
            return "does not match its digest (edited after it was written)", None
        try:
            rows = parse_rows(body.decode("utf-8"), where="")
        except (UnicodeDecodeError, TableError):
            return "is not printable UTF-8 CSV", None
        if len(rows) != 1 or len(rows[0]) != len(self.columns):
            return f"does not have {len(self.columns)} fields", None
        return None, rows[0]

    # --- writing

    def start(self, meta: Mapping[str, Any], *, keep: bool, overwrite: bool = False) -> None:
        """Open the partial table for appending: the resumed one if ``keep``, else a new one (header and sidecar).

        A new one replaces an existing partial table only if ``overwrite``
        (the command line's ``--overwrite``); a resumed one must have been
        read by :meth:`resume` first.

        Raises
        ------
        OutputError
            A partial table is there and neither ``keep`` nor ``overwrite``
            is given, or the file cannot be opened.
        """
        if keep and self._key is None:
            raise ValueError("resume() the partial table before continuing it")
        if not keep:
            if self.path.exists() and not overwrite:
                raise OutputError(f"{self.path} holds the rows of an unfinished run: continue it with --resume, "
                                  "or discard it and start afresh with --overwrite")
            salt = secrets.token_hex(16)
            self._key = self._run_key(salt)
            write_files({self.path: self._header(),
                         self.sidecar: sealed(dict(meta) | {"definition": self.definition, "complete": False,
                                                            "row_salt": salt, "row_digest": DIGEST_COLUMN})})
        elif self._shared():   # another name of the same file: its rows go to a file of its own, the other is kept
            write_files({self.path: self.path.read_bytes()})
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0))
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._synced = time.monotonic()

    def _shared(self) -> bool:
        """Whether the partial table has another name (a hard link), which appending to it would write too."""
        try:
            return os.lstat(self.path).st_nlink > 1
        except OSError:
            return False

    def line(self, row: Sequence[Any]) -> bytes:
        """The bytes :meth:`append` writes for ``row``: its CSV line, a comma, its digest and the line end."""
        if self._key is None:
            raise ValueError("the partial table is not open")
        body = table_text(self.columns, [row]).split("\n", 1)[1][:-1].encode("utf-8")
        return body + b"," + self._digest(body).encode("ascii") + b"\n"

    def append(self, row: Sequence[Any]) -> None:
        """Write one finished row now (one ``write``); ``fsync`` when the last one is :data:`SYNC_SECONDS` old."""
        if self._fd is None:
            raise ValueError("the partial table is not open")
        line = self.line(row)
        try:
            view = memoryview(line)
            while view:
                view = view[os.write(self._fd, view):]
            if time.monotonic() - self._synced >= SYNC_SECONDS:
                os.fsync(self._fd)
                self._synced = time.monotonic()
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc} "
                              "(the rows written so far are kept; resume with --resume)") from None

    def close(self) -> None:
        """Flush to disk and close (the partial table stays, for a later resume)."""
        if self._fd is not None:
            try:
                os.fsync(self._fd)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None

    def finish(self, rows: Sequence[Sequence[Any]], meta: Mapping[str, Any], *,
               columns: Sequence[str] | None = None) -> tuple[Path, Path]:
        """Write the complete table (``X.csv`` and ``X.json``, or ``X.mat``) atomically, then remove the partial
        files. ``columns``: the complete table's, when they are not the partial table's (physical units add
        columns)."""
        from gearsym.io.export import write_result

        self.close()
        written = write_result(self.final, self.columns if columns is None else columns, rows,
                               dict(meta) | {"definition": self.definition})
        for path in (self.path, self.sidecar):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise OutputError(f"wrote {self.final}, but cannot remove {path} ({exc.strerror or exc})") from None
        return written
