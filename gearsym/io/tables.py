"""Tables as plain CSV with a JSON sidecar (docs/cli.md, "Tables").

``X.csv`` is one header row and one row per record, nothing else, so
``csv.DictReader``, ``pandas.read_csv`` and spreadsheets read it as is.
Numbers are written with full precision (``repr``); non-finite ones as
``nan``, ``inf`` and ``-inf``, which ``float()`` reads back. The metadata
(parameters, options, model hash, gearsym version, command line, ...) goes to
the sidecar ``X.json`` beside it, where non-finite numbers are ``null``.

:func:`write_table` is the generic writer (header, rows, metadata) that every
table uses; :func:`write_branches` is the resonance-curve table. Both files
are written atomically, as one unit.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Sequence
from numbers import Integral, Real
from pathlib import Path
from typing import Any

from gearsym._version import __version__
from gearsym.io.atomic import write_files

SIDECAR_SUFFIX = ".json"


def sidecar_path(path: str | Path) -> Path:
    """The JSON sidecar of a table: ``X.csv`` -> ``X.json``.

    Examples
    --------
    >>> str(sidecar_path("runs/curve.csv"))
    'runs/curve.json'
    """
    return Path(path).with_suffix(SIDECAR_SUFFIX)


def cell(value: Any) -> str:
    """One CSV field: integers and labels as they are, floats in full precision, booleans as 0/1.

    Examples
    --------
    >>> [cell(v) for v in (3, 0.1, float("nan"), float("-inf"), True, "fold")]
    ['3', '0.1', 'nan', '-inf', '1', 'fold']
    """
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, Integral):
        return str(int(value))
    if isinstance(value, Real):
        return repr(float(value))
    if value is None:
        return ""
    return str(value)


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by ``None`` and numpy scalars made plain.

    Complex numbers become ``[re, im]``; tuples become lists.

    Examples
    --------
    >>> json_safe({"a": float("nan"), "b": [1.5, float("inf")], "z": 1 - 2j})
    {'a': None, 'b': [1.5, None], 'z': [1.0, -2.0]}
    """
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (str, bool)) or value is None:
        return value
    if isinstance(value, Integral):
        return int(value)
    if isinstance(value, Real):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, complex):
        return [json_safe(value.real), json_safe(value.imag)]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return json_safe(value.tolist())
    raise TypeError(f"{type(value).__name__} is not JSON data")


def dumps(value: Any, *, indent: int | None = 2) -> str:
    """Strict JSON text of ``value``: non-finite numbers as ``null``, never ``NaN``.

    Examples
    --------
    >>> dumps({"residual": float("nan")}, indent=None)
    '{"residual": null}'
    """
    return json.dumps(json_safe(value), indent=indent, allow_nan=False)


CHUNK_ROWS = 4096


def table_chunks(columns: Sequence[str], rows: Iterable[Sequence[Any]], count: list[int] | None = None):
    """The CSV text in pieces of :data:`CHUNK_ROWS` rows: a header row, then one line per row (``\\n`` ends).

    ``rows`` is consumed as the pieces are taken, so a table is never held
    whole in memory; ``count``, if given, receives the number of rows.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(list(columns))
    width = len(columns)
    k = -1
    for k, row in enumerate(rows):
        row = [cell(v) for v in row]
        if len(row) != width:
            raise ValueError(f"row {k} has {len(row)} fields, the header {width}")
        writer.writerow(row)
        if (k + 1) % CHUNK_ROWS == 0:
            yield buffer.getvalue()
            buffer.seek(0)
            buffer.truncate()
    if count is not None:
        count.append(k + 1)
    yield buffer.getvalue()


def table_text(columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """The CSV text: a header row, then one line per row (``\\n`` line ends)."""
    return "".join(table_chunks(columns, rows))


def write_table(path: str | Path, columns: Sequence[str], rows: Iterable[Sequence[Any]],
                meta: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``path`` (CSV) and its sidecar; return both paths.

    The sidecar holds ``meta`` plus ``table`` (the CSV's file name),
    ``columns``, ``rows`` (the row count) and ``gearsym_version``. ``rows``
    may be a generator: it is written as it comes, never held whole.

    Examples
    --------
    >>> import csv, json, tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
    >>> _ = write_table(path, ["x", "y"], [(1, 0.5), (2, float("nan"))], {"note": "demo"})
    >>> [dict(r) for r in csv.DictReader(path.open(newline=""))]
    [{'x': '1', 'y': '0.5'}, {'x': '2', 'y': 'nan'}]
    >>> json.loads(sidecar_path(path).read_text())["rows"]
    2
    """
    path = Path(path)
    count: list[int] = []

    def sidecar() -> str:
        info = dict(meta) | {"table": path.name, "columns": list(columns), "rows": count[0],
                             "gearsym_version": __version__}
        return dumps(info) + "\n"

    side = sidecar_path(path)
    write_files({path: table_chunks(columns, rows, count), side: sidecar})
    return path, side


def read_table(path: str | Path) -> tuple[list[dict[str, str]], dict[str, Any]]:
    """Read a table written by :func:`write_table`: its rows (as strings) and its sidecar's metadata."""
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    side = sidecar_path(path)
    meta = json.loads(side.read_text(encoding="utf-8")) if side.is_file() else {}
    return rows, meta


def branch_columns(param: str, state_names: Sequence[str]) -> list[str]:
    """Columns of a branch table: ids, the parameter, amplitude, stability, label, state, multipliers."""
    n = len(state_names)
    return ["branch", "multiple", param, "amplitude", "stable", "label",
            *[f"y0_{s}" for s in state_names], *[f"mult{k}_{part}" for k in range(n) for part in ("re", "im")], "note"]


def branch_rows(branches) -> list[list[Any]]:
    """One row per point of every branch, in order."""
    rows = []
    for br in branches:
        for p in br.points:
            mult = [float(v) for z in p.multipliers for v in (z.real, z.imag)]
            rows.append([br.id, br.multiple, float(p.value), float(p.amplitude),
                         None if p.stable is None else bool(p.stable), p.label, *[float(v) for v in p.state], *mult,
                         p.note])
    return rows


def write_branches(branches, path: str | Path, state_names: Sequence[str], meta: dict[str, Any]) -> tuple[Path, Path]:
    """Write every branch point as a table (``branch_columns``) with ``meta`` and each branch's end in the sidecar.

    ``meta["param"]`` names the parameter column (default ``param``).
    """
    columns = branch_columns(meta.get("param", "param"), state_names)
    ends = [{"branch": br.id, "multiple": br.multiple, "points": len(br.points), "parent": br.parent,
             "end": None if br.end is None else {"reason": br.end.reason, "value": br.end.value,
                                                 "detail": br.end.detail}} for br in branches]
    return write_table(path, columns, branch_rows(branches), dict(meta) | {"branches": ends})
