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
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from gearsym.errors import OutputError, ResumeError
from gearsym.io.atomic import write_files
from gearsym.io.tables import dumps, json_safe, sidecar_path, table_text, write_table

SYNC_SECONDS = 1.0
"""Longest time between two ``fsync`` calls of a partial table."""


def partial_path(final: str | Path) -> Path:
    """The partial table of ``X.csv``: ``X.partial.csv``.

    Examples
    --------
    >>> str(partial_path("runs/plane.csv"))
    'runs/plane.partial.csv'
    """
    final = Path(final)
    return final.with_name(f"{final.stem}.partial{final.suffix}")


def _same(a: Any, b: Any) -> bool:
    return json.dumps(json_safe(a), sort_keys=True) == json.dumps(json_safe(b), sort_keys=True)


class PartialTable:
    """The partial table of a final table ``final`` (see the module docstring).

    Parameters
    ----------
    final : Path
        The complete table's path ``X.csv``.
    columns : sequence of str
    definition : mapping
        What identifies the run: a resumed run must have the same (JSON-equal).
    """

    def __init__(self, final: str | Path, columns: Sequence[str], definition: Mapping[str, Any]):
        self.final = Path(final)
        self.path = partial_path(final)
        self.sidecar = sidecar_path(self.path)
        self.columns = list(columns)
        self.definition = dict(definition)
        self._fd: int | None = None
        self._synced = 0.0

    # --- reading

    def resume(self) -> list[dict[str, str]] | None:
        """The rows finished by an earlier run of the same definition, or ``None`` if there is no partial table.

        A torn last line (no line end) is cut off the file.

        Raises
        ------
        ResumeError
            The partial table belongs to another run (its sidecar's
            definition differs, naming each difference), or it is damaged
            before its last line.
        """
        if not self.path.exists():
            return None
        try:
            meta = json.loads(self.sidecar.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ResumeError(f"cannot resume from {self.path}: its sidecar {self.sidecar} cannot be read "
                              f"({getattr(exc, 'strerror', None) or exc}); remove both to start afresh") from None
        found = meta.get("definition", {}) if isinstance(meta, dict) else {}
        differ = [k for k in sorted(set(found) | set(self.definition)) if not _same(found.get(k), self.definition.get(k))]
        if differ:
            raise ResumeError([f"cannot resume from {self.path}: it was made by another run "
                               f"({k}: {dumps(found.get(k), indent=None)} there, "
                               f"{dumps(self.definition.get(k), indent=None)} now)" for k in differ])
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise ResumeError(f"cannot read {self.path} ({exc.strerror or exc})") from None
        end = data.rfind(b"\n") + 1
        if end < len(data):  # a line torn by a kill in the middle of its write
            try:
                os.truncate(self.path, end)
            except OSError as exc:
                raise ResumeError(f"cannot cut the torn last line of {self.path} ({exc.strerror or exc})") from None
            data = data[:end]
        try:
            lines = data.decode("utf-8").splitlines()
        except UnicodeDecodeError:
            raise ResumeError(f"cannot resume from {self.path}: it is not UTF-8 text") from None
        reader = csv.reader(lines)
        header = next(reader, None)
        if header != self.columns:
            raise ResumeError(f"cannot resume from {self.path}: its header is {header}, not {self.columns}")
        rows = []
        for number, row in enumerate(reader, start=2):
            if len(row) != len(self.columns):
                raise ResumeError(f"cannot resume from {self.path}: line {number} has {len(row)} fields, "
                                  f"not {len(self.columns)}")
            rows.append(dict(zip(self.columns, row)))
        return rows

    # --- writing

    def start(self, meta: Mapping[str, Any], *, keep: bool) -> None:
        """Open the partial table for appending: a new one (header and sidecar), or the resumed one if ``keep``."""
        if not keep:
            write_files({self.path: table_text(self.columns, []),
                         self.sidecar: dumps(dict(meta) | {"definition": self.definition, "complete": False}) + "\n"})
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._synced = time.monotonic()

    def append(self, row: Sequence[Any]) -> None:
        """Write one finished row now (one ``write``); ``fsync`` when the last one is :data:`SYNC_SECONDS` old."""
        if self._fd is None:
            raise ValueError("the partial table is not open")
        line = table_text(self.columns, [row]).split("\n", 1)[1].encode("utf-8")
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

    def finish(self, rows: Sequence[Sequence[Any]], meta: Mapping[str, Any]) -> tuple[Path, Path]:
        """Write the complete table ``X.csv`` and ``X.json`` atomically, then remove the partial files."""
        self.close()
        written = write_table(self.final, self.columns, rows, dict(meta) | {"definition": self.definition})
        for path in (self.path, self.sidecar):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise OutputError(f"wrote {self.final}, but cannot remove {path} ({exc.strerror or exc})") from None
        return written
