"""``gearsym bifurcation --fixed-start --out X.csv``: the partial table of its points, and ``--resume``.

Every point starts from the same state, so the points of an unfinished run
are as good as new ones. As each point finishes, its rows (one per
stroboscopic sample, as in the final table) go to ``X.partial.csv``
(:mod:`gearsym.io.partial`: one ``write`` per row, each with its digest), so
a run that is killed, however hard, keeps them. ``--resume`` reads them back
and computes only the missing points. Every row must pass its digest and
:class:`FixedRows`, and every point must be whole: its samples numbered
``0 .. record - 1`` in order, all with the same label, period, exponents and
reason, with ``lambda1_per_period`` equal to ``lambda1`` times the forcing
period at its value (or, for a point that failed, one row without samples).
A row or a point that fails is said, and its point is computed again. The
complete table is then written in the order of the values, as a run that was
never stopped writes it, and the partial files are removed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from gearsym.io.terminal import say

class TableMesh(NamedTuple):
    """A mesh's cells of a fixed-start point read back from its partial table: what the table shows of its
    :class:`~gearsym.analysis.gear_quantities.MeshSummary`, and all that the complete table needs again."""

    mesh: str
    max_force: float
    dynamic_factor: float
    contact_loss: float
    regime: str


class FixedRows:
    """The check of each row read back from a fixed-start diagram's partial table, and the points they make.

    Parameters
    ----------
    system : System
        The system the command sweeps (its ``--set`` values applied).
    param : str
    values : array_like
        The swept values (:func:`gearsym.analysis.sweep.parameter_values`).
    record, max_period : int
        The samples a point keeps and the longest period a label may name.
    """

    def __init__(self, system, param: str, values, *, record: int, max_period: int, meshes: tuple[str, ...] = ()):
        self.system, self.param, self.record, self.max_period = system, param, record, max_period
        self.values = {repr(float(v)): float(v) for v in values}
        self.n = system.n_state
        from gearsym.io.tables import MESH_COLUMNS

        self.meshes = tuple(meshes)
        self.width = 3 + self.n + 6 + (len(MESH_COLUMNS) * len(self.meshes) + 1 if self.meshes else 0)
        self.rows: dict[float, list[list[str]]] = {}

    def __call__(self, row: dict[str, str]) -> str | None:
        from gearsym.analysis.classify import label_period

        cells = list(row.values())
        if len(cells) != self.width or cells[0] != "fixed":
            return "is not a row of a fixed-start diagram"
        value = self.values.get(cells[1])
        if value is None:
            return f"has {self.param} = {cells[1][:40]}, not a value of this range"
        sample, states, (label, period, lam, lam_per_period, lam_error, _) = \
            cells[2], cells[3:3 + self.n], cells[3 + self.n:3 + self.n + 6]
        if self._mesh_values(cells[3 + self.n + 6:]) is None:
            return "has mesh quantities out of their ranges (or not numbers and a regime)"
        if sample != "" and not (sample.isascii() and sample.isdigit() and int(sample) < self.record):
            return f"has sample '{sample[:40]}', not one of 0 to {self.record - 1}"
        try:
            numbers = [float(x) for x in (*states, lam, lam_per_period, lam_error)]
        except ValueError:
            return "has a value that is not a number"
        if (sample == "") != all(math.isnan(x) for x in numbers[:self.n]) or not all(
                math.isfinite(x) for x in numbers[:self.n]) and sample != "":
            return "has states that do not fit its sample"
        if label_period(label, max_period=self.max_period) is None:
            return f"has '{label[:40]}', not a motion label"
        if period != str(label_period(label, max_period=self.max_period)):
            return f"has period '{period[:40]}', which is not the period of '{label}'"
        self.rows.setdefault(value, []).append(cells)
        return None

    def points(self) -> list:
        """The whole points of the rows that passed, in the order of the file; each other point is said (one line)
        and left to be computed again."""
        out = []
        for value, rows in self.rows.items():
            point, why = self._point(value, rows)
            if why is None:
                out.append(point)
            else:
                say(f"the partial table's point at {self.param} = {value!r} {why}; it is computed again", err=True)
        return out

    def _point(self, value: float, rows: list[list[str]]):
        import numpy as np

        from gearsym.analysis.classify import Motion
        from gearsym.analysis.sweep import SweepPoint
        from gearsym.errors import GearsymError

        n = self.n
        tails = {tuple(r[3 + n:]) for r in rows}
        if len(tails) != 1:
            return None, "has rows with different labels, periods, exponents, reasons or mesh quantities"
        tail = next(iter(tails))
        label, period, lam, lam_per_period, lam_error, reason = tail[:6]
        quantities = self._mesh_values(tail[6:])
        failed = rows[0][2] == ""
        if failed and len(rows) != 1:
            return None, "has more than one row without samples"
        if not failed and [r[2] for r in rows] != [str(k) for k in range(self.record)]:
            return None, f"has samples {', '.join(r[2] for r in rows[:6])[:80]}, not 0 to {self.record - 1} in order"
        try:
            T = self.system.with_params(**{self.param: value}).forcing_period
        except GearsymError:
            T = None
        T = math.nan if T is None else T
        lam_value = float(lam)
        if repr(lam_value * T) != repr(float(lam_per_period)):
            return None, "has a lambda1_per_period that is not lambda1 times the forcing period"
        samples = np.empty((0, n)) if failed else np.array([[float(x) for x in r[3:3 + n]] for r in rows])
        motion = Motion(label, int(period), reason)
        return SweepPoint("fixed", value, motion, samples, lam_value, float(lam_error), T,
                          np.full(n, math.nan), *quantities), None

    def _mesh_values(self, cells):
        """``(quantities, quantities_over)`` of a row's mesh cells (``((), "")`` without meshes); None if unsound."""
        from gearsym.analysis.gear_quantities import REGIMES

        if not self.meshes:
            return () if not cells else None, ""
        found = []
        for k, mesh in enumerate(self.meshes):
            four = cells[4 * k:4 * k + 4]
            if all(c == "" for c in four):
                continue
            try:
                numbers = [float(c) for c in four[:3]]
            except ValueError:
                return None
            force, factor, loss = numbers   # K_v: nan without a static force, below 0 all on the back side
            if four[3] not in REGIMES or not math.isfinite(force) or not 0.0 <= loss <= 1.0 or math.isinf(factor):
                return None
            found.append(TableMesh(mesh, *numbers, four[3]))
        return tuple(found), cells[-1]



def open_partial(args, system, model, meta: dict, *, settings, ss, cs):
    """The partial table of ``--out`` in fixed-start mode, opened for appending, and the points of an earlier run
    that ``--resume`` keeps; ``(None, [])`` without ``--out``.

    Raises
    ------
    ResumeError
        The partial table is another run's, or not what gearsym writes (:meth:`PartialTable.resume`).
    """
    from gearsym.analysis.sweep import SweepTable, parameter_values, table_meshes
    from gearsym.cli.results import settings_dict
    from gearsym.io.partial import PartialTable

    if args.out is None:
        return None, []
    values = parameter_values(args.range[0], args.range[1], args.step)
    definition = {"model": model.name, "hash": model.model_hash, "options": model.options, "params": system.params,
                  "param": args.param, "range": list(args.range), "step": args.step,
                  "y0": None if args.y0 is None else [float(v) for v in args.y0], "settings": settings.as_dict(),
                  "sweep_settings": {k: v for k, v in settings_dict(ss).items() if k != "progress"},
                  "classify": settings_dict(cs)}
    meshes = table_meshes(system, ss)   # the columns bifurcation_diagram's table has
    table = PartialTable(args.out, SweepTable(args.param, (), system.state_names, meshes=meshes).columns(),
                         definition)
    earlier: list = []
    found = None
    if args.resume:
        check = FixedRows(system, args.param, values, record=ss.record, max_period=cs.max_period, meshes=meshes)
        found = table.resume(max_rows=2 * len(values) * ss.record, check=check)   # room for points done twice
        if found is None:
            say(f"no partial table {table.path}; computing every point", err=True)
        else:
            notice = found.notice(table.path)
            if notice is not None:
                say(notice, err=True)
            earlier = check.points()
            say(f"resuming {table.path}: {len(earlier)} of {len(values)} points already done", err=True)
    table.start(meta, keep=found is not None, overwrite=args.overwrite)
    return table, earlier


def point_writer(table, param: str, system, ss):
    """``on_point`` of :func:`~gearsym.analysis.bifurcation.bifurcation_diagram`: a finished point's rows, appended."""
    from gearsym.analysis.sweep import SweepTable, table_meshes

    names, meshes = tuple(system.state_names), table_meshes(system, ss)

    def write(point) -> None:
        for row in SweepTable(param, (point,), names, meshes=meshes).iter_rows():
            table.append(row)
    return write


__all__ = ["FixedRows", "TableMesh", "open_partial", "point_writer"]
